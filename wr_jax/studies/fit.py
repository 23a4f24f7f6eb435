"""wr-jax fit: the model's constants calibrated to a prototype's measurements (docs/fit.md).

A table of measurements (``fit.data``: one row a measured point, its swept settings and the
measured statistics, optionally their standard deviations) and the constants to fit
(``fit.parameters``, each within bounds) give a weighted nonlinear least-squares problem:

    minimise  sum_rows,stats ((model(theta) - measured) / sd)^2   over theta in its bounds,

solved by scipy's trust-region reflective ``least_squares`` with the exact Jacobian of every
row: the derivative programs' forward-mode AD through the rollout
(``wr_jax.studies.sensitivity``), the values and all the parameters' tangents in one compiled
call.  Several starts (``fit.starts``) where the problem may have several minima.

The error bars are the linearised ones: cov = s^2 (J^T W J)^-1 at the estimate, with s^2 = 1
where every row has its sd, and s^2 = chi^2 / dof (the residual scale estimated from the fit,
and said so) where none has.  Identifiability: the weighted Jacobian, each column scaled by its
parameter's size, has singular values S_i; the direction v_i is determined to a relative
standard error s / S_i.  A direction past ``fit.max_relative_error`` is not determined by the
data: the parameters that make it up (|v_ik|^2 >= IDENTIFIED_SHARE) are flagged, get no error
bar, and the others' errors are those with the flagged ones held at their values.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from wr_jax import config as config_mod
from wr_jax import experiments
from wr_jax.config import DESIGN_PARAMETERS, Config, ConfigError
from wr_jax.config.grid import Design
from wr_jax.output.derivatives import value_of

# A parameter whose share |v_ik|^2 of an undetermined direction reaches this is flagged with it.
IDENTIFIED_SHARE = 0.1
# A direction's singular value below this fraction of the largest is numerically zero (float32
# statistics: their derivatives carry ~1e-6 of relative rounding).
SINGULAR_FLOOR = 1e-6
# A residual of a run that did not finish (non-finite) while the optimiser explores: large, so
# the trust region steps back, finite, so the optimiser can go on.
NON_FINITE_RESIDUAL = 1e6
# Known settings a fit cannot take, and why (the rest: not a design parameter at all).
NOT_DERIVABLE = {
    "water.seal_coefficient": "the cavity's seal is a switch in time: the statistic's "
    "derivative with respect to it is zero almost everywhere",
    "water.n_strips": "a whole number (the strip count) has no derivative",
    "sim.timestep": "a numerical setting, not a constant of the robot or the water",
}


@dataclass(frozen=True)
class Parameter:
    name: str  # as written in fit.parameters
    key: str  # the config key it sets (water.footpads.<pad> for a pad's ratio)
    derivative: str  # the DESIGN_PARAMETERS key whose derivative it takes
    low: float
    high: float
    pad: str | None = None  # a pad's ratio: only rows of this footpad feel it


@dataclass
class Data:
    """The measurements: rows as a sampled design, the measured statistics and their sd."""

    path: str
    design: Design  # one point per row: an axis per row column
    stats: list[str]  # the measured statistics
    y: np.ndarray  # (rows, stats)
    sd: np.ndarray | None  # (rows, stats), or None: the scale is estimated
    footpads: np.ndarray  # (rows,) each row's footpad

    @property
    def n_rows(self) -> int:
        return len(self.y)

    @property
    def columns(self) -> list[str]:
        """The row columns as written."""
        return [a.name for a in self.design.axes]

    @property
    def keys(self) -> list[str]:
        """Their dotted keys."""
        return [a.key for a in self.design.axes]


@dataclass
class Start:
    theta0: np.ndarray
    theta: np.ndarray
    cost: float  # chi^2 / 2 (weighted) or RSS / 2
    evaluations: int
    status: str


@dataclass
class Result:
    cfg: Config
    data: Data
    params: list[Parameter]
    theta: np.ndarray
    se: np.ndarray  # NaN where not identified
    low: np.ndarray  # the confidence interval (NaN where not identified)
    high: np.ndarray
    correlation: np.ndarray  # (P, P), NaN rows where not identified
    covariance: np.ndarray
    identified: np.ndarray  # (P,) bool
    at_bound: np.ndarray  # (P,) bool
    chi2: float  # sum of squared weighted residuals (RSS where no sd)
    dof: int
    scale_estimated: bool
    s2: float
    singular: np.ndarray  # singular values of the weighted, scaled Jacobian
    directions: np.ndarray  # (P, P) columns: the right singular vectors
    undetermined: list[str]  # one line per undetermined direction
    model: np.ndarray  # (rows, stats) the fitted model's values
    band: np.ndarray  # (rows, stats) the half-width of the fitted values' interval
    starts: list[Start] = field(default_factory=list)
    wall_s: float = 0.0

    @property
    def residuals(self) -> np.ndarray:
        """(rows, stats) (model - measured) / sd, or / s where the scale is estimated."""
        r = self.model - self.data.y
        return r / self.data.sd if self.data.sd is not None else r / math.sqrt(self.s2)


# ---------------------------------------------------------------------------------- the input


def parameters(cfg: Config, data: Data) -> list[Parameter]:
    """The checked ``fit.parameters``: derivable, not a row column, bounds valid settings."""
    spec = cfg.fit.parameters
    if not spec:
        raise ConfigError(
            "fit.parameters: nothing to fit (e.g. parameters: {water.drag_coefficient: [0.3, 1.5]})"
        )
    out = []
    for name, (lo, hi) in spec.items():
        where = f"fit.parameters.{name}"
        p = _parameter(cfg, data, name, lo, hi, where)
        if p.key in data.keys:
            raise ConfigError(
                f"{where}: {p.key} is a column of the data ({data.path}); a setting is either "
                "measured at (a column) or fitted, not both"
            )
        for edge in (lo, hi):
            try:
                set_values(cfg, [p], [edge])
            except ConfigError as err:
                raise ConfigError(
                    f"{where} = [{lo}, {hi}]: {edge} is not allowed ({err})"
                ) from None
        out.append(p)
    if len({p.key for p in out}) != len(out):
        raise ConfigError(f"fit.parameters: a setting is given twice: {list(spec)}")
    return out


def _parameter(cfg: Config, data: Data, name: str, lo: float, hi: float, where: str) -> Parameter:
    if name.startswith("water.footpads."):
        pad = name.removeprefix("water.footpads.")
        if pad not in cfg.water.footpads:
            raise ConfigError(
                f"{where}: no footpad {pad!r} (water.footpads has {', '.join(cfg.water.footpads)})"
            )
        if pad not in set(data.footpads):
            raise ConfigError(
                f"{where}: no row of the data runs the {pad} pad, so nothing measures its ratio"
            )
        return Parameter(name, name, "pullout_ratio", lo, hi, pad)
    try:
        key = config_mod.design_key(name, where)
    except ConfigError:
        try:
            key = config_mod.resolve_axis(name, f"{where}: ")
        except ConfigError:
            key = name
        why = NOT_DERIVABLE.get(
            key, "it is not a design parameter, so the derivative programs do not differentiate it"
        )
        allowed = ", ".join(DESIGN_PARAMETERS) + ", water.footpads.<pad>"
        raise ConfigError(f"{where}: {key} cannot be fitted: {why} (allowed: {allowed})") from None
    if key == "pullout_ratio":
        pads = sorted(set(data.footpads))
        if len(pads) > 1:
            raise ConfigError(
                f"{where}: pullout_ratio is each row's own footpad's ratio, and the rows run "
                f"{', '.join(pads)}; name the pad: water.footpads.{pads[-1]}"
            )
        return Parameter(name, f"water.footpads.{pads[0]}", key, lo, hi, pads[0])
    return Parameter(name, key, key, lo, hi)


def set_values(cfg: Config, params: list[Parameter], theta) -> Config:
    """``cfg`` (its sweep dropped) with each parameter at its value in ``theta`` (validated)."""
    overrides: dict = {}
    pads = dict(cfg.water.footpads)
    for p, v in zip(params, theta, strict=True):
        if p.pad is not None:
            pads[p.pad] = float(v)
        else:
            overrides[p.key] = float(v)
    if pads != cfg.water.footpads:
        overrides["water.footpads"] = pads
    return config_mod.with_overrides(cfg, overrides, keep_sweep=False)


def read_data(cfg: Config, path: str | Path) -> Data:
    """The measurements of ``path`` (CSV, ``#`` comment lines): checked, one line per fault."""
    import pandas as pd

    from wr_jax.config.grid import Axis

    where = f"fit.data {str(path)!r}"
    try:
        table = pd.read_csv(path, comment="#", skipinitialspace=True)
    except FileNotFoundError:
        raise ConfigError(f"{where}: no such file") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
        raise ConfigError(f"{where}: not a CSV table ({str(err).splitlines()[0]})") from None
    exp = experiments.get(cfg.experiment)
    if not exp.derivatives:
        allowed = ", ".join(e for e in experiments.names() if experiments.get(e).derivatives)
        raise ConfigError(
            f"experiment: {cfg.experiment!r} has no derivatives to fit with (allowed: {allowed})"
        )
    known = list(exp.derivatives)
    stats = [c for c in table.columns if c in known]
    sds = [c for c in table.columns if c.endswith("_sd")]
    columns = [c for c in table.columns if c not in stats and c not in sds]
    if not stats:
        raise ConfigError(
            f"{where}: no measured statistic among its columns {list(table.columns)} (the "
            f"{cfg.experiment} experiment's: {', '.join(known)})"
        )
    for c in sds:
        if c.removesuffix("_sd") not in stats:
            raise ConfigError(f"{where}: column {c!r} is the sd of a statistic the table lacks")
    if sds and len(sds) != len(stats):
        missing = [s for s in stats if f"{s}_sd" not in sds]
        raise ConfigError(
            f"{where}: {', '.join(missing)} without an sd column; give every measured statistic "
            "its <statistic>_sd or none (then the residual scale is estimated)"
        )
    if not sds and len(stats) > 1:
        raise ConfigError(
            f"{where}: {', '.join(stats)} without sd columns; statistics of different units need "
            "their sd (<statistic>_sd) to be weighed against each other"
        )
    keys = []
    for c in columns:
        try:
            key = config_mod.resolve_axis(c, f"{where}: column ")
        except ConfigError as err:
            raise ConfigError(
                f"{err}; a column is a swept setting (alias or dotted key), a statistic "
                f"({', '.join(known)}) or <statistic>_sd"
            ) from None
        if not config_mod.is_sweepable(key):
            raise ConfigError(f"{where}: column {c!r}: {key} cannot vary between rows")
        keys.append(key)
    if len(set(keys)) != len(keys):
        raise ConfigError(f"{where}: a setting has two columns: {columns}")
    if len(table) == 0:
        raise ConfigError(f"{where}: no rows")
    for c in stats + sds:
        bad = pd.to_numeric(table[c], errors="coerce")
        at = np.nonzero(~np.isfinite(bad.to_numpy(float)))[0]
        if len(at):
            raise ConfigError(
                f"{where}: row {at[0] + 1}, column {c!r}: {table[c].iloc[at[0]]!r} is not a finite "
                "number"
            )
        if c in sds and (bad <= 0).any():
            i = int(np.argmax((bad <= 0).to_numpy()))
            raise ConfigError(
                f"{where}: row {i + 1}, column {c!r}: {bad.iloc[i]!r}; an sd is positive"
            )
    axes, index = [], []
    for c, key in zip(columns, keys, strict=True):
        col = table[c]
        if col.isna().any():
            i = int(np.argmax(col.isna().to_numpy()))
            raise ConfigError(f"{where}: row {i + 1}, column {c!r}: empty (NaN)")
        values = list(dict.fromkeys(col.tolist()))
        for v in values:
            if isinstance(v, float) and not math.isfinite(v):
                raise ConfigError(f"{where}: column {c!r}: {v} is not a finite number")
            try:
                config_mod.with_overrides(cfg, {key: v}, keep_sweep=False)
            except ConfigError as err:
                i = int(np.argmax((col == v).to_numpy()))
                raise ConfigError(f"{where}: row {i + 1}, column {c!r} = {v!r}: {err}") from None
        axes.append(Axis(c, key, tuple(values)))
        index.append([values.index(v) for v in col.tolist()])
    n = len(table)
    design = Design(axes, np.asarray(index, np.int64).T.reshape(n, len(axes)), sampled=True)
    footpads = _footpads(cfg, design)
    y = table[stats].to_numpy(float)
    sd = table[[f"{s}_sd" for s in stats]].to_numpy(float) if sds else None
    return Data(str(path), design, stats, y, sd, footpads)


def check(cfg: Config, data: Data) -> list[Parameter]:
    """The fit's parameters, once the data and the parameters are known to make a problem."""
    params = parameters(cfg, data)
    n = data.y.size
    if n <= len(params):
        raise ConfigError(
            f"fit.data {data.path!r}: {n} measured values for {len(params)} parameters; a fit "
            "needs more values than parameters (at least one degree of freedom)"
        )
    return params


# ------------------------------------------------------------------------------ the problem


def evaluate(cfg: Config, data: Data, params: list[Parameter], theta) -> tuple:
    """(values (rows, stats), Jacobian (rows, stats, P)) of the model at ``theta``: the
    derivative programs' values and exact tangents, one compiled call per model."""
    from wr_jax.studies.sensitivity import derivatives

    keys = list(dict.fromkeys(p.derivative for p in params))
    values, derivs = derivatives(set_values(cfg, params, theta), data.design, keys)
    y = np.stack([values[s] for s in data.stats], axis=1)
    jac = np.zeros((data.n_rows, len(data.stats), len(params)))
    for j, p in enumerate(params):
        mask = np.ones(data.n_rows) if p.pad is None else (data.footpads == p.pad).astype(float)
        for i, s in enumerate(data.stats):
            jac[:, i, j] = derivs[s][:, keys.index(p.derivative)] * mask
    return y, jac


def weights(data: Data) -> np.ndarray:
    """(rows, stats) each residual's weight, 1 / sd (1 where the scale is estimated)."""
    return 1.0 / data.sd if data.sd is not None else np.ones_like(data.y)


class _Problem:
    """The weighted residuals and their Jacobian for scipy, one model evaluation per theta.

    ``free`` picks the parameters the optimiser moves; the others stay at ``theta0``'s values
    (a parameter no row responds to: a zero column only slows the trust region down)."""

    def __init__(self, cfg: Config, data: Data, params: list[Parameter], theta0, free=None):
        self.cfg, self.data, self.params = cfg, data, params
        self.theta0 = np.asarray(theta0, float)
        self.free = np.arange(len(params)) if free is None else np.asarray(free)
        self.w = weights(data)
        self.evaluations = 0
        self._at: tuple | None = None

    def full(self, x) -> np.ndarray:
        theta = self.theta0.copy()
        theta[self.free] = x
        return theta

    def _eval(self, x):
        key = tuple(np.asarray(x, float))
        if self._at is None or self._at[0] != key:
            self.evaluations += 1
            y, jac = evaluate(self.cfg, self.data, self.params, self.full(x))
            self._at = (key, y, jac)
        return self._at[1], self._at[2]

    def residuals(self, x):
        y, _ = self._eval(x)
        r = ((y - self.data.y) * self.w).ravel()
        return np.where(np.isfinite(r), r, NON_FINITE_RESIDUAL)

    def jacobian(self, x):
        y, jac = self._eval(x)
        j = (jac * self.w[:, :, None]).reshape(-1, len(self.params))[:, self.free]
        return np.where(np.isfinite(j), j, 0.0)


def _starts(cfg: Config, params: list[Parameter]) -> np.ndarray:
    """(starts, P): the config's own values (clipped into the bounds), then uniform draws."""
    lo, hi = np.array([p.low for p in params]), np.array([p.high for p in params])
    own = np.array([_value(cfg, p) for p in params])
    draws = np.random.default_rng(cfg.fit.seed).uniform(lo, hi, (cfg.fit.starts - 1, len(params)))
    return np.vstack([np.clip(own, lo, hi)[None], draws])


def _value(cfg: Config, p: Parameter) -> float:
    if p.pad is not None:
        return float(cfg.water.footpads[p.pad])
    return value_of(cfg, p.key)


def run(cfg: Config, data: Data, progress=None) -> Result:
    """The fit (see the module's docstring); ``progress(start, evaluations, cost)`` after each."""
    from scipy.optimize import least_squares

    params = check(cfg, data)
    t0 = time.perf_counter()
    lo, hi = np.array([p.low for p in params]), np.array([p.high for p in params])
    starts = []
    for k, theta0 in enumerate(_starts(cfg, params)):
        prob = _Problem(cfg, data, params, theta0)
        first = prob.residuals(theta0)
        if k == 0 and not np.all(first < NON_FINITE_RESIDUAL):
            bad = np.nonzero(~(first < NON_FINITE_RESIDUAL))[0][0] // len(data.stats)
            raise ConfigError(
                f"fit.data {data.path!r}: row {bad + 1}: the model's run at the start is not "
                "valid (no finite statistic); drop the row or change the start"
            )
        free = np.nonzero(np.any(prob.jacobian(theta0) != 0, axis=0))[0]
        held = _Problem(cfg, data, params, theta0, free)
        held.evaluations = prob.evaluations
        held._at = prob._at if len(free) == len(params) else None
        theta, cost = theta0.copy(), 0.5 * float(first @ first)
        status = "no parameter moves any row: nothing to fit"
        if len(free):
            sol = least_squares(
                held.residuals,
                theta0[free],
                jac=held.jacobian,
                bounds=(lo[free], hi[free]),
                method="trf",
                x_scale="jac",
                max_nfev=cfg.fit.max_evaluations,
            )
            theta, cost, status = held.full(sol.x), float(sol.cost), sol.message
        starts.append(Start(theta0, theta, cost, held.evaluations, status))
        if progress is not None:
            progress(k, held.evaluations, 2 * cost)
    best = min(starts, key=lambda s: s.cost)
    res = _errors(cfg, data, params, best.theta)
    res.starts, res.wall_s = starts, time.perf_counter() - t0
    return res


def _errors(cfg: Config, data: Data, params: list[Parameter], theta: np.ndarray) -> Result:
    """The estimate's linearised errors, identifiability and band at ``theta``."""
    from scipy import stats as st

    y, jac = evaluate(cfg, data, params, theta)
    w = weights(data)
    r = ((y - data.y) * w).ravel()
    jw = (jac * w[:, :, None]).reshape(-1, len(params))
    n, p_count = r.size, len(params)
    dof = n - p_count
    chi2 = float(r @ r)
    scale_estimated = data.sd is None
    s2 = chi2 / dof if scale_estimated else 1.0
    lo, hi = np.array([p.low for p in params]), np.array([p.high for p in params])
    ident = identify(jw, theta, hi - lo, s2, cfg.fit.max_relative_error)
    identified, cov = ident.identified, ident.covariance
    lines = [
        _undetermined_line(params, ident.directions[:, i], who, ident.relative_error[i], jw)
        for i, who in ident.undetermined
    ]
    se = np.sqrt(np.diag(cov))
    ok = np.nonzero(identified)[0]
    q = (
        st.t.ppf((1 + cfg.fit.level) / 2, dof)
        if scale_estimated
        else st.norm.ppf((1 + cfg.fit.level) / 2)
    )
    with np.errstate(invalid="ignore"):
        corr = cov / np.outer(se, se)
    at_bound = np.isclose(theta, lo, rtol=0, atol=1e-6 * (hi - lo)) | np.isclose(
        theta, hi, rtol=0, atol=1e-6 * (hi - lo)
    )
    # The fitted values' band: q sqrt(diag(J C J^T)) over the identified parameters.
    jo = jac[:, :, ok]
    var = np.einsum("rsi,ij,rsj->rs", jo, cov[np.ix_(ok, ok)], jo) if len(ok) else np.zeros_like(y)
    return Result(
        cfg,
        data,
        params,
        theta,
        se,
        theta - q * se,
        theta + q * se,
        corr,
        cov,
        identified,
        at_bound,
        chi2,
        dof,
        scale_estimated,
        s2,
        ident.singular,
        ident.directions,
        lines,
        y,
        q * np.sqrt(np.maximum(var, 0.0)),
    )


@dataclass
class Identifiability:
    singular: np.ndarray  # singular values of the weighted Jacobian, columns scaled by size
    directions: np.ndarray  # (P, P): column i the direction of singular value i
    relative_error: np.ndarray  # s / S_i: each direction's relative standard error
    undetermined: list  # (direction i, parameter indices making it up) past the limit
    identified: np.ndarray  # (P,) bool
    covariance: np.ndarray  # s^2 (J^T W J)^-1 over the identified parameters, NaN elsewhere


def identify(
    jw: np.ndarray, theta: np.ndarray, width: np.ndarray, s2: float, max_relative_error: float
) -> Identifiability:
    """Which parameters the weighted Jacobian ``jw`` (residuals x P) determines, and their
    covariance.  Column k is scaled by the parameter's size (|theta_k|, or its bounds' ``width``
    where theta_k = 0) so the singular values compare relative changes; direction i is
    determined to s / S_i of the parameters' values."""
    p_count = jw.shape[1]
    size = np.where(theta != 0, np.abs(theta), width)
    _, sing, vt = np.linalg.svd(jw * size, full_matrices=False)
    smax = sing.max() if sing.size and sing.max() > 0 else 1.0
    with np.errstate(divide="ignore"):
        rel = np.where(sing > SINGULAR_FLOOR * smax, math.sqrt(s2) / sing, np.inf)
    identified = np.ones(p_count, bool)
    undetermined = []
    for i in np.nonzero(rel > max_relative_error)[0]:
        who = np.nonzero(vt[i] ** 2 >= IDENTIFIED_SHARE)[0]
        identified[who] = False
        undetermined.append((int(i), who))
    cov = np.full((p_count, p_count), np.nan)
    ok = np.nonzero(identified)[0]
    if len(ok):
        sub = jw[:, ok]
        cov[np.ix_(ok, ok)] = s2 * np.linalg.inv(sub.T @ sub)
    return Identifiability(sing, vt.T, rel, undetermined, identified, cov)


def _undetermined_line(params, v, who, rel_err, jw) -> str:
    names = [params[k].name for k in who]
    if len(who) == 1 and not np.any(jw[:, who[0]]):
        return f"{names[0]}: not determined by the data (its derivative is 0 at every row)"
    err = (
        "its singular value is numerically 0"
        if not np.isfinite(rel_err)
        else f"relative standard error {rel_err:.0%}"
    )
    if len(who) == 1:
        return f"{names[0]}: not determined by the data ({err})"
    combo = " ".join(f"{v[k]:+.2f} {params[k].name}" for k in who)
    return (
        f"{' and '.join(names)} trade off: the data do not determine the direction {combo} "
        f"(relative changes; {err}), only other combinations"
    )


# ---------------------------------------------------------------------------------- reports


def summary(res: Result) -> str:
    cfg, data = res.cfg, res.data
    lines = [
        f"{cfg.name}: {data.n_rows} rows x {len(data.stats)} statistic(s) "
        f"({', '.join(data.stats)}) from {data.path}; {len(res.params)} parameters, "
        f"{len(res.starts)} start(s), {sum(s.evaluations for s in res.starts)} evaluations in "
        f"{res.wall_s:.1f} s",
    ]
    if res.scale_estimated:
        lines.append(
            f"  no sd in the data: the residual scale is estimated from the fit, s = "
            f"{math.sqrt(res.s2):.4g} (RSS {res.chi2:.4g}, {res.dof} degrees of freedom)"
        )
    else:
        from scipy.stats import chi2 as chi2_dist

        lines.append(
            f"  chi^2 = {res.chi2:.4g} for {res.dof} degrees of freedom (chi^2/dof "
            f"{res.chi2 / res.dof:.3g}, p = {chi2_dist.sf(res.chi2, res.dof):.3g})"
        )
    lvl = f"{cfg.fit.level:.0%}"
    for j, p in enumerate(res.params):
        units = DESIGN_PARAMETERS.get(p.derivative, ("", "1"))[1]
        units = "" if units == "1" else f" {units}"
        start = res.starts[0].theta0[j]
        if not res.identified[j]:
            lines.append(
                f"  {p.name} = {res.theta[j]:.5g}{units}: NOT DETERMINED by the data (no error "
                f"bar; start {start:.5g})"
            )
            continue
        bound = " AT ITS BOUND: the interval does not hold there" if res.at_bound[j] else ""
        lines.append(
            f"  {p.name} = {res.theta[j]:.5g} +- {res.se[j]:.2g}{units} ({lvl}: "
            f"{res.low[j]:.5g} to {res.high[j]:.5g}; start {start:.5g}){bound}"
        )
    lines += [f"  {line}" for line in res.undetermined]
    if res.undetermined and res.identified.any():
        lines.append("  the other parameters' errors hold the undetermined ones at their values")
    ok = np.nonzero(res.identified)[0]
    for a in range(len(ok)):
        for b in range(a + 1, len(ok)):
            c = res.correlation[ok[a], ok[b]]
            if abs(c) >= 0.9:
                lines.append(
                    f"  {res.params[ok[a]].name} and {res.params[ok[b]].name} are correlated "
                    f"{c:+.2f}: a combination is better known than either"
                )
    costs = np.array([s.cost for s in res.starts])
    other = [k for k, s in enumerate(res.starts) if s.cost > costs.min() * 1.01 + 1e-12]
    if other:
        lines.append(
            f"  {len(other)} of {len(res.starts)} starts ended at a higher minimum "
            f"(chi^2 {', '.join(f'{2 * res.starts[k].cost:.4g}' for k in other)})"
        )
    return "\n".join(lines)


def fitted_config(res: Result) -> dict:
    """The config at the estimates (its sweep kept), with the fit's uncertainty as an
    ``uncertainty:`` section: a normal {mean, sd} per determined parameter and their
    correlation."""
    cfg = res.cfg
    at = set_values(cfg, res.params, res.theta)
    data = at.model_dump(mode="json")
    data["sweep"] = cfg.sweep
    data["name"] = f"{cfg.name}_fitted"
    data["fit"] = config_mod.Config.model_fields["fit"].default.model_dump(mode="json")
    ok = [j for j in range(len(res.params)) if res.identified[j]]
    unc = dict(data["uncertainty"])
    unc["parameters"] = {
        res.params[j].key: {"mean": float(res.theta[j]), "sd": float(res.se[j])} for j in ok
    }
    corr = res.correlation[np.ix_(ok, ok)]
    unc["correlation"] = None if len(ok) < 2 else np.round(corr, 12).tolist()
    data["uncertainty"] = unc
    return data


def to_json(res: Result) -> dict:
    def num(x):
        x = float(x)
        return x if math.isfinite(x) else None

    return {
        "config": res.cfg.name,
        "data": res.data.path,
        "rows": res.data.n_rows,
        "statistics": res.data.stats,
        "parameters": {
            p.name: {
                "key": p.key,
                "estimate": num(res.theta[j]),
                "se": num(res.se[j]),
                "interval": [num(res.low[j]), num(res.high[j])],
                "level": res.cfg.fit.level,
                "identified": bool(res.identified[j]),
                "at_bound": bool(res.at_bound[j]),
                "bounds": [p.low, p.high],
                "start": num(res.starts[0].theta0[j]),
            }
            for j, p in enumerate(res.params)
        },
        "correlation": [[num(c) for c in row] for row in res.correlation],
        "chi2": res.chi2,
        "dof": res.dof,
        "scale_estimated": res.scale_estimated,
        "residual_scale": math.sqrt(res.s2),
        "singular_values": [float(s) for s in res.singular],
        "undetermined": res.undetermined,
        "starts": [
            {
                "start": s.theta0.tolist(),
                "end": s.theta.tolist(),
                "chi2": 2 * s.cost,
                "evaluations": s.evaluations,
                "status": s.status,
            }
            for s in res.starts
        ],
        "wall_s": res.wall_s,
    }


def write(res: Result, folder: Path) -> list[Path]:
    """fit.json, config.yaml, residuals.png and fitted.png in ``folder``, written whole: into a
    fresh folder beside it, then moved into place."""
    import shutil
    import tempfile

    import yaml

    from wr_jax.output import fit_figures

    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}-", dir=folder.parent))
    try:
        (tmp / "fit.json").write_text(json.dumps(to_json(res), indent=2) + "\n")
        (tmp / "config.yaml").write_text(
            f"# wr-jax fit {res.cfg.name}: the model at the estimates of {res.data.path}, the\n"
            "# fit's uncertainty as the uncertainty: section (wr-jax uncertainty propagates it)\n"
            + yaml.safe_dump(fitted_config(res), sort_keys=False)
        )
        fit_figures.residuals(res, tmp / "residuals.png")
        fit_figures.fitted(res, tmp / "fitted.png")
        if folder.exists():
            shutil.rmtree(folder)
        tmp.rename(folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return [folder / n for n in ("fit.json", "config.yaml", "residuals.png", "fitted.png")]


# ------------------------------------------------------------------------ synthetic data


def synthesize(
    cfg: Config, truth: dict[str, float], sd: str, seed: int, stats: list[str] | None = None
):
    """(table, header lines): the model's statistics over ``cfg``'s sweep at the ``truth``
    (fit parameter name -> value) plus Gaussian noise of ``sd`` (a number in the statistic's
    units, or "2%" of each value), with the sd as a column: data whose answer is known."""
    import pandas as pd

    from wr_jax.config.grid import design as make_design
    from wr_jax.studies.sensitivity import values as model_values

    names = list(experiments.get(cfg.experiment).derivatives)
    stats = stats or names[:1]
    for s in stats:
        if s not in names:
            raise ConfigError(f"--statistics: {s!r} is not one of {', '.join(names)}")
    design = make_design(cfg)
    if design.sampled:
        raise ConfigError("sampling.method: synthetic rows are the sweep's grid (method: grid)")
    cols = {
        a.name: np.asarray(a.values, dtype=object)[design.index[:, j]]
        for j, a in enumerate(design.axes)
    }
    rows = Data(
        "(synthetic)",
        design,
        stats,
        np.zeros((design.n_points, len(stats))),
        None,
        _footpads(cfg, design),
    )
    params = [_parameter(cfg, rows, n, -np.inf, np.inf, f"--truth {n}") for n in truth]
    values = model_values(set_values(cfg, params, list(truth.values())), design)
    rng = np.random.default_rng(seed)
    table = pd.DataFrame(cols)
    for s in stats:
        v = np.asarray(values[s], float)
        if not np.all(np.isfinite(v)):
            raise ConfigError(f"--truth: the model's {s} is not finite at some rows of the sweep")
        scale = _noise(sd, v)
        table[s] = v + rng.normal(0.0, 1.0, v.shape) * scale
        table[f"{s}_sd"] = scale
    header = [
        "SYNTHETIC DATA, not measurements: the model at a known truth plus Gaussian noise.",
        "truth: " + ", ".join(f"{k} = {v:g}" for k, v in truth.items()),
        f"noise: sd {sd} (the *_sd columns), seed {seed}; experiment {cfg.experiment}, "
        f"config {cfg.name}",
    ]
    return table, header


def _footpads(cfg: Config, design) -> np.ndarray:
    keys = [a.key for a in design.axes]
    if "run.footpad" not in keys:
        return np.full(design.n_points, cfg.run.footpad)
    j = keys.index("run.footpad")
    return np.asarray(design.axes[j].values, dtype=str)[design.index[:, j]]


def _noise(sd: str, v: np.ndarray) -> np.ndarray:
    text = str(sd).strip()
    try:
        x = float(text[:-1]) / 100 if text.endswith("%") else float(text)
    except ValueError:
        raise ConfigError(
            f"--sd {sd!r}: a number (in the statistic's units) or a percentage"
        ) from None
    if not (math.isfinite(x) and x > 0):
        raise ConfigError(f"--sd {sd!r}: positive")
    return np.abs(v) * x if text.endswith("%") else np.full_like(v, x)
