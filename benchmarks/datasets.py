"""Every shipped config's dataset, written by one tree and compared with another's.

``python -m benchmarks.datasets run OUT [--only NAME ...]`` runs each config in ``configs/``
through the command line (``python -m wr_jax <command> <config> --out OUT/<name>``), so the
same script drives any revision whose command line takes these arguments.  ``python -m
benchmarks.datasets compare A B`` then compares every dataset (``*.nc``) of A with B's,
variable by variable and coordinate by coordinate, and the optimiser's ``*.csv`` and
``*.yaml`` byte by byte: **bit-identical** (equal values, NaNs in the same
places, same dtype) or the largest difference relative to the variable's largest magnitude.
Attributes are not compared (they hold timings, dates and the code's fingerprint).

Three configs are cut so that one tree runs in well under an hour on a 2-core CPU (the cut is
the same for both trees, so the comparison still covers every code path they reach):
million to a 3 x 8 x 2 grid, design and design_frequency to one start of two iterations at
each frequency.  The measured rates are off (``WR_JAX_RATES=off``), so both trees cut the
same chunks.  Used for issue 33 (the package's new layout must not change a number).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
_CUT_DESIGN = ["--set", "optimize.starts=1", "--set", "optimize.max_iterations=2"]
# name -> (subcommand, extra arguments); every other config runs as ``sweep`` unchanged.
SPECIAL = {
    "million": (
        "sweep",
        [
            "--sweep",
            "frequency=10,11.5,13",
            "--sweep",
            "height=0.03,0.037,0.044,0.051,0.058,0.065,0.072,0.08",
        ],
    ),
    "design": ("optimize", _CUT_DESIGN),
    "design_frequency": ("optimize", _CUT_DESIGN),
    "uncertainty": ("uncertainty", []),
}
_SWEEP_ONLY = ["--no-explorer"]
DATA = {".nc", ".csv", ".yaml"}  # what a run writes that holds numbers
# The chunk length follows this machine's measured rates (wr_jax.engine.rates) unless they are
# off; a chunk of another length is a batch XLA vectorises otherwise (float32 rounding moves).
ENV = {**os.environ, "WR_JAX_RATES": "off"}


def configs() -> list[str]:
    return sorted(p.stem for p in (ROOT / "configs").glob("*.yaml"))


def run(out: Path, only: list[str] | None) -> int:
    failed = []
    for name in only or configs():
        command, extra = SPECIAL.get(name, ("sweep", []))
        argv = [
            sys.executable,
            "-m",
            "wr_jax",
            command,
            str(ROOT / "configs" / f"{name}.yaml"),
            "--out",
            str(out / name),
            "--quiet",
            *extra,
            *(_SWEEP_ONLY if command == "sweep" else []),
        ]
        t0 = time.perf_counter()
        rc = subprocess.run(argv, cwd=ROOT, env=ENV).returncode
        print(f"{name}: exit {rc}, {time.perf_counter() - t0:.0f} s", flush=True)
        if rc:
            failed.append(name)
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


def _difference(a, b) -> str | None:
    """None when bit-identical, else what differs."""
    if a.dims != b.dims or a.shape != b.shape:
        return f"dims {a.dims}{a.shape} vs {b.dims}{b.shape}"
    x, y = np.asarray(a.values), np.asarray(b.values)
    if x.dtype != y.dtype:
        return f"dtype {x.dtype} vs {y.dtype}"
    if x.dtype.kind not in "fc":
        return None if np.array_equal(x, y) else "values differ"
    if np.array_equal(x, y, equal_nan=True):
        return None
    if not np.array_equal(np.isnan(x), np.isnan(y)):
        return "NaN pattern differs"
    largest = np.nanmax(np.abs(x))
    diff = np.nanmax(np.abs(x - y))
    # Both figures: a statistic that cancels to ~0 (a pace's roll moment) is judged absolutely.
    return f"max |diff| / max |value| = {diff / (largest or 1.0):.3g} ({diff:.3g} of {largest:.3g})"


def _nc_difference(a: Path, b: Path) -> str | None:
    import xarray as xr

    with xr.open_dataset(a) as x, xr.open_dataset(b) as y:
        names = sorted(set(x.variables) | set(y.variables))
        diffs = {
            n: (
                "missing on one side"
                if n not in x.variables or n not in y.variables
                else _difference(x[n], y[n])
            )
            for n in names
        }
    return "; ".join(f"{n}: {d}" for n, d in diffs.items() if d) or None


def compare(a: Path, b: Path) -> int:
    """Datasets (.nc) variable by variable; the optimiser's history (.csv) and designs (.yaml) byte
    by byte."""

    def found(root: Path) -> set[Path]:
        return {p.relative_to(root) for p in root.rglob("*") if p.suffix in DATA}

    mine, theirs = found(a), found(b)
    bad = 0
    for rel in sorted(mine | theirs):
        if rel not in mine or rel not in theirs:
            what = f"missing in {a if rel not in mine else b}"
        elif rel.suffix == ".nc":
            what = _nc_difference(a / rel, b / rel)
        else:
            what = None if (a / rel).read_bytes() == (b / rel).read_bytes() else "bytes differ"
        bad += bool(what)
        print(f"{rel}: {what or 'bit-identical'}")
    total = len(mine | theirs)
    print(f"{total - bad} of {total} files bit-identical")
    return 1 if bad or not total else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="benchmarks.datasets",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = ap.add_subparsers(dest="what", required=True)
    r = sub.add_parser("run", help="write every shipped config's dataset under OUT")
    r.add_argument("out", type=Path)
    r.add_argument("--only", nargs="*", help="these configs (by name) only")
    c = sub.add_parser("compare", help="compare the datasets under A with those under B")
    c.add_argument("a", type=Path)
    c.add_argument("b", type=Path)
    args = ap.parse_args(argv)
    return run(args.out, args.only) if args.what == "run" else compare(args.a, args.b)


if __name__ == "__main__":
    raise SystemExit(main())
