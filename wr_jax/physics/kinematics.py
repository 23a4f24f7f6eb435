"""Closed-form kinematics of one four-bar leg (paper Fig. 2, geometry in docs/model.md).

Coordinates are those of the mechanism plane: ``u`` along the body axis pointing from the crank
axis O to the rocker pivot C (that is, towards the robot's rear), ``z`` up, O at the origin.
All lengths in metres, angles in radians.  The crank angle ``phi`` is measured from +u towards
+z; increasing ``phi`` moves the crank pin forward at the top of its circle ("car wheel" sense).

These functions are the independent reference for the MJX foot path, and they give the joint
coordinates (and their derivatives) that the inverse-dynamics feedforward needs.  They take
numpy or JAX values: inside a trace (the step, its derivatives) they are jax.numpy; on host
values (building the MJCF, reach, figures) numpy in float64, since every eager jax.numpy
operation there was a small program compiled on first use (~130 of them, ~5 s, in a quick report).
"""

from __future__ import annotations

from typing import NamedTuple, TypeAlias

import jax
import jax.numpy as jnp
import numpy as np


def _xp(*args):
    """jax.numpy where any input is a JAX array or tracer, else numpy."""
    return jnp if any(isinstance(x, jax.Array) for x in jax.tree_util.tree_leaves(args)) else np


# A length or angle: a number, or an array of them (numpy, or traced by JAX).
Number: TypeAlias = float | np.ndarray | jax.Array


class LinkLengths(NamedTuple):
    """Link lengths (m) of one leg: ground l1, crank l2, coupler l3, rocker l4, extension l5."""

    l1: Number
    l2: Number
    l3: Number
    l4: Number
    l5: Number


class LegPose(NamedTuple):
    """Points (u, z) in m and link angles in rad of one leg at one crank angle."""

    crank_pin: jnp.ndarray  # A, (2,) (numpy arrays for numpy inputs)
    rocker_pin: jnp.ndarray  # B, (2,)
    foot: jnp.ndarray  # F, pad centre, (2,)
    coupler_angle: jnp.ndarray  # theta3, angle of B - A
    rocker_angle: jnp.ndarray  # theta4, angle of B - C


def leg_pose(phi, links: LinkLengths) -> LegPose:
    """Assemble the leg at crank angle ``phi`` on the branch that puts the foot below the crank.

    B is the intersection of the circle of radius l3 about A and of radius l4 about C lying
    to the left of the ray A -> C (the "upper" branch); the foot F = A - l5 (B - A) / l3 is then
    below the crank axis for the whole cycle (u in [-7.51, -1.95] cm, z in [-7.50, 0.20] cm
    for the paper's links).
    """
    xp = _xp(phi, links)
    phi = xp.asarray(phi)
    a = links.l2 * xp.stack([xp.cos(phi), xp.sin(phi)], axis=-1)
    c = xp.asarray([links.l1, 0.0])
    ac = c - a
    dist = xp.linalg.norm(ac, axis=-1, keepdims=True)
    e = ac / dist
    along = (links.l3**2 - links.l4**2 + dist**2) / (2.0 * dist)
    # Clamp guards the square root at a (non-Grashof) dead point; the paper's links never reach it.
    across = xp.sqrt(xp.maximum(links.l3**2 - along**2, 0.0))
    perp = xp.stack([-e[..., 1], e[..., 0]], axis=-1)
    b = a + along * e + across * perp
    foot = a - links.l5 * (b - a) / links.l3
    theta3 = xp.arctan2(b[..., 1] - a[..., 1], b[..., 0] - a[..., 0])
    theta4 = xp.arctan2(b[..., 1] - c[1], b[..., 0] - c[0])
    return LegPose(a, b, foot, theta3, theta4)


def pad_normal(coupler_angle):
    """Stroke-face normal n = (sin theta3, -cos theta3) in the (u, z) plane."""
    xp = _xp(coupler_angle)
    return xp.stack([xp.sin(coupler_angle), -xp.cos(coupler_angle)], axis=-1)


def pad_axes_torso(coupler_angle, mount=0.0):
    """Pad axes (..., 3, 3) in the torso frame: columns lateral (+y), in-plane, stroke-face normal.

    The mechanism plane's (u, z) maps to the torso's (x, z) as x = x_O - u (u points rearward),
    so the normal (n_u, n_z) becomes (-n_u, 0, n_z).  ``mount`` (rad, ``robot.pad_angle``) turns
    the pad on the coupler about the hinge axis, in the coupler angle's own sense.
    """
    xp = _xp(coupler_angle, mount)
    n_uz = pad_normal(coupler_angle + mount)
    n = xp.stack([-n_uz[..., 0], xp.zeros_like(n_uz[..., 0]), n_uz[..., 1]], axis=-1)
    lateral = xp.broadcast_to(xp.asarray([0.0, 1.0, 0.0], n.dtype), n.shape)
    return xp.stack([lateral, xp.cross(n, lateral), n], axis=-1)


def to_torso(p_uz, x_o, h_com):
    """Mechanism-plane points (..., 2) as torso-frame (x, 0, z) of a leg whose crank axis is at
    x_O."""
    xp = _xp(p_uz, x_o, h_com)
    p_uz = xp.asarray(p_uz)
    return xp.stack(
        [x_o - p_uz[..., 0], xp.zeros_like(p_uz[..., 0]), -h_com + p_uz[..., 1]], axis=-1
    )


def leg_joint_angles(phi, phi_ref, links: LinkLengths):
    """Relative joint angles (crank, coupler, rocker) of a leg assembled at ``phi_ref``.

    The MJCF is written at ``phi_ref`` with every joint at zero, so the hinge angles at ``phi``
    are the changes of the absolute link angles: the crank turns by phi - phi_ref, the coupler
    relative to the crank by (theta3 - phi) - (theta3_ref - phi_ref), the rocker by
    theta4 - theta4_ref.  A hinge about +y increases the (u, z) angle, so no sign flips occur.
    """
    pose = leg_pose(phi, links)
    ref = leg_pose(phi_ref, links)
    coupler = (pose.coupler_angle - phi) - (ref.coupler_angle - phi_ref)
    rocker = pose.rocker_angle - ref.rocker_angle
    return _xp(phi, phi_ref, links).stack([phi - phi_ref, coupler, rocker], axis=-1)
