"""The minimal-coordinate backend: its dynamics against C MuJoCo's, its loops, its convergence, MJX's limit."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from conftest import fast_config

from wr_jax import config, engine, grid, minimal, reduced
from wr_jax.model import compile_model
from wr_jax.params import run_params, static_of
from wr_jax.rollout import simulate

# A sprung tail with a drag plate, on the pitching body: every kind of term (slides, hinges in
# x and y, a spring, damping, a fifth site).
SPRUNG_TAIL = {"experiment": "pitch", "robot": {"tail": {"length": 0.15, "mass": 0.005, "drop": 0.07,
                                                          "plate_radius": 0.03, "stiffness": 0.05,
                                                          "damping": 1e-4}}}
CASES = {"fixed": {}, "vertical": {"experiment": "vertical"}, "roll": {"experiment": "roll"},
         "free": {"experiment": "free"}, "sprung_tail": SPRUNG_TAIL,
         "pitched_weld": {"run": {"pitch": 10.0}}}


def _at_random_state(case: str, seed: int = 0):
    """(C MuJoCo model and data at the state, the minimal model, coordinates, rates, G, qdd at rdd = 0)."""
    cfg = config.from_dict(CASES[case])
    mj, lay = compile_model(cfg)
    mm = jax.tree.map(jnp.asarray, minimal.from_mujoco(mj, lay))
    links = run_params(cfg).link_lengths
    links = type(links)(*(float(v[0]) for v in links))
    rng = np.random.default_rng(seed)
    nr = 2 + len(mm.free_dofs)
    r, rd = jnp.asarray(rng.normal(0, 0.4, nr)), jnp.asarray(rng.normal(0, 6.0, nr))

    def joint_q(x):
        return minimal.joint_q(mm, x, lay, links)

    g = np.asarray(jax.jit(jax.jacfwd(joint_q))(r))
    qdd0 = np.asarray(jax.jit(lambda x, v: jax.jvp(lambda y: jax.jvp(joint_q, (y,), (v,))[1], (x,), (v,))[1])(r, rd))
    d = mujoco.MjData(mj)
    d.qpos[:] = np.asarray(joint_q(r))
    d.qvel[:] = g @ np.asarray(rd)
    mujoco.mj_forward(mj, d)
    return mj, d, lay, links, mm, minimal.State(r, rd), g, qdd0


def _dynamics(mm, state, lay, links):
    """``minimal.dynamics`` compiled (op by op it takes ~30 s a model)."""
    return jax.jit(minimal.dynamics, static_argnums=2)(mm, state, lay, links)


@pytest.mark.parametrize("case", sorted(CASES))
def test_equations_of_motion_equal_mujoco(x64, case):
    # Kane's equations by autodiff against C MuJoCo's (CRB mass matrix, RNE bias) projected on the
    # closed-form loops: M_r = G^T M G, c_r = G^T (M qdd0 + qfrc_bias), passive = G^T qfrc_passive.
    mj, d, lay, links, mm, state, g, qdd0 = _at_random_state(case)
    m_r, c_r, passive, damping, _, com = _dynamics(mm, state, lay, links)
    full = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, d, full)
    np.testing.assert_allclose(m_r, g.T @ full @ g, rtol=1e-11, atol=1e-15)
    np.testing.assert_allclose(c_r, g.T @ (full @ qdd0 + d.qfrc_bias), rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(passive, g.T @ d.qfrc_passive, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(damping, g.T @ np.diag(mj.dof_damping) @ g, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(com, d.xipos[1], atol=1e-15)


def test_velocity_terms_equal_mujoco_without_gravity(x64):
    # Gravity dominates c on a free body; without it the Coriolis and centripetal terms alone agree.
    mj, d, lay, links, mm, state, g, qdd0 = _at_random_state("roll", seed=3)
    mj.opt.gravity[:] = 0.0
    mujoco.mj_forward(mj, d)
    mm = minimal.MinimalModel(**{**mm.__dict__, "gravity": jnp.zeros(3)})
    _, c_r, *_ = _dynamics(mm, state, lay, links)
    full = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, d, full)
    expected = g.T @ (full @ qdd0 + d.qfrc_bias)
    assert np.abs(expected).max() > 1e-4  # the velocity terms are not negligible at this state
    np.testing.assert_allclose(c_r, expected, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("case", ["fixed", "sprung_tail"])
def test_pad_kinematics_equal_mujoco(x64, case):
    mj, d, lay, links, mm, state, g, _ = _at_random_state(case, seed=1)
    *_, (pos, rot, jacp, jacr), _ = _dynamics(mm, state, lay, links)
    sites = [*lay.pad_site, *([lay.tail_site] if lay.tail_site >= 0 else [])]
    assert pos.shape[0] == len(sites)
    for k, s in enumerate(sites):
        np.testing.assert_allclose(pos[k], d.site_xpos[s], atol=1e-15)
        np.testing.assert_allclose(rot[k], d.site_xmat[s].reshape(3, 3), atol=1e-14)
        jp, jr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
        mujoco.mj_jacSite(mj, d, jp, jr, s)
        np.testing.assert_allclose(jacp[k], (jp @ g).T, atol=1e-14)
        np.testing.assert_allclose(jacr[k], (jr @ g).T, atol=1e-13)


def test_closed_form_closes_the_loops(x64):
    # At any shaft angles the joint coordinates put each coupler's anchor on its rocker's: C
    # MuJoCo's connect constraints are violated by rounding only.
    mj, d, *_ = _at_random_state("roll", seed=2)
    assert d.nefc == 12
    assert np.abs(d.efc_pos).max() < 1e-12  # m: the MJCF writes its positions to 9 digits


def test_batch_equals_one_run():
    # The minimal backend through the engine's batch program = its step in rollout.simulate alone.
    cfg = fast_config(backend="minimal", sweep={"frequency": [7.0, 12.0], "height": [0.05],
                                                "footpad": ["rigid", "compliant"]})
    ax = grid.axes(cfg)
    flat, info = engine.run(cfg, ax, quiet=True)
    assert flat["valid"].all() and info.env_steps > 0
    np.testing.assert_array_equal(flat["loop_gap_max"], 0.0)  # closed by construction
    assert np.all(flat["tracking_error_rms"] < 1e-4)  # the feedforward is the exact inverse dynamics
    mj, lay = compile_model(cfg)
    mm = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), minimal.from_mujoco(mj, lay))
    one = jax.jit(lambda p: simulate(mm, p, static_of(cfg, lay)))
    idx = grid.index_grid(ax)
    for i in (0, 3):
        f, h, pad = (a.values[j] for a, j in zip(ax, idx[i], strict=True))
        p = jax.tree.map(lambda x: np.float32(x[0]), run_params(cfg, {"run.frequency": [f], "run.height": [h],
                                                                       "run.footpad": [pad]}))
        alone = one(p)
        assert int(alone["steps"]) == flat["steps"][i]
        np.testing.assert_allclose(float(alone["lift"]), flat["lift"][i], rtol=2e-4)


def _lift(backend: str, **sim) -> np.ndarray:
    # The default averaging window (1 warm-up cycle, 3 averaged): the one the claims below were measured on.
    cfg = config.from_dict({"backend": backend, "sim": {"precision": "float64", **sim},
                            "sweep": {"frequency": [7.0, 13.0], "height": [0.04], "footpad": ["rigid"]}})
    return engine.run(cfg, grid.axes(cfg), quiet=True)[0]["lift"]


# benchmarks.minimal (configs/lift.yaml, float64, docs/minimal.md): the minimal backend at 0.5 ms is
# within 4.1e-4 of its 0.125 ms lift; held here at 0.5 ms against 0.25 ms.
MINIMAL_DT_RTOL = 4.1e-4


# benchmarks.minimal: the reduced-order model (ideal crank speed, 128 crank angles) is within
# 8.0e-4 of the minimal backend's lift over the lift map: two independent models with exact loops.
REDUCED_RTOL = 8.0e-4


def test_reduced_model_equals_minimal():
    cfg = config.from_dict({})
    red = reduced.fixed_base(cfg, [7.0, 13.0], [0.04, 0.04], ["rigid", "rigid"])
    np.testing.assert_allclose(red["lift"], _lift("minimal"), rtol=REDUCED_RTOL)


def test_minimal_time_step_converged():
    np.testing.assert_allclose(_lift("minimal"), _lift("minimal", timestep=2.5e-4), rtol=MINIMAL_DT_RTOL)


def test_mjx_converges_to_minimal():
    # MJX's soft loop closures, refined in step with the time step (timeconst 2 dt, impedance ->
    # 1), approach the minimal backend's exact ones at first order: the error halves with dt.
    ref = _lift("minimal")
    errors = [np.abs(_lift("mjx", timestep=dt, **({"solref": [2 * dt, 1.0], "solimp": [0.999, 0.9999, 0.001]}
                                                   if dt < 5e-4 else {})) - ref).max() / ref.max()
              for dt in (5e-4, 2.5e-4, 1.25e-4)]
    assert errors[0] > errors[1] > errors[2]
    assert 1.6 < errors[1] / errors[2] < 2.4
