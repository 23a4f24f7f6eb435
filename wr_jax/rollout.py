"""One simulation of the robot on water under MJX: the step, the loop, the running statistics.

Written for one robot; the engine vmaps it once at the top.  The step uses fresh kinematics:
the water wrench and the motor torques of step k are computed from the state at t_k and
applied in the same step (``mjx.step`` would apply forces computed from the previous state).

Boundary condition I (``experiment: fixed``): the torso is welded to the world origin and the
free surface is placed at z = -height, which is the same as holding the COM at ``height``
above the water (translation invariance) and lets height be a traced, batched number.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp

from . import control, experiments
from ._mjx import jac_dot, mjx
from .model import Layout
from .params import RunParams, Static
from .water import foot_wrench


class StepOut(NamedTuple):
    """Per-step signals, taken at the start of the step."""

    pad_force: jax.Array  # (4, 3) N
    pad_pos: jax.Array  # (4, 3) m, relative to the free surface
    pad_vel: jax.Array  # (4, 3) m/s
    torque: jax.Array  # (2,) N m
    shaft: jax.Array  # (2,) rad
    shaft_vel: jax.Array  # (2,) rad/s
    omega_ref: jax.Array  # (2,) rad/s
    loop_gap: jax.Array  # (4,) m
    roll_moment: jax.Array  # water moment about the COM's x axis, N m
    height: jax.Array  # COM height above the free surface, m
    roll_angle: jax.Array  # torso roll, rad (0 when the torso cannot roll)
    pitch_angle: jax.Array  # torso pitch, nose up, rad (0 when the torso cannot pitch)
    pitch_moment: jax.Array  # water moment about the COM's pitch (y) axis, nose up, N m
    surge_velocity: jax.Array  # torso forward velocity, m/s (0 when it cannot surge)
    tail_force: jax.Array  # (3,) water force on the tail's plate, N (0 without one; not in pad_force)


def initial_data(m: mjx.Model, params: RunParams, static: Static) -> mjx.Data:
    """State at t = 0: cranks at their reference phase, already turning at the target speed."""
    d = mjx.make_data(m)
    q, qvel = initial_state(params, static, d.qpos.dtype)
    return d.replace(qpos=d.qpos.at[: q.shape[0]].set(q), qvel=qvel.astype(d.qvel.dtype))


def initial_state(params: RunParams, static: Static, dtype) -> tuple[jax.Array, jax.Array]:
    """(qpos, qvel) at t = 0 (all joints are 1-dof, so qpos and qvel are both (nv,))."""
    phase0 = params.phase0.astype(dtype)
    omega = jnp.full_like(phase0, params.direction * 2.0 * jnp.pi * params.frequency)
    links = params.link_lengths
    q = control.joint_coordinates(phase0, static.layout, links)
    g, _ = control.kinematic_basis(phase0, omega, static.layout, links)
    qvel = g @ omega
    z = static.layout.torso_z_dof
    if z >= 0:  # free body: the slide's coordinate is the COM height (all joints 1-dof: qpos ~ dofs)
        q = q.at[z].set(params.height)
        qvel = qvel.at[z].set(params.velocity)
    if static.layout.torso_roll_dof >= 0:
        q = q.at[static.layout.torso_roll_dof].set(params.roll0)
    if static.layout.torso_pitch_dof >= 0:  # the hinge turns the nose down for a positive coordinate
        q = q.at[static.layout.torso_pitch_dof].set(-params.pitch0)
    if static.layout.torso_x_dof >= 0:
        qvel = qvel.at[static.layout.torso_x_dof].set(params.speed)
    return q.astype(dtype), qvel.astype(dtype)


def _pad_jacobians(d: mjx.Data, layout: Layout, points, dof_mask=None):
    """(k, nv, 3) translational and rotational Jacobians of the pad centres (or of points moved by ``dof_mask``)."""
    root = d.subtree_com[1]  # every pad's root body is the torso (body 1)
    mask = jnp.asarray(layout.pad_dof_mask if dof_mask is None else dof_mask, d.qpos.dtype)[..., None]
    cdof = d.cdof
    jacp = cdof[None, :, 3:] + jnp.cross(cdof[None, :, :3], (points - root)[:, None, :])
    return jacp * mask, cdof[None, :, :3] * mask


def loop_anchors(eq_data, layout: Layout):
    """(4, 2, 3) closure point of each loop in its coupler's and its rocker's frame (model arrays:
    they move with the link lengths, which may be traced)."""
    return eq_data[jnp.asarray(layout.loop_eq), :6].reshape(-1, 2, 3)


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


def forces(d, mass_matrix, t, params: RunParams, static: Static, anchors) -> tuple[jax.Array, jax.Array, StepOut]:
    """Motor torques, generalized water force and the step's signals from the current state.

    ``anchors`` are the loops' closure points (:func:`loop_anchors`).
    ``d`` needs the position- and velocity-stage fields (site_xpos, site_xmat, cdof,
    subtree_com, xpos, xmat, xipos, qpos, qvel, qfrc_bias): an ``mjx.Data`` after
    ``fwd_velocity``, or the native backend's view of C MuJoCo's data.
    """
    layout = static.layout
    pos = d.site_xpos[layout.pad_site]
    rot = d.site_xmat[layout.pad_site]
    jacp, jacr = _pad_jacobians(d, layout, pos)
    lin_vel = jnp.einsum("kvi,v->ki", jacp, d.qvel)
    ang_vel = jnp.einsum("kvi,v->ki", jacr, d.qvel)
    # Fixed torso at the origin: shift by the height so the water is at z = 0.  Free body: the
    # slide's coordinate already is the height.
    shift = params.height if layout.torso_z_dof < 0 else 0.0
    surface = jnp.array([0.0, 0.0, 1.0], pos.dtype) * shift

    def water(p, r, v, w, radius, pullout_ratio):  # the same strip wrench for the pads and the tail's plate
        return foot_wrench(p, r, v, w, radius=radius, drag_coefficient=params.drag_coefficient,
                           density=params.density, gravity=params.gravity, pullout_radius_ratio=pullout_ratio,
                           n_strips=static.n_strips, hydrostatic_stroke=params.hydrostatic_stroke,
                           compliant_band=params.compliant_band)

    wrench = jax.vmap(lambda p, r, v, w: water(p, r, v, w, params.radius, params.pullout_ratio))
    force, torque = wrench(pos + surface, rot, lin_vel, ang_vel)
    q_water = jnp.einsum("kvi,ki->v", jacp, force) + jnp.einsum("kvi,ki->v", jacr, torque)
    tail_force = jnp.zeros(3, pos.dtype)
    extra_moment = jnp.zeros(3, pos.dtype)
    if layout.tail_site >= 0:  # the tail's plate: a rigid pad (pull-out ratio 1) of its own radius
        tp = d.site_xpos[layout.tail_site][None]
        tj, tr = _pad_jacobians(d, layout, tp, layout.tail_dof_mask[None])
        tail_force, tail_torque = water(tp[0] + surface, d.site_xmat[layout.tail_site], tj[0].T @ d.qvel,
                                        tr[0].T @ d.qvel, params.tail_radius, 1.0)
        q_water = q_water + tj[0] @ tail_force + tr[0] @ tail_torque
        extra_moment = jnp.cross(tp[0] - d.xipos[1], tail_force) + tail_torque

    shaft = d.qpos[layout.crank_dof]
    shaft_vel = d.qvel[layout.crank_dof]
    tau = control.motor_torque(
        mass_matrix, d.qfrc_bias, q_water, shaft, shaft_vel, t, params,
        layout, params.link_lengths, static.feedforward,
    )
    _, omega_ref = control.reference(t, params.frequency, params.phase0, params.direction)

    com = d.xipos[1]
    moment = jnp.sum(jnp.cross(pos - com, force) + torque, axis=0) + extra_moment
    zero = jnp.zeros((), pos.dtype)
    roll_angle = d.qpos[layout.torso_roll_dof] if layout.torso_roll_dof >= 0 else zero
    pitch_angle = -d.qpos[layout.torso_pitch_dof] if layout.torso_pitch_dof >= 0 else zero
    surge = d.qvel[layout.torso_x_dof] if layout.torso_x_dof >= 0 else zero
    out = StepOut(force, pos + surface, lin_vel, tau, shaft, shaft_vel, omega_ref, _loop_gaps(d, layout, anchors),
                  moment[0], com[2] + shift, roll_angle, pitch_angle, -moment[1], surge, tail_force)

    return tau, q_water, out


def step(m: mjx.Model, d: mjx.Data, t, params: RunParams, static: Static) -> tuple[mjx.Data, StepOut]:
    """Advance one time step from time ``t`` (s) with fresh water forces and motor torques.

    ``t`` is passed as step index x dt rather than read from ``d.time``, whose float32
    running sum drifts by ~1e-4 s over a few thousand steps.
    """
    layout = static.layout
    d = mjx.fwd_position(m, d)
    d = mjx.fwd_velocity(m, d)
    if static.exact_loops:
        d = _close_loops_exactly(m, d, layout)

    tau, q_water, out = forces(d, mjx.full_m(m, d), t, params, static, loop_anchors(m.eq_data, layout))

    d = d.replace(ctrl=tau.astype(d.ctrl.dtype), qfrc_applied=q_water)
    d = mjx.fwd_actuation(m, d)
    d = mjx.fwd_acceleration(m, d)
    d = mjx.solve(m, d)
    integrate = {"euler": mjx.euler, "implicitfast": mjx.implicit}
    return integrate[static.integrator](m, d), out


# One simulation's loop in four pure pieces (carry = (mjx.Data, statistics, step index)), so that
# ``simulate`` (one run) and ``simulate_batch`` (a batch, the loop outside the vmap) share them.

def _init(m: mjx.Model, params: RunParams, static: Static):
    d0 = initial_data(m, params, static)
    return d0, experiments.get(static.experiment).init(d0.qpos.dtype), jnp.int32(0)


def _going(m: mjx.Model, params: RunParams, carry, static: Static):
    _, acc, k = carry
    t = k.astype(m.opt.timestep.dtype) * m.opt.timestep
    return ~experiments.get(static.experiment).done(acc, t, params) & acc.health.finite


def _advance(m: mjx.Model, params: RunParams, carry, static: Static):
    d, acc, k = carry
    dt = m.opt.timestep
    t = k.astype(dt.dtype) * dt
    d_next, out = step(m, d, t, params, static)
    ok = jnp.isfinite(d_next.qpos).all() & jnp.isfinite(d_next.qvel).all()
    return d_next, experiments.get(static.experiment).update(acc, out, t, dt, params, ok), k + 1


def _results(m: mjx.Model, params: RunParams, carry, static: Static):
    _, acc, k = carry
    return {**experiments.get(static.experiment).finalize(acc, params), "steps": k}


def simulate(m: mjx.Model, params: RunParams, static: Static) -> dict[str, jax.Array]:
    """Run one simulation to its experiment's end; return the run's statistics.

    A ``while_loop`` rather than a fixed-length scan: each run stops when its experiment says
    (the averaging window's end, a settled or sunk body), and a run that goes non-finite stops
    at once.
    """
    carry = jax.lax.while_loop(lambda c: _going(m, params, c, static), lambda c: _advance(m, params, c, static),
                               _init(m, params, static))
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
    """
    def going(m1, p1, carry, static):
        return _going(m1, p1, carry, static) & (carry[2] < until)

    def step_unless_stopped(m1, p1, carry, static):
        new = _advance(m1, p1, carry, static)
        keep = going(m1, p1, carry, static)
        return jax.tree.map(lambda a, b: jnp.where(keep, a, b), new, carry)

    def over_batch(piece):
        return jax.vmap(functools.partial(piece, static=static), in_axes=(model_axes, 0, 0))

    carry = jax.lax.while_loop(lambda c: over_batch(going)(m, params, c).any(),
                               lambda c: over_batch(step_unless_stopped)(m, params, c), carry)
    still = over_batch(_going)(m, params, carry)
    return carry, over_batch(_results)(m, params, carry), jnp.sum(still, dtype=jnp.int32)


def track(m: mjx.Model, params: RunParams, static: Static, n_frames: int, every: int = 1):
    """(qpos, qvel, StepOut) at every ``every``-th step for ``n_frames`` frames: films and figures.

    The same ``step`` as the sweep, in a fixed-length ``scan`` (no early stop); the signals of a
    frame are those of the first step it covers, i.e. of the state ``qpos`` shows.
    """
    dt = m.opt.timestep
    d0 = initial_data(m, params, static)

    def frame(d, j):
        def one(d, i):
            return step(m, d, (j * every + i).astype(dt.dtype) * dt, params, static)

        d_next, outs = jax.lax.scan(one, d, jnp.arange(every))
        return d_next, (d.qpos, d.qvel, jax.tree.map(lambda x: x[0], outs))

    _, (qpos, qvel, out) = jax.lax.scan(frame, d0, jnp.arange(n_frames))
    return qpos, qvel, out


def trajectory(m: mjx.Model, params: RunParams, static: Static, n_steps: int) -> StepOut:
    """Per-step signals of one run for ``n_steps`` steps (for figures and tests, not sweeps)."""
    return track(m, params, static, n_steps)[2]
