"""What the experiments' end-of-run summaries share: values as a line prints them."""

from __future__ import annotations

import numpy as np

# Past this many frequencies a summary line gives ranges, not every value.
MAX_LISTED = 10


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
