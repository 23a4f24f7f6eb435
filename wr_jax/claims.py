"""The paper's claims beside ours: numbers computed from the report's datasets, verdicts from rules.

Every row has the paper's value, ours (a number computed in the run), a stated numeric rule
and the verdict the rule gives: ``agree``, ``partial`` or ``differ`` (``derived`` for a row
that follows from another and is not counted).  Nothing here is typed in: the measures come
from :func:`measures`, the verdicts from :func:`judge`.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from .experiments import roll as roll_exp

PAPER_BAND = (7.0, 12.0)  # Hz: the paper's running range, where its Fig. 4 curves lie


def judge(error: float, agree: float, partial: float | None = None) -> str:
    """Verdict of a non-negative error against the agree and partial limits (NaN: differ)."""
    if not math.isfinite(error):
        return "differ"
    if error <= agree:
        return "agree"
    if partial is not None and error <= partial:
        return "partial"
    return "differ"


def _rigid(lift: xr.Dataset, hydrostatic: str) -> xr.DataArray:
    return lift["lift"].sel({"footpad": "rigid", "water.hydrostatic": hydrostatic}).isel(
        {"water.compliant_shape": 0})  # the shape acts only on a folding pad


def best_lift_frequency(rigid: xr.DataArray, weight: float) -> float:
    """Lowest frequency (Hz, linear between swept ones) at which the best height carries the weight."""
    best = rigid.max("height").values
    f = rigid["frequency"].values
    for i in range(len(f)):
        if best[i] >= weight:
            if i == 0:
                return float(f[0])
            return float(f[i - 1] + (weight - best[i - 1]) * (f[i] - f[i - 1]) / (best[i] - best[i - 1]))
    return math.nan


def optimum_heights(rigid: xr.DataArray) -> dict[float, float]:
    """Height (m) of the largest lift at each frequency; NaN where it is the lowest swept height."""
    h = rigid["height"].values
    out = {}
    for f in rigid["frequency"].values:
        i = int(np.nanargmax(rigid.sel(frequency=f).values))
        out[float(f)] = float(h[i]) if i > 0 else math.nan  # at the grid's edge: no interior optimum
    return out


def lower_equilibrium(rigid: xr.DataArray, weight: float) -> dict[float, float]:
    """Per frequency: the height (m) below the optimum where lift falls through the weight.

    Below it the lift is smaller than the weight and the body sinks further: an unstable
    equilibrium.  NaN where the best lift is below the weight, or where the lift stays above
    the weight down to the lowest swept height (no lower equilibrium in the grid).
    """
    h = rigid["height"].values
    out = {}
    for f in rigid["frequency"].values:
        y = rigid.sel(frequency=f).values
        top = int(np.nanargmax(y))
        out[float(f)] = math.nan
        if y[top] < weight:
            continue
        for i in range(top, 0, -1):
            if y[i - 1] < weight <= y[i]:
                out[float(f)] = float(h[i - 1] + (weight - y[i - 1]) * (h[i] - h[i - 1]) / (y[i] - y[i - 1]))
                break
    return out


def compliant_gain(lift: xr.Dataset, hydrostatic: str, shape: str) -> xr.DataArray:
    """Compliant / rigid - 1 over (frequency, height) for one reading."""
    sel = {"water.hydrostatic": hydrostatic, "water.compliant_shape": shape}
    return lift["lift"].sel(footpad="compliant", **sel) / lift["lift"].sel(footpad="rigid", **sel) - 1


def heights_where(gain: xr.DataArray, target: float = 0.20, tol: float = 0.05) -> list[float]:
    """Heights (m) at which the gain is within target +- tol at every frequency of the paper's range."""
    band = gain.sel(frequency=slice(*PAPER_BAND))
    ok = (np.abs(band - target) <= tol).all("frequency")
    return [float(h) for h in band["height"].values[ok.values]]


def from_rest(height: xr.Dataset, h0: float, hydrostatic: str, footpad: str = "rigid",
              var: str = "outcome") -> xr.DataArray:
    """``var`` (the outcome code by default) per frequency of runs released at rest from ``h0`` (m)."""
    sel = {"velocity": 0.0, "footpad": footpad, "water.hydrostatic": hydrostatic}
    return height[var].sel({k: v for k, v in sel.items() if k in height[var].dims}).sel(
        height=h0, method="nearest")


def stable_above(roll: xr.Dataset, frequency: float, gait: str = "pace") -> float:
    """Smallest swept inertia from which every larger swept inertia is stable in 3-D (NaN if none)."""
    out = roll["outcome"].sel(gait=gait).sel(frequency=frequency, method="nearest")
    inertia = out["inertia"].values
    stable = out.values == roll_exp.STABLE
    best = math.nan
    for i in range(len(inertia) - 1, -1, -1):
        if not stable[i]:
            break
        best = float(inertia[i])
    return best
