"""Engines side by side in one run, this tree's and a baseline revision's: env-steps/s and compile.

    python -m benchmarks.engines [--case [REV:]BACKEND ...] [--batch 256] [--steps 200]
        [--repeat 2] [--out FILE]

Each case is ``suite.measure`` (the suite's fixed-base workload at the default devices, the
compile cache off) in a fresh child process; ``REV:BACKEND`` runs BACKEND on git revision REV's
``wr_jax/`` (``git archive``, as ``benchmarks.ab``), a bare BACKEND on this tree.  The cases are
interleaved over ``--repeat`` rounds so that a noisy minute hits all of them; each figure is
the best of its rounds.  The default cases are how issue 32 retired the minimal-coordinate
backend: this tree's exact engine, revision 9162c05's ``minimal`` (its own forward kinematics
and Kane assembly) and this tree's ``mjx-soft``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from .files import extract, write_result

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_CASES = ["exact", "9162c05:minimal", "mjx-soft"]
CHILD = (
    "import sys; sys.path.insert(0, {tree!r}); import json, wr_jax; assert "
    "wr_jax.__file__.startswith({tree!r}); "
    "from benchmarks.suite import measure; r = measure({batch}, {steps}, {{'sim.compile_cache': "
    "'off'}}, "
    "backend={backend!r}, repeats=2); "
    "print('RESULT' + json.dumps({{k: r[k] for k in ('env_steps_per_s', 'compile_s', 'device')}}))"
)


def measure(tree: Path, backend: str, batch: int, steps: int) -> dict:
    code = CHILD.format(tree=str(tree), backend=backend, batch=batch, steps=steps)
    proc = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=tree,
        env={**os.environ, "WR_JAX_CACHE_DIR": "off", "PYTHONPATH": str(ROOT)},
    )
    if proc.returncode:
        raise RuntimeError(proc.stderr[-3000:])
    return json.loads(
        next(line[6:] for line in proc.stdout.splitlines() if line.startswith("RESULT"))
    )


def run(cases: list[str], batch: int, steps: int, repeat: int, log=print) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        trees = {}
        for case in cases:
            rev = case.rpartition(":")[0]
            if rev and rev not in trees:
                trees[rev] = extract(rev, Path(tmp) / rev)
        best: dict = {}
        for r in range(repeat):
            for case in cases:
                rev, _, backend = case.rpartition(":")
                res = measure(trees[rev] if rev else ROOT, backend, batch, steps)
                log(
                    f"round {r + 1}: {case}: {res['env_steps_per_s']:,.0f} env-steps/s, "
                    f"compile {res['compile_s']:.1f} s"
                )
                if case not in best or res["env_steps_per_s"] > best[case]["env_steps_per_s"]:
                    best[case] = res
    first = best[cases[0]]["env_steps_per_s"]
    rows = [
        {"case": c, **v, f"{cases[0]}_over_this": first / v["env_steps_per_s"]}
        for c, v in best.items()
    ]
    for row in rows:
        log(
            f"{row['case']}: {row['env_steps_per_s']:,.0f} env-steps/s (best of {repeat}), compile "
            f"{row['compile_s']:.1f} s; {cases[0]} / this = {row[f'{cases[0]}_over_this']:.2f}"
        )
    return {"batch": batch, "steps": steps, "repeat": repeat, "rows": rows}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="benchmarks.engines", description=__doc__.splitlines()[0])
    ap.add_argument(
        "--case",
        action="append",
        help=f"[REV:]BACKEND (repeatable; default {' '.join(DEFAULT_CASES)})",
    )
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--out", help="JSON file (default benchmarks/results/engines-<time>.json)")
    args = ap.parse_args(argv)
    write_result(
        run(args.case or DEFAULT_CASES, args.batch, args.steps, args.repeat), args.out, "engines"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
