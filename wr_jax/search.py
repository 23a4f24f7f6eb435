"""The grid-search API: a config in, a labelled Dataset out (and, on request, files)."""

from __future__ import annotations

from pathlib import Path

import xarray as xr

from . import config as config_mod
from . import engine, grid, plots, results

# Figures each experiment draws, with the sweep axes they need.
FIGURES = {
    "fixed": [("lift_map.png", plots.lift_map, {"height"})],
    "vertical": [
        ("steady_height.png", plots.steady_height, {"frequency"}),
        ("basin_map.png", plots.basin_map, {"frequency", "height"}),
    ],
}


def grid_search(config_or_path, *, out: str | Path | None = None, quiet: bool = True) -> xr.Dataset:
    """Run the sweep of a config (YAML path, mapping or Config) and return its Dataset.

    With ``out``, also write ``out/results.nc`` and the experiment's figures (those whose axes
    are swept), and for ``vertical.trajectories`` ``out/trajectories.nc`` and
    ``out/height_vs_time.png``.  Nothing is written unless the whole sweep finished.
    """
    cfg = config_mod.load(config_or_path)
    ax = grid.axes(cfg)
    flat, info = engine.run(cfg, ax, quiet=quiet)
    ds = results.to_dataset(cfg, ax, flat, info)
    tr = None
    if cfg.experiment == "vertical" and cfg.vertical.trajectories:
        tr = results.trajectory_dataset(cfg, engine.trajectories(cfg, cfg.vertical.trajectories))
    if out is not None:
        out = Path(out)
        results.write(ds, out / "results.nc")
        for name in written_figures(ds):
            dict((n, f) for n, f, _ in FIGURES[cfg.experiment])[name](ds, out / name)
        if tr is not None:
            results.write(tr, out / "trajectories.nc")
            plots.height_trajectories(tr, out / "height_vs_time.png")
    return ds


def written_figures(ds: xr.Dataset) -> list[str]:
    """Names of the figures ``grid_search`` draws for this dataset."""
    return [name for name, _, need in FIGURES[ds.attrs["experiment"]] if need <= set(ds.dims)]
