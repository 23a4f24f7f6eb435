"""Boundary condition I (paper §V-A): torso fixed at a height; lift, thrust, power, roll and pitch moment.

Each step contributes with a weight w in [0, 1]: the fraction of the step that lies inside the
averaging window [t0, t1) of whole crank cycles, so means are over exactly
``average_cycles`` periods even when the period is not a multiple of the time step.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from . import common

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
        lift=z, thrust=z, leg_lift=jnp.zeros(4, dtype), lift_max=jnp.full((), -jnp.inf, dtype),
        lift_min=jnp.full((), jnp.inf, dtype), track_max=z, power=jnp.zeros(2, dtype), roll_moment=z,
        roll_moment_max=z, roll_moment_abs=z, pitch_moment=z, pitch_moment_max=jnp.full((), -jnp.inf, dtype),
        pitch_moment_min=jnp.full((), jnp.inf, dtype), side_max=jnp.full(2, -jnp.inf, dtype),
        side_min=jnp.full(2, jnp.inf, dtype), leg_max=jnp.full(4, -jnp.inf, dtype),
        leg_min=jnp.full(4, jnp.inf, dtype), health=common.health_init(dtype),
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
        track_max=jnp.where(inside, jnp.maximum(stats.track_max, jnp.max(jnp.abs(rel))), stats.track_max),
        power=stats.power + w * out.torque * out.shaft_vel,
        roll_moment=stats.roll_moment + w * out.roll_moment,
        roll_moment_max=jnp.where(
            inside, jnp.maximum(stats.roll_moment_max, jnp.abs(out.roll_moment)), stats.roll_moment_max
        ),
        roll_moment_abs=stats.roll_moment_abs + w * jnp.abs(out.roll_moment),
        pitch_moment=stats.pitch_moment + w * out.pitch_moment,
        pitch_moment_max=jnp.where(inside, jnp.maximum(stats.pitch_moment_max, out.pitch_moment),
                                   stats.pitch_moment_max),
        pitch_moment_min=jnp.where(inside, jnp.minimum(stats.pitch_moment_min, out.pitch_moment),
                                   stats.pitch_moment_min),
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
    physics = common.masked({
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
    }, health["valid"])
    nan = jnp.asarray(jnp.nan, stats.lift.dtype)
    tracking_max = jnp.where(stats.health.finite, stats.track_max, nan)
    return {**physics, "tracking_error_rms": health["tracking_error_rms"], "tracking_error_max": tracking_max,
            "loop_gap_max": health["loop_gap_max"], "valid": health["valid"], "reason": health["reason"]}
