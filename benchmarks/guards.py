"""The size guards: how long and how much memory a huge sweep takes to be refused or planned.

``python -m benchmarks.guards [--baseline REV] [--out FILE]``

Each case is the real command line (``python -m wr_jax.sweep lift ...``) in a child process, its
wall time and peak resident memory (``wait4``) measured; a case named ``REV:`` runs the same
command on git revision REV's ``wr_jax/`` (``git archive``, as ``benchmarks.ab``), side by side.
The 2x10^9-point cases run on this tree only: the code before the guards made the whole index
table first (48 GB), which the kernel's out-of-memory killer stops, taking other work with it.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .files import extract, write_result

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_BASELINE = "1901942"  # the last commit before the guards (issue 35)

BILLION = [
    "--sweep",
    "frequency={start: 5, stop: 13, num: 1000}",
    "--sweep",
    "height={start: 0.02, stop: 0.1, num: 1000}",
    "--sweep",
    "robot.mass={start: 0.05, stop: 0.1, num: 1000}",
]  # x 2 footpads: 2e9 points
TEN_MILLION = [
    "--sweep",
    "frequency={start: 5, stop: 13, num: 1000}",
    "--sweep",
    "height={start: 0.02, stop: 0.1, num: 5000}",
]  # x 2 footpads: 1e7 points
TWO_MILLION = [
    "--sweep",
    "frequency={start: 5, stop: 13, num: 1000}",
    "--sweep",
    "height={start: 0.02, stop: 0.1, num: 1000}",
]  # x 2 footpads: 2e6 points

CASES = [  # (name, arguments, run on the baseline too)
    ("2e9 points, no --yes (refused: the point limit)", BILLION, False),
    ("2e9 points, --yes --dry-run (refused: host memory)", [*BILLION, "--yes", "--dry-run"], False),
    ("1e7 points, no --yes (refused: the point limit)", TEN_MILLION, True),
    ("2e6 points, --yes --dry-run (planned)", [*TWO_MILLION, "--yes", "--dry-run"], True),
]


def run(args: list[str], cwd: Path, out: Path) -> dict:
    """One child: wall time, peak RSS, exit status and the last line it printed."""
    t = time.perf_counter()
    with tempfile.TemporaryFile() as so, tempfile.TemporaryFile() as se:
        proc = subprocess.Popen(
            [sys.executable, "-m", "wr_jax.sweep", "lift", "--out", str(out), *args],
            cwd=cwd,
            stdout=so,
            stderr=se,
            env={**os.environ, "PYTHONPATH": str(cwd)},
        )
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(
            status
        )  # reaped here: Popen must not wait again
        wall = time.perf_counter() - t
        so.seek(0), se.seek(0)
        text = (so.read() + se.read()).decode().strip().splitlines()
    return {
        "wall_s": wall,
        "peak_rss_mb": usage.ru_maxrss / 1024,
        "exit": proc.returncode,
        "said": text[-1][:240] if text else "",
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--baseline", default=DEFAULT_BASELINE, help="git revision to compare with")
    ap.add_argument("--out", help="JSON file (default benchmarks/results/guards-<date>.json)")
    args = ap.parse_args(argv)
    results = []
    with tempfile.TemporaryDirectory() as work:
        base = extract(args.baseline, Path(work) / "baseline")
        for name, case_args, baseline_too in CASES:
            for label, tree in [("this tree", ROOT)] + (
                [(args.baseline, base)] if baseline_too else []
            ):
                r = run(case_args, tree, Path(work) / "out")
                results.append({"case": name, "tree": label, **r})
                print(
                    f"{name:<52} {label:<10} {r['wall_s']:6.2f} s {r['peak_rss_mb']:8.0f} MB  exit "
                    f"{r['exit']}  "
                    f"{r['said'][:110]}",
                    flush=True,
                )
    write_result({"baseline": args.baseline, "cases": results}, args.out, "guards")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
