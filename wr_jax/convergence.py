"""Convergence of sweep results along a refinement axis (time step, strip count).

``python -m wr_jax.convergence RESULTS.nc AXIS [--var lift]`` prints, for each level of AXIS,
the largest difference from the finest level relative to the largest |value| of the finest
level (differences near zero-lift points would make a pointwise relative error meaningless),
and the observed order of convergence between successive levels.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import xarray as xr


def study(ds: xr.Dataset, axis: str, var: str = "lift") -> list[dict]:
    """Rows (level, error vs finest, observed order) ordered coarse to fine."""
    da = ds[var]
    levels = list(da[axis].values)
    # Coarse to fine: time steps shrink, strip counts grow.
    levels = sorted(levels, reverse=axis.endswith("timestep"))
    finest = da.sel({axis: levels[-1]})
    scale = float(np.nanmax(np.abs(finest.values)))
    rows = []
    for lv in levels:
        err = float(np.nanmax(np.abs(da.sel({axis: lv}).values - finest.values))) / scale
        rows.append({"level": lv, "error": err, "order": math.nan})
    for i in range(1, len(rows) - 1):
        ratio = abs(math.log(float(levels[i - 1]) / float(levels[i])))
        e0, e1 = rows[i - 1]["error"], rows[i]["error"]
        if e0 > 0 and e1 > 0:
            rows[i]["order"] = math.log(e0 / e1) / ratio
    # Successive-level change of the finest pair (the "converged to" figure).
    if len(levels) > 1:
        prev = da.sel({axis: levels[-2]})
        rows[-1]["change_from_previous"] = float(np.nanmax(np.abs(prev.values - finest.values))) / scale
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wr_jax.convergence", description=__doc__)
    ap.add_argument("results")
    ap.add_argument("axis")
    ap.add_argument("--var", default="lift")
    args = ap.parse_args(argv)
    rows = study(xr.open_dataset(args.results, engine="h5netcdf"), args.axis, args.var)
    print(f"| {args.axis} | max |{args.var} - finest| / max |finest| | observed order |")
    print("|---|---|---|")
    for r in rows:
        order = "" if math.isnan(r["order"]) else f"{r['order']:.2f}"
        print(f"| {r['level']:g} | {r['error']:.2e} | {order} |")
    if "change_from_previous" in rows[-1]:
        print(f"finest two levels differ by {rows[-1]['change_from_previous']:.2e} (relative)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
