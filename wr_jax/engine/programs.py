"""One way to compile a program: the sweep's batch programs, the derivatives', the trajectories'.

A program is named by its kind (``"batch"``, ``"track"``, ``"derivatives.tangents"`` ...), the
run's static settings and whatever else shapes it (the argument shapes, the device count, the
matmul precision).  This module keeps the one process-wide table of compiled programs: a program
is compiled once per process, and threads that ask for the same one wait for the first
(``search.compile_ahead`` compiles several side by side).

Every program is compiled ahead of its first call (``lower(...).compile``, never a lazy
``jax.jit``) and, where it can be (``compile_cache.exportable``), through ``jax.export``: its
StableHLO is kept in the compile cache's ``programs/``, so a process that finds the file reads it
back instead of tracing the rollout, and XLA's compile of it is a read of JAX's persistent cache.
The exported module is compiled whether it was just traced or read back: the same executable,
bit-identical results, with the cache and without.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass

import jax
import numpy as np

from wr_jax.engine import compile_cache
from wr_jax.physics.signals import StepOut
from wr_jax.physics.water import Cavity

# By default XLA:CPU hands reductions of products to the YNNPACK library as well as dots; for the
# step's many tiny reductions (the strip sums over 32 pieces) its calls cost more than XLA's own
# loops: dots only, 1.14x a 64-world step (issue 46, benchmarks/README.md).  An experimental
# option: a jaxlib that no longer knows it compiles without it (``compile_lowered``).
YNN_DOTS_ONLY = {"xla_cpu_experimental_ynn_fusion_type": "LIBRARY_FUSION_TYPE_DOT"}
# XLA options for our programs on a CPU: XLA's newer fusion emitters compile the batch program in
# about twice the time of the classic ones for the same run time and results equal to rounding
# (`python -m benchmarks.ab`; the measurement is in benchmarks/README.md).
# ``xla_cpu_enable_fast_min_max``: min and max (the strips' clips and the water line's cuts) as one
# compare and select, without the extra test that carries a NaN operand through: the same numbers
# for every finite operand, and a run whose state goes non-finite is stopped by its own test of the
# state (``rollout._advance``), so no result reads a NaN that max would have dropped.  1.06x a
# batch-256 step (``benchmarks.ab``, issue 46, benchmarks/README.md).
CPU_COMPILER_OPTIONS = {
    "xla_cpu_use_fusion_emitters": False,
    "xla_cpu_enable_fast_min_max": True,
    **YNN_DOTS_ONLY,
}
# ``optimize="compile"``: XLA's backend optimisation level 0.  On this CPU the quick report's
# batch programs then compiled in 64% of the time and simulated 2.4x slower (benchmarks/README.md,
# "time to a first result"): the better choice where the simulation is short
# (``groups.optimization``).
COMPILE_FAST_OPTIONS = {"xla_backend_optimization_level": 0}

# What a program returns must be rebuilt from an exported file: our named tuples by name.
for _tuple in (StepOut, Cavity):
    jax.export.register_namedtuple_serialization(
        _tuple, serialized_name=f"wr_jax.{_tuple.__name__}"
    )

_TABLE: dict = {}  # (key, optimize) -> Future of a Program
_LOCK = threading.Lock()


@dataclass
class Program:
    """A compiled program of flat arguments (array leaves): ``program(*leaves)``."""

    executable: jax.stages.Compiled
    in_avals: tuple  # every argument's shape and dtype, in order
    traced: bool  # traced by this process (not read back from the compile cache's programs/)

    def __call__(self, *leaves):
        return self.executable(*leaves)

    def __getattr__(self, name):  # memory_analysis, cost_analysis, as_text ...: the executable's
        if name == "executable":  # not yet set (a copy being built): no recursion
            raise AttributeError(name)
        return getattr(self.executable, name)


def _aval(x) -> jax.ShapeDtypeStruct:
    """The shape and dtype of an array or a numpy scalar (the step count, a flag)."""
    if np.isscalar(x):
        return jax.ShapeDtypeStruct(np.shape(x), np.result_type(x))
    return jax.ShapeDtypeStruct(x.shape, x.dtype)


def shapes(tree) -> tuple:
    """The structure, shapes and dtypes of ``tree``'s leaves: what of an argument shapes a
    program."""
    leaves, treedef = jax.tree_util.tree_flatten(tree)
    return treedef, tuple((a.shape, str(a.dtype)) for a in map(_aval, leaves))


def key_of(kind: str, static, known, extra=()) -> tuple:
    """Everything that shapes a program of ``kind`` over the arguments ``known`` (``extra``: the
    rest that shapes it, hashable)."""
    # The matmul precision is read at trace time (engine.precision's context): part of the key.
    return (
        kind,
        static,
        extra,
        shapes(known),
        jax.local_device_count(),
        jax.config.jax_default_matmul_precision,  # type: ignore[attr-defined]  # a context flag
    )


def _file_key(key: tuple) -> str | None:
    """The program's name in the compile cache's ``programs/`` (``compile_cache.program_key``)."""
    kind, static, *rest = key
    return compile_cache.program_key(kind, static.layout._key(), static[1:], rest)


def is_ready(kind: str, static, known, extra=()) -> bool:
    """Whether the program needs no tracing: compiled in this process, or exported in the
    compile cache (XLA's compile of it then reads JAX's cache: ~1 s, not a cold compile)."""
    key = key_of(kind, static, known, extra)
    with _LOCK:
        if any(k == key for k, _ in _TABLE):
            return True
    return compile_cache.exportable(static) and compile_cache.has_program(_file_key(key))


def compiled(
    kind: str,
    static,
    known,
    trace: Callable[[], tuple],
    *,
    extra=(),
    optimize: str = "run",
    shardings: Callable[[int], tuple] | None = None,
    before_compile: Callable[[], None] | None = None,
) -> tuple[Program, bool]:
    """(the compiled program, compiled now by this call?).

    ``known``: the arguments the program's shape follows from (their shapes are part of its key;
    ``extra``: the rest that shapes it, hashable).
    ``trace()`` -> (a jitted function of flat leaves, its example leaves) is called only when the
    program must be traced.  ``shardings(n_leaves)`` -> (in_shardings, out_shardings) places the
    arguments of a program read back (None: one device).  ``before_compile()`` is called when the
    program is not in this process's table.
    """
    key = key_of(kind, static, known, extra)
    with _LOCK:
        mine = (key, optimize) not in _TABLE
        if mine:
            _TABLE[key, optimize] = Future()
        entry: Future = _TABLE[key, optimize]
    if not mine:
        return entry.result(), False
    try:
        if before_compile is not None:
            before_compile()
        entry.set_result(_build(key, static, trace, optimize, shardings))
    except BaseException as err:  # forgotten, so a later call compiles again
        with _LOCK:
            del _TABLE[key, optimize]
        entry.set_exception(err)
        raise
    return entry.result(), True


def _build(key, static, trace, optimize: str, shardings) -> Program:
    """Trace (or read back) and compile the program of ``key``."""
    if not compile_cache.exportable(static):  # jitted in each process (compile_cache.exportable)
        jitted, spec = trace()
        return Program(compile_lowered(jitted.lower(*spec), optimize), _avals(spec), True)
    name = _file_key(key)
    traced = not compile_cache.has_program(name)

    def export():  # traced only when the cache has no file of this name
        jitted, spec = trace()
        return jax.export.export(jitted)(*spec)

    exported = compile_cache.exported_program(name, export)
    avals = tuple(jax.ShapeDtypeStruct(a.shape, a.dtype) for a in exported.in_avals)
    if shardings is None:
        call = jax.jit(exported.call)
    else:
        ins, outs = shardings(len(avals))
        call = jax.jit(exported.call, in_shardings=ins, out_shardings=outs)
    return Program(compile_lowered(call.lower(*avals), optimize), avals, traced)


def _avals(spec) -> tuple:
    return tuple(map(_aval, spec))


def function(kind: str, static, fn: Callable, args: tuple, *, extra=(), optimize: str = "run"):
    """(``fn`` compiled for arguments shaped as ``args``, compiled now?): the compiled function
    takes and returns the same trees as ``fn`` (one device; no tail of traced arguments)."""
    leaves, tree = jax.tree_util.tree_flatten(args)

    def trace():
        return jax.jit(lambda *xs: fn(*jax.tree_util.tree_unflatten(tree, xs))), leaves

    program, fresh = compiled(kind, static, args, trace, extra=extra, optimize=optimize)
    return (lambda *a: program(*jax.tree_util.tree_leaves(a))), fresh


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
    try:
        return lowered.compile(compiler_options=options or None)
    except jax.errors.JaxRuntimeError as err:
        (ynn,) = YNN_DOTS_ONLY
        if ynn not in options or ynn not in str(err):
            raise
        del options[ynn]  # this jaxlib does not know the experimental option
        return lowered.compile(compiler_options=options or None)


def table() -> dict:
    """{(key, optimize): Program} of every program this process has compiled (benchmarks, tests)."""
    with _LOCK:
        done = [(k, f) for k, f in _TABLE.items() if f.done() and f.exception() is None]
    return {k: f.result() for k, f in done}


def clear() -> None:
    """Forget every compiled program (tests that need a fresh compile: a new process in all but
    name)."""
    with _LOCK:
        _TABLE.clear()
