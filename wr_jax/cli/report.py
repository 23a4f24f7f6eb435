"""The validation report: ``wr-jax report [--out DIR] [--quick] [--resume]``.

Runs every study the paper's claims need, measures each claim from the datasets and gives its
verdict by a stated rule, and writes report.md with its figures (and films) to --out
(docs/report.md).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HELP = "the validation report: the paper's claims against our datasets"


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument(
        "--out", default="sweeps/paper", help="output directory (default sweeps/paper/)"
    )
    ap.add_argument(
        "--quick",
        action="store_true",
        help="small grids, no films, programs compiled for compile time (a check in under 2 min)",
    )
    ap.add_argument(
        "--films",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="render the report's films (default: on, off with --quick)",
    )
    ap.add_argument(
        "--resume",
        action="store_true",
        help="reuse finished studies in --out made from the same configs; continue unfinished ones",
    )


def run(args: argparse.Namespace) -> int:
    from wr_jax.paper.report import build

    res = build(
        Path(args.out),
        args.quick,
        log=lambda m: print(m, file=sys.stderr, flush=True),
        resume=args.resume,
        films=args.films,
    )
    counted = [r for r in res["claims"] if r["verdict"] != "derived"]
    tally = ", ".join(
        f"{sum(r['verdict'] == v for r in counted)} {v}" for v in ("agree", "partial", "differ")
    )
    print(f"{tally} of {len(counted)} claims; wrote {args.out}/report.md")
    return 0
