"""What the experiments' end-of-run summaries share: values as a line prints them."""

from __future__ import annotations

import numpy as np

# Past this many frequencies a summary line gives ranges, not every value.
MAX_LISTED = 10
# Up to this many combinations of the axes a summary does not plot against (footpad, any extra
# swept axis), it gives a line for each; past it, ranges over those axes.
MAX_LINES = 4


def first(da, keep: set[str]):
    """``da`` at the first value of every dim not in ``keep``."""
    return da.isel({d: 0 for d in da.dims if d not in keep})


def label(v) -> str:
    """An axis value as a summary prints it (null: an unset option, e.g. a rigid tail's
    stiffness)."""
    if v is None or (isinstance(v, float) and v != v):
        return "null"
    return f"{v:g}" if isinstance(v, int | float | np.number) else str(v)


def series(freqs, values, unit: str) -> str:
    """Per-frequency values ('7 Hz 41 mm, 9 Hz 37 mm'); past MAX_LISTED, their range over the
    frequency range and how many runs have none ('-': sank, or no valid run)."""
    if len(freqs) <= MAX_LISTED:
        return ", ".join(
            f"{f:g} Hz {'-' if v != v else f'{v:.0f} {unit}'}"
            for f, v in zip(freqs, values, strict=True)
        )
    ok = np.isfinite(values)
    if not ok.any():
        return f"none over {freqs.min():g}-{freqs.max():g} Hz"
    lo, hi = values[ok][np.argmin(values[ok])], values[ok][np.argmax(values[ok])]
    at = (
        f"({freqs[ok][np.argmin(values[ok])]:g} Hz) -> {hi:.0f} {unit} "
        f"({freqs[ok][np.argmax(values[ok])]:g} Hz)"
    )
    return (
        f"{lo:.0f} {unit} {at} over {len(freqs)} frequencies {freqs.min():g}-{freqs.max():g} Hz"
        + (f", none at {(~ok).sum()} of them" if not ok.all() else "")
    )


def footpads(ds) -> list[dict]:
    """The selections of each swept footpad (``[{}]`` when the footpad is not swept)."""
    return [{"footpad": str(p)} for p in ds["footpad"].values] if "footpad" in ds.dims else [{}]


def weight_at_first(ds) -> float:
    """The weight at the first value of every axis it varies over (a scalar weight as it is): what a
    figure or summary that shows the first of those axes compares with."""
    import xarray as xr

    w = ds["weight"] if "weight" in ds else xr.DataArray(ds.attrs["weight_N"])
    return float(w.isel({d: 0 for d in w.dims}))


def axis_name(ds, dim: str) -> str:
    """A dim as the config names it (``water.density``; footpad, frequency ... as they are)."""
    return str(ds[dim].attrs.get("key", dim)) if dim in ds.coords else dim


def at_label(ds, at: dict) -> str:
    """A selection as a summary line names it: 'rigid, water.density 1025' (footpad by value)."""
    return ", ".join(
        label(v) if d == "footpad" else f"{axis_name(ds, d)} {label(v)}" for d, v in at.items()
    )


def lines_over(da, keep: set[str]) -> tuple[list[dict], list[str]]:
    """(selections, ranged dims) of the dims of ``da`` not in ``keep``: a line for each of their
    combinations, up to ``MAX_LINES``; past it a line per footpad (if swept, and few), the other
    dims then given as ranges over them."""
    others = [d for d in da.dims if d not in keep]
    if int(np.prod([da.sizes[d] for d in others])) <= MAX_LINES:
        listed, ranged = others, []
    else:
        few = "footpad" in others and da.sizes["footpad"] <= MAX_LINES
        listed = ["footpad"] if few else []
        ranged = [d for d in others if d not in listed]
    if not listed:
        return [{}], ranged
    grids = np.meshgrid(*[da[d].values for d in listed], indexing="ij")
    sels = [
        {d: g.ravel()[i].item() for d, g in zip(listed, grids, strict=True)}
        for i in range(grids[0].size)
    ]
    return sels, ranged


def ranged_note(ds, ranged: list[str]) -> str:
    """' over the 30 values of water.density (1000-1029)' for the dims a line ranges over."""
    if not ranged:
        return ""
    parts = []
    for d in ranged:
        v = ds[d].values
        span = f"{label(v.min())}-{label(v.max())}" if v.dtype.kind in "iuf" else "..."
        parts.append(f"{len(v)} values of {axis_name(ds, d)} ({span})")
    return " over the " + " x ".join(parts)


def weight_at(ds, at: dict) -> float:
    """The weight at a selection, at the first value of every other axis it varies over."""
    import xarray as xr

    w = ds["weight"] if "weight" in ds else xr.DataArray(ds.attrs["weight_N"])
    w = w.sel({d: v for d, v in at.items() if d in w.dims})
    return float(w.isel({d: 0 for d in w.dims}))
