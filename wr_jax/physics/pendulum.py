"""Roll pendulum of paper §VI (eq. 14-15) and the minimum roll inertia for stability.

The water under each side is a linear spring (Assumption 2): a foot pressed D into the water
gives f_l = A D, with D = (W_a/2) sin(theta) + l0 sin(pi theta / (2 theta_max)) cos(theta)
and A = 2 f_max / (W_a sin(theta_max) + 2 l0 cos(theta_max)), so that f_l = f_max at the
largest displacement.  The moment n_s = -(W_a/2) f_l cos(theta) gives

    theta'' = -A W_a^2 sin(2 theta) / (8 I) - A l0 W_a sin(pi theta / (2 theta_max)) cos^2(theta) /
    (2 I),

eq. 15 with the factor A restored in its second term (docs/roll.md: the paper's printed
second term has lost it; the units only work with it).  The roll frequency is that of the
oscillation released from rest at theta_max.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

THETA_MAX = math.radians(30)  # the paper's release angle

# Gauss-Legendre nodes on [0, 1] for the quarter-period integral (smooth after substitution).
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(64)


def _spring_constant(f_max, axis_width, l0, theta_max):
    """A (N/m): the spring constant that gives f_max at the largest foot displacement."""
    return 2.0 * f_max / (axis_width * jnp.sin(theta_max) + 2.0 * l0 * jnp.cos(theta_max))


def _potential_drop(theta, delta, a, inertia, axis_width, l0, theta_max):
    """V(theta_max) - V(theta) (rad^2/s^2), V the potential of eq. 15 per unit inertia.

    Written with delta = theta_max - theta and products of sines (cos x - cos y =
    2 sin((x + y)/2) sin((y - x)/2)), so that no cancellation occurs near the turning point,
    where the quarter-period integrand is most sensitive; float32 then suffices.
    """
    k = jnp.pi / (2.0 * theta_max)
    s = theta_max + theta
    first = a * axis_width**2 / (8.0 * inertia) * jnp.sin(s) * jnp.sin(delta)
    eps = k - 2.0  # the (k - 2) term vanishes in the limit k = 2 (theta_max = 45 deg)
    small = jnp.abs(eps) < 1e-6
    safe = jnp.where(small, 1.0, eps)
    third = jnp.where(
        small, 0.0, jnp.sin(eps * s / 2.0) * jnp.sin(eps * delta / 2.0) / (2.0 * safe)
    )
    integral = (
        jnp.sin(k * s / 2.0) * jnp.sin(k * delta / 2.0) / k
        + jnp.sin((k + 2.0) * s / 2.0) * jnp.sin((k + 2.0) * delta / 2.0) / (2.0 * (k + 2.0))
        + third
    )
    return first + a * l0 * axis_width / (2.0 * inertia) * integral


def acceleration(theta, inertia, f_max, axis_width, l0=0.04672, theta_max=THETA_MAX):
    """Right-hand side of eq. 15 (rad/s^2)."""
    a = _spring_constant(f_max, axis_width, l0, theta_max)
    return -a * axis_width**2 * jnp.sin(2.0 * theta) / (
        8.0 * inertia
    ) - a * l0 * axis_width * jnp.sin(jnp.pi * theta / (2.0 * theta_max)) * jnp.cos(theta) ** 2 / (
        2.0 * inertia
    )


@jax.jit
def _frequency(inertia, f_max, axis_width, l0, theta_max):
    a = _spring_constant(f_max, axis_width, l0, theta_max)
    # Quarter period: integral of d theta / sqrt(2 (V(theta_max) - V(theta))) from 0 to theta_max.
    # theta = theta_max sin(phi) removes the endpoint's inverse-square-root singularity.
    phi = (jnp.asarray(_NODES, jnp.result_type(float)) + 1.0) * (jnp.pi / 4.0)
    w = jnp.asarray(_WEIGHTS, phi.dtype) * (jnp.pi / 4.0)
    theta = theta_max * jnp.sin(phi)
    delta = (
        2.0 * theta_max * jnp.sin(jnp.pi / 4.0 - phi / 2.0) ** 2
    )  # theta_max (1 - sin phi), exactly
    drop = _potential_drop(theta, delta, a, inertia, axis_width, l0, theta_max)
    integrand = theta_max * jnp.cos(phi) / jnp.sqrt(2.0 * drop)
    return 1.0 / (4.0 * jnp.sum(w * integrand))


def pendulum_frequency(inertia, f_max, axis_width, l0=0.04672, theta_max=THETA_MAX):
    """Roll oscillation frequency (Hz) of the eq. 15 pendulum released from rest at theta_max.

    Args:
      inertia: roll moment of inertia I (kg m^2).
      f_max: largest water force on a side (N), |f_lift,max| + |f_lift,min| from the fixed base.
      axis_width: W_a, lateral distance between the leg axes (m).
      l0: largest foot penetration depth (m), paper 4.672 cm.
      theta_max: release angle (rad), paper 30 deg.

    Broadcasts over array inputs (and vmaps); accurate to ~1e-10 relative (64-point
    Gauss-Legendre after a substitution that makes the integrand smooth).
    """
    args = jnp.broadcast_arrays(
        *(
            jnp.asarray(x, jnp.result_type(float))
            for x in (inertia, f_max, axis_width, l0, theta_max)
        )
    )
    flat = [x.reshape(-1) for x in args]
    return jax.vmap(_frequency)(*flat).reshape(args[0].shape)


def minimum_inertia(running_frequency, f_max, axis_width, l0=0.04672, theta_max=THETA_MAX):
    """Smallest roll inertia (kg m^2) whose pendulum roll frequency is below ``running_frequency``
    (Hz).

    theta'' scales as 1/I, so the roll frequency scales as I^(-1/2): f_roll(I) = f_roll(1) / sqrt(I)
    and the boundary f_roll(I_min) = f_run is I_min = (f_roll(1) / f_run)^2.  Both sides in Hz.
    """
    f_unit = pendulum_frequency(1.0, f_max, axis_width, l0, theta_max)
    return (f_unit / jnp.asarray(running_frequency)) ** 2
