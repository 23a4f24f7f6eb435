"""The roll-stability boundary of paper §VI: f_max from the fixed base, then the pendulum.

For each running frequency the fixed-base sweep (torso at ``roll.pivot_height``, the paper's
50 mm pivot, pace gait: the worst case) gives f_max = |f_lift,max| + |f_lift,min|, from the
total lift of four legs (``roll.f_max_source: total``, the paper's Fig. 4 quantity) or from one
side's two legs (``side``).  The pendulum's roll frequency (Hz) is then compared with the
running frequency (Hz): the boundary is the inertia at which they are equal.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from . import config as config_mod
from . import engine, grid, pendulum
from .config import GAITS, Config


def f_max(cfg: Config, frequencies) -> np.ndarray:
    """f_max (N) at each running frequency from a fixed-base sweep at the pivot height."""
    fixed = config_mod.with_overrides(
        cfg, {"experiment": "fixed", "run.height": cfg.roll.pivot_height, "gait.front_rear_phase": GAITS["pace"]}
    ).model_copy(update={"sweep": {"frequency": [float(f) for f in frequencies]}})
    flat, _ = engine.run(fixed, grid.axes(fixed), quiet=True)
    if cfg.roll.f_max_source == "total":
        return np.abs(flat["lift_max"]) + np.abs(flat["lift_min"])
    both = np.abs(flat["side_lift_max"]) + np.abs(flat["side_lift_min"])
    return both.max(axis=1)


def pendulum_dataset(cfg: Config, frequencies) -> xr.Dataset:
    """f_max, the minimum inertia and the Fig. 9 curves (roll frequency vs inertia) per frequency."""
    frequencies = np.asarray(frequencies, float)
    fm = f_max(cfg, frequencies)
    w_a = cfg.robot.leg_width
    theta_max = math.radians(cfg.roll.theta_max)
    lo, hi = cfg.roll.inertia_range
    inertia = np.geomspace(lo, hi, 61)
    curves = np.asarray(pendulum.pendulum_frequency(inertia[None, :], fm[:, None], w_a, cfg.roll.l0, theta_max))
    i_min = np.asarray(pendulum.minimum_inertia(frequencies, fm, w_a, cfg.roll.l0, theta_max))
    return xr.Dataset(
        {
            "f_max": ("frequency", fm, {"units": "N",
                                        "long_name": f"|f_lift,max| + |f_lift,min| ({cfg.roll.f_max_source})"}),
            "min_inertia": ("frequency", i_min, {"units": "kg m^2",
                                                 "long_name": "smallest roll inertia with pendulum roll frequency "
                                                              "below the running frequency"}),
            "pendulum_frequency": (("frequency", "pendulum_inertia"), curves,
                                   {"units": "Hz", "long_name": "eq. 15 roll frequency"}),
        },
        coords={"frequency": ("frequency", frequencies, {"units": "Hz"}),
                "pendulum_inertia": ("pendulum_inertia", inertia, {"units": "kg m^2"})},
    )
