"""Pitch and free running (issue 16): torso free in heave and pitch (``pitch``), and in surge
(``free``).

The torso's pitch hinge passes through the assembled COM, tail included (as the roll hinge
does); pitch is reported nose up positive.  After ``pitch.transient`` seconds the pitch
angle's mean and half peak-to-peak (``amplitude``), the COM height and the forward speed are
accumulated.  A run **pitches over** when |pitch| passes ``pitch.limit_angle`` (45 deg by
default: the front or rear legs can no longer reach the water); it **sinks** by the sink rule
of ``common.sank`` (the immersed hull displaces the robot's mass).  Either stops the run.  A run
that reaches its end otherwise rode **on its hull** when ``common.on_hull`` holds (its hull was in
the water at the end), and is steady only when it did not.
Outcome: 0 steady, 1 nose down, 2 nose up, 3 sank, 4 diverged, 5 on its hull.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from wr_jax.experiments import (
    TORSO_PITCH,
    TORSO_X,
    TORSO_Z,
    Figure,
    common,
    declare,
    text,
)

STEADY, NOSE_DOWN, NOSE_UP, SANK, DIVERGED, ON_HULL = 0, 1, 2, 3, 4, 5
OUTCOMES = {
    STEADY: "steady",
    NOSE_DOWN: "nose down",
    NOSE_UP: "nose up",
    SANK: "sank",
    DIVERGED: "diverged",
    ON_HULL: "on its hull",
}

VARIABLES = {
    "outcome": (
        "1",
        "0 steady, 1 pitched over nose down, 2 nose up, 3 sank, 4 diverged, 5 on its hull (upright "
        "to the end with the hull in the water in its last cycles: common.on_hull)",
    ),
    "pitch_inertia_assembled": (
        "kg m^2",
        "the whole robot's pitch inertia about the pitch axis at the reference pose "
        "(C MuJoCo's mass matrix): torso, legs and tail",
    ),
    "pitched_over": ("1", "|pitch| passed pitch.limit_angle"),
    "pitch_mean": (
        "rad",
        "mean pitch (nose up) after the transient (runs to the end: steady or on its hull)",
    ),
    "pitch_amplitude": ("rad", "half peak-to-peak pitch after the transient"),
    "pitch_max": ("rad", "largest |pitch| over the run"),
    "height_mean": ("m", "mean COM height after the transient"),
    "forward_speed": (
        "m/s",
        "mean forward speed after the transient (free; 0 when the torso cannot surge)",
    ),
    "forward_speed_max": ("m/s", "largest forward speed over the run, failed runs included (free)"),
    "failure_time": ("s", "time the run pitched over or sank (NaN if it did neither)"),
    **common.FREE_BODY_VARIABLES,
}


class PitchStats(NamedTuple):
    n: jax.Array
    pitch_sum: jax.Array
    pitch_hi: jax.Array
    pitch_lo: jax.Array
    pitch_max: jax.Array
    height_sum: jax.Array
    speed_sum: jax.Array
    speed_max: jax.Array
    over: jax.Array  # 0 not, 1 nose down, 2 nose up (the first limit passed)
    sank: jax.Array
    failure_time: jax.Array
    t_end: jax.Array
    health: common.Health
    hull: common.HullStats


def model_values(mj: mujoco.MjModel) -> dict[str, float]:
    """The assembled pitch inertia of each point's model (from C MuJoCo's mass matrix)."""
    return {"pitch_inertia_assembled": common.joint_inertia(mj, "torso_pitch")}


def init(dtype) -> PitchStats:
    z = jnp.zeros((), dtype)
    return PitchStats(
        n=z,
        pitch_sum=z,
        pitch_hi=jnp.full((), -jnp.inf, dtype),
        pitch_lo=jnp.full((), jnp.inf, dtype),
        pitch_max=z,
        height_sum=z,
        speed_sum=z,
        speed_max=z,
        over=jnp.int32(0),
        sank=jnp.array(False),
        failure_time=jnp.full((), jnp.nan, dtype),
        t_end=z,
        health=common.health_init(dtype),
        hull=common.hull_init(dtype),
    )


def horizon(params):
    return params.max_time


def done(acc: PitchStats, t, params):
    return (acc.over > 0) | acc.sank | (t >= params.max_time)


def update(acc: PitchStats, out, t, dt, params, state_ok) -> PitchStats:
    pitch = out.pitch_angle
    after = t >= params.transient
    over = jnp.where(
        pitch < -params.pitch_limit, 1, jnp.where(pitch > params.pitch_limit, 2, 0)
    ).astype(jnp.int32)
    sank = common.sank(out, params)
    failed = (over > 0) | sank
    first = failed & (acc.over == 0) & ~acc.sank
    finite = state_ok & jnp.isfinite(out.pad_force).all() & jnp.isfinite(pitch)
    return PitchStats(
        n=acc.n + after,
        pitch_sum=acc.pitch_sum + jnp.where(after, pitch, 0.0),
        pitch_hi=jnp.where(after, jnp.maximum(acc.pitch_hi, pitch), acc.pitch_hi),
        pitch_lo=jnp.where(after, jnp.minimum(acc.pitch_lo, pitch), acc.pitch_lo),
        pitch_max=jnp.maximum(acc.pitch_max, jnp.abs(pitch)),
        height_sum=acc.height_sum + jnp.where(after, out.height, 0.0),
        speed_sum=acc.speed_sum + jnp.where(after, out.surge_velocity, 0.0),
        speed_max=jnp.maximum(acc.speed_max, out.surge_velocity),
        over=jnp.where(acc.over > 0, acc.over, over),
        sank=acc.sank | sank,
        failure_time=jnp.where(first, t, acc.failure_time),
        t_end=t + dt,
        health=common.health_update(acc.health, out, 1.0, finite),
        hull=common.hull_update(acc.hull, out, t, dt),
    )


def finalize(acc: PitchStats, params) -> dict[str, jax.Array]:
    """Outcome and pitch statistics (NaN where the run is invalid, or for the ones of runs that
    reached their end, where it did not)."""
    upright = jnp.where(common.on_hull(acc.hull, acc.t_end, params), ON_HULL, STEADY)
    outcome = jnp.where(
        ~acc.health.finite,
        DIVERGED,
        jnp.where(
            acc.over == 1,
            NOSE_DOWN,
            jnp.where(acc.over == 2, NOSE_UP, jnp.where(acc.sank, SANK, upright)),
        ),
    ).astype(jnp.int32)
    nan = jnp.asarray(jnp.nan, acc.pitch_sum.dtype)
    steady = (outcome == STEADY) | (outcome == ON_HULL)  # ran to the end
    n = jnp.maximum(acc.n, 1.0)
    health = common.health_values(acc.health, params, acc.pitch_sum.dtype)
    physics = common.masked(
        {
            "pitch_mean": jnp.where(steady, acc.pitch_sum / n, nan),
            "pitch_amplitude": jnp.where(steady, 0.5 * (acc.pitch_hi - acc.pitch_lo), nan),
            "pitch_max": acc.pitch_max,
            "height_mean": jnp.where(steady, acc.height_sum / n, nan),
            "forward_speed": jnp.where(steady, acc.speed_sum / n, nan),
            "forward_speed_max": acc.speed_max,
        },
        health["valid"],
    )
    return {
        "outcome": outcome,
        "pitched_over": acc.over > 0,
        **physics,
        "failure_time": acc.failure_time,
        **common.free_body_values(health, acc.t_end, acc.hull),
    }


def summary(ds) -> list[str]:
    """How many runs ended each way and when they failed (by each axis other than the frequency),
    the steady runs' pitch and height, and (free running) the forward speeds."""
    codes = ds["outcome"].values.ravel()
    fail = ds["failure_time"].values.ravel()
    counts = ", ".join(
        f"{(codes == k).sum()} {name}" for k, name in OUTCOMES.items() if (codes == k).any()
    )
    lines = [
        f"pitch: {counts}"
        + (
            f"; time to failure {np.nanmin(fail):.3f}-{np.nanmax(fail):.3f} s"
            if np.isfinite(fail).any()
            else ""
        )
    ]
    for dim in [d for d in ds["outcome"].dims if d != "frequency"]:
        if ds.sizes[dim] > text.MAX_LISTED:  # too many to list: the totals above speak for it
            continue
        ranges = []
        for v in ds[dim].values:
            f = ds["failure_time"].sel({dim: v}).values
            span = f"{np.nanmin(f):.3f}-{np.nanmax(f):.3f} s" if np.isfinite(f).any() else "-"
            ranges.append(f"{text.label(v)}: {span}")
        lines.append(f"  time to failure by {dim}: " + ", ".join(ranges))
    for code, what in (
        (STEADY, "steady runs (below the limit to the end, the hull dry)"),
        (ON_HULL, "on its hull (upright to the end, the hull in the water)"),
    ):
        ran = ds["outcome"].values == code
        if ran.any():
            pm, hm = np.degrees(ds["pitch_mean"].values[ran]), ds["height_mean"].values[ran] * 1e3
            amp = np.degrees(ds["pitch_amplitude"].values[ran])
            lines.append(
                f"  {what}: pitch mean {np.nanmin(pm):.1f}-{np.nanmax(pm):.1f} deg nose up, "
                f"amplitude up to {np.nanmax(amp):.1f} deg, COM height "
                f"{np.nanmin(hm):.0f}-{np.nanmax(hm):.0f} mm"
            )
    return lines


def free_summary(ds) -> list[str]:
    lines = summary(ds)
    if np.isfinite(ds["forward_speed"].values).any():
        lines.append(
            "forward speed of runs to the end up to "
            f"{np.nanmax(ds['forward_speed'].values):.2f} m/s"
        )
    if np.isfinite(ds["forward_speed_max"].values).any():
        v = ds["forward_speed_max"].values
        lines.append(
            f"largest forward speed reached, every run: {np.nanmin(v):.2f}-{np.nanmax(v):.2f} m/s"
        )
    return lines


PITCH = declare(
    globals(),
    name="pitch",
    joints=(TORSO_Z, TORSO_PITCH),
    settings="pitch",
    figures=(Figure("pitch_map.png", "pitch_map", frozenset({"frequency", "pitch_x"})),),
    trajectory_figure=Figure("pitch_vs_time.png", "pitch_trajectories"),
    views=("failure_time", "frequency", "outcome", "frequency", "com"),
    slow=4.0,
    summary=summary,
)
# Free running is pitch with the surge slide as well: the same statistics and settings.
FREE = replace(
    PITCH,
    name="free",
    joints=(TORSO_X, TORSO_Z, TORSO_PITCH),
    figures=(
        *PITCH.figures,
        Figure("forward_speed.png", "forward_speed", frozenset({"frequency"})),
    ),
    views=("forward_speed", "frequency", "outcome", "frequency", "com"),
    summary=free_summary,
)
