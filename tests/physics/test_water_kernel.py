"""The Pallas water kernel (wr_jax.physics.water_kernel) against water.foot_wrench, in Pallas'
interpret mode."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from wr_jax.physics import water
from wr_jax.physics.water_kernel import BLOCK, PARAMS, foot_wrench_pallas

# The kernel is the same strip integral in float32, summed in the same order; the bound is
# 1e-5 of the largest force or torque of the batch (measured here: 1.2e-7 and 2.0e-7).
REL_TOL = 1e-5


def _random_pads(n, seed):
    """Pads at random depths, attitudes and velocities: dry, partly and fully wet, both stroke
    signs."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(n, 3, 3)))
    rot = q * np.sign(np.linalg.det(q))[:, None, None]
    rot[: n // 8] = np.eye(3)  # level pads: the horizontal branch
    pos = np.column_stack([rng.normal(scale=0.02, size=(n, 2)), rng.uniform(-0.03, 0.03, n)])
    return (
        pos.astype(np.float32),
        rot.astype(np.float32),
        rng.normal(scale=1.5, size=(n, 3)).astype(np.float32),
        rng.normal(scale=30.0, size=(n, 3)).astype(np.float32),
    )


def _params(n, seed):
    rng = np.random.default_rng(seed + 1)
    return {
        "radius": rng.uniform(0.01, 0.03, n),
        "drag_coefficient": 0.703,
        "density": 1000.0,
        "gravity": 9.81,
        "pullout_radius_ratio": rng.choice([1.0, 0.25], n),
        "hydrostatic_stroke": rng.choice([0.0, 1.0], n),
        "compliant_band": rng.choice([0.0, 1.0], n),
        "hydrostatic_on": rng.choice([0.0, 1.0], n),
    }


@pytest.mark.parametrize("n, n_strips", [(3 * BLOCK - 5, 16), (40, 4)])
def test_kernel_equals_foot_wrench(n, n_strips):
    pads, params = _random_pads(n, n), _params(n, n)
    want = water.foot_wrench(*pads, n_strips=n_strips, **params)
    got = foot_wrench_pallas(*pads, n_strips=n_strips, interpret=True, **params)
    for g, w in zip(got, want, strict=True):
        assert g.shape == w.shape == (n, 3)
        np.testing.assert_allclose(g, w, rtol=0, atol=REL_TOL * float(jnp.abs(w).max()))
    assert float(jnp.abs(want[0]).max()) > 1.0  # the batch has wet, loaded pads


def test_kernel_under_vmap_is_the_batch():
    # Inside the engine's vmapped step each world holds 4 pads; vmap folds the worlds into the grid.
    pads, params = _random_pads(4 * 6, 7), _params(4 * 6, 7)
    split = [jnp.asarray(a).reshape(6, 4, *a.shape[1:]) for a in pads]
    per_world = {
        k: jnp.broadcast_to(jnp.asarray(v, jnp.float32), (24,)).reshape(6, 4)
        for k, v in params.items()
    }
    got = jax.vmap(lambda p, r, v, w, kw: foot_wrench_pallas(p, r, v, w, interpret=True, **kw))(
        *split, per_world
    )
    want = foot_wrench_pallas(*pads, interpret=True, **params)
    np.testing.assert_allclose(got[0].reshape(24, 3), want[0], rtol=1e-6, atol=1e-6)


def test_kernel_names_its_parameters():
    with pytest.raises(TypeError, match="parameters"):
        foot_wrench_pallas(*_random_pads(2, 0), interpret=True, radius=0.02)
    assert len(PARAMS) == 8


def test_vmap_folds_the_worlds_into_one_kernel(monkeypatch):
    # One kernel over 6 worlds x 4 pads = 24 lanes, not one program per world of 4 (the custom vmap
    # rule).
    from wr_jax.physics import water_kernel

    seen, lanes = [], water_kernel._lanes
    monkeypatch.setattr(water_kernel, "_lanes", lambda x, *a: seen.append(x.shape) or lanes(x, *a))
    pads, params = _random_pads(4 * 6, 7), _params(4 * 6, 7)
    split = [jnp.asarray(a).reshape(6, 4, *a.shape[1:]) for a in pads]
    per_world = {
        k: jnp.broadcast_to(jnp.asarray(v, jnp.float32), (24,)).reshape(6, 4)
        for k, v in params.items()
    }
    jax.vmap(lambda p, r, v, w, kw: foot_wrench_pallas(p, r, v, w, interpret=True, **kw))(
        *split, per_world
    )
    assert (26, 24) in seen


def test_the_engine_with_the_kernel_is_the_engine_with_xla():
    # sim.water_kernel: pallas through the whole batch program (worlds folded into lanes, the
    # cavity's switch per pad): the map equals XLA's to float32 rounding (configs/lift.yaml's 270
    # runs: 2.2e-7 of the largest lift, python -m benchmarks.maps, docs/gpu.md).
    from conftest import fast_config

    from wr_jax.studies.search import grid_search

    sweep = {"frequency": [8.0, 12.0], "height": [0.04, 0.06], "footpad": ["rigid", "compliant"]}
    xla = grid_search(fast_config(sweep=sweep), quiet=True, explorer=False)
    kernel = grid_search(
        fast_config(sweep=sweep, sim={"water_kernel": "pallas"}), quiet=True, explorer=False
    )
    for name in ("lift", "thrust", "lift_max", "motor_power"):
        a, b = xla[name].values, kernel[name].values
        assert np.abs(b - a).max() <= REL_TOL * np.abs(a).max(), name
