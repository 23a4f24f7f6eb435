"""The grid-search API: a config in, a labelled Dataset out (and, on request, files)."""

from __future__ import annotations

import time
from pathlib import Path

import xarray as xr

from . import boundary, engine, grid, plots, reduced, results
from . import config as config_mod

# Figures each experiment draws, with the variables or axes they need.
FIGURES = {
    "fixed": [("lift_map.png", plots.lift_map, {"height"})],
    "vertical": [
        ("steady_height.png", plots.steady_height, {"frequency"}),
        ("basin_map.png", plots.basin_map, {"frequency", "height"}),
    ],
    "roll": [
        ("pendulum.png", plots.pendulum, {"f_max"}),
        ("roll_map.png", plots.roll_map, {"frequency", "inertia"}),
    ],
}
TRAJECTORY_FIGURES = {"vertical": ("height_vs_time.png", plots.height_trajectories),
                      "roll": ("roll_vs_time.png", plots.roll_trajectories)}


def grid_search(config_or_path, *, out: str | Path | None = None, quiet: bool = True) -> xr.Dataset:
    """Run the sweep of a config (YAML path, mapping or Config) and return its Dataset.

    ``roll`` experiments also carry the pendulum analysis (f_max, min_inertia, the Fig. 9
    curves).  With ``out``, write ``out/results.nc`` and the experiment's figures; configured
    trajectories go to ``out/trajectories.nc`` and a figure.  Nothing is written unless the
    whole sweep finished.
    """
    cfg = config_mod.load(config_or_path)
    ax = grid.axes(cfg)
    if cfg.model == "reduced":
        t = time.perf_counter()
        flat = reduced.run_grid(cfg, ax)
        info = engine.RunInfo(n_points=grid.size(ax), run_s=time.perf_counter() - t, platform="reduced")
    else:
        flat, info = engine.run(cfg, ax, quiet=quiet)
    ds = results.to_dataset(cfg, ax, flat, info)
    if cfg.experiment == "roll" and cfg.model == "full":
        freqs = ds["frequency"].values if "frequency" in ds.dims else [cfg.run.frequency]
        ds = ds.merge(boundary.pendulum_dataset(cfg, freqs), combine_attrs="override")
    cases = getattr(cfg, cfg.experiment).trajectories if cfg.experiment in TRAJECTORY_FIGURES else []
    tr = results.trajectory_dataset(cfg, engine.trajectories(cfg, cases)) if cases else None
    if out is not None:
        out = Path(out)
        results.write(ds, out / "results.nc")
        figures = dict((n, f) for n, f, _ in FIGURES[cfg.experiment])
        for name in written_figures(ds):
            figures[name](ds, out / name)
        if tr is not None:
            results.write(tr, out / "trajectories.nc")
            name, draw = TRAJECTORY_FIGURES[cfg.experiment]
            draw(tr, out / name)
    return ds


def written_figures(ds: xr.Dataset) -> list[str]:
    """Names of the figures ``grid_search`` draws for this dataset."""
    have = set(ds.dims) | set(ds.data_vars)
    return [name for name, _, need in FIGURES[ds.attrs["experiment"]] if need <= have]
