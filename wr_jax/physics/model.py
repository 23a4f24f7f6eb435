"""The robot as MJCF, generated from a :class:`~wr_jax.config.Config`, and its static layout.

Frames: world and torso x forward, y left, z up; the torso frame sits at the assembled Table I
robot's COM (torso and legs at the reference pose; docs/model.md, "Where the COM is").  Each
leg lives in a vertical plane y = +-W_a/2 whose (u, z) coordinates (see ``kinematics``) map to
the torso as x = x_O - u, z = -h + z, with x_O the crank axis (front: l7 - l_com,
rear: -l_com) and h its depth below the COM (``robot.crank_heights``: front, rear).  Every body
is written at the reference pose (all cranks at their reference angle, every joint zero), so the
loop closures hold exactly at qpos = 0.

One motor drives one *shaft* body carrying the left and the right crank arm, which is what
"double-sided four-bar" means mechanically: one hinge, arms ``gait.left_right_phase`` apart.
The front/rear phase is not geometry: it enters through the initial state and the controller's
reference, so gaits can be swept without recompiling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from wr_jax import experiments
from wr_jax.config import Config, ConfigError
from wr_jax.physics.kinematics import LinkLengths, leg_pose, pad_axes_torso


def turns(experiment: str) -> bool:
    """Whether ``experiment`` frees a rotation of the torso (a hinge: roll or pitch)."""
    return any(kind == "hinge" for _, kind, _ in experiments.get(experiment).joints)


def torso_joints(experiment: str, pivot=(0.0, 0.0, 0.0)) -> str:
    """The MJCF joints of the torso that ``experiment`` frees (none: the fixed base, welded); its
    hinges pass through ``pivot`` (torso frame), the assembled COM with the tail."""
    joints = []
    for name, kind, axis in experiments.get(experiment).joints:
        at = f' pos="{_vec(*pivot)}"' if kind == "hinge" and any(pivot) else ""
        joints.append(f'\n      <joint name="{name}" type="{kind}" axis="{axis}"{at}/>')
    return "".join(joints)


LEGS = ("front_left", "front_right", "rear_left", "rear_right")
MOTORS = ("front", "rear")
LEG_MOTOR = np.array([0, 0, 1, 1])  # the shaft (motor) that drives each leg


def links_of(cfg: Config) -> LinkLengths:
    k = cfg.robot.links
    return LinkLengths(k.l1, k.l2, k.l3, k.l4, k.l5)


# The gait, written once: a leg's crank angle = its shaft's angle + its arm's offset on the shaft.
def leg_reference_angles(left_right_phase) -> np.ndarray:
    """Crank angle (rad) of each leg when its shaft joint is zero: left 0, right
    ``left_right_phase`` (deg)."""
    lr = math.radians(left_right_phase)
    return np.array([0.0, lr, 0.0, lr])


def shaft_phases(initial_crank_angle, front_rear_phase) -> np.ndarray:
    """Shaft angles (..., 2) in rad at t = 0: front at the initial angle, rear ``front_rear_phase``
    ahead (deg)."""
    initial, fr = np.broadcast_arrays(
        np.asarray(initial_crank_angle, float), np.asarray(front_rear_phase, float)
    )
    return np.radians(np.stack([initial, initial + fr], axis=-1))


def leg_phases(gait) -> np.ndarray:
    """Crank angle (rad) of each leg at t = 0 for a ``config.Gait``."""
    shafts = shaft_phases(gait.initial_crank_angle, gait.front_rear_phase)
    return shafts[LEG_MOTOR] + leg_reference_angles(gait.left_right_phase)


def _crank_axes_x(cfg: Config) -> tuple[float, float]:
    r = cfg.robot
    return r.links.l7 - r.l_com, -r.l_com


def _xz(p_uz, x0: float = 0.0) -> str:
    """Mechanism-plane vector (u, z) as a torso-aligned (x, 0, z) offset relative to x0."""
    u, z = float(p_uz[0]), float(p_uz[1])
    return f"{-u - x0:.9g} 0 {z:.9g}"


def _vec(*v) -> str:
    return " ".join(f"{float(x):.9g}" for x in v)


def _coupler(cfg: Config, leg: int, side_y: float, pose) -> str:
    """The coupler body of ``leg``: its link, its pad (a thin disc) and the pad's site."""
    a, b, f = (np.asarray(p) for p in (pose.crank_pin, pose.rocker_pin, pose.foot))
    mount = np.radians(cfg.robot.pad_angles[LEG_MOTOR[leg]])
    lateral, yaxis, n = np.asarray(pad_axes_torso(pose.coupler_angle, mount)).T
    name, lm = LEGS[leg], cfg.robot.link_mass
    return f"""
          <body name="{name}_coupler" pos="{-a[0]:.9g} {side_y:.9g} {a[1]:.9g}">
            <joint name="{name}_coupler" type="hinge" axis="0 1 0"/>
            <geom type="capsule" size="0.002" fromto="{_xz(f - a)} {_xz(b - a)}"
                  mass="{lm.coupler:.9g}"/>
            <geom type="cylinder" size="{cfg.water.radius:.9g} 0.0005" pos="{_xz(f - a)}"
                  zaxis="{_vec(*n)}" mass="{lm.pad:.9g}" rgba="0.2 0.5 0.9 0.6"/>
            <site name="{name}_pad" pos="{_xz(f - a)}" xyaxes="{_vec(*lateral)} {_vec(*yaxis)}"/>
          </body>"""


def _mechanism(cfg: Config, m: int, x_o: float) -> tuple[str, str, str]:
    """Motor ``m``'s double-sided four-bar: (its shaft body with both cranks and couplers, the two
    rocker bodies, the two loop-closure constraints)."""
    r, links = cfg.robot, links_of(cfg)
    phi_ref = leg_reference_angles(cfg.gait.left_right_phase)
    lm, depth = r.link_mass, r.crank_heights[m]
    arms, rockers, loops = [], [], []
    for side, side_y in ((0, r.leg_width / 2), (1, -r.leg_width / 2)):
        leg = 2 * m + side
        pose = leg_pose(phi_ref[leg], links)
        a, b = np.asarray(pose.crank_pin), np.asarray(pose.rocker_pin)
        arms.append(
            f'<geom type="capsule" size="0.002" fromto="0 {side_y:.9g} 0 {-a[0]:.9g} {side_y:.9g} '
            f'{a[1]:.9g}"'
            f' mass="{lm.crank / 2:.9g}"/>' + _coupler(cfg, leg, side_y, pose)
        )
        c = np.array([links.l1, 0.0])
        rockers.append(f"""
      <body name="{LEGS[leg]}_rocker" pos="{x_o - links.l1:.9g} {side_y:.9g} {-depth:.9g}">
        <joint name="{LEGS[leg]}_rocker" type="hinge" axis="0 1 0"/>
        <geom type="capsule" size="0.002" fromto="0 0 0 {_xz(b - c)}" mass="{lm.rocker:.9g}"/>
      </body>""")
        loops.append(
            f'<connect name="{LEGS[leg]}_loop" body1="{LEGS[leg]}_coupler" '
            f'body2="{LEGS[leg]}_rocker"'
            f' anchor="{_xz(b - a)}"/>'
        )
    shaft = f"""
      <body name="{MOTORS[m]}_shaft" pos="{x_o:.9g} 0 {-depth:.9g}">
        <joint name="{MOTORS[m]}_crank" type="hinge" axis="0 1 0"
               armature="{r.crank_armature:.9g}"/>
        {"".join(arms)}
      </body>"""
    return shaft, "".join(rockers), "\n    ".join(loops)


def _options(cfg: Config) -> str:
    """The compiler and the solver: time step, gravity, integrator, iterations; contacts off."""
    s, w = cfg.sim, cfg.water
    integrator = {"euler": "Euler", "implicitfast": "implicitfast"}[s.integrator]
    solver = {"newton": "Newton", "cg": "CG"}[s.solver]
    return f"""  <compiler angle="radian" inertiafromgeom="true"/>
  <option timestep="{s.timestep:.9g}" gravity="0 0 {-w.gravity:.9g}" integrator="{integrator}"
          solver="{solver}" iterations="{s.iterations}" ls_iterations="{s.ls_iterations}">
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.6 0.6 0.6 1"/>
    <equality solref="{s.solref[0]:.9g} {s.solref[1]:.9g}" solimp="{_vec(*s.solimp)}"/>
  </default>"""


def _weld(cfg: Config) -> str:
    """The fixed base may be welded pitched (the reduced pitch model's moment slope); free bodies
    start level in the MJCF and take run.pitch as their initial coordinate."""
    if experiments.get(cfg.experiment).joints or not cfg.run.pitch:
        return ""
    return f' euler="0 {-np.radians(cfg.run.pitch):.9g} 0"'


def _tail(cfg: Config) -> str:
    """The passive tail behind the torso: a rod, a tip mass, an optional drag plate and, when it
    has a stiffness, a sprung hinge at its root.  The spring is preloaded so that in still air
    the tail balances at the rigid pose (qpos 0): the tip's weight pulls with -m g L about the
    hinge, so the spring's rest angle is m g L / k; stiffness then changes the compliance, not
    the pose."""
    r, t = cfg.robot, cfg.robot.tail
    if t.length == 0:
        return ""
    plate = (
        ""
        if t.plate_radius == 0
        else f"""
        <geom type="cylinder" size="{t.plate_radius:.9g} 0.0005"
              pos="{-t.length:.9g} 0 {-t.drop:.9g}" mass="0" rgba="0.2 0.5 0.9 0.6"/>
        <site name="tail_plate" pos="{-t.length:.9g} 0 {-t.drop:.9g}" xyaxes="1 0 0 0 -1 0"/>"""
    )
    hinge = (
        ""
        if t.stiffness is None
        else f"""
        <joint name="tail_hinge" type="hinge" axis="0 1 0" stiffness="{t.stiffness:.9g}"
               damping="{t.damping:.9g}" armature="0"
               springref="{t.mass * cfg.water.gravity * t.length / t.stiffness:.9g}"/>"""
    )
    return f"""
      <body name="tail" pos="{-r.length / 2:.9g} 0 0">{hinge}
        <geom type="capsule" size="0.0015" fromto="0 0 0 {-t.length:.9g} 0 {-t.drop:.9g}" mass="0"
              rgba="0.3 0.3 0.3 1"/>
        <geom type="sphere" size="{t.radius:.9g}" pos="{-t.length:.9g} 0 {-t.drop:.9g}"
              mass="{t.mass:.9g}" rgba="0.3 0.3 0.3 1"/>{plate}
      </body>"""


@dataclass(frozen=True)
class MassLayout:
    """Where the torso's own mass goes (torso frame), so that the assembled robot is Table I's."""

    com: tuple[float, ...]  # (3,) the torso's own COM
    inertia: tuple[float, ...]  # (3,) its principal moments about that COM (roll, pitch, yaw)
    pivot: tuple[float, ...]  # (3,) the assembled COM with the tail: the hinges' point


def _com_site(cfg: Config, pivot) -> str:
    """With a tail, the site at the assembled COM it moves (the moments' point); without one, that
    is the torso origin and no site is written (the model stays as it was: its bits too)."""
    if cfg.robot.tail.length == 0:
        return ""
    # Turned about z, so that MuJoCo never folds it into the body's frame (site_sameframe, a static
    # of MJX's model) where the pivot is 0: a sweep of the tail's mass through 0 is one program.
    return f"""
      <site name="com" pos="{_vec(*pivot)}" euler="0 0 1.5707963" group="4"/>"""


def build_mjcf(cfg: Config, mass: MassLayout | None = None) -> str:
    """MJCF text of the robot for ``cfg.experiment``: the torso (welded, or on the joints its
    experiment frees), its hull, the two four-bar mechanisms, the tail, the loop closures and
    the two crank motors.

    ``mass`` places the torso's own mass (``compile_model`` measures it on this text's first
    compile); by default all of it at the torso origin with the configured (whole-robot)
    inertias, and the hinges through the origin.
    """
    r = cfg.robot
    i = r.inertia
    if mass is None:
        mass = MassLayout((0.0, 0.0, 0.0), (i.roll, i.pitch, i.effective_yaw), (0.0, 0.0, 0.0))
    x_front, x_rear = _crank_axes_x(cfg)
    front, rear = _mechanism(cfg, 0, x_front), _mechanism(cfg, 1, x_rear)
    hull = r.hull  # drawn for every experiment; the water meets it in the free-body ones
    site = _com_site(cfg, mass.pivot)
    return f"""<mujoco model="water_runner">
{_options(cfg)}
  <worldbody>
    <light pos="0 0 1"/>
    <body name="torso" pos="0 0 0"{_weld(cfg)}>{torso_joints(cfg.experiment, mass.pivot)}
      <inertial pos="{_vec(*mass.com)}" mass="{r.torso_mass:.9g}"
                diaginertia="{_vec(*mass.inertia)}"/>
      <geom name="hull" type="box" size="{r.length / 2:.9g} {r.width / 2:.9g} {hull.height / 2:.9g}"
            pos="0 0 {hull.height / 2 - hull.depth:.9g}" mass="0" rgba="0.8 0.4 0.2 0.8"/>{site}
      {front[0]}{rear[0]}{front[1]}{rear[1]}{_tail(cfg)}
    </body>
  </worldbody>
  <equality>
    {front[2]}
    {rear[2]}
  </equality>
  <actuator>
    <motor name="front" joint="front_crank"/>
    <motor name="rear" joint="rear_crank"/>
  </actuator>
</mujoco>
"""


@dataclass(frozen=True)
class Layout:
    """Static indices into the compiled model (numpy; they key the jit cache, never traced)."""

    crank_dof: np.ndarray  # (2,) dof of each motor's shaft hinge
    leg_dofs: np.ndarray  # (4, 3) dofs (shaft, coupler, rocker) of each leg
    leg_motor: np.ndarray  # (4,) motor of each leg
    leg_phi_ref: np.ndarray  # (4,) crank angle of each leg at qpos = 0 (rad)
    pad_site: np.ndarray  # (4,) site id of each pad
    pad_body: np.ndarray  # (4,) coupler body of each pad
    pad_dof_mask: np.ndarray  # (4, nv) dofs that move each pad
    loop_bodies: np.ndarray  # (4, 2) coupler, rocker body of each loop closure
    loop_eq: (
        np.ndarray
    )  # (4,) equality of each loop closure (its anchors: the model's eq_data[:, :6])
    torso_z_dof: int  # dof of the torso's vertical slide, -1 when the torso is fixed
    torso_roll_dof: int  # dof of the torso's roll hinge, -1 when it cannot roll
    torso_pitch_dof: int = (
        -1
    )  # dof of the torso's pitch hinge (nose down +), -1 when it cannot pitch
    torso_x_dof: int = -1  # dof of the torso's forward slide, -1 when it cannot surge
    nv: int = 0
    tail_site: int = -1  # site of the tail's drag plate (stroke face down), -1 when there is none
    tail_dof_mask: np.ndarray | None = None  # (nv,) dofs that move the plate
    torso_dof_mask: np.ndarray | None = (
        None  # (nv,) the torso's own dofs (None when it is held: no hull acts)
    )
    com_site: int = -1  # the site at the assembled COM a tail moves; -1: the COM is the origin
    # The joint tree, for the exact engine's own forward kinematics (``backends.bodies``):
    body_parent: np.ndarray | None = None  # (nbody,) parent of each body (the world's: 0)
    body_joints: tuple = ()  # per body, its joints in order: ((joint, type, dof), ...)
    site_body: np.ndarray | None = None  # (nsite,) body of each site
    # Per body: True where the builder writes it unrotated with only hinges about its own y axis
    # through its origin (the legs' links and the tail: ``_y_hinged``), in every model of a config.
    y_hinged: tuple = ()

    def _key(self):
        return tuple(
            v.tobytes() + str(v.shape).encode() if isinstance(v, np.ndarray) else v
            for v in self.__dict__.values()
        )

    def __hash__(self):  # by content, so equal layouts share compiled programs
        return hash(self._key())

    def __eq__(self, other):
        return isinstance(other, Layout) and self._key() == other._key()


def layout(mj: mujoco.MjModel, cfg: Config) -> Layout:
    """Indices of the parts wr_jax reads and drives, looked up by name."""

    def jid(name):
        return mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, name)

    def bid(name):
        return mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, name)

    crank_dof = np.array([mj.jnt_dofadr[jid(f"{m}_crank")] for m in MOTORS])
    leg_motor = LEG_MOTOR
    leg_dofs = np.array(
        [
            [
                crank_dof[leg_motor[k]],
                mj.jnt_dofadr[jid(f"{n}_coupler")],
                mj.jnt_dofadr[jid(f"{n}_rocker")],
            ]
            for k, n in enumerate(LEGS)
        ]
    )
    pad_site = np.array([mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, f"{n}_pad") for n in LEGS])
    pad_body = mj.site_bodyid[pad_site].copy()
    mask = np.zeros((4, mj.nv), bool)
    for k, b in enumerate(pad_body):
        while b > 0:  # every dof of the body and of its ancestors moves the pad
            for dof in range(mj.nv):
                if mj.dof_bodyid[dof] == b:
                    mask[k, dof] = True
            b = mj.body_parentid[b]
    loop_bodies = np.array([[bid(f"{n}_coupler"), bid(f"{n}_rocker")] for n in LEGS])
    loop_eq = np.array(
        [mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_EQUALITY, f"{n}_loop") for n in LEGS]
    )
    plate = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, "tail_plate")
    return Layout(
        crank_dof=crank_dof,
        leg_dofs=leg_dofs,
        leg_motor=leg_motor,
        leg_phi_ref=leg_reference_angles(cfg.gait.left_right_phase),
        pad_site=pad_site,
        pad_body=pad_body,
        pad_dof_mask=mask,
        loop_bodies=loop_bodies,
        loop_eq=loop_eq,
        torso_z_dof=int(mj.jnt_dofadr[jid("torso_z")]) if jid("torso_z") >= 0 else -1,
        torso_roll_dof=int(mj.jnt_dofadr[jid("torso_roll")]) if jid("torso_roll") >= 0 else -1,
        torso_pitch_dof=int(mj.jnt_dofadr[jid("torso_pitch")]) if jid("torso_pitch") >= 0 else -1,
        torso_x_dof=int(mj.jnt_dofadr[jid("torso_x")]) if jid("torso_x") >= 0 else -1,
        nv=mj.nv,
        tail_site=plate,
        tail_dof_mask=None
        if plate < 0
        else np.isin(mj.dof_bodyid, _ancestors(mj, mj.site_bodyid[plate])),
        torso_dof_mask=None if jid("torso_z") < 0 else mj.dof_bodyid == bid("torso"),
        com_site=mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, "com"),
        body_parent=mj.body_parentid.copy(),
        body_joints=tuple(
            tuple(
                (j, int(mj.jnt_type[j]), int(mj.jnt_dofadr[j]))
                for j in range(mj.body_jntadr[b], mj.body_jntadr[b] + mj.body_jntnum[b])
            )
            for b in range(mj.nbody)
        ),
        site_body=mj.site_bodyid.copy(),
        y_hinged=_y_hinged(mj),
    )


# The bodies ``_mechanism`` and ``_tail`` write with a position only and hinges ``axis="0 1 0"``
# without a position, whatever the config: their frames turn about y alone (``bodies.frames``).
_Y_HINGED = ("_shaft", "_coupler", "_rocker")


def _y_hinged(mj: mujoco.MjModel) -> tuple[bool, ...]:
    flags = []
    for b in range(mj.nbody):
        name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, b) or ""
        flag = name.endswith(_Y_HINGED) or name == "tail"
        if flag:  # the builder's invariant, checked on the model it wrote
            joints = range(mj.body_jntadr[b], mj.body_jntadr[b] + mj.body_jntnum[b])
            plain = np.array_equal(mj.body_quat[b], [1.0, 0.0, 0.0, 0.0]) and all(
                mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
                and np.array_equal(mj.jnt_axis[j], [0.0, 1.0, 0.0])
                and not np.any(mj.jnt_pos[j])
                for j in joints
            )
            if not plain:
                raise AssertionError(f"body {name!r} is not an unrotated body hinged about y")
        flags.append(flag)
    return tuple(flags)


def _ancestors(mj: mujoco.MjModel, body: int) -> list[int]:
    """``body`` and every body above it but the world."""
    out = []
    while body > 0:
        out.append(int(body))
        body = mj.body_parentid[body]
    return out


def reach(cfg: Config) -> float:
    """COM height at which the lowest pad point just touches the surface (torso level)."""
    foot = np.asarray(leg_pose(np.linspace(0, 2 * np.pi, 721), links_of(cfg)).foot)
    return float(max(cfg.robot.crank_heights) - foot[:, 1].min() + cfg.water.radius)


def _parts(mj: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """At the reference pose, in the torso frame: every body's mass, COM (k, 3), rotation
    (k, 3, 3), and whether it is a leg part (below the torso, not the tail).  Body 0 of the
    arrays is the torso."""
    d = mujoco.MjData(mj)
    mujoco.mj_kinematics(mj, d)
    origin, frame = d.xpos[1], d.xmat[1].reshape(3, 3)
    bodies = np.arange(1, mj.nbody)
    com = (d.xipos[bodies] - origin) @ frame
    rot = np.einsum("ji,bjk->bik", frame, d.ximat[bodies].reshape(-1, 3, 3))
    tail = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, "tail")
    legs = (bodies > 1) & ~np.isin(bodies, _subtree(mj, tail))
    return mj.body_mass[bodies], com, rot, legs


def _subtree(mj: mujoco.MjModel, body: int) -> list[int]:
    """``body`` and every body below it (none for -1)."""
    if body < 0:
        return []
    return [b for b in range(mj.nbody) if body in _ancestors(mj, b)]


def _moments(mj: mujoco.MjModel, which: np.ndarray) -> np.ndarray:
    """(3,) the moments (kg m^2) of the bodies ``which`` (a mask over ``_parts``) about the torso
    frame's x, y, z axes through its origin: R I R^T + m (|p|^2 1 - p p^T) summed."""
    mass, com, rot, _ = _parts(mj)
    inertia = mj.body_inertia[1:]
    total = np.zeros((3, 3))
    for m, p, r, i in zip(mass[which], com[which], rot[which], inertia[which], strict=True):
        total += r @ np.diag(i) @ r.T + m * (p @ p * np.eye(3) - np.outer(p, p))
    return np.diag(total).copy()


def legs_inertia(mj: mujoco.MjModel) -> np.ndarray:
    """(3,) the legs' moments (kg m^2) about the torso frame's x, y, z axes at the reference pose,
    every body below the torso but the tail (an addition to the Table I robot, not a part of it)."""
    return _moments(mj, _parts(mj)[3])


def assembled_inertia(mj: mujoco.MjModel) -> np.ndarray:
    """(3,) the Table I robot's moments about the torso axes through its COM: torso and legs."""
    legs = _parts(mj)[3]
    return _moments(mj, legs | (np.arange(len(legs)) == 0))


def assembled_com(mj: mujoco.MjModel) -> np.ndarray:
    """(3,) the Table I robot's COM (torso and legs, no tail) in the torso frame at the reference
    pose: the origin, once ``compile_model`` has placed the torso's mass."""
    mass, com, _, legs = _parts(mj)
    robot = legs | (np.arange(len(legs)) == 0)
    return mass[robot] @ com[robot] / mass[robot].sum()


def mass_layout(cfg: Config, first: mujoco.MjModel) -> MassLayout:
    """Place the torso's own mass so that the assembled robot (torso and legs at the reference pose)
    has Table I's COM at the torso origin and Table I's moments about it; the hinges pass through
    the COM with the tail, which hangs where it is mounted and moves the COM as it would on a real
    robot.  ``first`` is the model of ``build_mjcf(cfg)`` (all of the torso's mass at the origin).
    A torso that cannot turn keeps its mass at the origin (below); the check of the place is made
    for every experiment, since it is the configured robot that cannot be built.

    Raises ConfigError when the torso's COM would have to leave the hull, or its moments would
    not be a rigid body's.
    """
    r = cfg.robot
    mass, com, _, legs = _parts(first)
    m_t = r.torso_mass
    torso_com = -(mass[legs] @ com[legs]) / m_t
    half = np.array([r.length / 2, r.width / 2])
    z_lo, z_hi = -r.hull.depth, r.hull.height - r.hull.depth
    if np.any(np.abs(torso_com[:2]) > half) or not z_lo <= torso_com[2] <= z_hi:
        legs_g = mass[legs].sum() * 1e3
        raise ConfigError(
            f"robot.link_mass: the legs' {legs_g:.1f} g put the assembled COM where robot.l_com = "
            f"{r.l_com} m and robot.h_com = {r.h_com} m place it only if the torso's own COM sits "
            f"at x = {torso_com[0] * 1e3:.1f} mm, z = {torso_com[2] * 1e3:.1f} mm, outside its "
            f"hull (allowed: |x| <= {half[0] * 1e3:.0f} mm, {z_lo * 1e3:.0f} <= z <= "
            f"{z_hi * 1e3:.0f} mm): lighter legs or another l_com"
        )
    if not turns(cfg.experiment):
        # A torso that cannot turn (welded, or on its vertical slide) feels no moment of its own
        # weight, and where its mass sits enters its run only through rounding: it stays at the
        # origin, so the lift maps and the vertical runs keep their bits (docs/model.md).
        torso_com = np.zeros(3)
    offset = m_t * (torso_com @ torso_com - torso_com**2)  # its parallel-axis share
    own = torso_inertia(cfg, legs_inertia(first) + offset)
    tail = ~legs & (np.arange(len(legs)) > 0)
    pivot = mass[tail] @ com[tail] / (r.mass + mass[tail].sum())  # the Table I COM is the origin
    return MassLayout(
        tuple(float(v) for v in torso_com),
        tuple(float(v) for v in own),
        tuple(float(v) for v in pivot),
    )


def torso_inertia(cfg: Config, rest: np.ndarray) -> np.ndarray:
    """The torso's own moments: the configured whole-robot ones less ``rest``, the share of the
    legs and of the torso's own COM offset (paper Table I is the whole robot's)."""
    i = cfg.robot.inertia
    whole = np.array([i.roll, i.pitch, i.effective_yaw])
    torso = whole - rest
    for name, w, leg, t in zip(("roll", "pitch", "yaw"), whole, rest, torso, strict=True):
        if t <= 0:
            raise ConfigError(
                f"robot.inertia.{name} = {w:.4g} kg m^2 is the whole robot's, but the legs (and "
                f"the torso's COM offset) alone have {leg:.4g} about "
                f"the torso's axis: allowed are values above {leg:.4g} (or lighter legs, "
                "robot.link_mass)"
            )
    return torso


def compile_model(cfg: Config) -> tuple[mujoco.MjModel, Layout]:
    """Compile the MJCF of ``cfg`` with C MuJoCo; return the model and its layout.

    The configured COM place and inertias are the assembled robot's: the model is compiled once
    to measure the legs, then with the torso's mass placed by ``mass_layout``.
    """
    first = mujoco.MjModel.from_xml_string(build_mjcf(cfg))
    mass = mass_layout(cfg, first)
    try:
        mj = mujoco.MjModel.from_xml_string(build_mjcf(cfg, mass))
    except ValueError as err:  # e.g. the torso's remainder breaks the triangle inequality
        raise ConfigError(
            f"robot.inertia: the torso's share {list(mass.inertia)} kg m^2 is not a rigid body's: "
            f"{err}"
        ) from None
    return mj, layout(mj, cfg)
