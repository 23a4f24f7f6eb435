"""Batch programs: stacked models, the program (= vmap(simulate), run in segments), sharding, compiling.

Nothing here knows about configs or designs: a batch is a stacked MJX model, per-point
``RunParams`` and each point's model slot.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import Future

import jax
import jax.numpy as jnp
import numpy as np

from wr_jax.backends._mjx import mjx
from wr_jax.backends.rollout import batch_advance, batch_start
from wr_jax.engine import compile_cache
from wr_jax.physics.params import Static

_COMPILED: dict = {}  # (key, optimize) -> Future of a ChunkProgram (threads may compile side by side)
_LOCK = threading.Lock()

# XLA options for the batch program on a CPU: XLA's newer fusion emitters compile this program
# in about twice the time of the classic ones for the same run time and results equal to
# rounding (`python -m benchmarks.ab`; the measurement is in benchmarks/README.md).
CPU_COMPILER_OPTIONS = {"xla_cpu_use_fusion_emitters": False}
# ``optimize="compile"``: XLA's backend optimisation level 0.  On this CPU the quick report's batch
# programs then compiled in 64% of the time and simulated 2.4x slower (benchmarks/README.md, "time
# to a first result"): the better choice where the simulation is short (``groups.optimization``).
COMPILE_FAST_OPTIONS = {"xla_backend_optimization_level": 0}


def cast(tree, dtype):
    """Floating leaves of ``tree`` as ``dtype`` (integers and flags kept).

    Concrete leaves are cast by numpy on the host (an eager ``astype`` on a device array
    compiles a small program per shape); tracers by ``astype``.
    """

    def one(x):
        if not jnp.issubdtype(x.dtype, jnp.floating):
            return x
        return x.astype(dtype) if isinstance(x, jax.core.Tracer) else np.asarray(x, dtype)

    return jax.tree.map(one, tree)


def stack_models(models: list[mjx.Model]):
    """Stack MJX models along a new axis where they differ; (stacked model, varying leaf flags).

    The leaves come back as numpy arrays (stacked on the host); ``place`` puts them on the devices.
    """
    leaves = [jax.tree_util.tree_flatten(m) for m in models]
    treedef = leaves[0][1]
    if any(t != treedef for _, t in leaves[1:]):  # type: ignore[operator]  # PyTreeDef's stub
        raise ValueError("models differ in static structure; they must be compiled separately")
    out, varying = [], []
    for i, first in enumerate(leaves[0][0]):
        column = [lv[i] for lv, _ in leaves]
        same = all(np.array_equal(np.asarray(first), np.asarray(c)) for c in column[1:])
        out.append(np.asarray(first) if same else np.stack([np.asarray(c) for c in column]))
        varying.append(not same)
    return jax.tree_util.tree_unflatten(treedef, out), tuple(varying)


def select_model(stacked: mjx.Model, varying: tuple[bool, ...], slot) -> mjx.Model:
    """The model of one slot of a stacked model (``slot`` may be traced; an array of slots gives
    the varying leaves a leading axis of one model per slot)."""
    leaves, treedef = jax.tree_util.tree_flatten(stacked)
    return jax.tree_util.tree_unflatten(
        treedef, [x[slot] if v else x for x, v in zip(leaves, varying, strict=True)]
    )


def model_axes(stacked: mjx.Model, varying: tuple[bool, ...]):
    """vmap's ``in_axes`` for the models of a batch: 0 where the stacked model varies, else None."""
    treedef = jax.tree_util.tree_structure(stacked)
    return jax.tree_util.tree_unflatten(treedef, [0 if v else None for v in varying])


def _shardings():
    """(replicated, batch-sharded) placements over a 1-D mesh of all local devices."""
    mesh = jax.sharding.Mesh(np.array(jax.local_devices()), ("batch",))
    return (
        jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec()),
        jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("batch")),
    )


def _start(static: Static, varying: tuple[bool, ...]):
    """The loop's state at t = 0 of a chunk: (stacked models, params, slots) -> carry.

    Jitted so that it is traced once per program: for the carry's shapes (``jax.eval_shape``)
    and again inside the batch program, where JAX's trace cache returns the same jaxpr.
    """
    return jax.jit(
        lambda m, p, s: batch_start(select_model(m, varying, s), model_axes(m, varying), p, static)
    )


def _segment(static: Static, varying: tuple[bool, ...], start):
    """The batch program: (stacked models, params, slots, carry, first?, until) -> (carry, results, going).

    ``first``: start from t = 0 with ``start`` (the carry passed in is ignored); ``until``: the
    step count at which this call stops (see ``rollout.batch_advance``).
    """

    def segment(m, p, slots, carry, first, until):
        carry = jax.lax.cond(first, lambda: start(m, p, slots), lambda: carry)
        models = select_model(m, varying, slots)  # the varying leaves gathered: one model per point
        return batch_advance(models, model_axes(m, varying), p, carry, until, static)

    return segment


def place(stacked, params, slots):
    """Put a chunk's (host) arguments where the program expects them: on the device, or over
    several, the models whole and the points split."""
    if jax.local_device_count() == 1:
        return jax.device_put((stacked, params, slots), jax.local_devices()[0])
    whole, batch = _shardings()
    return (
        jax.device_put(stacked, whole),
        jax.device_put(params, batch),
        jax.device_put(slots, batch),
    )


def compiled(static: Static, varying, *args, optimize: str = "run", before_compile=None):
    """(compiled batch program (:class:`ChunkProgram`), freshly compiled?), cached by everything that shapes it.

    ``optimize``: "run" (XLA's full optimisation) or "compile" (``COMPILE_FAST_OPTIONS``).

    ``before_compile()`` is called when the program is not in this process's cache (it may still
    come from the persistent compilation cache on disk).  Safe to call from several threads: a
    program another thread is compiling is waited for, not compiled twice.
    """
    key = _key(static, varying, args)
    with _LOCK:
        mine = (key, optimize) not in _COMPILED
        if mine:
            _COMPILED[key, optimize] = Future()
        entry: Future = _COMPILED[key, optimize]
    if not mine:
        return entry.result(), False
    try:
        if before_compile is not None:
            before_compile()
        entry.set_result(_build(static, varying, args, key, optimize))
    except BaseException as err:  # forgotten, so a later call compiles again
        with _LOCK:
            del _COMPILED[key, optimize]
        entry.set_exception(err)
        raise
    return entry.result(), True


def _key(static: Static, varying, args) -> tuple:
    """Everything that shapes a batch program."""
    shapes = tuple((x.shape, str(x.dtype)) for x in jax.tree_util.tree_leaves(args))
    # The matmul precision is read at trace time (engine.precision's context): part of the key.
    return (
        static,
        varying,
        jax.tree_util.tree_structure(args),
        shapes,
        jax.local_device_count(),
        jax.config.jax_default_matmul_precision,  # type: ignore[attr-defined]  # a context flag
    )


def _name(static: Static, key: tuple) -> str | None:
    """The program's file name in the compile cache (``compile_cache.program_key``)."""
    return compile_cache.program_key(static.layout._key(), static[1:], key[1:])


def is_cached(static: Static, varying, *args) -> bool:
    """Whether the program for these arguments needs no tracing: compiled in this process, or
    exported in the compile cache (XLA's compile of it then reads JAX's cache: ~1 s, not a cold
    compile)."""
    key = _key(static, varying, args)
    with _LOCK:
        if any(k == key for k, _ in _COMPILED):
            return True
    return static.backend != "warp" and compile_cache.has_program(_name(static, key))


class ChunkProgram:
    """A compiled batch program, run in segments of steps: ``program(stacked, params, slots)``.

    Between segments the host learns how many points are still going, so a chunk shows its
    progress (``on_segment(steps so far, points going)``) and may be stopped (the callback
    raises).  Segments are sized to last about ``SEGMENT_S`` seconds.  The arithmetic does not
    depend on where the segments fall (the carry passes between them unchanged).
    """

    SEGMENT_S = 1.0
    FIRST_SEGMENT = 64  # steps
    traced = (
        False  # traced and compiled cold by this process (not read back from the compile cache)
    )

    def __init__(self, executable, carry_avals, carry_sharding=None):
        self.executable = executable
        self.carry_avals = carry_avals
        self._where = carry_sharding if carry_sharding is not None else jax.local_devices()[0]

    def _ignored_carry(self):
        """The first call's carry (ignored: ``first``), zeros put on the devices from the host:
        no program to compile (a jitted ``jnp.zeros`` was ~0.4 s of a cold compile on the CPU)."""
        return jax.device_put([np.zeros(a.shape, a.dtype) for a in self.carry_avals], self._where)

    def __call__(self, *args, on_segment=None, segment_steps: int | None = None):
        leaves = jax.tree_util.tree_leaves(args)
        carry = self._ignored_carry()
        until, steps, first = 0, segment_steps or self.FIRST_SEGMENT, True
        while True:
            until += steps
            t = time.perf_counter()
            carry, results, going = self.executable(
                *leaves, *carry, np.bool_(first), np.int32(until)
            )
            going, first = int(going), False
            if on_segment is not None:
                on_segment(until, going)
            if going == 0:
                return results
            if segment_steps is None:  # aim at SEGMENT_S a segment: progress about once a second
                rate = steps / max(time.perf_counter() - t, 1e-6)
                steps = int(np.clip(rate * self.SEGMENT_S, 8, 4 * steps))

    def __getattr__(self, name):  # memory_analysis, cost_analysis, as_text ...: the executable's
        return getattr(self.executable, name)


def _build(static: Static, varying, args, key, optimize: str) -> ChunkProgram:
    """Compile the batch program through ``jax.export`` (compile_cache's program files).

    The exported program is compiled whether it was just traced or read back, so a run with
    the cache and one without compile the same module: bit-identical results.  Over several
    local devices the program is exported with its shardings (a 1-D mesh over the batch): the
    device count is part of its name.  The exported program does not depend on ``optimize``
    (only XLA's compile of it does).  The Warp backend's program is not exported: MuJoCo Warp's
    FFI targets exist only in the process that registered them, so it is jitted and compiled here.
    """
    leaves, tree = jax.tree_util.tree_flatten(args)
    n_args = len(leaves)
    shard = _io_shardings(len(jax.tree_util.tree_leaves(args[0])), n_args)
    name = _name(static, key)

    def jitted():  # (the jitted program, its arguments' spec)
        start = _start(static, varying)
        segment = _segment(static, varying, start)
        # The carry's shapes from the start traced as the program traces it (per device where the
        # batch is split), so that JAX's trace cache gives the program this jaxpr, not a second trace.
        split = jax.sharding.PartitionSpec("batch")
        carry_of = (
            start
            if shard is None
            else _on_each_device(start, (jax.sharding.PartitionSpec(), split, split), split)
        )
        carry_leaves, carry_tree = jax.tree_util.tree_flatten(jax.eval_shape(carry_of, *args))

        def flat(*xs):
            carry = jax.tree_util.tree_unflatten(carry_tree, xs[n_args:-2])
            carry, results, going = segment(
                *jax.tree_util.tree_unflatten(tree, xs[:n_args]), carry, *xs[-2:]
            )
            return jax.tree_util.tree_leaves(carry), results, going

        spec = (*leaves, *carry_leaves, np.bool_(True), np.int32(0))
        if shard is None:
            return jax.jit(flat), spec
        ins, outs = shard[0](len(carry_leaves)), shard[1]
        return jax.jit(_per_device(flat, ins, outs), in_shardings=ins, out_shardings=outs), spec

    if not compile_cache.exportable(static):
        program, spec = jitted()
        out = ChunkProgram(
            compile_lowered(program.lower(*spec), optimize),
            spec[n_args:-2],
            None if shard is None else shard[1][0],
        )
        out.traced = True
        return out

    def export():  # traced only when the cache has no file of this name
        program, spec = jitted()
        return jax.export.export(program)(*spec)

    traced = not compile_cache.has_program(name)
    exported = compile_cache.exported_program(name, export)
    carry_avals = exported.in_avals[n_args:-2]
    program = _program(
        exported, (*leaves, *carry_avals, np.bool_(True), np.int32(0)), carry_avals, shard, optimize
    )
    program.traced = traced  # a cold compile: the rates keep its time apart from warm ones
    return program


def _per_device(flat, ins, outs):
    """``flat`` run by each local device on its share of the batch (``shard_map`` with the
    placements ``ins``/``outs``), the count of points still going summed over the devices.

    Each device's loop ends when its own points are done, with no exchange between devices
    inside it: under XLA's automatic partitioning of the vmapped loop (``jit`` with shardings)
    every step's ``any(going)`` would be an all-reduce over the devices, and a device whose
    points were done would still step them until the other's were.
    """

    def local(*xs):
        carry, results, going = flat(*xs)
        return carry, results, jax.lax.psum(going, "batch")

    return _on_each_device(local, tuple(s.spec for s in ins), tuple(s.spec for s in outs))


def _on_each_device(fn, in_specs, out_specs):
    """``fn`` run by each local device on its share (``shard_map`` over the batch mesh)."""
    # check_vma=False: MJX's make_data starts the carry from constants, which JAX's check would
    # have marked as varying over the devices one leaf at a time.
    return jax.shard_map(
        fn, mesh=_shardings()[0].mesh, in_specs=in_specs, out_specs=out_specs, check_vma=False
    )


def _io_shardings(n_model: int, n_args: int):
    """None on one device; else (carry count -> in_shardings, out_shardings) of the batch program:
    the models replicated, parameters, slots and carry split over the batch, the flags whole."""
    if jax.local_device_count() == 1:
        return None
    whole, batch = _shardings()
    return (
        lambda n_carry: (
            (whole,) * n_model + (batch,) * (n_args - n_model + n_carry) + (whole, whole)
        ),
        (batch, batch, whole),
    )


def _program(exported, spec, carry_avals, shard, optimize: str) -> ChunkProgram:
    """XLA's compile of an exported batch program for arguments ``spec``."""
    if shard is None:
        return ChunkProgram(
            compile_lowered(jax.jit(exported.call).lower(*spec), optimize), carry_avals
        )
    call = jax.jit(exported.call, in_shardings=shard[0](len(carry_avals)), out_shardings=shard[1])
    return ChunkProgram(compile_lowered(call.lower(*spec), optimize), carry_avals, shard[1][0])


def compile_lowered(lowered, optimize: str = "run"):
    """XLA's compile of a lowered program: ``CPU_COMPILER_OPTIONS`` on a CPU, and
    ``COMPILE_FAST_OPTIONS`` for ``optimize="compile"``."""
    options: dict[str, object] = (
        dict(CPU_COMPILER_OPTIONS) if jax.local_devices()[0].platform == "cpu" else {}
    )
    if optimize == "compile":
        options.update(COMPILE_FAST_OPTIONS)
    elif optimize != "run":
        raise ValueError(f"optimize={optimize!r}: expected 'run' or 'compile'")
    return lowered.compile(compiler_options=options or None)


def programs() -> dict:
    """{(key, optimize): ChunkProgram} of every program this process has compiled (benchmarks, tests)."""
    with _LOCK:
        done = [(k, f) for k, f in _COMPILED.items() if f.done() and f.exception() is None]
    return {k: f.result() for k, f in done}


def clear_cache() -> None:
    """Forget every compiled program (tests that need a fresh compile)."""
    _COMPILED.clear()
