"""Baseline (a): what a user writes first — C MuJoCo stepped from a Python loop, one run at a time.

Same MJCF, time step, horizon and water wrench (``foot_wrench_numpy``: the same strip integral
evaluated by numpy).  Fresh kinematics through ``mj_step1`` / ``mj_step2``; pad Jacobians from
``mj_jac``; the crank controller is the critically damped feedback scaled by the reflected
inertia at the start, without the inverse-dynamics feedforward (a first version would not have
it), so its lift is close to, not equal to, wr_jax's.
"""

from __future__ import annotations

import time

import jax
import mujoco
import numpy as np

from wr_jax.config import Config
from wr_jax.physics.control import kinematic_basis
from wr_jax.physics.model import compile_model, links_of
from wr_jax.physics.params import run_params, static_of
from wr_jax.physics.signals import initial_state
from wr_jax.physics.water import foot_wrench_numpy


def run(cfg: Config, frequency: float, height: float, footpad: str, n_steps: int) -> dict:
    """One run for ``n_steps``; mean total lift over the last half and the loop's speed."""
    mj, lay = compile_model(cfg)
    static = static_of(cfg, lay)._replace(feedforward=False, exact_loops=False)
    cols = {"run.frequency": [frequency], "run.height": [height], "run.footpad": [footpad]}
    p = jax.tree.map(lambda x: np.float32(x[0]), run_params(cfg, cols))
    q0, v0 = (np.asarray(x, float) for x in initial_state(p, static, np.float32))
    d = mujoco.MjData(mj)
    d.qpos[:], d.qvel[:] = q0, v0
    mujoco.mj_forward(mj, d)
    g, _ = (
        np.asarray(x)
        for x in kinematic_basis(q0[lay.crank_dof], v0[lay.crank_dof], lay, links_of(cfg))
    )
    full = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, d, full)
    inertia = np.diag(g.T @ full @ g)  # reflected inertia of each shaft at the start
    wn, ratio = cfg.control.natural_frequency, cfg.water.footpads[footpad]
    omega = 2 * np.pi * frequency * cfg.gait.crank_direction
    phase0 = np.asarray(p.phase0, float)
    jacp, jacr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
    lift_sum, n_avg = 0.0, 0
    t0 = time.perf_counter()
    for k in range(n_steps):
        mujoco.mj_step1(mj, d)
        q_water = np.zeros(mj.nv)
        lift = 0.0
        for site, body in zip(lay.pad_site, lay.pad_body, strict=True):
            pos = d.site_xpos[site].copy()
            mujoco.mj_jac(mj, d, jacp, jacr, pos, body)
            pos[2] += height  # torso fixed at the origin, water at z = -height
            f, tq = foot_wrench_numpy(
                pos,
                d.site_xmat[site].reshape(3, 3),
                jacp @ d.qvel,
                jacr @ d.qvel,
                radius=cfg.water.radius,
                drag_coefficient=cfg.water.drag_coefficient,
                density=cfg.water.density,
                gravity=cfg.water.gravity,
                pullout_radius_ratio=ratio,
                n_strips=cfg.water.n_strips,
            )
            q_water += jacp.T @ f + jacr.T @ tq
            lift += f[2]
        d.qfrc_applied[:] = q_water
        t = k * mj.opt.timestep
        err = phase0 + omega * t - d.qpos[lay.crank_dof]
        d.ctrl[:] = inertia * (wn * wn * err + 2 * wn * (omega - d.qvel[lay.crank_dof]))
        mujoco.mj_step2(mj, d)
        if k >= n_steps // 2:
            lift_sum += lift
            n_avg += 1
    wall = time.perf_counter() - t0
    return {"lift": lift_sum / max(n_avg, 1), "wall_s": wall, "env_steps_per_s": n_steps / wall}


def mj_step_rate(cfg: Config, n_steps: int) -> float:
    """env-steps/s of bare ``mj_step`` on the same model (no water, no control), one core."""
    mj, _ = compile_model(cfg)
    d = mujoco.MjData(mj)
    t0 = time.perf_counter()
    for _ in range(n_steps):
        mujoco.mj_step(mj, d)
    return n_steps / (time.perf_counter() - t0)
