"""One JAX device per CPU core (``WR_JAX_CPU_DEVICES``), and XLA's compile-time setting
(``sim.optimize_for``)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import jax
import numpy as np
import pytest
from conftest import fast_config

from wr_jax import config
from wr_jax.config import grid
from wr_jax.engine import devices, programs, runner
from wr_jax.engine.groups import AUTO_COMPILE_STEPS, make_groups, optimization


def test_the_setting_is_read(monkeypatch):
    cores = len(os.sched_getaffinity(0))
    assert devices.wanted("auto") == devices.wanted("") == max(2, cores)
    assert devices.wanted("3") == 3 and devices.wanted(" 1 ") == 1
    for bad in ("0", "-2", "two", "1.5"):
        assert devices.wanted(bad) is None, bad
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_enable_fast_math=false")
    monkeypatch.setenv(devices.ENV, "3")
    devices.apply()
    assert (
        os.environ["XLA_FLAGS"]
        == "--xla_cpu_enable_fast_math=false --xla_force_host_platform_device_count=3"
    )
    devices.apply()  # a count already there wins (and is not added twice)
    monkeypatch.setenv(devices.ENV, "5")
    devices.apply()
    assert os.environ["XLA_FLAGS"].count("device_count") == 1 and os.environ["XLA_FLAGS"].endswith(
        "=3"
    )
    monkeypatch.setenv(devices.ENV, "two")
    with pytest.raises(
        config.ConfigError, match="WR_JAX_CPU_DEVICES='two': expected auto or a whole number >= 1"
    ):
        devices.check()


def _child(code: str, **env) -> subprocess.CompletedProcess:
    clean = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", devices.ENV)}
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={**clean, **env},
        timeout=600,
    )


def test_importing_wr_jax_gives_one_device_per_core():
    code = "import wr_jax, jax; print(jax.local_device_count())"
    assert _child(code).stdout.split()[-1] == str(len(os.sched_getaffinity(0)))
    assert _child(code, WR_JAX_CPU_DEVICES="3").stdout.split()[-1] == "3"
    assert _child(code, WR_JAX_CPU_DEVICES="1").stdout.split()[-1] == "1"
    # The user's own XLA_FLAGS count wins; so do devices JAX started with before wr_jax was
    # imported.
    flags = "--xla_force_host_platform_device_count=1"
    assert _child(code, WR_JAX_CPU_DEVICES="3", XLA_FLAGS=flags).stdout.split()[-1] == "1"
    late = "import jax; jax.numpy.zeros(1); import wr_jax; print(jax.local_device_count())"
    assert _child(late, WR_JAX_CPU_DEVICES="3").stdout.split()[-1] == "1"


def test_a_bad_device_setting_is_a_config_error(tmp_path):
    (tmp_path / "c.yaml").write_text("sweep: {frequency: [9.0]}\n")
    cmd = [
        sys.executable,
        "-m",
        "wr_jax.sweep",
        str(tmp_path / "c.yaml"),
        "--out",
        str(tmp_path / "o"),
    ]
    proc = subprocess.run(
        cmd, capture_output=True, text=True, env={**os.environ, devices.ENV: "lots"}, timeout=600
    )
    assert proc.returncode == 2, proc.stderr
    assert "WR_JAX_CPU_DEVICES='lots'" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "o").exists()


ONE_DEVICE = """
import json, numpy as np
from wr_jax import config
from wr_jax.config import grid
from wr_jax.engine import batch, programs, runner
cfg = config.from_dict({"sim": {"warmup_cycles": 0.5, "average_cycles": 1, "compile_cache": %r},
                        "sweep": {"frequency": [9.0, 11.0], "height": [0.05]}})
cold, _ = runner.run(cfg, grid.axes(cfg), quiet=True)
programs.clear()
batch._start = None  # the warm run must read the exported program back, not trace it
warm, info = runner.run(cfg, grid.axes(cfg), quiet=True)
print("RESULT" + json.dumps({"devices": info.devices, "lift": cold["lift"].tolist(),
                             "same": bool(np.array_equal(cold["lift"], warm["lift"]))}))
"""


def test_programs_of_one_and_of_several_devices_are_exported_and_read_back(tmp_path):
    # The pytest process itself runs on one device per core: its cache tests cover the sharded
    # export; here one device, in a child process.
    proc = _child(ONE_DEVICE % str(tmp_path / "cache"), WR_JAX_CPU_DEVICES="1")
    assert proc.returncode == 0, proc.stderr[-3000:]
    one = json.loads(
        next(line[6:] for line in proc.stdout.splitlines() if line.startswith("RESULT"))
    )
    assert one["devices"] == 1 and one["same"]
    assert len(list((tmp_path / "cache" / "programs").glob("*.jaxexport"))) == 1
    cfg = fast_config(sweep={"frequency": [9.0, 11.0], "height": [0.05]})
    here, info = runner.run(cfg, grid.axes(cfg), quiet=True)
    assert info.devices == jax.local_device_count()
    # Each device runs its share of the batch, vectorised as a batch of that size: float32 rounding.
    np.testing.assert_allclose(here["lift"], one["lift"], rtol=1e-5)


def test_auto_compiles_small_groups_for_compile_time():
    assert jax.default_backend() == "cpu"
    one = fast_config(sweep={"frequency": [9.0]})
    assert [g.optimize for g in make_groups(one, grid.design(one), np.float32)] == ["compile"]
    lift = config.load("configs/lift.yaml")
    assert [g.optimize for g in make_groups(lift, grid.design(lift), np.float32)] == ["run"]
    assert (
        optimization(one, AUTO_COMPILE_STEPS) == "compile"
        and optimization(one, AUTO_COMPILE_STEPS + 1) == "run"
    )
    # An explicit chunk length keeps a point's result independent of its study: always "run".
    fixed = config.with_overrides(one, {"sim.chunk_size": 8})
    assert optimization(fixed, 10) == "run"
    for setting in ("run", "compile"):
        assert (
            optimization(config.with_overrides(lift, {"sim.optimize_for": setting}), 10**9)
            == setting
        )
    with pytest.raises(config.ConfigError, match="optimize_for"):
        config.with_overrides(one, {"sim.optimize_for": "fast"})


def test_compile_time_programs_are_compiled_at_level_0_and_agree(monkeypatch):
    seen = []
    real = programs.compile_lowered

    def spy(lowered, optimize="run"):
        compiled = real(lowered, optimize)
        seen.append((optimize, compiled.as_text()))
        return compiled

    monkeypatch.setattr(programs, "compile_lowered", spy)
    out = {}
    for setting in ("run", "compile"):
        cfg = fast_config(
            sim={"optimize_for": setting}, sweep={"frequency": [7.0, 12.0], "height": [0.04, 0.06]}
        )
        programs.clear()
        out[setting], _ = runner.run(cfg, grid.axes(cfg), quiet=True)
    assert [s for s, _ in seen] == ["run", "compile"]
    # The same module, compiled with other options (XLA's backend optimisation level 0): results
    # equal to float32 rounding (the quick report's studies: 1.4e-6 to 2.7e-5 relative).
    for k in ("lift", "thrust", "lift_max"):
        np.testing.assert_allclose(out["compile"][k], out["run"][k], rtol=1e-4, err_msg=k)
    with pytest.raises(ValueError, match="optimize='fast'"):
        real(None, "fast")


def test_a_jaxlib_without_the_ynn_option_compiles_without_it(monkeypatch):
    # programs.YNN_DOTS_ONLY is an experimental XLA option (issue 46): where a jaxlib does not know
    # its value, the program compiles without it instead of failing; another error still raises.
    import jax.numpy as jnp

    (key,) = programs.YNN_DOTS_ONLY
    lowered = jax.jit(lambda x: jnp.sum(x * x)).lower(jnp.ones(8))
    monkeypatch.setitem(programs.CPU_COMPILER_OPTIONS, key, "LIBRARY_FUSION_TYPE_UNKNOWN")
    assert float(programs.compile_lowered(lowered)(jnp.ones(8))) == 8.0
    monkeypatch.setitem(programs.CPU_COMPILER_OPTIONS, "xla_cpu_use_fusion_emitters", "maybe")
    with pytest.raises(jax.errors.JaxRuntimeError, match="xla_cpu_use_fusion_emitters"):
        programs.compile_lowered(lowered)
