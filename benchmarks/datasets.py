"""Every shipped config's dataset, written by one tree and compared with another's.

``python -m benchmarks.datasets run OUT [--only NAME ...]`` runs each config in ``configs/``
through the command line (``python -m wr_jax <command> <config> --out OUT/<name>``), so the
same script drives any revision whose command line takes these arguments.  ``python -m
benchmarks.datasets compare A B`` then compares every dataset (``*.nc``) of A with B's,
variable by variable and coordinate by coordinate, and the optimiser's ``*.csv`` and
``*.yaml`` byte by byte: **bit-identical** (equal values, NaNs in the same
places, same dtype) or the largest difference relative to the variable's largest magnitude.
Attributes are not compared (they hold timings, dates and the code's fingerprint).

``python -m benchmarks.datasets check A B --float64 A64 B64`` judges B against A by the stated
tolerances (``RULES``, first match wins; the table in benchmarks/README.md): every variable of
every dataset, the optimiser's numbers column by column, PASS or FAIL per rule with the largest
figure seen, exit 1 on any FAIL.  A64 and B64 hold configs run by A and B with ``--set
sim.precision=float64``: a variable beyond its rule's bound still passes within A's own float32
error (A against A64), and the free bodies that may capsize or sink (``CHAOTIC``) are judged by
their outcomes, in float32 and in both float64 runs, their statistics only reported.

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


# (rule, config/file:variable pattern, kind, tolerance), first match wins.  "rel": |B - A| <=
# tol x max |A| over the variable; "abs": |B - A| <= tol; "rel|abs": the larger of the two bounds.
RULES = [
    ("outcomes, flags and counts (integers)", r".", "exact", 0.0),
    ("float64 derivatives", r"^height_derivatives/.*:d_", "rel", 1e-12),
    ("float32 derivatives", r":d_", "rel|abs", (1e-5, 1e-6)),
    # Differences of O(1) numbers (speed / its command - 1; the legs' opposite moments): float32
    # rounds each step's to ~1e-7, and a run's mean or maximum to a few times that.
    (
        "means that cancel to ~0 (a pace's roll moment, crank tracking)",
        r":(roll_moment|tracking_error_max|tracking_error_rms)$",
        "rel|abs",
        (1e-5, 1e-6),
    ),
    (
        "times (settling, failure, capsize, the hull's wet time)",
        r":(settle_time|failure_time|capsize_time|air_time|hull_last_wet|hull_wet_time|sim_time)$",
        "abs",
        5e-4,
    ),
    (
        "maxima and minima of small differences over a run",
        r":(oscillation|hull_volume_max|hull_force_max|hull_clearance_min)$",
        "rel",
        1e-4,
    ),
    # One step's lift, height or angle of a trajectory (a film's frames): the water's impacts are
    # stiff, so a step's rounding shows more in one sample than in a cycle's mean.
    ("per-step signals of trajectories", r"trajectories\.nc:", "rel", 1e-4),
    ("every other number (cycle means, heights, indices)", r".", "rel", 1e-5),
]
# Free bodies near capsize or sinking: a run's own instability grows any perturbation, so their
# statistics have no stable digits at rounding's level; even in float64 a change that agrees to
# 1e-12 a step (issue 46's equations of motion) moves a pitch run's amplitude by ~1%.  Judged:
# their outcomes, in float32 and in both trees' float64 runs; their statistics are reported.
CHAOTIC = ("roll", "pitch", "pitch_legs", "pitch_spring", "free")
CHAOTIC_INFO = "free bodies' statistics (measured, not judged)"
# The optimiser's path (history.csv, design.yaml): each step follows the last's derivatives, so a
# float32 rounding of the first grows (~1e-5 to ~1e-3 over two steps, as far from A's own float64
# path).  Judged in both trees' float64 runs; the float32 path is reported.
PATHS = ("design", "design_frequency")
PATHS_RULE, PATHS_TOL = "the optimiser's path and designs in float64 (A's and B's runs)", 1e-9
PATHS_INFO = "the optimiser's float32 path (measured, not judged)"
OWN = "within A's own float32 error (max |A - A in float64|), where the rule's bound is not"


def _numbers(path: Path) -> dict[str, np.ndarray]:
    """Every array of a dataset by variable, or of a csv by column, or a yaml's numbers."""
    if path.suffix == ".nc":
        import xarray as xr

        with xr.open_dataset(path) as ds:
            return {str(k): np.asarray(ds[k].values) for k in ds.variables}
    if path.suffix == ".csv":
        import csv

        rows = list(csv.reader(path.open()))
        cols = {h: [r[i] for r in rows[1:]] for i, h in enumerate(rows[0])}
        out = {}
        for h, vals in cols.items():
            try:
                out[h] = np.array([float(v) for v in vals])
            except ValueError:
                out[h] = np.array(vals)
        return out
    import yaml

    def leaves(x, key=""):
        if isinstance(x, dict):
            for k, v in x.items():
                yield from leaves(v, f"{key}.{k}" if key else str(k))
        elif isinstance(x, list):
            for i, v in enumerate(x):
                yield from leaves(v, f"{key}[{i}]")
        elif isinstance(x, int | float) and not isinstance(x, bool):
            yield key, float(x)

    return {k: np.array([v]) for k, v in leaves(yaml.safe_load(path.read_text()))}


def _judge(key: str, x, y, rules, own=None) -> tuple[str, bool, float, float]:
    """(rule, ok, figure, bound) of one variable: the first rule whose pattern matches ``key``;
    ``own``: A's float64 values, whose distance from A bounds B's too where the rule's does not."""
    import re

    if x.shape != y.shape:
        return "shapes", False, float("inf"), 0.0
    if x.dtype.kind not in "fc":
        return RULES[0][0], bool(np.array_equal(x, y)), 0.0, 0.0
    if not np.array_equal(np.isnan(x), np.isnan(y)):
        return "NaN pattern", False, float("inf"), 0.0
    diff = np.nan_to_num(np.abs(x - y))
    largest = float(np.nanmax(np.abs(x))) if x.size and np.isfinite(x).any() else 0.0
    scale = largest or 1.0
    fig = float(diff.max()) if diff.size else 0.0
    rule, _, kind, tol = next(r for r in rules if re.search(r[1], key))
    if kind == "info":
        return rule, True, fig / scale, float("inf")
    rel_tol, abs_tol = (tol, 0.0) if kind == "rel" else (0.0, tol) if kind == "abs" else tol
    bound = max(rel_tol * largest, abs_tol)
    if fig > bound and own is not None and own.shape == x.shape:
        own_err = np.nan_to_num(np.abs(x - own.astype(np.float64)))
        own_bound = float(own_err.max()) if own_err.size else 0.0
        if fig <= own_bound:
            return OWN, True, fig / scale, own_bound / scale
    ok = fig <= bound
    if kind != "abs":  # relative rules report relative figures
        fig, bound = fig / scale, bound / scale
    return rule, ok, fig, bound


def check(a: Path, b: Path, float64: tuple[Path, Path] | None = None) -> int:
    """B against A by ``RULES``: the largest figure and a verdict per rule.  ``float64``: (A's, B's)
    datasets run with ``--set sim.precision=float64``: A's give the float32 error bound ``OWN``;
    the ``CHAOTIC`` configs' outcomes are judged in both."""
    worst: dict[str, tuple[float, float, str]] = {}  # rule -> (figure, bound, where)
    failed: list[str] = []

    def note(rule, ok, fig, bound, key):
        if not ok:
            failed.append(f"{key}: {fig:.3g} > {bound:.3g} ({rule})")
        if rule not in worst or fig > worst[rule][0]:
            worst[rule] = (fig, bound, key)

    files = sorted(
        p.relative_to(a)
        for p in a.rglob("*")
        if p.suffix in DATA and (b / p.relative_to(a)).exists()
    )
    for rel in files:
        x_all, y_all = _numbers(a / rel), _numbers(b / rel)
        pair = [root / rel for root in float64] if float64 else []
        f64 = [_numbers(p) if p.exists() else {} for p in pair] or [{}, {}]
        chaotic = rel.parts[0] in CHAOTIC and rel.suffix == ".nc"
        path = rel.parts[0] in PATHS and rel.suffix in (".csv", ".yaml")
        info = [(CHAOTIC_INFO if chaotic else PATHS_INFO, r".", "info", None)]
        in64 = info if chaotic else [(PATHS_RULE, r".", "rel", PATHS_TOL)]
        for name in sorted(set(x_all) & set(y_all)):
            x, y, key = x_all[name], y_all[name], f"{rel}:{name}"
            rules = info if chaotic or path else RULES[1:]
            note(*_judge(key, x, y, rules, None if chaotic else f64[0].get(name)), key)
        if chaotic or path:
            if not (f64[0] and f64[1]):
                failed.append(f"{rel}: no float64 datasets of both trees (--float64 A64 B64)")
                continue
            for name in sorted(set(f64[0]) & set(f64[1])):
                key = f"{rel}:{name} (float64)"
                note(*_judge(key, f64[0][name], f64[1][name], in64), key)
    for rule, (fig, bound, where) in worst.items():
        if rule in (CHAOTIC_INFO, PATHS_INFO):
            print(f"INFO  {rule}: largest {fig:.3g} of the variable's largest, at {where}")
            continue
        verdict = "FAIL" if any(f.endswith(f"({rule})") for f in failed) else "PASS"
        print(f"{verdict}  {rule}: largest {fig:.3g} (bound {bound:.3g}) at {where}")
    for f in failed:
        print(f"  FAIL {f}")
    print(f"{len(files)} files; {'FAIL' if failed else 'PASS'}")
    return 1 if failed or not files else 0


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
    k = sub.add_parser("check", help="judge B against A by the stated tolerances (RULES)")
    k.add_argument("a", type=Path)
    k.add_argument("b", type=Path)
    k.add_argument(
        "--float64",
        type=Path,
        nargs=2,
        metavar=("A64", "B64"),
        help="A's and B's datasets run with --set sim.precision=float64 (the CHAOTIC configs, "
        "and any whose float32 error bounds a variable)",
    )
    args = ap.parse_args(argv)
    if args.what == "check":
        return check(args.a, args.b, args.float64)
    return run(args.out, args.only) if args.what == "run" else compare(args.a, args.b)


if __name__ == "__main__":
    raise SystemExit(main())
