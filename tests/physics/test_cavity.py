"""The air cavity's lifetime (``water.cavity``): the seal, a re-entry into an open cavity, both
readings in one run."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from conftest import fast_config

from wr_jax.config import grid
from wr_jax.engine import runner, traces
from wr_jax.physics import params
from wr_jax.physics.water import cavity_init, cavity_step, foot_wrench, seal_time

R, CD, RHO, G = 0.02, 0.703, 1000.0, 9.81
S = np.pi * R**2
T_SEAL = 2.285 * np.sqrt(R / G)


def _plunge(lifetime: bool, v=0.3, dt=1e-3, steps=200):
    """A horizontal pad driven straight down at ``v`` from the surface: its lift at each step."""
    cav = cavity_init(1, jnp.float64)
    down = np.diag([1.0, -1.0, -1.0])  # stroke face down
    out = []
    for k in range(steps):
        t = k * dt
        pos = np.array([[0.0, 0.0, -1e-9 - v * t]])
        cav, sealed, in_air = cavity_step(cav, jnp.asarray(pos), t, T_SEAL, R)
        on = 1.0 - float(lifetime) * float(sealed[0])
        f, _ = foot_wrench(
            pos[0],
            down,
            np.array([0.0, 0.0, -v]),
            np.zeros(3),
            radius=R,
            drag_coefficient=CD,
            density=RHO,
            gravity=G,
            hydrostatic_stroke=1.0,
            hydrostatic_on=on,
        )
        out.append(float(f[2]) * (1.0 - float(lifetime) * float(in_air[0])))
    return np.arange(steps) * dt, np.array(out)


def test_seal_time_is_glasheen_and_mcmahons():
    np.testing.assert_allclose(float(seal_time(R, G, 2.285)), 0.1032, atol=1e-4)


def test_the_lifetime_changes_the_stroke_only_after_the_seal(x64):
    # Hand integral of a pad plunging at v from the surface (Glasheen & McMahon's F = C_D S rho
    # (v^2/2 + g d), d = v t) while the cavity is open; C_D S rho v^2 / 2 once it has sealed (water
    # on both faces).
    v = 0.3
    t, open_ = _plunge(False, v)
    _, life = _plunge(True, v)
    hand_open = CD * RHO * S * (0.5 * v**2 + G * (1e-9 + v * t))  # the pad starts 1 nm under
    hand_life = np.where(t < T_SEAL, hand_open, 0.5 * CD * RHO * S * v**2)
    np.testing.assert_allclose(open_, hand_open, rtol=1e-9)
    np.testing.assert_allclose(life, hand_life, rtol=1e-9)
    before = t < T_SEAL
    assert np.array_equal(open_[before], life[before]) and np.all(open_[~before] > life[~before])
    # The stroke's impulse: open C_D S rho (v^2 T + g v T^2) / 2, lifetime C_D S rho (v^2 T + g v
    # t_s^2) / 2.
    dt, big_t = t[1], t[-1] + t[1]
    np.testing.assert_allclose(
        life.sum() * dt, 0.5 * CD * RHO * S * (v**2 * big_t + G * v * T_SEAL**2), rtol=2e-2
    )


def test_a_pad_back_in_its_open_cavity_meets_air():
    # In at 0, out at 0.03 s, back in at 0.06 s (before the 0.103 s seal, at the same place): inside
    # its own cavity, until the cavity seals; back in at 0.06 s 5 cm away: a fresh cavity.
    cav = cavity_init(2, jnp.float32)
    pos = lambda z, x=0.0: jnp.array([[0.0, 0.0, z], [x, 0.0, z]])  # noqa: E731
    cav, _, air = cavity_step(cav, pos(-0.01), 0.0, T_SEAL, R)
    assert not air.any()
    cav, _, air = cavity_step(cav, pos(0.01), 0.03, T_SEAL, R)
    cav = cav._replace(
        where=cav.where.at[1].set(jnp.array([-0.05, 0.0]))
    )  # pad 1's cavity lies 5 cm back
    cav, sealed, air = cavity_step(cav, pos(-0.01), 0.06, T_SEAL, R)
    assert list(np.asarray(air)) == [True, False] and not sealed.any()
    cav, sealed, air = cavity_step(cav, pos(-0.01), 0.11, T_SEAL, R)
    assert list(np.asarray(sealed)) == [True, False] and not air.any()


def test_both_readings_run_in_one_program_and_differ_only_after_the_seal():
    # Fixed base at 3 Hz: a pad stays in the water longer than the seal time.  The reading is traced
    # (one program for both); their lift traces agree until the first pad's cavity seals.
    frequency = 3.0
    cfg = fast_config(
        run={"frequency": frequency, "height": 0.04},
        sim={"warmup_cycles": 0.0, "average_cycles": 1},
        sweep={"water.cavity": ["open", "lifetime"]},
    )
    assert params.is_traced_per_point(cfg, "water.cavity", ["open", "lifetime"])
    flat, _ = runner.run(cfg, grid.axes(cfg), quiet=True)
    assert (
        flat["lift"][1] < flat["lift"][0]
    )  # the lifetime loses the hydrostatic lift of the long stance
    runs, _ = traces.runs_of(cfg, [{"water.cavity": "open"}, {"water.cavity": "lifetime"}])
    n = int(round(1 / frequency / cfg.sim.timestep))
    a, b = (traces.record(c, n).out for c in runs)
    dt = cfg.sim.timestep
    t = np.arange(n) * dt
    wet = a.pad_pos[..., 2] < 0  # (n, 4)
    first_in = np.array([t[np.argmax(wet[:, k])] for k in range(4) if wet[:, k].any()])
    seal = first_in.min() + T_SEAL
    diff = np.abs(a.pad_force[..., 2].sum(-1) - b.pad_force[..., 2].sum(-1))
    assert np.all(diff[t < seal - dt] == 0.0) and diff[t > seal + dt].max() > 1e-3
