"""Batched execution of a grid: group by compiled shape, stack models, vmap, chunk, time.

Grid points that differ only in traced numbers (frequency, height, footpad, water and control
constants, gait phase) share one model.  Points whose model parameters differ (e.g.
``robot.inertia.roll``) get one compiled MjModel each; their MJX models are stacked along the
batch axis where they differ, so a batch mixes them without recompiling.  Only settings that
change array shapes or the program (time step, strip count, solver, integrator, precision)
split the grid into separately compiled groups.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np
from jax.experimental import multihost_utils
from mujoco import mjx
from tqdm import tqdm

from . import config as config_mod
from . import native
from .chunking import chunk_len, sim_bytes
from .config import Config
from .grid import Axis, Design, as_design
from .model import compile_model, links_of
from .model import reach as model_reach
from .rollout import EXPERIMENTS, RunParams, Static, simulate, trajectory

# Each distinct model config is compiled by C MuJoCo and stacked; more than this is a mistake
# (e.g. sampling a continuous model setting): sample such an axis from a list of values.
MAX_MODELS = 4096


def _dtype(cfg: Config):
    if cfg.sim.precision == "float64":
        jax.config.update("jax_enable_x64", True)
        return jnp.float64
    return jnp.float32


def run_params(cfg: Config, frequency, height, footpad, velocity=None, roll=None) -> RunParams:
    """RunParams (numpy, float64) of points sharing ``cfg`` at the given run-axis values."""
    frequency = np.asarray(frequency, float)
    n = frequency.shape[0]
    full = lambda v: np.full(n, float(v))  # noqa: E731
    velocity = full(cfg.run.velocity) if velocity is None else velocity
    roll = full(cfg.run.roll) if roll is None else roll
    v = cfg.vertical
    g = cfg.gait
    phase0 = np.radians([g.initial_crank_angle, g.initial_crank_angle + g.front_rear_phase])
    ratio = np.array([cfg.water.footpads[p] for p in footpad], float)
    return RunParams(
        frequency=frequency,
        height=np.asarray(height, float),
        velocity=np.asarray(velocity, float),
        roll0=np.radians(np.asarray(roll, float)),
        pullout_ratio=ratio,
        radius=full(cfg.water.radius),
        drag_coefficient=full(cfg.water.drag_coefficient),
        density=full(cfg.water.density),
        gravity=full(cfg.water.gravity),
        phase0=np.tile(phase0, (n, 1)),
        direction=full(g.crank_direction),
        natural_frequency=full(cfg.control.natural_frequency),
        warmup_cycles=full(cfg.sim.warmup_cycles),
        average_cycles=full(cfg.sim.average_cycles),
        max_loop_gap=full(cfg.limits.max_loop_gap),
        max_tracking_error=full(cfg.limits.max_tracking_error),
        max_time=full(cfg.roll.max_time if cfg.experiment == "roll" else v.max_time),
        transient=full(cfg.roll.transient),
        capsize_angle=full(np.radians(cfg.roll.capsize_angle)),
        settle_tolerance=full(v.settle_tolerance),
        settle_cycles=full(v.settle_cycles),
        sink_height=full(v.sink_height),
        reach=full(model_reach(cfg)),
    )


def _static_key(cfg: Config) -> str:
    s = cfg.sim
    # Link lengths and the left/right phase shape the closed-form feedforward: static too.
    return json.dumps(
        [s.timestep, s.integrator, s.solver, s.iterations, s.ls_iterations, s.precision,
         cfg.water.n_strips, cfg.control.feedforward, s.exact_loops, s.chunk_size,
         cfg.robot.links.model_dump(), cfg.gait.left_right_phase]
    )


def _cast(tree, dtype):
    return jax.tree.map(lambda x: x.astype(dtype) if jnp.issubdtype(x.dtype, jnp.floating) else x, tree)


def stack_models(models: list[mjx.Model]):
    """Stack MJX models along a new axis where they differ; (stacked model, varying leaf flags)."""
    leaves = [jax.tree_util.tree_flatten(m) for m in models]
    treedef = leaves[0][1]
    if any(t != treedef for _, t in leaves[1:]):
        raise ValueError("models differ in static structure; they must be compiled separately")
    out, varying = [], []
    for i, first in enumerate(leaves[0][0]):
        column = [lv[i] for lv, _ in leaves]
        same = all(np.array_equal(np.asarray(first), np.asarray(c)) for c in column[1:])
        out.append(first if same else jnp.stack(column))
        varying.append(not same)
    return jax.tree_util.tree_unflatten(treedef, out), tuple(varying)


def select_model(stacked: mjx.Model, varying: tuple[bool, ...], slot) -> mjx.Model:
    """The model of one slot of a stacked model (``slot`` may be traced)."""
    leaves, treedef = jax.tree_util.tree_flatten(stacked)
    return jax.tree_util.tree_unflatten(treedef, [x[slot] if v else x for x, v in zip(leaves, varying, strict=True)])


@dataclass
class Group:
    """Grid points that run under one compiled program, in chunk order (longest horizon first)."""

    cfg: Config  # of the group's first member (static settings are shared)
    static: Static
    cfgs: list = field(default_factory=list)  # config of each model slot
    models: list = field(default_factory=list)  # MJX model of each slot
    mj_models: list = field(default_factory=list)  # the same, compiled by C MuJoCo
    points: np.ndarray = None  # design point indices
    slots: np.ndarray = None  # model slot of each point
    n_steps: np.ndarray = None  # steps each point needs
    size: int = 0  # chunk length

    @property
    def n_chunks(self) -> int:
        return math.ceil(len(self.points) / self.size)

    def chunk(self, c: int) -> np.ndarray:
        """Positions (into ``points``) of chunk ``c``."""
        return np.arange(c * self.size, min((c + 1) * self.size, len(self.points)))


@dataclass
class RunInfo:
    n_points: int = 0
    env_steps: int = 0  # simulated by this process in this call
    compile_s: float = 0.0
    run_s: float = 0.0
    chunks: int = 0  # computed by this process in this call
    chunks_loaded: int = 0  # read back: finished earlier (--resume) or by other processes
    chunk_size: int = 0
    bytes_per_sim: float = 0.0  # XLA's memory analysis of the compiled batch, per simulation
    processes: int = 1
    platform: str = ""
    device_kind: str = ""

    @property
    def env_steps_per_s(self) -> float:
        return self.env_steps / self.run_s if self.run_s > 0 else float("nan")


def _groups(cfg: Config, design: Design, dtype) -> list[Group]:
    """Split the design into compiled groups, each with its model slots and chunk plan."""
    ax, idx = design.axes, design.index
    cfg_cols = [i for i, a in enumerate(ax) if not a.is_run]
    if cfg_cols:  # one model config per distinct combination that occurs (grid or samples)
        combos, inverse = np.unique(idx[:, cfg_cols], axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
    else:
        combos, inverse = np.zeros((1, 0), np.int64), np.zeros(len(idx), np.int64)
    if len(combos) > MAX_MODELS:
        names = ", ".join(ax[i].name for i in cfg_cols)
        raise config_mod.ConfigError(
            f"sweep: {len(combos):,} distinct model settings ({names}), more than {MAX_MODELS:,}; each builds "
            "its own MuJoCo model: sample such an axis from a list of values"
        )
    members = np.split(np.argsort(inverse, kind="stable"), np.cumsum(np.bincount(inverse))[:-1])
    groups: dict[str, Group] = {}
    parts: dict[str, tuple[list, list]] = {}
    for combo, pts in zip(combos, members, strict=True):
        c = config_mod.with_overrides(cfg, {ax[i].key: ax[i].values[j] for i, j in zip(cfg_cols, combo, strict=True)})
        key = _static_key(c)
        mj, lay = compile_model(c)
        if key not in groups:
            st = Static(lay, links_of(c), c.water.n_strips, c.control.feedforward, c.sim.integrator,
                        c.sim.exact_loops, c.experiment)
            groups[key], parts[key] = Group(c, st), ([], [])
        g = groups[key]
        parts[key][0].append(pts)
        parts[key][1].append(np.full(len(pts), len(g.models)))
        g.cfgs.append(c)
        g.models.append(mjx.put_model(mj, device=jax.local_devices()[0]))
        g.mj_models.append(mj)
    for key, g in groups.items():
        g.points, g.slots = np.concatenate(parts[key][0]), np.concatenate(parts[key][1])
        # Steps per point, in blocks: the per-point parameters are only ever built chunk-sized.
        block = 65536
        horizon = np.concatenate([
            EXPERIMENTS[g.cfg.experiment].horizon(_params(g, design, np.arange(b, min(b + block, len(g.points)))))
            for b in range(0, len(g.points), block)])
        n_steps = np.ceil(horizon / g.cfg.sim.timestep - 1e-6).astype(np.int64)
        order = np.argsort(-n_steps, kind="stable")  # similar horizons share a chunk
        g.points, g.slots, g.n_steps = g.points[order], g.slots[order], n_steps[order]
        g.size = chunk_len(g.cfg, len(g.points), sim_bytes(g.models[0], dtype))
    return list(groups.values())


def _params(g: Group, design: Design, pos: np.ndarray) -> RunParams:
    """RunParams (numpy) of the points at positions ``pos`` of a group."""
    col = {a.key: i for i, a in enumerate(design.axes) if a.is_run}
    pts, slots = g.points[pos], g.slots[pos]
    out = None
    for s in np.unique(slots):
        here = np.nonzero(slots == s)[0]
        c = g.cfgs[s]

        def value(key, default, here=here):
            i = col.get(key)
            if i is None:
                return [default] * len(here)
            return design.arrays[i][design.index[pts[here], i]]

        r = c.run
        p = run_params(c, value("run.frequency", r.frequency), value("run.height", r.height),
                       value("run.footpad", r.footpad), value("run.velocity", r.velocity), value("run.roll", r.roll))
        if out is None:
            out = jax.tree.map(lambda x: np.empty((len(pos), *x.shape[1:]), x.dtype), p)
        for dst, src in zip(jax.tree_util.tree_leaves(out), jax.tree_util.tree_leaves(p), strict=True):
            dst[here] = src
    return out


_COMPILED: dict = {}


def _batched_simulate(static: Static, varying: tuple[bool, ...]):
    """jit(vmap(simulate)); with several local devices the batch axis is sharded over a 1-D mesh."""

    def one(m, p, slot):
        return simulate(select_model(m, varying, slot), p, static)

    if jax.local_device_count() == 1:
        return jax.jit(jax.vmap(one, in_axes=(None, 0, 0)))
    whole, batch = _shardings()
    return jax.jit(jax.vmap(one, in_axes=(None, 0, 0)), in_shardings=(whole, batch, batch), out_shardings=batch)


def _shardings():
    """(replicated, batch-sharded) placements over a 1-D mesh of all local devices."""
    mesh = jax.sharding.Mesh(np.array(jax.local_devices()), ("batch",))
    return (jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec()),
            jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("batch")))


def _place(stacked, p_chunk, s_chunk):
    """Put a chunk's arguments where the sharded program expects them (no-op on one device)."""
    if jax.local_device_count() == 1:
        return stacked, p_chunk, s_chunk
    whole, batch = _shardings()
    return jax.device_put(stacked, whole), jax.device_put(p_chunk, batch), jax.device_put(s_chunk, batch)


def _compiled(static: Static, varying, *args):
    """Ahead-of-time compiled batch program, cached by everything that shapes it."""
    shapes = tuple((x.shape, str(x.dtype)) for x in jax.tree_util.tree_leaves(args))
    key = (static, varying, jax.tree_util.tree_structure(args), shapes)
    if key not in _COMPILED:
        _COMPILED[key] = _batched_simulate(static, varying).lower(*args).compile()
        return _COMPILED[key], True
    return _COMPILED[key], False


def _log(msg: str, quiet: bool):
    if not quiet:
        print(msg, file=sys.stderr, flush=True)


# Measured on the 2-core CPU (benchmarks/): used only for --dry-run's estimate.
CPU_ENV_STEPS_PER_S, CPU_COMPILE_S = 25_000.0, 20.0
RESULT_BYTES_PER_POINT = 96  # the fixed experiment's statistics (float32); the others fewer


def plan(cfg: Config, design: Design | list[Axis]) -> dict:
    """What ``run`` would do, without simulating: sizes, chunking, memory, an estimate of the time."""
    design = as_design(design)
    groups = _groups(cfg, design, _dtype(cfg))
    steps = sum(int(g.n_steps.sum()) for g in groups)
    return {
        "points": design.n_points,
        "compiled_groups": len(groups),
        "models": sum(len(g.models) for g in groups),
        "chunk_size": max(g.size for g in groups),
        "chunks": sum(g.n_chunks for g in groups),
        "chunk_memory_mb": max(g.size * sim_bytes(g.models[0], _dtype(cfg)) for g in groups) / 2**20,
        "result_memory_mb": design.n_points * RESULT_BYTES_PER_POINT / 2**20,
        "env_steps_max": steps,
        "estimate_s": len(groups) * CPU_COMPILE_S + steps / CPU_ENV_STEPS_PER_S,
    }


def chunk_plan(groups: list[Group]) -> list[list[int]]:
    """[points, chunk length] per group: what a resumed run must match."""
    return [[len(g.points), g.size] for g in groups]


def run(cfg: Config, design: Design | list[Axis], quiet: bool = False,
        store=None) -> tuple[dict[str, np.ndarray], RunInfo]:
    """Simulate every point of ``design``; return flat per-point results (design order) and timings.

    With a :class:`wr_jax.store.ChunkStore`, every finished chunk is saved before the next
    starts and chunks it already holds are read back instead of simulated.  Under
    ``jax.distributed`` each process simulates every P-th chunk; all then read the others'
    chunks from the shared store, so each returns the whole result.
    """
    design = as_design(design)
    dtype = _dtype(cfg)
    n, pid, nproc = design.n_points, jax.process_index(), jax.process_count()
    if nproc > 1 and store is None:
        raise config_mod.ConfigError(
            f"a run over {nproc} processes needs an output directory all of them share (--out / out=)")
    info = RunInfo(n_points=n, processes=nproc, platform=jax.default_backend(),
                   device_kind=jax.local_devices()[0].device_kind)
    groups = _groups(cfg, design, dtype)
    info.chunk_size = max(g.size for g in groups)
    tasks = [(gi, c) for gi, g in enumerate(groups) for c in range(g.n_chunks)]
    if store is not None:
        store.open(chunk_plan(groups))
    mine = [t for k, t in enumerate(tasks) if k % nproc == pid and not (store and store.has(*t))]
    results: dict[str, np.ndarray] = {}
    # A progress bar on a terminal; plain log lines otherwise (CI logs, pipes); nothing if quiet.
    who = f"process {pid}/{nproc}: " if nproc > 1 else ""
    bar = tqdm(total=len(mine), unit="chunk", file=sys.stderr, disable=quiet or not sys.stderr.isatty(),
               ncols=100, desc=who.rstrip(": ") or None)
    if store is not None and len(mine) < len(tasks[pid::nproc]) and not quiet:
        bar.write(f"{who}resuming: {len(tasks[pid::nproc]) - len(mine)} chunk(s) already done", file=sys.stderr)
    for gi, g in enumerate(groups):
        todo = [c for gj, c in mine if gj == gi]
        if todo:
            _run_group(gi, g, design, todo, dtype, info, results, store, bar, who, len(mine), quiet)
    bar.close()
    if nproc > 1:
        multihost_utils.sync_global_devices("wr_jax: every chunk is stored")
    simulated = set(mine)
    for gi, c in tasks:  # what other processes, or an earlier run, simulated
        if (gi, c) not in simulated:
            _scatter(results, n, *store.load(gi, c))
            info.chunks_loaded += 1
    return results, info


def _run_group(gi: int, g: Group, design: Design, todo: list[int], dtype, info: RunInfo, results: dict, store,
               bar, who: str, total: int, quiet: bool) -> None:
    """Simulate chunks ``todo`` of one group, storing and scattering each as it finishes."""
    stacked, varying = stack_models([_cast(m, dtype) for m in g.models])
    compiled = None
    for c in todo:
        pos = g.chunk(c)
        # Pad the last chunk with copies of its last point: one compiled shape for all chunks.
        rows = np.concatenate([pos, np.repeat(pos[-1:], g.size - len(pos))])
        params = _params(g, design, rows)
        if g.cfg.backend == "native":
            t = time.perf_counter()
            out = native.run_chunk([g.mj_models[i] for i in g.slots[rows]], params, g.static,
                                   int(g.n_steps[pos].max()), dtype)
        else:
            p_chunk = jax.tree.map(lambda x: jnp.asarray(x, dtype), params)
            stacked, p_chunk, s_chunk = _place(stacked, p_chunk, jnp.asarray(g.slots[rows]))
            if compiled is None:
                t = time.perf_counter()
                compiled, fresh = _compiled(g.static, varying, stacked, p_chunk, s_chunk)
                info.compile_s += time.perf_counter() - t
                mem = compiled.memory_analysis()
                if mem is not None:
                    used = mem.temp_size_in_bytes + mem.argument_size_in_bytes + mem.output_size_in_bytes
                    info.bytes_per_sim = max(info.bytes_per_sim, used / g.size)
                if fresh and not quiet:
                    bar.write(f"{who}compiled a batch of {g.size} in {time.perf_counter() - t:.1f} s", file=sys.stderr)
            t = time.perf_counter()
            out = jax.block_until_ready(compiled(stacked, p_chunk, s_chunk))
        elapsed = time.perf_counter() - t
        out = {k: np.asarray(v)[: len(pos)] for k, v in out.items()}
        if store is not None:  # on disk before the next chunk starts: a kill loses at most this one
            store.save(gi, c, g.points[pos], out)
        info.run_s += elapsed
        steps_done = int(out["steps"].sum())
        info.env_steps += steps_done
        info.chunks += 1
        _scatter(results, design.n_points, g.points[pos], out)
        bar.update(1)
        bar.set_postfix_str(f"{info.env_steps / info.run_s:,.0f} env-steps/s")
        if bar.disable:
            eta = info.run_s / info.chunks * (total - info.chunks)
            _log(f"{who}chunk {info.chunks}/{total}: {len(pos)} runs in {elapsed:.1f} s, "
                 f"{steps_done / elapsed:,.0f} env-steps/s, ETA {eta:.0f} s", quiet)


def _scatter(results: dict, n: int, points: np.ndarray, out: dict) -> None:
    for k, v in out.items():
        if k not in results:
            results[k] = np.empty((n, *v.shape[1:]), v.dtype)
        results[k][points] = v


_TRAJECTORY: dict = {}


def trajectories(cfg: Config, cases: list[dict]) -> dict[str, np.ndarray]:
    """Per-step COM height, roll angle and total lift of a few runs (figures; not the sweep path).

    Each case sets any sweepable keys (``frequency``, ``height``, ``robot.inertia.roll`` ...);
    the rest come from ``cfg``.  Arrays have shape (n_cases, n_steps), with the time axis.
    """
    runs = []
    for i, case in enumerate(cases):
        try:
            runs.append(config_mod.with_overrides(cfg, dict(case)))
        except config_mod.ConfigError as err:
            raise config_mod.ConfigError(f"{cfg.experiment}.trajectories[{i}]: {err}") from None
    dtype = _dtype(cfg)
    horizon = max(float(EXPERIMENTS[c.experiment].horizon(run_params(c, [c.run.frequency], [0], [c.run.footpad]))[0])
                  for c in runs)
    n_steps = int(np.ceil(horizon / cfg.sim.timestep))
    height, roll, lift = [], [], []
    for c in runs:
        mj, lay = compile_model(c)
        m = _cast(mjx.put_model(mj, device=jax.local_devices()[0]), dtype)
        static = Static(lay, links_of(c), c.water.n_strips, c.control.feedforward, c.sim.integrator,
                        c.sim.exact_loops, c.experiment)
        r = c.run
        p = run_params(c, [r.frequency], [r.height], [r.footpad], [r.velocity], [r.roll])
        p = jax.tree.map(lambda x: jnp.asarray(x[0], dtype), p)
        key = (static, n_steps)
        if key not in _TRAJECTORY:
            _TRAJECTORY[key] = jax.jit(lambda m, p, static=static: trajectory(m, p, static, n_steps))
        out = _TRAJECTORY[key](m, p)
        height.append(np.asarray(out.height))
        roll.append(np.asarray(out.roll_angle))
        lift.append(np.asarray(out.pad_force[..., 2].sum(-1)))
    return {
        "time": np.arange(n_steps) * cfg.sim.timestep,
        "height": np.stack(height),
        "roll": np.stack(roll),
        "lift": np.stack(lift),
        "label": np.array([", ".join(f"{k} {v}" for k, v in case.items()) for case in cases]),
    }
