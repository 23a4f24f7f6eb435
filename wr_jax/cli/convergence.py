"""Convergence along a swept axis.

    wr-jax convergence RESULTS.nc AXIS [--var lift] [--footpad F]

A table of each level's largest relative difference from the finest level over the other
points, and the observed order (docs/validation.md).
"""

from __future__ import annotations

import argparse
import math

HELP = "convergence of a variable along a swept axis (time step, strip count)"


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("results")
    ap.add_argument("axis")
    ap.add_argument("--var", default="lift")
    ap.add_argument("--footpad", help="only this footpad's points")


def run(args: argparse.Namespace) -> int:
    from wr_jax.output.explore import read
    from wr_jax.studies.convergence import study

    where = {"footpad": args.footpad} if args.footpad else None
    rows = study(read(args.results), args.axis, args.var, where)
    print(f"| {args.axis} | max over points of |{args.var} - finest| / |finest| | observed order |")
    print("|---|---|---|")
    for r in rows:
        order = "" if math.isnan(r["order"]) else f"{r['order']:.2f}"
        print(f"| {r['level']:g} | {r['error']:.2e} | {order} |")
    if "change_from_previous" in rows[-1]:
        print(
            f"finest two levels differ by {rows[-1]['change_from_previous']:.2e} (relative, "
            "largest over points)"
        )
    return 0
