"""Redraw a dataset's figures: ``wr-jax plot RESULTS.nc [--out DIR]`` (default: beside it)."""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "redraw the figures of a results.nc"


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("results")
    ap.add_argument("--out", help="directory for the figures (default: beside the dataset)")


def run(args: argparse.Namespace) -> int:
    from wr_jax.output.explore import read
    from wr_jax.studies.search import draw_figures

    ds = read(args.results)
    out = Path(args.out) if args.out else Path(args.results).parent
    names = draw_figures(ds, out)
    print(f"wrote {out}/: " + (", ".join(names) or "no figure applies to this dataset"))
    return 0
