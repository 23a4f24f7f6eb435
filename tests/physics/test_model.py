"""The MJCF robot under MJX against the closed-form four-bar, and its loop closures."""

from __future__ import annotations

import jax
import mujoco
import numpy as np
import pytest
from conftest import fast_config
from mujoco import mjx

from wr_jax import config
from wr_jax.backends.rollout import trajectory
from wr_jax.config import grid
from wr_jax.engine import runner
from wr_jax.experiments import roll
from wr_jax.physics.kinematics import leg_pose
from wr_jax.physics.model import LEGS, assembled_inertia, compile_model, legs_inertia, links_of
from wr_jax.physics.params import run_params, static_of


def test_closed_form_matches_model_brief():
    # docs/model.md: F spans u in [-7.51, -1.95] cm, z in [-7.50, 0.20] cm; coupler 18-59.5 deg.
    links = links_of(fast_config())
    pose = leg_pose(np.linspace(0, 2 * np.pi, 3601), links)
    foot = np.asarray(pose.foot) * 100
    np.testing.assert_allclose([foot[:, 0].min(), foot[:, 0].max()], [-7.51, -1.95], atol=0.006)
    np.testing.assert_allclose([foot[:, 1].min(), foot[:, 1].max()], [-7.50, 0.20], atol=0.006)
    theta3 = np.degrees(np.asarray(pose.coupler_angle))
    np.testing.assert_allclose([theta3.min(), theta3.max()], [18.0, 59.5], atol=0.1)


def test_mass_inertia_and_structure():
    cfg = fast_config()
    mj, lay = compile_model(cfg)
    assert mj.nv == 10 and mj.neq == 4 and mj.nu == 2
    np.testing.assert_allclose(mj.body_mass.sum(), cfg.robot.mass, rtol=1e-12)
    torso = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, "torso")
    # Table I's inertias are the assembled robot's: the torso holds them less the legs' share.
    np.testing.assert_allclose(
        mj.body_inertia[torso] + legs_inertia(mj), [3.99e-5, 5.31e-4, 5.32e-4], rtol=1e-8
    )
    assert np.all(mj.body_inertia[torso] < [3.99e-5, 5.31e-4, 5.32e-4])
    assert mj.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT


def _cycle(**sections):
    cfg = fast_config(**sections)
    mj, lay = compile_model(cfg)
    m = mjx.put_model(mj)
    static = static_of(cfg, lay)
    p = run_params(cfg, {"run.frequency": [10.0], "run.height": [0.04], "run.footpad": ["rigid"]})
    p = jax.tree.map(lambda x: np.float32(x[0]), p)
    n = int(round(1 / (10.0 * cfg.sim.timestep)))
    out = jax.jit(lambda m, p: trajectory(m, p, static, n))(m, p)
    return cfg, lay, jax.tree.map(np.asarray, out)


@pytest.fixture(scope="module")
def cycle():
    """One crank cycle at 10 Hz, 40 mm, rigid pads: per-step signals (the default, exact engine)."""
    return _cycle()


def test_foot_path_matches_closed_form(cycle):
    cfg, lay, out = cycle
    links, r = links_of(cfg), cfg.robot
    x_axes = {"front": r.links.l7 - r.l_com, "rear": -r.l_com}
    pos = out.pad_pos - np.array([0, 0, 0.04])  # back to the torso frame
    for k, name in enumerate(LEGS):
        phi = lay.leg_phi_ref[k] + out.shaft[:, lay.leg_motor[k]]
        foot = np.asarray(leg_pose(phi, links).foot)
        x_o = x_axes[name.split("_")[0]]
        expected = np.stack(
            [
                x_o - foot[:, 0],
                np.full(len(phi), r.leg_width / 2 * (1 if "left" in name else -1)),
                -r.h_com + foot[:, 1],
            ],
            axis=-1,
        )
        err = np.linalg.norm(pos[:, k] - expected, axis=-1)
        assert err.max() < 0.5e-3, (name, err.max())
    # The cycle really is a full turn.
    assert np.ptp(out.shaft[:, 0]) > 0.95 * 2 * np.pi


def test_loop_gap_small_at_default_settings(cycle):
    # The soft-loop engine's loops at its default solref/solimp and -Jdot qdot term stay within
    # 0.5 mm; the exact engine's are closed by construction.
    _, _, out = _cycle(backend="mjx-soft")
    assert 0.0 < out.loop_gap.max() < 0.5e-3
    assert cycle[2].loop_gap.max() == 0.0


@pytest.mark.parametrize("direction", [1, -1])
def test_crank_direction_sign_of_lift(direction):
    # docs/model.md: with phi increasing the legs make net lift and forward thrust; reversed,
    # net downforce.  Whole fixed-base runs at 10 Hz, 50 mm.
    cfg = fast_config(
        gait={"crank_direction": direction}, sweep={"frequency": [10.0], "height": [0.05]}
    )
    flat, _ = runner.run(cfg, grid.axes(cfg), quiet=True)
    lift, thrust = float(flat["lift"][0]), float(flat["thrust"][0])
    if direction == 1:
        assert lift > 0.5 and thrust > 0.3
    else:
        assert lift < -0.05
    assert bool(flat["valid"][0])


def test_configured_inertias_are_the_assembled_robots():
    # Table I's inertias are the whole robot's: the torso gets them less the legs' share, so
    # C MuJoCo's own composite (its joint-space mass matrix on the roll hinge, and the subtree
    # sums) gives back the configured values, not the torso's.
    # The MJCF writes the torso's share with 9 significant digits: agreement to ~1e-9 of it.
    rtol = 1e-8
    for inertia in (3.99e-5, 1.2e-3):
        cfg = fast_config(experiment="roll", robot={"inertia": {"roll": inertia}})
        mj, lay = compile_model(cfg)
        assert abs(roll.model_values(mj)["roll_inertia_assembled"] / inertia - 1) < rtol
        np.testing.assert_allclose(
            assembled_inertia(mj), [inertia, 5.31e-4, cfg.robot.inertia.effective_yaw], rtol=rtol
        )
        # The legs' share is what MuJoCo's mass matrix holds on the roll hinge beyond the torso.
        d = mujoco.MjData(mj)
        mujoco.mj_forward(mj, d)
        full = np.zeros((mj.nv, mj.nv))
        mujoco.mj_fullM(mj, d, full)
        # (The torso's own moment about the hinge: about its COM, plus its COM's offset, which puts
        # the assembled COM on the hinge: tests/physics/test_com.py.)
        roll_dof, p = lay.torso_roll_dof, mj.body_ipos[1]
        torso = mj.body_inertia[1][0] + mj.body_mass[1] * (p[1] ** 2 + p[2] ** 2)
        assert np.linalg.norm(p) > 0.01  # the legs' mass is mostly aft: the torso's sits ahead
        np.testing.assert_allclose(
            full[roll_dof, roll_dof] - torso, legs_inertia(mj)[0], rtol=1e-12
        )
    # The prototype's legs hold ~1.9e-5 of its 3.99e-5: a value below the legs' share is refused.
    with pytest.raises(
        config.ConfigError, match=r"robot.inertia.roll = 1e-05 kg m\^2 is the whole robot's"
    ):
        compile_model(fast_config(experiment="roll", robot={"inertia": {"roll": 1e-5}}))


def test_pad_angle_turns_the_stroke_face_about_the_hinge():
    """The compiled pad's normal is the closed form's at theta3 + alpha; 0 is the paper's pad, bit
    for bit."""
    from wr_jax.physics.kinematics import pad_axes_torso
    from wr_jax.physics.model import build_mjcf, leg_reference_angles

    base = config.from_dict({})
    tilted = config.with_overrides(base, {"robot.pad_angle": 20.0})
    assert build_mjcf(config.with_overrides(base, {"robot.pad_angle": 0.0})) == build_mjcf(base)
    mj, lay = compile_model(tilted)
    d = mujoco.MjData(mj)
    mujoco.mj_kinematics(mj, d)
    torso = d.xmat[1].reshape(3, 3)
    for k, phi in enumerate(leg_reference_angles(base.gait.left_right_phase)):
        theta3 = float(leg_pose(phi, links_of(base)).coupler_angle)
        n = torso.T @ d.site_xmat[lay.pad_site[k]].reshape(3, 3)[:, 2]
        expected = np.asarray(pad_axes_torso(theta3, np.radians(20.0)))[:, 2]
        np.testing.assert_allclose(n, expected, atol=1e-8)
        untilted = np.asarray(pad_axes_torso(theta3))[:, 2]
        assert np.degrees(np.arccos(np.clip(n @ untilted, -1, 1))) == pytest.approx(
            20.0, abs=1e-5
        )  # 9 digits


def test_pad_angle_moves_lift_the_same_in_mjx_and_the_reduced_model():
    from wr_jax.backends import reduced

    out = {}
    for angle in (0.0, 15.0):
        cfg = fast_config(robot={"pad_angle": angle}, run={"frequency": 9.7, "height": 0.05})
        flat, _ = runner.run(cfg, grid.design(cfg), quiet=True)
        red = reduced.fixed_base(cfg, 9.7, 0.05, "rigid")
        out[angle] = (float(flat["lift"][0]), float(red["lift"]))
    (m0, r0), (m1, r1) = out[0.0], out[15.0]
    assert abs(m1 - m0) > 0.02 * abs(m0)  # the tilt matters
    # Both models see the tilt alike: each lift within the models' own 0.08% (docs/validation.md),
    # so the changes (~28% of the lift here) agree to 2 x 0.08% / 0.28 = 0.6% (measured 0.22%).
    assert (m1 - m0) == pytest.approx(r1 - r0, rel=6e-3)


def test_rear_pair_takes_its_own_crank_height_and_pad_angle():
    """robot.rear: the rear shaft and rockers sit at their own depth, the rear pads at their own
    angle (closed form per pair, MuJoCo's kinematics at the reference pose); null is the front's
    value, MJCF bit for bit."""
    from wr_jax.physics.kinematics import pad_axes_torso
    from wr_jax.physics.model import build_mjcf, leg_reference_angles

    base = config.from_dict({})
    assert build_mjcf(
        config.with_overrides(
            base,
            {"robot.rear.h_com": base.robot.h_com, "robot.rear.pad_angle": base.robot.pad_angle},
        )
    ) == build_mjcf(base)
    cfg = config.with_overrides(
        base, {"robot.pad_angle": 5.0, "robot.rear.h_com": 0.02, "robot.rear.pad_angle": -12.0}
    )
    mj, lay = compile_model(cfg)
    d = mujoco.MjData(mj)
    mujoco.mj_kinematics(mj, d)
    r = cfg.robot
    for k, (name, phi) in enumerate(
        zip(LEGS, leg_reference_angles(base.gait.left_right_phase), strict=True)
    ):
        rear = name.startswith("rear")
        depth, angle = (0.02, -12.0) if rear else (r.h_com, 5.0)
        pose = leg_pose(phi, links_of(cfg))
        foot = np.asarray(pose.foot)
        x_o = -r.l_com if rear else r.links.l7 - r.l_com
        side = r.leg_width / 2 * (1 if "left" in name else -1)
        np.testing.assert_allclose(
            d.site_xpos[lay.pad_site[k]], [x_o - foot[0], side, -depth + foot[1]], atol=1e-8
        )
        n = d.site_xmat[lay.pad_site[k]].reshape(3, 3)[:, 2]
        np.testing.assert_allclose(
            n,
            np.asarray(pad_axes_torso(float(pose.coupler_angle), np.radians(angle)))[:, 2],
            atol=1e-8,
        )
    with pytest.raises(
        config.ConfigError, match="model: reduced needs the rear pair like the front"
    ):
        from wr_jax.backends import reduced

        reduced.fixed_base(cfg, 9.0, 0.05, "rigid")
