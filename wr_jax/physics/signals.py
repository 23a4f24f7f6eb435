"""What a step computes from the kinematics, whatever the backend: water wrench, motor torques,
signals.

The exact engine (``exact``), the soft-loop MJX engine (``rollout``) and C MuJoCo (``native``) each
compute the pads' positions, frames and Jacobians in their own coordinates and pass them here
as :class:`Kinematics`; the water (``water.foot_wrench``), the controller (``control``) and the
per-step signals the experiments fold (:class:`StepOut`) are written once.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from wr_jax.physics import control
from wr_jax.physics.params import RunParams, Static
from wr_jax.physics.water import (
    Cavity,
    cavity_init,
    cavity_step,
    foot_wrench,
    hull_wrench,
    seal_time,
)
from wr_jax.physics.water_kernel import foot_wrench_pallas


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
    roll_moment: jax.Array  # water moment about the COM's x axis (pads, tail plate, hull), N m
    height: jax.Array  # COM height above the free surface, m
    roll_angle: jax.Array  # torso roll, rad (0 when the torso cannot roll)
    pitch_angle: jax.Array  # torso pitch, nose up, rad (0 when the torso cannot pitch)
    pitch_moment: jax.Array  # water moment about the COM's pitch (y) axis, nose up, N m
    surge_velocity: jax.Array  # torso forward velocity, m/s (0 when it cannot surge)
    tail_force: (
        jax.Array
    )  # (3,) water force on the tail's plate, N (0 without one; not in pad_force)
    hull_force: (
        jax.Array
    )  # (3,) water force on the hull, N (0 when the torso is held; not in pad_force)
    hull_volume: jax.Array  # the hull's immersed volume, m^3
    hull_clearance: (
        jax.Array
    )  # the underside's lowest corner above the surface, m (NaN when the torso is held)
    cavity: Cavity  # the pads' air cavities after this step: the next step's memory (water.cavity)


def initial_state(params: RunParams, static: Static, dtype) -> tuple[jax.Array, jax.Array]:
    """(qpos, qvel) at t = 0 (all joints are 1-dof, so qpos and qvel are both (nv,))."""
    phase0 = params.phase0.astype(dtype)
    omega = jnp.full_like(phase0, params.direction * 2.0 * jnp.pi * params.frequency)
    links = params.link_lengths
    q = control.joint_coordinates(phase0, static.layout, links)
    g, _ = control.kinematic_basis(phase0, omega, static.layout, links)
    qvel = g @ omega
    z = static.layout.torso_z_dof
    if (
        z >= 0
    ):  # free body: the slide's coordinate is the COM height (all joints 1-dof: qpos ~ dofs)
        q = q.at[z].set(params.height)
        qvel = qvel.at[z].set(params.velocity)
    if static.layout.torso_roll_dof >= 0:
        q = q.at[static.layout.torso_roll_dof].set(params.roll0)
    if (
        static.layout.torso_pitch_dof >= 0
    ):  # the hinge turns the nose down for a positive coordinate
        q = q.at[static.layout.torso_pitch_dof].set(-params.pitch0)
    if static.layout.torso_x_dof >= 0:
        qvel = qvel.at[static.layout.torso_x_dof].set(params.speed)
    return q.astype(dtype), qvel.astype(dtype)


class Kinematics(NamedTuple):
    """What the water and the controller read of a state, in a backend's generalized coordinates
    (n).

    Jacobians are (k, n, 3): translational of the point, rotational of its body.
    """

    pad_pos: jax.Array  # (4, 3) pad centres, world (torso at the origin when fixed)
    pad_rot: jax.Array  # (4, 3, 3) pad frames (column 3: the stroke-face normal)
    pad_jacp: jax.Array  # (4, n, 3)
    pad_jacr: jax.Array  # (4, n, 3)
    qvel: jax.Array  # (n,)
    com: jax.Array  # (3,) the assembled COM, tail included: the moments' point (the hinges')
    origin: jax.Array  # (3,) the torso frame's origin, the Table I COM: the hull's and height's
    shaft: jax.Array  # (2,) rad
    shaft_vel: jax.Array  # (2,) rad/s
    roll_angle: jax.Array
    pitch_angle: jax.Array  # nose up
    surge_velocity: jax.Array
    loop_gap: jax.Array  # (4,) m
    tail_pos: jax.Array | None = None  # (3,) the tail's plate, when there is one; its frame and
    tail_rot: jax.Array | None = None  # (3, 3) Jacobians (n, 3) below
    tail_jacp: jax.Array | None = None
    tail_jacr: jax.Array | None = None
    torso_rot: jax.Array | None = (
        None  # (3, 3) the torso's axes, when it is free (the hull acts); its
    )
    torso_jacp: jax.Array | None = None  # (n, 3) Jacobians at the torso frame's origin
    torso_jacr: jax.Array | None = None


def signals(
    kin: Kinematics,
    mass_matrix,
    bias,
    basis,
    t,
    params: RunParams,
    static: Static,
    cavity: Cavity | None = None,
) -> tuple[jax.Array, jax.Array, StepOut]:
    """Motor torques (2,), generalized water force (n,) and the step's signals: every backend's.

    ``mass_matrix`` (n, n), ``bias`` (n,: Coriolis, centrifugal, gravity) and ``basis`` (the
    shafts' G and dG/dt omega, :func:`control.motor_torque`) are in the coordinates of ``kin``.
    ``cavity`` is the last step's ``StepOut.cavity`` (None: no memory, every wet pad's cavity just
    opened: the ``open`` reading whatever ``water.cavity`` says).
    """
    pos, jacp, jacr = kin.pad_pos, kin.pad_jacp, kin.pad_jacr
    # Products of small matrices as multiplies and sums: XLA fuses them with their neighbours, where
    # under the batch's vmap a dot is a library call each (issue 46).
    lin_vel = (jacp * kin.qvel[:, None]).sum(-2)
    ang_vel = (jacr * kin.qvel[:, None]).sum(-2)
    # Fixed torso at the origin: shift by the height so the water is at z = 0.  Free body: the
    # slide's coordinate already is the height.
    shift = params.height if static.layout.torso_z_dof < 0 else 0.0
    surface = jnp.array([0.0, 0.0, 1.0], pos.dtype) * shift

    def water(
        p, r, v, w, radius, pullout_ratio, hydrostatic_on=1.0
    ):  # the pads' and the tail plate's wrench
        return foot_wrench(
            p,
            r,
            v,
            w,
            radius=radius,
            drag_coefficient=params.drag_coefficient,
            density=params.density,
            gravity=params.gravity,
            pullout_radius_ratio=pullout_ratio,
            n_strips=static.n_strips,
            hydrostatic_stroke=params.hydrostatic_stroke,
            compliant_band=params.compliant_band,
            hydrostatic_on=hydrostatic_on,
        )

    # The air cavities (water.cavity: lifetime): a sealed one puts water over the face (no
    # hydrostatic term); a pad back inside its own open cavity meets air (no force).  Tracked under
    # either reading.
    cavity = cavity_init(pos.shape[0], pos.dtype) if cavity is None else cavity
    cavity, sealed, in_air = cavity_step(
        cavity,
        pos + surface,
        t,
        seal_time(params.radius, params.gravity, params.seal_coefficient),
        params.radius,
    )
    on = 1.0 - params.cavity_lifetime * sealed
    if (
        static.water_kernel == "pallas"
    ):  # one kernel over every pad of the batch (its vmap folds the worlds)
        force, torque = foot_wrench_pallas(
            pos + surface,
            kin.pad_rot,
            lin_vel,
            ang_vel,
            n_strips=static.n_strips,
            radius=params.radius,
            drag_coefficient=params.drag_coefficient,
            density=params.density,
            gravity=params.gravity,
            pullout_radius_ratio=params.pullout_ratio,
            hydrostatic_stroke=params.hydrostatic_stroke,
            compliant_band=params.compliant_band,
            hydrostatic_on=on,
        )
    else:
        wrench = jax.vmap(
            lambda p, r, v, w, h: water(p, r, v, w, params.radius, params.pullout_ratio, h)
        )
        force, torque = wrench(pos + surface, kin.pad_rot, lin_vel, ang_vel, on)
    wet = (1.0 - params.cavity_lifetime * in_air)[:, None]
    force, torque = force * wet, torque * wet
    q_water = (jacp * force[:, None]).sum((0, 2)) + (jacr * torque[:, None]).sum((0, 2))
    tail_force = jnp.zeros(3, pos.dtype)
    extra_moment = jnp.zeros(3, pos.dtype)
    if kin.tail_pos is not None:  # the tail's plate: a rigid pad (pull-out ratio 1) of its radius
        assert kin.tail_rot is not None and kin.tail_jacp is not None and kin.tail_jacr is not None
        tail_force, tail_torque = water(
            kin.tail_pos + surface,
            kin.tail_rot,
            (kin.tail_jacp * kin.qvel[:, None]).sum(0),
            (kin.tail_jacr * kin.qvel[:, None]).sum(0),
            params.tail_radius,
            1.0,
        )
        q_water = (
            q_water + (kin.tail_jacp * tail_force).sum(1) + (kin.tail_jacr * tail_torque).sum(1)
        )
        extra_moment = jnp.cross(kin.tail_pos - kin.com, tail_force) + tail_torque
    hull = (jnp.zeros(3, pos.dtype), jnp.zeros((), pos.dtype), jnp.full((), jnp.nan, pos.dtype))
    if (
        kin.torso_rot is not None
    ):  # a free torso: its hull meets the water (a held one's: the mount)
        assert kin.torso_jacp is not None and kin.torso_jacr is not None
        h = hull_wrench(
            kin.origin,
            kin.torso_rot,
            (kin.torso_jacp * kin.qvel[:, None]).sum(0),
            (kin.torso_jacr * kin.qvel[:, None]).sum(0),
            length=params.body_length,
            width=params.body_width,
            depth=params.hull_depth,
            height=params.hull_height,
            drag_coefficient=params.hull_drag,
            density=params.density,
            gravity=params.gravity,
            cells=static.hull_cells,
        )
        q_water = q_water + (kin.torso_jacp * h.force).sum(1) + (kin.torso_jacr * h.torque).sum(1)
        extra_moment = extra_moment + h.torque + jnp.cross(kin.origin - kin.com, h.force)
        hull = (h.force, h.volume, h.clearance)

    tau = control.motor_torque(
        mass_matrix, bias, q_water, kin.shaft, kin.shaft_vel, t, params, basis, static.feedforward
    )
    _, omega_ref = control.reference(t, params.frequency, params.phase0, params.direction)
    moment = jnp.sum(jnp.cross(pos - kin.com, force) + torque, axis=0) + extra_moment
    out = StepOut(
        force,
        pos + surface,
        lin_vel,
        tau,
        kin.shaft,
        kin.shaft_vel,
        omega_ref,
        kin.loop_gap,
        moment[0],
        kin.origin[2] + shift,
        kin.roll_angle,
        kin.pitch_angle,
        -moment[1],
        kin.surge_velocity,
        tail_force,
        *hull,
        cavity,
    )
    return tau, q_water, out
