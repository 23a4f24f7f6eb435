"""The exact engine: MJX's tree projected onto the closed-form loops against C MuJoCo; convergence;
the soft limit."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from conftest import fast_config

from wr_jax import config
from wr_jax.backends import exact, reduced
from wr_jax.backends._mjx import put_model
from wr_jax.backends.rollout import simulate
from wr_jax.config import grid
from wr_jax.engine import batch, runner
from wr_jax.physics import control
from wr_jax.physics.model import compile_model
from wr_jax.physics.params import run_params, static_of

# A sprung tail with a drag plate, on the pitching body: every kind of term (slides, hinges in
# x and y, a spring, damping, a fifth site).
SPRUNG_TAIL = {
    "experiment": "pitch",
    "robot": {
        "tail": {
            "length": 0.15,
            "mass": 0.005,
            "drop": 0.07,
            "plate_radius": 0.03,
            "stiffness": 0.05,
            "damping": 1e-4,
        }
    },
}
CASES = {
    "fixed": {},
    "vertical": {"experiment": "vertical"},
    "roll": {"experiment": "roll"},
    "free": {"experiment": "free"},
    "sprung_tail": SPRUNG_TAIL,
    "pitched_weld": {"run": {"pitch": 10.0}},
}


def _at_random_state(case: str, seed: int = 0, gravity: bool = True):
    """(C MuJoCo model and data at the state, layout, links, the MJX model, state, G, qdd at rdd =
    0)."""
    cfg = config.from_dict(CASES[case])
    mj, lay = compile_model(cfg)
    if not gravity:
        mj.opt.gravity[:] = 0.0
    m = put_model(mj)
    links = run_params(cfg).link_lengths
    links = type(links)(*(float(v[0]) for v in links))
    rng = np.random.default_rng(seed)
    nr = len(exact.coordinate_index(lay))
    r, rd = jnp.asarray(rng.normal(0, 0.4, nr)), jnp.asarray(rng.normal(0, 6.0, nr))

    def joint_q(x):
        return exact.joint_q(x, lay, links)

    # G and qdd0 here by finite-free autodiff of the closed form alone, independently of
    # exact.loop_map.
    g = np.asarray(jax.jit(jax.jacfwd(joint_q))(r))
    qdd0 = np.asarray(
        jax.jit(lambda x, v: jax.jvp(lambda y: jax.jvp(joint_q, (y,), (v,))[1], (x,), (v,))[1])(
            r, rd
        )
    )
    d = mujoco.MjData(mj)
    d.qpos[:] = np.asarray(joint_q(r))
    d.qvel[:] = g @ np.asarray(rd)
    mujoco.mj_forward(mj, d)
    return mj, d, lay, links, m, exact.State(r, rd), g, qdd0


_DYNAMICS = jax.jit(exact.dynamics, static_argnums=2)  # op by op it takes ~30 s a model


def _full_m(mj, d):
    full = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, d, full)
    return full


@pytest.mark.parametrize("case", sorted(CASES))
def test_equations_of_motion_equal_mujoco(x64, case):
    # MJX's tree projected onto the closed-form loops against C MuJoCo's (CRB mass matrix, RNE
    # bias) projected the same way: M_r = G^T M G, c_r = G^T (M qdd0 + qfrc_bias), passive = G^T
    # qfrc_passive.
    mj, d, lay, links, m, state, g, qdd0 = _at_random_state(case)
    dyn = _DYNAMICS(m, state, lay, links)
    full = _full_m(mj, d)
    assert (
        np.abs(mj.dof_armature).max() > 0
    )  # the crank armature is in M (dropping it fails the first check)
    np.testing.assert_allclose(dyn.mass, g.T @ full @ g, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(dyn.bias, g.T @ (full @ qdd0 + d.qfrc_bias), rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(dyn.passive, g.T @ d.qfrc_passive, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(
        dyn.damping, g.T @ np.diag(mj.dof_damping) @ g, rtol=1e-12, atol=1e-18
    )
    np.testing.assert_allclose(dyn.kinematics.origin, d.xpos[1], atol=1e-15)
    com = d.xpos[1] if lay.com_site < 0 else d.site_xpos[lay.com_site]  # the COM a tail moves
    np.testing.assert_allclose(dyn.kinematics.com, com, atol=1e-15)
    np.testing.assert_allclose(dyn.q, d.qpos, atol=1e-15)
    np.testing.assert_allclose(dyn.qvel, d.qvel, rtol=1e-12, atol=1e-14)


def test_velocity_terms_equal_mujoco_without_gravity(x64):
    # Gravity dominates c on a free body; without it the Coriolis, centripetal and gyroscopic
    # terms alone agree.
    mj, d, lay, links, m, state, g, qdd0 = _at_random_state("roll", seed=3, gravity=False)
    bias = _DYNAMICS(m, state, lay, links).bias
    expected = g.T @ (_full_m(mj, d) @ qdd0 + d.qfrc_bias)
    # The velocity terms are not negligible at this state: ~2e-5, 1e9 times the atol below.
    assert np.abs(expected).max() > 1e-5
    np.testing.assert_allclose(bias, expected, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("case", ["fixed", "sprung_tail"])
def test_pad_kinematics_equal_mujoco(x64, case):
    mj, d, lay, links, m, state, g, _ = _at_random_state(case, seed=1)
    kin = _DYNAMICS(m, state, lay, links).kinematics
    sites = [*lay.pad_site, *([lay.tail_site] if lay.tail_site >= 0 else [])]
    pos = [*kin.pad_pos, *([kin.tail_pos] if lay.tail_site >= 0 else [])]
    rot = [*kin.pad_rot, *([kin.tail_rot] if lay.tail_site >= 0 else [])]
    jacp = [*kin.pad_jacp, *([kin.tail_jacp] if lay.tail_site >= 0 else [])]
    jacr = [*kin.pad_jacr, *([kin.tail_jacr] if lay.tail_site >= 0 else [])]
    for k, s in enumerate(sites):
        np.testing.assert_allclose(pos[k], d.site_xpos[s], atol=1e-15)
        np.testing.assert_allclose(rot[k], d.site_xmat[s].reshape(3, 3), atol=1e-14)
        jp, jr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
        mujoco.mj_jacSite(mj, d, jp, jr, s)
        np.testing.assert_allclose(jacp[k], (jp @ g).T, atol=1e-14)
        np.testing.assert_allclose(jacr[k], (jr @ g).T, atol=1e-13)
    np.testing.assert_array_equal(kin.shaft, state.qpos[:2])
    np.testing.assert_array_equal(kin.qvel, state.qvel)


_DYNAMICS_MJX = jax.jit(exact.dynamics_mjx, static_argnums=2)


@pytest.mark.parametrize("case", sorted(CASES))
def test_dynamics_equal_the_mjx_tree_reference(x64, case):
    # exact.dynamics (the bodies' motion differentiated in r, issue 46) against the projection of
    # MJX's tree it replaced (exact.dynamics_mjx), every field the step reads: the equations, the
    # springs and dampers, and the pads', tail plate's and torso's frames and Jacobians.
    _, _, lay, links, m, state, _, _ = _at_random_state(case, seed=2)
    got, ref = _DYNAMICS(m, state, lay, links), _DYNAMICS_MJX(m, state, lay, links)
    for name, a, b in [
        *(("dynamics." + f, getattr(got, f), getattr(ref, f)) for f in got._fields[:4]),
        ("q", got.q, ref.q),
        ("qvel", got.qvel, ref.qvel),
        *(
            ("kinematics." + f, getattr(got.kinematics, f), getattr(ref.kinematics, f))
            for f in got.kinematics._fields
        ),
    ]:
        assert (a is None) == (b is None), name
        if a is not None:
            scale = max(float(np.abs(np.asarray(b)).max()), 1e-300)
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * scale, err_msg=name)


# The model arrays a design derivative's tangent can reach (central differences of the builder,
# sensitivity._tangent); not the joints' axes, which the builder writes as constants.
_TANGENT_FIELDS = (
    "body_pos", "body_quat", "body_ipos", "body_iquat", "body_mass", "body_inertia",
    "site_pos", "site_quat", "jnt_pos", "dof_armature", "dof_damping", "jnt_stiffness",
    "qpos_spring",
)  # fmt: skip


@pytest.mark.parametrize("case", ["fixed", "sprung_tail"])
def test_dynamics_derivatives_equal_the_mjx_tree_reference(x64, case):
    # A design derivative differentiates the step along the model's arrays: along random tangents
    # of all of them (a quaternion's not tangent to the unit sphere: a finite difference's need
    # not be), exact.dynamics' derivative is dynamics_mjx's (MJX's homogeneous quat_to_mat; the
    # form 1 - 2 (y^2 + z^2) gave d_steady_height_d_l2 3.4e-8 off, found by
    # benchmarks.datasets check).
    _, _, lay, links, m, state, _, _ = _at_random_state(case, seed=4)
    rng = np.random.default_rng(5)
    tangent = {f: rng.normal(size=np.shape(getattr(m, f))) for f in _TANGENT_FIELDS}
    # Constants of the builder that bodies.frames does not read: the world's frame, and the
    # y-hinged bodies' unit quaternion and joint anchor at their origin (Layout.y_hinged).
    hinged = np.asarray(lay.y_hinged)
    tangent["body_pos"][0] = 0.0
    tangent["body_quat"][0] = 0.0
    tangent["body_quat"][hinged] = 0.0
    for b in np.nonzero(hinged)[0]:
        for j, _, _ in lay.body_joints[b]:
            tangent["jnt_pos"][j] = 0.0
    assert np.abs(tangent["body_quat"]).max() > 0  # the torso's frame is still moved
    # A unit quaternion's tangent with a radial part too (a difference quotient's, to O(h^2)), but
    # the torso's is kept tangent to the sphere: MJX turns its axes by the quaternion itself, so
    # there its derivative along a radial part is no rotation's.
    q0 = np.asarray(m.body_quat)
    radial = (tangent["body_quat"] * q0).sum(-1, keepdims=True) * q0
    tangent["body_quat"] = tangent["body_quat"] - radial
    tangent = {k: jnp.asarray(v) for k, v in tangent.items()}

    def slope(dynamics):
        def f(values):
            return dynamics(m.replace(**values), state, lay, links)

        values = {k: getattr(m, k) for k in _TANGENT_FIELDS}
        return jax.jit(lambda v, t: jax.jvp(f, (v,), (t,))[1])(values, tangent)

    got, ref = slope(exact.dynamics), slope(exact.dynamics_mjx)
    for name in ("mass", "bias", "passive", "damping"):
        b = np.asarray(getattr(ref, name))
        np.testing.assert_allclose(getattr(got, name), b, rtol=0, atol=1e-10 * np.abs(b).max())
    for name in ("pad_pos", "pad_rot", "pad_jacp", "pad_jacr"):
        b = np.asarray(getattr(ref.kinematics, name))
        np.testing.assert_allclose(
            getattr(got.kinematics, name), b, rtol=0, atol=1e-10 * np.abs(b).max()
        )


def test_step_equals_mujoco_projection(x64):
    # One step of the engine against the same semi-implicit step assembled from C MuJoCo's M, bias
    # and passive forces at this state (pads out of the water: no water force), the controller's
    # torque included: G, qdd0 and the state they are taken at are this step's.
    mj, d, lay, links, m, state, g, qdd0 = _at_random_state("sprung_tail", seed=4)
    cfg = config.from_dict(CASES["sprung_tail"])
    p = jax.tree.map(lambda x: jnp.asarray(x[0]), run_params(cfg))
    p = dataclasses.replace(p, height=jnp.asarray(5.0))  # the water 5 m below: no pad wet
    st = static_of(cfg, lay)
    new, out = jax.jit(exact.step, static_argnums=4)(m, state, 0.01, p, st)
    assert np.abs(out.pad_force).max() == 0.0
    full = _full_m(mj, d)
    m_r, c_r = g.T @ full @ g, g.T @ (full @ qdd0 + d.qfrc_bias)
    nr = g.shape[1]
    tau = control.motor_torque(
        m_r,
        c_r,
        np.zeros(nr),
        state.qpos[:2],
        state.qvel[:2],
        0.01,
        p,
        (np.eye(nr, 2), np.zeros(nr)),
        st.feedforward,
    )
    dt = mj.opt.timestep
    force = g.T @ d.qfrc_passive + np.eye(nr, 2) @ np.asarray(tau) - c_r
    qacc = np.linalg.solve(m_r + dt * g.T @ np.diag(mj.dof_damping) @ g, force)
    np.testing.assert_allclose(new.qvel, state.qvel + dt * qacc, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(new.qpos, state.qpos + dt * new.qvel, rtol=1e-12, atol=1e-14)


def test_closed_form_closes_the_loops(x64):
    # At any shaft angles the joint coordinates put each coupler's anchor on its rocker's: C
    # MuJoCo's connect constraints are violated by rounding only.
    mj, d, *_ = _at_random_state("roll", seed=2)
    assert d.nefc == 12
    assert np.abs(d.efc_pos).max() < 1e-12  # m: the MJCF writes its positions to 9 digits


def test_batch_equals_one_run():
    # The exact engine through the engine's batch program = its step in rollout.simulate alone.
    cfg = fast_config(
        backend="exact",
        sweep={"frequency": [7.0, 12.0], "height": [0.05], "footpad": ["rigid", "compliant"]},
    )
    ax = grid.axes(cfg)
    flat, info = runner.run(cfg, ax, quiet=True)
    assert flat["valid"].all() and info.env_steps > 0
    np.testing.assert_array_equal(flat["loop_gap_max"], 0.0)  # closed by construction
    assert np.all(
        flat["tracking_error_rms"] < 1e-4
    )  # the feedforward is the exact inverse dynamics
    mj, lay = compile_model(cfg)
    m = batch.cast(put_model(mj), jnp.float32)
    one = jax.jit(lambda p: simulate(m, p, static_of(cfg, lay)))
    idx = grid.index_grid(ax)
    for i in (0, 3):
        f, h, pad = (a.values[j] for a, j in zip(ax, idx[i], strict=True))
        p = jax.tree.map(
            lambda x: np.float32(x[0]),
            run_params(cfg, {"run.frequency": [f], "run.height": [h], "run.footpad": [pad]}),
        )
        alone = one(p)
        assert int(alone["steps"]) == flat["steps"][i]
        np.testing.assert_allclose(float(alone["lift"]), flat["lift"][i], rtol=2e-4)


def _lift(backend: str, **sim) -> np.ndarray:
    # The default averaging window (1 warm-up cycle, 3 averaged): the one the claims below were
    # measured on.
    cfg = config.from_dict(
        {
            "backend": backend,
            "sim": {"precision": "float64", **sim},
            "sweep": {"frequency": [7.0, 13.0], "height": [0.04], "footpad": ["rigid"]},
        }
    )
    return runner.run(cfg, grid.axes(cfg), quiet=True)[0]["lift"]


# benchmarks.exact (configs/lift.yaml, float64, docs/exact.md): the exact engine at 0.5 ms is
# within 4.1e-4 of its 0.125 ms lift; held here at 0.5 ms against 0.25 ms.
EXACT_DT_RTOL = 4.1e-4


# benchmarks.exact: the reduced-order model (ideal crank speed, 128 crank angles) is within
# 8.0e-4 of the exact engine's lift over the lift map: two independent models with exact loops.
REDUCED_RTOL = 8.0e-4


def test_reduced_model_equals_exact():
    cfg = config.from_dict({})
    red = reduced.fixed_base(cfg, [7.0, 13.0], [0.04, 0.04], ["rigid", "rigid"])
    np.testing.assert_allclose(red["lift"], _lift("exact"), rtol=REDUCED_RTOL)


def test_exact_time_step_converged():
    np.testing.assert_allclose(_lift("exact"), _lift("exact", timestep=2.5e-4), rtol=EXACT_DT_RTOL)


def test_soft_loops_converge_to_exact():
    # MJX's soft loop closures, refined in step with the time step (timeconst 2 dt, impedance ->
    # 1), approach the exact engine's closed-form ones at first order: the error halves with dt.
    ref = _lift("exact")
    errors = [
        np.abs(
            _lift(
                "mjx-soft",
                timestep=dt,
                **(
                    {"solref": [2 * dt, 1.0], "solimp": [0.999, 0.9999, 0.001]} if dt < 5e-4 else {}
                ),
            )
            - ref
        ).max()
        / ref.max()
        for dt in (5e-4, 2.5e-4, 1.25e-4)
    ]
    assert errors[0] > errors[1] > errors[2]
    assert 1.6 < errors[1] / errors[2] < 2.4


def test_the_y_hinged_bodies_are_the_legs_and_the_tail():
    # bodies.frames turns these bodies about y by two columns (Layout.y_hinged): the builder's
    # shafts, couplers, rockers and tail, in every experiment; a body that is not so is refused.
    from wr_jax.physics import model

    for case in ("fixed", "sprung_tail", "free"):
        mj, lay = compile_model(config.from_dict(CASES[case]))
        names = [mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(mj.nbody)]
        flagged = {n for n, f in zip(names, lay.y_hinged, strict=True) if f}
        assert flagged == {n for n in names if n.endswith(("_shaft", "_coupler", "_rocker"))} | (
            {"tail"} if "tail" in names else set()
        )
        assert len(flagged) >= 10
    mj, _ = compile_model(config.from_dict({}))
    mj.body_quat[names.index("front_left_coupler")] = [0.0, 1.0, 0.0, 0.0]
    with pytest.raises(AssertionError, match="front_left_coupler"):
        model._y_hinged(mj)
