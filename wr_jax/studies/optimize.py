"""wr-jax optimize: gradient-based design of the fixed-base robot at its operating point.

The objective (``optimize.objective``, e.g. lift per watt) and the constraint lift >= the
weight (``optimize.min_lift``) are fixed-base statistics at the config's run point
(frequency, COM height, footpad); the design parameters are those in ``optimize.bounds``.
The objective may be the running frequency itself (a parameter then): with the frequency and
the height free, the lowest frequency at which the lift reaches the weight at some height.
Each evaluation is one run of the compiled jvp program (``wr_jax.studies.sensitivity``): the values
and their exact derivatives with respect to every parameter, so SLSQP (scipy.optimize) gets
the objective's and the constraint's gradients for the price of about one run per parameter.
Parameters are scaled to [0, 1] within their bounds.  Several starts (the config's own design,
then uniform draws) run one after another, or together (``optimize.batch_starts``: one batched
derivative call per round); the best feasible end point wins.

Output (``--out``, default ``sweeps/<name>/optimize/``): ``design.yaml`` (the config with the
optimised values: sweep it like any other), ``history.csv`` (every evaluation),
``history.png`` (objective per iteration and start) and ``before_after.png`` (the foot path
and the lift vs frequency of the starting and the optimised design).
"""

from __future__ import annotations

import csv
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from wr_jax import config as config_mod
from wr_jax.config import DESIGN_PARAMETERS, Config, ConfigError


@dataclass
class Evaluation:
    start: int
    theta: np.ndarray  # the parameters, in their units
    values: dict  # statistic -> value
    gradient: dict  # statistic -> (n_params,) d value / d theta


@dataclass
class Outcome:
    cfg: Config
    keys: list[str]
    history: list[Evaluation] = field(default_factory=list)
    ends: list[Evaluation] = field(default_factory=list)  # each start's end point
    best: Evaluation | None = None
    min_lift: float | None = None
    wall_s: float = 0.0
    engine_lift: float | None = (
        None  # the optimum's lift from the sweep engine (write's comparison)
    )

    @property
    def evaluations(self) -> int:
        return len(self.history)

    @property
    def optimum(self) -> Evaluation:
        """The chosen end point (``best``, set by ``run``)."""
        if self.best is None:
            raise ValueError("the optimisation has not run")
        return self.best


def _min_lift(cfg: Config) -> float | None:
    m = cfg.optimize.min_lift
    return (cfg.robot.mass + cfg.robot.tail.mass) * cfg.water.gravity if m == "weight" else m


def _point(cfg: Config, keys, theta) -> Config:
    from wr_jax.studies.sensitivity import at

    c = config_mod.with_overrides(cfg, {}, keep_sweep=False)
    for key, v in zip(keys, theta, strict=True):
        c = at(c, key, float(v))
    return c


def evaluate(cfg: Config, keys: list[str], theta, start: int = 0) -> Evaluation:
    """Values and gradients of the fixed-base statistics at design ``theta`` (one jvp run)."""
    from wr_jax.config.grid import design
    from wr_jax.studies.sensitivity import derivatives

    c = _point(cfg, keys, theta)
    values, derivs = derivatives(c, design(c), keys)
    return _evaluation(c, keys, theta, start, values, derivs)


def starts(cfg: Config, keys: list[str]) -> np.ndarray:
    """(starts, n) starting designs: the config's own (clipped to the bounds), then uniform
    draws."""
    from wr_jax.output.derivatives import value_of

    lo, hi = (np.array([cfg.optimize.bounds[k][i] for k in keys]) for i in (0, 1))
    own = np.clip([value_of(cfg, k) for k in keys], lo, hi)
    draws = np.random.default_rng(cfg.optimize.seed).uniform(
        lo, hi, (cfg.optimize.starts - 1, len(keys))
    )
    return np.vstack([own, draws])


def check(cfg: Config) -> None:
    """ConfigError unless ``cfg`` can be optimised: fixed base, some bounds, every corner a valid
    robot."""
    keys = list(cfg.optimize.bounds)
    if not keys:
        raise ConfigError(
            "optimize.bounds: no design parameter to optimise (e.g. bounds: {radius: [0.015, "
            "0.025]})"
        )
    if cfg.experiment != "fixed":
        raise ConfigError(
            f"experiment: {cfg.experiment!r}; optimize uses the fixed-base statistics (fixed)"
        )
    for corner in (
        np.array(np.meshgrid(*(cfg.optimize.bounds[k] for k in keys))).reshape(len(keys), -1).T
    ):
        try:  # e.g. a crank too long for the four-bar to turn (Grashof), at any corner of the box
            _point(cfg, keys, corner)
        except ConfigError as err:
            where = ", ".join(f"{k} = {v:g}" for k, v in zip(keys, corner, strict=True))
            raise ConfigError(
                f"optimize.bounds: the design at {where} is not a valid robot: {err}"
            ) from None


def evaluate_batch(
    cfg: Config, keys: list[str], thetas, starts_of: list[int], size: int
) -> list[Evaluation]:
    """``evaluate`` at several designs in compiled calls of ``size`` designs each (padded with the
    first: the program keeps one shape, so it compiles once)."""
    from wr_jax.studies.sensitivity import MAX_LANES, derivatives_at

    size = max(1, min(size, MAX_LANES // (1 + len(keys))))
    out = []
    for b in range(0, len(thetas), size):
        chunk = [_point(cfg, keys, th) for th in thetas[b : b + size]]
        results = derivatives_at(chunk + [chunk[0]] * (size - len(chunk)), keys)[: len(chunk)]
        for c, th, s, (values, derivs) in zip(
            chunk, thetas[b : b + size], starts_of[b : b + size], results, strict=True
        ):
            out.append(_evaluation(c, keys, th, s, values, derivs))
    return out


def _evaluation(c: Config, keys, theta, start, values, derivs) -> Evaluation:
    values = {k: float(v[0]) for k, v in values.items()}
    gradient = {k: np.asarray(d[0], float) for k, d in derivs.items()}
    # The frequency as an objective: its own value, gradient the unit vector of its parameter.
    values["frequency"] = float(c.run.frequency)
    gradient["frequency"] = np.array([float(k == "run.frequency") for k in keys])
    return Evaluation(start, np.asarray(theta, float), values, gradient)


def _descend(cfg: Config, keys, lo, hi, theta0, ev, min_lift) -> Evaluation:
    """One start's SLSQP from ``theta0``; ``ev(u)`` evaluates the design at scaled parameters
    ``u``."""
    from scipy.optimize import minimize

    opt = cfg.optimize
    sign = -1.0 if opt.goal == "maximize" else 1.0
    cache: dict = {}

    def at(u):
        k = tuple(np.round(u, 12))
        if k not in cache:
            cache[k] = ev(np.asarray(u, float))
        return cache[k]

    def fun(u):
        e = at(u)
        return sign * e.values[opt.objective], sign * e.gradient[opt.objective] * (hi - lo)

    cons = []
    if min_lift is not None:
        cons = [
            {
                "type": "ineq",
                "fun": lambda u: at(u).values["lift"] - min_lift,
                "jac": lambda u: at(u).gradient["lift"] * (hi - lo),
            }
        ]
    res = minimize(
        fun,
        (theta0 - lo) / (hi - lo),
        jac=True,
        method="SLSQP",
        bounds=[(0.0, 1.0)] * len(keys),
        constraints=cons,
        options={"maxiter": opt.max_iterations, "ftol": 1e-9},
    )
    return at(np.clip(res.x, 0.0, 1.0))


def _lockstep(cfg: Config, keys, lo, hi, thetas, record, min_lift) -> list[Evaluation]:
    """Every start's SLSQP in a thread of its own; the designs they all wait on go to one batched
    derivative call per round (``evaluate_batch``), made here, so JAX runs on this thread only.
    (SciPy's SLSQP keeps its state per call: scipy >= 1.17.)"""
    n = len(thetas)
    cond = threading.Condition()
    asked: dict = {}  # start -> the design it waits on
    answers: dict = {}  # start -> its Evaluation (or the exception to raise there)
    alive, failed = set(range(n)), []
    ends: list[Evaluation | None] = [None] * n

    def ev(s, u):
        with cond:
            asked[s] = u
            cond.notify_all()
            cond.wait_for(lambda: s in answers)
            got = answers.pop(s)
        if isinstance(got, BaseException):
            raise got
        return got

    def worker(s):
        try:
            ends[s] = _descend(cfg, keys, lo, hi, thetas[s], lambda u: ev(s, u), min_lift)
        except BaseException as err:  # noqa: BLE001 - raised again below, on the calling thread
            failed.append(err)
        finally:
            with cond:
                alive.discard(s)
                cond.notify_all()

    threads = [threading.Thread(target=worker, args=(s,), daemon=True) for s in range(n)]
    for t in threads:
        t.start()
    while True:
        with cond:  # a round: every start still running waits on a design
            cond.wait_for(lambda: not answers and set(asked) == alive)
            if not alive:
                break
            batch = sorted(asked.items())
            asked.clear()
        try:
            got = evaluate_batch(
                cfg, keys, [lo + u * (hi - lo) for _, u in batch], [s for s, _ in batch], n
            )
            answer: list = [record(e) for e in got]
        except BaseException as err:  # noqa: BLE001 - handed to every waiting start
            answer = [err] * len(batch)
        with cond:
            answers.update({s: e for (s, _), e in zip(batch, answer, strict=True)})
            cond.notify_all()
    for t in threads:
        t.join()
    if failed:
        raise failed[0]
    return [e for e in ends if e is not None]  # every start ended (or one failed: raised above)


def run(cfg: Config, progress=None) -> Outcome:
    """Optimise from every start; the best end point that meets the lift constraint (or the best of
    all).

    ``optimize.batch_starts``: the starts advance together, each round's designs in one compiled
    call; otherwise one start after another (the same SLSQP paths either way)."""
    check(cfg)
    opt = cfg.optimize
    keys = list(opt.bounds)
    lo, hi = (np.array([opt.bounds[k][i] for k in keys]) for i in (0, 1))
    sign = -1.0 if opt.goal == "maximize" else 1.0
    out = Outcome(cfg, keys, min_lift=_min_lift(cfg))
    t0 = time.perf_counter()

    def record(e: Evaluation) -> Evaluation:
        out.history.append(e)
        if progress:
            progress(e, out)
        return e

    thetas = starts(cfg, keys)
    if opt.batch_starts and len(thetas) > 1:
        out.ends = _lockstep(cfg, keys, lo, hi, thetas, record, out.min_lift)
    else:
        for s, theta0 in enumerate(thetas):
            out.ends.append(
                _descend(
                    cfg,
                    keys,
                    lo,
                    hi,
                    theta0,
                    lambda u, s=s: record(evaluate(cfg, keys, lo + u * (hi - lo), s)),
                    out.min_lift,
                )
            )
    out.wall_s = time.perf_counter() - t0
    feasible = [
        e for e in out.ends if out.min_lift is None or e.values["lift"] >= out.min_lift * (1 - 1e-6)
    ]
    pool = feasible or out.ends
    out.best = max(pool, key=lambda e: -sign * e.values[opt.objective])
    return out


def write(out: Outcome, folder: Path) -> list[Path]:
    """design.yaml, history.csv, history.png, before_after.png in ``folder``."""
    from wr_jax.output import plots

    folder.mkdir(parents=True, exist_ok=True)
    best = _point(out.cfg, out.keys, out.optimum.theta)
    data = best.model_dump(mode="json")
    data["sweep"] = out.cfg.sweep
    data["name"] = f"{out.cfg.name}_optimised"
    data.pop("optimize")
    design = folder / "design.yaml"
    design.write_text(
        f"# wr-jax optimize {out.cfg.name}: {out.cfg.optimize.goal} {out.cfg.optimize.objective}\n"
        + yaml.safe_dump(data, sort_keys=False)
    )
    with open(folder / "history.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        stats = list(out.history[0].values)
        w.writerow(["evaluation", "start", *out.keys, *stats])
        for i, e in enumerate(out.history):
            w.writerow(
                [i, e.start, *(f"{v:.9g}" for v in e.theta), *(f"{e.values[k]:.9g}" for k in stats)]
            )
    objective = out.cfg.optimize.objective
    plots.optimize_history(
        [(e.start, e.values[objective]) for e in out.history], objective, folder / "history.png"
    )
    compare = _compare(out.cfg, best)
    at_best = np.argmin(abs(compare["optimised"]["frequency"] - best.run.frequency))
    out.engine_lift = float(compare["optimised"]["lift"][at_best])
    plots.before_after(compare, out.min_lift, folder / "before_after.png")
    return [design, folder / "history.csv", folder / "history.png", folder / "before_after.png"]


def _compare(start: Config, best: Config, n_freq: int = 7) -> dict:
    """Foot path and lift vs frequency (at the run height) of the starting and the optimised
    design."""
    from wr_jax.config.grid import design
    from wr_jax.engine.runner import run as run_engine
    from wr_jax.physics.kinematics import leg_pose
    from wr_jax.physics.model import links_of

    f0 = start.run.frequency
    # Around the start's frequency, and the optimum's own (the engine's check of it).
    freqs = sorted(
        {*np.linspace(0.7 * f0, 1.3 * f0, n_freq).round(3).tolist(), round(best.run.frequency, 6)}
    )
    out = {}
    for label, c in (("start", start), ("optimised", best)):
        foot = np.asarray(leg_pose(np.linspace(0, 2 * np.pi, 181), links_of(c)).foot)
        swept = config_mod.with_overrides(c, {}, keep_sweep=False).model_copy(
            update={"sweep": {"frequency": freqs}}
        )
        flat, _ = run_engine(swept, design(swept), quiet=True)
        out[label] = {
            "foot": foot,
            "radius": c.water.radius,
            "frequency": np.array(freqs),
            "lift": flat["lift"],
        }
    return out


def summary(out: Outcome) -> str:
    opt = out.cfg.optimize
    first, best = out.history[0], out.optimum
    units = {"lift": "N", "thrust": "N", "power": "W", "lift_per_watt": "N/W", "frequency": "Hz"}[
        opt.objective
    ]
    lines = [
        f"{opt.goal} {opt.objective}: {first.values[opt.objective]:.5g} -> "
        f"{best.values[opt.objective]:.5g} "
        f"{units} ({out.evaluations} evaluations, {len(out.ends)} starts, {out.wall_s:.1f} s)"
    ]
    for j, key in enumerate(out.keys):
        lines.append(
            f"  {key} = {first.theta[j]:.5g} -> {best.theta[j]:.5g} {DESIGN_PARAMETERS[key][1]}  "
            f"(bounds {opt.bounds[key][0]:g} .. {opt.bounds[key][1]:g})"
        )
    lines.append(
        f"  lift {first.values['lift']:.4f} -> {best.values['lift']:.4f} N"
        + (f" (constraint >= {out.min_lift:.4f} N)" if out.min_lift is not None else "")
        + f", power {first.values['power']:.3f} -> {best.values['power']:.3f} W"
    )
    return "\n".join(lines)
