"""One simulation of the robot on water: the soft-loop MJX step, and the loop (with its statistics)
of either engine.

Written for one robot; the batch program vmaps the step inside the loop.  The loop runs the exact
engine's step (``wr_jax.backends.exact``: the joint tree in the closed-form loops' coordinates,
the default) or MJX's whole step with the loops held by soft equality constraints
(``backend: mjx-soft``, below), as ``Static.backend`` says.  The step uses fresh kinematics: the
water wrench and the motor torques of step k are computed from the state at t_k and applied in
the same step (``mjx.step`` would apply forces computed from the previous state).

Boundary condition I (``experiment: fixed``): the torso is welded to the world origin and the
free surface is placed at z = -height, which is the same as holding the COM at ``height``
above the water (translation invariance) and lets height be a traced, batched number.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from wr_jax import experiments
from wr_jax.backends import exact, mjwarp, tree
from wr_jax.backends._mjx import jac_dot, mjx
from wr_jax.physics import control
from wr_jax.physics.model import Layout
from wr_jax.physics.params import RunParams, Static
from wr_jax.physics.signals import StepOut, initial_state, signals
from wr_jax.physics.water import cavity_init


def initial_data(m: mjx.Model, params: RunParams, static: Static) -> mjx.Data:
    """State at t = 0: cranks at their reference phase, already turning at the target speed."""
    d = mjx.make_data(m)
    q, qvel = initial_state(params, static, d.qpos.dtype)
    return d.replace(qpos=d.qpos.at[: q.shape[0]].set(q), qvel=qvel.astype(d.qvel.dtype))


def loop_anchors(eq_data, layout: Layout):
    """(4, 2, 3) closure point of each loop in its coupler's and its rocker's frame (model arrays:
    they move with the link lengths, which may be traced; a host model's are numpy)."""
    return jnp.asarray(eq_data)[layout.loop_eq, :6].reshape(-1, 2, 3)


def _loop_gaps(d: mjx.Data, layout: Layout, anchors):
    b = jnp.asarray(layout.loop_bodies)
    pts = d.xpos[b] + jnp.einsum("lkij,lkj->lki", d.xmat[b], anchors)
    sq = jnp.sum((pts[:, 0] - pts[:, 1]) ** 2, axis=-1)
    closed = sq > 0.0  # a norm's slope at 0 is NaN in forward mode; the gap starts at exactly 0
    return jnp.where(closed, jnp.sqrt(jnp.where(closed, sq, 1.0)), 0.0)


def _close_loops_exactly(m: mjx.Model, d: mjx.Data, layout: Layout) -> mjx.Data:
    """Add the velocity-product term -Jdot qdot to the loop-closure rows' reference acceleration.

    MJX's ``connect`` rows ask for J qacc = aref, which holds the anchors together only to
    first order: the true relative acceleration is J qacc + Jdot qdot, and the missing
    centripetal term (~ omega^2 l2) opens the loops by ~1 mm at 7 Hz.  C MuJoCo >= 3.7 adds
    it; we add it here (rows 3i..3i+2 belong to equality i, the only constraints present).
    """
    b = layout.loop_bodies
    anchors = loop_anchors(m.eq_data, layout)
    acc = []
    # One call per anchor with the body as a Python int: MJX's Jacobian then folds the body's
    # dof mask into constants.  (vmapped over the eight anchors, the mask is recomputed every
    # step from a traced body id: 15% slower on an H200, benchmarks/README.md.)
    for i in range(b.shape[0]):
        p1 = d.xpos[b[i, 0]] + d.xmat[b[i, 0]] @ anchors[i, 0]
        p2 = d.xpos[b[i, 1]] + d.xmat[b[i, 1]] @ anchors[i, 1]
        j1, _ = jac_dot(m, d, p1, int(b[i, 0]))
        j2, _ = jac_dot(m, d, p2, int(b[i, 1]))
        acc.append((j1 - j2).T @ d.qvel)
    aref = d._impl.efc_aref.at[: 3 * b.shape[0]].add(-jnp.concatenate(acc))
    return d.tree_replace({"_impl.efc_aref": aref})


def forces(
    d, mass_matrix, t, params: RunParams, static: Static, anchors, cavity=None
) -> tuple[jax.Array, jax.Array, StepOut]:
    """Motor torques, generalized water force and the step's signals from MuJoCo's current state.

    ``anchors`` are the loops' closure points (:func:`loop_anchors`).
    ``d`` needs the position- and velocity-stage fields (site_xpos, site_xmat, cdof,
    subtree_com, xpos, xmat, qpos, qvel, qfrc_bias): an ``mjx.Data`` after
    ``fwd_velocity``, or the native backend's view of C MuJoCo's data.
    """
    layout = static.layout
    kin = tree.kinematics(d, layout, _loop_gaps(d, layout, anchors))
    basis = control.kinematic_basis(kin.shaft, kin.shaft_vel, layout, params.link_lengths)
    return signals(kin, mass_matrix, d.qfrc_bias, basis, t, params, static, cavity)


# MJX's stages of a step, each jitted once at module level.  JAX caches a jitted function's trace
# by its arguments' types, so the programs of one process over one model structure (a study's
# batch program, its trajectories, a roll sweep's fixed-base run, each strip count or reading of
# a study) trace MJX once; XLA inlines them into each program.
@jax.jit
def _kinematics(m: mjx.Model, d: mjx.Data) -> mjx.Data:
    return mjx.fwd_velocity(m, mjx.fwd_position(m, d))


_closed_loops = jax.jit(_close_loops_exactly, static_argnames="layout")
_mass_matrix = jax.jit(mjx.full_m)


@functools.partial(jax.jit, static_argnames="integrator")
def _dynamics(m: mjx.Model, d: mjx.Data, integrator: str) -> mjx.Data:
    d = mjx.solve(m, mjx.fwd_acceleration(m, mjx.fwd_actuation(m, d)))
    return {"euler": mjx.euler, "implicitfast": mjx.implicit}[integrator](m, d)


def step(
    m: mjx.Model, d: mjx.Data, t, params: RunParams, static: Static, cavity=None
) -> tuple[mjx.Data, StepOut]:
    """Advance one time step from time ``t`` (s) with fresh water forces and motor torques.

    ``t`` is passed as step index x dt rather than read from ``d.time``, whose float32
    running sum drifts by ~1e-4 s over a few thousand steps.  ``cavity``: the last step's
    ``out.cavity`` (``signals.signals``).
    """
    layout = static.layout
    d = _kinematics(m, d)
    if static.exact_loops:
        d = _closed_loops(m, d, layout=layout)

    tau, q_water, out = forces(
        d, _mass_matrix(m, d), t, params, static, loop_anchors(m.eq_data, layout), cavity
    )

    d = d.replace(ctrl=tau.astype(d.ctrl.dtype), qfrc_applied=q_water)
    return _dynamics(m, d, integrator=static.integrator), out


def warp_step(
    m: mjx.Model, d: mjx.Data, t, params: RunParams, static: Static, cavity=None
) -> tuple[mjx.Data, StepOut]:
    """:func:`step` with MuJoCo Warp's dynamics (``backend: warp``, ``wr_jax.backends.mjwarp``): its
    forward pass for the kinematics, M and bias at ``t``, our forces, then its whole step.  ``d`` is
    one world's state without the batch-wide fields (``mjwarp.strip``)."""
    d = mjx.forward(m, mjwarp.dress(d, static.layout))
    tau, q_water, out = forces(
        d,
        mjwarp.mass_matrix(m, d),
        t,
        params,
        static,
        loop_anchors(m.eq_data, static.layout),
        cavity,
    )
    d = d.replace(ctrl=tau.astype(d.ctrl.dtype), qfrc_applied=q_water.astype(d.qfrc_applied.dtype))
    return mjwarp.strip(mjx.step(m, d)), out


# One simulation's loop in four pure pieces (carry = (state, statistics, step index, the pads' air
# cavities: the water's memory, signals.StepOut.cavity)), so that
# ``simulate`` (one run) and ``batch_advance`` (a batch, the loop outside the vmap) share them.
# The state and the step are the backend's: the exact engine's (``exact.State``, the free
# coordinates) or the soft-loop engine's (an ``mjx.Data``); both run on an ``mjx.Model``.


def _backend(static: Static):
    """(initial state, step) of ``static.backend``: the exact engine's, MuJoCo Warp's or the
    soft-loop one's."""
    if static.backend == "exact":
        return exact.initial_data, exact.step
    if static.backend == "warp":
        return mjwarp.initial_data, warp_step
    return initial_data, step


def _init(m, params: RunParams, static: Static):
    d0 = _backend(static)[0](m, params, static)
    dtype = d0.qpos.dtype
    pads = len(static.layout.pad_site)
    return (
        d0,
        experiments.get(static.experiment).init(dtype),
        jnp.int32(0),
        cavity_init(pads, dtype),
    )


def _going(m, params: RunParams, carry, static: Static):
    _, acc, k, _ = carry
    dt = m.opt.timestep
    t = k.astype(dt.dtype) * dt
    return ~experiments.get(static.experiment).done(acc, t, params) & acc.health.finite


def _advance(m, params: RunParams, carry, static: Static):
    d, acc, k, cavity = carry
    _, advance = _backend(static)
    dt = m.opt.timestep
    t = k.astype(dt.dtype) * dt
    d_next, out = advance(m, d, t, params, static, cavity)
    ok = jnp.isfinite(d_next.qpos).all() & jnp.isfinite(d_next.qvel).all()
    return (
        d_next,
        experiments.get(static.experiment).update(acc, out, t, dt, params, ok),
        k + 1,
        out.cavity,
    )


def _results(m, params: RunParams, carry, static: Static):
    _, acc, k, _ = carry
    return {**experiments.get(static.experiment).finalize(acc, params), "steps": k}


def simulate(m: mjx.Model, params: RunParams, static: Static) -> dict[str, jax.Array]:
    """Run one simulation to its experiment's end; return the run's statistics.

    A ``while_loop`` rather than a fixed-length scan: each run stops when its experiment says
    (the averaging window's end, a settled or sunk body), and a run that goes non-finite stops
    at once.
    """
    carry = jax.lax.while_loop(
        lambda c: _going(m, params, c, static),
        lambda c: _advance(m, params, c, static),
        _init(m, params, static),
    )
    return _results(m, params, carry, static)


def batch_start(m: mjx.Model, model_axes, params: RunParams, static: Static):
    """The loop's carry at t = 0 for every point of a batch.

    ``m`` holds one model per point along axis 0 where ``model_axes`` (a pytree of 0 / None
    like ``m``) says 0; ``params`` has a leading batch axis.
    """
    return jax.vmap(functools.partial(_init, static=static), in_axes=(model_axes, 0))(m, params)


def batch_advance(m: mjx.Model, model_axes, params: RunParams, carry, until, static: Static):
    """Advance a batch until each point is done or has taken ``until`` steps.

    Returns (carry, the results of every point as they stand, how many points are still going).
    Called from step 0 with ``until`` past every horizon it is ``vmap(simulate)``: a point that
    is done keeps its state (the select ``vmap(while_loop)`` inserts), the same arithmetic.
    Called with increasing ``until`` it runs the batch in segments, so the host can show
    progress and stop between them.  Why the loop is outside the vmap: JAX's batching rule of
    a ``while_loop`` re-batches the body's jaxpr until the carry's batched-ness reaches a fixed
    point (three passes over ~19 000 equations here), which was two thirds of the trace time.
    ``static.unroll`` steps run per iteration (``sim.unroll``), each point stopping at its own step
    as before: the loop's test of whether any point goes is made every ``unroll`` steps.
    """

    def going(m1, p1, carry, static):
        return _going(m1, p1, carry, static) & (carry[2] < until)

    def step_unless_stopped(m1, p1, carry, static):
        new = _advance(m1, p1, carry, static)
        keep = going(m1, p1, carry, static)
        return jax.tree.map(lambda a, b: jnp.where(keep, a, b), new, carry)

    def over_batch(piece):
        return jax.vmap(functools.partial(piece, static=static), in_axes=(model_axes, 0, 0))

    def steps(c):
        for _ in range(static.unroll):
            c = over_batch(step_unless_stopped)(m, params, c)
        return c

    carry = jax.lax.while_loop(lambda c: over_batch(going)(m, params, c).any(), steps, carry)
    still = over_batch(_going)(m, params, carry)
    return carry, over_batch(_results)(m, params, carry), jnp.sum(still, dtype=jnp.int32)


def track(m: mjx.Model, params: RunParams, static: Static, n_frames: int, every: int = 1):
    """(qpos, qvel, StepOut) at every ``every``-th step for ``n_frames`` frames: films and figures.

    The same step as the sweep (the backend's), in a fixed-length ``scan`` (no early stop); the
    signals of a frame are those of the first step it covers, i.e. of the state ``qpos`` shows.
    qpos and qvel are MuJoCo's joint coordinates whichever backend ran (the exact engine's
    coordinates read through its closed-form loops).
    """
    dt = m.opt.timestep
    start, advance = _backend(static)

    def joints(d):
        if static.backend == "exact":
            return exact.joint_state(d, static.layout, params.link_lengths)
        return d.qpos, d.qvel

    def frame(carry, j):
        def one(carry, i):
            d_next, out = advance(
                m, carry[0], (j * every + i).astype(dt.dtype) * dt, params, static, carry[1]
            )
            return (d_next, out.cavity), out

        carry_next, outs = jax.lax.scan(one, carry, jnp.arange(every))
        return carry_next, (*joints(carry[0]), jax.tree.map(lambda x: x[0], outs))

    d0 = start(m, params, static)
    cavity0 = cavity_init(len(static.layout.pad_site), d0.qpos.dtype)
    _, (qpos, qvel, out) = jax.lax.scan(frame, (d0, cavity0), jnp.arange(n_frames))
    return qpos, qvel, out


def trajectory(m: mjx.Model, params: RunParams, static: Static, n_steps: int) -> StepOut:
    """Per-step signals of one run for ``n_steps`` steps (for figures and tests, not sweeps)."""
    return track(m, params, static, n_steps)[2]
