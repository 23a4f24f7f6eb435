"""3-D roll simulation statistics (paper §VI, Fig. 10): torso free to heave and roll.

After ``roll.transient`` seconds the roll angle's mean and half peak-to-peak (``amplitude``)
are accumulated.  A run **capsizes** when |roll| passes ``roll.capsize_angle`` (60 deg by
default: well past the 30 deg design limit of the pendulum model, and far enough that the
legs on the high side have left the water and cannot right the body); it **sinks** by the
sink rule of ``common.sank`` (the immersed hull displaces the robot's mass).  Either stops the run.
A run that reaches its end otherwise rode **on its hull** when ``common.on_hull`` holds (its hull
was in the water at the end), and is stable only when it did not.  The roll hinge passes through
the assembled COM, tail included.
Outcome: 0 stable, 1 capsized, 2 sank, 3 diverged, 4 on its hull.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco

from wr_jax.experiments import TORSO_ROLL, TORSO_Z, Figure, common, declare, text

STABLE, CAPSIZED, SANK, DIVERGED, ON_HULL = 0, 1, 2, 3, 4
OUTCOMES = {
    STABLE: "stable",
    CAPSIZED: "capsized",
    SANK: "sank",
    DIVERGED: "diverged",
    ON_HULL: "on its hull",
}

VARIABLES = {
    "outcome": (
        "1",
        "0 stable, 1 capsized, 2 sank, 3 diverged, 4 on its hull (upright to the end with the hull "
        "in the water in its last cycles: common.on_hull)",
    ),
    "roll_inertia_assembled": (
        "kg m^2",
        "the whole robot's roll inertia about the roll axis at the reference pose "
        "(C MuJoCo's mass matrix): torso plus legs",
    ),
    "capsized": ("1", "|roll| passed roll.capsize_angle"),
    "roll_amplitude": ("rad", "half peak-to-peak roll after the transient"),
    "roll_mean": ("rad", "mean roll after the transient"),
    "roll_max": ("rad", "largest |roll| over the run"),
    "height_mean": ("m", "mean COM height after the transient"),
    "max_height": ("m", "highest COM height over the run"),
    "air_time": (
        "s",
        "time with the COM above the water's reach (no pad can touch the water: nothing opposes "
        "the roll)",
    ),
    "capsize_time": ("s", "time |roll| first passed the capsize angle"),
    **common.FREE_BODY_VARIABLES,
}


class RollStats(NamedTuple):
    n: jax.Array
    roll_sum: jax.Array
    roll_hi: jax.Array
    roll_lo: jax.Array
    roll_max: jax.Array
    height_sum: jax.Array
    max_height: jax.Array
    air_time: jax.Array
    capsized: jax.Array
    capsize_time: jax.Array
    sank: jax.Array
    t_end: jax.Array
    health: common.Health  # tracking and loop gap over the whole run
    hull: common.HullStats


def model_values(mj: mujoco.MjModel) -> dict[str, float]:
    """Values of each point's model, recorded beside its results (from C MuJoCo, not our sums)."""
    return {"roll_inertia_assembled": common.joint_inertia(mj, "torso_roll")}


def init(dtype) -> RollStats:
    z = jnp.zeros((), dtype)
    f = jnp.array(False)
    return RollStats(
        n=z,
        roll_sum=z,
        roll_hi=jnp.full((), -jnp.inf, dtype),
        roll_lo=jnp.full((), jnp.inf, dtype),
        roll_max=z,
        height_sum=z,
        max_height=jnp.full((), -jnp.inf, dtype),
        air_time=z,
        capsized=f,
        capsize_time=jnp.full((), jnp.nan, dtype),
        sank=f,
        t_end=z,
        health=common.health_init(dtype),
        hull=common.hull_init(dtype),
    )


def horizon(params):
    return params.max_time


def done(acc: RollStats, t, params):
    return acc.capsized | acc.sank | (t >= params.max_time)


def update(acc: RollStats, out, t, dt, params, state_ok) -> RollStats:
    roll = out.roll_angle
    after = t >= params.transient
    over = jnp.abs(roll) > params.capsize_angle
    finite = state_ok & jnp.isfinite(out.pad_force).all() & jnp.isfinite(roll)
    return RollStats(
        n=acc.n + after,
        roll_sum=acc.roll_sum + jnp.where(after, roll, 0.0),
        roll_hi=jnp.where(after, jnp.maximum(acc.roll_hi, roll), acc.roll_hi),
        roll_lo=jnp.where(after, jnp.minimum(acc.roll_lo, roll), acc.roll_lo),
        roll_max=jnp.maximum(acc.roll_max, jnp.abs(roll)),
        height_sum=acc.height_sum + jnp.where(after, out.height, 0.0),
        max_height=jnp.maximum(acc.max_height, out.height),
        air_time=acc.air_time + dt * (out.height > params.reach),
        capsized=acc.capsized | over,
        capsize_time=jnp.where(over & ~acc.capsized, t, acc.capsize_time),
        sank=acc.sank | common.sank(out, params),
        t_end=t + dt,
        health=common.health_update(acc.health, out, 1.0, finite),
        hull=common.hull_update(acc.hull, out, t, dt),
    )


def finalize(acc: RollStats, params) -> dict[str, jax.Array]:
    """Outcome and roll statistics (NaN where the run is invalid, or for the ones of runs that
    reached their end, where it did not)."""
    upright = jnp.where(common.on_hull(acc.hull, acc.t_end, params), ON_HULL, STABLE)
    outcome = jnp.where(
        ~acc.health.finite,
        DIVERGED,
        jnp.where(acc.capsized, CAPSIZED, jnp.where(acc.sank, SANK, upright)),
    ).astype(jnp.int32)
    nan = jnp.asarray(jnp.nan, acc.roll_sum.dtype)
    stable = (outcome == STABLE) | (outcome == ON_HULL)  # ran to the end
    n = jnp.maximum(acc.n, 1.0)
    health = common.health_values(acc.health, params, acc.roll_sum.dtype)
    physics = common.masked(
        {
            "roll_amplitude": jnp.where(stable, 0.5 * (acc.roll_hi - acc.roll_lo), nan),
            "roll_mean": jnp.where(stable, acc.roll_sum / n, nan),
            "roll_max": acc.roll_max,
            "height_mean": jnp.where(stable, acc.height_sum / n, nan),
            "max_height": acc.max_height,
            "air_time": acc.air_time,
        },
        health["valid"],
    )
    return {
        "outcome": outcome,
        "capsized": acc.capsized,
        **physics,
        "capsize_time": acc.capsize_time,
        **common.free_body_values(health, acc.t_end, acc.hull),
    }


def summary(ds) -> list[str]:
    """How many runs ended each way, and the pendulum's minimum roll inertia at each frequency
    (when the boundary was computed)."""
    lines = []
    if "outcome" in ds:  # (a merged roll boundary alone has none)
        codes = ds["outcome"].values.ravel()
        lines.append(
            "roll: "
            + ", ".join(
                f"{(codes == k).sum()} {name}" for k, name in OUTCOMES.items() if (codes == k).any()
            )
        )
    if "min_inertia" not in ds:
        return lines
    values = zip(ds["frequency"].values, ds["min_inertia"].values, strict=True)
    # The pendulum's f_max comes from one fixed-base run at the config's own values
    # (roll_boundary.fixed_base_config): it does not follow any other swept axis.
    others = [
        text.axis_name(ds, d)
        for d in ds["roll_amplitude"].dims
        if d not in ("frequency", "inertia")
    ]
    return lines + [
        "pendulum minimum roll inertia: "
        + ", ".join(f"{f:g} Hz {v:.2e}" for f, v in values)
        + " kg m^2"
        + (f" (at the config's own {', '.join(others)}: f_max is not swept)" if others else "")
    ]


ROLL = declare(
    globals(),
    name="roll",
    joints=(TORSO_Z, TORSO_ROLL),
    settings="roll",
    figures=(
        Figure("pendulum.png", "pendulum", frozenset({"f_max"})),
        Figure("roll_map.png", "roll_map", frozenset({"frequency", "inertia"})),
    ),
    trajectory_figure=Figure("roll_vs_time.png", "roll_trajectories"),
    views=("roll_amplitude", "frequency", "roll_amplitude", "frequency", "inertia"),
    slow=2.0,
    summary=summary,
    roll_boundary=True,
)
