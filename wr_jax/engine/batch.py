"""Batch programs: stacked models, the program (= vmap(simulate), run in segments), sharding.

Nothing here knows about configs or designs: a batch is a stacked MJX model, per-point
``RunParams`` and each point's model slot.
"""

from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np

from wr_jax.backends._mjx import mjx
from wr_jax.backends.rollout import batch_advance, batch_start
from wr_jax.engine import programs
from wr_jax.physics.params import Static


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
    """The batch program: (stacked models, params, slots, carry, first?, until) -> (carry, results,
    going).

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
    """(compiled batch program (:class:`ChunkProgram`), compiled now?), through the program layer
    (``programs.compiled``: one table per process, exported to the compile cache).

    ``optimize``: "run" (XLA's full optimisation) or "compile" (``programs.COMPILE_FAST_OPTIONS``).
    ``before_compile()`` is called when the program is not in this process's table (it may still
    come from the compile cache on disk).

    Over several local devices the program is exported with its shardings (a 1-D mesh over the
    batch): the device count is part of its name.  The exported program does not depend on
    ``optimize`` (only XLA's compile of it does).
    """
    leaves, tree = jax.tree_util.tree_flatten(args)
    n_args = len(leaves)
    shard = _io_shardings(len(jax.tree_util.tree_leaves(args[0])), n_args)

    def trace():  # (the jitted program, its arguments' spec)
        start = _start(static, varying)
        segment = _segment(static, varying, start)
        # The carry's shapes from the start traced as the program traces it (per device where the
        # batch is split), so that JAX's trace cache gives the program this jaxpr, not a second
        # trace.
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
        ins, outs = shard(len(spec))
        return jax.jit(_per_device(flat, ins, outs), in_shardings=ins, out_shardings=outs), spec

    program, fresh = programs.compiled(
        "batch",
        static,
        args,
        trace,
        extra=varying,
        optimize=optimize,
        shardings=shard,
        before_compile=before_compile,
    )
    return ChunkProgram(program, n_args, None if shard is None else _shardings()[1]), fresh


def is_cached(static: Static, varying, *args) -> bool:
    """Whether the program for these arguments needs no tracing (``programs.is_ready``)."""
    return programs.is_ready("batch", static, args, varying)


class ChunkProgram:
    """A compiled batch program, run in segments of steps: ``program(stacked, params, slots)``.

    Between segments the host learns how many points are still going, so a chunk shows its
    progress (``on_segment(steps so far, points going)``) and may be stopped (the callback
    raises).  Segments are sized to last about ``SEGMENT_S`` seconds.  The arithmetic does not
    depend on where the segments fall (the carry passes between them unchanged).
    """

    SEGMENT_S = 1.0
    FIRST_SEGMENT = 64  # steps

    def __init__(self, program: programs.Program, n_args: int, carry_sharding=None):
        self.program = program
        self.carry_avals = program.in_avals[n_args:-2]
        self._where = carry_sharding if carry_sharding is not None else jax.local_devices()[0]

    @property
    def traced(self) -> bool:
        """Traced and compiled cold by this process (not read back from the compile cache)."""
        return self.program.traced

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
            carry, results, going = self.program(*leaves, *carry, np.bool_(first), np.int32(until))
            going, first = int(going), False
            if on_segment is not None:
                on_segment(until, going)
            if going == 0:
                return results
            if segment_steps is None:  # aim at SEGMENT_S a segment: progress about once a second
                rate = steps / max(time.perf_counter() - t, 1e-6)
                steps = int(np.clip(rate * self.SEGMENT_S, 8, 4 * steps))

    def __getattr__(self, name):  # memory_analysis, cost_analysis, as_text ...: the executable's
        return getattr(self.program, name)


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
    """None on one device; else n_leaves -> (in_shardings, out_shardings) of the batch program of
    ``n_leaves`` arguments: the models replicated; parameters, slots and carry split over the
    batch; the two flags whole."""
    if jax.local_device_count() == 1:
        return None
    whole, batch = _shardings()

    def shardings(n_leaves: int):
        ins = (whole,) * n_model + (batch,) * max(n_leaves - n_model - 2, 0) + (whole, whole)
        return ins, (batch, batch, whole)

    return shardings
