"""Minimal-coordinate backend (``backend: minimal``): loops closed in closed form, equations of motion by autodiff.

MJX carries every joint of the robot (10 to 14 dofs) and holds the four loops closed with 12
constraint rows and a solver step.  Here the coordinates are only the ones that are free:
the two shaft angles, then the torso's free joints and a sprung tail's hinge in dof order
(fixed base 2, vertical 3, roll and pitch 4, free 5).  Every other joint angle is the closed-form
four-bar (``control.joint_coordinates``), so the loops are closed exactly: no constraint, no
drift, no solver.

The dynamics are Kane's equations over the bodies of the compiled MuJoCo model (its masses,
inertias, body and site frames; nothing else of MuJoCo is used).  Forward kinematics is
written here (a tree of hinges and slides), and for coordinates r with velocities rd:

    M(r) = sum_b m_b Jv_b^T Jv_b + Jw_b^T I_b Jw_b + G^T A G,
    c(r, rd) = sum_b Jv_b^T m_b (a0_b - g) + Jw_b^T (I_b al0_b + w_b x I_b w_b) + G^T A qdd0,

with Jv, Jw each body's COM and angular Jacobians (``jax.jacfwd`` of the poses), a0 and al0
its accelerations at rdd = 0 (a second directional derivative along rd), A the joints'
armature and G = dq/dr.  The motor torques come from the same controller as MJX's (its
feedforward is then this M and c), the water from the same strip wrench, the statistics from
the same experiments.  Integration is MuJoCo's semi-implicit Euler with the joints' damping
implicit (both ``sim.integrator`` values: the motors are set from outside, so damping is the
only velocity derivative either integrator would take).

It compiles in half MJX's time, runs at about MJX's rate on a CPU, and is an independent check
of MJX's dynamics: MJX converges to it as its time step and loop softness shrink
(tests/test_minimal.py, docs/minimal.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from . import control
from .model import Layout
from .params import RunParams, Static
from .signals import Kinematics, StepOut, initial_state, signals


def _static(**kw):
    return field(metadata={"static": True}, **kw)


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class MinimalModel:
    """The compiled model's bodies, joints and sites as arrays (stackable like an ``mjx.Model``)."""

    body_pos: jax.Array  # (nb, 3) in the parent's frame
    body_rot: jax.Array  # (nb, 3, 3)
    body_ipos: jax.Array  # (nb, 3) COM in the body's frame
    body_irot: jax.Array  # (nb, 3, 3) principal axes in the body's frame
    body_mass: jax.Array  # (nb,)
    body_inertia: jax.Array  # (nb, 3) principal moments
    jnt_pos: jax.Array  # (nj, 3) in the body's frame
    jnt_axis: jax.Array  # (nj, 3)
    site_pos: jax.Array  # (ns, 3)
    site_rot: jax.Array  # (ns, 3, 3)
    armature: jax.Array  # (nv,)
    damping: jax.Array  # (nv,)
    stiffness: jax.Array  # (nv,)
    qpos_spring: jax.Array  # (nv,)
    gravity: jax.Array  # (3,)
    timestep: jax.Array  # ()
    parent: tuple = _static()  # (nb,) parent body
    jnt_slide: tuple = _static()  # (nj,) True: slide, False: hinge
    jnt_dof: tuple = _static()  # (nj,)
    site_body: tuple = _static()  # (ns,)
    free_dofs: tuple = _static()  # dofs that are coordinates beside the shafts (torso, tail hinge)
    levels: tuple = _static()  # per depth of the tree: (its bodies, per joint slot: each body's joint or nj)


class State(NamedTuple):
    """The coordinates and their velocities (named as MJX's so the loop's checks read either)."""

    qpos: jax.Array  # (nr,) shaft angles, then the free dofs' coordinates
    qvel: jax.Array  # (nr,)


def _rot(quat) -> np.ndarray:
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, float))
    return out.reshape(3, 3)


def from_mujoco(mj: mujoco.MjModel, layout: Layout) -> MinimalModel:
    """The minimal model of a compiled robot (every joint 1-dof: hinges and slides only)."""
    types = set(mj.jnt_type.tolist())
    if not types <= {mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE}:
        raise ValueError(f"the minimal backend takes hinge and slide joints only, this model has types {types}")
    mech = set(np.asarray(layout.leg_dofs).ravel().tolist())
    ns = mj.nsite
    return MinimalModel(
        body_pos=mj.body_pos.copy(), body_rot=np.stack([_rot(q) for q in mj.body_quat]),
        body_ipos=mj.body_ipos.copy(), body_irot=np.stack([_rot(q) for q in mj.body_iquat]),
        body_mass=mj.body_mass.copy(), body_inertia=mj.body_inertia.copy(),
        jnt_pos=mj.jnt_pos.copy(), jnt_axis=mj.jnt_axis.copy(),
        site_pos=mj.site_pos.copy(), site_rot=np.stack([_rot(q) for q in mj.site_quat]) if ns else np.zeros((0, 3, 3)),
        armature=mj.dof_armature.copy(), damping=mj.dof_damping.copy(),
        stiffness=mj.jnt_stiffness[mj.dof_jntid].copy(), qpos_spring=mj.qpos_spring.copy(),
        gravity=mj.opt.gravity.copy(), timestep=np.asarray(mj.opt.timestep),
        parent=tuple(int(p) for p in mj.body_parentid),
        jnt_slide=tuple(bool(t == mujoco.mjtJoint.mjJNT_SLIDE) for t in mj.jnt_type),
        jnt_dof=tuple(int(d) for d in mj.jnt_dofadr),
        site_body=tuple(int(b) for b in mj.site_bodyid),
        free_dofs=tuple(d for d in range(mj.nv) if d not in mech),
        levels=_levels(mj),
    )


def _levels(mj: mujoco.MjModel) -> tuple:
    """The bodies by depth below the world, each depth with its joints slot by slot (nj pads a
    body with fewer joints than the most of its depth)."""
    depth = np.zeros(mj.nbody, int)
    for b in range(1, mj.nbody):
        depth[b] = depth[mj.body_parentid[b]] + 1
    out = []
    for d in range(1, depth.max() + 1):
        bodies = tuple(int(b) for b in np.nonzero(depth == d)[0])
        most = max(int(mj.body_jntnum[b]) for b in bodies)
        slots = tuple(tuple(int(mj.body_jntadr[b]) + k if k < mj.body_jntnum[b] else mj.njnt for b in bodies)
                      for k in range(most))
        out.append((bodies, slots))
    return tuple(out)


def coordinate_index(mm: MinimalModel, layout: Layout) -> np.ndarray:
    """The dof of each coordinate: the two shafts' crank dofs, then the free dofs."""
    return np.concatenate([np.asarray(layout.crank_dof), np.asarray(mm.free_dofs, int)]).astype(np.int32)


def joint_q(mm: MinimalModel, r, layout: Layout, links):
    """MuJoCo's joint coordinates (nv,) at minimal coordinates ``r``: the legs' by the closed-form four-bar."""
    q = control.joint_coordinates(r[:2], layout, links)
    place = np.zeros((layout.nv, len(mm.free_dofs)))
    place[list(mm.free_dofs), np.arange(len(mm.free_dofs))] = 1.0
    return q + jnp.asarray(place, r.dtype) @ r[2:]


# (Written as broadcast multiply-and-sum instead, these products and the sums over bodies ran
# slower on the CPU at batch 256: docs/minimal.md, Speed.)
def _mm(a, b):
    """a @ b over the last two axes."""
    return a @ b


def _mv(a, v):
    """a @ v over the last axes."""
    return (a @ v[..., None])[..., 0]


def _axis_rotation(axis, angle):
    """Rotations (k, 3, 3) by ``angle`` (k,) about the unit ``axis`` (k, 3) (Rodrigues)."""
    x, y, z = axis[:, 0], axis[:, 1], axis[:, 2]
    zero = jnp.zeros_like(x)
    k = jnp.stack([zero, -z, y, z, zero, -x, -y, x, zero], axis=-1).reshape(-1, 3, 3)
    s, c = jnp.sin(angle)[:, None, None], jnp.cos(angle)[:, None, None]
    return jnp.eye(3, dtype=angle.dtype) + s * k + (1.0 - c) * _mm(k, k)


def body_frames(mm: MinimalModel, q):
    """World position (nb, 3) and rotation (nb, 3, 3) of every body frame at joint coordinates ``q``.

    MuJoCo's convention: a body's frame is its parent's moved by (body_pos, body_quat), then
    each of its joints in order: a slide translates along its axis, a hinge turns about its
    axis through its anchor.  The bodies of one depth of the tree are moved together (a few
    wide operations instead of one small one per body: the step's cost is their count).
    """
    dtype = q.dtype
    nj = len(mm.jnt_slide)
    q_ext = jnp.concatenate([q, jnp.zeros(1, dtype)])  # index nv: a placeholder joint's zero
    axes = jnp.concatenate([mm.jnt_axis, jnp.array([[0.0, 1.0, 0.0]], dtype)])
    anchors = jnp.concatenate([mm.jnt_pos, jnp.zeros((1, 3), dtype)])
    pos, rot = jnp.zeros((1, 3), dtype), jnp.eye(3, dtype=dtype)[None]  # rows in ``order``: the world first
    order = [0]
    for bodies, slots in mm.levels:
        b = np.asarray(bodies, np.int32)  # int32 indices: int64 ones warn in a process that ran x64 before
        rows = np.asarray([order.index(mm.parent[i]) for i in bodies], np.int32)
        m = _mm(rot[rows], mm.body_rot[b])
        x = pos[rows] + _mv(rot[rows], mm.body_pos[b])
        for joints in slots:  # the k-th joint of each body of the level (nj: none)
            j = np.asarray(joints, np.int32)
            dof = np.asarray([mm.jnt_dof[i] if i < nj else len(q) for i in joints], np.int32)
            slide = np.asarray([i < nj and mm.jnt_slide[i] for i in joints], float)
            qj, ax, jp = q_ext[dof], axes[j], anchors[j]
            x = x + _mv(m, ax) * (qj * slide)[:, None]
            anchor = x + _mv(m, jp)
            m = _mm(m, _axis_rotation(ax, qj * (1.0 - slide)))
            x = anchor - _mv(m, jp)
        pos, rot = jnp.concatenate([pos, x]), jnp.concatenate([rot, m])
        order += list(bodies)
    back = np.argsort(order).astype(np.int32)  # rows back into body order
    return pos[back], rot[back]


def _vee(a):
    """The vector of the skew part of (..., 3, 3) ``a``."""
    s = 0.5 * (a - jnp.swapaxes(a, -1, -2))
    return jnp.stack([s[..., 2, 1], s[..., 0, 2], s[..., 1, 0]], axis=-1)


def _angular(jrot, rt):
    """Rotational Jacobians (b, n, 3) from frames' derivatives (b, 3, 3, n) and the frames' transposes."""
    return _vee(_mm(jnp.moveaxis(jrot, -1, 1), rt[:, None]))


def _gram(a, b):
    """sum_b,i a[b, n, i] b[b, k, i]: (n, k) from two stacks of Jacobians (b, n, 3)."""
    return jnp.einsum("bni,bki->nk", a, b)


def _project(jac, f):
    """sum_b jac[b]^T f[b]: (n,) from Jacobians (b, n, 3) and vectors (b, 3)."""
    return jnp.einsum("bni,bi->n", jac, f)


def _joint_gram(g, diag):
    """G^T diag(d) G (n, n) of a joint-space Jacobian G (nv, n)."""
    return g.T @ (diag[:, None] * g)


def _joint_project(g, f):
    """G^T f (n,) of a joint-space Jacobian G (nv, n)."""
    return g.T @ f


def _poses(mm: MinimalModel, layout: Layout, links, sites):
    """r -> (COM positions, principal frames of bodies 1.., positions and frames of ``sites``, joint q)."""
    def poses(r):
        q = joint_q(mm, r, layout, links)
        x, m = body_frames(mm, q)
        com = x[1:] + _mv(m[1:], mm.body_ipos[1:])
        frame = _mm(m[1:], mm.body_irot[1:])
        sb = np.asarray([mm.site_body[s] for s in sites], np.int32)
        si = np.asarray(sites, np.int32)
        sx = x[sb] + _mv(m[sb], mm.site_pos[si])
        sm = _mm(m[sb], mm.site_rot[si])
        return com, frame, sx, sm, q
    return poses


def dynamics(mm: MinimalModel, state: State, layout: Layout, links):
    """Mass matrix (nr, nr), bias c (nr,), passive force (nr,), implicit damping (nr, nr) and the
    sites' kinematics (positions, frames, translational and rotational Jacobians (k, nr, 3)).

    The sites are the four pads, then the tail's plate where there is one.
    """
    sites = [*np.asarray(layout.pad_site).tolist(), *([layout.tail_site] if layout.tail_site >= 0 else [])]
    poses = _poses(mm, layout, links, sites)
    r, rd = state.qpos, state.qvel
    # Poses, their rates along rd, and their second rates at rdd = 0 (one nested forward pass).
    (p0, p1), (_, p2) = jax.jvp(lambda x: jax.jvp(poses, (x,), (rd,)), (r,), (rd,))
    jac = jax.jacfwd(poses)(r)  # each output with a trailing (nr,) axis
    com, frame, sx, sm, q = p0
    jv, jframe, jsx, jsm, gq = jac
    rt = jnp.swapaxes(frame, -1, -2)
    jw = _angular(jframe, rt)  # (nb, nr, 3)
    w = _vee(_mm(p1[1], rt))  # (nb, 3) angular velocities
    a0 = p2[0]  # COM accelerations at rdd = 0
    al0 = _vee(_mm(p2[1], rt))  # angular accelerations at rdd = 0 (the skew part of Rdd R^T)
    inertia = _mm(frame, mm.body_inertia[1:, :, None] * rt)  # world-frame inertia tensors
    mass = mm.body_mass[1:]
    jv = jnp.moveaxis(jv, -1, 1)  # (nb, nr, 3)
    m_r = _gram(jv, mass[:, None, None] * jv) + _gram(jw, _mv(inertia[:, None], jw)) + _joint_gram(gq, mm.armature)
    iw = _mv(inertia, w)
    c_r = (_project(jv, mass[:, None] * (a0 - mm.gravity)) + _project(jw, _mv(inertia, al0) + jnp.cross(w, iw))
           + _joint_project(gq, mm.armature * p2[4]))
    passive = _joint_project(gq, -mm.stiffness * (q - mm.qpos_spring) - mm.damping * p1[4])
    damping = _joint_gram(gq, mm.damping)
    site_jacp = jnp.moveaxis(jsx, -1, 1)
    site_jacr = _angular(jsm, jnp.swapaxes(sm, -1, -2))
    return m_r, c_r, passive, damping, (sx, sm, site_jacp, site_jacr), com[0]


def initial_data(mm: MinimalModel, params: RunParams, static: Static) -> State:
    """The state at t = 0: MJX's initial state (``signals.initial_state``) read at the coordinates."""
    q, qvel = initial_state(params, static, mm.timestep.dtype)
    idx = coordinate_index(mm, static.layout)  # numpy: constant indices
    return State(q[idx], qvel[idx])


def kinematics(mm: MinimalModel, state: State, layout: Layout, sites, com) -> Kinematics:
    """What the shared water/controller step reads (``signals.Kinematics``), from ``dynamics``' sites and COM."""
    sx, sm, jp, jr = sites
    idx = coordinate_index(mm, layout)
    zero = jnp.zeros((), state.qpos.dtype)

    def coord(dof, x):  # the coordinate of a free dof (0 when the model lacks it)
        return x[int(np.nonzero(idx == dof)[0][0])] if dof >= 0 else zero

    tail = {}
    if layout.tail_site >= 0:
        tail = dict(tail_pos=sx[4], tail_rot=sm[4], tail_jacp=jp[4], tail_jacr=jr[4])
    return Kinematics(sx[:4], sm[:4], jp[:4], jr[:4], state.qvel, com, state.qpos[:2], state.qvel[:2],
                      coord(layout.torso_roll_dof, state.qpos), -coord(layout.torso_pitch_dof, state.qpos),
                      coord(layout.torso_x_dof, state.qvel), jnp.zeros(4, state.qpos.dtype), **tail)


def shaft_basis(state: State):
    """The controller's basis in these coordinates: G selects the shafts (coordinates 0 and 1), dG/dt = 0."""
    nr = state.qpos.shape[0]
    return jnp.eye(nr, 2, dtype=state.qpos.dtype), jnp.zeros(nr, state.qpos.dtype)


def step(mm: MinimalModel, state: State, t, params: RunParams, static: Static) -> tuple[State, StepOut]:
    """Advance one time step from ``t`` with fresh water forces and motor torques (as ``rollout.step``)."""
    m_r, c_r, passive, damping, sites, com = dynamics(mm, state, static.layout, params.link_lengths)
    basis = shaft_basis(state)
    tau, q_water, out = signals(kinematics(mm, state, static.layout, sites, com), m_r, c_r, basis, t, params, static)
    dt = mm.timestep
    force = q_water + basis[0] @ tau + passive - c_r
    qacc = jnp.linalg.solve(m_r + dt * damping, force)
    qvel = state.qvel + dt * qacc
    return State(state.qpos + dt * qvel, qvel), out
