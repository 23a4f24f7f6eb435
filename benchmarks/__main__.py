"""``python -m benchmarks [--quick] [--gpu] [--batches 1024 4096 ...] [--out FILE]``."""

from __future__ import annotations

import argparse
import sys

from .files import write_result
from .suite import run_suite


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="benchmarks", description=__doc__)
    ap.add_argument(
        "--quick", action="store_true", help="small sizes: a few minutes on a 2-core CPU"
    )
    ap.add_argument("--gpu", action="store_true", help="only the MJX part, at GPU batch sizes")
    ap.add_argument("--batches", type=int, nargs="*", help="MJX batch sizes to measure")
    ap.add_argument("--out", help="JSON file (default benchmarks/results/<platform>-<time>.json)")
    args = ap.parse_args(argv)
    res = run_suite(
        quick=args.quick,
        gpu=args.gpu,
        batches=args.batches,
        log=lambda m: print(m, file=sys.stderr, flush=True),
    )
    write_result(res, args.out, res["platform"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
