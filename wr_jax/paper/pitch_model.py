"""A reduced model of pitch (issue 16), in the spirit of §VI's roll pendulum
(``python -m wr_jax pitch-model``).

The torso pitches about the assembled COM, tail included (the 3-D ``pitch`` experiment's hinge)
under the cycle-mean moment it feels when welded level — measured by fixed-base runs:

    M(theta) = M_water(theta) + sum_motors tau_m + M_gravity(theta)      (nose up positive)

* ``M_water``: the water's moment about the COM (the fixed experiment's ``pitch_moment``);
* ``tau_m``: each motor's mean torque, ``motor_power / (2 pi f)``.  A motor turning its crank
  with torque tau pushes back on the torso with -tau about the crank axis (+y), which is nose
  up: the drive itself pitches the body;
* ``M_gravity``: the whole robot's weight about the hinge, which passes through the COM (tail
  included): zero at the welds' reference pose, kept as a check (``gravity_moment``).

Linearised about level, I theta'' = M0 + k theta with M0 = M(0) and the stiffness
k = dM/dtheta from welds at +-delta.  From rest and level:

* k > 0: theta(t) = (M0 / k)(cosh(lambda t) - 1), lambda = sqrt(k / I): pitches over;
* k = 0: theta = M0 t^2 / (2 I);
* k < 0: theta oscillates about theta* = -M0 / k between 0 and 2 theta*: pitches over iff
  2 |theta*| passes the limit, at theta* (1 - cos(omega t)) = limit, omega = sqrt(-k / I).

The direction is the sign of M0 (nose up for M0 > 0).  What it leaves out: heave, the pitch
rate's effect on the water forces (damping), and the change of the moment over a cycle.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from wr_jax import config as config_mod
from wr_jax.experiments import pitch as pitch_exp
from wr_jax.physics.model import compile_model


def failure(m0: float, k: float, inertia: float, limit: float) -> tuple[str, float]:
    """(outcome, time in s) of the linear model from rest and level: 'steady', 'nose up' or 'nose
    down'."""
    if m0 == 0.0 and k <= 0.0:
        return "steady", math.nan
    direction = "nose up" if m0 > 0 else "nose down"
    a = abs(m0)
    if k > 0:
        lam = math.sqrt(k / inertia)
        if a == 0.0:
            return "steady", math.nan  # on the unstable equilibrium exactly; any disturbance grows
        return direction, math.acosh(1.0 + limit * k / a) / lam
    if k == 0:
        return direction, math.sqrt(2.0 * inertia * limit / a)
    theta_eq = a / -k
    if 2.0 * theta_eq < limit:
        return "steady", math.nan
    omega = math.sqrt(-k / inertia)
    return direction, math.acos(1.0 - limit / theta_eq) / omega


def gravity_moment(mj: mujoco.MjModel, gravity: float, about: str = "com") -> float:
    """Nose-up moment (N m) of the whole robot's weight (torso, legs, tail) at the reference pose
    of a turning torso's model (``compile_model`` of a pitch config), about the COM that its hinge
    passes through (the "com" site, or the origin without a tail), or about the torso origin
    (``about="origin"``, the Table I COM).  About the COM it is zero wherever the masses are
    placed right, at any angle: the term stays as that check."""
    d = mujoco.MjData(mj)
    mujoco.mj_kinematics(mj, d)
    site = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, "com")
    point = d.site_xpos[site] if about == "com" and site >= 0 else d.xpos[1]
    dx = d.xipos[1:, 0] - point[0]
    return float(-gravity * np.sum(mj.body_mass[1:] * dx))


def moments(cfg: config_mod.Config, points: list[dict], delta_deg: float = 5.0):
    """Per point: (M0, k, I) from fixed-base runs welded at -delta, 0, +delta (and the pitch model's
    inertia)."""
    from wr_jax.studies.search import grid_search

    base = config_mod.with_overrides(cfg, {}, keep_sweep=False).model_dump(mode="json")
    out = []
    keys = sorted({k for p in points for k in p})
    fixed = config_mod.from_dict(
        {
            **base,
            "experiment": "fixed",
            "name": f"{cfg.name}_fixed",
            "sweep": {
                "pitch": [-delta_deg, 0.0, delta_deg],
                **{k: sorted({p[k] for p in points}) for k in keys},
            },
        }
    )
    ds = grid_search(fixed, quiet=True, explorer=False)
    delta = math.radians(delta_deg)
    for p in points:
        at = ds.sel(p)
        f = float(p.get("frequency", cfg.run.frequency))
        c = config_mod.with_overrides(cfg, p, keep_sweep=False)
        free = compile_model(c)[0]  # the 3-D model: its masses as they are placed to turn
        weight = gravity_moment(free, c.water.gravity)  # the same at every angle: about its COM
        m = []
        for theta in (-delta_deg, 0.0, delta_deg):
            point = at.sel(pitch=theta)
            motor = float(point["motor_power"].sum("motor")) / (2 * math.pi * f)
            m.append(float(point["pitch_moment"]) + motor + weight)
        inertia = pitch_exp.model_values(free)["pitch_inertia_assembled"]
        out.append(
            {
                "M0": m[1],
                "k": (m[2] - m[0]) / (2 * delta),
                "inertia": inertia,
                "water": float(at.sel(pitch=0.0)["pitch_moment"]),
                "motor": float(at.sel(pitch=0.0)["motor_power"].sum("motor")) / (2 * math.pi * f),
            }
        )
    return out


def settings_of(cfg: config_mod.Config) -> tuple[config_mod.Config, list[str]]:
    """``cfg`` with each one-valued sweep axis but the compared ones (frequency, com) made a
    setting, and the names of the many-valued ones, which the comparison holds at the config's
    own value."""
    from wr_jax.config import grid

    others = [a for a in grid.axes(cfg) if a.key not in ("run.frequency", "robot.l_com")]
    one = {a.key: a.values[0] for a in others if len(a.values) == 1}
    return config_mod.with_overrides(cfg, one), [a.name for a in others if len(a.values) > 1]


def compare(cfg: config_mod.Config, frequencies: list[float], coms: list[float]) -> list[dict]:
    """The reduced model's verdict beside the 3-D simulation's at every (frequency, COM) point:
    one dict a point with its moments (``moments``), the reduced outcome and time, and the
    simulated outcome, failure time and mean pitch."""
    from wr_jax.studies.search import grid_search

    if cfg.experiment != "pitch":
        raise config_mod.ConfigError(
            f"experiment: {cfg.experiment!r}; the reduced pitch model compares with "
            "experiment: pitch (e.g. configs/pitch.yaml)"
        )
    cfg, _ = settings_of(cfg)
    points = [{"frequency": f, "com": c} for f in frequencies for c in coms]
    base = config_mod.with_overrides(cfg, {}, keep_sweep=False).model_dump(mode="json")
    sim = grid_search(
        config_mod.from_dict({**base, "sweep": {"frequency": frequencies, "com": coms}}),
        quiet=True,
        explorer=False,
    )
    limit = math.radians(cfg.pitch.limit_angle)
    rows = []
    for p, m in zip(points, moments(cfg, points), strict=True):
        outcome, t = failure(m["M0"], m["k"], m["inertia"], limit)
        s = sim.sel(p)
        rows.append(
            {
                **p,
                **m,
                "reduced": outcome,
                "reduced_time": t,
                "simulated": pitch_exp.OUTCOMES[int(s["outcome"])],
                "simulated_time": float(s["failure_time"]),
                "pitch_mean": float(s["pitch_mean"]),
            }
        )
    return rows
