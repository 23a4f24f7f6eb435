"""A reduced model of pitch (issue 16), in the spirit of §VI's roll pendulum: ``python -m wr_jax.pitch_model``.

The torso pitches about its own COM (the 3-D ``pitch`` experiment's hinge) under the cycle-mean
moment it feels when welded level — measured by fixed-base runs:

    M(theta) = M_water(theta) + sum_motors tau_m + M_gravity(theta)      (nose up positive)

* ``M_water``: the water's moment about the COM (the fixed experiment's ``pitch_moment``);
* ``tau_m``: each motor's mean torque, ``motor_power / (2 pi f)``.  A motor turning its crank
  with torque tau pushes back on the torso with -tau about the crank axis (+y), which is nose
  up: the drive itself pitches the body;
* ``M_gravity``: the legs' and tail's weight about the hinge (their mean pose's x offset).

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

import argparse
import math
import sys

import mujoco
import numpy as np

from . import config as config_mod
from .experiments import pitch as pitch_exp
from .model import compile_model


def failure(m0: float, k: float, inertia: float, limit: float) -> tuple[str, float]:
    """(outcome, time in s) of the linear model from rest and level: 'steady', 'nose up' or 'nose down'."""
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


def gravity_moment(mj: mujoco.MjModel, gravity: float) -> float:
    """Nose-up moment (N m) of the weight of every body below the torso about the torso origin."""
    d = mujoco.MjData(mj)
    mujoco.mj_kinematics(mj, d)
    dx = d.xipos[2:, 0] - d.xpos[1, 0]
    return float(-gravity * np.sum(mj.body_mass[2:] * dx))


def moments(cfg: config_mod.Config, points: list[dict], delta_deg: float = 5.0):
    """Per point: (M0, k, I) from fixed-base runs welded at -delta, 0, +delta (and the pitch model's inertia)."""
    from .search import grid_search

    base = config_mod.with_overrides(cfg, {}, keep_sweep=False).model_dump(mode="json")
    out = []
    keys = sorted({k for p in points for k in p})
    fixed = config_mod.from_dict({**base, "experiment": "fixed", "name": f"{cfg.name}_fixed",
                                  "sweep": {"pitch": [-delta_deg, 0.0, delta_deg],
                                            **{k: sorted({p[k] for p in points}) for k in keys}}})
    ds = grid_search(fixed, quiet=True, explorer=False)
    delta = math.radians(delta_deg)
    for p in points:
        at = ds.sel(p)
        f = float(p.get("frequency", cfg.run.frequency))
        c = config_mod.with_overrides(cfg, p, keep_sweep=False)
        m = []
        for theta in (-delta_deg, 0.0, delta_deg):
            mj, _ = compile_model(config_mod.with_overrides(fixed, {**p, "pitch": theta}, keep_sweep=False))
            point = at.sel(pitch=theta)
            motor = float(point["motor_power"].sum("motor")) / (2 * math.pi * f)
            m.append(float(point["pitch_moment"]) + motor + gravity_moment(mj, c.water.gravity))
        inertia = pitch_exp.model_values(compile_model(c)[0])["pitch_inertia_assembled"]
        out.append({"M0": m[1], "k": (m[2] - m[0]) / (2 * delta), "inertia": inertia,
                    "water": float(at.sel(pitch=0.0)["pitch_moment"]),
                    "motor": float(at.sel(pitch=0.0)["motor_power"].sum("motor")) / (2 * math.pi * f)})
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="wr_jax.pitch_model", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("config", nargs="?", default="configs/pitch.yaml", help="a pitch config (default: pitch.yaml)")
    ap.add_argument("--frequency", default="7,9,12", help="frequencies to compare (Hz)")
    ap.add_argument("--com", default="0.09,0.129,0.21", help="COM positions to compare (m)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a setting, e.g. --set robot.tail.length=0 (the Table I robot)")
    args = ap.parse_args(argv)
    try:
        cfg = config_mod.load_with(args.config, args.set)
        if cfg.experiment != "pitch":
            raise config_mod.ConfigError(f"experiment: {cfg.experiment!r}; the reduced pitch model compares with "
                                         "experiment: pitch (e.g. configs/pitch.yaml)")
        freqs = [float(v) for v in args.frequency.split(",")]
        coms = [float(v) for v in args.com.split(",")]
    except (config_mod.ConfigError, ValueError) as err:
        print(f"wr_jax.pitch_model: error: {err}", file=sys.stderr)
        return 2
    from .search import grid_search

    points = [{"frequency": f, "com": c} for f in freqs for c in coms]
    base = config_mod.with_overrides(cfg, {}, keep_sweep=False).model_dump(mode="json")
    sim = grid_search(config_mod.from_dict({**base, "sweep": {"frequency": freqs, "com": coms}}), quiet=True,
                      explorer=False)
    limit = math.radians(cfg.pitch.limit_angle)
    print("| f (Hz) | COM (mm) | water (N m) | motors (N m) | M0 (N m) | k (N m/rad) | reduced | 3-D |")
    print("|---|---|---|---|---|---|---|---|")
    agree = 0
    for p, m in zip(points, moments(cfg, points), strict=True):
        outcome, t = failure(m["M0"], m["k"], m["inertia"], limit)
        s = sim.sel(p)
        code = int(s["outcome"])
        mean = math.degrees(float(s["pitch_mean"]))
        simulated = pitch_exp.OUTCOMES[code] + (f" at {float(s['failure_time']):.3f} s" if code in (1, 2) else
                                                f", mean {mean:.1f} deg" if code == 0 else "")
        agree += outcome == pitch_exp.OUTCOMES[code]
        reduced = (f" at {t:.3f} s" if t == t else f", theta* {math.degrees(-m['M0'] / m['k']):.1f} deg"
                   if m["k"] < 0 else "")
        print(f"| {p['frequency']:g} | {p['com'] * 1e3:.0f} | {m['water']:+.4f} | {m['motor']:+.4f} | {m['M0']:+.4f} "
              f"| {m['k']:+.3f} | {outcome}{reduced} | {simulated} |")
    print(f"outcome agrees at {agree} of {len(points)} points (limit {cfg.pitch.limit_angle:g} deg, from rest and "
          f"level at {cfg.run.height * 1e3:.0f} mm)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
