"""The roll-stability boundary of paper §VI: f_max from the fixed base, then the pendulum.

For each running frequency the fixed-base sweep (torso at ``roll.pivot_height``, the paper's
50 mm pivot, pace gait: the worst case) gives f_max = |f_lift,max| + |f_lift,min|, from the
total lift of four legs (``roll.f_max_source: total``, the paper's Fig. 4 quantity), from one
side's two legs (``side``) or from one leg (``leg``).  The pendulum's roll frequency (Hz) is then
compared with the running frequency (Hz): the boundary is the inertia at which they are equal.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from wr_jax import config as config_mod
from wr_jax.config import GAITS, Config, grid
from wr_jax.engine import runner
from wr_jax.physics import pendulum


def fixed_base_config(cfg: Config, frequencies) -> Config:
    """The fixed-base sweep behind f_max: pivot height, pace gait, the running frequencies."""
    return config_mod.with_overrides(
        cfg,
        {
            "experiment": "fixed",
            "run.height": cfg.roll.pivot_height,
            "gait.front_rear_phase": GAITS["pace"],
        },
    ).model_copy(update={"sweep": {"frequency": [float(f) for f in frequencies]}})


def _fixed_base(cfg: Config, frequencies) -> dict[str, np.ndarray]:
    """Fixed-base statistics at the pivot height, pace gait, at each running frequency."""
    fixed = fixed_base_config(cfg, frequencies)
    flat, _ = runner.run(fixed, grid.axes(fixed), quiet=True)
    return flat


# (variable of the peak lift, of the pull-out minimum) for each source of f_max.
_SOURCES = {
    "total": ("lift_max", "lift_min"),
    "side": ("side_lift_max", "side_lift_min"),
    "leg": ("leg_lift_max", "leg_lift_min"),
}


def f_max_readings(flat: dict[str, np.ndarray]) -> dict[tuple[str, bool], np.ndarray]:
    """f_max (N) per running frequency for each (source, with the pull-out term) reading.

    total: the four legs' lift; side: the larger side's two legs; leg: the largest single leg.
    With the pull-out term f_max = |f_lift,max| + |f_lift,min| (the paper's definition), else
    |f_lift,max|.
    """
    out = {}
    for source, (hi, lo) in _SOURCES.items():
        peak, pull = np.abs(flat[hi]), np.abs(flat[lo])
        for with_pull in (True, False):
            value = peak + pull if with_pull else peak
            out[source, with_pull] = value.max(axis=1) if value.ndim > 1 else value
    return out


def f_max(cfg: Config, frequencies) -> np.ndarray:
    """f_max (N) at each running frequency from a fixed-base sweep at the pivot height."""
    return f_max_readings(_fixed_base(cfg, frequencies))[cfg.roll.f_max_source, True]


def pendulum_dataset(cfg: Config, frequencies) -> xr.Dataset:
    """f_max, the minimum inertia and the Fig. 9 curves (roll frequency vs inertia) per
    frequency."""
    frequencies = np.asarray(frequencies, float)
    readings = f_max_readings(_fixed_base(cfg, frequencies))
    fm = readings[cfg.roll.f_max_source, True]
    w_a = cfg.robot.leg_width
    theta_max = math.radians(cfg.roll.theta_max)
    lo, hi = cfg.roll.inertia_range
    inertia = np.geomspace(lo, hi, 61)
    curves = np.asarray(
        pendulum.pendulum_frequency(inertia[None, :], fm[:, None], w_a, cfg.roll.l0, theta_max)
    )
    i_min = np.asarray(pendulum.minimum_inertia(frequencies, fm, w_a, cfg.roll.l0, theta_max))
    # The candidate readings of §VI: f_max from four legs, a side or a leg, with or without the
    # pull-out term; the roll frequency in Hz or in rad/s against the running frequency in Hz
    # (rad/s: omega_roll = 2 pi f_roll < f_run, i.e. I_min (2 pi)^2 times larger).
    labels = [f"{src}{' + pull-out' if pull else ''}" for src, pull in readings]
    table = np.stack(
        [
            np.stack(
                [
                    np.asarray(
                        pendulum.minimum_inertia(frequencies, v, w_a, cfg.roll.l0, theta_max)
                    )
                    * scale
                    for scale in (1.0, (2 * np.pi) ** 2)
                ]
            )
            for v in readings.values()
        ]
    )
    return xr.Dataset(
        {
            "f_max_reading": (
                ("reading", "frequency"),
                np.stack(list(readings.values())),
                {
                    "units": "N",
                    "long_name": "f_max of each reading (fixed base, pivot height, pace)",
                },
            ),
            "min_inertia_reading": (
                ("reading", "roll_unit", "frequency"),
                table,
                {"units": "kg m^2", "long_name": "pendulum minimum roll inertia of each reading"},
            ),
            "f_max": (
                "frequency",
                fm,
                {
                    "units": "N",
                    "long_name": f"|f_lift,max| + |f_lift,min| ({cfg.roll.f_max_source})",
                },
            ),
            "min_inertia": (
                "frequency",
                i_min,
                {
                    "units": "kg m^2",
                    "long_name": "smallest roll inertia with pendulum roll frequency "
                    "below the running frequency",
                },
            ),
            "pendulum_frequency": (
                ("frequency", "pendulum_inertia"),
                curves,
                {"units": "Hz", "long_name": "eq. 15 roll frequency"},
            ),
        },
        coords={
            "frequency": ("frequency", frequencies, {"units": "Hz"}),
            "pendulum_inertia": ("pendulum_inertia", inertia, {"units": "kg m^2"}),
            "reading": ("reading", labels),
            "roll_unit": ("roll_unit", ["Hz", "rad/s"]),
        },
    )
