"""--dry-run's estimate comes from rates measured on this machine, and says where they came from."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from wr_jax import config, engine, grid, rates

LIFT = Path(__file__).parents[1] / "configs" / "lift.yaml"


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
    assert rates.lookup("gpu", "H100", 256)[0] == rates.DEFAULT["env_steps_per_s"]  # another machine


def test_dry_run_estimate_uses_the_recorded_rate(tmp_path):
    store = tmp_path / "rates.json"
    cfg = config.load(LIFT)
    import jax

    key = rates.machine(jax.default_backend(), jax.local_devices()[0].device_kind)
    store.write_text(json.dumps({key: {"256": {"env_steps_per_s": 50_000.0, "date": "2026-12-16"},
                                       "compile_s": 10.0}}))
    env = {**os.environ, rates.ENV: str(store)}
    proc = subprocess.run([sys.executable, "-m", "wr_jax.sweep", str(LIFT), "--dry-run"], capture_output=True,
                          text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stderr
    os.environ[rates.ENV], old = str(store), os.environ[rates.ENV]
    try:
        p = engine.plan(cfg, grid.design(cfg))
    finally:
        os.environ[rates.ENV] = old
    assert p["estimate_s"] == pytest.approx(10.0 * p["compiled_groups"] + p["env_steps_max"] / 50_000.0)
    assert f"estimate {p['estimate_s']:.0f} s (measured here at chunk 256 on 2026-12-16" in proc.stdout
