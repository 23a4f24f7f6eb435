"""Native backend (``backend: native``): C MuJoCo on all cores through ``mujoco.batch``.

The same MJCF, time step and water wrench as the MJX path: C MuJoCo steps the simulations
(many threads, float64), and one jitted JAX function per step computes, for the whole batch,
exactly what the MJX step computes between its velocity stage and its integration — the water
wrench, the inverse-dynamics motor torques and the running statistics (``rollout.forces`` and
the experiment's ``update``: one implementation for both backends).  Fresh kinematics as in
MJX: ``Batch.step(stage=VEL)`` leaves positions and velocities of the new state computed, the
torques are set, and the next ``step`` continues from there (``mj_step1`` / ``mj_step2``).

C MuJoCo's connect rows include the -Jdot qdot term, so ``sim.exact_loops`` has no role here.
Every simulation of a chunk steps to the chunk's longest horizon; a finished run's statistics
are frozen, not updated.
"""

from __future__ import annotations

import os
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import batch as mj_batch

from wr_jax import experiments
from wr_jax.backends.rollout import forces, loop_anchors
from wr_jax.physics.params import RunParams, Static
from wr_jax.physics.signals import initial_state
from wr_jax.physics.water import cavity_init

FIELDS = (
    "site_xpos",
    "site_xmat",
    "cdof",
    "subtree_com",
    "xpos",
    "xmat",
    "qpos",
    "qvel",
    "qfrc_bias",
)


class State(NamedTuple):
    """The position/velocity-stage fields ``rollout.forces`` reads, per simulation."""

    site_xpos: jax.Array
    site_xmat: jax.Array
    cdof: jax.Array
    subtree_com: jax.Array
    xpos: jax.Array
    xmat: jax.Array
    qpos: jax.Array
    qvel: jax.Array
    qfrc_bias: jax.Array


def _dense_index(mj: mujoco.MjModel):
    """Row and column of each entry of MuJoCo's CSR lower-triangle mass matrix ``M``."""
    rows = np.repeat(np.arange(mj.nv), mj.M_rownnz)
    return rows, np.asarray(mj.M_colind)


@partial(jax.jit, static_argnames=("static", "nv"))
def _step(
    state: State,
    m_vals,
    rows,
    cols,
    acc,
    cavity,
    t,
    dt,
    params: RunParams,
    failed,
    anchors,
    static: Static,
    nv: int,
):
    exp = experiments.get(static.experiment)
    lower = jnp.zeros((m_vals.shape[0], nv, nv), m_vals.dtype).at[:, rows, cols].set(m_vals)
    mass = (
        lower + jnp.swapaxes(lower, 1, 2) - jnp.eye(nv, dtype=m_vals.dtype) * lower
    )  # symmetric fill

    def one(s, m, a, c, p, bad, anc):
        tau, q_water, out = forces(s, m, t, p, static, anc, c)
        ok = jnp.isfinite(s.qpos).all() & jnp.isfinite(s.qvel).all() & ~bad
        frozen = exp.done(a, t, p) | ~a.health.finite
        new = exp.update(a, out, t, dt, p, ok)
        a = jax.tree.map(lambda old, nw: jnp.where(frozen, old, nw), a, new)
        return tau, q_water, a, out.cavity, frozen

    tau, q_water, acc, cavity, frozen = jax.vmap(one)(
        state, mass, acc, cavity, params, failed, anchors
    )
    return tau, q_water, acc, cavity, frozen.all()


@partial(jax.jit, static_argnames=("static",))
def _initial(params: RunParams, static: Static):
    return jax.vmap(lambda p: initial_state(p, static, p.frequency.dtype))(params)


def run_chunk(
    models: list[mujoco.MjModel],
    params: RunParams,
    static: Static,
    n_steps: int,
    dtype=jnp.float32,
    nthread: int | None = None,
) -> dict[str, np.ndarray]:
    """Simulate one chunk natively: ``models[i]`` with ``params`` row i; the experiment's
    statistics.

    C MuJoCo integrates in float64; the per-step JAX part (wrench, torques, statistics) runs in
    ``dtype``, as the MJX path does.
    """
    params = jax.tree.map(lambda x: jnp.asarray(x, dtype), params)
    exp = experiments.get(static.experiment)
    n = len(models)
    mj = models[0]
    b = mj_batch.Batch(
        mj, n, nthread=nthread if nthread is not None else os.cpu_count() or 1, persistent=True
    )
    if any(m is not mj for m in models):
        b.set_models(list(models))
    fields = {f: b.bind(f) for f in FIELDS}
    ctrl, qfrc, m_csr = b.bind("ctrl"), b.bind("qfrc_applied"), b.bind("M")
    b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
    q0, v0 = _initial(params, static)
    fields["qpos"][:] = np.asarray(q0)
    fields["qvel"][:] = np.asarray(v0)
    b.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)
    rows, cols = (jnp.asarray(x) for x in _dense_index(mj))
    anchors = jnp.stack(
        [loop_anchors(jnp.asarray(m.eq_data, dtype), static.layout) for m in models]
    )
    acc = jax.vmap(lambda _: exp.init(dtype))(jnp.arange(n))
    cavity = jax.vmap(lambda _: cavity_init(len(static.layout.pad_site), dtype))(jnp.arange(n))
    failed = np.zeros(n, bool)
    np_dtype = np.dtype(dtype).type
    dt = float(mj.opt.timestep)
    steps = 0
    for k in range(n_steps):
        state = State(  # numpy leaves: the jitted step takes them as arrays
            **{  # type: ignore[arg-type]
                f: np.asarray(fields[f], dtype).reshape(n, -1, 3, 3)
                if f.endswith("xmat")
                else np.asarray(fields[f], dtype)
                for f in FIELDS
            }
        )
        tau, q_water, acc, cavity, all_done = _step(
            state,
            np.asarray(m_csr, dtype),
            rows,
            cols,
            acc,
            cavity,
            np_dtype(k * dt),
            np_dtype(dt),
            params,
            failed,
            anchors,
            static,
            mj.nv,
        )
        if bool(all_done):
            break
        steps = k + 1
        ctrl[:] = np.asarray(tau)
        qfrc[:] = np.nan_to_num(np.asarray(q_water))
        try:
            b.step(stage=mujoco.mjtStage.mjSTAGE_VEL)
        except mj_batch.SimulationError as err:  # MuJoCo's own instability check: mark, go on
            failed[np.asarray(err.ids)] = True
    out = jax.vmap(exp.finalize)(acc, params)
    result = {k: np.asarray(v) for k, v in out.items()}
    result["steps"] = np.full(n, steps)
    return result
