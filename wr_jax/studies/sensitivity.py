"""Design derivatives: d(statistic)/d(parameter) by forward-mode AD through the sweep's own rollout.

A design parameter reaches a simulation by two routes: the MJX model's arrays (body
positions, masses, inertias, geom sizes, the loops' anchors) and the run's ``RunParams`` (the
frequency, the pad radius of the water wrench, the link lengths of the controller's four-bar).
The map from a config value to those arrays is the MJCF builder and MuJoCo's compiler —
Python and C, not JAX — and it is smooth (positions linear in the lengths, inertias
polynomial), so its derivative is taken by central differences of the compiled arrays in
float64 (relative step ``BUILDER_STEP``; integer fields must not move).  The rollout — a few
thousand nonlinear steps — is differentiated exactly by ``jax.jvp`` through
``rollout.simulate``'s ``while_loop``: the tangents of all parameters at once (a vmap over
tangents; the primal runs once) and of all points (a vmap over points), one compiled program.

Forward mode, not reverse: the run is a ``while_loop`` (reverse mode would need a
fixed-length scan with its states stored or recomputed), the parameters are few and the
statistics fewer still, and each tangent costs about one primal (``benchmarks/sensitivity``).

What the derivative is: that of the time-discretised statistic the sweep reports (the same
steps, the same fractional-step averaging window).  Where the integrand switches inside a
step (a pad's hydrostatic term while pushing, the compliant pad folding), the discrete sum's
derivative misses the motion of the switch within its step; ``docs/design.md`` measures how
much that is against central differences.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import jax
import jax.numpy as jnp
import numpy as np

from wr_jax import config as config_mod
from wr_jax import experiments
from wr_jax.backends._mjx import put_model
from wr_jax.backends.rollout import simulate
from wr_jax.config import Config, ConfigError
from wr_jax.config.grid import Design
from wr_jax.engine import programs
from wr_jax.engine.batch import cast
from wr_jax.engine.groups import group_params, make_groups
from wr_jax.engine.precision import dtype_of, precision
from wr_jax.output.derivatives import name_of, value_of
from wr_jax.physics.model import compile_model
from wr_jax.physics.params import RunParams, run_params

BUILDER_STEP = (
    1e-3  # relative step of the builder's central differences (the arrays are smooth in it)
)


def at(cfg: Config, key: str, value: float) -> Config:
    """``cfg`` with the design parameter ``key`` set to ``value`` (validated)."""
    if key == "pullout_ratio":
        return config_mod.with_overrides(
            cfg,
            {"water.footpads": {**cfg.water.footpads, cfg.run.footpad: value}},
            keep_sweep=False,
        )
    return config_mod.with_overrides(cfg, {key: value}, keep_sweep=False)


def _floats(m):
    """Float leaves and the rest of an MJX model's pytree, and how to put them back."""
    leaves, treedef = jax.tree_util.tree_flatten(m)
    is_float = tuple(bool(jnp.issubdtype(x.dtype, jnp.floating)) for x in leaves)
    floats = [x for x, f in zip(leaves, is_float, strict=True) if f]
    rest = [x for x, f in zip(leaves, is_float, strict=True) if not f]
    return floats, rest, (treedef, is_float)


def _merge(floats, rest, spec):
    treedef, is_float = spec
    fi, ri = iter(floats), iter(rest)
    return jax.tree_util.tree_unflatten(treedef, [next(fi) if f else next(ri) for f in is_float])


def _model64(c: Config, mj=None):
    """The float leaves (numpy float64) and the integer leaves (numpy) of ``c``'s MJX model
    (``mj``: ``c`` already compiled by MuJoCo)."""
    with jax.enable_x64(True):
        floats, rest, _ = _floats(put_model(compile_model(c)[0] if mj is None else mj))
        return [np.asarray(x) for x in floats], [np.asarray(x) for x in rest]


def statistics(out: dict, experiment: str) -> dict:
    """The differentiated statistics from ``rollout.simulate``'s results (one run)."""
    values = experiments.get(experiment).derivative_values
    assert values is not None  # _experiment checked that it has derivatives
    return values(out)


def _value(static, spec):
    """The statistics of one point: (model floats, model integers, RunParams) -> {stat: value}."""

    def value(floats, rest, p):
        p = experiments.get(static.experiment).derivative_run(p)
        return statistics(simulate(_merge(floats, rest, spec), p, static), static.experiment)

    return value


def _with_tangents(static, spec):
    """One point's statistics and their tangents (a leading parameter axis on the tangents)."""
    value = _value(static, spec)

    def with_tangents(floats, rest, p, d_floats, d_p):
        def one(df, dp):
            return jax.jvp(lambda fl, pp: value(fl, rest, pp), (floats, p), (df, dp))

        return jax.vmap(one, out_axes=(None, 0))(d_floats, d_p)

    return with_tangents


# The derivative programs, each a vmap over points: (what it computes, vmap's in_axes).
_PROGRAMS = {
    "derivatives.values": (_value, (None, None, 0)),
    "derivatives.tangents": (_with_tangents, (None, None, 0, None, 0)),
    # one model per point: designs of different geometry in one call
    "derivatives.tangents_per_model": (_with_tangents, (0, None, 0, 0, 0)),
}


def _call(kind: str, static, spec, *args):
    """Run the derivative program ``kind`` of ``static`` and model structure ``spec`` on ``args``,
    compiled once per shape through the program layer (``programs.function``: exported to the
    compile cache, so a warm run neither traces nor compiles it anew)."""
    make, in_axes = _PROGRAMS[kind]
    fn = jax.vmap(make(static, spec), in_axes=in_axes)
    program, _ = programs.function(kind, static, fn, args, extra=spec)
    return program(*args)


@dataclass
class Slot:
    """One model of a design and its points (numpy), with the tangents of the parameters asked
    for."""

    cfg: Config
    static: object
    floats: list  # the model's float leaves, float64
    rest: list  # its integer leaves, at the run's precision
    spec: tuple  # how to put the leaves back together
    points: np.ndarray  # design point indices
    params: RunParams  # (n, ...) the points' RunParams
    columns: dict  # config key -> per-point values, the traced axes
    d_floats: list  # (n_params, ...) the model's tangent per parameter
    d_params: RunParams | None  # (n, n_params, ...) the RunParams' tangent per point and parameter


def _shifted(c: Config, columns: dict, key: str, rel: float, n: int):
    """(config, columns, steps (n,)): the design parameter ``key`` moved by ``rel`` x its value
    (x 1 where it is 0), on the points' own values where ``key`` is a traced axis."""
    if key in columns:
        own = np.asarray(columns[key], float)
        steps = abs(rel) * np.where(own != 0, np.abs(own), 1.0)
        return c, {**columns, key: own + np.sign(rel) * steps}, steps
    if (
        key == "pullout_ratio"
    ):  # a RunParams number only (moved by _params_at): the rigid pad's 1 is no edge
        return c, columns, np.full(n, abs(rel))
    v = value_of(c, key)
    h = abs(rel) * (abs(v) if v else 1.0)
    try:
        return at(c, key, v + np.sign(rel) * h), columns, np.full(n, h)
    except ConfigError as err:
        raise ConfigError(
            f"derivatives: {key} = {v:g} is at the edge of what is allowed ({err})"
        ) from None


def _params_at(c: Config, columns: dict, key: str, n: int, base: RunParams, moved: float):
    """The points' RunParams at ``c``; for ``pullout_ratio``, each point's own ratio moved by
    ``moved``."""
    p = run_params(c, columns, n)
    return replace(p, pullout_ratio=base.pullout_ratio + moved) if key == "pullout_ratio" else p


def _tangent(slot_cfg, columns, key, n, base: RunParams, rest):
    """The model's and the RunParams' tangent for ``key`` by central differences of the builder."""
    runs = []
    for rel in (BUILDER_STEP, -BUILDER_STEP):
        c, cols, h = _shifted(slot_cfg, columns, key, rel, n)
        floats, ints = _model64(c)
        if any(not np.array_equal(a, b) for a, b in zip(ints, rest, strict=True)):
            raise ConfigError(
                f"derivatives: {key} changes the model's structure (an integer field)"
            )
        moved = np.sign(rel) * h if key == "pullout_ratio" else 0.0
        runs.append((floats, _params_at(c, cols, key, n, base, moved)))
    (fp, pp), (fm, pm) = runs
    if key in columns:  # a per-point axis leaves the model alone
        d_floats = [np.zeros_like(a) for a in fp]
    else:
        d_floats = [(a - b) / (2 * h[0]) for a, b in zip(fp, fm, strict=True)]
    d_params = jax.tree.map(
        lambda a, b: (a - b) / (2 * h.reshape((n,) + (1,) * (a.ndim - 1))), pp, pm
    )
    return d_floats, d_params


def slots(cfg: Config, design: Design, keys: list[str]) -> list[Slot]:
    """The design's models with their points, and the tangents of every parameter in ``keys``."""
    out = []
    with precision(cfg):
        groups = make_groups(cfg, design, dtype_of(cfg))
    for g in groups:
        for s, c in enumerate(g.cfgs):
            pos = np.nonzero(g.slots == s)[0]
            columns = {
                design.axes[i].key: v[design.index[g.points[pos], i]]
                for i, v in g.per_point.items()
            }
            n = len(pos)
            _, rest, spec = _floats(g.models[s])
            rest = [np.asarray(x) for x in rest]
            floats, _ = _model64(c, g.mj_models[s])  # the group compiled it already
            params = group_params(g, design, pos)
            tangents = [_tangent(c, columns, key, n, params, rest) for key in keys]
            d_floats = (
                [np.stack(col) for col in zip(*(t[0] for t in tangents), strict=True)]
                if keys
                else []
            )
            d_params = (
                jax.tree.map(lambda *x: np.stack(x, axis=1), *(t[1] for t in tangents))
                if keys
                else None
            )
            out.append(
                Slot(
                    c,
                    g.static,
                    floats,
                    rest,
                    spec,
                    g.points[pos],
                    params,
                    columns,
                    d_floats,
                    d_params,
                )
            )
    return out


def _chunks(n: int, size: int):
    """Positions 0..n-1 in calls of ``size``, the last padded with copies of its last point: one
    compiled width for every call, so a point's numbers do not depend on where it falls."""
    for b in range(0, n, size):
        pos = np.arange(b, min(b + size, n))
        yield np.concatenate([pos, np.repeat(pos[-1:], size - len(pos))])


def _device(tree, dtype, pos=None):
    return cast(jax.tree.map(lambda x: jnp.asarray(x if pos is None else x[pos]), tree), dtype)


# Points x (1 + tangents) per compiled call.  A call of 30 points x 8 on this 2-core CPU was
# seen to hang in XLA's thread pool (all threads idle; chunking.py caps the sweep's batches
# alike); 2 x 9 and 1 x 13 ran.
MAX_LANES = 64


def derivatives(
    cfg: Config, design: Design, keys: list[str], chunk: int | None = None
) -> tuple[dict, dict]:
    """(values, derivatives) at every point of ``design``: ``values[stat]`` (n,) and
    ``derivatives[stat]`` (n, len(keys)), d stat / d parameter in the parameter's units."""
    keys = [config_mod.design_key(k, "derivatives") for k in keys]
    chunk = chunk or max(1, MAX_LANES // (1 + len(keys)))
    names = list(experiments.get(_experiment(cfg)).derivatives)
    values = {k: np.full(design.n_points, np.nan) for k in names}
    derivs = {k: np.full((design.n_points, len(keys)), np.nan) for k in names}
    with precision(cfg):
        dtype = dtype_of(cfg)
        for slot in slots(cfg, design, keys):
            floats, d_floats = _device(slot.floats, dtype), _device(slot.d_floats, dtype)
            for pos in _chunks(len(slot.points), chunk):
                primal, tangent = jax.device_get(
                    _call(
                        "derivatives.tangents",
                        slot.static,
                        slot.spec,
                        floats,
                        slot.rest,
                        _device(slot.params, dtype, pos),
                        d_floats,
                        _device(slot.d_params, dtype, pos),
                    )
                )
                for k in names:
                    values[k][slot.points[pos]] = primal[k]
                    derivs[k][slot.points[pos]] = tangent[k]
    return values, derivs


def values(cfg: Config, design: Design, chunk: int = MAX_LANES) -> dict:
    """The differentiated statistics at every point of ``design`` by the derivatives' own value
    program (no tangents): ``values[stat]`` (n,), as ``derivatives``' first result."""
    names = list(experiments.get(_experiment(cfg)).derivatives)
    out = {k: np.full(design.n_points, np.nan) for k in names}
    with precision(cfg):
        dtype = dtype_of(cfg)
        for slot in slots(cfg, design, []):
            floats = _device(slot.floats, dtype)
            for pos in _chunks(len(slot.points), chunk):
                got = jax.device_get(
                    _call(
                        "derivatives.values",
                        slot.static,
                        slot.spec,
                        floats,
                        slot.rest,
                        _device(slot.params, dtype, pos),
                    )
                )
                for k in names:
                    out[k][slot.points[pos]] = got[k]
    return out


def derivatives_at(cfgs: list[Config], keys: list[str]) -> list[tuple[dict, dict]]:
    """(values, derivatives) at the run point of each config, all in one compiled call (one model
    per point): designs that differ in their numbers only, as an optimiser's starts do.  Each result
    is shaped as ``derivatives``' for a one-point design."""
    from wr_jax.config.grid import design

    keys = [config_mod.design_key(k, "derivatives") for k in keys]
    names = list(experiments.get(_experiment(cfgs[0])).derivatives)
    with precision(cfgs[0]):
        dtype = dtype_of(cfgs[0])
        sl = [slots(c, design(c), keys)[0] for c in cfgs]
        first = sl[0]
        for s in sl[1:]:
            if (
                s.static != first.static
                or s.spec != first.spec
                or any(not np.array_equal(a, b) for a, b in zip(s.rest, first.rest, strict=True))
            ):
                raise ConfigError(
                    "derivatives: these designs differ in the model's structure; run them apart"
                )

        def stack(trees, join):
            return jax.tree.map(lambda *x: join(x), *trees)

        primal, tangent = jax.device_get(
            _call(
                "derivatives.tangents_per_model",
                first.static,
                first.spec,
                _device(stack([s.floats for s in sl], np.stack), dtype),
                first.rest,
                _device(stack([s.params for s in sl], np.concatenate), dtype),
                _device(stack([s.d_floats for s in sl], np.stack), dtype),
                _device(stack([s.d_params for s in sl], np.concatenate), dtype),
            )
        )
    return [
        ({k: primal[k][i : i + 1] for k in names}, {k: tangent[k][i : i + 1] for k in names})
        for i in range(len(cfgs))
    ]


def finite_differences(cfg: Config, design: Design, keys: list[str], rel_step: float) -> dict:
    """Central differences of the statistics, shaped as ``derivatives``' second result.

    Each parameter moves by ``rel_step`` x its value (x 1 where it is 0) and the whole
    pipeline is rebuilt (the MJCF, MuJoCo's compiler, the RunParams); the runs go through the
    same compiled value program.
    """
    keys = [config_mod.design_key(k, "derivatives") for k in keys]
    names = list(experiments.get(_experiment(cfg)).derivatives)
    out = {k: np.full((design.n_points, len(keys)), np.nan) for k in names}
    with precision(cfg):
        dtype = dtype_of(cfg)
        for slot in slots(cfg, design, []):
            n = len(slot.points)
            for j, key in enumerate(keys):
                runs = []
                for rel in (rel_step, -rel_step):
                    c, cols, h = _shifted(slot.cfg, slot.columns, key, rel, n)
                    floats, _ = _model64(c)
                    p = _params_at(c, cols, key, n, slot.params, np.sign(rel) * h)
                    runs.append(
                        jax.device_get(
                            _call(
                                "derivatives.values",
                                slot.static,
                                slot.spec,
                                _device(floats, dtype),
                                slot.rest,
                                _device(p, dtype),
                            )
                        )
                    )
                for k in names:
                    out[k][slot.points, j] = (runs[0][k] - runs[1][k]) / (2 * h)
    return out


def flat(cfg: Config, design: Design) -> dict[str, np.ndarray]:
    """The sweep's derivative variables (``variables``) at every point, in design order."""
    _, derivs = derivatives(cfg, design, cfg.derivatives)
    return {
        name_of(stat, key): d[:, j]
        for stat, d in derivs.items()
        for j, key in enumerate(cfg.derivatives)
    }


def _experiment(cfg: Config) -> str:
    if not experiments.get(cfg.experiment).derivatives:
        allowed = ", ".join(e for e in experiments.names() if experiments.get(e).derivatives)
        raise ConfigError(
            f"derivatives: experiment {cfg.experiment!r} has none (allowed: {allowed})"
        )
    return cfg.experiment


def check(cfg: Config, keys: list[str], steps: list[float]) -> dict:
    """AD against central differences at the config's run point (float64): the values, the AD
    derivatives, the central differences at each relative step, and the timings (s) of the
    first AD run (with its compile), a second one, and one set of differences."""
    import time

    from wr_jax.config.grid import design as make_design

    cfg = config_mod.with_overrides(cfg, {"sim.precision": "float64"}, keep_sweep=False)
    _experiment(cfg)
    design = make_design(cfg)
    t = time.perf_counter()
    values, ad = derivatives(cfg, design, keys)
    first_s = time.perf_counter() - t
    t = time.perf_counter()
    derivatives(cfg, design, keys)
    again_s = time.perf_counter() - t
    fds = {}
    for h in steps:
        t = time.perf_counter()
        fds[h] = finite_differences(cfg, design, keys, h)
        fd_s = time.perf_counter() - t
    return {
        "config": cfg,
        "values": values,
        "ad": ad,
        "fd": fds,
        "first_s": first_s,
        "again_s": again_s,
        "fd_s": fd_s,
    }
