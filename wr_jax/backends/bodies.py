"""The joint tree's forward kinematics from the model's arrays, unrolled over its bodies.

MuJoCo's ``mj_kinematics`` for hinges and slides (the joints this robot has): each body's frame
is its parent's moved by ``body_pos`` and turned by ``body_quat``, then each of its joints in
order turns it about the joint's axis through the joint's anchor (a hinge) or moves it along the
axis (a slide), by ``qpos - qpos0``.  The structure (parents, joints, dofs) is the layout's, static;
the numbers (positions, axes, quaternions) are the model's arrays, which may be traced (a design
derivative's tangent rides on them).

Written out per body, with 3 x 3 products as multiplies and sums: no gathers, scatters or scans,
which is what MJX's generic tree costs on a CPU and a GPU (issue 46).  The legs' links and the tail
(``Layout.y_hinged``: unrotated bodies hinged about their own y axis through their origin, by the
builder's construction) turn their parent's frame by two columns' sines and cosines instead.
The exact engine differentiates these frames in its coordinates to get its equations of motion
(``exact.dynamics``); MJX's tree (``tree.smooth``) stays their reference
(``exact.dynamics_mjx``, tests/backends/test_exact.py).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from wr_jax.physics.model import Layout

HINGE, SLIDE = 3, 2  # mujoco.mjtJoint


def mm(a, b):
    """``a @ b`` over the last two axes as a multiply and a sum (fused by XLA; under a vmap a dot
    is a library call a product)."""
    return (a[..., :, :, None] * b[..., None, :, :]).sum(-2)


def mv(a, v):
    """``a @ v`` over the last axes as a multiply and a sum."""
    return (a * v[..., None, :]).sum(-1)


def quat_mat(q):
    """Rotation matrix (..., 3, 3) of the unit quaternions ``q`` (..., 4) (w, x, y, z).

    In the homogeneous form (w^2 + x^2 - y^2 - z^2 on the diagonal, not 1 - 2 (y^2 + z^2)), as
    MJX's ``quat_to_mat``: equal for a unit quaternion, and so is its derivative along a model
    tangent that is not tangent to the unit sphere (a design derivative's)."""
    w, x, y, z = (q[..., i] for i in range(4))
    ww, xx, yy, zz = w * w, x * x, y * y, z * z
    rows = (
        (ww + xx - yy - zz, 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), ww - xx + yy - zz, 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), ww - xx - yy + zz),
    )
    return jnp.stack([jnp.stack(r, axis=-1) for r in rows], axis=-2)


def axis_mat(axis, angle):
    """Rotation (3, 3) by ``angle`` about the unit ``axis`` (Rodrigues: I + s K + (1 - c) K^2)."""
    zero = jnp.zeros_like(axis[0])
    k = jnp.stack(
        [
            jnp.stack([zero, -axis[2], axis[1]]),
            jnp.stack([axis[2], zero, -axis[0]]),
            jnp.stack([-axis[1], axis[0], zero]),
        ]
    )
    return jnp.eye(3, dtype=k.dtype) + jnp.sin(angle) * k + (1.0 - jnp.cos(angle)) * mm(k, k)


def frames(m, q, layout: Layout) -> tuple[jax.Array, jax.Array]:
    """(xpos (nbody, 3), xmat (nbody, 3, 3)): every body frame at joint coordinates ``q`` (nv,)."""
    dtype = q.dtype
    assert layout.body_parent is not None, "a layout without its joint tree (model.layout)"
    xpos, xmat = [jnp.zeros(3, dtype)], [jnp.eye(3, dtype=dtype)]
    for b in range(1, len(layout.body_joints)):
        p = int(layout.body_parent[b])
        pos = xpos[p] + mv(xmat[p], m.body_pos[b].astype(dtype))
        if layout.y_hinged and layout.y_hinged[b]:  # a leg's link or the tail: turns about y only
            mat = xmat[p]
            for _, _, dof in layout.body_joints[b]:
                angle = q[dof] - m.qpos0[dof].astype(dtype)
                c, s = jnp.cos(angle), jnp.sin(angle)
                mat = jnp.stack(
                    [c * mat[:, 0] - s * mat[:, 2], mat[:, 1], s * mat[:, 0] + c * mat[:, 2]],
                    axis=1,
                )
            xpos.append(pos)
            xmat.append(mat)
            continue
        mat = mm(xmat[p], quat_mat(m.body_quat[b].astype(dtype)))
        for j, kind, dof in layout.body_joints[b]:
            axis, at = m.jnt_axis[j].astype(dtype), m.jnt_pos[j].astype(dtype)
            value = q[dof] - m.qpos0[dof].astype(dtype)
            if kind == HINGE:
                anchor = pos + mv(mat, at)
                mat = mm(mat, axis_mat(axis, value))
                pos = anchor - mv(mat, at)
            elif kind == SLIDE:
                pos = pos + mv(mat, axis) * value
            else:
                raise NotImplementedError(f"joint {j}: type {kind} (only hinges and slides)")
        xpos.append(pos)
        xmat.append(mat)
    return jnp.stack(xpos), jnp.stack(xmat)


def vee(s):
    """The vector w (..., 3) of a skew-symmetric ``s`` = [w]x (..., 3, 3)."""
    return jnp.stack([s[..., 2, 1], s[..., 0, 2], s[..., 1, 0]], axis=-1)
