"""The exact engine (``backend: exact``, the default): MJX's tree dynamics projected onto the
closed-form loops.

MJX's tree carries every joint of the robot (10 to 14 dofs); the four leg loops close it into a
mechanism with only as many degrees of freedom as it has motors and free torso joints.  The
coordinates r are those free ones: the two shaft angles, then the torso's free joints and a
sprung tail's hinge in dof order (fixed base 2, vertical 3, roll and pitch 4, free 5).  Every
other joint angle is the closed-form four-bar q(r) (``control.joint_coordinates``), so the loops
are closed exactly at every step: no constraint rows, no drift, no solver, no solref.

At each step, with G = dq/dr and q̈₀ = Ġ ṙ (the closed form's velocity-product acceleration,
``jax.jacfwd`` and a nested ``jax.jvp`` of that small function only):

    MJX's smooth stages at (q(r), G ṙ)  ->  M (CRB, armature on its diagonal), bias (RNE), passive
    M_r = Gᵀ M G                          c_r = Gᵀ (M q̈₀ + bias)
    (M_r + dt Gᵀ D G) r̈ = Gᵀ (Q_water + passive) + E τ − c_r

the principle of virtual work (the loops' constraint forces do no work along G; E places the
motor torques on the shaft coordinates).  The water wrench, the controller (its feedforward is
this M_r and c_r, the exact inverse dynamics) and the per-step signals are every backend's
(``signals.signals``).  Integration is MuJoCo's semi-implicit Euler with the joints' damping
D implicit (both ``sim.integrator`` values: the motor torques are set from outside, so damping is
the only velocity derivative either integrator would take).

Checked against C MuJoCo's mass matrix, bias and Jacobians projected the same way
(tests/backends/test_exact.py, float64, random states of every experiment); MJX's soft-loop engine
converges to it as its time step and loop softness shrink (docs/exact.md).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from wr_jax.backends import tree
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


def _mm(a, b):
    """``a @ b`` for the small matrices of one simulation as a multiply and a sum, which XLA fuses
    with its neighbours; under the batch's vmap a dot is a library call a product (issue 46)."""
    return (a[..., :, :, None] * b[..., None, :, :]).sum(-2)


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
    """MJX's tree at the closed-form joint angles, projected onto the coordinates r."""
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
