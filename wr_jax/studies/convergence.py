"""Convergence of sweep results along a refinement axis (time step, strip count).

``python -m wr_jax convergence RESULTS.nc AXIS [--var lift] [--footpad rigid]`` prints, for
each level of AXIS, the largest pointwise relative difference from the finest level,
max over points of |x - x_finest| / |x_finest|, and the observed order of convergence between
successive levels.  Lift is far from zero at every point of the shipped studies, so the
pointwise error is meaningful; ``--footpad`` restricts it to one pad (the report uses rigid).
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr


def study(ds: xr.Dataset, axis: str, var: str = "lift", where: dict | None = None) -> list[dict]:
    """Rows (level, largest relative error vs finest, observed order) ordered coarse to fine."""
    da = ds[var].sel(where or {})
    levels = list(da[axis].values)
    # Coarse to fine: time steps shrink, strip counts grow.
    levels = sorted(levels, reverse=axis.endswith("timestep"))
    finest = da.sel({axis: levels[-1]}).values

    def error(level) -> float:
        return float(np.nanmax(np.abs(da.sel({axis: level}).values - finest) / np.abs(finest)))

    rows = [{"level": lv, "error": error(lv), "order": math.nan} for lv in levels]
    for i in range(1, len(rows) - 1):
        ratio = abs(math.log(float(levels[i - 1]) / float(levels[i])))
        e0, e1 = rows[i - 1]["error"], rows[i]["error"]
        if e0 > 0 and e1 > 0:
            rows[i]["order"] = math.log(e0 / e1) / ratio
    # Successive-level change of the finest pair (the "converged to" figure).
    if len(levels) > 1:
        prev = da.sel({axis: levels[-2]}).values
        rows[-1]["change_from_previous"] = float(np.nanmax(np.abs(prev - finest) / np.abs(finest)))
    return rows
