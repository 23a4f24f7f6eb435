"""The benchmark suite's code paths on a tiny size, so they cannot rot (timings are not
asserted)."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks import baseline, suite
from wr_jax import config


def test_baseline_loop_runs_and_lifts():
    r = baseline.run(config.from_dict({}), 10.0, 0.05, "rigid", 200)
    assert r["env_steps_per_s"] > 0 and 0.3 < r["lift"] < 3.0
    assert baseline.mj_step_rate(config.from_dict({}), 50) > 0


def test_measure_engines_and_native_tiny():
    exact = suite.measure(2, 200, repeats=1)
    soft = suite.measure(2, 200, backend="mjx-soft", repeats=1)
    nat = suite.measure(2, 200, backend="native", repeats=1)
    assert all(r["valid"] and r["env_steps_per_s"] > 0 for r in (exact, soft, nat))
    assert exact["backend"] == "exact"
    assert suite.accuracy(nat, soft) < 2e-3  # the same soft loops, C MuJoCo against MJX
    assert np.isfinite(exact["compile_s"])


def test_scale_benchmark_measures_a_child_sweep(tmp_path):
    from benchmarks import scale

    cfg = tmp_path / "one.yaml"
    cfg.write_text("sim: {warmup_cycles: 0.5, average_cycles: 1}\nsweep: {frequency: [9.0]}\n")
    r = scale.sweep(str(cfg), tmp_path / "out")
    assert r["wall_s"] > 0 and 100 < r["peak_rss_mb"] < 4096  # the child's own resident set
    assert "1 runs: 1 ok" in r["stdout"][0] and (tmp_path / "out" / "results.nc").exists()


# ~70 s of fresh processes; the cache itself is tests/engine/test_compile_cache.py's (fast)
@pytest.mark.slow
def test_compile_benchmark_reads_the_cache_back(tmp_path):
    from benchmarks import compile as compile_bench

    cfg = tmp_path / "one.yaml"
    cfg.write_text(compile_bench.ONE_POINT)
    r = compile_bench.cold_and_warm(str(cfg), tmp_path)
    # The warm process found the cold one's programs (exported and compiled) and made nothing new.
    assert (
        r["cold"]["cache_entries"] > 0 and r["warm"]["cache_entries"] == r["cold"]["cache_entries"]
    )
    assert r["cold"]["program_files"] == r["warm"]["program_files"] == 1
    assert r["bit_identical"]


@pytest.mark.slow  # two fresh processes, each compiling the batch program (~40 s)
def test_ab_benchmark_runs_both_trees(tmp_path):
    from benchmarks import ab

    res = ab.run(ab.ROOT, [2], 200, log=lambda m: None)  # this tree as its own baseline
    (row,) = res["rows"]
    assert row["baseline"]["flops_per_env_step"] == row["this tree"]["flops_per_env_step"] > 0
    assert row["ratio"] > 0 and "| 2 |" in ab.table(res, "itself")


def test_exact_benchmark_lift_difference():
    from benchmarks import exact as exact_bench

    d = exact_bench.lift_difference([1.0, 2.0, 0.01], [1.0, 2.2, 0.0])  # the 0 lies below the floor
    assert (
        d["points"] == 2
        and d["max_rel"] == pytest.approx(0.2 / 2.2)
        and d["median_rel"] == pytest.approx(0.1 / 2.2)
    )
    assert d["max_over_largest"] == pytest.approx(0.2 / 2.2)


# both engines over the quick maps, float64 and float32, and the step breakdown (~4 min)
@pytest.mark.slow
def test_exact_benchmark_quick_parts(tmp_path):
    import json

    from benchmarks import exact as exact_bench

    assert (
        exact_bench.main(
            ["--quick", "--parts", "default,roll,pitch", "--out", str(tmp_path / "m.json")]
        )
        == 0
    )
    res = json.loads((tmp_path / "m.json").read_text())
    assert res["roll"]["points"] == 4 and res["pitch"]["points"] == 2
    assert res["pitch"]["same_outcome"] == 2
    # The accuracy goal on the quick map: the exact engine within 0.5% of the reference.
    assert res["default"]["exact"]["max_abs_rel"] < 5e-3
    b = exact_bench.breakdown(4)
    assert b["batch"] == 4
    assert all(
        b[k] > 0
        for k in (
            "soft_step_ms",
            "exact_step_ms",
            "exact_dynamics_ms",
            "mjx_smooth_ms",
            "water_and_control_ms",
        )
    )


def test_render_benchmark_times_a_tiny_film():
    from benchmarks import render

    r = render.measure(cases=[((64, 48), ("side",))], duration=0.03)
    (case,) = r["cases"]
    assert (
        r["frames"] == 9
        and case["render_s_per_film_s"] > 0
        and case["mp4_mb"] > 0
        and case["gif_mb"] > 0
    )


def test_roofline_counts_one_step_of_the_batch_and_lists_kernels(tmp_path):
    from benchmarks import roofline

    short = roofline.measure(2, 200, trace_dir=tmp_path / "trace", log=lambda m: None)
    long = roofline.measure(2, 400, log=lambda m: None)
    # XLA's cost analysis counts the while body once: per env-step figures independent of the
    # horizon.
    assert short["flops_per_env_step"] > 0 and short["bytes_per_env_step"] > 0
    assert long["flops_per_env_step"] == short["flops_per_env_step"]
    assert long["bytes_per_env_step"] == short["bytes_per_env_step"]
    shares = [k["share"] for k in short["top_kernels"]]
    assert shares and all(0 < s <= 1 for s in shares) and shares == sorted(shares, reverse=True)
    assert (
        roofline.peak_for("NVIDIA H100 80GB HBM3")["bytes_per_s"] == 3.35e12
        and roofline.peak_for("cpu") is None
    )


def test_reduced_benchmark_times_both_paths(tmp_path):
    import json

    from benchmarks import reduced as reduced_bench

    assert reduced_bench.main(["--points", "400", "--out", str(tmp_path / "r.json")]) == 0
    res = json.loads((tmp_path / "r.json").read_text())
    assert res["points"] == res["frequencies"] * res["heights"] * 2 and res["points"] >= 300
    assert res["shared"]["run_s"] > 0 and res["per_point"]["run_s"] > 0
    assert max(res["difference"].values()) <= 1e-6


def test_guards_benchmark_measures_a_refusal_in_a_child(tmp_path):
    from benchmarks import guards

    r = guards.run(guards.BILLION, guards.ROOT, tmp_path / "out")
    assert r["exit"] == 2 and "2,000,000,000 points" in r["said"] and "pass --yes" in r["said"]
    assert r["wall_s"] > 0 and r["peak_rss_mb"] > 0 and not (tmp_path / "out").exists()


def test_datasets_check_judges_by_the_stated_tolerances(tmp_path, capsys):
    # benchmarks.datasets check: a cycle mean within 1e-5 of its largest passes and one beyond
    # fails, unless within A's own float32 error (A against its float64 run); a free body is judged
    # by its outcomes (float32 and both trees' float64 runs), its statistics only reported; a
    # changed outcome fails whatever its size.
    import xarray as xr

    from benchmarks import datasets

    def write(root, name, **vars_):
        (root / name).mkdir(parents=True, exist_ok=True)
        xr.Dataset({k: ("point", np.asarray(v)) for k, v in vars_.items()}).to_netcdf(
            root / name / "results.nc"
        )

    a, b, a64, b64 = (tmp_path / n for n in ("a", "b", "a64", "b64"))
    lift = np.array([1.0, 2.0, 4.0], np.float32)
    write(a, "lift", lift=lift, outcome=np.array([0, 1, 0]))
    write(b, "lift", lift=lift + np.float32(3e-5), outcome=np.array([0, 1, 0]))  # 7.5e-6 of 4
    write(a, "roll", roll_max=np.array([0.1, 0.8], np.float32), outcome=np.array([0, 2]))
    write(b, "roll", roll_max=np.array([0.1, 0.85], np.float32), outcome=np.array([0, 2]))
    write(a64, "roll", roll_max=np.array([0.1, 0.83]), outcome=np.array([0, 2]))
    write(b64, "roll", roll_max=np.array([0.1, 0.9]), outcome=np.array([0, 2]))
    assert datasets.check(a, b, (a64, b64)) == 0
    out = capsys.readouterr().out
    assert "INFO" in out and "PASS" in out and "FAIL" not in out
    assert datasets.check(a, b) == 1  # the free bodies need their float64 runs
    capsys.readouterr()
    write(b, "lift", lift=lift + np.float32(1e-4), outcome=np.array([0, 1, 0]))  # 2.5e-5 of 4
    assert datasets.check(a, b, (a64, b64)) == 1
    assert "lift/results.nc:lift" in capsys.readouterr().out
    write(a64, "lift", lift=lift.astype(np.float64) + 2e-4, outcome=np.array([0, 1, 0]))
    assert datasets.check(a, b, (a64, b64)) == 0  # A's own float32 error is 2e-4
    assert "own float32 error" in capsys.readouterr().out
    write(b, "lift", lift=lift, outcome=np.array([0, 1, 1]))
    write(b64, "roll", roll_max=np.array([0.1, 0.9]), outcome=np.array([0, 1]))
    assert datasets.check(a, b, (a64, b64)) == 1
    out = capsys.readouterr().out
    assert "lift/results.nc:outcome" in out and "roll/results.nc:outcome (float64)" in out


def test_breakdown_benchmark_replaces_each_part(monkeypatch):
    # benchmarks.breakdown: each stand-in builds and runs (tiny batch); the shares are fractions.
    from benchmarks import breakdown

    monkeypatch.setattr(breakdown, "PARTS", ("none", "water", "dynamics+signals"))
    res = breakdown.run(2, 200, log=lambda m: None)
    rates = {r["part"]: r["env_steps_per_s"] for r in res["rows"]}
    assert set(rates) == {"none", "water", "dynamics+signals"} and min(rates.values()) > 0
    assert all(r["share"] < 1.0 for r in res["rows"] if r["part"] != "none")
