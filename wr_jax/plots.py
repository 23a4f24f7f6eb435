"""Figures from result datasets (matplotlib, no screen needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402


def _first_of_other_axes(da: xr.DataArray, keep: set[str]) -> tuple[xr.DataArray, str]:
    """Select the first value of every dim not in ``keep``; say which in a note."""
    sel = {d: 0 for d in da.dims if d not in keep}
    note = ", ".join(f"{d} = {da[d].values[0]}" for d in sel)
    return da.isel(sel), note


def lift_map(ds: xr.Dataset, path: Path | None = None):
    """Paper Fig. 4: mean lift vs COM height, one curve per frequency, one panel per footpad."""
    if "height" not in ds.dims:
        raise ValueError("lift_map needs 'height' as a swept axis")
    lift, note = _first_of_other_axes(ds["lift"], {"height", "frequency", "footpad"})
    pads = list(lift["footpad"].values) if "footpad" in lift.dims else [None]
    freqs = list(lift["frequency"].values) if "frequency" in lift.dims else [None]
    fig, axes = plt.subplots(1, len(pads), figsize=(5.2 * len(pads), 4.2), sharey=True, squeeze=False)
    colors = plt.cm.viridis(np.linspace(0, 0.95, len(freqs)))
    h_mm = lift["height"].values * 1e3
    for ax, pad in zip(axes[0], pads, strict=True):
        panel = lift.sel(footpad=pad) if pad is not None else lift
        for color, f in zip(colors, freqs, strict=True):
            curve = panel.sel(frequency=f) if f is not None else panel
            ax.plot(h_mm, curve.values, "o-", ms=3, color=color, label=f"{f:g} Hz" if f is not None else None)
        ax.axhline(ds.attrs["weight_N"], color="k", ls="--", lw=1, label=f"weight {ds.attrs['weight_N']:.3f} N")
        ax.set_xlabel("COM height above the water (mm)")
        ax.set_title(f"{pad} footpad" if pad is not None else "lift")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("mean lift, four legs (N)")
    axes[0][-1].legend(fontsize=8, ncol=2)
    if note:
        fig.suptitle(note, fontsize=9)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig
