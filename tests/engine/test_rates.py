"""--dry-run's estimate comes from rates measured on this machine, and says where they came from."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from wr_jax import config
from wr_jax.config import grid
from wr_jax.engine import rates, runner

LIFT = Path(__file__).parents[2] / "configs" / "lift.yaml"


def test_record_and_lookup_by_chunk_size(tmp_path, monkeypatch):
    monkeypatch.setenv(rates.ENV, str(tmp_path / "r.json"))
    rate, compile_s, source = rates.lookup("cpu", "cpu", 256)
    assert (rate, compile_s) == (rates.DEFAULT["env_steps_per_s"], rates.DEFAULT["compile_s"])
    assert "no run measured" in source
    rates.record("cpu", "cpu", 135, 40_000.0, 12.0, run_s=5.0)  # bucket 128
    rates.record("cpu", "cpu", 16, 20_000.0, None, run_s=5.0)  # bucket 16; the compile kept
    rates.record("cpu", "cpu", 512, 1.0, 1.0, run_s=0.1)  # too short to count
    assert rates.lookup("cpu", "cpu", 256)[:2] == (40_000.0, 12.0)
    assert rates.lookup("cpu", "cpu", 64)[:2] == (20_000.0, 12.0)
    assert rates.lookup("cpu", "cpu", 8)[:2] == (20_000.0, 12.0)  # below every record: the smallest
    assert (
        rates.lookup("gpu", "H100", 256)[0] == rates.DEFAULT["env_steps_per_s"]
    )  # another machine


def test_dry_run_estimate_uses_the_recorded_rate_and_charges_a_cold_compile(tmp_path):
    store = tmp_path / "rates.json"
    cfg = config.load(LIFT)
    import jax

    key = rates.machine(jax.default_backend(), jax.local_devices()[0].device_kind)
    store.write_text(
        json.dumps(
            {
                key: {
                    "256": {"env_steps_per_s": 50_000.0, "date": "2026-12-16"},
                    "compile_s": 10.0,
                    "cold_compile_s": 30.0,
                }
            }
        )
    )
    env = {**os.environ, rates.ENV: str(store), "WR_JAX_CACHE_DIR": str(tmp_path / "empty_cache")}
    proc = subprocess.run(
        [sys.executable, "-m", "wr_jax.sweep", str(LIFT), "--dry-run"],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr
    os.environ[rates.ENV], old = str(store), os.environ[rates.ENV]
    try:
        design = grid.design(cfg)
        with_cache = runner.plan(cfg, design)
        runner.compile_programs(cfg, design)  # now in this session's compile cache
        warm = runner.plan(cfg, design)
    finally:
        os.environ[rates.ENV] = old
    steps_s = warm["env_steps_max"] / 50_000.0
    cold = (
        30.0 * warm["compiled_groups"] + steps_s
    )  # an empty cache: the cold compile measured here
    assert f"estimate {cold:.0f} s (measured here at chunk 256 on 2026-12-16" in proc.stdout
    assert "1 program(s) not in the compile cache: a cold compile each (30.0 s" in proc.stdout
    assert with_cache["estimate_s"] in (
        pytest.approx(cold),
        pytest.approx(10.0 * warm["compiled_groups"] + steps_s),
    )
    assert warm["estimate_s"] == pytest.approx(10.0 * warm["compiled_groups"] + steps_s)
    assert "not in the compile cache" not in warm["estimate_source"]
