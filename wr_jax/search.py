"""The grid-search API: a config in, a labelled Dataset out (and, on request, files)."""

from __future__ import annotations

from pathlib import Path

import xarray as xr

from . import config as config_mod
from . import engine, grid, plots, results


def grid_search(config_or_path, *, out: str | Path | None = None, quiet: bool = True) -> xr.Dataset:
    """Run the sweep of a config (YAML path, mapping or Config) and return its Dataset.

    With ``out``, also write ``out/results.nc`` and ``out/lift_map.png`` (when height is swept).
    Nothing is written unless the whole sweep finished.
    """
    cfg = config_mod.load(config_or_path)
    ax = grid.axes(cfg)
    flat, info = engine.run(cfg, ax, quiet=quiet)
    ds = results.to_dataset(cfg, ax, flat, info)
    if out is not None:
        out = Path(out)
        results.write(ds, out / "results.nc")
        if "height" in ds.dims:
            plots.lift_map(ds, out / "lift_map.png")
    return ds
