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
from wr_jax.engine import chunking, rates, runner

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
    width = jax.local_device_count() * chunking.DEFAULT_BLOCK["cpu"]  # lift.yaml's calls
    store.write_text(
        json.dumps(
            {
                key: {
                    str(width): {"env_steps_per_s": 50_000.0, "date": "2026-12-16"},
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
    steps_s = warm["lane_steps"] / 50_000.0  # every call's padding included
    cold = (
        30.0 * warm["compiled_groups"] + steps_s
    )  # an empty cache: the cold compile measured here
    assert warm["call_width"] == width
    assert (
        f"estimate {cold:.0f} s (measured here at call width {width} on 2026-12-16" in proc.stdout
    )
    assert "1 program(s) not in the compile cache: a cold compile each (30.0 s" in proc.stdout
    assert with_cache["estimate_s"] in (
        pytest.approx(cold),
        pytest.approx(10.0 * warm["compiled_groups"] + steps_s),
    )
    assert warm["estimate_s"] == pytest.approx(10.0 * warm["compiled_groups"] + steps_s)
    assert "not in the compile cache" not in warm["estimate_source"]


def test_a_sampled_dry_run_plans_from_a_sample_of_its_count(monkeypatch, capsys):
    """2^24 Sobol points are planned from 65 536 drawn ones (drawing all took 30.8 s, 2.87 GB)."""
    from wr_jax import cli
    from wr_jax.cli import sweep

    drawn = []
    real = grid.design

    def counting(cfg):
        drawn.append(cfg.sampling.samples)
        return real(cfg)

    monkeypatch.setattr(grid, "design", counting)
    sets = ["sampling.method=sobol", "sampling.samples=16777216"]
    argv = [str(LIFT), *(a for s in sets for a in ("--set", s)), "--dry-run", "--yes"]
    assert cli.main(argv, prog="wr_jax.sweep", command="sweep") == 0
    out = capsys.readouterr().out
    assert drawn == [sweep.DRY_RUN_SAMPLES], drawn
    assert out.startswith("lift: 16,777,216 sobol samples") and "counts from 65,536 sampled" in out


def test_the_estimate_after_small_runs_is_within_twice_the_run(tmp_path, monkeypatch):
    """Rates are kept per call width in lane-steps (padding included): a 2-point run measures the
    program, so the 64-point run's estimate is near what it takes (before, a rate measured at
    chunk 4 estimated 460 s for a 70 s run)."""
    monkeypatch.setenv(rates.ENV, str(tmp_path / "rates.json"))
    monkeypatch.setattr(rates, "MIN_RUN_S", 0.0)
    sim = {"warmup_cycles": 0.5, "average_cycles": 1}
    small = config.from_dict({"sim": sim, "sweep": {"frequency": [8.0, 9.0]}})
    big = config.from_dict(
        {"sim": sim, "sweep": {"frequency": {"start": 6, "stop": 12, "num": 64}}}
    )
    for _ in range(2):  # the first compiles; the second measures a warm rate
        runner.run(small, grid.design(small), quiet=True)
    plan = runner.plan(big, grid.design(big))
    runner.compile_programs(big, grid.design(big))
    _, info = runner.run(big, grid.design(big), quiet=True)
    simulate_s = plan["lane_steps"] / rates.lookup("cpu", plan_device(), plan["call_width"])[0]
    assert info.run_s / 2 <= simulate_s <= 2 * info.run_s, (simulate_s, info.run_s)


def plan_device() -> str:
    import jax

    return jax.local_devices()[0].device_kind
