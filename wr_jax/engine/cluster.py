"""A sweep's chunks as tasks on a Dask cluster: workers pull them, a lost worker's chunk runs again.

The client (the process that runs the sweep) makes the design, the compiled groups' chunk
plan and the output folder's store, and holds the folder's lock; it submits one task per chunk
not yet on disk.  A worker process rebuilds the groups once per run (``make_groups`` is a pure
function of the config and the design), compiles a group's program the first time one of its
chunks comes (the compile cache, ``sim.compile_cache``, may be a shared path), runs the chunk in
calls of *its own* devices' width, and saves it into the shared folder by atomic rename
(``store.ChunkStore.save``).  The client reads every chunk back from the folder, as a resumed
run does.

Dynamic: workers pull tasks as they free, so a fast worker runs more chunks, a worker that joins
takes work, and workers of any platform or device count serve one run.  A point's numbers do
not depend on its chunk or on the number of devices (``wr_jax.engine.chunking``): workers of one
platform give the bits of a one-process run.  Tasks are submitted group by group (priority), so
a worker reuses the program it compiled.

Nothing lost:

- a task that raises is run again up to ``cluster.retries`` times (Dask's ``retries``); a chunk
  that fails on every try lets the others finish, then fails the run with one line naming it
  and its error (``ChunkFailed``);
- a worker that dies mid-chunk (``kill -9``, a preempted job) has its chunk rerun elsewhere by
  the scheduler, up to ``cluster.retries`` times for a cluster started here (the scheduler's
  ``allowed-failures``; a running scheduler keeps its own setting);
- chunks already saved stay in the folder: ``--resume`` continues a failed or killed run.
"""

from __future__ import annotations

import contextlib
import shutil
import socket
import sys
import time
from dataclasses import dataclass

from wr_jax.config import Config, ConfigError
from wr_jax.config.schema import JOBQUEUE


class ChunkFailed(RuntimeError):
    """A chunk whose task failed on every try: the run stops (its finished chunks are kept)."""


def requested(cfg: Config) -> bool:
    """True where the config asks for a Dask cluster (a scheduler, a local or a batch cluster)."""
    return cfg.cluster.kind != "none" or cfg.cluster.scheduler is not None


def _distributed():
    try:
        import distributed
    except ImportError:
        raise ConfigError(
            "cluster: the distributed package is not installed (pip install 'wr_jax[cluster]')"
        ) from None
    return distributed


@contextlib.contextmanager
def connect(cfg: Config, quiet: bool = False):
    """A ``distributed.Client`` on the config's cluster: the running scheduler at
    ``cluster.scheduler``, or a cluster started here (``local``, or a batch system's through
    dask-jobqueue) and closed with the client.  ConfigError (one line) where it cannot be had."""
    distributed = _distributed()
    import dask

    c = cfg.cluster
    settings = {"distributed.scheduler.allowed-failures": c.retries}
    with dask.config.set(settings), contextlib.ExitStack() as stack:
        if c.scheduler is not None:
            try:
                client = distributed.Client(c.scheduler, timeout=c.connect_timeout)
            except (OSError, TimeoutError) as err:
                raise ConfigError(
                    f"cluster.scheduler {c.scheduler!r}: no Dask scheduler answers there within "
                    f"{c.connect_timeout:g} s ({type(err).__name__}); start one (dask scheduler) "
                    "or check the address"
                ) from None
        else:
            cluster = stack.enter_context(_start(cfg))
            client = distributed.Client(cluster, timeout=c.connect_timeout)
        stack.callback(client.close)
        if not quiet:
            link = _dashboard(client)
            print(
                f"wr_jax: Dask scheduler {client.scheduler.address}"
                + (f", dashboard {link}" if link else ""),
                file=sys.stderr,
                flush=True,
            )
        yield client


def _dashboard(client) -> str | None:
    """The dashboard's address (None where bokeh, which serves it, is not installed)."""
    import importlib.util

    if importlib.util.find_spec("bokeh") is None:
        return None
    return client.dashboard_link


@contextlib.contextmanager
def _start(cfg: Config):
    """The cluster ``cluster.kind`` names, started (and closed on leaving)."""
    distributed = _distributed()
    c = cfg.cluster
    if c.kind == "local":
        # One thread a worker: a worker runs one chunk at a time on all of its devices.  On
        # 127.0.0.1 only; a worker whose scheduler is gone exits (death_timeout) rather than
        # outlive a killed client.
        cluster = distributed.LocalCluster(
            n_workers=c.workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
            death_timeout=c.connect_timeout,
        )
    else:
        cls_name, submit = JOBQUEUE[c.kind]
        if shutil.which(submit) is None:
            raise ConfigError(
                f"cluster.kind {c.kind!r}: {submit!r} is not on this machine's PATH; run from a "
                f"login node of the {c.kind} cluster, or use cluster.kind local or a scheduler"
            )
        try:
            import dask_jobqueue
        except ImportError:
            raise ConfigError(
                f"cluster.kind {c.kind!r}: the dask-jobqueue package is not installed "
                "(pip install 'wr_jax[cluster]')"
            ) from None
        kwargs = {
            "cores": c.cores,
            "memory": c.memory,
            "walltime": c.walltime,
            "queue": c.queue,
            "account": c.account,
            "job_extra_directives": c.job_extra or None,
            "processes": 1,
        }
        try:
            cluster = getattr(dask_jobqueue, cls_name)(
                **{k: v for k, v in kwargs.items() if v is not None}
            )
        except (TypeError, ValueError) as err:
            raise ConfigError(f"cluster: dask-jobqueue's {cls_name} refused it: {err}") from None
        cluster.scale(jobs=c.workers)
    try:
        yield cluster
    finally:
        cluster.close()


@dataclass(frozen=True)
class _Shared:
    """What every task of a run reads: sent to each worker once (``Client.scatter``)."""

    cfg: Config
    design: object


def on(client):
    """The engine's ``chunks_elsewhere`` for ``client``'s cluster (``runner.run``)."""
    return lambda *args: run_chunks(client, *args)


def run_chunks(client, cfg: Config, design, groups, todo, store, info, progress) -> None:
    """Run the chunks ``todo`` [(group, chunk)] on the cluster, each saved into ``store``'s
    folder by the worker that ran it; ``info`` gets the counts, timings and workers."""
    if not todo:
        return
    distributed = _distributed()
    shared = client.scatter(_Shared(cfg, design), broadcast=False)
    sizes = [g.size for g in groups]
    retries = cfg.cluster.retries
    futures = {}
    for gi, c in todo:
        f = client.submit(
            chunk_task,
            shared,
            sizes,
            gi,
            c,
            str(store.out),
            store.key,
            key=f"wr_jax-chunk-{store.key}-{gi:03d}-{c:06d}",
            priority=-gi,  # group by group: a worker keeps using the program it compiled
            retries=retries,
            pure=False,
        )
        futures[f] = (gi, c)
    t0 = time.perf_counter()
    failed: list[str] = []
    try:
        for f in distributed.as_completed(list(futures)):
            gi, c = futures[f]
            if f.status != "finished":  # the others go on: only this chunk is left to resume
                failed.append(f"chunk {gi:03d}-{c:06d} {_failure(f.exception(), retries)}")
                continue
            r = f.result()
            info.run_s = time.perf_counter() - t0
            info.env_steps += r["steps"]
            info.lane_steps += r["lane_steps"]
            info.chunks += 1
            info.compile_s = max(info.compile_s, r["compile_s"])
            info.compiles += r["compiles"]
            served = info.workers.setdefault(r["worker"], {"chunks": 0, "devices": ""})
            served["chunks"] += 1
            served["devices"] = r["devices"]
            progress.chunk_done(info, r["runs"], r["steps"], r["elapsed"])
    except BaseException:
        client.cancel(list(futures))
        raise
    if failed:
        more = f" ({len(failed) - 1} more chunk(s) failed too)" if len(failed) > 1 else ""
        raise ChunkFailed(failed[0] + more)


def _failure(err: BaseException, retries: int) -> str:
    if type(err).__name__ == "KilledWorker":
        return (
            "failed: its workers died while running it, more often than the scheduler allows "
            "(KilledWorker; cluster.retries for a cluster started here)"
        )
    tries = f"{retries + 1} tr{'y' if retries == 0 else 'ies'}"
    return f"failed after {tries} ({type(err).__name__}: {err})"


# ------------------------------------------------------------------------- on a worker

_RUNS: dict = {}  # this worker process's state of the run it serves: (key, out) -> _WorkerRun


def chunk_task(shared: _Shared, sizes: list[int], gi: int, c: int, out: str, key: str) -> dict:
    """One chunk on a worker: simulated, saved into ``out/chunks`` by atomic rename; returns its
    counts and who ran it."""
    state = _RUNS.get((key, out))  # the same config into another folder is another run
    if state is None:
        _RUNS.clear()  # one run's groups and programs at a time
        state = _RUNS[(key, out)] = _WorkerRun(shared.cfg, shared.design, sizes, out, key)
    return state.run(gi, c)


class _WorkerRun:
    def __init__(self, cfg: Config, design, sizes: list[int], out: str, key: str):
        from wr_jax.engine import compile_cache, devices, store
        from wr_jax.engine.groups import make_groups
        from wr_jax.engine.precision import dtype_of, precision

        compile_cache.configure(cfg.sim.compile_cache)
        devices.check()
        self.cfg, self.design = cfg, design
        with precision(cfg):
            self.dtype = dtype_of(cfg)
            self.groups = make_groups(cfg, design, self.dtype)
        if len(self.groups) != len(sizes):
            raise RuntimeError(
                f"this worker makes {len(self.groups)} compiled groups, the client "
                f"{len(sizes)}: the worker runs other code than the client"
            )
        for g, size in zip(self.groups, sizes, strict=True):
            g.size = size  # the client's chunk plan: which points a chunk holds
        self.store = store.ChunkStore(out, cfg)
        self.store.key = key
        self.programs: dict = {}

    def run(self, gi: int, c: int) -> dict:
        import jax

        from wr_jax.engine import runner
        from wr_jax.engine.precision import precision

        g = self.groups[gi]
        compile_s, compiles = 0.0, 0
        with precision(g.cfg):
            if gi not in self.programs:
                t = time.perf_counter()
                if g.cfg.backend == "native":
                    self.programs[gi] = (None, None)
                else:
                    stacked, program, fresh = runner._compile_group(
                        g, self.design, self.dtype, runner.quiet_progress()
                    )
                    self.programs[gi] = (stacked, program)
                    compiles = int(fresh)
                compile_s = time.perf_counter() - t
            stacked, program = self.programs[gi]
            pos = g.chunk(c)
            t = time.perf_counter()
            out = runner.simulate_chunk(g, self.design, self.dtype, pos, stacked, program)
            elapsed = time.perf_counter() - t
        self.store.save(gi, c, g.points[pos], out)
        return {
            "worker": _worker_name(),
            "devices": f"{jax.default_backend()} x{jax.local_device_count()}",
            "runs": len(pos),
            "steps": int(out["steps"].sum()),
            "lane_steps": runner.lane_steps(g, pos),
            "elapsed": elapsed,
            "compile_s": compile_s,
            "compiles": compiles,
        }


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return socket.gethostname()


def served(workers: dict) -> str:
    """One line: the workers that served a run and the chunks each ran."""
    parts = [
        f"{name} ({w['chunks']} chunk{'s' if w['chunks'] != 1 else ''}, {w['devices']})"
        for name, w in sorted(workers.items(), key=lambda kv: -kv[1]["chunks"])
    ]
    return f"served by {len(workers)} worker{'s' if len(workers) != 1 else ''}: " + ", ".join(parts)
