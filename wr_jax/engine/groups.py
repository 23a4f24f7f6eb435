"""From a design to compiled groups: which points share a model, and which models share a program.

An axis whose key feeds a ``RunParams`` field and leaves the MJCF alone is traced per point
(``params.is_traced_per_point``).  The other axes are model axes: each distinct combination of
their values that occurs builds one MuJoCo model (a *slot*).  Slots whose ``Static`` and MJX
pytree structure agree share one compiled program, their models stacked along the batch;
the types decide, no list of names does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import jax
import numpy as np

from wr_jax import config as config_mod
from wr_jax import experiments
from wr_jax.backends import mjwarp
from wr_jax.config import Config
from wr_jax.config.grid import Design
from wr_jax.engine.chunking import call_width, chunk_len, sim_bytes
from wr_jax.physics.model import compile_model
from wr_jax.physics.params import RunParams, Static, is_traced_per_point, run_params, static_of

# Each distinct model config is compiled by C MuJoCo and stacked; more than this is a mistake
# (e.g. sampling a continuous model setting): sample such an axis from a list of values.
MAX_MODELS = 4096
_BLOCK = 65536  # per-point parameters are only ever built in blocks of this many points


@dataclass
class Group:
    """Grid points that run under one compiled program, in chunk order (longest horizon first)."""

    cfg: Config  # of the group's first slot (static settings are shared)
    static: Static
    per_point: dict = field(
        default_factory=dict
    )  # design column -> its values, as the config reads them
    cfgs: list = field(default_factory=list)  # config of each model slot
    models: list = field(default_factory=list)  # MJX model of each slot
    mj_models: list = field(default_factory=list)  # the same, compiled by C MuJoCo
    # filled once every point is assigned (make_groups)
    points: np.ndarray = field(
        default_factory=lambda: np.empty(0, np.int64)
    )  # design point indices
    slots: np.ndarray = field(
        default_factory=lambda: np.empty(0, np.int64)
    )  # model slot of each point
    n_steps: np.ndarray = field(
        default_factory=lambda: np.empty(0, np.int64)
    )  # steps each point needs
    slot_values: dict = field(
        default_factory=dict
    )  # experiment.model_values per slot, name -> (n_slots,)
    size: int = 0  # chunk length: a whole number of calls
    width: int = 0  # simulations in one call of the compiled program (chunking.call_width)
    optimize: str = "run"  # what XLA optimises the group's program for (``optimization``)

    @property
    def n_chunks(self) -> int:
        return math.ceil(len(self.points) / self.size)

    def chunk(self, c: int) -> np.ndarray:
        """Positions (into ``points``) of chunk ``c``."""
        return np.arange(c * self.size, min((c + 1) * self.size, len(self.points)))


def make_groups(cfg: Config, design: Design, dtype) -> list[Group]:
    """Split the design into compiled groups, each with its model slots and chunk plan."""
    ax, idx = design.axes, design.index
    per_point = {
        i: _as_read(cfg, a.key, design.arrays[i])
        for i, a in enumerate(ax)
        if is_traced_per_point(cfg, a.key, design.arrays[i])
    }
    model_cols = [i for i in range(len(ax)) if i not in per_point]
    if model_cols:  # one model config per distinct combination that occurs (grid or samples)
        combos, inverse = np.unique(idx[:, model_cols], axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
    else:
        combos, inverse = np.zeros((1, 0), np.int64), np.zeros(len(idx), np.int64)
    if len(combos) > MAX_MODELS:
        names = ", ".join(ax[i].name for i in model_cols)
        raise config_mod.ConfigError(
            f"sweep: {len(combos):,} distinct model settings ({names}), more than {MAX_MODELS:,}; "
            "each builds "
            "its own MuJoCo model: sample such an axis from a list of values"
        )
    members = np.split(np.argsort(inverse, kind="stable"), np.cumsum(np.bincount(inverse))[:-1])
    groups: dict = {}
    parts: dict = {}
    device = jax.local_devices()[0]
    for combo, pts in zip(combos, members, strict=True):
        c = config_mod.with_overrides(
            cfg,
            {ax[i].key: ax[i].values[j] for i, j in zip(model_cols, combo, strict=True)},
            keep_sweep=False,
        )
        mj, lay = compile_model(c)
        m = mjwarp.device_model(mj, lay, c.backend, device)
        st = static_of(c, lay)
        # Native C MuJoCo steps a chunk in lock step: one time step per group there.
        key = (
            st,
            jax.tree_util.tree_structure(m),
            c.sim.timestep if c.backend == "native" else None,
        )
        if key not in groups:
            groups[key], parts[key] = Group(c, st, per_point), ([], [])
        g = groups[key]
        parts[key][0].append(pts)
        parts[key][1].append(np.full(len(pts), len(g.models)))
        g.cfgs.append(c)
        g.models.append(m)
        g.mj_models.append(mj)
    for key, g in groups.items():
        g.points, g.slots = np.concatenate(parts[key][0]), np.concatenate(parts[key][1])
        exp = experiments.get(g.cfg.experiment)
        if exp.model_values is not None:
            per_slot = [exp.model_values(mj) for mj in g.mj_models]
            g.slot_values = {k: np.array([v[k] for v in per_slot]) for k in per_slot[0]}
        dts = np.array([c.sim.timestep for c in g.cfgs])
        n_steps = np.concatenate(
            [
                np.ceil(
                    exp.horizon(group_params(g, design, pos)) / dts[g.slots[pos]] - 1e-6
                ).astype(np.int64)
                for pos in (
                    np.arange(b, min(b + _BLOCK, len(g.points)))
                    for b in range(0, len(g.points), _BLOCK)
                )
            ]
        )
        order = np.argsort(-n_steps, kind="stable")  # similar horizons share a chunk
        g.points, g.slots, g.n_steps = g.points[order], g.slots[order], n_steps[order]
        g.width = call_width(g.cfg, model_bytes(g, dtype))
        g.size = chunk_len(g.cfg, len(g.points), g.width, float(g.n_steps.mean()))
        g.optimize = optimization(g.cfg, int(g.n_steps.sum()))
    return list(groups.values())


# ``sim.optimize_for: auto``'s bound: at most this many env-steps in a group, a CPU compiles its
# program for compile time.  Measured on the 2-core CPU (benchmarks/README.md, "time to a first
# result"): level 0 saves ~4-5 s of a ~10 s compile and costs ~5e-5 s an env-step on one device,
# so 20 000 env-steps (the 1-point sweep's 1 500, the quick report's small studies) give up at
# most ~1 s of a warm run, where no compile is saved.
AUTO_COMPILE_STEPS = 20_000


def optimization(cfg: Config, env_steps: int) -> str:
    """``sim.optimize_for`` resolved for a group (or a recorded run) of ``env_steps`` steps.

    Auto picks "compile" only where the chunk length is auto (a small study's first result):
    the two programs differ at float32 rounding, so an explicit ``sim.chunk_size`` (or
    ``optimize_for: run``) keeps a point's numbers those of any larger study.
    """
    if cfg.sim.optimize_for != "auto":
        return cfg.sim.optimize_for
    small = env_steps <= AUTO_COMPILE_STEPS and cfg.sim.chunk_size == "auto"
    return "compile" if small and jax.default_backend() == "cpu" else "run"


def model_bytes(g: Group, dtype) -> int:
    """Working memory of one simulation of a group (the exact engine's: the soft engine's, an upper
    bound)."""
    warp = mjwarp.template(g.static.layout) if g.static.backend == "warp" else None
    return sim_bytes(g.models[0], dtype, warp)


def _as_read(cfg: Config, key: str, values: np.ndarray) -> np.ndarray:
    """An axis's values as the validated config holds them (``gait: pace`` -> 0.0 degrees).

    Numbers pass as they are (a sampled axis may hold a million); names go through the schema.
    """
    if values.dtype.kind in "iufb":
        return values
    read = {
        v: config_mod.get(config_mod.with_overrides(cfg, {key: v}, keep_sweep=False), key)
        for v in set(values)
    }
    return np.array([read[v] for v in values])


def group_params(g: Group, design: Design, pos: np.ndarray) -> RunParams:
    """RunParams (numpy) of the points at positions ``pos`` of a group."""
    pts, slots = g.points[pos], g.slots[pos]
    out: RunParams | None = None
    for s in np.unique(slots):
        here = np.nonzero(slots == s)[0]
        rows = design.rows(pts[here])
        columns = {design.axes[i].key: values[rows[:, i]] for i, values in g.per_point.items()}
        p = run_params(g.cfgs[s], columns, len(here))
        if out is None:
            out = jax.tree.map(lambda x: np.empty((len(pos), *x.shape[1:]), x.dtype), p)
        for dst, src in zip(
            jax.tree_util.tree_leaves(out), jax.tree_util.tree_leaves(p), strict=True
        ):
            dst[here] = src
    if out is None:
        raise ValueError("group_params: no points")  # a chunk always has some
    return out
