"""Pitch and free running (issue 16): conventions, conservation, the reduced criterion, the
outcome."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from wr_jax import config
from wr_jax.cli import main
from wr_jax.engine import traces
from wr_jax.experiments import pitch
from wr_jax.paper import pitch_model
from wr_jax.physics.model import compile_model
from wr_jax.studies.search import grid_search

FAST_PITCH = {"sim": {"warmup_cycles": 0.5, "average_cycles": 1}}


def _ode_failure(m0, k, inertia, limit, t_end=5.0):
    """The linear model integrated numerically: first time |theta| reaches the limit (NaN if
    never)."""
    hit = lambda t, y: abs(y[0]) - limit  # noqa: E731
    hit.terminal = True
    r = solve_ivp(
        lambda t, y: [y[1], (m0 + k * y[0]) / inertia],
        (0, t_end),
        [0.0, 0.0],
        events=hit,
        rtol=1e-11,
        atol=1e-13,
    )
    return r.t_events[0][0] if len(r.t_events[0]) else math.nan


@pytest.mark.parametrize(
    "m0, k", [(0.13, 0.2), (0.13, 0.0), (0.13, -0.2), (-0.05, -0.5), (0.05, -0.5), (-0.2, 0.3)]
)
def test_reduced_criterion_is_the_linear_equation_solved(m0, k):
    inertia, limit = 5.3e-4, math.radians(45)
    outcome, t = pitch_model.failure(m0, k, inertia, limit)
    numeric = _ode_failure(m0, k, inertia, limit)
    if math.isnan(numeric):
        assert outcome == "steady" and math.isnan(t)
    else:
        assert outcome == ("nose up" if m0 > 0 else "nose down")
        assert t == pytest.approx(numeric, rel=1e-6)


def test_reduced_criterion_steady_case_exists():
    # k < 0 with 2 theta* below the limit: an oscillation about theta* that never reaches it
    assert pitch_model.failure(0.05, -0.5, 5.3e-4, math.radians(45)) == (
        "steady",
        pytest.approx(math.nan, nan_ok=True),
    )


def test_gravity_has_no_moment_about_the_hinge_and_the_tails_arm_about_the_table_i_com():
    # The reduced model's gravity term: about the COM (the hinge's point) the weight has no moment,
    # with a tail or without; about the Table I COM (the origin) the tail's weight has its arm.
    base = config.from_dict({"experiment": "pitch"})
    tail = config.from_dict(
        {"experiment": "pitch", "robot": {"tail": {"length": 0.15, "mass": 0.01}}}
    )
    g = base.water.gravity
    for c in (base, tail):
        assert abs(pitch_model.gravity_moment(compile_model(c)[0], g)) < 1e-9
    without = pitch_model.gravity_moment(compile_model(base)[0], g, about="origin")
    with_tail = pitch_model.gravity_moment(compile_model(tail)[0], g, about="origin")
    arm = base.robot.length / 2 + 0.15  # behind the torso origin: a nose-up moment
    assert abs(without) < 1e-9
    assert with_tail == pytest.approx(0.01 * g * arm, rel=1e-9)


def test_pitch_is_nose_up_positive_and_the_hinge_is_the_torso():
    c = config.from_dict({"experiment": "pitch", "run": {"pitch": 10.0}})
    t = traces.record(c, 2)
    assert t.out.pitch_angle[0] == pytest.approx(math.radians(10.0), rel=1e-6)
    d = mujoco.MjData(t.model)
    d.qpos[:] = t.qpos[0]
    mujoco.mj_kinematics(t.model, d)
    body = {
        m: mujoco.mj_name2id(t.model, mujoco.mjtObj.mjOBJ_BODY, f"{m}_shaft")
        for m in ("front", "rear")
    }
    front, rear = d.xpos[body["front"]], d.xpos[body["rear"]]
    assert front[2] > rear[2]  # nose up: the front crank axis is the higher


def _momentum_drift(dt: float) -> float:
    """Relative change of the y angular momentum (about the COM) between two crank cycles at 10
    Hz."""
    c = config.from_dict(
        {
            "experiment": "free",
            "water": {"density": 1e-12},
            "run": {"height": 0.3, "speed": 0.2, "frequency": 10.0},
            "pitch": {"max_time": 0.3},
            "robot": {"crank_armature": 0.0},
            "sim": {"timestep": dt},
        }
    )
    every = round(1e-3 / dt)
    t = traces.record(c, 200, every)  # two whole cycles (0.2 s), a frame every 1 ms
    d = mujoco.MjData(t.model)
    momentum = []
    for q, v in zip(t.qpos, t.qvel, strict=True):
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(t.model, d)
        mujoco.mj_subtreeVel(t.model, d)
        momentum.append(d.subtree_angmom[1, 1])
    momentum = np.array(momentum)
    assert (
        abs(momentum).max() > 1e-5 and abs(t.out.pitch_angle).max() > 1e-3
    )  # legs turn, the torso answers
    return abs(momentum[100:].mean() / momentum[:100].mean() - 1)


def test_free_body_without_water_conserves_its_angular_momentum():
    """No water, no external moment about the COM (gravity acts there): motors and loops are
    internal.

    The cranks' armature is off: MuJoCo adds it as a rotor fixed in the world, whose reaction the
    torso never feels.  What is left is the integrator's error, first order in the time step
    (semi-implicit Euler): measured 5.3% between cycles at 0.5 ms and 1.3% at 0.125 ms.
    """
    coarse, fine = _momentum_drift(5e-4), _momentum_drift(1.25e-4)
    assert fine < 0.02
    assert 3.0 < coarse / fine < 5.5  # x4 smaller step, x4 smaller error


def test_table_one_robot_never_runs_level():
    """Paper §VII: "the pitch motion of the robot is unstable".  With the hinge through the COM
    (issue 45) it pitches over nose up within a crank cycle or two at 8-12 Hz; at 7 Hz it stays
    under the 45 deg limit only by riding on its hull's rear, trimmed ~30 deg nose up."""
    ds = grid_search(
        {"experiment": "pitch", "run": {"height": 0.06}, "sweep": {"frequency": [7.0, 12.0]}},
        quiet=True,
    )
    assert list(ds["outcome"].values) == [pitch.ON_HULL, pitch.NOSE_UP]
    assert ds["failure_time"].values[1] < 0.3 and np.isnan(ds["failure_time"].values[0])
    assert 20 < np.degrees(ds["pitch_mean"].values[0]) < 45 and ds["hull_wet_time"][0] > 2.0
    assert ds["valid"].values.all()


def test_initial_pitch_is_traced_for_free_bodies():
    """run.pitch is an initial coordinate of the pitch hinge: one model, one program (a weld's angle
    for fixed)."""
    from wr_jax.config import grid
    from wr_jax.engine import runner

    cfg = config.from_dict(
        {"experiment": "pitch", "sweep": {"pitch": [-5.0, 0.0, 5.0], "speed": [0.0, 0.5]}}
    )
    plan = runner.plan(cfg, grid.design(cfg))
    assert (plan["models"], plan["compiled_groups"]) == (1, 1)


def test_a_plate_needs_a_tail():
    with pytest.raises(config.ConfigError, match=r"robot.tail.*plate_radius = 0.03 needs a tail"):
        config.from_dict({"robot": {"tail": {"plate_radius": 0.03}}})


def _tail_angle(cfg, seconds: float, start: float = 0.0) -> np.ndarray:
    """The sprung tail's root angle every step of a native run (torso welded: the tail moves
    alone)."""
    mj, _ = compile_model(cfg)
    j = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, "tail_hinge")
    d = mujoco.MjData(mj)
    d.qpos[mj.jnt_qposadr[j]] = start
    out = []
    for _ in range(int(seconds / mj.opt.timestep)):
        mujoco.mj_step(mj, d)
        out.append(d.qpos[mj.jnt_qposadr[j]])
    return np.array(out)


def test_sprung_tail_sags_to_its_static_balance_and_swings_at_its_frequency():
    m, length, g, k = 0.005, 0.15, 9.81, 0.02
    tail = {"length": length, "mass": m, "stiffness": k}
    # Balance: k (theta - ref) + m g L cos(theta) = 0 (nose-up positive angles raise the tip); the
    # preload ref = m g L / k puts it at the rigid pose. Started 0.3 rad off, the tail returns
    # there.
    ref = m * g * length / k
    balance = brentq(lambda th: k * (th - ref) + m * g * length * math.cos(th), -1.5, 1.5)
    assert abs(balance) < 1e-12
    sag = _tail_angle(
        config.from_dict({"robot": {"tail": {**tail, "damping": 0.002}}}), 3.0, start=-0.3
    )
    assert abs(sag[-1] - balance) < 1e-5  # rad
    # Small swings about the balance: I = m L^2 + 2/5 m r^2, stiffness k - m g L sin(theta0).
    inertia = m * length**2 + 0.4 * m * 0.004**2
    omega = math.sqrt((k - m * g * length * math.sin(balance)) / inertia)
    swing = (
        _tail_angle(config.from_dict({"robot": {"tail": tail}}), 2.0, start=balance + 0.005)
        - balance
    )
    assert np.abs(swing).max() == pytest.approx(0.005, rel=1e-2)  # undamped: the amplitude stays
    ups = np.nonzero((swing[:-1] < 0) & (swing[1:] >= 0))[0]
    period = (ups[-1] - ups[0]) / (len(ups) - 1) * 5e-4
    assert period == pytest.approx(
        2 * math.pi / omega, rel=2e-3
    )  # 0.471 s; Euler and the step's grid


def test_sprung_tail_needs_a_mass():
    with pytest.raises(config.ConfigError, match="a sprung tail needs a length and a tip mass"):
        config.from_dict({"robot": {"tail": {"length": 0.15, "stiffness": 0.02}}})


def test_the_tail_plate_pushes_the_tail_up_and_holds_the_pitch():
    """The plate starts 10 mm under water; a nose-up pitch pushes it deeper and the water pushes it
    back up."""
    c = config.from_dict(
        {
            "experiment": "pitch",
            "run": {"height": 0.06, "frequency": 9.0},
            "robot": {"tail": {"length": 0.15, "mass": 0.005, "drop": 0.07, "plate_radius": 0.03}},
        }
    )
    t = traces.record(c, 100, 10)  # 0.5 s
    lift = t.out.tail_force[:, 2]
    assert lift.mean() > 0.1  # N, upward on average (measured 0.20; it pulls down while rising out)
    assert np.abs(t.out.pitch_angle).max() < math.radians(
        20
    )  # held (no plate: past 45 deg by 0.11 s)
    assert t.out.pad_force.shape == (
        100,
        4,
        3,
    )  # the plate is not a pad: leg results stay the legs' own


@pytest.mark.parametrize(
    "args, needle",
    [
        (["configs/lift.yaml"], "experiment: 'fixed'"),
        (["--frequency", "seven"], "expected comma-separated numbers"),
        (["--set", "robot.tail"], "expected KEY=VALUE"),
    ],
)
def test_pitch_model_refuses_bad_input(args, needle, capsys):
    assert main(["pitch-model", *args]) == 2
    assert needle in capsys.readouterr().err


def test_rear_pair_set_lower_is_the_rear_legs_run_lower():
    """robot.rear.h_com deeper by d = the rear legs of the unchanged robot at a COM height d lower
    (the fixed base's water sees only where the pads are); the front legs keep the unchanged robot's
    lift."""
    h, d, run = 0.05, 0.006, {"frequency": 9.7}
    ref = grid_search(
        {**FAST_PITCH, "run": run, "sweep": {"height": [h, h - d]}}, quiet=True, explorer=False
    )
    low = grid_search(
        {**FAST_PITCH, "run": {**run, "height": h}, "robot": {"rear": {"h_com": 0.011 + d}}},
        quiet=True,
        explorer=False,
    )
    legs, same = low["leg_lift"].values.reshape(4), ref["leg_lift"].values
    assert abs(same[1, 2:] / same[0, 2:] - 1).min() > 0.03  # 6 mm matters
    # float32 programs of two different models: 6.1e-6 measured.
    np.testing.assert_allclose(legs[:2], same[0, :2], rtol=2e-5)
    np.testing.assert_allclose(legs[2:], same[1, 2:], rtol=2e-5)


def test_symmetric_load_cancels_the_lift_moment_but_not_the_thrusts():
    """COM midway between the crank axes: the pairs' lifts pull with equal and opposite arms, so the
    water's pitch moment does not depend on the wheelbase l7.  With the pairs in phase (pace) that
    holds at every instant (max and min too); 90 degrees apart only on average.  What is left is not
    zero (0.17 N m nose up at 9.7 Hz, 50 mm): the thrust acts below the COM and each pad lifts ahead
    of its own crank axis — why a symmetric load does not give a level mean in this robot
    (docs/pitch.md)."""
    out = {}
    for l7 in (0.17325, 0.21):
        ds = grid_search(
            {
                **FAST_PITCH,
                "run": {"frequency": 9.7, "height": 0.05},
                "robot": {"links": {"l7": l7}, "l_com": l7 / 2},
                "sweep": {"gait": [0.0, 90.0]},
            },
            quiet=True,
            explorer=False,
        )
        out[l7] = {
            k: ds[k].values for k in ("pitch_moment", "pitch_moment_max", "pitch_moment_min")
        }
    a, b = out[0.17325], out[0.21]
    np.testing.assert_allclose(b["pitch_moment"], a["pitch_moment"], rtol=1e-4)  # 2.1e-5 measured
    for k in ("pitch_moment_max", "pitch_moment_min"):
        assert b[k][0] == pytest.approx(a[k][0], rel=1e-4)  # pace: 4.1e-6 measured
        assert abs(b[k][1] / a[k][1] - 1) > 0.05  # 90 degrees: 7.7% and 20% apart
    assert (a["pitch_moment"] > 0.1).all()


def test_pitch_map_draws_over_another_axis_when_the_com_is_not_swept(tmp_path):
    """The map's x axis: the COM offset where swept, else the first other numeric axis with its
    units."""
    import matplotlib.pyplot as plt
    import xarray as xr

    from wr_jax.output import plots
    from wr_jax.studies import search

    coords = {"frequency": [7.0, 9.0], "robot.rear.pad_angle": [-40.0, 0.0], "footpad": ["rigid"]}
    ds = xr.Dataset(
        {
            "outcome": (tuple(coords), np.array([[[0], [2]], [[2], [2]]])),
            "failure_time": (tuple(coords), np.array([[[np.nan], [0.1]], [[0.2], [0.1]]])),
        },
        coords=coords,
        attrs={"experiment": "pitch"},
    )
    ds["robot.rear.pad_angle"].attrs["units"] = "deg"
    assert plots.pitch_x_axis(ds) == "robot.rear.pad_angle"
    assert "pitch_map.png" in search.written_figures(ds)
    fig = plots.pitch_map(ds)
    assert fig.axes[0].get_xlabel() == "rear.pad_angle (deg)"
    plt.close(fig)
    with_com = ds.expand_dims(com=[0.1, 0.2]).transpose(
        "frequency", "robot.rear.pad_angle", "footpad", "com"
    )
    assert plots.pitch_x_axis(with_com) == "com"
    assert (
        plots.pitch_x_axis(ds.isel({"robot.rear.pad_angle": [0]})) is None
    )  # frequency alone: no map
    assert "pitch_map.png" not in search.written_figures(ds.isel({"robot.rear.pad_angle": [0]}))


def test_the_pitch_model_takes_a_one_valued_axis_as_a_setting_and_names_the_held_ones():
    # `pitch-model --set 'sweep.robot.tail.plate_radius=[0.03]'` compares the plate's robot; the
    # config's other axes (the phase) are held at its own value, and the command says so.
    cfg = config.load_with("configs/pitch.yaml", ["sweep.robot.tail.plate_radius=[0.03]"])
    folded, held = pitch_model.settings_of(cfg)
    assert folded.robot.tail.plate_radius == 0.03 and cfg.robot.tail.plate_radius == 0.0
    assert held == ["gait.front_rear_phase"]
