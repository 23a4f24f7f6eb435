"""Boundary condition II: the steady-state detector, outcome classes, and agreement with the lift
map."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import fast_config

from wr_jax import config
from wr_jax.config import grid
from wr_jax.engine import runner, traces
from wr_jax.experiments import vertical as settle


def _cycle_means(t, h, f):
    cyc = np.floor(t * f).astype(int)
    return np.array([h[cyc == c].mean() for c in range(cyc.max())])  # whole cycles only


def _run_detector(t, h, f, tol, n_stable, sink=0.005, reach=0.2, wet=None):
    """The detector on a height series; 'sank' below ``sink`` (a stand-in for the hull's rule), the
    hull wet where ``wet`` (default: never)."""
    wet = np.zeros(len(t), bool) if wet is None else wet

    def body(acc, x):
        tk, hk, wk = x
        return settle.observe(acc, hk, tk, f, tol, n_stable, reach, hk < sink, wk > 0.5), None

    xs = jnp.stack([jnp.asarray(t), jnp.asarray(h), jnp.asarray(wet, float)], axis=1)
    acc, _ = jax.lax.scan(body, settle.init(jnp.float64), xs)
    return acc


def test_detector_on_decaying_oscillation(x64):
    f, dt, tol, n_stable = 8.0, 5e-4, 0.5e-3, 3
    t = np.arange(0, 4.0, dt)
    h_ss, a0, tau, amp = 0.07, 0.02, 0.25, 0.003
    h = h_ss + a0 * np.exp(-t / tau) + amp * np.sin(2 * np.pi * f * t)
    # Reference: first cycle j whose mean and the next n_stable means change by < tol each.
    m = _cycle_means(t, h, f)
    ok = np.abs(np.diff(m)) < tol  # ok[i]: change from cycle i to i + 1
    j = next(
        i
        for i in range(len(ok))
        if ok[i : i + n_stable].all() and len(ok[i : i + n_stable]) == n_stable
    )
    # Detector settles when the first sample of cycle j + n_stable + 1 arrives; stop there.
    t_stop = (j + n_stable + 1) / f
    keep = t <= t_stop + dt / 2
    acc = _run_detector(t[keep], h[keep], f, tol, n_stable)
    assert bool(acc.settled) and not bool(acc.sank)
    np.testing.assert_allclose(float(acc.settle_time), j / f, atol=1e-9)
    np.testing.assert_allclose(float(acc.last_mean), m[j + n_stable], rtol=1e-12)
    # Cycle-mean height is h_ss plus the decayed transient; in-cycle amplitude is amp.
    assert abs(float(acc.last_mean) - h_ss) < tol
    np.testing.assert_allclose(float(acc.last_amp), amp, rtol=0.05)
    np.testing.assert_allclose(float(acc.min_height), h[keep].min(), rtol=1e-12)


def test_a_cycle_with_the_hull_in_the_water_is_not_steady(x64):
    # The same series with the hull touching the water in one cycle of the would-be steady run:
    # the stable count restarts after it, so the run settles later, n_stable + 1 dry cycles on.
    f, dt, tol, n_stable = 8.0, 5e-4, 0.5e-3, 3
    t = np.arange(0, 4.0, dt)
    h = 0.07 + 0.02 * np.exp(-t / 0.25) + 0.003 * np.sin(2 * np.pi * f * t)
    dry = _run_detector(t, h, f, tol, n_stable)
    j = int(round(float(dry.settle_time) * f))
    wet = np.floor(t * f).astype(int) == j + 1  # one cycle inside the first steady run
    acc = _run_detector(t, h, f, tol, n_stable, wet=wet)
    assert bool(acc.settled)
    np.testing.assert_allclose(float(acc.settle_time), (j + 2) / f, atol=1e-9)


def test_detector_flags_sinking_and_flying(x64):
    t = np.arange(0, 1.0, 1e-3)
    sinking = 0.05 - 0.06 * t  # crosses the 5 mm sink level at t = 0.75 s
    acc = _run_detector(t, sinking, 8.0, 0.5e-3, 3)
    assert bool(acc.sank) and int(settle.classify(acc)) == settle.SANK
    flying = 0.3 - 0.1 * t  # above the 0.2 m reach throughout
    acc = _run_detector(t, flying, 8.0, 0.5e-3, 3)
    assert int(settle.classify(acc)) == settle.FLEW
    splash = (
        0.06 + 2.5 * t - 4.905 * t**2
    )  # thrown up past the reach, falls below the sink level at 0.53 s
    acc = _run_detector(t, splash, 8.0, 0.5e-3, 3)
    assert int(settle.classify(acc)) == settle.SPLASHED


def _vertical(**kw):
    return fast_config(experiment="vertical", sim={"chunk_size": 8}, **kw)


def test_outcome_classes_on_constructed_cases():
    # 11 Hz, rigid, from 70 mm: the prototype settles in ~1.5 s; a 0.25 kg body is far too
    # heavy and sinks; thrown up at 3 m/s it is still in the air at 0.3 s.
    cfg = _vertical(
        run={"frequency": 11.0, "height": 0.07},
        sweep={
            "robot.mass": [0.06163, 0.25],
            "velocity": [0.0, 3.0],
            "vertical.max_time": [0.3, 2.5],
        },
    )
    flat, _ = runner.run(cfg, grid.axes(cfg), quiet=True)
    o = flat["outcome"].reshape(2, 2, 2)  # mass, velocity, max_time
    assert o[0, 0, 0] == settle.UNSETTLED
    assert o[0, 0, 1] == settle.SETTLED
    assert o[0, 1, 0] == settle.FLEW
    assert o[1, 0, 0] == settle.SANK and o[1, 0, 1] == settle.SANK
    assert flat["valid"].all()
    settled = flat["steady_height"].reshape(2, 2, 2)[0, 0, 1]
    assert 0.07 < settled < 0.09 and np.isnan(flat["steady_height"].reshape(2, 2, 2)[1, 0, 1])


def test_low_frequency_sinks_where_high_recovers():
    # Our model has no static point of no return (docs/vertical.md): the body sinks only
    # with downward momentum.  Dropped at 1 m/s from 20 mm (rigid pads), 3 Hz sinks and 13 Hz
    # recovers.
    cfg = _vertical(
        run={"height": 0.02, "velocity": -1.0},
        vertical={"max_time": 2.5},
        sweep={"frequency": [3.0, 13.0]},
    )
    flat, _ = runner.run(cfg, grid.axes(cfg), quiet=True)
    assert list(flat["outcome"]) == [settle.SANK, settle.SETTLED]


@pytest.fixture(scope="module")
def settled_11hz():
    cfg = _vertical(
        run={"frequency": 11.0, "height": 0.08},
        vertical={"max_time": 2.5},
        sweep={"footpad": ["rigid", "compliant"]},
    )
    flat, _ = runner.run(cfg, grid.axes(cfg), quiet=True)
    return cfg, flat


def test_settled_height_matches_fixed_base_lift_map(settled_11hz):
    """The settled height sits where the fixed-base mean lift equals the weight (falling branch).

    Tolerance: the free body's height swings by +-a within each cycle (a = ``oscillation``,
    ~1 mm at 11 Hz) and the lift is not linear over that swing, so its cycle-mean height can sit
    off the fixed-base crossing by about a; we allow 2a plus 0.5 mm for interpolating the lift
    map on a 2 mm grid.
    """
    cfg, flat = settled_11hz
    assert np.all(flat["outcome"] == settle.SETTLED)
    heights = np.round(np.arange(0.070, 0.0861, 0.002), 4).tolist()
    fixed = fast_config(
        sweep={"frequency": [11.0], "height": heights, "footpad": ["rigid", "compliant"]}
    )
    lift = runner.run(fixed, grid.axes(fixed), quiet=True)[0]["lift"].reshape(len(heights), 2)
    weight = cfg.robot.mass * cfg.water.gravity
    for k in range(2):
        curve = lift[:, k]
        assert np.all(np.diff(curve) < 0), "the window must lie on the falling branch"
        crossing = np.interp(-weight, -curve, heights)
        tol = 2 * flat["oscillation"][k] + 0.5e-3
        assert abs(flat["steady_height"][k] - crossing) < tol, (
            k,
            flat["steady_height"][k],
            crossing,
            tol,
        )


def test_settled_cycle_mean_is_stable(settled_11hz):
    cfg, flat = settled_11hz
    run = config.with_overrides(cfg, {"vertical.max_time": 3.0})
    tr = traces.trajectories(run, [{"footpad": "rigid"}])
    t, h = tr["time"], tr["height"][0]
    m = _cycle_means(t, h, 11.0)
    after = m[int(np.ceil(flat["settle_time"][0] * 11.0)) :]
    # Every cycle after the detector's settle time stays within tolerance steps of the last,
    # and within 1 mm of the reported steady height, up to 3 s.
    assert len(after) > 10
    assert np.abs(np.diff(after)).max() < cfg.vertical.settle_tolerance
    assert np.abs(after - flat["steady_height"][0]).max() < 1e-3
