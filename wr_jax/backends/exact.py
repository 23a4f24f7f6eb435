"""The exact engine (``backend: exact``, the default): the robot's tree reduced to the
closed-form loops' coordinates.

The joint tree carries every joint of the robot (10 to 14 dofs); the four leg loops close it into
a mechanism with only as many degrees of freedom as it has motors and free torso joints.  The
coordinates r are those free ones: the two shaft angles, then the torso's free joints and a
sprung tail's hinge in dof order (fixed base 2, vertical 3, roll and pitch 4, free 5).  Every
other joint angle is the closed-form four-bar q(r) (``control.joint_coordinates``), so the loops
are closed exactly at every step: no constraint rows, no drift, no solver, no solref.

At each step the bodies' frames are MuJoCo's forward kinematics at q(r) (``bodies.frames``, from
the model's arrays), and their Jacobians in r and accelerations at r̈ = 0 are forward-mode
derivatives of that map (``jax.jacfwd`` and a nested ``jax.jvp``); the principle of virtual work
(the loops' constraint forces do no work along G = dq/dr; E places the motor torques on the
shaft coordinates) gives (:func:`dynamics`)

    M_r = Σ_b m_b J_bᵀ J_b + J_ω,bᵀ I_b J_ω,b + Gᵀ A G
    c_r = Σ_b J_bᵀ m_b (a_b − g) + J_ω,bᵀ (I_b α_b + ω_b × I_b ω_b) + Gᵀ A q̈₀
    (M_r + dt Gᵀ D G) r̈ = Gᵀ (Q_water + passive) + E τ − c_r

which is MJX's tree projected, Gᵀ M G and Gᵀ (M q̈₀ + bias) (:func:`dynamics_mjx`, the engine's
form until issue 46 and now its reference), without the tree's nv x nv matrix and its gathers.
The water wrench, the controller (its feedforward is this M_r and c_r, the exact inverse
dynamics) and the per-step signals are every backend's (``signals.signals``).  Integration is
MuJoCo's semi-implicit Euler with the joints' damping D implicit (both ``sim.integrator``
values: the motor torques are set from outside, so damping is the only velocity derivative
either integrator would take).

Checked against C MuJoCo's mass matrix, bias and Jacobians projected the same way, and against
``dynamics_mjx`` field by field (tests/backends/test_exact.py, float64, random states of every
experiment); MJX's soft-loop engine converges to it as its time step and loop softness shrink
(docs/exact.md).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from wr_jax.backends import bodies, tree
from wr_jax.backends._mjx import mjx
from wr_jax.physics import control
from wr_jax.physics.model import Layout
from wr_jax.physics.params import RunParams, Static
from wr_jax.physics.signals import Kinematics, StepOut, initial_state, signals


class State(NamedTuple):
    """The coordinates and their velocities (named as MJX's so the loop's checks read either)."""

    qpos: jax.Array  # (nr,) shaft angles, then the free dofs' coordinates
    qvel: jax.Array  # (nr,)


def free_dofs(layout: Layout) -> tuple[int, ...]:
    """The dofs that are coordinates beside the shafts (torso joints, a tail hinge), in dof
    order."""
    mech = set(np.asarray(layout.leg_dofs).ravel().tolist())
    return tuple(d for d in range(layout.nv) if d not in mech)


def coordinate_index(layout: Layout) -> np.ndarray:
    """The dof of each coordinate: the two shafts' crank dofs, then the free dofs."""
    return np.concatenate(
        [np.asarray(layout.crank_dof), np.asarray(free_dofs(layout), int)]
    ).astype(np.int32)


def joint_q(r, layout: Layout, links):
    """MuJoCo's joint coordinates (nv,) at coordinates ``r``: the legs' by the closed-form
    four-bar."""
    free = free_dofs(layout)
    q = control.joint_coordinates(r[:2], layout, links)
    place = np.zeros((layout.nv, len(free)))
    place[list(free), np.arange(len(free))] = 1.0
    return q + jnp.asarray(place, r.dtype) @ r[2:]


def _motion(state: State, layout: Layout, links):
    """(q, q̇ = G ṙ, q̈₀ = Ġ ṙ): q and q̇, and their rates along ṙ, in one nested forward pass."""

    def q_of(r):
        return joint_q(r, layout, links)

    (q, qd), (_, qdd0) = jax.jvp(
        lambda r: jax.jvp(q_of, (r,), (state.qvel,)), (state.qpos,), (state.qvel,)
    )
    return q, qd, qdd0


def loop_map(state: State, layout: Layout, links):
    """(q, G = dq/dr (nv, nr), q̇ = G ṙ, q̈₀ = Ġ ṙ) of the closed-form loops at ``state``."""
    q, qd, qdd0 = _motion(state, layout, links)
    return q, jax.jacfwd(lambda r: joint_q(r, layout, links))(state.qpos), qd, qdd0


class Dynamics(NamedTuple):
    """The equations of motion in the coordinates r, and what the water reads, at one state."""

    mass: jax.Array  # (nr, nr) M_r = Gᵀ M G
    bias: jax.Array  # (nr,) c_r = Gᵀ (M q̈₀ + qfrc_bias)
    passive: jax.Array  # (nr,) Gᵀ qfrc_passive (springs and dampers)
    damping: jax.Array  # (nr, nr) Gᵀ D G, integrated implicitly
    kinematics: Kinematics  # in the coordinates r (loop gaps 0: closed by construction)
    q: jax.Array  # (nv,) MuJoCo's joint coordinates
    qvel: jax.Array  # (nv,)


_mm = bodies.mm  # small matrix products as multiplies and sums (issue 46)


def project(kin: Kinematics, g, state: State) -> Kinematics:
    """``kin`` (MuJoCo's joint coordinates) in the coordinates r: Jacobians J G, velocities ṙ, the
    shafts' angles and rates read from r."""
    tail = {}
    if kin.tail_pos is not None:
        tail = dict(tail_jacp=_mm(g.T, kin.tail_jacp), tail_jacr=_mm(g.T, kin.tail_jacr))
    if kin.torso_rot is not None:
        tail.update(torso_jacp=_mm(g.T, kin.torso_jacp), torso_jacr=_mm(g.T, kin.torso_jacr))
    return kin._replace(
        pad_jacp=_mm(g.T, kin.pad_jacp),  # (k, r, 3): G^T J of each pad
        pad_jacr=_mm(g.T, kin.pad_jacr),
        qvel=state.qvel,
        shaft=state.qpos[:2],
        shaft_vel=state.qvel[:2],
        **tail,
    )


def dynamics(m: mjx.Model, state: State, layout: Layout, links) -> Dynamics:
    """The equations of motion in the coordinates r, by forward-mode derivatives of the bodies'
    motion (``bodies.frames`` at the closed-form joint angles q(r)).

    With each body's COM x_b and frame R_b as functions of r, its Jacobians J_b = dx_b/dr and
    Jw_b (the angular velocity per unit rate, vee(dR_b/dr R_b^T)), and its accelerations at
    r'' = 0 (a nested jvp along r'), the principle of virtual work gives

        M_r = sum_b m_b J_b^T J_b + Jw_b^T I_b Jw_b + G^T A G
        c_r = sum_b J_b^T m_b (a_b - g) + Jw_b^T (I_b alpha_b + w_b x I_b w_b) + G^T A q''_0

    (I_b the inertia in the world's axes, A the joints' armature): ``dynamics_mjx``'s
    G^T M G and G^T (M q''_0 + bias), without MJX's tree and its nv x nv matrix (issue 46: that
    part of a CPU step 1.2x faster, the whole step 1.04x; equal to it at 1e-12 of each field,
    tests/backends/test_exact.py).
    """
    site_body = np.asarray(layout.site_body)
    dtype = state.qpos.dtype

    def motion(r):  # what moves with r: joint angles, COMs, frames, sites, the torso's origin
        q = joint_q(r, layout, links)
        xpos, xmat = bodies.frames(m, q, layout)
        com = xpos[1:] + bodies.mv(xmat[1:], m.body_ipos[1:].astype(dtype))
        sites = xpos[site_body] + bodies.mv(xmat[site_body], m.site_pos.astype(dtype))
        return q, com, xmat[1:], sites, xpos[1]

    r, rd = state.qpos, state.qvel
    # The motion, its rate along r' and its acceleration at r'' = 0, in one nested forward pass.
    (now, rate), (_, accel) = jax.jvp(lambda x: jax.jvp(motion, (x,), (rd,)), (r,), (rd,))
    q, com, rot, sites, origin = now
    qd, rot_d = rate[0], rate[2]
    qdd0, com_dd, rot_dd = accel[0], accel[1], accel[2]
    g, j_com, j_rot, j_site, j_origin = jax.jacfwd(motion)(r)  # (..., nr)
    rot_t = jnp.swapaxes(rot, -1, -2)
    w = bodies.vee(bodies.mm(rot_d, rot_t))
    alpha = bodies.vee(bodies.mm(rot_dd, rot_t) + bodies.mm(rot_d, jnp.swapaxes(rot_d, -1, -2)))
    j_w = bodies.vee(bodies.mm(jnp.moveaxis(j_rot, -1, 1), rot_t[:, None]))  # (b, nr, 3)
    j_com = jnp.moveaxis(j_com, -1, 1)  # (b, nr, 3)
    j_site = jnp.moveaxis(j_site, -1, 1)
    inertial = bodies.mm(rot, bodies.quat_mat(m.body_iquat[1:].astype(dtype)))
    inertia = bodies.mm(
        inertial * m.body_inertia[1:, None, :].astype(dtype), jnp.swapaxes(inertial, -1, -2)
    )
    mass_b = m.body_mass[1:].astype(dtype)
    armature = m.dof_armature.astype(dtype)
    a_lin = mass_b[:, None] * (com_dd - m.opt.gravity.astype(dtype))
    iw = bodies.mv(inertia, w)
    a_ang = bodies.mv(inertia, alpha) + jnp.cross(w, iw)
    mass = (
        _mm(j_com * mass_b[:, None, None], jnp.swapaxes(j_com, -1, -2)).sum(0)
        + _mm(j_w, _mm(inertia, jnp.swapaxes(j_w, -1, -2))).sum(0)
        + _mm(g.T * armature, g)
    )
    bias = (
        bodies.mv(j_com, a_lin).sum(0)
        + bodies.mv(j_w, a_ang).sum(0)
        + bodies.mv(g.T, armature * qdd0)
    )
    # MuJoCo's passive forces of hinges and slides: springs about qpos_spring and dampers.
    joint_of_dof = np.zeros(layout.nv, np.int32)
    for joints in layout.body_joints:
        for j, _, dof in joints:
            joint_of_dof[dof] = j
    stiffness = m.jnt_stiffness[joint_of_dof].astype(dtype)
    qfrc_passive = -stiffness * (q - m.qpos_spring.astype(dtype)) - m.dof_damping.astype(dtype) * qd
    passive = bodies.mv(g.T, qfrc_passive)
    damping = _mm(g.T, m.dof_damping[:, None].astype(dtype) * g)

    site_rot = bodies.mm(rot[site_body - 1], bodies.quat_mat(m.site_quat.astype(dtype)))
    zero = jnp.zeros((), dtype)
    extra = {}
    if layout.tail_site >= 0 and layout.tail_dof_mask is not None:
        t = layout.tail_site
        extra = dict(
            tail_pos=sites[t],
            tail_rot=site_rot[t],
            tail_jacp=j_site[t],
            tail_jacr=j_w[site_body[t] - 1],
        )
    if layout.torso_dof_mask is not None:  # a free torso: the hull reads its frame
        extra.update(torso_rot=rot[0], torso_jacp=j_origin.T, torso_jacr=j_w[0])
    pads = np.asarray(layout.pad_site)
    kin = Kinematics(
        sites[pads],
        site_rot[pads],
        j_site[pads],
        j_w[np.asarray(layout.pad_body) - 1],
        rd,
        sites[layout.com_site] if layout.com_site >= 0 else origin,
        origin,
        r[:2],
        rd[:2],
        q[layout.torso_roll_dof] if layout.torso_roll_dof >= 0 else zero,
        -q[layout.torso_pitch_dof] if layout.torso_pitch_dof >= 0 else zero,
        qd[layout.torso_x_dof] if layout.torso_x_dof >= 0 else zero,
        jnp.zeros(4, dtype),
        **extra,
    )
    return Dynamics(mass, bias, passive, damping, kin, q, qd)


def dynamics_mjx(m: mjx.Model, state: State, layout: Layout, links) -> Dynamics:
    """:func:`dynamics` by MJX's tree at the closed-form joint angles, projected onto the
    coordinates r: its reference (tests/backends/test_exact.py), the engine's until issue 46."""
    q, g, qd, qdd0 = loop_map(state, layout, links)
    d = tree.smooth(m, q, qd)
    full = mjx.full_m(m, d)
    mass = _mm(g.T, _mm(full, g))
    forces = jnp.stack([_mm(full, qdd0[:, None])[:, 0] + d.qfrc_bias, d.qfrc_passive], axis=1)
    bias, passive = _mm(g.T, forces).T
    damping = _mm(g.T, m.dof_damping[:, None] * g)
    kin = tree.kinematics(d, layout, jnp.zeros(4, q.dtype))
    return Dynamics(mass, bias, passive, damping, project(kin, g, state), q, qd)


def initial_data(m: mjx.Model, params: RunParams, static: Static) -> State:
    """The state at t = 0: the soft engine's initial state (``signals.initial_state``) read at the
    coordinates."""
    q, qvel = initial_state(params, static, m.opt.timestep.dtype)
    idx = coordinate_index(static.layout)  # numpy: constant indices
    return State(q[idx], qvel[idx])


def shaft_basis(state: State):
    """The controller's basis in these coordinates: G selects the shafts (coordinates 0 and 1),
    dG/dt = 0."""
    nr = state.qpos.shape[0]
    return jnp.eye(nr, 2, dtype=state.qpos.dtype), jnp.zeros(nr, state.qpos.dtype)


def step(
    m: mjx.Model, state: State, t, params: RunParams, static: Static, cavity=None
) -> tuple[State, StepOut]:
    """Advance one time step from ``t`` with fresh water forces and motor torques (as
    ``rollout.step``)."""
    dyn = dynamics(m, state, static.layout, params.link_lengths)
    basis = shaft_basis(state)
    tau, q_water, out = signals(
        dyn.kinematics, dyn.mass, dyn.bias, basis, t, params, static, cavity
    )
    dt = m.opt.timestep
    force = q_water + basis[0] @ tau + dyn.passive - dyn.bias
    qacc = jnp.linalg.solve(dyn.mass + dt * dyn.damping, force)
    qvel = state.qvel + dt * qacc
    return State(state.qpos + dt * qvel, qvel), out


def joint_state(state: State, layout: Layout, links) -> tuple[jax.Array, jax.Array]:
    """MuJoCo's (qpos, qvel) (nv,) of ``state``: what films and figures draw (no G needed)."""
    q, qd, _ = _motion(state, layout, links)
    return q, qd
