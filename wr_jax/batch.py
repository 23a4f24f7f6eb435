"""The batch room: stacked models, ``jit(vmap(simulate))`` sharded over devices, the compile cache.

Nothing here knows about configs or designs: a batch is a stacked MJX model, per-point
``RunParams`` and each point's model slot.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ._mjx import mjx
from .params import Static
from .rollout import simulate

_COMPILED: dict = {}


def cast(tree, dtype):
    """Floating leaves of ``tree`` as ``dtype`` (integers and flags kept)."""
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


def _shardings():
    """(replicated, batch-sharded) placements over a 1-D mesh of all local devices."""
    mesh = jax.sharding.Mesh(np.array(jax.local_devices()), ("batch",))
    return (jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec()),
            jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("batch")))


def _program(static: Static, varying: tuple[bool, ...]):
    """jit(vmap(simulate)); with several local devices the batch axis is sharded over a 1-D mesh."""

    def one(m, p, slot):
        return simulate(select_model(m, varying, slot), p, static)

    batched = jax.vmap(one, in_axes=(None, 0, 0))
    if jax.local_device_count() == 1:
        return jax.jit(batched)
    whole, batch = _shardings()
    return jax.jit(batched, in_shardings=(whole, batch, batch), out_shardings=batch)


def place(stacked, params, slots):
    """Put a chunk's arguments where the sharded program expects them (no-op on one device)."""
    if jax.local_device_count() == 1:
        return stacked, params, slots
    whole, batch = _shardings()
    return jax.device_put(stacked, whole), jax.device_put(params, batch), jax.device_put(slots, batch)


def compiled(static: Static, varying, *args, before_compile=None):
    """(ahead-of-time compiled batch program, freshly compiled?), cached by everything that shapes it.

    ``before_compile()`` is called when the program is not in this process's cache (it may still
    come from the persistent compilation cache on disk).
    """
    shapes = tuple((x.shape, str(x.dtype)) for x in jax.tree_util.tree_leaves(args))
    # The matmul precision is read at trace time (engine.precision's context): part of the key.
    key = (static, varying, jax.tree_util.tree_structure(args), shapes, jax.local_device_count(),
           jax.config.jax_default_matmul_precision)
    if key in _COMPILED:
        return _COMPILED[key], False
    if before_compile is not None:
        before_compile()
    _COMPILED[key] = _program(static, varying).lower(*args).compile()
    return _COMPILED[key], True


def clear_cache() -> None:
    """Forget every compiled program (tests that need a fresh compile)."""
    _COMPILED.clear()
