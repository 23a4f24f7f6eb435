"""Gradient-based design against a grid search over the same parameters, in one run.

``python -m benchmarks.design [CONFIG] [--grid 5,9] [--batched] [--out FILE]``

The gradient side is ``wr-jax optimize CONFIG`` (SLSQP with forward-mode gradients, its
starts one after another).  The grid side runs every combination of ``--grid`` values per
parameter within the same bounds through the sweep engine (one compiled program: geometry
axes stack) and keeps the best point that meets the same lift constraint.  Reported: the
objective reached, simulations (a gradient evaluation is one run carrying one tangent per
parameter, counted as 1 + n_params simulations' worth of work), simulated env-steps and wall
time, compile included.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from wr_jax import config
from wr_jax.config import grid
from wr_jax.engine import runner
from wr_jax.studies import optimize

from .files import write_result


def gradient(cfg) -> dict:
    t = time.perf_counter()
    out = optimize.run(cfg)
    n = len(out.keys)
    return {
        "objective": out.best.values[cfg.optimize.objective],
        "lift": out.best.values["lift"],
        "design": dict(zip(out.keys, out.best.theta.tolist(), strict=True)),
        "evaluations": out.evaluations,
        "simulations_equivalent": out.evaluations * (1 + n),
        "wall_s": time.perf_counter() - t,
    }


def grid_search(cfg, per_axis: int) -> dict:
    keys = list(cfg.optimize.bounds)
    if "pullout_ratio" in keys:
        raise SystemExit("benchmarks.design: the grid side needs config keys (not pullout_ratio)")
    sweep = {k: np.linspace(*cfg.optimize.bounds[k], per_axis).tolist() for k in keys}
    swept = config.with_overrides(cfg, {}, keep_sweep=False).model_copy(update={"sweep": sweep})
    t = time.perf_counter()
    flat, info = runner.run(swept, grid.design(swept), quiet=True)
    wall = time.perf_counter() - t
    power = flat["motor_power"].sum(axis=1)
    stat = {
        "lift": flat["lift"],
        "thrust": flat["thrust"],
        "power": power,
        "lift_per_watt": flat["lift"] / power,
    }
    objective = stat[cfg.optimize.objective]
    sign = 1.0 if cfg.optimize.goal == "maximize" else -1.0
    ok = np.isfinite(objective) & (flat["lift"] >= (optimize._min_lift(cfg) or -np.inf))
    best = int(np.argmax(np.where(ok, sign * objective, -np.inf)))
    d = grid.design(swept)
    return {
        "per_axis": per_axis,
        "simulations": d.n_points,
        "objective": float(objective[best]),
        "lift": float(flat["lift"][best]),
        "design": {a.key: float(a.values[d.index[best, i]]) for i, a in enumerate(d.axes)},
        "env_steps": int(info.env_steps),
        "compile_s": info.compile_s,
        "wall_s": wall,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="benchmarks.design",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("config", nargs="?", default="configs/design.yaml")
    ap.add_argument("--grid", default="5,9", help="grid values per parameter, comma-separated runs")
    ap.add_argument(
        "--batched",
        action="store_true",
        help="also the gradient with optimize.batch_starts (the "
        "starts together, one derivative call per round)",
    )
    ap.add_argument("--out", help="JSON file (default benchmarks/results/design-<date>.json)")
    args = ap.parse_args(argv)
    cfg = config.load(args.config)
    optimize.check(cfg)
    res = {
        "config": args.config,
        "gradient": gradient(cfg),
        "grid": [grid_search(cfg, int(n)) for n in args.grid.split(",") if n],
    }
    g = res["gradient"]
    if args.batched:
        b = res["gradient_batched"] = gradient(
            config.with_overrides(cfg, {"optimize.batch_starts": True})
        )
    print(
        f"{cfg.optimize.goal} {cfg.optimize.objective} over {', '.join(cfg.optimize.bounds)} "
        f"(lift >= {cfg.optimize.min_lift}) at {cfg.run.frequency:g} Hz, {cfg.run.height * 1e3:g} "
        "mm"
    )
    print(
        "| method | simulations | objective | lift (N) | wall s (compile incl.) "
        "|\n|---|---|---|---|---|"
    )
    print(
        f"| gradient (SLSQP, {cfg.optimize.starts} starts) | {g['evaluations']} evaluations = "
        f"{g['simulations_equivalent']} sim-equivalents | {g['objective']:.5g} | {g['lift']:.4f} | "
        f"{g['wall_s']:.1f} |"
    )
    if args.batched:
        print(
            f"| gradient, starts batched | {b['evaluations']} evaluations = "
            f"{b['simulations_equivalent']} "
            f"sim-equivalents | {b['objective']:.5g} | {b['lift']:.4f} | {b['wall_s']:.1f} |"
        )
    for r in res["grid"]:
        print(
            f"| grid {r['per_axis']}^{len(cfg.optimize.bounds)} | {r['simulations']} | "
            f"{r['objective']:.5g} | "
            f"{r['lift']:.4f} | {r['wall_s']:.1f} |"
        )
    for r in res["grid"]:
        sims = r["simulations"] / g["simulations_equivalent"]
        print(
            f"grid {r['per_axis']}: objective {r['objective'] / g['objective'] - 1:+.2%} vs "
            "gradient, "
            f"wall time x{r['wall_s'] / g['wall_s']:.2f}, simulations x{sims:.2f}"
        )
    if args.batched:
        print(f"starts batched: wall time x{b['wall_s'] / g['wall_s']:.2f} of one after another")
    write_result(res, args.out, "design")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
