"""Crank velocity controllers (paper §II): critical-gain feedback plus inverse-dynamics feedforward.

Each motor tracks the reference angle phi_d(t) = phi_0 + s 2 pi f t (s the crank direction).
The commanded shaft acceleration is the critically damped law

    a_cmd = omega_n^2 (phi_d - phi) + 2 omega_n (omega_d - omega),

so the tracking error obeys e'' + 2 omega_n e' + omega_n^2 e = 0 (the fastest decay without
overshoot, the paper's "critical gain").  The torque that produces it is found by inverse
dynamics of the closed chains: with the joint coordinates q(phi) of the closed-form four-bar
and G = dq/dphi (nv x 2), the motor torques are

    tau = G^T [ M (G a_cmd + dG/dt omega) + c - Q_water ],

the principle of virtual work (constraint forces do no work along G), which is the reduced
equation (8) of the paper.  M and c (bias: Coriolis + gravity) come from MJX at the current
state, Q_water from the water wrench of the same step.  Torso dofs, where the base moves, get
no row in G: their acceleration is taken as zero in the feedforward and left to the feedback.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from wr_jax.physics.kinematics import LinkLengths, leg_joint_angles
from wr_jax.physics.model import Layout


def joint_coordinates(shaft, layout: Layout, links: LinkLengths):
    """(nv,) joint coordinates of the mechanism dofs at shaft angles ``shaft`` (2,); others 0."""
    phi_ref = jnp.asarray(layout.leg_phi_ref, shaft.dtype)
    # The four legs at once (the leg functions broadcast over leading axes): one traced copy of
    # the four-bar, not four, in every step's feedforward and its two derivatives.
    angles = leg_joint_angles(
        phi_ref + shaft[np.asarray(layout.leg_motor, np.int32)], phi_ref, links
    )  # (4, 3)
    # Placed by a gather with constant indices (no scatter: a batched scatter is slow on GPUs).
    # Two legs share each crank dof; it takes the value of the later leg, as a loop would write.
    source = np.full(layout.nv, 12)  # index into the flattened angles; 12 = the appended zero
    for leg in range(4):
        source[layout.leg_dofs[leg]] = 3 * leg + np.arange(3)
    return jnp.concatenate([angles.reshape(-1), jnp.zeros(1, angles.dtype)])[source]


def kinematic_basis(shaft, shaft_vel, layout: Layout, links: LinkLengths):
    """G = dq/dphi (nv, 2) and the velocity-product acceleration dG/dt omega (nv,)."""

    def qdot(s):
        return jax.jvp(lambda x: joint_coordinates(x, layout, links), (s,), (shaft_vel,))[1]

    g = jax.jacfwd(lambda x: joint_coordinates(x, layout, links))(shaft)
    bias_acc = jax.jvp(qdot, (shaft,), (shaft_vel,))[1]
    return g, bias_acc


def reference(t, frequency, phase0, direction):
    """Reference shaft angles (2,) and speeds (2,) at time t."""
    omega = direction * 2.0 * jnp.pi * frequency
    return phase0 + omega * t, jnp.full_like(phase0, omega)


def motor_torque(mass_matrix, bias, q_water, shaft, shaft_vel, t, params, basis, feedforward=True):
    """Motor torques (2,) in N m for the current state, in any generalized coordinates (n of them).

    Args:
      mass_matrix: (n, n) joint-space inertia M.
      bias: (n,) c = Coriolis, centrifugal and gravity forces (MuJoCo's qfrc_bias).
      q_water: (n,) generalized water force of this step.
      shaft, shaft_vel: (2,) measured shaft angles (rad) and speeds (rad/s).
      t: time (s).
      params: the run's :class:`~wr_jax.physics.params.RunParams`.
      basis: (G, dG/dt omega) of the coordinates: :func:`kinematic_basis` for MuJoCo's joints; a
        selection and zeros where the shaft angles are coordinates themselves
        (``wr_jax.backends.exact``).
      feedforward: if False, only the inertia-scaled feedback G^T M G a_cmd is applied.
    """
    phi_d, omega_d = reference(t, params.frequency, params.phase0, params.direction)
    wn = params.natural_frequency
    a_cmd = wn * wn * (phi_d - shaft) + 2.0 * wn * (omega_d - shaft_vel)
    g, bias_acc = basis
    if not feedforward:
        return g.T @ mass_matrix @ g @ a_cmd
    return g.T @ (mass_matrix @ (g @ a_cmd + bias_acc) + bias - q_water)
