"""What every experiment's statistics share: crank tracking, the loop gap and the validity rule.

A run is **valid** when it stayed finite, its loops stayed closed (largest gap at most
``limits.max_loop_gap``) and its cranks tracked their command (RMS relative speed error of the
worse motor at most ``limits.max_tracking_error``); ``reason`` says which test failed first.
The rule is the same for every experiment; an invalid run's physical results are NaN, its
diagnostics (tracking error, loop gap) stay visible.

A free body **sank** (:func:`sank`, the one sink rule of the vertical, roll, pitch and free
experiments) when its hull's immersed volume displaces the robot's mass, rho V >= m: buoyancy
alone then carries the weight, so the body floats on its hull instead of running on its legs.
For a level hull that is a draft of m / (rho L W), 3.25 mm for Table I's robot; a hull that only
touches the water (a splash, a cycle's low point) has not sunk.  :class:`HullStats` records how
close the hull came to the water and how long it was in it.

A run that ends upright and afloat has not necessarily run on its legs: :func:`on_hull` is the
vertical experiment's dry-hull rule for "settled" applied to the end of a pitch, roll or free
run, whose outcome is then "on its hull" rather than steady.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

# Reason codes of an invalid run, in order of precedence.
OK, NONFINITE, LOOP_GAP, TRACKING = 0, 1, 2, 3
REASONS = {
    OK: "ok",
    NONFINITE: "non-finite state",
    LOOP_GAP: "loop gap over limit",
    TRACKING: "crank tracking lost",
}

VARIABLES = {
    "tracking_error_rms": (
        "1",
        "RMS crank-speed error relative to the commanded speed (worse motor)",
    ),
    "loop_gap_max": ("m", "largest loop-closure gap over the whole run"),
    "valid": ("1", "run finished finite, loops closed and cranks tracked within limits"),
    "reason": ("1", "0 ok, 1 non-finite state, 2 loop gap over limit, 3 crank tracking lost"),
}

HULL_VARIABLES = {
    "hull_clearance_min": (
        "m",
        "lowest height of the hull's underside (its lowest corner) above the surface over "
        "the run; negative: the hull was in the water",
    ),
    "hull_wet_time": ("s", "time the hull's underside was in the water"),
    "hull_last_wet": (
        "s",
        "end of the last step with the hull's underside in the water (NaN: never)",
    ),
    "hull_force_max": ("N", "largest upward water force on the hull (buoyancy and drag)"),
    "hull_volume_max": (
        "m^3",
        "largest immersed hull volume; the run sank where it reached the robot's "
        "displacement m / rho",
    ),
}

# The free bodies' (vertical, roll, pitch) last variables, after their own: the run's health,
# its end and the hull.
FREE_BODY_VARIABLES = {
    "tracking_error_rms": (
        "1",
        "RMS crank-speed error relative to the command (worse motor), whole run",
    ),
    "loop_gap_max": VARIABLES["loop_gap_max"],
    "sim_time": ("s", "simulated time when the run ended"),
    **HULL_VARIABLES,
    "valid": VARIABLES["valid"],
    "reason": VARIABLES["reason"],
}


def afloat(volume, density, mass):
    """The sink rule (module docstring) on its numbers: the immersed ``volume`` displaces
    ``mass``."""
    return volume * density >= mass


def sank(out, params):
    """The sink rule at one step (a ``signals.StepOut``) of a run with ``params``."""
    return afloat(out.hull_volume, params.density, params.mass)


def on_hull(hull: HullStats, t_end, params):
    """Whether a run that reached its end upright rode on its hull: its underside was in the
    water within the last ``vertical.settle_cycles`` + 1 crank cycles of the run, the cycles whose
    means the vertical experiment's "settled" asks to be dry (``vertical.observe``)."""
    window = (params.settle_cycles + 1.0) / params.frequency
    return hull.last_wet >= t_end - window


def hull_wet(out):
    """Whether the hull's underside is in the water at this step."""
    return out.hull_clearance < 0.0


class HullStats(NamedTuple):
    clearance_min: jax.Array
    wet_time: jax.Array
    last_wet: jax.Array
    force_max: jax.Array
    volume_max: jax.Array


def hull_init(dtype) -> HullStats:
    z = jnp.zeros((), dtype)
    return HullStats(jnp.full((), jnp.inf, dtype), z, jnp.full((), jnp.nan, dtype), z, z)


def hull_update(h: HullStats, out, t, dt) -> HullStats:
    """Fold the step [t, t + dt)."""
    wet = hull_wet(out)
    return HullStats(
        jnp.minimum(h.clearance_min, out.hull_clearance),
        h.wet_time + dt * wet,
        jnp.where(wet, t + dt, h.last_wet),
        jnp.maximum(h.force_max, out.hull_force[2]),
        jnp.maximum(h.volume_max, out.hull_volume),
    )


def hull_values(h: HullStats) -> dict[str, jax.Array]:
    return {
        "hull_clearance_min": h.clearance_min,
        "hull_wet_time": h.wet_time,
        "hull_last_wet": h.last_wet,
        "hull_force_max": h.force_max,
        "hull_volume_max": h.volume_max,
    }


class Health(NamedTuple):
    """Running checks of one simulation: tracking error, loop gap, finiteness."""

    track_sq: jax.Array  # (2,) sum of w * (relative speed error)^2
    weight: jax.Array  # sum of w
    loop_gap_max: jax.Array  # over the whole run, warm-up included
    finite: jax.Array


def speed_error(out):
    """(2,) crank-speed error of each motor relative to its command."""
    return (out.shaft_vel - out.omega_ref) / jnp.abs(out.omega_ref)


def health_init(dtype) -> Health:
    z = jnp.zeros((), dtype)
    return Health(track_sq=jnp.zeros(2, dtype), weight=z, loop_gap_max=z, finite=jnp.array(True))


def health_update(h: Health, out, w, finite) -> Health:
    """Fold one step: tracking weighted by ``w`` (the step's share of the window), loop gap
    always."""
    return Health(
        track_sq=h.track_sq + w * speed_error(out) ** 2,
        weight=h.weight + w,
        loop_gap_max=jnp.maximum(h.loop_gap_max, jnp.max(out.loop_gap)),
        finite=h.finite & finite,
    )


def tracking_rms(h: Health):
    """RMS relative crank-speed error of the worse motor."""
    return jnp.sqrt(jnp.max(h.track_sq) / jnp.maximum(h.weight, 1e-30))


def reason(h: Health, params):
    """The validity rule: first failed test of non-finite, loop gap, tracking; OK otherwise."""
    return jnp.where(
        ~h.finite,
        NONFINITE,
        jnp.where(
            h.loop_gap_max > params.max_loop_gap,
            LOOP_GAP,
            jnp.where(tracking_rms(h) > params.max_tracking_error, TRACKING, OK),
        ),
    ).astype(jnp.int32)


def health_values(h: Health, params, dtype) -> dict[str, jax.Array]:
    """``valid``, ``reason`` and the diagnostics (NaN only when the state went non-finite)."""
    code = reason(h, params)
    nan = jnp.asarray(jnp.nan, dtype)
    return {
        "tracking_error_rms": jnp.where(h.finite, tracking_rms(h), nan),
        "loop_gap_max": jnp.where(h.finite, h.loop_gap_max, nan),
        "valid": code == OK,
        "reason": code,
    }


def free_body_values(health: dict, t_end, hull: HullStats) -> dict[str, jax.Array]:
    """A free body's results of ``FREE_BODY_VARIABLES``, in its order (``health_values``' health)
    last."""
    return {
        "tracking_error_rms": health["tracking_error_rms"],
        "loop_gap_max": health["loop_gap_max"],
        "sim_time": t_end,
        **hull_values(hull),
        "valid": health["valid"],
        "reason": health["reason"],
    }


def masked(values: dict[str, jax.Array], valid) -> dict[str, jax.Array]:
    """Physical results as NaN where the run is invalid (integers and flags are kept)."""
    return {
        k: jnp.where(valid, v, jnp.nan) if jnp.issubdtype(v.dtype, jnp.floating) else v
        for k, v in values.items()
    }


def joint_inertia(mj: mujoco.MjModel, joint: str) -> float:
    """The whole robot's inertia about a torso joint at the reference pose: C MuJoCo's mass matrix
    entry."""
    d = mujoco.MjData(mj)
    mujoco.mj_forward(mj, d)
    mass = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, d, mass)
    dof = mj.jnt_dofadr[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, joint)]
    return float(mass[dof, dof])
