"""Faults a real run meets: Ctrl-C at any moment, a kill while results.nc is written, a full
disk, two runs into one folder.  Each runs the real command line (or the library in a child
process) on one small sweep (16 points in 4 chunks of 4) and checks that what is left resumes
to the uninterrupted dataset, bit for bit.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr
import yaml

from wr_jax import config
from wr_jax.config import grid
from wr_jax.engine import runner, store

SWEEP = {
    "name": "faults",
    "sim": {"warmup_cycles": 0.5, "average_cycles": 1, "chunk_size": 4, "block": 2},
    "sweep": {"frequency": [6.0, 8.0, 10.0, 12.0], "height": [0.04, 0.05, 0.06, 0.07]},
}
N_CHUNKS = 4


def _cli(*args):
    return [sys.executable, "-m", "wr_jax.sweep", *map(str, args)]


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "faults.yaml"
    path.write_text(yaml.safe_dump(SWEEP))
    return path


@pytest.fixture(scope="module")
def reference(sweep_file, tmp_path_factory):
    """(dataset, wall seconds) of one uninterrupted run (its programs then in the session's
    cache)."""
    out = tmp_path_factory.mktemp("reference")
    subprocess.run(
        _cli(sweep_file, "--out", out, "--quiet"), check=True, capture_output=True, timeout=600
    )
    out2 = tmp_path_factory.mktemp("reference_timed")  # timed warm, as the interrupted runs are
    t = time.perf_counter()
    subprocess.run(
        _cli(sweep_file, "--out", out2, "--quiet"), check=True, capture_output=True, timeout=600
    )
    return xr.load_dataset(out / "results.nc", engine="h5netcdf"), time.perf_counter() - t


def _same(out, ref: xr.Dataset) -> None:
    ds = xr.load_dataset(out / "results.nc", engine="h5netcdf")
    assert set(ds.variables) == set(ref.variables)
    for k in ref.variables:
        np.testing.assert_array_equal(ds[k].values, ref[k].values, err_msg=k)


def _resume(sweep_file, out) -> subprocess.CompletedProcess:
    """``--resume`` of ``out`` on the command line, which must succeed; what it printed."""
    proc = subprocess.run(
        _cli(sweep_file, "--out", out, "--resume", "--quiet"),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    return proc


def _resume_to_reference(sweep_file, out, ref) -> None:
    _resume(sweep_file, out)
    _same(out, ref)
    assert (
        not (out / "chunks").exists()
        and not list(out.glob("*.tmp"))
        and not list(out.glob(".*.partial"))
    )


def _sigint_after(delay: float, sweep_file, out) -> tuple[int, str]:
    proc = subprocess.Popen(
        _cli(sweep_file, "--out", out, "--quiet"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=300)
    return proc.returncode, err


def _ends_cleanly(rc: int, err: str) -> None:
    if (
        rc == -signal.SIGINT and not err
    ):  # before the interpreter itself had started: the shell's 130, silently
        return
    assert rc in (0, 130), (rc, err)
    assert "Traceback" not in err and "Exception ignored" not in err, err
    if rc == 130:  # one line, saying what was kept
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("wr_jax.sweep: interrupted"), err


@pytest.mark.parametrize("fraction", [0.15, 0.5, 0.9])
def test_ctrl_c_at_a_moment_ends_cleanly_and_resumes_bit_identically(
    fraction, sweep_file, reference, tmp_path
):
    ref, wall = reference
    rc, err = _sigint_after(fraction * wall, sweep_file, tmp_path / "out")
    _ends_cleanly(rc, err)
    _resume_to_reference(sweep_file, tmp_path / "out", ref)


@pytest.mark.slow  # ~2 min: ten interrupted runs and their resumes
def test_ctrl_c_at_ten_random_moments(sweep_file, reference, tmp_path):
    ref, wall = reference
    for k, delay in enumerate(np.random.default_rng(35).uniform(0.05, 1.1 * wall, 10)):
        out = tmp_path / f"out{k}"
        rc, err = _sigint_after(delay, sweep_file, out)
        _ends_cleanly(rc, err)
        _resume_to_reference(sweep_file, out, ref)


def test_ctrl_c_while_compiling_is_honoured_within_a_second(tmp_path):
    """A program no cache holds: the signal comes during its compile (seconds long) and the
    process ends at once, not when the compile does."""
    cfg = {**SWEEP, "sim": {**SWEEP["sim"], "compile_cache": str(tmp_path / "cold_cache")}}
    path = tmp_path / "cold.yaml"
    path.write_text(yaml.safe_dump(cfg))
    proc = subprocess.Popen(
        _cli(path, "--out", tmp_path / "out"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    seen = ""
    while "compiling" not in seen and proc.poll() is None:
        seen += proc.stderr.readline()
    time.sleep(1.0)  # inside XLA's compile (cold: ~5 s here)
    t = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert time.perf_counter() - t < 1.0 and proc.returncode == 130, err
    assert (
        "interrupted; 0 of 4 chunks saved" in err and "--resume" in err and "Traceback" not in err
    )


KILL_WHILE_WRITING = """
import os, signal, sys
import xarray as xr
from wr_jax.studies import search

real = xr.Dataset.to_netcdf
def dying(self, path, *args, **kwargs):  # half a results file, then the kernel's kill
    if str(path).endswith("results.nc.tmp"):
        with open(path, "wb") as f:
            f.write(b"half a netCDF file")
        os.kill(os.getpid(), signal.SIGKILL)
    return real(self, path, *args, **kwargs)
xr.Dataset.to_netcdf = dying
search.grid_search(sys.argv[1], out=sys.argv[2], quiet=True)
"""


def test_sigkill_while_results_nc_is_written_keeps_the_previous_file_and_resumes(
    sweep_file, reference, tmp_path
):
    ref, _ = reference
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.nc").write_bytes(b"the previous results")
    proc = subprocess.run(
        [sys.executable, "-c", KILL_WHILE_WRITING, sweep_file, out],
        capture_output=True,
        timeout=600,
    )
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert (
        out / "results.nc"
    ).read_bytes() == b"the previous results"  # untouched: the tmp file took the write
    assert len(list((out / "chunks").glob("*.npz"))) == N_CHUNKS  # every chunk kept
    (out / "results.nc").unlink()  # a folder that never finished: resumable
    _resume_to_reference(sweep_file, out, ref)


FULL_DISK = """
import errno, sys
import numpy as np
from wr_jax.cli import main

saves = {"n": 0}
real = np.savez
def full(f, *args, **kwargs):  # the disk fills after the first chunk
    saves["n"] += 1
    if saves["n"] > 1:
        f.write(b"part of a chunk")
        raise OSError(errno.ENOSPC, "No space left on device", getattr(f, "name", None))
    return real(f, *args, **kwargs)
np.savez = full
sys.exit(main(sys.argv[1:], prog="wr_jax.sweep", command="sweep"))
"""


def test_a_full_disk_stops_with_one_line_and_resumes_when_space_is_back(
    sweep_file, reference, tmp_path
):
    ref, _ = reference
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-c", FULL_DISK, sweep_file, "--out", out, "--quiet"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 1, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "No space left on device" in lines[0], proc.stderr
    assert f"1 of {N_CHUNKS} chunks saved" in lines[0] and "--resume" in lines[0]
    assert [
        p.name for p in (out / "chunks").iterdir() if p.name.startswith(".")
    ] == []  # no partial chunk
    assert not (out / "results.nc").exists()
    _resume_to_reference(sweep_file, out, ref)


def test_two_runs_into_one_folder_exactly_one_proceeds(sweep_file, reference, tmp_path):
    ref, _ = reference
    out = tmp_path / "out"
    procs = [
        subprocess.Popen(
            _cli(sweep_file, "--out", out, "--quiet"),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(2)
    ]
    results = [(p.communicate(timeout=600)[1], p.returncode)[::-1] for p in procs]
    assert sorted(rc for rc, _ in results) == [0, 2], results
    refused = next(err for rc, err in results if rc == 2)
    assert "is in use by process" in refused or "holds a finished run" in refused, refused
    _same(out, ref)


HOLD_LOCK = """
import sys, time
from wr_jax.engine import store
with store.folder_lock(sys.argv[1]):
    print("locked", flush=True)
    time.sleep(600)
"""


def test_a_live_lock_names_its_owner_and_a_dead_ones_is_taken_over(tmp_path):
    with subprocess.Popen(
        [sys.executable, "-c", HOLD_LOCK, tmp_path], stdout=subprocess.PIPE, text=True
    ) as holder:
        try:
            assert holder.stdout.readline().strip() == "locked"
            owner = json.loads((tmp_path / store.OWNER).read_text())
            with pytest.raises(
                config.ConfigError, match=rf"is in use by process {holder.pid} on host .* since "
            ):
                with store.folder_lock(tmp_path):
                    pass
            assert owner["pid"] == holder.pid
        finally:
            holder.kill()  # SIGKILL: no cleanup ran, the owner file stays
    assert (tmp_path / store.OWNER).exists()
    with store.folder_lock(tmp_path):  # the kernel freed the lock with its process
        assert json.loads((tmp_path / store.OWNER).read_text())["pid"] != holder.pid
    assert not (tmp_path / store.OWNER).exists()


def test_an_output_folder_that_cannot_be_made_is_one_line(sweep_file, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    for out in ("/proc/wr_jax_out", blocker / "out"):
        proc = subprocess.run(
            _cli(sweep_file, "--out", out), capture_output=True, text=True, timeout=300
        )
        assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1 and str(out) in proc.stderr


def _interrupted(cfg: config.Config, out) -> store.ChunkStore:
    """Every chunk of ``cfg`` saved under ``out/chunks`` and no dataset: a run killed at its end."""
    chunks = store.ChunkStore(out, cfg)
    runner.run(cfg, grid.design(cfg), quiet=True, store=chunks)
    assert len(chunks.chunks()) == N_CHUNKS
    return chunks


def test_damaged_or_foreign_chunks_are_computed_again_on_resume(sweep_file, reference, tmp_path):
    ref, _ = reference
    cfg = config.load(sweep_file)
    out = tmp_path / "out"
    folder = _interrupted(cfg, out).dir
    other = _interrupted(config.with_overrides(cfg, {"water.density": 1025.0}), tmp_path / "o")
    files = sorted(folder.glob("*.npz"))
    files[0].write_bytes(files[0].read_bytes()[:1000])  # truncated
    flipped = bytearray(files[1].read_bytes())
    flipped[len(flipped) // 2] ^= 0x01  # one bit, inside an array: the zip's CRC finds it
    files[1].write_bytes(bytes(flipped))
    with np.load(files[3]) as z:  # a whole file, one number changed: the chunk's checksum finds it
        edited = {k: z[k] for k in z.files}
    edited["lift"] = edited["lift"] + np.float32(1e-3)
    np.savez(files[3], **edited)
    files[2].write_bytes((other.dir / files[2].name).read_bytes())  # another config's chunk
    (folder / "manifest.json").write_text('{"format": 2, "conf')  # and a torn manifest
    proc = _resume(sweep_file, out)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 + N_CHUNKS and "Traceback" not in proc.stderr, proc.stderr
    assert "manifest.json is unreadable" in lines[0]
    for line, f, why in zip(
        lines[1:], files, ("unreadable", "Bad CRC-32", "another run", "damaged"), strict=True
    ):
        assert f"chunk {f.name} " in line and why in line and "computing it again" in line, line
    _same(out, ref)


def test_a_chunk_under_another_name_is_not_merged(sweep_file, reference, tmp_path):
    ref, _ = reference
    cfg = config.load(sweep_file)
    out = tmp_path / "out"
    files = sorted(_interrupted(cfg, out).dir.glob("*.npz"))
    files[3].write_bytes(files[2].read_bytes())  # whole and this run's, but chunk 2's points
    proc = _resume(sweep_file, out)
    assert f"chunk {files[3].name} belongs to another run or place" in proc.stderr
    _same(out, ref)
