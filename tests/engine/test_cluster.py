"""Sweeps on a Dask cluster (local worker processes on 127.0.0.1): the one-process dataset bit for
bit, whatever the workers do — killed, raising, joining late — and the client killed and resumed."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import cloudpickle
import numpy as np
import pytest
import xarray as xr
import yaml
from conftest import FAST

import wr_jax
from wr_jax import cli, config

distributed = pytest.importorskip("distributed")
cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the patches below reach workers

# 36 points in 9 chunks of 4 (calls of 2 a device, 2 devices a worker).
DATA = {
    "name": "cluster",
    "sim": {**FAST["sim"], "block": 2, "chunk_size": 4},
    "sweep": {
        "frequency": [7.0, 8.0, 9.0, 10.0, 11.0, 12.0],
        "height": [0.04, 0.05, 0.06],
        "footpad": ["rigid", "compliant"],
    },
}
CHUNKS = 9


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The one-process dataset of the same chunk plan."""
    out = tmp_path_factory.mktemp("one") / "out"
    return wr_jax.grid_search(config.from_dict(DATA), out=out, quiet=True, explorer=False)


def _same(a, b):
    assert set(a.data_vars) == set(b.data_vars)
    for k in a.data_vars:
        assert np.array_equal(a[k].values, b[k].transpose(*a[k].dims).values, equal_nan=True), k


def _connect(workers: int):
    """The local cluster the engine starts (``cluster.kind: local``: its retries setting) and
    its client."""
    from wr_jax.engine import cluster

    cfg = config.from_dict({**DATA, "cluster": {"kind": "local", "workers": workers}})
    return cluster.connect(cfg, quiet=True)


@pytest.fixture
def local():
    """A local cluster of 2 one-thread worker processes and its client."""
    with _connect(2) as client:
        yield client.cluster, client


def _patch(mode: str, marks: str, target=(), delay: float = 0.0):
    """On a worker: wrap ``_WorkerRun.run`` (one chunk) to be slow, or to raise (once or always)
    for the chunk ``target``; ``marks`` collects a file per chunk started."""
    from wr_jax.engine import cluster as cl

    orig = getattr(cl._WorkerRun, "_orig_run", cl._WorkerRun.run)
    cl._WorkerRun._orig_run = orig

    def run(self, gi, c):
        Path(marks, f"start-{os.getpid()}-{gi}-{c}").touch()
        if (gi, c) == tuple(target):
            if mode == "raise-always":
                raise RuntimeError("planted fault")
            if mode == "raise-once":
                try:
                    os.close(os.open(Path(marks, "raised"), os.O_CREAT | os.O_EXCL))
                    raise RuntimeError("planted fault")
                except FileExistsError:
                    pass
        time.sleep(delay)
        return orig(self, gi, c)

    cl._WorkerRun.run = run


def _unpatch():
    from wr_jax.engine import cluster as cl

    cl._WorkerRun.run = getattr(cl._WorkerRun, "_orig_run", cl._WorkerRun.run)


def _in_thread(fn):
    box: dict = {}

    def go():
        try:
            box["value"] = fn()
        except BaseException as err:  # noqa: BLE001  (handed to the test)
            box["error"] = err

    t = threading.Thread(target=go, daemon=True)
    t.start()
    return t, box


def _wait(cond, timeout=120.0):
    end = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < end, "timed out"
        time.sleep(0.05)


def test_two_workers_give_the_one_process_dataset_bit_for_bit(local, reference, tmp_path):
    _, client = local
    ds = wr_jax.grid_search(
        config.from_dict(DATA), out=tmp_path / "o", quiet=True, explorer=False, client=client
    )
    _same(reference, ds)
    import json

    served = json.loads(ds.attrs["workers"])
    assert sum(w["chunks"] for w in served.values()) == CHUNKS
    assert all(w["devices"] == "cpu x2" for w in served.values())


def test_a_worker_killed_mid_chunk_has_its_chunk_run_elsewhere(local, reference, tmp_path):
    _, client = local
    marks = tmp_path / "marks"
    marks.mkdir()
    client.run(_patch, "slow", str(marks), delay=1.0)
    pids = set(client.run(os.getpid).values())
    t, box = _in_thread(
        lambda: wr_jax.grid_search(
            config.from_dict(DATA), out=tmp_path / "o", quiet=True, explorer=False, client=client
        )
    )
    _wait(lambda: any(p.name.startswith("start-") for p in marks.iterdir()))
    victim = int(next(p for p in marks.iterdir() if p.name.startswith("start-")).name.split("-")[1])
    assert victim in pids
    os.kill(victim, signal.SIGKILL)  # mid-chunk: it sleeps inside its first one
    t.join(300)
    assert "error" not in box, box.get("error")
    _same(reference, box["value"])


def test_a_task_that_raises_once_is_retried(local, reference, tmp_path):
    _, client = local
    marks = tmp_path / "marks"
    marks.mkdir()
    client.run(_patch, "raise-once", str(marks), (0, 3))
    ds = wr_jax.grid_search(
        config.from_dict(DATA), out=tmp_path / "o", quiet=True, explorer=False, client=client
    )
    assert (marks / "raised").exists()
    _same(reference, ds)


def test_a_chunk_that_always_fails_is_one_line_exit_1_and_resume_finishes(
    local, reference, tmp_path, capsys
):
    cluster, client = local
    marks = tmp_path / "marks"
    marks.mkdir()
    client.run(_patch, "raise-always", str(marks), (0, 4))
    cfg_file = tmp_path / "c.yaml"
    cfg_file.write_text(yaml.safe_dump({**DATA, "cluster": {"retries": 1}}))
    out = tmp_path / "o"
    args = ["sweep", str(cfg_file), "--out", str(out), "--scheduler", cluster.scheduler_address]
    assert cli.main([*args, "--quiet", "--no-explorer"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "chunk 000-000004 failed after 2 tries (RuntimeError: planted fault)" in err[0]
    assert "--resume" in err[0]
    # Every other chunk finished and is kept: only the failed one is left to resume.
    kept = {p.name for p in (out / "chunks").glob("*.npz")}
    assert kept == {f"000-{c:06d}.npz" for c in range(CHUNKS) if c != 4}
    client.run(_unpatch)
    assert cli.main([*args, "--quiet", "--no-explorer", "--resume"]) == 0
    # The summary names who served the run: the one chunk left, on one of the two workers.
    served = [line for line in capsys.readouterr().out.splitlines() if "served by" in line]
    assert len(served) == 1 and served[0].startswith("served by 1 worker: tcp://127.0.0.1:")
    assert "(1 chunk, cpu x2)" in served[0]
    _same(reference, xr.load_dataset(out / "results.nc", engine="h5netcdf"))


def test_a_worker_added_mid_run_takes_chunks(reference, tmp_path):
    with _connect(1) as client:
        cluster = client.cluster
        marks = tmp_path / "marks"
        marks.mkdir()
        client.run(_patch, "slow", str(marks), delay=1.5)  # the first worker only
        first = set(client.run(os.getpid))
        t, box = _in_thread(
            lambda: wr_jax.grid_search(
                config.from_dict(DATA),
                out=tmp_path / "o",
                quiet=True,
                explorer=False,
                client=client,
            )
        )
        _wait(lambda: any(p.name.startswith("start-") for p in marks.iterdir()))
        cluster.scale(2)
        t.join(300)
        assert "error" not in box, box.get("error")
    import json

    served = json.loads(box["value"].attrs["workers"])
    late = set(served) - first
    assert len(late) == 1 and served[late.pop()]["chunks"] >= 1, served
    _same(reference, box["value"])


def test_a_client_killed_mid_run_resumes_to_the_same_dataset(reference, tmp_path):
    cfg_file = tmp_path / "c.yaml"
    cfg_file.write_text(yaml.safe_dump({**DATA, "cluster": {"connect_timeout": 5}}))
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "wr_jax.sweep", str(cfg_file), "--out", str(out)]
    cmd += ["--cluster", "local:2", "--quiet", "--no-explorer"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    chunks = out / "chunks"
    _wait(lambda: chunks.is_dir() and any(p.suffix == ".npz" for p in chunks.iterdir()), 240)
    proc.kill()  # SIGKILL: the scheduler (in the client) goes with it; the folder lock is freed
    proc.wait(30)
    assert not (out / "results.nc").exists()
    again = subprocess.run([*cmd, "--resume"], capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr[-2000:]
    _same(reference, xr.load_dataset(out / "results.nc", engine="h5netcdf"))


@pytest.mark.parametrize(
    "args, sets, message",
    [
        (["--scheduler", "tcp://127.0.0.1:1"], ["cluster.connect_timeout=2"], "no Dask scheduler"),
        (["--cluster", "local:x"], [], "--cluster 'local:x': expected local:N"),
        (["--scheduler", "tcp://a:1", "--cluster", "local:2"], [], "not both"),
        ([], ["cluster.kind=bogus"], "cluster.kind"),
        ([], ["cluster.scheduler=nohost"], "expected an address such as tcp://HOST:8786"),
        ([], ["cluster.kind=slurm"], "a job needs cores and memory"),
        (
            [],
            ["cluster.kind=slurm", "cluster.cores=4", "cluster.memory=8GB"],
            "'sbatch' is not on this machine's PATH",
        ),
    ],
)
def test_bad_cluster_input_is_one_line_and_exit_2(tmp_path, capsys, args, sets, message):
    cfg_file = tmp_path / "c.yaml"
    cfg_file.write_text(yaml.safe_dump(DATA))
    argv = ["sweep", str(cfg_file), "--out", str(tmp_path / "o"), *args, "--quiet"]
    for s in sets:
        argv += ["--set", s]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "o").exists()
