"""A dataset as a tidy CSV: ``wr-jax export RESULTS.nc [--out FILE.csv]``.

One row per point: the swept coordinates, then every variable (a column per label of an extra
dimension), coded variables (outcome, reason) by their names, and the weight the lift is
compared with.
"""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "write a results.nc as a tidy CSV"


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("results")
    ap.add_argument("--out", help="CSV file (default: the dataset's name with .csv)")


def run(args: argparse.Namespace) -> int:
    from wr_jax.output.explore import read
    from wr_jax.output.results import tidy

    frame = tidy(read(args.results))
    out = Path(args.out) if args.out else Path(args.results).with_suffix(".csv")
    frame.to_csv(out, index=False)
    print(f"wrote {out}: {len(frame):,} rows x {frame.shape[1]} columns")
    return 0
