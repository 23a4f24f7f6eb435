"""Boundary condition II (paper §V-B): where a body free to move vertically settles, if it does.

The COM height is averaged over each crank cycle j (period 1/f) to give m_j; the in-cycle
oscillation is the gait's own and never dies out, so steady state is judged on cycle means.
The run is **settled** at the end of cycle j when the last ``settle_cycles`` changes
|m_i - m_(i-1)| are all below ``settle_tolerance``: the cycle-averaged height has stopped
drifting, and the hull stayed out of the water through those cycles (a cycle in which the
hull touched the water is not steady: the body is not yet running on its legs alone).
Defaults: 3 changes under 0.5 mm, i.e. four cycle means within 0.5 mm steps of one another,
small next to the 5-20 mm spread of steady heights over frequency and the ~2-6 mm in-cycle
oscillation.  Time to settle is the start of the first of those cycles.

Outcome classes (checked every step, first match wins):
  diverged - non-finite state (the run stops);
  splashed - it flew (below), then sank: the paper's "fly momentarily and splash back into
             the water, potentially submerging it" (the run stops);
  sank     - the sink rule of ``common.sank``: the immersed hull displaces the robot's mass
             (the run stops);
  settled  - the criterion above (the run stops);
  flew     - at some time the COM rose above the water's reach (no pad could touch the
             water) and the run neither settled nor sank afterwards;
  unsettled - none of these within ``max_time``.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from wr_jax.experiments import TORSO_Z, Figure, common, declare, text

SETTLED, SANK, FLEW, DIVERGED, UNSETTLED, SPLASHED = 0, 1, 2, 3, 4, 5
OUTCOMES = {
    SETTLED: "settled",
    SANK: "sank",
    FLEW: "flew",
    DIVERGED: "diverged",
    UNSETTLED: "unsettled",
    SPLASHED: "splashed",
}

VARIABLES = {
    "outcome": (
        "1",
        "0 settled (hull dry), 1 sank, 2 flew, 3 diverged, 4 unsettled, 5 splashed (flew, then "
        "sank)",
    ),
    "steady_height": ("m", "cycle-mean COM height once settled"),
    "oscillation": ("m", "half the peak-to-peak COM height within the last cycle"),
    "settle_time": ("s", "start of the first cycle of the settled run"),
    "min_height": ("m", "lowest COM height reached"),
    "max_height": ("m", "highest COM height reached"),
    "final_height": ("m", "cycle-mean COM height of the last whole cycle"),
    "end_height": (
        "m",
        "mean COM height over the last sim.average_cycles crank cycles before vertical.max_time "
        "(NaN for a run that ended earlier: settled, sank); the derivatives' steady height",
    ),
    **common.FREE_BODY_VARIABLES,
}


class VerticalStats(NamedTuple):
    cycle: jax.Array  # index of the cycle being accumulated
    cycle_sum: jax.Array
    cycle_n: jax.Array
    cycle_max: jax.Array
    cycle_min: jax.Array
    cycle_wet: jax.Array  # the hull touched the water in the cycle being accumulated
    last_wet: jax.Array  # ... in the last finished cycle
    last_mean: jax.Array  # mean of the last finished cycle (nan before the first)
    last_amp: jax.Array
    stable: jax.Array  # successive finished-cycle changes within tolerance
    settled: jax.Array
    settle_time: jax.Array
    min_height: jax.Array
    max_height: jax.Array
    flew: jax.Array
    sank: jax.Array
    t_end: jax.Array
    health: common.Health  # tracking and loop gap over the whole run
    end_sum: (
        jax.Array
    )  # step-weighted height over the window before max_time (fractional steps at its edges)
    end_w: jax.Array
    hull: common.HullStats


def init(dtype) -> VerticalStats:
    z = jnp.zeros((), dtype)
    nan = jnp.full((), jnp.nan, dtype)
    f = jnp.array(False)
    return VerticalStats(
        cycle=jnp.int32(0),
        cycle_sum=z,
        cycle_n=z,
        cycle_max=jnp.full((), -jnp.inf, dtype),
        cycle_min=jnp.full((), jnp.inf, dtype),
        cycle_wet=f,
        last_wet=f,
        last_mean=nan,
        last_amp=nan,
        stable=jnp.int32(0),
        settled=f,
        settle_time=nan,
        min_height=jnp.full((), jnp.inf, dtype),
        max_height=jnp.full((), -jnp.inf, dtype),
        flew=f,
        sank=f,
        t_end=z,
        health=common.health_init(dtype),
        end_sum=z,
        end_w=z,
        hull=common.hull_init(dtype),
    )


def horizon(params):
    """Longest simulated time (s)."""
    return params.max_time


def done(acc: VerticalStats, t, params):
    return acc.settled | acc.sank | (t >= params.max_time)


def observe(
    acc: VerticalStats, height, t, frequency, tolerance, n_stable, reach, sank, wet
) -> VerticalStats:
    """Fold one sample of the COM height at time t into the detector (pure; testable alone).

    ``sank``: the sink rule holds at this sample; ``wet``: the hull's underside is in the water.
    """
    cycle = jnp.floor(t * frequency).astype(jnp.int32)
    new_cycle = cycle > acc.cycle
    # Close the finished cycle when the first sample of the next one arrives.
    mean = acc.cycle_sum / jnp.maximum(acc.cycle_n, 1.0)
    amp = 0.5 * (acc.cycle_max - acc.cycle_min)
    # A change counts only between two cycles with the hull dry (False while last_mean is nan).
    change_ok = (jnp.abs(mean - acc.last_mean) < tolerance) & ~acc.cycle_wet & ~acc.last_wet
    stable = jnp.where(new_cycle, jnp.where(change_ok, acc.stable + 1, 0), acc.stable)
    settled_now = new_cycle & (stable >= n_stable) & ~acc.sank & ~acc.settled
    # The stable run is cycles (cycle - 1 - stable) .. (cycle - 1); it starts at the first.
    start = (cycle - 1 - stable).astype(height.dtype) / frequency
    acc = acc._replace(
        settled=acc.settled | settled_now,
        settle_time=jnp.where(settled_now, start, acc.settle_time),
        stable=stable,
        last_mean=jnp.where(new_cycle, mean, acc.last_mean),
        last_amp=jnp.where(new_cycle, amp, acc.last_amp),
        cycle=cycle,
        cycle_sum=jnp.where(new_cycle, 0.0, acc.cycle_sum) + height,
        cycle_n=jnp.where(new_cycle, 0.0, acc.cycle_n) + 1.0,
        cycle_max=jnp.maximum(jnp.where(new_cycle, -jnp.inf, acc.cycle_max), height),
        cycle_min=jnp.minimum(jnp.where(new_cycle, jnp.inf, acc.cycle_min), height),
        last_wet=jnp.where(new_cycle, acc.cycle_wet, acc.last_wet),
        cycle_wet=jnp.where(new_cycle, False, acc.cycle_wet) | wet,
        min_height=jnp.minimum(acc.min_height, height),
        max_height=jnp.maximum(acc.max_height, height),
        flew=acc.flew | (height > reach),
        sank=acc.sank | (sank & ~acc.settled),
    )
    return acc


def update(acc: VerticalStats, out, t, dt, params, state_ok) -> VerticalStats:
    """Fold the step [t, t + dt) (a ``signals.StepOut``) into the statistics."""
    acc = observe(
        acc,
        out.height,
        t,
        params.frequency,
        params.settle_tolerance,
        params.settle_cycles.astype(jnp.int32),
        params.reach,
        common.sank(out, params),
        common.hull_wet(out),
    )
    finite = state_ok & jnp.isfinite(out.pad_force).all() & jnp.isfinite(out.height)
    # The last average_cycles before max_time, the step's overlap with it as its weight: smooth in
    # the frequency and the horizon (as the fixed base's window), so a derivative follows the
    # window's edges.
    t1 = params.max_time
    w = (
        jnp.clip(
            jnp.minimum(t + dt, t1) - jnp.maximum(t, t1 - params.average_cycles / params.frequency),
            0.0,
            dt,
        )
        / dt
    )
    return acc._replace(
        t_end=t + dt,
        health=common.health_update(acc.health, out, 1.0, finite),
        end_sum=acc.end_sum + w * out.height,
        end_w=acc.end_w + w,
        hull=common.hull_update(acc.hull, out, t, dt),
    )


def classify(acc: VerticalStats):
    return jnp.where(
        ~acc.health.finite,
        DIVERGED,
        jnp.where(
            acc.sank,
            jnp.where(acc.flew, SPLASHED, SANK),
            jnp.where(acc.settled, SETTLED, jnp.where(acc.flew, FLEW, UNSETTLED)),
        ),
    ).astype(jnp.int32)


def finalize(acc: VerticalStats, params) -> dict[str, jax.Array]:
    """Outcome, heights (NaN where the run is invalid or, for the steady ones, did not settle)."""
    outcome = classify(acc)
    nan = jnp.asarray(jnp.nan, acc.cycle_sum.dtype)
    settled = outcome == SETTLED
    health = common.health_values(acc.health, params, acc.cycle_sum.dtype)
    physics = common.masked(
        {
            "steady_height": jnp.where(settled, acc.last_mean, nan),
            "oscillation": jnp.where(settled, acc.last_amp, nan),
            "settle_time": jnp.where(settled, acc.settle_time, nan),
            "min_height": acc.min_height,
            "max_height": acc.max_height,
            "final_height": acc.last_mean,
            # Complete only if the run reached max_time (the window's weights then sum to its length
            # / dt).
            "end_height": jnp.where(
                acc.t_end >= params.max_time, acc.end_sum / jnp.maximum(acc.end_w, 1e-30), nan
            ),
        },
        health["valid"],
    )
    return {
        "outcome": outcome,
        **physics,
        **common.free_body_values(health, acc.t_end, acc.hull),
    }


def derivative_values(out: dict) -> dict:
    """The steady height the sensitivity study differentiates; NaN where the body sank (no steady
    height to move)."""
    return {"steady_height": jnp.where(out["outcome"] == SANK, jnp.nan, out["end_height"])}


NEVER_SETTLES = 2**30  # settle_cycles of the free body's derivative runs


def derivative_run(params):
    """A derivative's run is never "settled": every run goes to vertical.max_time (a stop at a
    detected cycle is a jump in time that a derivative cannot follow)."""
    return replace(params, settle_cycles=jnp.full_like(params.settle_cycles, NEVER_SETTLES))


def summary(ds) -> list[str]:
    """The steady height at each frequency, from rest and the highest start: a line for each
    footpad and each value of any other swept axis (``text.lines_over``: past a few, its range
    over them)."""
    if "frequency" not in ds.dims:
        return []
    sh = ds["steady_height"]
    sh = sh.sel(velocity=0.0) if "velocity" in sh.dims and 0.0 in sh["velocity"] else sh
    sh = sh.isel(height=-1) if "height" in sh.dims else sh
    sels, ranged = text.lines_over(sh, {"frequency"})
    lines = []
    for at in sels:
        one = sh.sel(at)
        head = f"{text.at_label(ds, at) or 'steady'}: steady height (from rest, highest start) "
        if not ranged:
            lines.append(head + text.series(one["frequency"].values, one.values * 1e3, "mm"))
            continue
        v, f = one.values * 1e3, one["frequency"].values
        ok = np.isfinite(v)
        span = f"{np.min(v[ok]):.0f}-{np.max(v[ok]):.0f} mm" if ok.any() else "none"
        lines.append(
            head
            + f"{span} over {f.min():g}-{f.max():g} Hz"
            + (f", none in {(~ok).sum()} of {v.size} runs" if ok.any() and not ok.all() else "")
            + text.ranged_note(ds, ranged)
        )
    return lines


VERTICAL = declare(
    globals(),
    name="vertical",
    joints=(TORSO_Z,),
    settings="vertical",
    figures=(
        Figure("steady_height.png", "steady_height", frozenset({"frequency"})),
        Figure("basin_map.png", "basin_map", frozenset({"frequency", "height"})),
    ),
    trajectory_figure=Figure("height_vs_time.png", "height_trajectories"),
    views=("steady_height", "frequency", "outcome", "frequency", "height"),
    slow=2.0,
    # The free body runs to vertical.max_time without the settle stop (a stop at a detected cycle
    # is a jump in time that a derivative cannot follow); the mean height over its last cycles.
    derivatives={
        "steady_height": (
            "m",
            "steady COM height (its mean over the last sim.average_cycles crank cycles before "
            "vertical.max_time: end_height)",
        )
    },
    derivative_values=derivative_values,
    derivative_run=derivative_run,
    summary=summary,
)
