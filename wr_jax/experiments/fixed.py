"""Boundary condition I (paper §V-A): torso fixed at a height; lift, thrust, power, roll and pitch
moment.

Each step contributes with a weight w in [0, 1]: the fraction of the step that lies inside the
averaging window [t0, t1) of whole crank cycles, so means are over exactly
``average_cycles`` periods even when the period is not a multiple of the time step.
"""

from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import yaml

from wr_jax.experiments import Figure, common, declare, text

OUTCOMES = None

VARIABLES = {
    "lift": ("N", "mean total vertical water force over whole crank cycles"),
    "thrust": ("N", "mean total forward (+x) water force"),
    "lift_max": ("N", "cycle maximum of the total lift"),
    "lift_min": ("N", "cycle minimum of the total lift"),
    "leg_lift": ("N", "mean vertical water force on each leg"),
    "tracking_error_rms": common.VARIABLES["tracking_error_rms"],
    "tracking_error_max": ("1", "largest relative crank-speed error in the averaging window"),
    "motor_power": ("W", "mean mechanical power of each motor"),
    "roll_moment": ("N m", "mean water moment about the COM's roll (x) axis"),
    "roll_moment_max": ("N m", "largest |water roll moment| in the averaging window"),
    "roll_moment_abs_mean": ("N m", "mean |water roll moment|"),
    "pitch_moment": ("N m", "mean water moment about the COM's pitch (y) axis, nose up positive"),
    "pitch_moment_max": ("N m", "cycle maximum of the water pitch moment (nose up)"),
    "pitch_moment_min": ("N m", "cycle minimum of the water pitch moment (nose up)"),
    "side_lift_max": ("N", "cycle maximum of each side's (two legs') vertical water force"),
    "side_lift_min": ("N", "cycle minimum of each side's vertical water force"),
    "leg_lift_max": ("N", "cycle maximum of each leg's vertical water force"),
    "leg_lift_min": ("N", "cycle minimum of each leg's vertical water force"),
    "loop_gap_max": common.VARIABLES["loop_gap_max"],
    "valid": common.VARIABLES["valid"],
    "reason": common.VARIABLES["reason"],
}


class FixedStats(NamedTuple):
    lift: jax.Array  # sum of w * total vertical water force
    thrust: jax.Array
    leg_lift: jax.Array  # (4,)
    lift_max: jax.Array
    lift_min: jax.Array
    track_max: jax.Array
    power: jax.Array  # (2,) sum of w * tau * omega
    roll_moment: jax.Array
    roll_moment_max: jax.Array
    roll_moment_abs: jax.Array
    pitch_moment: jax.Array
    pitch_moment_max: jax.Array
    pitch_moment_min: jax.Array
    side_max: jax.Array  # (2,) left, right
    side_min: jax.Array
    leg_max: jax.Array  # (4,)
    leg_min: jax.Array
    health: common.Health  # tracking over the window, loop gap over the whole run


def init(dtype) -> FixedStats:
    z = jnp.zeros((), dtype)
    return FixedStats(
        lift=z,
        thrust=z,
        leg_lift=jnp.zeros(4, dtype),
        lift_max=jnp.full((), -jnp.inf, dtype),
        lift_min=jnp.full((), jnp.inf, dtype),
        track_max=z,
        power=jnp.zeros(2, dtype),
        roll_moment=z,
        roll_moment_max=z,
        roll_moment_abs=z,
        pitch_moment=z,
        pitch_moment_max=jnp.full((), -jnp.inf, dtype),
        pitch_moment_min=jnp.full((), jnp.inf, dtype),
        side_max=jnp.full(2, -jnp.inf, dtype),
        side_min=jnp.full(2, jnp.inf, dtype),
        leg_max=jnp.full(4, -jnp.inf, dtype),
        leg_min=jnp.full(4, jnp.inf, dtype),
        health=common.health_init(dtype),
    )


def window(params):
    """Start and end (s) of the averaging window: whole crank cycles after the warm-up."""
    t0 = params.warmup_cycles / params.frequency
    return t0, t0 + params.average_cycles / params.frequency


def horizon(params):
    """Simulated time (s) a run needs."""
    return window(params)[1]


def done(stats: FixedStats, t, params):
    """The run ends with the averaging window."""
    return t >= window(params)[1]


def update(stats: FixedStats, out, t, dt, params, state_ok) -> FixedStats:
    """Fold the signals of the step [t, t + dt) (a ``signals.StepOut``) into the statistics."""
    t0, t1 = window(params)
    w = jnp.clip(jnp.minimum(t + dt, t1) - jnp.maximum(t, t0), 0.0, dt) / dt
    leg_lift = out.pad_force[:, 2]
    lift = jnp.sum(leg_lift)
    side = jnp.stack([leg_lift[0] + leg_lift[2], leg_lift[1] + leg_lift[3]])  # left, right
    inside = w > 0
    rel = common.speed_error(out)
    finite = state_ok & jnp.isfinite(out.pad_force).all() & jnp.isfinite(out.torque).all()
    return FixedStats(
        lift=stats.lift + w * lift,
        thrust=stats.thrust + w * jnp.sum(out.pad_force[:, 0]),
        leg_lift=stats.leg_lift + w * leg_lift,
        lift_max=jnp.where(inside, jnp.maximum(stats.lift_max, lift), stats.lift_max),
        lift_min=jnp.where(inside, jnp.minimum(stats.lift_min, lift), stats.lift_min),
        track_max=jnp.where(
            inside, jnp.maximum(stats.track_max, jnp.max(jnp.abs(rel))), stats.track_max
        ),
        power=stats.power + w * out.torque * out.shaft_vel,
        roll_moment=stats.roll_moment + w * out.roll_moment,
        roll_moment_max=jnp.where(
            inside,
            jnp.maximum(stats.roll_moment_max, jnp.abs(out.roll_moment)),
            stats.roll_moment_max,
        ),
        roll_moment_abs=stats.roll_moment_abs + w * jnp.abs(out.roll_moment),
        pitch_moment=stats.pitch_moment + w * out.pitch_moment,
        pitch_moment_max=jnp.where(
            inside, jnp.maximum(stats.pitch_moment_max, out.pitch_moment), stats.pitch_moment_max
        ),
        pitch_moment_min=jnp.where(
            inside, jnp.minimum(stats.pitch_moment_min, out.pitch_moment), stats.pitch_moment_min
        ),
        side_max=jnp.where(inside, jnp.maximum(stats.side_max, side), stats.side_max),
        side_min=jnp.where(inside, jnp.minimum(stats.side_min, side), stats.side_min),
        leg_max=jnp.where(inside, jnp.maximum(stats.leg_max, leg_lift), stats.leg_max),
        leg_min=jnp.where(inside, jnp.minimum(stats.leg_min, leg_lift), stats.leg_min),
        health=common.health_update(stats.health, out, w, finite),
    )


def finalize(stats: FixedStats, params) -> dict[str, jax.Array]:
    """Means and extrema of a finished run, with ``valid`` and ``reason``; NaN where invalid."""
    wsum = jnp.maximum(stats.health.weight, 1e-30)
    health = common.health_values(stats.health, params, stats.lift.dtype)
    physics = common.masked(
        {
            "lift": stats.lift / wsum,
            "thrust": stats.thrust / wsum,
            "leg_lift": stats.leg_lift / wsum,
            "lift_max": stats.lift_max,
            "lift_min": stats.lift_min,
            "motor_power": stats.power / wsum,
            "roll_moment": stats.roll_moment / wsum,
            "roll_moment_max": stats.roll_moment_max,
            "roll_moment_abs_mean": stats.roll_moment_abs / wsum,
            "pitch_moment": stats.pitch_moment / wsum,
            "pitch_moment_max": stats.pitch_moment_max,
            "pitch_moment_min": stats.pitch_moment_min,
            "side_lift_max": stats.side_max,
            "side_lift_min": stats.side_min,
            "leg_lift_max": stats.leg_max,
            "leg_lift_min": stats.leg_min,
        },
        health["valid"],
    )
    nan = jnp.asarray(jnp.nan, stats.lift.dtype)
    tracking_max = jnp.where(stats.health.finite, stats.track_max, nan)
    return {
        **physics,
        "tracking_error_rms": health["tracking_error_rms"],
        "tracking_error_max": tracking_max,
        "loop_gap_max": health["loop_gap_max"],
        "valid": health["valid"],
        "reason": health["reason"],
    }


def derivative_values(out: dict) -> dict:
    """The statistics the sensitivity study differentiates, from a run's results."""
    power = jnp.sum(out["motor_power"])
    return {
        "lift": out["lift"],
        "thrust": out["thrust"],
        "power": power,
        "lift_per_watt": out["lift"] / power,
    }


def first_crossing(f, best, weight: float) -> float:
    """Lowest ``f`` (linear between samples) at which ``best`` reaches ``weight``; f[0] if it starts
    above, NaN if never."""
    for i in range(len(f)):
        if best[i] >= weight:
            if i == 0:
                return float(f[0])
            return float(
                f[i - 1] + (weight - best[i - 1]) * (f[i] - f[i - 1]) / (best[i] - best[i - 1])
            )
    return math.nan


def best_lift_frequency(rigid, weight: float) -> float:
    """Lowest frequency (Hz, linear between swept ones) at which the best height carries the
    weight."""
    return first_crossing(rigid["frequency"].values, rigid.max("height").values, weight)


def weight_text(ds) -> str:
    """The weight the lift is compared with, and the masses behind it (from the run's config)."""
    w = ds["weight"] if "weight" in ds else None
    if w is not None and w.ndim:  # a swept mass or gravity: each point's own weight
        return (
            f"each point's own, {float(w.min()):.4g}-{float(w.max()):.4g} N over the swept "
            f"{', '.join(str(w[d].attrs.get('key', d)) for d in w.dims)}, (robot.mass + "
            "robot.tail.mass) x water.gravity (each line above with its own values' weight)"
        )
    cfg = yaml.safe_load(ds.attrs.get("config", "")) or {}
    robot, g = cfg.get("robot", {}), cfg.get("water", {}).get("gravity")
    if "mass" not in robot or g is None:
        return f"{text.weight_at_first(ds):.4g} N"
    tail = robot.get("tail", {}).get("mass", 0.0)
    return (
        f"{text.weight_at_first(ds):.4g} N = (robot.mass {robot['mass'] * 1e3:.4g} g + "
        f"robot.tail.mass {tail * 1e3:.4g} g) x water.gravity {g:g} m/s^2"
    )


def summary(ds) -> list[str]:
    """The best height at each frequency and the lowest frequency that carries the weight (a map
    over frequency and height), or the lift's range; a line for each footpad and each value of
    any other swept axis (``text.lines_over``: past a few, ranges over them); then the weight."""
    lines = []
    lift_map = {"frequency", "height"} <= set(ds.dims)
    sels, ranged = text.lines_over(ds["lift"], {"frequency", "height"} if lift_map else set())
    for at in sels:
        head = f"{text.at_label(ds, at)}: " if at else ""
        lift = ds["lift"].sel(at)
        if lift_map:
            lines.append(head + _map_line(ds, lift, at, ranged))
        else:  # a single point, or axes without the lift map's two: the range over every run
            v = lift.values
            span = (
                f"{np.nanmin(v):.4g}-{np.nanmax(v):.4g} N over {v.size} runs"
                if v.size > 1
                else f"{v.ravel()[0]:.4g} N"
            )
            lines.append(head + (f"lift {span}" if np.isfinite(v).any() else "no valid run"))
    return [*lines, f"weight compared with: {weight_text(ds)}"]


def _map_line(ds, lift, at: dict, ranged: list[str]) -> str:
    """A lift map's line: best heights and where the weight is carried, at one selection, or as
    ranges over the ``ranged`` dims."""

    def crossing(f_min: float, f_lo: float) -> str:
        if f_min != f_min:
            return "never carries the weight"
        return (
            "carries the weight at every swept frequency"
            if f_min <= f_lo
            else f"carries the weight from {f_min:.2f} Hz"
        )

    f_lo = float(lift["frequency"].min())
    if not ranged:
        best = lift.idxmax("height")
        return (
            "best height "
            + text.series(best["frequency"].values, best.values * 1e3, "mm")
            + f"; {crossing(best_lift_frequency(lift, text.weight_at(ds, at)), f_lo)}"
        )
    cases = [
        dict(zip(ranged, c, strict=True))
        for c in itertools.product(*(ds[d].values.tolist() for d in ranged))
    ]
    f_min = np.array(
        [best_lift_frequency(lift.sel(c), text.weight_at(ds, {**at, **c})) for c in cases]
    )
    best = lift.idxmax("height").values * 1e3
    ok = np.isfinite(f_min)
    carried = (
        "never carries the weight"
        if not ok.any()
        else f"carries the weight from {np.min(f_min[ok]):.2f}-{np.max(f_min[ok]):.2f} Hz"
        + (f" (never at {(~ok).sum()} of them)" if not ok.all() else "")
    )
    return (
        f"best height {np.nanmin(best):.0f}-{np.nanmax(best):.0f} mm; {carried}"
        + text.ranged_note(ds, ranged)
    )


FIXED = declare(
    globals(),
    name="fixed",
    figures=(
        Figure("lift_map.png", "lift_map", frozenset({"height"})),
        Figure("lift_samples.png", "lift_samples", frozenset({"sample"})),
        Figure(
            "sensitivity_map.png",
            "sensitivity_map",
            frozenset({"frequency", "height", "derivatives"}),
        ),
    ),
    views=("lift", "height", "lift", "height", "frequency"),
    slow=10.0,  # crank cycles last ~0.1 s
    derivatives={
        "lift": ("N", "mean total lift"),
        "thrust": ("N", "mean total thrust"),
        "power": ("W", "mean mechanical power of both motors"),
        "lift_per_watt": ("N/W", "lift / power"),
    },
    derivative_values=derivative_values,
    summary=summary,
)
