"""What every experiment's statistics share: crank tracking, the loop gap and the validity rule.

A run is **valid** when it stayed finite, its loops stayed closed (largest gap at most
``limits.max_loop_gap``) and its cranks tracked their command (RMS relative speed error of the
worse motor at most ``limits.max_tracking_error``); ``reason`` says which test failed first.
The rule is the same for every experiment; an invalid run's physical results are NaN, its
diagnostics (tracking error, loop gap) stay visible.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

# Reason codes of an invalid run, in order of precedence.
OK, NONFINITE, LOOP_GAP, TRACKING = 0, 1, 2, 3
REASONS = {OK: "ok", NONFINITE: "non-finite state", LOOP_GAP: "loop gap over limit", TRACKING: "crank tracking lost"}

VARIABLES = {
    "tracking_error_rms": ("1", "RMS crank-speed error relative to the commanded speed (worse motor)"),
    "loop_gap_max": ("m", "largest loop-closure gap over the whole run"),
    "valid": ("1", "run finished finite, loops closed and cranks tracked within limits"),
    "reason": ("1", "0 ok, 1 non-finite state, 2 loop gap over limit, 3 crank tracking lost"),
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
    """Fold one step: tracking weighted by ``w`` (the step's share of the window), loop gap always."""
    return Health(track_sq=h.track_sq + w * speed_error(out) ** 2, weight=h.weight + w,
                  loop_gap_max=jnp.maximum(h.loop_gap_max, jnp.max(out.loop_gap)), finite=h.finite & finite)


def tracking_rms(h: Health):
    """RMS relative crank-speed error of the worse motor."""
    return jnp.sqrt(jnp.max(h.track_sq) / jnp.maximum(h.weight, 1e-30))


def reason(h: Health, params):
    """The validity rule: first failed test of non-finite, loop gap, tracking; OK otherwise."""
    return jnp.where(
        ~h.finite, NONFINITE,
        jnp.where(h.loop_gap_max > params.max_loop_gap, LOOP_GAP,
                  jnp.where(tracking_rms(h) > params.max_tracking_error, TRACKING, OK)),
    ).astype(jnp.int32)


def health_values(h: Health, params, dtype) -> dict[str, jax.Array]:
    """``valid``, ``reason`` and the diagnostics (NaN only when the state went non-finite)."""
    code = reason(h, params)
    nan = jnp.asarray(jnp.nan, dtype)
    return {"tracking_error_rms": jnp.where(h.finite, tracking_rms(h), nan),
            "loop_gap_max": jnp.where(h.finite, h.loop_gap_max, nan),
            "valid": code == OK, "reason": code}


def masked(values: dict[str, jax.Array], valid) -> dict[str, jax.Array]:
    """Physical results as NaN where the run is invalid (integers and flags are kept)."""
    return {k: jnp.where(valid, v, jnp.nan) if jnp.issubdtype(v.dtype, jnp.floating) else v
            for k, v in values.items()}


def joint_inertia(mj: mujoco.MjModel, joint: str) -> float:
    """The whole robot's inertia about a torso joint at the reference pose: C MuJoCo's mass matrix entry."""
    d = mujoco.MjData(mj)
    mujoco.mj_forward(mj, d)
    mass = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, d, mass)
    dof = mj.jnt_dofadr[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, joint)]
    return float(mass[dof, dof])
