"""Dask cluster benchmarks (issue 47): the per-task overhead, one worker against two, the
scheduler's own cost.

``python -m benchmarks.cluster [--config configs/lift.yaml] [--set KEY=VALUE ...]
[--tasks 100000] [--repeat 3] [--skip overhead,scaling,scheduler] [--out FILE]``

- **overhead**: the config's sweep in this process, and through a local cluster of one worker
  (``cluster.kind: local``), alternately, ``--repeat`` times each with warm compile caches,
  into fresh folders (the same chunk plan: this process makes it either way). The best wall of
  each, their ratio, and the overhead per task. The cluster's start is timed apart.
- **scaling**: one scheduler, then workers each pinned to one core (``taskset -c i``, a
  ``dask worker`` process of one thread): the sweep on 1 worker, then on 2.
- **scheduler**: ``--tasks`` no-op tasks through a local scheduler (two in-process worker
  threads): its seconds per task, and from that the chunk that keeps 1 000 workers' tasks
  below 5% of the scheduler's time, in seconds and in points at the one worker's rate.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .files import write_result

SCHEDULER_SHARE = 0.05  # the scheduler's busy fraction the chunk length must keep below
WORKERS_AT_SCALE = 1000


def _sweep(cfg, out: Path, client=None):
    import wr_jax

    t = time.perf_counter()
    ds = wr_jax.grid_search(cfg, out=out, quiet=True, explorer=False, client=client)
    return time.perf_counter() - t, ds


def overhead(cfg, work: Path, repeat: int) -> dict:
    """One process against a one-worker local cluster, the same chunks."""
    from wr_jax import config
    from wr_jax.engine import cluster

    one, many = [], []
    _sweep(cfg, work / "warm")  # the compile cache filled before anything is timed
    t = time.perf_counter()
    local = config.with_overrides(cfg, {"cluster.kind": "local", "cluster.workers": 1})
    with cluster.connect(local, quiet=True) as client:
        client.wait_for_workers(1)
        start_s = time.perf_counter() - t
        _sweep(cfg, work / "warm-cluster", client)  # the worker's own first compile
        for i in range(repeat):
            wall, ds = _sweep(cfg, work / f"one{i}")
            one.append(wall)
            wall, ds_c = _sweep(cfg, work / f"cluster{i}", client)
            many.append(wall)
    chunks = int(ds.attrs["n_points"] / ds.attrs["chunk_size"] + 0.999)
    same = all(
        np.array_equal(ds[k].values, ds_c[k].values, equal_nan=ds[k].dtype.kind == "f")
        for k in ds.data_vars
    )
    return {
        "points": int(ds.attrs["n_points"]),
        "chunks": chunks,
        "chunk_size": int(ds.attrs["chunk_size"]),
        "one_process_s": min(one),
        "one_worker_cluster_s": min(many),
        "ratio": min(many) / min(one),
        "overhead_per_task_s": (min(many) - min(one)) / chunks,
        "cluster_start_s": start_s,
        "walls": {"one": one, "cluster": many},
        "env_steps": int(ds.attrs["env_steps"]),
        "one_process_env_steps_per_s": float(ds.attrs["env_steps"]) / min(one),
        "bit_identical": same,
    }


@contextlib.contextmanager
def _pinned_workers(address: str, cores: list[int]):
    """``dask worker`` processes of one thread, each pinned to one core."""
    procs = [
        subprocess.Popen(
            [
                "taskset",
                "-c",
                str(core),
                sys.executable,
                "-m",
                "distributed.cli.dask_worker",
                address,
                "--nthreads",
                "1",
                "--no-nanny",
                "--name",
                f"core{core}",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        for core in cores
    ]
    try:
        yield procs
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(30)


def scaling(cfg, work: Path) -> dict:
    """The sweep on one worker of one core, then on two."""
    import distributed

    if shutil.which("taskset") is None:
        return {"skipped": "no taskset on this machine"}
    cores = sorted(os.sched_getaffinity(0))[:2]
    out = {}
    with (
        distributed.LocalCluster(n_workers=0, host="127.0.0.1", dashboard_address=None) as cl,
        distributed.Client(cl) as client,
    ):
        for n in (1, 2):
            with _pinned_workers(cl.scheduler_address, cores[:n]):
                client.wait_for_workers(n, timeout=120)
                _sweep(cfg, work / f"scale-warm{n}", client)  # each worker's first compile
                wall, ds = _sweep(cfg, work / f"scale{n}", client)
            out[f"workers_{n}_s"] = wall
            out[f"workers_{n}_served"] = json.loads(ds.attrs["workers"])
            _wait_gone(client, 0)
    out["speedup"] = out["workers_1_s"] / out["workers_2_s"]
    return out


def _wait_gone(client, n: int, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while len(client.scheduler_info()["workers"]) > n and time.monotonic() < end:
        time.sleep(0.2)


def _noop(x):
    return x


def scheduler(tasks: int) -> dict:
    """No-op tasks through a local scheduler: its seconds per task."""
    import distributed

    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
        ) as cl,
        distributed.Client(cl) as client,
    ):
        client.gather(client.map(_noop, range(100), pure=False))  # warm
        t = time.perf_counter()
        client.gather(client.map(_noop, range(tasks), pure=False))
        wall = time.perf_counter() - t
    return {"tasks": tasks, "wall_s": wall, "per_task_s": wall / tasks}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="benchmarks.cluster", description=__doc__)
    ap.add_argument("--config", default="configs/lift.yaml")
    ap.add_argument("--tasks", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip", default="", help="comma-separated parts to skip")
    ap.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a setting"
    )
    ap.add_argument("--out", help="JSON file (default benchmarks/results/cluster-<time>.json)")
    args = ap.parse_args(argv)
    from wr_jax import config

    cfg = config.load_with(args.config, args.set)
    skip = set(args.skip.split(","))
    res: dict = {"config": args.config, "set": args.set, "cores": len(os.sched_getaffinity(0))}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        if "overhead" not in skip:
            res["overhead"] = overhead(cfg, work, args.repeat)
            print("overhead:", json.dumps(res["overhead"]), file=sys.stderr, flush=True)
        if "scaling" not in skip:
            res["scaling"] = scaling(cfg, work)
            print("scaling:", json.dumps(res["scaling"]), file=sys.stderr, flush=True)
    if "scheduler" not in skip:
        s = res["scheduler"] = scheduler(args.tasks)
        # W workers each ending a task every T s keep the scheduler busy W s_t / T of the time.
        chunk_s = WORKERS_AT_SCALE * s["per_task_s"] / SCHEDULER_SHARE
        s["chunk_s_for_1000_workers"] = chunk_s
        if "overhead" in res:
            o = res["overhead"]
            steps_per_point = o["env_steps"] / o["points"]
            s["chunk_points_for_1000_workers_at_this_rate"] = (
                chunk_s * o["one_process_env_steps_per_s"] / steps_per_point
            )
        print("scheduler:", json.dumps(s), file=sys.stderr, flush=True)
    write_result(res, args.out, "cluster")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
