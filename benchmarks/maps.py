"""One lift map from several engines (or machines), compared variable by variable.

    python -m benchmarks.maps [--config configs/lift.yaml] [--backend B[,KEY=VALUE...] ...]
        [--file NAME=results.nc ...]

Each ``--backend`` runs the config's sweep on this machine with that backend (and the settings
after it, e.g. ``exact,sim.water_kernel=pallas``); each ``--file``
reads a finished sweep (e.g. one a GPU wrote: ``benchmarks/gpu_engines.sh maps``).  The first is
the reference: for every other and every shared float variable, the largest absolute difference
and that difference over the reference's largest magnitude (the float32 tolerance of
tests/backends/test_mjwarp.py is stated in the same terms).
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import xarray as xr

VARIABLES = (
    "lift",
    "thrust",
    "lift_max",
    "lift_min",
    "motor_power",
    "roll_moment_max",
    "pitch_moment",
)


def run_map(config: str, case: str) -> xr.Dataset:
    """The sweep of ``config`` with ``case``: a backend, then optional ``,KEY=VALUE`` settings."""
    from wr_jax import config as config_mod
    from wr_jax.studies.search import grid_search

    backend, *sets = case.split(",")
    cfg = config_mod.with_overrides(
        config_mod.load(config), {"backend": backend, **config_mod.set_values(sets)}
    )
    return grid_search(cfg, quiet=True, explorer=False)


def compare(ref: xr.Dataset, other: xr.Dataset, names=VARIABLES) -> dict:
    """{variable: (max |other - ref|, that over max |ref|)} over the variables both hold."""
    out = {}
    for v in names:
        if v in ref and v in other:
            a, b = np.asarray(ref[v].values, float), np.asarray(other[v].values, float)
            diff = float(np.nanmax(np.abs(b - a)))
            out[v] = (diff, diff / float(np.nanmax(np.abs(a))))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="benchmarks.maps", description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/lift.yaml")
    ap.add_argument(
        "--backend", action="append", default=[], help="run the map with this backend (repeatable)"
    )
    ap.add_argument(
        "--file", action="append", default=[], metavar="NAME=PATH", help="a finished results.nc"
    )
    ap.add_argument("--json", help="also write the comparison as JSON here")
    args = ap.parse_args(argv)
    maps = {}
    for item in args.file:
        name, _, path = item.partition("=")
        maps[name] = xr.open_dataset(path, engine="h5netcdf").load()
    for b in args.backend:
        maps[b] = run_map(args.config, b)
    if len(maps) < 2:
        ap.error("give at least two maps (--backend, --file)")
    (ref_name, ref), *others = maps.items()
    rows = {}
    for name, ds in others:
        rows[name] = compare(ref, ds)
        print(f"{name} against {ref_name} ({ref.attrs.get('n_points', '?')} points):")
        for v, (diff, rel) in rows[name].items():
            print(f"  {v:16s} max |diff| {diff:.3g}  = {rel:.2e} of the largest")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"reference": ref_name, "rows": rows}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
