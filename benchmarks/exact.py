"""The exact engine against the soft-loop engine and an independent reference: accuracy, speed.

``python -m benchmarks.exact [--quick] [--parts P,...] [--out FILE]``

0. **The default map** (``default``; configs/lift.yaml at the default float32): each engine's
   rigid lift against the reduced-order model (``wr_jax.backends.reduced``: the closed-form four-bar
   at an ideal crank speed, cycle means by quadrature; it shares only the four-bar and the water
   wrench with the engines), pointwise where the lift is at least ``LIFT_FLOOR`` of the largest, and
   the lowest frequency whose best height carries the weight (``claims.best_lift_frequency``).
1. **Lift** (configs/lift.yaml's map, float64): the soft-loop engine at its defaults, and at finer
   time steps with the loop closures made stiffer in step (the limit in which its soft
   constraints become the closed-form loops), against the exact engine at its default 0.5 ms.
2. **The exact engine's own time-step convergence**: 0.5 ms against 0.125 ms on the same map;
   the reduced-order model against it with 128 and 512 crank angles.
3. **Steady height** (configs/height.yaml), the **roll outcomes** (configs/roll.yaml) and the
   **pitch** outcomes and mean pitch (configs/pitch.yaml: a tail, with and without its plate),
   the soft engine's defaults against the exact engine; the worst steady height again along the
   soft engine's refinement path.
4. **Speed**: env-steps/s of both engines on the suite's batch-256 workload, in this run, and
   where one step's time goes (``breakdown``: each part jitted and vmapped over the batch alone).

Parts 1-3 are float64 (the differences are the dynamics', not float32 rounding); parts 0 and 4
run at the default float32.  ``--quick`` shrinks the maps (a smoke run).
"""

from __future__ import annotations

import argparse
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from wr_jax import config
from wr_jax.backends import exact, reduced, rollout, tree
from wr_jax.backends._mjx import put_model
from wr_jax.config import grid
from wr_jax.engine import batch, runner
from wr_jax.paper import claims
from wr_jax.physics.model import compile_model
from wr_jax.physics.params import run_params, static_of
from wr_jax.physics.signals import signals

from .files import write_result
from .suite import measure

PARTS = ("default", "lift", "height", "roll", "pitch", "speed")
LIFT_FLOOR = 0.1
# The soft engine's refinement path: (time step s, loop solref timeconst s, solimp): timeconst = 2
# dt (MuJoCo's floor) and the impedance nearer 1 as the step shrinks.
SOFT_PATH = [
    (5e-4, None, None),
    (2.5e-4, 5e-4, (0.999, 0.9999, 0.001)),
    (1.25e-4, 2.5e-4, (0.999, 0.9999, 0.001)),
]


def _run(
    path: str, backend: str, sim: dict | None = None, sweep: dict | None = None, precision="float64"
) -> dict:
    cfg = config.load(path)
    over = {
        "backend": backend,
        "sim.precision": precision,
        **{f"sim.{k}": v for k, v in (sim or {}).items()},
    }
    cfg = config.with_overrides(cfg, over)
    if sweep is not None:
        cfg = cfg.model_copy(update={"sweep": sweep})
    flat, info = runner.run(cfg, grid.axes(cfg), quiet=True)
    return flat


def lift_difference(a, ref) -> dict:
    """Pointwise |a - ref| / |ref| where |ref| >= LIFT_FLOOR of the largest; and the largest
    difference relative to the largest lift."""
    a, ref = np.asarray(a), np.asarray(ref)
    big = np.abs(ref) >= LIFT_FLOOR * np.abs(ref).max()
    rel = np.abs(a - ref)[big] / np.abs(ref)[big]
    return {
        "max_rel": float(rel.max()),
        "median_rel": float(np.median(rel)),
        "points": int(big.sum()),
        "max_over_largest": float(np.abs(a - ref).max() / np.abs(ref).max()),
    }


def _ms(fn, *args, repeats: int = 200) -> float:
    """Milliseconds per call of jitted ``fn`` (after its compile)."""
    fn = jax.jit(fn)
    jax.block_until_ready(fn(*args))
    t = time.perf_counter()
    for _ in range(repeats):
        out = fn(*args)
    jax.block_until_ready(out)
    return (time.perf_counter() - t) / repeats * 1e3


def breakdown(n: int = 256) -> dict:
    """ms per step of a batch of ``n`` (float32, default config): the soft engine's whole step, the
    exact engine's whole step, its dynamics alone (MJX's tree and the projection), MJX's smooth
    stages alone, and the water wrench with the controller alone (``signals.signals`` on the exact
    engine's kinematics: the part both engines share)."""
    cfg = config.from_dict({})
    mj, lay = compile_model(cfg)
    p = batch.cast(
        jax.tree.map(lambda x: jnp.asarray(np.repeat(x[:1], n, 0)), run_params(cfg)), jnp.float32
    )
    t0 = jnp.float32(0.01)
    st = static_of(cfg, lay)
    m = batch.cast(put_model(mj), jnp.float32)
    soft = st._replace(backend="mjx-soft")
    d0 = jax.vmap(lambda q: rollout.initial_data(m, q, soft))(p)
    s0 = jax.vmap(lambda q: exact.initial_data(m, q, st))(p)

    def dyn(s, q):
        return exact.dynamics(m, s, lay, q.link_lengths)

    dy = jax.jit(jax.vmap(dyn))(s0, p)  # the shared part's inputs, precomputed
    qs = jax.vmap(lambda s, q: exact.joint_state(s, lay, q.link_lengths))(s0, p)

    def shared(s, q, dy):  # the water wrench, the controller and the signals
        return signals(dy.kinematics, dy.mass, dy.bias, exact.shaft_basis(s), t0, q, st)

    return {
        "batch": n,
        "soft_step_ms": _ms(jax.vmap(lambda d, q: rollout.step(m, d, t0, q, soft)), d0, p),
        "exact_step_ms": _ms(jax.vmap(lambda s, q: exact.step(m, s, t0, q, st)), s0, p),
        "exact_dynamics_ms": _ms(jax.vmap(dyn), s0, p),
        "mjx_smooth_ms": _ms(jax.vmap(lambda q, qd: tree.smooth(m, q, qd)), *qs),
        "water_and_control_ms": _ms(jax.vmap(shared), s0, p, dy),
    }


def _study(path: str, sweep) -> tuple:
    """(config, axes, each axis's value at every point) of ``path`` with its sweep replaced by
    ``sweep``."""
    cfg = config.load(path)
    if sweep is not None:
        cfg = cfg.model_copy(update={"sweep": sweep})
    ax = grid.axes(cfg)
    idx = grid.index_grid(ax)
    return cfg, ax, {a.key: np.asarray(a.values)[idx[:, i]] for i, a in enumerate(ax)}


def _default_part(out: dict, lift_sweep, log) -> None:
    """Each engine's default float32 lift map against the reduced-order reference (rigid pads)."""
    cfg, ax, col = _study("configs/lift.yaml", lift_sweep)
    rigid = col["run.footpad"] == "rigid"
    red = reduced.fixed_base(
        cfg, col["run.frequency"], col["run.height"], col["run.footpad"], n_samples=512
    )
    weight = float(cfg.robot.mass * cfg.water.gravity)

    def lowest(
        lift,
    ):  # lowest frequency whose best height carries the weight, rigid pads (axes f, h, pad)
        grid_lift = np.asarray(lift)[rigid].reshape(len(ax[0].values), len(ax[1].values))
        best = grid_lift.max(axis=1)
        return claims.first_crossing(np.asarray(ax[0].values, float), best, weight)

    out["default"] = {
        "reference": "reduced-order model, 512 crank angles",
        "weight_N": weight,
        "reference_weight_frequency_hz": lowest(red["lift"]),
    }
    for b in ("exact", "mjx-soft"):
        flat = _run("configs/lift.yaml", b, sweep=lift_sweep, precision="float32")
        rel = (np.asarray(flat["lift"]) - red["lift"])[rigid]
        ref = red["lift"][rigid]
        big = np.abs(ref) >= LIFT_FLOOR * np.abs(ref).max()
        r = rel[big] / ref[big]
        row = {
            "points": int(big.sum()),
            "min_rel": float(r.min()),
            "max_rel": float(r.max()),
            "median_rel": float(np.median(r)),
            "max_abs_rel": float(np.abs(r).max()),
            "weight_frequency_hz": lowest(flat["lift"]),
        }
        out["default"][b] = row
        log(
            f"default {b} (float32) vs reduced, rigid, {row['points']} points >= {LIFT_FLOOR:.0%} "
            "of the largest: "
            f"{row['min_rel']:+.2%} ... {row['max_rel']:+.2%}, median {row['median_rel']:+.2%}; "
            "carries the weight "
            f"from {row['weight_frequency_hz']:.3f} Hz (reference "
            f"{out['default']['reference_weight_frequency_hz']:.3f} Hz)"
        )


def _lift_part(out: dict, lift_sweep, log) -> None:
    ref = _run("configs/lift.yaml", "exact", sweep=lift_sweep)
    fine = _run("configs/lift.yaml", "exact", {"timestep": 1.25e-4}, lift_sweep)
    out["exact_dt"] = lift_difference(ref["lift"], fine["lift"])
    log(
        f"exact 0.5 ms vs 0.125 ms: lift max {out['exact_dt']['max_rel']:.2e} relative "
        f"({out['exact_dt']['points']} points)"
    )
    # The reduced-order model (ideal crank speed, cycle means by quadrature over n crank angles)
    # on the same points: exact loops both, so what differs is the crank's tracking and the legs'
    # inertia in the controller's work, and the two time discretisations.
    cfg, _, col = _study("configs/lift.yaml", lift_sweep)
    f, h, pad = col["run.frequency"], col["run.height"], col["run.footpad"]
    for n in (128, 512):
        red = reduced.fixed_base(cfg, f, h, pad, n_samples=n)
        out[f"reduced_{n}"] = lift_difference(red["lift"], ref["lift"])
        log(
            f"reduced ({n} crank angles) vs exact: lift max {out[f'reduced_{n}']['max_rel']:.2e}, "
            "median "
            f"{out[f'reduced_{n}']['median_rel']:.2e}"
        )
    out["lift"] = []
    for dt, tc, imp in SOFT_PATH:
        sim = {"timestep": dt, **({"solref": [tc, 1.0], "solimp": list(imp)} if tc else {})}
        soft = _run("configs/lift.yaml", "mjx-soft", sim, lift_sweep)
        row = {
            "timestep": dt,
            "solref": tc,
            "solimp": imp,
            **lift_difference(soft["lift"], ref["lift"]),
            "loop_gap_max_mm": float(np.nanmax(soft["loop_gap_max"]) * 1e3),
            "tracking_error_rms_max": float(np.nanmax(soft["tracking_error_rms"])),
        }
        out["lift"].append(row)
        log(
            f"mjx-soft dt {dt * 1e3:.3g} ms solref {tc} solimp {imp}: lift vs exact max "
            f"{row['max_rel']:.2%}, "
            f"median {row['median_rel']:.2%}; loop gap {row['loop_gap_max_mm']:.3f} mm"
        )


def _height_part(out: dict, quick: bool, log) -> None:
    height_sweep = (
        {
            "frequency": [5.0, 9.0, 13.0],
            "height": [0.05],
            "velocity": [0.0],
            "footpad": ["rigid", "compliant"],
        }
        if quick
        else None
    )
    h = {b: _run("configs/height.yaml", b, sweep=height_sweep) for b in ("mjx-soft", "exact")}
    both = (h["mjx-soft"]["outcome"] == 0) & (h["exact"]["outcome"] == 0)
    dh = np.abs(h["mjx-soft"]["steady_height"] - h["exact"]["steady_height"])[both]
    out["height"] = {
        "points": int(len(both)),
        "settled_both": int(both.sum()),
        "same_outcome": int((h["mjx-soft"]["outcome"] == h["exact"]["outcome"]).sum()),
        "max_mm": float(dh.max() * 1e3) if dh.size else float("nan"),
        "median_mm": float(np.median(dh) * 1e3) if dh.size else float("nan"),
    }
    log(
        f"steady height: {out['height']['same_outcome']}/{out['height']['points']} same outcome; "
        "settled in both "
        f"{out['height']['settled_both']}: max difference {out['height']['max_mm']:.3f} mm, "
        f"median {out['height']['median_mm']:.3f} mm"
    )
    if not dh.size:
        return
    out["height"].update(
        _worst_along_soft_path(
            "configs/height.yaml",
            height_sweep,
            both,
            dh,
            "steady_height",
            h["exact"],
            1e3,
            "mm",
            log,
        )
    )


def _worst_along_soft_path(path, sweep, both, diff, var, exact_res, unit, name, log) -> dict:
    """The point of largest ``diff`` (among ``both``) rerun alone along the soft engine's refinement
    path, the exact engine beside it at each time step: does their difference shrink as the lift
    map's does?  (Each engine alone at each step, since a long free-body statistic moves with the
    time step in both.)"""
    _, ax, _ = _study(path, sweep)
    worst = int(np.nonzero(both)[0][np.argmax(diff)])
    point = {a.key: [a.values[j]] for a, j in zip(ax, grid.index_grid(ax)[worst], strict=True)}
    out = {
        "worst_point": {k: v[0] for k, v in point.items()},
        f"worst_soft_path_{name}": [],
        f"worst_exact_path_{name}": [],
        f"worst_soft_path_value_{name}": [],
    }
    for dt, tc, imp in SOFT_PATH:
        sim = {"timestep": dt, **({"solref": [tc, 1.0], "solimp": list(imp)} if tc else {})}
        soft, ex = _run(path, "mjx-soft", sim, point), _run(path, "exact", {"timestep": dt}, point)
        d = float(abs(soft[var][0] - ex[var][0]) * unit)
        out[f"worst_soft_path_{name}"].append(d)
        out[f"worst_exact_path_{name}"].append(float(ex[var][0] * unit))
        out[f"worst_soft_path_value_{name}"].append(float(soft[var][0] * unit))
        log(
            f"  worst point {out['worst_point']}, dt {dt * 1e3:.3g} ms: mjx-soft "
            f"{soft[var][0] * unit:.3f}, exact "
            f"{ex[var][0] * unit:.3f} {name}: differ by {d:.3f} {name} (outcomes "
            f"{int(soft['outcome'][0])}, "
            f"{int(ex['outcome'][0])})"
        )
    return out


def _roll_part(out: dict, quick: bool, log) -> None:
    roll_sweep = (
        {"inertia": [3.99e-5, 1.2e-3], "frequency": [7.0, 12.0], "gait": ["pace"]}
        if quick
        else None
    )
    r = {b: _run("configs/roll.yaml", b, sweep=roll_sweep) for b in ("mjx-soft", "exact")}
    same = r["mjx-soft"]["outcome"] == r["exact"]["outcome"]
    stable = {b: r[b]["outcome"] == 0 for b in r}
    out["roll"] = {
        "points": int(len(same)),
        "same_outcome": int(same.sum()),
        "same_stable_or_failed": int((stable["mjx-soft"] == stable["exact"]).sum()),
        "capsized_soft": int((r["mjx-soft"]["outcome"] == 1).sum()),
        "capsized_exact": int((r["exact"]["outcome"] == 1).sum()),
    }
    log(
        f"roll: {out['roll']['same_outcome']}/{out['roll']['points']} same outcome, "
        f"{out['roll']['same_stable_or_failed']} same stable/failed (capsized: mjx-soft "
        f"{out['roll']['capsized_soft']}, exact {out['roll']['capsized_exact']})"
    )


def _pitch_part(out: dict, quick: bool, log) -> None:
    pitch_sweep = (
        {
            "frequency": [9.0],
            "com": [0.129],
            "gait.front_rear_phase": [0.0],
            "robot.tail.plate_radius": [0.0, 0.03],
        }
        if quick
        else None
    )
    r = {b: _run("configs/pitch.yaml", b, sweep=pitch_sweep) for b in ("mjx-soft", "exact")}
    same = r["mjx-soft"]["outcome"] == r["exact"]["outcome"]
    steady = (r["mjx-soft"]["outcome"] == 0) & (r["exact"]["outcome"] == 0)
    dp = np.degrees(np.abs(r["mjx-soft"]["pitch_mean"] - r["exact"]["pitch_mean"]))[steady]
    out["pitch"] = {
        "points": int(len(same)),
        "same_outcome": int(same.sum()),
        "steady_both": int(steady.sum()),
        "pitch_mean_max_deg": float(dp.max()) if dp.size else float("nan"),
        "pitch_mean_median_deg": float(np.median(dp)) if dp.size else float("nan"),
        "pitch_mean_range_deg": [
            float(np.degrees(np.nanmin(r["exact"]["pitch_mean"][steady]))),
            float(np.degrees(np.nanmax(r["exact"]["pitch_mean"][steady]))),
        ]
        if steady.any()
        else [],
    }
    p = out["pitch"]
    log(
        f"pitch: {p['same_outcome']}/{p['points']} same outcome; steady in both "
        f"{p['steady_both']}: mean pitch "
        f"differs by max {p['pitch_mean_max_deg']:.2f} deg, median "
        f"{p['pitch_mean_median_deg']:.2f} deg"
    )
    if dp.size:
        p.update(
            _worst_along_soft_path(
                "configs/pitch.yaml",
                pitch_sweep,
                steady,
                dp,
                "pitch_mean",
                r["exact"],
                float(np.degrees(1.0)),
                "deg",
                log,
            )
        )


def _speed_part(out: dict, log) -> None:
    out["speed"] = {}
    for b in ("mjx-soft", "exact"):
        res = measure(256, 200, {"sim.compile_cache": "off"}, backend=b, repeats=2)
        out["speed"][b] = {k: res[k] for k in ("env_steps_per_s", "compile_s", "run_s", "device")}
    ratio = out["speed"]["exact"]["env_steps_per_s"] / out["speed"]["mjx-soft"]["env_steps_per_s"]
    out["speed"]["exact_over_soft"] = ratio
    log(
        f"speed, batch 256 float32: mjx-soft {out['speed']['mjx-soft']['env_steps_per_s']:,.0f}, "
        "exact "
        f"{out['speed']['exact']['env_steps_per_s']:,.0f} env-steps/s ({ratio:.2f}x); compile "
        "mjx-soft "
        f"{out['speed']['mjx-soft']['compile_s']:.1f} s, exact "
        f"{out['speed']['exact']['compile_s']:.1f} s"
    )
    b = out["breakdown"] = breakdown()
    log(
        f"one step of {b['batch']} (ms): mjx-soft {b['soft_step_ms']:.2f}, exact "
        f"{b['exact_step_ms']:.2f} = dynamics "
        f"{b['exact_dynamics_ms']:.2f} (of which MJX's smooth stages {b['mjx_smooth_ms']:.2f}) + "
        "water wrench, "
        f"controller and signals {b['water_and_control_ms']:.2f}"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="benchmarks.exact", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small maps (a smoke run)")
    ap.add_argument("--out", help="JSON file (default benchmarks/results/exact-<time>.json)")
    ap.add_argument("--parts", default=",".join(PARTS), help=f"comma-separated: {', '.join(PARTS)}")
    args = ap.parse_args(argv)
    parts = set(args.parts.split(","))
    if not parts <= set(PARTS):
        ap.error(f"--parts {args.parts!r}: allowed are {', '.join(PARTS)}")
    log = lambda m: print(m, flush=True)  # noqa: E731
    lift_sweep = (
        {"frequency": [7.0, 13.0], "height": [0.04, 0.06], "footpad": ["rigid", "compliant"]}
        if args.quick
        else None
    )
    out: dict = {"quick": args.quick, "lift_floor": LIFT_FLOOR}

    if "default" in parts:
        _default_part(out, lift_sweep, log)
    if "lift" in parts:
        _lift_part(out, lift_sweep, log)
    if "height" in parts:
        _height_part(out, args.quick, log)
    if "roll" in parts:
        _roll_part(out, args.quick, log)
    if "pitch" in parts:
        _pitch_part(out, args.quick, log)
    if "speed" in parts:
        _speed_part(out, log)
    write_result(out, args.out, "exact")
    return 0


if __name__ == "__main__":
    sys.exit(main())
