"""Running statistics carried through the simulation loop (no trajectories on the sweep path).

Each step contributes with a weight w in [0, 1]: the fraction of the step that lies inside the
averaging window [t0, t1) of whole crank cycles, so means are over exactly
``average_cycles`` periods even when the period is not a multiple of the time step.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

# Reason codes of an invalid run, in order of precedence.
OK, NONFINITE, LOOP_GAP, TRACKING = 0, 1, 2, 3
REASONS = {OK: "ok", NONFINITE: "non-finite state", LOOP_GAP: "loop gap over limit", TRACKING: "crank tracking lost"}


VARIABLES = {
    "lift": ("N", "mean total vertical water force over whole crank cycles"),
    "thrust": ("N", "mean total forward (+x) water force"),
    "lift_max": ("N", "cycle maximum of the total lift"),
    "lift_min": ("N", "cycle minimum of the total lift"),
    "leg_lift": ("N", "mean vertical water force on each leg"),
    "tracking_error_rms": ("1", "RMS crank-speed error relative to the commanded speed (worse motor)"),
    "tracking_error_max": ("1", "largest relative crank-speed error in the averaging window"),
    "motor_power": ("W", "mean mechanical power of each motor"),
    "roll_moment": ("N m", "mean water moment about the COM's roll (x) axis"),
    "roll_moment_max": ("N m", "largest |water roll moment| in the averaging window"),
    "roll_moment_abs_mean": ("N m", "mean |water roll moment|"),
    "side_lift_max": ("N", "cycle maximum of each side's (two legs') vertical water force"),
    "side_lift_min": ("N", "cycle minimum of each side's vertical water force"),
    "loop_gap_max": ("m", "largest loop-closure gap over the whole run"),
    "valid": ("1", "run finished finite, loops closed and cranks tracked within limits"),
    "reason": ("1", "0 ok, 1 non-finite state, 2 loop gap over limit, 3 crank tracking lost"),
}


class Acc(NamedTuple):
    weight: jax.Array
    lift: jax.Array  # sum of w * total vertical water force
    thrust: jax.Array
    leg_lift: jax.Array  # (4,)
    lift_max: jax.Array
    lift_min: jax.Array
    track_sq: jax.Array  # (2,) sum of w * (relative speed error)^2
    track_max: jax.Array
    power: jax.Array  # (2,) sum of w * tau * omega
    roll_moment: jax.Array
    roll_moment_max: jax.Array
    roll_moment_abs: jax.Array
    side_max: jax.Array  # (2,) left, right
    side_min: jax.Array
    loop_gap_max: jax.Array  # over the whole run, warm-up included
    finite: jax.Array


def init(dtype) -> Acc:
    z = jnp.zeros((), dtype)
    return Acc(
        weight=z, lift=z, thrust=z, leg_lift=jnp.zeros(4, dtype), lift_max=jnp.full((), -jnp.inf, dtype),
        lift_min=jnp.full((), jnp.inf, dtype), track_sq=jnp.zeros(2, dtype), track_max=z,
        power=jnp.zeros(2, dtype), roll_moment=z, roll_moment_max=z, roll_moment_abs=z,
        side_max=jnp.full(2, -jnp.inf, dtype), side_min=jnp.full(2, jnp.inf, dtype), loop_gap_max=z,
        finite=jnp.array(True),
    )


def speed_error(out):
    """(2,) crank-speed error of each motor relative to its command (shared by all experiments)."""
    return (out.shaft_vel - out.omega_ref) / jnp.abs(out.omega_ref)


def window(params):
    """Start and end (s) of the averaging window: whole crank cycles after the warm-up."""
    t0 = params.warmup_cycles / params.frequency
    return t0, t0 + params.average_cycles / params.frequency


def horizon(params):
    """Simulated time (s) a run needs."""
    return window(params)[1]


def done(acc: Acc, t, params):
    """The run ends with the averaging window."""
    return t >= window(params)[1]


def update(acc: Acc, out, t, dt, params, state_ok) -> Acc:
    """Fold the signals of the step [t, t + dt) (a ``rollout.StepOut``) into the statistics."""
    t0, t1 = window(params)
    w = jnp.clip(jnp.minimum(t + dt, t1) - jnp.maximum(t, t0), 0.0, dt) / dt
    leg_lift = out.pad_force[:, 2]
    lift = jnp.sum(leg_lift)
    side = jnp.stack([leg_lift[0] + leg_lift[2], leg_lift[1] + leg_lift[3]])  # left, right
    inside = w > 0
    rel = speed_error(out)
    finite = state_ok & jnp.isfinite(out.pad_force).all() & jnp.isfinite(out.torque).all()
    return Acc(
        weight=acc.weight + w,
        lift=acc.lift + w * lift,
        thrust=acc.thrust + w * jnp.sum(out.pad_force[:, 0]),
        leg_lift=acc.leg_lift + w * leg_lift,
        lift_max=jnp.where(inside, jnp.maximum(acc.lift_max, lift), acc.lift_max),
        lift_min=jnp.where(inside, jnp.minimum(acc.lift_min, lift), acc.lift_min),
        track_sq=acc.track_sq + w * rel**2,
        track_max=jnp.where(inside, jnp.maximum(acc.track_max, jnp.max(jnp.abs(rel))), acc.track_max),
        power=acc.power + w * out.torque * out.shaft_vel,
        roll_moment=acc.roll_moment + w * out.roll_moment,
        roll_moment_max=jnp.where(
            inside, jnp.maximum(acc.roll_moment_max, jnp.abs(out.roll_moment)), acc.roll_moment_max
        ),
        roll_moment_abs=acc.roll_moment_abs + w * jnp.abs(out.roll_moment),
        side_max=jnp.where(inside, jnp.maximum(acc.side_max, side), acc.side_max),
        side_min=jnp.where(inside, jnp.minimum(acc.side_min, side), acc.side_min),
        loop_gap_max=jnp.maximum(acc.loop_gap_max, jnp.max(out.loop_gap)),
        finite=acc.finite & finite,
    )


def finalize(acc: Acc, params) -> dict[str, jax.Array]:
    """Means and extrema of a finished run, with ``valid`` and ``reason``; NaN where invalid."""
    wsum = jnp.maximum(acc.weight, 1e-30)
    tracking_rms = jnp.sqrt(jnp.max(acc.track_sq) / wsum)
    reason = jnp.where(
        ~acc.finite,
        NONFINITE,
        jnp.where(
            acc.loop_gap_max > params.max_loop_gap,
            LOOP_GAP,
            jnp.where(tracking_rms > params.max_tracking_error, TRACKING, OK),
        ),
    ).astype(jnp.int32)
    valid = reason == OK
    physics = {
        "lift": acc.lift / wsum,
        "thrust": acc.thrust / wsum,
        "leg_lift": acc.leg_lift / wsum,
        "lift_max": acc.lift_max,
        "lift_min": acc.lift_min,
        "motor_power": acc.power / wsum,
        "roll_moment": acc.roll_moment / wsum,
        "roll_moment_max": acc.roll_moment_max,
        "roll_moment_abs_mean": acc.roll_moment_abs / wsum,
        "side_lift_max": acc.side_max,
        "side_lift_min": acc.side_min,
    }
    nan = jnp.asarray(jnp.nan, acc.lift.dtype)
    values = {k: jnp.where(valid, v, nan) for k, v in physics.items()}
    # The diagnostics that say why a run is invalid stay visible (NaN only if non-finite).
    values["tracking_error_rms"] = jnp.where(acc.finite, tracking_rms, nan)
    values["tracking_error_max"] = jnp.where(acc.finite, acc.track_max, nan)
    values["loop_gap_max"] = jnp.where(acc.finite, acc.loop_gap_max, nan)
    values["valid"] = valid
    values["reason"] = reason
    return values
