"""Roll: the eq. 15 pendulum against closed forms and ODE integration; gait symmetry; capsizing."""

from __future__ import annotations

import math
from types import SimpleNamespace

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import fast_config
from scipy.integrate import solve_ivp
from scipy.special import ellipk

from wr_jax.config import grid
from wr_jax.engine import runner
from wr_jax.experiments import roll as capsize
from wr_jax.physics import pendulum as roll

W_A, F_MAX, L0 = 0.05375, 4.97, 0.04672


def test_small_release_angle_is_a_simple_pendulum():
    # theta_max -> 0: the second term dominates; in psi = pi theta / (2 theta_max) the motion is
    # psi'' = -w0^2 sin(psi) released at psi = 90 deg, period 4 K(m = 1/2) / w0.
    tm, inertia = 1e-4, 1.2e-3
    a = 2 * F_MAX / (W_A * math.sin(tm) + 2 * L0 * math.cos(tm))
    w0 = math.sqrt(math.pi / (2 * tm) * a * L0 * W_A / (2 * inertia))
    expected = w0 / (4 * ellipk(0.5))
    got = float(roll.pendulum_frequency(inertia, F_MAX, W_A, L0, tm))
    # The first term is O(W_a theta_max / l0) ~ 1e-4 of the second here.
    assert abs(got / expected - 1) < 2e-4


def _eq15_written_out(theta, inertia, f_max, w_a, l0, theta_max):
    """Paper eq. 14-15 typed in again from the text (A restored in the second term), numpy."""
    a = 2 * f_max / (w_a * np.sin(theta_max) + 2 * l0 * np.cos(theta_max))
    return -a * w_a**2 * np.sin(2 * theta) / (8 * inertia) - a * l0 * w_a * np.sin(
        2 * np.pi * theta / (4 * theta_max)
    ) * np.cos(theta) ** 2 / (2 * inertia)


@pytest.mark.parametrize("inertia, theta_deg", [(3.99e-5, 30.0), (1.2e-3, 30.0), (1e-4, 70.0)])
def test_matches_an_independent_integration_of_eq15(inertia, theta_deg, x64):
    # The reference integrates the right-hand side written out above, not the module's, so an
    # error in either term (e.g. /(4 I) for /(8 I)) fails; at 70 deg the first term, which grows
    # with the amplitude, is a third of the restoring moment.
    tm = math.radians(theta_deg)

    def rhs(t, y):
        return [y[1], _eq15_written_out(y[0], inertia, F_MAX, W_A, L0, tm)]

    def crossing(t, y):
        return y[0]

    crossing.direction = -1
    sol = solve_ivp(
        rhs, [0, 5], [tm, 0.0], method="DOP853", rtol=1e-12, atol=1e-14, events=crossing
    )
    reference = 1.0 / (4.0 * sol.t_events[0][0])  # symmetric: a quarter period to theta = 0
    got = float(roll.pendulum_frequency(inertia, F_MAX, W_A, L0, tm))
    # The module claims ~1e-10 (64-point Gauss-Legendre); 1e-8 leaves room for the ODE's tolerance.
    assert abs(got / reference - 1) < 1e-8
    np.testing.assert_allclose(
        float(roll.acceleration(0.3 * tm, inertia, F_MAX, W_A, L0, tm)),
        _eq15_written_out(0.3 * tm, inertia, F_MAX, W_A, L0, tm),
        rtol=1e-12,
    )


def test_vmapped_and_float32_agree_with_loop():
    inertia = np.geomspace(1e-5, 1e-2, 7)
    fmax = np.linspace(3, 15, 7)
    batched = np.asarray(
        jax.vmap(roll.pendulum_frequency, in_axes=(0, 0, None))(inertia, fmax, W_A)
    )
    looped = np.array(
        [float(roll.pendulum_frequency(i, f, W_A)) for i, f in zip(inertia, fmax, strict=True)]
    )
    np.testing.assert_allclose(batched, looped, rtol=1e-6)
    # Frequency scales as I^-1/2 and f_max^1/2 (theta'' is linear in A / I).
    np.testing.assert_allclose(
        float(roll.pendulum_frequency(4e-4, 8.0, W_A)),
        float(roll.pendulum_frequency(1e-4, 2.0, W_A)),
        rtol=1e-6,
    )


def test_minimum_inertia_is_where_roll_meets_running_frequency():
    f_run = np.array([7.0, 12.0])
    i_min = np.asarray(roll.minimum_inertia(f_run, F_MAX, W_A))
    np.testing.assert_allclose(
        np.asarray(roll.pendulum_frequency(i_min, F_MAX, W_A)), f_run, rtol=1e-6
    )


def test_trot_cancels_the_roll_moment_and_pace_does_not():
    cfg = fast_config(sweep={"gait": ["pace", "trot"], "frequency": [9.0], "height": [0.05]})
    flat, _ = runner.run(cfg, grid.axes(cfg), quiet=True)
    pace, trot = flat["roll_moment_abs_mean"]
    assert pace > 0.01  # N m: same-side legs strike together
    # Trot: diagonal legs mirror each other about the body axis, moment cancels to rounding.
    assert trot < 1e-4 * pace and abs(flat["roll_moment"][1]) < 1e-4 * pace


def _fake_step(roll_angle, height=0.06):
    z2 = jnp.zeros(2)
    return SimpleNamespace(
        roll_angle=jnp.asarray(roll_angle),
        height=jnp.asarray(height),
        shaft_vel=z2 + 1.0,
        omega_ref=z2 + 1.0,
        loop_gap=jnp.zeros(4),
        pad_force=jnp.zeros((4, 3)),
        hull_volume=jnp.asarray(0.0),
        hull_clearance=jnp.asarray(height - 0.015),
        hull_force=jnp.zeros(3),
    )


def _fake_params():
    """The run parameters the roll statistics read: a 2 s run at 3 Hz (settle window 4 cycles)."""
    return SimpleNamespace(
        transient=0.5,
        capsize_angle=math.radians(60),
        mass=0.06163,
        density=1000.0,
        reach=0.106,
        max_time=2.0,
        max_loop_gap=2e-3,
        max_tracking_error=0.1,
        settle_cycles=3,
        frequency=3.0,
    )


def test_capsize_flag_on_constructed_signals():
    params = _fake_params()
    acc = capsize.init(jnp.float32)
    t = np.arange(0, 2.0, 1e-3)
    growing = (
        0.01 * np.exp(3 * t) * np.sin(2 * np.pi * 3 * t)
    )  # passes 60 deg (1.047 rad) near 1.52 s
    for tk, r in zip(t, growing, strict=True):
        acc = capsize.update(acc, _fake_step(r), tk, 1e-3, params, jnp.array(True))
        if capsize.done(acc, tk, params):
            break
    first = t[np.argmax(np.abs(growing) > math.radians(60))]
    assert bool(acc.capsized) and abs(float(acc.capsize_time) - first) < 1e-6
    assert int(capsize.finalize(acc, params)["outcome"]) == capsize.CAPSIZED


@pytest.mark.parametrize(
    ("wet", "outcome"),
    [
        ((1.8, 2.0), capsize.ON_HULL),  # in the water at the end
        ((0.6, 0.7), capsize.ON_HULL),  # its last wet step ends inside the last 4 cycles (1.333 s)
        ((0.55, 0.65), capsize.STABLE),  # ... and just before them
        ((0.2, 0.5), capsize.STABLE),  # a splash early on, dry afterwards
    ],
)
def test_an_upright_run_with_its_hull_wet_in_its_last_cycles_rode_on_its_hull(wet, outcome):
    # common.on_hull: the vertical experiment's dry-hull window, settle_cycles + 1 = 4 crank
    # cycles at 3 Hz, before the end of a 2 s run.
    params = _fake_params()
    acc = capsize.init(jnp.float32)
    dt = 1e-3
    for k in range(2000):
        tk = k * dt
        height = 0.014 if wet[0] <= tk < wet[1] - dt / 2 else 0.06  # the underside 15 mm down
        acc = capsize.update(acc, _fake_step(0.01, height), tk, dt, params, jnp.array(True))
    result = capsize.finalize(acc, params)
    assert int(result["outcome"]) == outcome
    assert np.isfinite(float(result["roll_amplitude"]))  # both ran to the end: their statistics


def test_prototype_capsizes_and_heavy_roll_inertia_is_stable():
    # 3-D roll sim, pace. At 8 Hz the prototype's 3.99e-5 kg m^2 (the assembled robot's) capsizes
    # (paper §VI); 1.2e-3 kg m^2 stays within the report's rule for Fig. 10's "about +-6 deg"
    # (<= 6.6 deg). At 7 Hz the prototype rolls to ~60 deg while it sinks (docs/roll.md).
    cfg = fast_config(
        experiment="roll",
        run={"frequency": 8.0, "height": 0.06, "roll": 2.0},
        roll={"max_time": 2.0, "transient": 1.0},
        sweep={"inertia": [3.99e-5, 1.2e-3]},
    )
    flat, _ = runner.run(cfg, grid.axes(cfg), quiet=True)
    assert list(flat["outcome"]) == [capsize.CAPSIZED, capsize.STABLE]
    assert math.degrees(flat["roll_amplitude"][1]) <= 6.6 and np.isnan(flat["roll_amplitude"][0])
    np.testing.assert_allclose(flat["roll_inertia_assembled"], [3.99e-5, 1.2e-3], rtol=1e-8)


def test_a_roll_sweep_compiles_its_three_kinds_of_program_ahead():
    # search.compile_jobs: the sweep's batch programs, the fixed-base run behind f_max (at the
    # sweep's frequencies, as pendulum_dataset runs it) and one program per trajectory.
    from wr_jax.studies import roll_boundary, search

    cfg = fast_config(
        experiment="roll",
        roll={"trajectories": [{"inertia": 1e-3}, {"inertia": 4e-5}]},
        sweep={"frequency": [7.0, 9.0], "inertia": [1e-3]},
    )
    assert (
        len(search.compile_jobs(cfg)) == 4
        and len(search.compile_jobs(cfg, trajectories=False)) == 2
    )
    fixed = roll_boundary.fixed_base_config(
        cfg, search._pendulum_frequencies(cfg, grid.design(cfg))
    )
    assert fixed.experiment == "fixed" and fixed.sweep == {"frequency": [7.0, 9.0]}
    assert (
        len(search.compile_jobs(fast_config(sweep={"frequency": [7.0]}))) == 1
    )  # a lift map: its own


def test_roll_map_takes_a_sweep_with_another_axis(tmp_path):
    # A roll sweep over the start height too: the figure shows the first height (it raised before).
    import xarray as xr

    from wr_jax.output import plots

    dims = ("frequency", "inertia", "gait", "height")
    shape = (2, 3, 1, 2)
    coords = {
        "frequency": [11.0, 12.0],
        "inertia": [1e-4, 2e-4, 4e-4],
        "gait": ["pace"],
        "height": [0.06, 0.08],
    }
    amp = np.full(shape, 0.1)
    cap = np.zeros(shape, bool)
    cap[1, 0, 0, 0] = True
    ds = xr.Dataset({"roll_amplitude": (dims, amp), "capsized": (dims, cap)}, coords=coords)
    plots.roll_map(ds, tmp_path / "roll_map.png")
    assert (tmp_path / "roll_map.png").stat().st_size > 0
