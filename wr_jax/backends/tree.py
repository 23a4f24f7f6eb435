"""MJX's dynamics of the joint tree at given joint coordinates, and what the water reads of it.

The soft-loop engine (``wr_jax.backends.rollout``) runs MJX's whole step and reads the pads
(positions, frames, Jacobians) here (:func:`kinematics`).  The exact engine's reference,
``exact.dynamics_mjx``, runs only the smooth stages here at the closed-form loops' joint angles and
projects their mass matrix and bias onto its free coordinates; the engine itself differentiates
the bodies' motion in those coordinates (``wr_jax.backends.bodies``, ``exact.dynamics``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from wr_jax.backends._mjx import mjx
from wr_jax.physics.model import Layout
from wr_jax.physics.signals import Kinematics


@jax.jit
def smooth(m: mjx.Model, qpos, qvel) -> mjx.Data:
    """The tree at (qpos, qvel) with no constraint rows and no solver: body and site frames
    (``kinematics``), COM-based dof axes (``com_pos``), the CRB mass matrix with the joints'
    armature on its diagonal (``crb``), body velocities (``com_vel``), the RNE bias
    (Coriolis, centrifugal, gyroscopic, gravity: ``rne``) and the springs and dampers (``passive``).

    Jitted at module level: every program of a process over one model structure traces MJX
    once (JAX caches the trace by the arguments' types; XLA inlines it into each program).
    """
    d = mjx.make_data(m)
    d = d.replace(qpos=qpos.astype(d.qpos.dtype), qvel=qvel.astype(d.qvel.dtype))
    d = mjx.com_pos(m, mjx.kinematics(m, d))
    d = mjx.rne(m, mjx.com_vel(m, mjx.crb(m, d)))
    return mjx.passive(m, d)


def point_jacobians(d: mjx.Data, points, dof_mask):
    """(k, nv, 3) translational and rotational Jacobians of ``points`` (k, 3) of bodies under the
    torso, each moved by the dofs of its row of ``dof_mask`` (k, nv) (MuJoCo's ``mj_jac`` from
    cdof)."""
    root = d.subtree_com[1]  # every pad's root body is the torso (body 1)
    mask = jnp.asarray(dof_mask, d.qpos.dtype)[..., None]
    cdof = d.cdof
    jacp = cdof[None, :, 3:] + jnp.cross(cdof[None, :, :3], (points - root)[:, None, :])
    return jacp * mask, cdof[None, :, :3] * mask


def kinematics(d: mjx.Data, layout: Layout, loop_gap) -> Kinematics:
    """What the water and the controller read of the tree ``d`` (after ``fwd_velocity`` or
    :func:`smooth`), in MuJoCo's joint coordinates (nv)."""
    pos = d.site_xpos[layout.pad_site]
    jacp, jacr = point_jacobians(d, pos, layout.pad_dof_mask)
    zero = jnp.zeros((), pos.dtype)
    tail = {}
    if layout.tail_site >= 0 and layout.tail_dof_mask is not None:  # the mask comes with the site
        tp = d.site_xpos[layout.tail_site][None]
        tj, tr = point_jacobians(d, tp, layout.tail_dof_mask[None])
        tail = dict(
            tail_pos=tp[0], tail_rot=d.site_xmat[layout.tail_site], tail_jacp=tj[0], tail_jacr=tr[0]
        )
    if layout.torso_dof_mask is not None:  # a free torso: its hull meets the water
        hj, hr = point_jacobians(d, d.xpos[1][None], layout.torso_dof_mask[None])
        tail.update(torso_rot=d.xmat[1], torso_jacp=hj[0], torso_jacr=hr[0])
    return Kinematics(
        pos,
        d.site_xmat[layout.pad_site],
        jacp,
        jacr,
        d.qvel,
        d.xpos[1] if layout.com_site < 0 else d.site_xpos[layout.com_site],
        d.xpos[1],
        d.qpos[layout.crank_dof],
        d.qvel[layout.crank_dof],
        d.qpos[layout.torso_roll_dof] if layout.torso_roll_dof >= 0 else zero,
        -d.qpos[layout.torso_pitch_dof] if layout.torso_pitch_dof >= 0 else zero,
        d.qvel[layout.torso_x_dof] if layout.torso_x_dof >= 0 else zero,
        loop_gap,
        **tail,
    )
