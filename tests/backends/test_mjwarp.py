"""The Warp backend (``backend: warp``, wr_jax.backends.mjwarp): MuJoCo Warp's step against the
soft-loop MJX engine.

Both run the same soft-loop MJCF with the same water and controller; MJWarp runs on this CPU
(warp-lang's CPU kernels), so these checks need no GPU.
"""

import numpy as np
import pytest

from wr_jax import config
from wr_jax.backends import mjwarp
from wr_jax.studies import search

pytest.importorskip(
    "warp", reason="the Warp backend's tests need warp-lang (pip install 'wr_jax[warp]')"
)

# Float32 tolerance of the Warp backend against MJX's soft-loop engine, relative to the largest
# value of the map: measured 4.5e-6 (lift) on this map and 4.1e-6 over configs/lift.yaml's 270
# runs; the two engines differ only in float32 rounding (the exact engine is 1.5% from both: the
# soft loops' own error, docs/exact.md).
REL_TOL = 2e-5


def _small_map(backend: str):
    cfg = config.with_overrides(
        config.load("configs/lift.yaml"),
        {"backend": backend, "sim.warmup_cycles": 0.5, "sim.average_cycles": 1},
    )
    cfg = cfg.model_copy(
        update={
            "sweep": {
                "frequency": [9.0, 12.0],
                "height": [0.04, 0.06],
                "footpad": ["rigid", "compliant"],
            }
        }
    )
    return search.grid_search(cfg, quiet=True, explorer=False)


@pytest.fixture(scope="module")
def maps():
    return {b: _small_map(b) for b in ("mjx-soft", "warp")}


@pytest.mark.parametrize(
    "name", ["lift", "thrust", "lift_max", "motor_power", "roll_moment_max", "pitch_moment"]
)
def test_warp_lift_map_matches_the_soft_engine(maps, name):
    soft, warp = maps["mjx-soft"][name].values, maps["warp"][name].values
    assert maps["warp"]["valid"].values.all()
    assert np.abs(warp - soft).max() <= REL_TOL * np.abs(soft).max()


def test_warp_runs_its_own_engine(maps):
    # Not the soft engine's numbers under another name: float32 rounding tells the two apart.
    assert "warp backend" in maps["warp"].attrs["source"]
    assert not np.array_equal(maps["warp"]["lift"].values, maps["mjx-soft"]["lift"].values)


def test_mass_matrix_is_c_mujocos():
    import jax
    import jax.numpy as jnp
    import mujoco

    from wr_jax.backends._mjx import mjx
    from wr_jax.physics.model import compile_model

    mj, lay = compile_model(
        config.with_overrides(config.load("configs/lift.yaml"), {"experiment": "roll"})
    )
    d = mujoco.MjData(mj)
    d.qpos[:] = np.random.default_rng(3).normal(scale=0.4, size=mj.nq)
    mujoco.mj_forward(mj, d)
    full = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, d, full)
    m = mjwarp.put_model(mj, lay)
    dw = jax.tree.map(jnp.asarray, mjwarp.template(lay)).replace(
        qpos=jnp.asarray(d.qpos, jnp.float32)
    )
    got = np.asarray(mjwarp.mass_matrix(m, jax.jit(mjx.forward)(m, dw)))
    np.testing.assert_allclose(got, full, rtol=1e-5, atol=1e-6 * np.abs(full).max())


def test_missing_warp_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys):
    from wr_jax.cli import main

    monkeypatch.setattr(mjwarp.importlib.util, "find_spec", lambda name, *a: None)
    out = tmp_path / "never"
    rc = main(["sweep", "configs/lift.yaml", "--set", "backend=warp", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert "backend: 'warp' needs warp-lang" in err[0] and "pip install 'wr_jax[warp]'" in err[0]
    assert not out.exists()


@pytest.mark.parametrize(
    "setting, message",
    [
        ({"sim.precision": "float64"}, "backend warp computes in float32"),
        ({"derivatives": ["run.height"]}, "differentiable backend"),
    ],
)
def test_warp_refuses_what_it_cannot_do(setting, message):
    with pytest.raises(config.ConfigError, match=message):
        config.with_overrides(config.load("configs/lift.yaml"), {"backend": "warp", **setting})
