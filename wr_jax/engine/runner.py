"""The chunk loop: every group's chunks simulated (or read back) and stored.

``groups.make_groups`` decides what compiles together; ``batch`` compiles and runs one chunk;
this module walks the chunks in order (or hands them to a Dask cluster's workers:
``wr_jax.engine.cluster``), saves each to the store as it finishes, shows progress and keeps
the timings.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import jax
import numpy as np
from tqdm import tqdm

from wr_jax import config as config_mod
from wr_jax.backends import native
from wr_jax.config import Config
from wr_jax.config.grid import Axis, Design, as_design, point_bytes
from wr_jax.engine import batch, compile_cache, devices, rates
from wr_jax.engine.groups import Group, group_params, make_groups, model_bytes
from wr_jax.engine.precision import dtype_of, precision


@dataclass
class RunInfo:
    n_points: int = 0
    env_steps: int = 0  # simulated by this process in this call
    lane_steps: int = 0  # the same with every call's padding: what the devices stepped
    call_width: int = 0  # simulations in one call of the program (the largest group's)
    compile_s: float = 0.0
    run_s: float = 0.0
    chunks: int = 0  # computed by this process in this call
    chunks_loaded: int = 0  # read back: finished earlier (--resume) or by a cluster's workers
    chunk_size: int = 0
    bytes_per_sim: float = 0.0  # XLA's memory analysis of the compiled batch, per simulation
    devices: int = 1  # local devices each chunk is split over (wr_jax.engine.devices on a CPU)
    platform: str = ""
    device_kind: str = ""
    compiles: int = 0  # programs compiled in this call (0 when all came from the cache)
    cold_compiles: int = 0  # of which traced anew: none of them was in the compile cache
    # a Dask cluster's workers that ran chunks: address -> {"chunks": n, "devices": "cpu x2"}
    workers: dict = field(default_factory=dict)

    @property
    def env_steps_per_s(self) -> float:
        return self.env_steps / self.run_s if self.run_s > 0 else float("nan")

    @property
    def lane_steps_per_s(self) -> float:
        return self.lane_steps / self.run_s if self.run_s > 0 else float("nan")


# --dry-run's estimate of derivatives (docs/design.md, 2-core CPU): a tangent costs about two
# primal runs, and the float64 jvp program compiles once (~120 s measured).
TANGENT_COST, DERIVATIVE_COMPILE_S = 2.0, 120.0
# Past this many points the plan is made from a uniform sample of them (its counts scaled up):
# an answer in about a second, with nothing per point of the whole design made.
PLAN_EXACT_POINTS, PLAN_SAMPLE = 1_000_000, 65_536


def plan(cfg: Config, design: Design | list[Axis], total: int | None = None) -> dict:
    """What ``run`` would do, without simulating: sizes, chunking, memory, an estimate of the
    time.  ``total``: the points of the whole design where ``design`` is a sample of it (a
    sampled design's plan need not draw every sample); its counts are scaled up."""
    compile_cache.configure(cfg.sim.compile_cache)  # where its programs would be found
    design = as_design(design)
    n, scale, part = design.n_points, 1.0, design
    if total is not None and total > n:
        n, scale = total, total / design.n_points
    elif n > PLAN_EXACT_POINTS:
        pick = np.sort(np.random.default_rng(0).integers(0, n, PLAN_SAMPLE))
        part, scale = Design(design.axes, design.rows(pick), design.sampled), n / PLAN_SAMPLE
    with precision(cfg):
        dtype = dtype_of(cfg)
        groups = make_groups(cfg, part, dtype)
        call_mb = max(g.width * model_bytes(g, dtype) for g in groups) / 2**20
        cold = [g for g in groups if g.cfg.backend != "native" and not _is_cached(g, part, dtype)]
    steps = int(round(scale * sum(int(g.n_steps.sum()) for g in groups)))
    lanes = int(
        round(scale * sum(lane_steps(g, g.chunk(c)) for g in groups for c in range(g.n_chunks)))
    )
    chunks = sum(math.ceil(len(g.points) * scale / g.size) for g in groups)
    rate, compile_s, source = rates.lookup(
        jax.default_backend(),
        jax.local_devices()[0].device_kind,
        max(g.width for g in groups),
        cfg.backend,
    )
    cold_s, cold_source = rates.cold_compile(
        jax.default_backend(), jax.local_devices()[0].device_kind, cfg.backend
    )
    estimate = len(cold) * cold_s + (len(groups) - len(cold)) * compile_s + lanes / rate
    if cold:
        source += (
            f"; {len(cold)} program(s) not in the compile cache: a cold compile each "
            f"({cold_source})"
        )
    if cfg.derivatives:
        estimate += DERIVATIVE_COMPILE_S + TANGENT_COST * len(cfg.derivatives) * lanes / rate
        source += (
            f"; derivatives: {TANGENT_COST:g} runs a tangent + {DERIVATIVE_COMPILE_S:.0f} s "
            "compile, "
            "a rule of thumb"
        )
    if scale != 1.0:
        source += f"; counts from {design.n_points if total else PLAN_SAMPLE:,} sampled points"
    return {
        "points": n,
        "compiled_groups": len(groups),
        "models": sum(len(g.models) for g in groups),
        "chunk_size": max(g.size for g in groups),
        "call_width": max(g.width for g in groups),
        "chunks": chunks,
        "call_memory_mb": call_mb,
        "result_memory_mb": n * point_bytes(len(design.axes), design.sampled) / 2**20,
        "env_steps_max": steps,
        "lane_steps": lanes,
        "estimate_s": estimate,
        "estimate_source": source,
        "sampled": scale != 1.0,  # counts scaled up from PLAN_SAMPLE points
    }


def chunk_plan(groups: list[Group]) -> list[list[int]]:
    """[points, chunk length] per group: what a resumed run must match."""
    return [[len(g.points), g.size] for g in groups]


def run(
    cfg: Config,
    design: Design | list[Axis],
    quiet: bool = False,
    store=None,
    gather: bool = True,
    chunks_elsewhere=None,
) -> tuple[dict[str, np.ndarray], RunInfo]:
    """Simulate every point of ``design``; return flat per-point results (design order) and timings.

    With a :class:`wr_jax.engine.store.ChunkStore`, every finished chunk is saved before the next
    starts and chunks it already holds are read back instead of simulated.  ``gather=False`` (with a
    store): nothing is gathered in memory and the results are {}; the caller reads the store
    (``results.write_streamed``).  ``chunks_elsewhere(cfg, design, groups, todo, store, info,
    progress)`` runs the chunks ``todo`` instead, each saved into the store by whoever ran it
    (a Dask cluster's workers: ``wr_jax.engine.cluster.on``); they are read back from there.
    """
    compile_cache.configure(cfg.sim.compile_cache)
    devices.check()
    if chunks_elsewhere is not None and store is None:
        raise config_mod.ConfigError(
            "a run on a Dask cluster needs an output directory its workers share (--out / out=)"
        )
    with precision(cfg):
        flat, info = _run(
            cfg, as_design(design), quiet, store, gather or store is None, chunks_elsewhere
        )
    if info.env_steps and not info.workers:  # this machine's own rate
        rates.record(
            info.platform,
            info.device_kind,
            info.call_width,
            info.lane_steps_per_s,
            info.compile_s if info.compiles else None,
            info.run_s,
            cfg.backend,
            cold=info.cold_compiles > 0,
        )
    return flat, info


def _run(
    cfg: Config, design: Design, quiet: bool, store, gather: bool, chunks_elsewhere=None
) -> tuple[dict[str, np.ndarray], RunInfo]:
    dtype = dtype_of(cfg)
    n = design.n_points
    info = RunInfo(
        n_points=n,
        devices=jax.local_device_count(),
        platform=jax.default_backend(),
        device_kind=jax.local_devices()[0].device_kind,
    )
    groups = make_groups(cfg, design, dtype)
    old = store.previous_plan() if store is not None else None
    if (
        old is not None
        and cfg.sim.chunk_size == "auto"
        and [p for p, _ in old] == [len(g.points) for g in groups]
    ):
        for g, (_, size) in zip(groups, old, strict=True):
            g.size = size
    info.chunk_size = max(g.size for g in groups)
    info.call_width = max(g.width for g in groups)
    tasks = [(gi, c) for gi, g in enumerate(groups) for c in range(g.n_chunks)]
    if store is not None:
        store.open(chunk_plan(groups))
        for line in store.rejected:  # a resume's damaged or foreign chunks: computed again
            print(f"wr_jax: {line}", file=sys.stderr, flush=True)
    mine = [t for t in tasks if not (store and store.has(*t))]
    results: dict[str, np.ndarray] = {}
    # A progress bar on a terminal; plain log lines otherwise (CI logs, pipes); nothing if quiet.
    who = ""
    bar = tqdm(
        total=len(mine),
        unit="chunk",
        file=sys.stderr,
        disable=quiet or not sys.stderr.isatty(),
        ncols=100,
        desc=who.rstrip(": ") or None,
    )
    if store is not None and len(mine) < len(tasks) and not quiet:
        bar.write(
            f"resuming: {len(tasks) - len(mine)} chunk(s) already done",
            file=sys.stderr,
        )
    progress = _Progress(bar, who, len(mine), quiet)
    if chunks_elsewhere is not None:  # a Dask cluster's tasks, each chunk saved by its worker
        with contextlib.closing(bar):
            chunks_elsewhere(cfg, design, groups, mine, store, info, progress)
        mine = []  # every chunk is read back from the store below
    with contextlib.closing(bar):
        busy = sorted({gi for gi, _ in mine})
        t = time.perf_counter()  # every program compiled before any chunk simulates
        programs = _compile_groups(groups, busy, design, dtype, progress)
        if programs:
            info.compile_s += time.perf_counter() - t
            info.compiles += sum(fresh for _, _, fresh in programs.values())
            info.cold_compiles += sum(
                fresh and program.traced for _, program, fresh in programs.values()
            )
        for gi, (_, program, _) in programs.items():
            mem = program.memory_analysis()
            if mem is not None:
                used = (
                    mem.temp_size_in_bytes + mem.argument_size_in_bytes + mem.output_size_in_bytes
                )
                info.bytes_per_sim = max(info.bytes_per_sim, used / groups[gi].width)
        run = _Run(design, dtype, info, results if gather else None, store, progress)
        for gi in busy:
            stacked, program = programs.get(gi, (None, None, False))[:2]
            _run_group(run, gi, groups[gi], [c for gj, c in mine if gj == gi], stacked, program)
    simulated = set(mine)
    for gi, c in tasks:  # what a cluster's workers, or an earlier run, simulated
        if (gi, c) not in simulated:
            if gather:
                _scatter(results, n, *store.load(gi, c))
            info.chunks_loaded += 1
    return results, info


@dataclass
class _Progress:
    bar: tqdm
    who: str
    total: int
    quiet: bool
    LOG_EVERY_S = 10.0  # within a chunk, without a terminal: a line this often

    def compiling(self, size: int, optimize: str = "run") -> None:
        if not self.quiet:  # the first minute of a cold start, so it is never silent
            how = " (optimised for compile time)" if optimize == "compile" else ""
            self.bar.write(
                f"{self.who}compiling a batch of {size} simulations{how} ...", file=sys.stderr
            )

    def compiled(self, size: int, seconds: float) -> None:
        if not self.quiet:
            self.bar.write(
                f"{self.who}compiled a batch of {size} in {seconds:.1f} s", file=sys.stderr
            )

    def within(self, chunk: int, total_steps: int, runs: int):
        """The callback of one chunk's segments: its steps so far on the bar (or a log line every
        ``LOG_EVERY_S`` seconds without a terminal)."""
        start = last = time.perf_counter()

        def on_segment(steps: int, going: int) -> None:
            nonlocal last
            # The padding repeats the chunk's last run, whose horizon is its shortest: while it is
            # going, every run is (exact unless a run stops early before it).
            going = min(going, runs)
            where = (
                f"chunk {chunk}/{self.total}: step {min(steps, total_steps)}/{total_steps}, "
                f"{going} of {runs} going"
            )
            if not self.bar.disable:
                self.bar.set_postfix_str(where)
            elif not self.quiet and going and time.perf_counter() - last >= self.LOG_EVERY_S:
                last = time.perf_counter()
                print(f"{self.who}{where} ({last - start:.0f} s)", file=sys.stderr, flush=True)

        return on_segment

    def chunk_done(self, info: RunInfo, runs: int, steps: int, elapsed: float) -> None:
        self.bar.update(1)
        self.bar.set_postfix_str(f"{info.env_steps / info.run_s:,.0f} env-steps/s")
        if self.bar.disable and not self.quiet:
            eta = info.run_s / info.chunks * (self.total - info.chunks)
            print(
                f"{self.who}chunk {info.chunks}/{self.total}: {runs} runs in {elapsed:.1f} s, "
                f"{steps / elapsed:,.0f} env-steps/s, ETA {eta:.0f} s",
                file=sys.stderr,
                flush=True,
            )


def _calls(g: Group, pos: np.ndarray) -> list[np.ndarray]:
    """Positions ``pos`` cut into calls of the group's program, the last padded with copies of its
    last point to the call's width (one compiled shape for every call of every chunk)."""
    n = -(-len(pos) // g.width) * g.width
    rows = np.concatenate([pos, np.repeat(pos[-1:], n - len(pos))])
    return np.split(rows, n // g.width)


def _device_args(g: Group, design: Design, rows: np.ndarray, dtype, stacked):
    # Cast on the host and put once (an eager cast of a device array compiles a program per shape).
    p_chunk = jax.tree.map(lambda x: np.asarray(x, dtype), group_params(g, design, rows))
    slots = np.asarray(g.slots[rows], jax.dtypes.canonicalize_dtype(np.int64))
    return batch.place(stacked, p_chunk, slots)


def compile_threads(n_programs: int) -> int:
    """Threads that compile ``n_programs`` side by side: one per core the process may use.

    XLA's compile of one batch program keeps about one core busy (1.1 cores measured on the 2-core
    CPU) and its tracing, in Python, holds the interpreter: a second thread traces the next
    program while the first compiles.
    """
    return max(
        1,
        min(
            n_programs,
            len(os.sched_getaffinity(0))
            if hasattr(os, "sched_getaffinity")
            else os.cpu_count() or 1,
        ),
    )


def _compile_groups(
    groups: list[Group], which: list[int], design: Design, dtype, progress: _Progress
) -> dict:
    """{group: (stacked models, program, freshly compiled?)} of the JAX groups among ``which``,
    compiled in ``compile_threads`` threads (each under its group's precision: JAX's config
    contexts are per thread)."""
    todo = [gi for gi in which if groups[gi].cfg.backend != "native"]

    def one(gi):
        with precision(groups[gi].cfg):
            return _compile_group(groups[gi], design, dtype, progress)

    workers = compile_threads(len(todo))
    if workers == 1:
        return {gi: one(gi) for gi in todo}
    # A KeyboardInterrupt (the library's Ctrl-C) cancels the compiles not yet started.
    pool = ThreadPoolExecutor(workers, thread_name_prefix="wr_jax-compile")
    try:
        return dict(zip(todo, pool.map(one, todo), strict=True))
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def compile_programs(cfg: Config, design: Design | list[Axis]) -> int:
    """Compile (or read from the cache) every batch program a run of ``design`` needs, without
    simulating; returns how many were compiled afresh.  A later ``run`` in this process finds
    them compiled: a caller with several studies compiles them side by side first (the report)."""
    compile_cache.configure(cfg.sim.compile_cache)
    devices.check()
    design = as_design(design)
    with precision(cfg):
        dtype = dtype_of(cfg)
        groups = make_groups(cfg, design, dtype)
        programs = _compile_groups(
            groups, list(range(len(groups))), design, dtype, quiet_progress()
        )
    return sum(fresh for _, _, fresh in programs.values())


def quiet_progress() -> _Progress:
    """Progress that says nothing (a compile ahead, a cluster's worker)."""
    return _Progress(tqdm(disable=True), "", 0, True)


def _compile_group(g: Group, design: Design, dtype, progress: _Progress):
    """(stacked models, compiled program, freshly compiled?) of a JAX group; its shapes are its
    chunks' (``_compile_groups`` runs several side by side)."""
    t = time.perf_counter()
    varying, args = _program_args(g, design, dtype)
    stacked = args[0]
    program, fresh = batch.compiled(
        g.static,
        varying,
        *args,
        optimize=g.optimize,
        before_compile=lambda: progress.compiling(g.width, g.optimize),
    )
    if fresh:
        progress.compiled(g.width, time.perf_counter() - t)
    return stacked, program, fresh


def _program_args(g: Group, design: Design, dtype) -> tuple:
    """(varying model leaves, a chunk's arguments on the device): what a group's program is shaped
    by."""
    stacked, varying = batch.stack_models([batch.cast(m, dtype) for m in g.models])
    return varying, _device_args(g, design, _calls(g, g.chunk(0))[0], dtype, stacked)


def _is_cached(g: Group, design: Design, dtype) -> bool:
    varying, args = _program_args(g, design, dtype)
    return batch.is_cached(g.static, varying, *args)


@dataclass
class _Run:
    """What every chunk of one engine run shares: its design and dtype, and where results go."""

    design: Design
    dtype: Any
    info: RunInfo  # counts and timings, updated chunk by chunk
    results: dict | None  # every point's results, gathered here (None: not gathered)
    store: Any  # the ChunkStore each chunk is saved to before the next starts, or None
    progress: _Progress


def simulate_chunk(g: Group, design: Design, dtype, pos: np.ndarray, stacked, program, run=None):
    """The results of the points at ``pos`` of group ``g`` (one chunk), with the group's model
    values: C MuJoCo's where ``program`` is None (native), else the program's calls one after the
    other (``run``: the engine run whose progress each call's segments report)."""
    if program is None:
        out = native.run_chunk(
            [g.mj_models[i] for i in g.slots[pos]],
            group_params(g, design, pos),
            g.static,
            int(g.n_steps[pos].max()),
            dtype,
        )
    else:
        out = _run_calls(g, design, dtype, pos, stacked, program, run)
    out = {k: np.asarray(v)[: len(pos)] for k, v in out.items()}
    out.update({k: v[g.slots[pos]] for k, v in g.slot_values.items()})
    return out


def _run_group(run: _Run, gi: int, g: Group, todo: list[int], stacked, program) -> None:
    """Simulate chunks ``todo`` of group ``gi`` with its stacked models and compiled ``program``
    (both None on native), storing and scattering each as it finishes."""
    design, dtype, info, progress = run.design, run.dtype, run.info, run.progress
    for c in todo:
        pos = g.chunk(c)
        t = time.perf_counter()
        out = simulate_chunk(g, design, dtype, pos, stacked, program, run)
        elapsed = time.perf_counter() - t
        if (
            run.store is not None
        ):  # on disk before the next chunk starts: a kill loses at most this one
            run.store.save(gi, c, g.points[pos], out)
        info.run_s += elapsed
        steps_done = int(out["steps"].sum())
        info.env_steps += steps_done
        info.lane_steps += lane_steps(g, pos)
        info.chunks += 1
        if run.results is not None:
            _scatter(run.results, design.n_points, g.points[pos], out)
        progress.chunk_done(info, len(pos), steps_done, elapsed)


def _run_calls(g: Group, design: Design, dtype, pos: np.ndarray, stacked, program, run) -> dict:
    """The results of the points at ``pos`` (one chunk), simulated in calls of the program, one
    after the other (each call's arguments put on the devices as it starts)."""
    outs = []
    for rows in _calls(g, pos):
        args = _device_args(g, design, rows, dtype, stacked)
        on_segment = (
            None
            if run is None
            else run.progress.within(
                run.info.chunks + 1, int(g.n_steps[rows].max()), len(np.unique(rows))
            )
        )
        outs.append(jax.device_get(program(*args, on_segment=on_segment)))
    return {k: np.concatenate([o[k] for o in outs]) for k in outs[0]}


def lane_steps(g: Group, pos: np.ndarray) -> int:
    """Steps the devices take for the points at ``pos``: each call steps its whole width until
    its longest run ends (C MuJoCo, with no calls, steps each point in lock step to the longest)."""
    if g.cfg.backend == "native":
        return len(pos) * int(g.n_steps[pos].max())
    return sum(g.width * int(g.n_steps[rows].max()) for rows in _calls(g, pos))


def _scatter(results: dict, n: int, points: np.ndarray, out: dict) -> None:
    for k, v in out.items():
        if k not in results:
            results[k] = np.empty((n, *v.shape[1:]), v.dtype)
        results[k][points] = v
