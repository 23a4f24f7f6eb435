"""wr-jax uncertainty: how much of the map's spread comes from each quantity the paper only
estimates.

The paper estimates the drag coefficient from the literature, reads the pull-out of the
compliant pad from high-speed video, and leaves open when the hydrostatic term acts and what
shape the folded pad takes (docs/model.md, "Readings of the paper").  ``uncertainty.parameters``
gives each such quantity a range (drawn uniformly), a normal distribution ``{mean, sd}``
(``wr-jax fit``'s estimates, correlated by ``uncertainty.correlation``) or a list of readings
(equally likely).
Every point of the sweep's grid then runs the same Saltelli sample of them (SALib's Sobol
sequence, N (D + 2) runs for D parameters, no second-order terms): all in **one engine call**,
batched like any sweep.  Per map point: Sobol indices (first-order S1: the share of the
variance a parameter causes alone; total ST: with all its interactions) with bootstrap
confidence intervals (SALib), and the central ``band`` of the statistic over the 2N
independent draws (the Saltelli A and B rows).

Output (``--out``, default ``sweeps/<name>/uncertainty/``): ``uncertainty.nc`` (the nominal
map with every variable of a sweep, plus ``<statistic>_mean/_std/_low/_high``, ``S1``,
``S1_conf``, ``ST``, ``ST_conf`` over a ``parameter`` dim, ``<statistic>_samples``),
``band.png`` (the map with its band) and ``sobol.png`` (the indices over the map).
"""

from __future__ import annotations

import json
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from wr_jax import config as config_mod
from wr_jax.config import Config, ConfigError


@dataclass(frozen=True)
class Parameter:
    name: str  # as written in the config
    key: str  # dotted key
    low: float | None = None  # a range ...
    high: float | None = None
    readings: tuple = ()  # ... or equally likely readings ...
    mean: float | None = None  # ... or a normal distribution (``wr-jax fit``'s estimates)
    sd: float | None = None

    @property
    def is_range(self) -> bool:
        return not self.readings and self.mean is None

    @property
    def is_normal(self) -> bool:
        return self.mean is not None

    @property
    def drawn(self) -> bool:
        """True where every run has a value of its own (a range or a normal), not a listed one."""
        return not self.readings

    def values(self, u: np.ndarray) -> np.ndarray:
        """The parameter's values at unit draws ``u`` (a reading: the k-th of K for u in [k/K,
        (k+1)/K)).  A normal one's values come from ``normal_values`` (they may be correlated)."""
        if self.is_range:
            assert self.low is not None and self.high is not None  # a range has both ends
            return self.low + u * (self.high - self.low)
        k = np.minimum((u * len(self.readings)).astype(np.int64), len(self.readings) - 1)
        return np.asarray(self.readings, dtype=object)[k]

    def spec(self):
        """The parameter as the config writes it."""
        if self.is_normal:
            return {"mean": self.mean, "sd": self.sd}
        return {"start": self.low, "stop": self.high} if self.is_range else list(self.readings)


# Unit draws are kept this far from 0 and 1 before a normal's inverse CDF (+-4.75 sd): the
# scrambled Sobol points never reach either end, and a draw must stay a finite number.
NORMAL_CLIP = 1e-6


def _is_normal_spec(spec) -> bool:
    return isinstance(spec, dict) and "mean" in spec


def _normal(cfg: Config, name: str, spec: dict) -> Parameter:
    """A checked normal parameter ``{mean, sd}``: a setting the sweep may vary, its mean valid."""
    where = f"uncertainty.parameters.{name}"
    if set(spec) != {"mean", "sd"}:
        raise ConfigError(
            f"{where}: {spec!r}; a normal parameter is {{mean, sd}} (sd > 0), a range "
            "{start, stop}, or a list of readings"
        )
    key = config_mod.resolve_axis(name, "uncertainty.parameters.")
    if not config_mod.is_sweepable(key):
        raise ConfigError(f"{where}: {key} chooses how a run is made; it cannot be drawn")
    try:
        mean, sd = float(spec["mean"]), float(spec["sd"])
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: mean and sd must be numbers (got {spec!r})") from None
    if not (np.isfinite(mean) and np.isfinite(sd) and sd > 0):
        raise ConfigError(f"{where}: mean {mean} and sd {sd}: both finite, sd > 0")
    try:
        config_mod.with_overrides(cfg, {key: mean})
    except ConfigError as err:
        raise ConfigError(f"{where}.mean = {mean!r}: {err}") from None
    return Parameter(name, key, mean=mean, sd=sd)


def parameters(cfg: Config) -> list[Parameter]:
    """The checked uncertain parameters: each a setting the sweep may vary, valid at both ends."""
    from wr_jax.config.grid import checked_axes

    spec = cfg.uncertainty.parameters
    if not spec:
        raise ConfigError(
            "uncertainty.parameters: no parameter to draw (e.g. parameters: "
            "{water.drag_coefficient: {start: 0.56, stop: 0.84}})"
        )
    swept = {config_mod.resolve_axis(name) for name in cfg.sweep}
    normals = {n: _normal(cfg, n, v) for n, v in spec.items() if _is_normal_spec(v)}
    others = {n: v for n, v in spec.items() if n not in normals}
    axes = checked_axes(cfg, sampled=True, spec_of=others, where="uncertainty.parameters")
    made = {}
    for axis, rng in axes:
        if rng is not None:
            made[axis.name] = Parameter(axis.name, axis.key, rng.start, rng.stop)
        elif len(axis.values) < 2:
            raise ConfigError(
                f"uncertainty.parameters.{axis.name}: {list(axis.values)} is one reading; give a "
                "range {start, stop}, a normal {mean, sd} or at least two readings"
            )
        else:
            made[axis.name] = Parameter(axis.name, axis.key, readings=tuple(axis.values))
    out = [normals.get(n) or made[n] for n in spec]  # the config's order
    for p in out:
        if p.key in swept:
            raise ConfigError(
                f"uncertainty.parameters.{p.name}: {p.key} is also a sweep axis; a quantity "
                "is either mapped (sweep) or uncertain (drawn), not both"
            )
    if len({p.key for p in out}) != len(out):
        raise ConfigError(f"uncertainty.parameters: a setting is given twice: {list(spec)}")
    cholesky(cfg, out)
    return out


def cholesky(cfg: Config, params: list[Parameter]) -> np.ndarray:
    """The lower Cholesky factor of ``uncertainty.correlation`` over the normal parameters (in
    their order); the identity where none is given.  ConfigError unless it is a correlation
    matrix: square over the normal parameters, symmetric, unit diagonal, positive definite."""
    n = sum(p.is_normal for p in params)
    rho = cfg.uncertainty.correlation
    if rho is None:
        return np.eye(n)
    r = np.asarray(rho, float)
    names = [p.name for p in params if p.is_normal]
    if r.shape != (n, n):
        raise ConfigError(
            f"uncertainty.correlation: a {r.shape} matrix; it is {n} x {n}, over the normal "
            f"parameters in their order ({', '.join(names) or 'none'})"
        )
    if not (np.allclose(r, r.T, atol=1e-12) and np.allclose(np.diag(r), 1.0, atol=1e-12)):
        raise ConfigError(
            "uncertainty.correlation: a correlation matrix is symmetric with ones on its diagonal"
        )
    try:
        return np.linalg.cholesky(r)
    except np.linalg.LinAlgError:
        raise ConfigError(
            "uncertainty.correlation: not positive definite (two parameters fully correlated? "
            "then draw one of them)"
        ) from None


def normal_values(cfg: Config, params: list[Parameter], u: np.ndarray) -> dict[int, np.ndarray]:
    """Column j -> the normal parameter j's values at the unit draws ``u`` (rows x params): through
    the normal's inverse CDF, correlated by ``uncertainty.correlation``'s Cholesky factor (a
    Gaussian copula).  ConfigError where a draw falls outside what the setting allows."""
    from scipy.stats import norm

    cols = [j for j, p in enumerate(params) if p.is_normal]
    if not cols:
        return {}
    z = norm.ppf(np.clip(u[:, cols], NORMAL_CLIP, 1 - NORMAL_CLIP)) @ cholesky(cfg, params).T
    out = {}
    for i, j in enumerate(cols):
        p = params[j]
        assert p.mean is not None and p.sd is not None
        v = p.mean + p.sd * z[:, i]
        for edge in (float(v.min()), float(v.max())):
            try:
                config_mod.with_overrides(cfg, {p.key: edge})
            except ConfigError as err:
                raise ConfigError(
                    f"uncertainty.parameters.{p.name}: a draw of {edge:.6g} (mean "
                    f"{p.mean:g}, {(edge - p.mean) / p.sd:+.2f} sd) is outside what the setting "
                    f"allows ({err}); give a smaller sd or a range"
                ) from None
        out[j] = v
    return out


def check(cfg: Config) -> list[Parameter]:
    """ConfigError unless ``cfg`` can run: the fixed base on a grid, valid parameters."""
    if cfg.experiment != "fixed":
        raise ConfigError(
            f"experiment: {cfg.experiment!r}; the uncertainty study analyses fixed-base statistics "
            "(experiment: fixed)"
        )
    if cfg.sampling.method != "grid":
        raise ConfigError(
            f"sampling.method: {cfg.sampling.method!r}; the map of an uncertainty study is a grid "
            "(the parameters are drawn by uncertainty.samples)"
        )
    if cfg.derivatives:
        raise ConfigError(
            "derivatives: an uncertainty study does not take derivatives; run them as a sweep"
        )
    return parameters(cfg)


def problem(params: list[Parameter]) -> dict:
    """SALib's problem: every parameter on [0, 1] (ranges and readings are mapped from there)."""
    return {
        "num_vars": len(params),
        "names": [p.name for p in params],
        "bounds": [[0.0, 1.0]] * len(params),
    }


def unit_sample(cfg: Config, params: list[Parameter]) -> np.ndarray:
    """(N (D + 2), D) Saltelli rows in [0, 1]: per base row, A, the D mixed rows AB_i, then B."""
    from SALib.sample import sobol as saltelli

    return saltelli.sample(
        problem(params), cfg.uncertainty.samples, calc_second_order=False, seed=cfg.uncertainty.seed
    )


def design(cfg: Config, params: list[Parameter], u: np.ndarray):
    """(combined Design, map Design): the map's nominal points, then every map point x every row of
    ``u``."""
    from wr_jax.config.grid import Axis, Design
    from wr_jax.config.grid import design as map_design

    grid = map_design(cfg)
    n_map, n_rows = grid.n_points, len(u)
    ax, cols = (
        list(grid.axes),
        [
            np.concatenate([grid.index[:, j], np.repeat(grid.index[:, j], n_rows)])
            for j in range(len(grid.axes))
        ],
    )
    normal = normal_values(cfg, params, u)
    for j, p in enumerate(params):
        nominal = config_mod.get(cfg, p.key)
        if p.drawn:  # the drawn values, then the config's own value as the last entry
            values = list(normal[j] if p.is_normal else p.values(u[:, j])) + [nominal]
            col = np.concatenate([np.full(n_map, n_rows), np.tile(np.arange(n_rows), n_map)])
        else:
            values = list(p.readings) + ([nominal] if nominal not in p.readings else [])
            drawn = np.minimum((u[:, j] * len(p.readings)).astype(np.int64), len(p.readings) - 1)
            col = np.concatenate([np.full(n_map, values.index(nominal)), np.tile(drawn, n_map)])
        ax.append(Axis(p.name, p.key, tuple(values)))
        cols.append(col)
    return Design(ax, np.stack(cols, axis=-1), sampled=True), grid


def indices(y: np.ndarray, params: list[Parameter], seed: int) -> dict[str, np.ndarray]:
    """S1, S1_conf, ST, ST_conf (each (D,)) of one map point's Saltelli outputs ``y`` (NaN if any
    run failed)."""
    from SALib.analyze import sobol

    if not np.all(np.isfinite(y)) or np.ptp(y) == 0:
        nan = np.full(len(params), np.nan)
        return {"S1": nan, "S1_conf": nan, "ST": nan, "ST_conf": nan}
    # SALib seeds its bootstrap only for a truthy seed (0 would mean numpy's global state): seed +
    # 1.
    res = sobol.analyze(problem(params), y, calc_second_order=False, seed=seed + 1)
    return {k: np.asarray(res[k], float) for k in ("S1", "S1_conf", "ST", "ST_conf")}


def run(cfg: Config, quiet: bool = False):
    """The study as an xarray Dataset (see the module's docstring)."""
    from wr_jax.engine.runner import run as run_engine
    from wr_jax.experiments import fixed
    from wr_jax.output import results

    params = check(cfg)
    u = unit_sample(cfg, params)
    combined, grid = design(cfg, params, u)
    t0 = time.perf_counter()
    flat, info = run_engine(cfg, combined, quiet=quiet)
    wall = time.perf_counter() - t0
    n_map, n_rows, d = grid.n_points, len(u), len(params)
    info.n_points = n_map
    ds = results.to_dataset(cfg, grid, {k: v[:n_map] for k, v in flat.items()}, info)
    stat = cfg.uncertainty.statistic
    units, desc = fixed.VARIABLES[stat]
    y = np.where(flat["valid"][n_map:], flat[stat][n_map:].astype(float), np.nan).reshape(
        n_map, n_rows
    )
    draws = y.reshape(n_map, -1, d + 2)[:, :, [0, -1]].reshape(
        n_map, -1
    )  # the A and B rows: independent
    lo_q, hi_q = (1 - cfg.uncertainty.band) / 2, (1 + cfg.uncertainty.band) / 2
    dims, shape = [a.name for a in grid.axes], [len(a.values) for a in grid.axes]
    idx = [indices(row, params, cfg.uncertainty.seed) for row in y]
    with warnings.catch_warnings():  # a point whose every run failed is NaN, not a warning
        warnings.simplefilter("ignore", RuntimeWarning)
        summary_vars = {
            f"{stat}_mean": (np.nanmean(draws, axis=1), f"mean {stat} over the drawn parameters"),
            f"{stat}_std": (
                np.nanstd(draws, axis=1),
                f"standard deviation of {stat} over the drawn parameters",
            ),
            f"{stat}_low": (np.nanquantile(draws, lo_q, axis=1), f"{lo_q:.3g} quantile of {stat}"),
            f"{stat}_high": (np.nanquantile(draws, hi_q, axis=1), f"{hi_q:.3g} quantile of {stat}"),
        }
    for name, (v, long) in summary_vars.items():
        ds[name] = (dims, v.reshape(shape), {"units": units, "long_name": long})
    ds[f"{stat}_samples"] = (
        dims + ["draw"],
        draws.reshape(*shape, -1),
        {"units": units, "long_name": f"{stat} of the 2N independent draws (Saltelli A, B rows)"},
    )
    for k, long in (
        ("S1", "first-order Sobol index"),
        ("S1_conf", "S1's bootstrap 95% half-width"),
        ("ST", "total Sobol index"),
        ("ST_conf", "ST's bootstrap 95% half-width"),
    ):
        ds[k] = (
            dims + ["parameter"],
            np.stack([i[k] for i in idx]).reshape(*shape, d),
            {"units": "1", "long_name": f"{long} of {stat}"},
        )
    ds["runs_invalid"] = (
        dims,
        np.isnan(y).sum(axis=1).reshape(shape),
        {
            "units": "1",
            "long_name": "drawn runs that did not finish valid (their point's indices are NaN)",
        },
    )
    ds = ds.assign_coords(
        parameter=(
            "parameter",
            [p.name for p in params],
            {"long_name": "uncertain parameter (dotted key in the attribute 'keys')"},
        )
    )
    ds.attrs.update(
        {
            "title": f"wr_jax uncertainty study '{cfg.name}'",
            "uncertainty_statistic": stat,
            "uncertainty_samples": cfg.uncertainty.samples,
            "uncertainty_runs": int(len(flat["valid"])),
            "uncertainty_band": cfg.uncertainty.band,
            "uncertainty_wall_s": wall,
            "uncertainty_parameters": json.dumps({p.name: p.spec() for p in params}),
            "uncertainty_correlation": json.dumps(cfg.uncertainty.correlation),
            "keys": json.dumps([p.key for p in params]),
        }
    )
    return ds


def summary(ds) -> str:
    """Per footpad: the band's width range, and the parameter with the largest total index."""
    stat = ds.attrs["uncertainty_statistic"]
    units = ds[stat].attrs["units"]
    lines = [
        f"{ds.attrs['uncertainty_runs']} runs ({ds.attrs['uncertainty_samples']} base samples x "
        f"{ds.sizes['parameter'] + 2} per point) in {ds.attrs['uncertainty_wall_s']:.1f} s; "
        f"{int(ds['runs_invalid'].sum())} invalid"
    ]
    groups = (
        [(f"{p} footpad", ds.sel(footpad=p)) for p in ds["footpad"].values]
        if "footpad" in ds.dims
        else [("all", ds)]
    )
    for label, part in groups:
        width = (part[f"{stat}_high"] - part[f"{stat}_low"]).values
        st = part["ST"].mean([d for d in part["ST"].dims if d != "parameter"])
        order = np.argsort(-st.values)
        ranked = ", ".join(f"{ds['parameter'].values[i]} {st.values[i]:.2f}" for i in order)
        lines.append(
            f"  {label}: {ds.attrs['uncertainty_band']:.0%} band of {stat} {np.nanmin(width):.4g} "
            "to "
            f"{np.nanmax(width):.4g} {units} wide; mean total index: {ranked}"
        )
        line = (
            part.squeeze()
        )  # a map over frequency alone (one height): a table, and where the weight is carried
        if line[stat].dims == ("frequency",):
            lines += _table(line, stat)
            if stat == "lift":
                carried = {
                    k: _first_carrying(line, k) for k in (stat, f"{stat}_low", f"{stat}_high")
                }
                lines.append(
                    f"    lowest map frequency carrying the weight: {carried[stat]} nominal, "
                    f"{carried[stat + '_low']} at the band's low edge, {carried[stat + '_high']} "
                    "at its high "
                    "edge"
                )
    return "\n".join(lines)


def _table(line, stat: str) -> list[str]:
    """Per frequency: nominal, band, and each parameter's total index +- its bootstrap
    half-width."""
    names = list(line["parameter"].values)
    out = [
        f"    {'Hz':>5} {'nominal':>8} {'low':>8} {'high':>8}  "
        + "  ".join(f"ST {n}" for n in names)
    ]
    for i, f in enumerate(line["frequency"].values):
        st = "  ".join(
            f"{line['ST'].values[i, j]:.3f}+-{line['ST_conf'].values[i, j]:.3f}".rjust(len(n) + 3)
            for j, n in enumerate(names)
        )
        out.append(
            f"    {f:>5g} {line[stat].values[i]:8.4f} {line[stat + '_low'].values[i]:8.4f} "
            f"{line[stat + '_high'].values[i]:8.4f}  {st}"
        )
    return out


def _first_carrying(part, name: str) -> str:
    ok = part[name].values >= float(part["weight"])
    return f"{part['frequency'].values[np.argmax(ok)]:g} Hz" if ok.any() else "none"


def write(ds, folder: Path) -> list[Path]:
    from wr_jax.output import plots, results

    folder.mkdir(parents=True, exist_ok=True)
    results.write(ds, folder / "uncertainty.nc")
    plots.uncertainty_band(ds, folder / "band.png")
    plots.sobol_indices(ds, folder / "sobol.png")
    return [folder / "uncertainty.nc", folder / "band.png", folder / "sobol.png"]
