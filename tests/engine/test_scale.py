"""Sweeps at any size: sampled designs, memory-bounded chunks, resume after SIGKILL, many processes.

The subprocess tests run the real command line on one small sweep (192 points in 6 chunks of
32) and compare every result bit for bit with one uninterrupted single-process run.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import jax
import numpy as np
import pytest
import xarray as xr
import yaml
from conftest import fast_config
from mujoco import mjx

from wr_jax import config
from wr_jax.config import grid
from wr_jax.config.grid import unit_samples
from wr_jax.engine import chunking, runner, store
from wr_jax.engine.store import ChunkStore
from wr_jax.physics.model import compile_model
from wr_jax.studies import search

SWEEP = {
    "name": "scale",
    "sim": {"warmup_cycles": 0.5, "average_cycles": 1, "chunk_size": 32, "block": 16},
    "sweep": {
        "frequency": {"start": 6, "stop": 13, "num": 8},
        "height": {"start": 0.03, "stop": 0.08, "num": 12},
        "footpad": ["rigid", "compliant"],
    },
}
N_CHUNKS = 6


def _cli(*args):
    return [sys.executable, "-m", "wr_jax.sweep", *map(str, args)]


def _assert_same(a: xr.Dataset, b: xr.Dataset) -> None:
    """Every variable and coordinate equal bit for bit (timing attributes aside)."""
    assert set(a.variables) == set(b.variables)
    for k in a.variables:
        np.testing.assert_array_equal(a[k].values, b[k].values, err_msg=k)
    assert a.attrs["config"] == b.attrs["config"]


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "scale.yaml"
    path.write_text(yaml.safe_dump(SWEEP))
    return path


@pytest.fixture(scope="module")
def reference(sweep_file, tmp_path_factory):
    """One uninterrupted single-process run of the sweep."""
    out = tmp_path_factory.mktemp("reference")
    proc = subprocess.run(
        _cli(sweep_file, "--out", out), capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stderr
    assert not (out / "chunks").exists()  # chunks go once the dataset is written
    return xr.load_dataset(out / "results.nc", engine="h5netcdf")


# --- sampling --------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["random", "sobol", "lhs"])
def test_samples_are_seeded_and_fill_the_unit_cube(method):
    u = unit_samples(method, 64, 3, seed=7)
    assert u.shape == (64, 3) and (u >= 0).all() and (u < 1).all()
    np.testing.assert_array_equal(u, unit_samples(method, 64, 3, seed=7))
    assert not np.array_equal(u, unit_samples(method, 64, 3, seed=8))
    if method == "lhs":  # one point in each of the 64 strata of every axis
        assert all(len(set((u[:, j] * 64).astype(int))) == 64 for j in range(3))
    if method == "sobol":  # a scrambled Sobol set of 2^6 points is balanced in each half
        assert all((u[:, j] < 0.5).sum() == 32 for j in range(3))


def test_sampled_design_maps_ranges_and_lists():
    cfg = fast_config(
        sampling={"method": "lhs", "samples": 40, "seed": 3},
        sweep={
            "frequency": {"start": 6, "stop": 12},
            "footpad": ["rigid", "compliant"],
            "inertia": [1e-4, 1e-3],
        },
    )
    d = grid.design(cfg)
    assert d.sampled and d.index.shape == (40, 3)
    f = np.asarray(d.axes[0].values)[d.index[:, 0]]
    assert ((f >= 6) & (f <= 12)).all() and len(set(f)) == 40
    assert set(d.index[:, 1]) == {0, 1} and (d.index[:, 1] == 0).sum() == 20  # LHS: equal shares
    np.testing.assert_array_equal(d.index, grid.design(cfg).index)


def test_a_grid_config_turns_into_a_sample_by_override():
    cfg = config.load(
        Path(__file__).parents[2] / "configs" / "lift.yaml"
    )  # num is unused once sampled
    sampled = config.with_overrides(cfg, {"sampling.method": "random", "sampling.samples": 5})
    d = grid.design(sampled.model_copy(update={"sweep": cfg.sweep}))
    assert d.sampled and d.n_points == 5 and grid.design(cfg).n_points == 270
    with pytest.raises(config.ConfigError, match="samples is required for method 'lhs'"):
        config.with_overrides(cfg, {"sampling.method": "lhs"})


def test_sampled_sweep_gives_a_dataset_by_sample_equal_to_grid_runs(tmp_path):
    common = {"sim": {"chunk_size": 8}}
    cfg = fast_config(
        **common,
        sampling={"method": "sobol", "samples": 8, "seed": 1},
        sweep={
            "frequency": {"start": 6, "stop": 12},
            "height": {"start": 0.04, "stop": 0.07},
            "footpad": ["rigid", "compliant"],
        },
    )
    ds = search.grid_search(cfg, out=tmp_path)
    assert dict(ds["lift"].sizes) == {"sample": 8} and ds.attrs["sampling"] == "sobol"
    assert (tmp_path / "lift_samples.png").stat().st_size > 1000 and not (
        tmp_path / "lift_map.png"
    ).exists()
    assert ds["frequency"].dims == ("sample",) and ds["footpad"].dims == ("sample",)
    # Independent check: the same points as a plain list of runs, one grid axis each.
    for i in (0, 5):
        f, h, pad = float(ds["frequency"][i]), float(ds["height"][i]), str(ds["footpad"].values[i])
        one = fast_config(**common, run={"frequency": f, "height": h, "footpad": pad})
        flat, _ = runner.run(one, [], quiet=True)
        np.testing.assert_allclose(ds["lift"].values[i], flat["lift"][0], rtol=1e-6)


# --- memory-bounded chunks and determinism --------------------------------------------------


def test_memory_budget_caps_the_call_and_the_estimate_is_conservative(tiny_sweep):
    cfg, ax, _, info = tiny_sweep
    per_sim = chunking.sim_bytes(mjx.put_model(compile_model(cfg)[0]), np.float32)
    # XLA's own account of the compiled batch stays within the estimate calls are sized by.
    assert 0 < info.bytes_per_sim <= per_sim, (info.bytes_per_sim, per_sim)
    # A budget of 10 simulations makes calls of at most 10 (5 a device on two, below the
    # platform's 16), chunks of whole calls.
    n_dev = jax.local_device_count()
    small = fast_config(
        sim={"memory_budget_mb": 10 * per_sim / 2**20, "block": "auto"},
        sweep={"frequency": {"start": 5, "stop": 13, "num": 1000}},
    )
    p = runner.plan(small, grid.design(small))
    assert p["call_width"] == 10 // n_dev * n_dev and p["chunk_size"] % p["call_width"] == 0
    assert p["call_memory_mb"] <= 10 * per_sim / 2**20 + 1e-9
    # The default budget leaves the platform's block alone.
    auto = config.with_overrides(cfg, {"sim.block": "auto"})
    assert runner.plan(auto, ax)["call_width"] == chunking.DEFAULT_BLOCK["cpu"] * n_dev


def test_same_config_is_bit_identical_in_one_process(tiny_sweep):
    cfg, ax, flat, _ = tiny_sweep
    again, _ = runner.run(cfg, ax, quiet=True)
    for k in flat:
        np.testing.assert_array_equal(flat[k], again[k], err_msg=k)


# --- resume ----------------------------------------------------------------------------------


def test_killed_run_resumes_to_the_uninterrupted_dataset(sweep_file, reference, tmp_path):
    out = tmp_path / "out"
    chunks = out / "chunks"
    proc = subprocess.Popen(
        _cli(sweep_file, "--out", out, "--quiet"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 300
    while not list(chunks.glob("*.npz")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = len(list(chunks.glob("*.npz")))
    assert 1 <= done < N_CHUNKS and not (out / "results.nc").exists()
    assert not list(chunks.glob(".*"))  # no half-written chunk is left visible

    again = subprocess.run(
        _cli(sweep_file, "--out", out), capture_output=True, text=True, timeout=300
    )
    assert (
        again.returncode == 2
        and "holds an unfinished run" in again.stderr
        and "--resume" in again.stderr
    )
    changed = subprocess.run(
        _cli(sweep_file, "--out", out, "--resume", "--set", "sim.timestep=0.00025"),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert (
        changed.returncode == 2
        and "different config (sim.timestep: 0.0005 -> 0.00025)" in changed.stderr
    )

    resumed = subprocess.run(
        _cli(sweep_file, "--out", out, "--resume"), capture_output=True, text=True, timeout=600
    )
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming: {done} chunk(s) already done" in resumed.stderr
    assert f"chunk {N_CHUNKS - done}/{N_CHUNKS - done}" in resumed.stderr  # only the rest simulated
    _assert_same(xr.load_dataset(out / "results.nc", engine="h5netcdf"), reference)
    assert not chunks.exists()


def test_a_changed_config_never_mixes_into_old_chunks(tmp_path):
    cfg = config.from_dict({**SWEEP, "sweep": {"frequency": [7.0, 9.0]}})
    store = ChunkStore(tmp_path, cfg)
    store.open([[2, 32]])
    store.save(0, 0, np.array([0, 1]), {"lift": np.array([1.0, 2.0], np.float32)})
    other = config.with_overrides(cfg, {"robot.mass": 0.07})
    with pytest.raises(config.ConfigError, match=r"robot\.mass: 0\.06163 -> 0\.07"):
        ChunkStore(tmp_path, other, resume=True).open([[2, 32]])
    with pytest.raises(config.ConfigError, match="chunked as"):
        ChunkStore(tmp_path, cfg, resume=True).open([[2, 16]])
    same = ChunkStore(tmp_path, cfg, resume=True)
    same.open([[2, 32]])
    assert same.has(0, 0) and not same.has(0, 1)
    points, out = same.load(0, 0)
    assert list(points) == [0, 1] and out["lift"].tolist() == [1.0, 2.0]


# (many processes: a Dask cluster's workers, tests/engine/test_cluster.py)


def test_resume_refuses_chunks_of_other_code(tmp_path):
    cfg = config.from_dict({**SWEEP, "sweep": {"frequency": [7.0, 9.0]}})
    ChunkStore(tmp_path, cfg).open([[2, 32]])
    manifest = tmp_path / "chunks" / "manifest.json"
    data = json.loads(manifest.read_text())
    assert (
        data["code_hash"] == store.code_hash() and data["wr_jax_version"] == store.package_version()
    )
    ChunkStore(tmp_path, cfg, resume=True).open([[2, 32]])  # the same code resumes
    manifest.write_text(json.dumps({**data, "code_hash": "0123456789abcdef"}))
    with pytest.raises(
        config.ConfigError, match="computed by other code .*source 0123456789abcdef"
    ):
        ChunkStore(tmp_path, cfg, resume=True).open([[2, 32]])


def test_ctrl_c_ends_cleanly_and_says_how_to_resume(sweep_file, tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen(
        _cli(sweep_file, "--out", out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 300
    while (
        not list((out / "chunks").glob("*.npz"))
        and time.monotonic() < deadline
        and proc.poll() is None
    ):
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=300)
    done = len(list((out / "chunks").glob("*.npz")))
    assert proc.returncode == 130, stderr
    assert f"interrupted; {done} of {N_CHUNKS} chunks saved" in stderr and "--resume" in stderr
    assert "Traceback" not in stderr and not (out / "results.nc").exists()


@pytest.mark.parametrize("sampled", [False, True])
def test_a_streamed_dataset_equals_the_gathered_one(sampled, tmp_path, monkeypatch):
    """Past search.STREAM_POINTS the dataset is written chunk by chunk from the store, never
    gathered: the same file, value for value, as the in-memory path's (a grid with vector variables,
    and samples)."""
    extra = (
        {
            "sampling": {"method": "random", "samples": 10, "seed": 2},
            "sweep": {
                "frequency": {"start": 7, "stop": 12},
                "height": {"start": 0.04, "stop": 0.06},
            },
        }
        if sampled
        else {
            "sweep": {"frequency": [7.0, 9.0, 12.0], "height": [0.04, 0.06], "footpad": ["rigid"]}
        }
    )
    cfg = fast_config(sim={"chunk_size": 4}, **extra)
    gathered = search.grid_search(cfg, out=tmp_path / "gathered", explorer=False)
    monkeypatch.setattr(search, "STREAM_POINTS", 0)
    streamed = search.grid_search(cfg, out=tmp_path / "streamed", explorer=False)
    assert "source" in streamed.encoding  # opened from its file, not loaded
    for ds in (streamed, xr.load_dataset(tmp_path / "streamed" / "results.nc", engine="h5netcdf")):
        assert set(ds.variables) == set(gathered.variables)
        for k in gathered.variables:
            np.testing.assert_array_equal(ds[k].values, gathered[k].values, err_msg=k)
            assert ds[k].dtype == gathered[k].dtype and set(ds[k].attrs) == set(
                gathered[k].attrs
            ), k
            for a, v in gathered[k].attrs.items():
                np.testing.assert_array_equal(ds[k].attrs[a], v, err_msg=f"{k}.{a}")
    assert (
        not (tmp_path / "streamed" / search.STREAMED).exists()
        and not (tmp_path / "streamed" / "chunks").exists()
    )
    flat, _ = runner.run(
        cfg, grid.design(cfg), quiet=True, store=ChunkStore(tmp_path / "s", cfg), gather=False
    )
    assert flat == {}
