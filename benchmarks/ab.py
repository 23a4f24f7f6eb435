"""This tree against a baseline revision on the same machine in one run: the batch program's rate.

    python -m benchmarks.ab (--baseline REV | --baseline-tree DIR) [--batch N ...] [--steps N]
        [--out FILE]

For each batch size the baseline and this tree each run ``benchmarks.roofline.measure`` (the
suite's workload: env-steps/s as the best of two runs, compile, XLA's flops and bytes per
env-step) in a fresh process with the compile cache off, one after the other, and the ratio is
printed.  ``--baseline REV`` extracts REV's ``wr_jax/`` (and ``configs/``) with ``git archive``; on
a machine without the history (the GPU device) pass an extracted copy as ``--baseline-tree``.

XLA's bytes count the program's inputs and outputs once besides one loop body: since the batch
program returns its loop's state (it runs in segments), its bytes per env-step include that
state read and written once (~55 kB on the CPU), which is not per-step traffic.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from .files import child_json, extract, write_result

ROOT = Path(__file__).resolve().parents[1]
CHILD = """
import json, sys
sys.path.insert(0, {tree!r})
import wr_jax
assert wr_jax.__file__.startswith({tree!r}), wr_jax.__file__
from benchmarks import roofline
r = roofline.measure({batch}, {steps}, log=lambda m: None)
print(json.dumps({{k: r[k] for k in ("device", "env_steps_per_s", "compile_s", "flops_per_env_step",
                                    "bytes_per_env_step")}}))
"""


def measure(tree: Path, batch: int, steps: int) -> dict:
    return child_json(CHILD.format(tree=str(tree), batch=batch, steps=steps), tree)


def run(baseline_tree: Path, batches: list[int], steps: int, log=print) -> dict:
    res = {"rows": []}
    for b in batches:
        row = {"batch": b}
        for label, tree in (("baseline", baseline_tree), ("this tree", ROOT)):
            log(f"ab: batch {b}, {label}")
            row[label] = measure(tree, b, steps)
        row["ratio"] = row["this tree"]["env_steps_per_s"] / row["baseline"]["env_steps_per_s"]
        res["rows"].append(row)
    return res


def table(res: dict, name: str) -> str:
    lines = [
        "| device | batch | baseline env-steps/s | this tree env-steps/s | ratio | compile (s) "
        "base / this |",
        "|---|---|---|---|---|---|",
    ]
    for r in res["rows"]:
        a, b = r["baseline"], r["this tree"]
        lines.append(
            f"| {b['device']} | {r['batch']} | {a['env_steps_per_s']:,.0f} | "
            f"{b['env_steps_per_s']:,.0f} | "
            f"{r['ratio']:.3f} | {a['compile_s']:.1f} / {b['compile_s']:.1f} |"
        )
    return f"baseline: {name}\n" + "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="benchmarks.ab",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    which = ap.add_mutually_exclusive_group(required=True)
    which.add_argument("--baseline", metavar="REV", help="git revision to compare with")
    which.add_argument(
        "--baseline-tree", metavar="DIR", help="a directory holding the baseline's wr_jax/"
    )
    ap.add_argument("--batch", type=int, nargs="*", default=[256], help="batch sizes (default 256)")
    ap.add_argument("--steps", type=int, default=400, help="steps a run (default 400)")
    ap.add_argument("--out", help="JSON file (default benchmarks/results/ab-<time>.json)")
    args = ap.parse_args(argv)
    log = lambda m: print(m, file=sys.stderr, flush=True)  # noqa: E731
    with tempfile.TemporaryDirectory() as tmp:
        tree = (
            Path(args.baseline_tree).resolve()
            if args.baseline_tree
            else extract(args.baseline, Path(tmp))
        )
        res = run(tree, args.batch, args.steps, log)
    res["baseline"] = args.baseline or args.baseline_tree
    print(table(res, res["baseline"]))
    write_result(res, args.out, "ab")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
