"""Batched execution of a grid: group by compiled shape, stack models, vmap, chunk, time.

Grid points that differ only in traced numbers (frequency, height, footpad, water and control
constants, gait phase) share one model.  Points whose model parameters differ (e.g.
``robot.inertia.roll``) get one compiled MjModel each; their MJX models are stacked along the
batch axis where they differ, so a batch mixes them without recompiling.  Only settings that
change array shapes or the program (time step, strip count, solver, integrator, precision)
split the grid into separately compiled groups.
"""

from __future__ import annotations

import itertools
import json
import math
import sys
import time
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx
from tqdm import tqdm

from . import config as config_mod
from . import native
from .config import Config
from .grid import Axis, index_grid
from .model import compile_model, links_of
from .model import reach as model_reach
from .rollout import EXPERIMENTS, RunParams, Static, simulate, trajectory

DEFAULT_CHUNK = {"cpu": 256, "gpu": 32768, "tpu": 8192}


def chunk_size(cfg: Config) -> int:
    """Simulations per compiled batch: the config's, or a per-platform default.

    On the 2-core CPU, batches of >= 512 were seen to stall (shared/MODEL.md); 256 gave the best
    throughput measured there.  On an H200 throughput grows to ~32k and then flattens
    (benchmarks/README.md); smaller grids are split evenly, so they are not padded to it.
    """
    if cfg.sim.chunk_size != "auto":
        return int(cfg.sim.chunk_size)
    return DEFAULT_CHUNK.get(jax.default_backend(), 128)


def _chunk_len(cfg: Config, n_points: int) -> int:
    """Batch length of a group.

    An explicit ``sim.chunk_size`` is kept even for a small grid (padded), so a point's result
    does not depend on how many others share its run.  'auto' splits the grid into equal chunks
    no larger than the platform's size (270 points on CPU: 2 x 135, not 256 + 14 padded to 256).
    """
    n_dev = jax.local_device_count()  # a sharded batch splits evenly over the local devices
    if cfg.sim.chunk_size != "auto":
        return math.ceil(chunk_size(cfg) / n_dev) * n_dev
    size = math.ceil(n_points / math.ceil(n_points / chunk_size(cfg)))
    return math.ceil(size / n_dev) * n_dev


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
    """Grid points that run under one compiled program."""

    cfg: Config  # of the group's first member (static settings are shared)
    static: Static
    models: list  # MJX models of the group's distinct model configs
    mj_models: list = field(default_factory=list)  # the same, compiled by C MuJoCo
    points: list = field(default_factory=list)  # grid point indices
    model_of_point: list = field(default_factory=list)
    params: list = field(default_factory=list)  # RunParams per distinct config (numpy)


@dataclass
class RunInfo:
    n_points: int = 0
    env_steps: int = 0
    compile_s: float = 0.0
    run_s: float = 0.0
    chunks: int = 0
    chunk_size: int = 0
    platform: str = ""
    device_kind: str = ""

    @property
    def env_steps_per_s(self) -> float:
        return self.env_steps / self.run_s if self.run_s > 0 else float("nan")


def _groups(cfg: Config, ax: list[Axis], idx: np.ndarray) -> list[Group]:
    run_pos = {a.key: i for i, a in enumerate(ax) if a.is_run}
    cfg_axes = [i for i, a in enumerate(ax) if not a.is_run]
    groups: dict[str, Group] = {}
    combos = list(itertools.product(*[range(len(ax[i].values)) for i in cfg_axes]))
    for combo in combos:
        overrides = {ax[i].key: ax[i].values[j] for i, j in zip(cfg_axes, combo, strict=True)}
        c = config_mod.with_overrides(cfg, overrides)
        key = _static_key(c)
        mj, lay = compile_model(c)
        m = mjx.put_model(mj)
        if key not in groups:
            st = Static(lay, links_of(c), c.water.n_strips, c.control.feedforward, c.sim.integrator,
                        c.sim.exact_loops, c.experiment)
            groups[key] = Group(c, st, [])
        g = groups[key]
        g.models.append(m)
        g.mj_models.append(mj)
        slot = len(g.models) - 1
        pts = np.nonzero(np.all(idx[:, cfg_axes] == np.array(combo, dtype=idx.dtype), axis=1))[0]

        def run_value(key_, default, pts=pts):
            i = run_pos.get(key_)
            return [default] * len(pts) if i is None else [ax[i].values[j] for j in idx[pts, i]]

        p = run_params(c, run_value("run.frequency", c.run.frequency), run_value("run.height", c.run.height),
                       run_value("run.footpad", c.run.footpad), run_value("run.velocity", c.run.velocity),
                       run_value("run.roll", c.run.roll))
        g.params.append(p)
        g.points.extend(pts.tolist())
        g.model_of_point.extend([slot] * len(pts))
    return list(groups.values())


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


def plan(cfg: Config, ax: list[Axis]) -> dict:
    """What ``run`` would do, without simulating: sizes, chunking, an estimate of the time."""
    idx = index_grid(ax)
    groups = _groups(cfg, ax, idx)
    chunks, steps = 0, 0
    for g in groups:
        params = jax.tree.map(lambda *cols: np.concatenate(cols), *g.params)
        n_steps = np.ceil(EXPERIMENTS[g.cfg.experiment].horizon(params) / g.cfg.sim.timestep)
        chunks += math.ceil(len(g.points) / _chunk_len(g.cfg, len(g.points)))
        steps += int(n_steps.sum())
    return {
        "points": len(idx),
        "compiled_groups": len(groups),
        "models": sum(len(g.models) for g in groups),
        "chunk_size": chunk_size(cfg),
        "chunks": chunks,
        "env_steps_max": steps,
        "estimate_s": len(groups) * CPU_COMPILE_S + steps / CPU_ENV_STEPS_PER_S,
    }


def run(cfg: Config, ax: list[Axis], quiet: bool = False) -> tuple[dict[str, np.ndarray], RunInfo]:
    """Simulate every grid point; return flat per-point results (grid C order) and timings."""
    dtype = _dtype(cfg)
    idx = index_grid(ax)
    n = len(idx)
    info = RunInfo(n_points=n, platform=jax.default_backend(), device_kind=jax.devices()[0].device_kind)
    results: dict[str, np.ndarray] = {}
    groups = _groups(cfg, ax, idx)
    total = sum(math.ceil(len(g.points) / _chunk_len(g.cfg, len(g.points))) for g in groups)
    # A progress bar on a terminal; plain log lines otherwise (CI logs, pipes); nothing if quiet.
    bar = tqdm(total=total, unit="chunk", file=sys.stderr, disable=quiet or not sys.stderr.isatty(), ncols=100)
    for g in groups:
        stacked, varying = stack_models([_cast(m, dtype) for m in g.models])
        params = jax.tree.map(lambda *cols: np.concatenate(cols), *g.params)
        points = np.asarray(g.points)
        slots = np.asarray(g.model_of_point)
        dt = g.cfg.sim.timestep
        n_steps = np.ceil(EXPERIMENTS[g.cfg.experiment].horizon(params) / dt - 1e-6).astype(np.int64)
        order = np.argsort(-n_steps, kind="stable")  # similar horizons share a chunk
        size = _chunk_len(g.cfg, len(order))
        info.chunk_size = size
        n_chunks = math.ceil(len(order) / size)

        compiled = None
        for c in range(n_chunks):
            sel = order[c * size:(c + 1) * size]
            # Pad the last chunk with copies of its last point: one compiled shape for all chunks.
            rows = np.concatenate([sel, np.repeat(sel[-1:], size - len(sel))])
            if g.cfg.backend == "native":
                t = time.perf_counter()
                p_chunk = jax.tree.map(lambda x, rows=rows: np.asarray(x[rows]), params)
                out = native.run_chunk([g.mj_models[i] for i in slots[rows]], p_chunk, g.static,
                                       int(n_steps[sel].max()), dtype)
            else:
                p_chunk = jax.tree.map(lambda x, rows=rows: jnp.asarray(x[rows], dtype), params)
                stacked, p_chunk, s_chunk = _place(stacked, p_chunk, jnp.asarray(slots[rows]))
                if compiled is None:
                    t = time.perf_counter()
                    compiled, fresh = _compiled(g.static, varying, stacked, p_chunk, s_chunk)
                    info.compile_s += time.perf_counter() - t
                    if fresh and not quiet:
                        bar.write(f"compiled a batch of {size} in {time.perf_counter() - t:.1f} s", file=sys.stderr)
                t = time.perf_counter()
                out = jax.block_until_ready(compiled(stacked, p_chunk, s_chunk))
            elapsed = time.perf_counter() - t
            info.run_s += elapsed
            steps_done = int(np.asarray(out["steps"])[: len(sel)].sum())
            info.env_steps += steps_done
            info.chunks += 1
            for k, v in out.items():
                v = np.asarray(v)[: len(sel)]
                if k not in results:
                    results[k] = np.empty((n, *v.shape[1:]), v.dtype)
                results[k][points[sel]] = v
            bar.update(1)
            bar.set_postfix_str(f"{info.env_steps / info.run_s:,.0f} env-steps/s")
            if bar.disable:
                eta = info.run_s / info.chunks * (total - info.chunks)
                _log(f"chunk {info.chunks}/{total}: {len(sel)} runs in {elapsed:.1f} s, "
                     f"{steps_done / elapsed:,.0f} env-steps/s, ETA {eta:.0f} s", quiet)
    bar.close()
    return results, info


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
        m = _cast(mjx.put_model(mj), dtype)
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
