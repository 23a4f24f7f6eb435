"""The Warp backend (``backend: warp``): MuJoCo Warp steps the soft-loop MJCF, our water and
controller in JAX.

MuJoCo Warp (MJWarp) is MuJoCo's own GPU engine, written in NVIDIA Warp; MJX reaches it through
JAX's foreign-function interface (``mjx.put_model(mj, impl="warp")``), so its step is one call
inside our jitted, vmapped batch program like any other.  It runs the same MJCF as
``backend: mjx-soft`` (the four leg loops held by soft ``connect`` equalities; MJWarp, like C
MuJoCo >= 3.7, includes the anchors' velocity-product acceleration that ``rollout`` adds to
MJX's rows by hand).

One step from t_k, with fresh kinematics as every backend has them (``rollout.warp_step``):

    mjx.forward(m, d)          MJWarp: positions, velocities, M and the bias at the state of t_k
    forces(...)                JAX: the water wrench, the motor torques, the step's signals
    mjx.step(m, d')            MJWarp: forward again with those forces, then integrate to t_k+1

MJX exposes MJWarp's forward and step whole (no stage between the bias and the constraint
solve), so the forces of t_k cost a second forward pass; applying them one step late would save
it but is not the model the other backends run.

Float32 only (Warp's kernels), no derivatives (Warp's step has no JAX autodiff rule), no export
to the compile cache (the FFI targets are registered per process).  Needs the optional extra:
``pip install 'wr_jax[warp]'`` (warp-lang).
"""

from __future__ import annotations

import contextlib
import importlib.util
import io

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from wr_jax.backends import _mjx
from wr_jax.backends._mjx import mjx
from wr_jax.config import ConfigError
from wr_jax.physics.model import Layout
from wr_jax.physics.params import RunParams, Static
from wr_jax.physics.signals import initial_state

# Constraint rows one world may hold: 3 per loop closure (``connect``), and no contacts (the robot
# meets only the water, whose forces are ours).  Spare rows cost memory in every state.
NJMAX_PER_LOOP = 3
NACONMAX = 0

# The data template of each model structure, as MJWarp allocates it (``mjx.make_data`` needs the
# C model, which the batch program does not see): zeros and constants whose shapes the layout
# fixes; the initial state is set from it per point (``initial_data``).
_TEMPLATES: dict[Layout, mjx.Data] = {}


def missing() -> str | None:
    """Why the Warp backend cannot run here (None: it can)."""
    if importlib.util.find_spec("warp") is None:
        return (
            "backend: 'warp' needs warp-lang, which is not installed: pip install 'wr_jax[warp]', "
            "or choose backend exact, mjx-soft or native"
        )
    with contextlib.redirect_stdout(io.StringIO()):
        from mujoco.mjx import warp as mjxw
    if not mjxw.WARP_INSTALLED:
        return (
            "backend: 'warp': warp-lang is installed but MuJoCo Warp does not import with it "
            "(python -c "
            "'import mujoco.mjx.warp' says why); choose backend exact, mjx-soft or native"
        )
    return None


def require() -> None:
    """ConfigError (one line: the key, the value, the remedy) unless the Warp backend can run
    here."""
    reason = missing()
    if reason:
        raise ConfigError(reason)


def put_model(mj: mujoco.MjModel, layout: Layout, device=None) -> mjx.Model:
    """MJWarp's model of ``mj``, and its data template registered for ``layout``."""
    require()
    njmax = NJMAX_PER_LOOP * len(layout.loop_eq)
    with contextlib.redirect_stdout(io.StringIO()):
        m = mjx.put_model(mj, impl="warp", device=device)
        if layout not in _TEMPLATES:
            _TEMPLATES[layout] = mjx.make_data(
                mj, impl="warp", naconmax=NACONMAX, njmax=njmax, device=device
            )
    # MJWarp prints a warning from inside the step when the solver stops at its iteration limit;
    # the soft loops' solve is set to a fixed count on purpose (``sim.iterations``).
    return m.tree_replace({"opt._impl.warn_overflow": 0})


def device_model(mj: mujoco.MjModel, layout: Layout, backend: str, device=None) -> mjx.Model:
    """The model a JAX backend's program runs: MJWarp's for ``backend: warp``, else MJX's own."""
    if backend == "warp":
        return put_model(mj, layout, device)
    return _mjx.put_model(mj, device=device)


def template(layout: Layout) -> mjx.Data:
    """MJWarp's (host) data of the model structure of ``layout`` (registered by
    :func:`put_model`)."""
    return _TEMPLATES[layout]


def _shared_fields() -> list[str]:
    """MJWarp's data fields that belong to the whole batch, not to one world (its contact buffer,
    sized for all worlds together, and the counters of it)."""
    from mujoco.mjx.warp import types

    return [f"_impl.{k}" for k, per_world in types._BATCH_DIM["Data"].items() if not per_world]


def strip(d: mjx.Data) -> mjx.Data:
    """``d`` without the batch-wide fields: what one world's loop carries.

    The batch program's loop vmaps every leaf of its state; a batch-wide field given a batch
    axis would no longer be the buffer MJWarp allocated (it refuses it).  Nothing is lost: the
    robot makes no contacts, so they are the template's constants at every step (:func:`dress`).
    """
    return d.tree_replace(dict.fromkeys(_shared_fields()))


def dress(d: mjx.Data, layout: Layout) -> mjx.Data:
    """A stripped ``d`` (:func:`strip`) with the batch-wide fields of the template put back."""
    shared = template(layout)
    return d.tree_replace({k: _field(shared, k) for k in _shared_fields()})


def _field(d, dotted: str):
    for name in dotted.split("."):
        d = getattr(d, name)
    return d


def initial_data(m: mjx.Model, params: RunParams, static: Static) -> mjx.Data:
    """State at t = 0 (``rollout.initial_data``'s) in MJWarp's data of the model's structure,
    stripped."""
    d = jax.tree.map(jnp.asarray, strip(template(static.layout)))
    q, qvel = initial_state(params, static, d.qpos.dtype)
    return d.replace(qpos=d.qpos.at[: q.shape[0]].set(q), qvel=qvel)


def mass_matrix(m: mjx.Model, d: mjx.Data) -> jax.Array:
    """(nv, nv) joint-space inertia from MJWarp's lower triangle ``M`` (C MuJoCo's compressed rows,
    ``M_rownnz``/``M_colind``); MJX's ``full_m`` reads it as dense below 60 dofs."""
    rows = np.repeat(np.arange(m.nv), np.asarray(m.M_rownnz))
    lower = jnp.zeros((m.nv, m.nv), d._impl.M.dtype).at[rows, np.asarray(m.M_colind)].set(d._impl.M)
    return lower + jnp.tril(lower, -1).T
