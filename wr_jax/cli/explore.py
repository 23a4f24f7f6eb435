"""An interactive page of a dataset: ``wr-jax explore RESULTS.nc [--out FILE.html]``.

One self-contained HTML file (plotly.js inlined; no server, no network) beside the dataset
by default: a map of any variable over two axes, the rest as sliders, and the films found in
the run's films/ folder (docs/explore.md).
"""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "an interactive HTML page of a results.nc"


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("results", help="a results.nc written by a sweep")
    ap.add_argument("--out", help="HTML file (default: explorer.html beside the dataset)")


def run(args: argparse.Namespace) -> int:
    from plotly.offline import get_plotlyjs

    from wr_jax.output.explore import read, write

    ds = read(args.results)
    where = Path(args.results).parent
    out = write(ds, Path(args.out) if args.out else where / "explorer.html", where / "films")
    print(
        f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB, of which plotly.js "
        f"{len(get_plotlyjs()) / 1e6:.1f} MB); "
        "open it in a browser"
    )
    return 0
