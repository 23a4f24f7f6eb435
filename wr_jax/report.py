"""Validation report: ``python -m wr_jax.report [--out DIR] [--quick]``.

Regenerates into DIR (default ``sweeps/paper/``) the paper's figures (Fig. 3, 4, 7, 9, 10), the
convergence study and the reduced-order cross-check, and ``report.md``: each quantitative
claim of the paper beside ours with a stated rule and the verdict it gives
(``wr_jax.claims``), the readings of the paper's ambiguous passages side by side (hydrostatic
term, folded pad, roll criterion), and the tables the docs quote.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from . import claims as cl  # noqa: E402
from . import config as config_mod  # noqa: E402
from . import convergence, reduced, results  # noqa: E402
from .experiments import roll as roll_exp  # noqa: E402
from .experiments import vertical as vertical_exp  # noqa: E402
from .kinematics import leg_pose, pad_axes_torso  # noqa: E402
from .model import links_of  # noqa: E402
from .search import grid_search  # noqa: E402

WATER_VISCOSITY = 1.0e-3  # Pa s, water at 20 C (for the Reynolds number)
HYDROSTATIC = ["stroke", "always"]
SHAPES = ["band", "disc"]
PAPER_I_MIN = 1.2e-3  # kg m^2, paper §VI


def _readings_first(default: str, options: list[str]) -> list[str]:
    """The default reading first (the figures show the first value of an extra axis)."""
    return [default] + [o for o in options if o != default]


def _configs(quick: bool) -> dict[str, config_mod.Config]:
    lift = config_mod.load("configs/lift.yaml")
    height = config_mod.load("configs/height.yaml")
    roll = config_mod.load("configs/roll.yaml")
    conv_dt = config_mod.load("configs/convergence_dt.yaml")
    conv_strips = config_mod.load("configs/convergence_strips.yaml")
    w = lift.water
    readings = {"water.hydrostatic": _readings_first(w.hydrostatic, HYDROSTATIC),
                "water.compliant_shape": _readings_first(w.compliant_shape, SHAPES)}
    sweeps = {"lift": {**lift.sweep, **readings},
              "height": {**height.sweep, "water.hydrostatic": readings["water.hydrostatic"]},
              "roll": roll.sweep, "conv_dt": conv_dt.sweep, "conv_strips": conv_strips.sweep}
    if quick:
        sweeps = {
            "lift": {"frequency": [6.0, 7.0, 8.0, 10.0, 12.0], "height": [0.03, 0.04, 0.05, 0.06, 0.07],
                     "footpad": ["rigid", "compliant"], **readings},
            "height": {"frequency": [7.0, 11.0], "height": [0.07], "footpad": ["rigid"], "velocity": [0.0],
                       "water.hydrostatic": readings["water.hydrostatic"]},
            "roll": {"inertia": [3.99e-5, 1.2e-3], "frequency": [7.0, 12.0], "gait": ["pace"]},
            "conv_dt": {"sim.timestep": [1e-3, 5e-4, 2.5e-4], "frequency": [10.0], "height": [0.05],
                        "footpad": ["rigid"]},
            "conv_strips": {"water.n_strips": [8, 16, 32], "frequency": [10.0], "height": [0.05],
                            "footpad": ["rigid"]},
        }
        height = config_mod.with_overrides(height, {"vertical.max_time": 2.5, "vertical.trajectories": []})
        roll = config_mod.with_overrides(roll, {"roll.max_time": 1.5, "roll.transient": 0.5,
                                                "roll.trajectories": roll.roll.trajectories[:1]})
        fast = {"sim.warmup_cycles": 0.5, "sim.average_cycles": 1}
        lift, conv_dt, conv_strips = (config_mod.with_overrides(c, fast) for c in (lift, conv_dt, conv_strips))
    base = {"lift": lift, "height": height, "roll": roll, "conv_dt": conv_dt, "conv_strips": conv_strips}
    return {k: c.model_copy(update={"sweep": sweeps[k], "name": k}) for k, c in base.items()}


def foot_path_figure(cfg: config_mod.Config, frequency: float, height: float, path: Path) -> dict:
    """Paper Fig. 3: pad path with its orientation; minimum and maximum drag marked.

    Drag is largest where the pad's plane is normal to its velocity (|n . v_hat| = 1) and
    smallest where the velocity lies in the plane; marked over the wet part of the path.
    """
    links, r = links_of(cfg), cfg.robot
    phi = np.linspace(0, 2 * np.pi, 721)
    pose = leg_pose(phi, links)
    foot = np.asarray(pose.foot)
    x, z = -foot[:, 0] * 100, (foot[:, 1] - r.h_com + height) * 100  # cm ahead of the crank, above water
    n = np.asarray(pad_axes_torso(pose.coupler_angle))[:, [0, 2], 2]  # stroke-face normal, torso (x, z)
    v = np.gradient(np.stack([x, z], axis=1), phi, axis=0) * cfg.gait.crank_direction
    speed = np.linalg.norm(v, axis=1) / 100 * 2 * np.pi * frequency  # m/s
    align = np.abs(np.sum(n * v, axis=1)) / np.linalg.norm(v, axis=1)
    wet = z < 0
    i_max = np.flatnonzero(wet)[np.argmax(align[wet])]
    i_min = np.flatnonzero(wet)[np.argmin(align[wet])]
    fig, ax = plt.subplots(figsize=(5.5, 5))
    ax.plot(x, z, "k-", lw=1)
    tang = np.stack([n[:, 1], -n[:, 0]], axis=1) * cfg.water.radius * 100
    for i in range(0, len(phi), 24):
        ax.plot([x[i] - tang[i, 0], x[i] + tang[i, 0]], [z[i] - tang[i, 1], z[i] + tang[i, 1]], "b-", lw=1.5, alpha=0.6)
    ax.plot(x[i_max], z[i_max], "^", color="tab:red", ms=10, label="maximum drag (plane normal to velocity)")
    ax.plot(x[i_min], z[i_min], "o", color="tab:green", ms=9, label="minimum drag (velocity in the plane)")
    ax.axhline(0, color="tab:blue", lw=1, ls="--", label="water surface")
    ax.set_aspect("equal")
    ax.set_xlabel("pad centre ahead of the crank axis (cm)")
    ax.set_ylabel("height above the water (cm)")
    ax.set_title(f"foot path, pad edge-on every 12 deg of crank; COM at {height * 1e3:.0f} mm", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return {"max_speed": float(speed.max()), "mean_speed": float(speed.mean())}


def convergence_figure(studies: dict[str, list[dict]], path: Path):
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    for ax, (axis, rows) in zip(axes, studies.items(), strict=True):
        lv = np.array([r["level"] for r in rows[:-1]], float)
        err = np.array([r["error"] for r in rows[:-1]])
        ax.loglog(lv, err, "o-")
        ax.axhline(0.01, color="gray", ls=":", lw=1)
        ax.set_xlabel(axis)
        ax.set_ylabel("max over points |lift - finest| / |finest|")
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _fmt_mm(v: float) -> str:
    return "none" if not math.isfinite(v) else f"{v * 1e3:.0f} mm"


def _fmt_hz(v: float, lowest: float) -> str:
    """A minimum frequency; at the lowest swept one it is only a bound."""
    return f"<= {lowest:g} Hz (the lowest swept)" if v <= lowest else f"{v:.2f} Hz"


def _row(claim, paper, ours, rule, verdict, cause="", reading=""):
    return {"claim": claim, "reading": reading, "paper": paper, "ours": ours, "rule": rule, "verdict": verdict,
            "cause": cause}


def lift_rows(lift: xr.Dataset, default: str, weight: float) -> tuple[list[dict], dict]:
    """Rows of the fixed-base claims for each hydrostatic reading (the default first) and their measures."""
    band = slice(*cl.PAPER_BAND)
    measures = {}
    for hyd in map(str, lift["water.hydrostatic"].values):
        rigid = cl._rigid(lift, hyd)
        measures[hyd] = {"f_min": cl.best_lift_frequency(rigid, weight),
                         "optimum": cl.optimum_heights(rigid.sel(frequency=band)),
                         "lower_equilibrium": cl.lower_equilibrium(rigid.sel(frequency=band), weight),
                         "best_7": float(rigid.sel(frequency=7.0, method="nearest").max())}
    rows = []
    lowest = float(lift["frequency"].values.min())
    for hyd, m in measures.items():
        other = next((o for o in measures if o != hyd), None)
        tag = f"hydrostatic={hyd}" + (" (default)" if hyd == default else "")
        opt, lower = m["optimum"], m["lower_equilibrium"]
        in_range = [f for f, h in opt.items() if 0.050 - 1e-9 <= h <= 0.060 + 1e-9]
        found = [v for v in lower.values() if math.isfinite(v)]
        see = f"with hydrostatic={other}: " if other else ""
        rows += [
            _row("~7 Hz is the minimum frequency at which rigid pads carry the weight (Fig. 4)", "7 Hz",
                 f"{_fmt_hz(m['f_min'], lowest)} (best height; weight {weight:.3f} N)",
                 "|ours - 7 Hz| <= 0.5 Hz agree, <= 1 Hz partial", cl.judge(abs(m["f_min"] - 7.0), 0.5, 1.0),
                 cause=f"best rigid lift at 7 Hz {m['best_7']:.3f} N; {see}{_fmt_hz(measures[other]['f_min'], lowest)}"
                 if other else "", reading=tag),
            _row("the rigid lift has an interior optimum at each frequency of 7-12 Hz (Fig. 4), 50-60 mm", "50-60 mm",
                 "; ".join(f"{f:g} Hz: {_fmt_mm(h)}" for f, h in opt.items()),
                 "all optima in 50-60 mm agree; at least half partial",
                 cl.judge(len(opt) - len(in_range), 0, len(opt) / 2), reading=tag),
            _row("at 7 Hz the rigid lift peaks above the water, not at the lowest height (Fig. 4)", "interior",
                 _fmt_mm(opt.get(7.0, math.nan)), "a maximum above the lowest swept height agrees",
                 cl.judge(0.0 if math.isfinite(opt.get(7.0, math.nan)) else math.inf, 0.0),
                 cause=f"{see}{_fmt_mm(measures[other]['optimum'].get(7.0, math.nan))}" if other else "",
                 reading=tag),
            _row("below the optimum lies an unstable equilibrium: no recovery below about 40 mm (§V-B)", "40 mm",
                 "; ".join(f"{f:g} Hz: {_fmt_mm(h)}" for f, h in lower.items()),
                 "mean over the frequencies that have one within 10 mm of 40 mm agree, 20 mm partial",
                 cl.judge(abs(np.mean(found) * 1e3 - 40.0) if found else math.inf, 10.0, 20.0),
                 cause="the lift stays above the weight down to the lowest swept height: no lower equilibrium"
                 if not found else "", reading=tag),
        ]
    return rows, measures


def compliant_rows(lift: xr.Dataset, hydrostatic: str, default_shape: str) -> tuple[list[dict], dict]:
    """The +20% row for each folded-pad shape, at the rigid optimum and where +20% holds."""
    rows, tables = [], {}
    rigid = cl._rigid(lift, hydrostatic).sel(frequency=slice(*cl.PAPER_BAND))
    for shape in lift["water.compliant_shape"].values:
        shape = str(shape)
        gain = cl.compliant_gain(lift, hydrostatic, shape)
        at_opt = [float(gain.sel(frequency=f, height=rigid.sel(frequency=f).idxmax("height")))
                  for f in rigid["frequency"].values]
        mean = float(np.mean(at_opt))
        where = cl.heights_where(gain)
        tables[shape] = gain
        at = ", ".join(f"{h * 1e3:.0f}" for h in where) + " mm" if where else "no swept height"
        rows.append(_row("compliant pads give about +20% lift (§IV-A, Fig. 4)", "+20%",
                         f"{100 * mean:+.0f}% at the rigid optimum (mean of 7-12 Hz); +20 +- 5% at every 7-12 Hz "
                         f"at: {at}",
                         "mean gain at the rigid optimum within 5 points of +20% agree, 15 points partial",
                         cl.judge(abs(100 * mean - 20), 5, 15),
                         cause="the gain grows toward the water, where the rigid pad's pull-out loss grows; "
                         f"+20% holds at {at}",
                         reading=f"compliant_shape={shape}" + (" (default)" if shape == default_shape else "")))
    comp = lift["lift"].sel({"footpad": "compliant", "water.hydrostatic": hydrostatic,
                             "water.compliant_shape": default_shape}).sel(frequency=slice(*cl.PAPER_BAND))
    falling = int((comp.diff("height") < 0).all("height").sum())
    rows.append(_row("compliant-pad lift keeps rising as the body nears the water (Fig. 4)", "monotone",
                     f"monotone at {falling} of {comp.sizes['frequency']} frequencies",
                     "monotone at every frequency of 7-12 Hz agree", cl.judge(comp.sizes["frequency"] - falling, 0)))
    return rows, tables


def vertical_rows(height: xr.Dataset, default: str) -> tuple[list[dict], dict]:
    """From rest at 70 mm: which frequencies settle and which sink, per hydrostatic reading."""
    rows, measures = [], {}
    h0 = 0.07
    for hyd in height["water.hydrostatic"].values:
        hyd = str(hyd)
        out = cl.from_rest(height, h0, hyd)
        steady = cl.from_rest(height, h0, hyd, var="steady_height")
        freqs = out["frequency"].values
        settled = [float(f) for f, o in zip(freqs, out.values, strict=True) if o == vertical_exp.SETTLED]
        sank = [float(f) for f, o in zip(freqs, out.values, strict=True) if o == vertical_exp.SANK]
        measures[hyd] = {"settled": settled, "sank": sank}
        low = min(settled) if settled else math.nan
        rows.append(_row("7-12 Hz is the range that converges to a steady height; too low a frequency sinks (§V-B)",
                         "7-12 Hz",
                         f"from rest at {h0 * 1e3:.0f} mm: settles at "
                         + ", ".join(f"{f:g} Hz ({float(steady.sel(frequency=f)) * 1e3:.0f} mm)" for f in settled)
                         + f"; sinks at {', '.join(f'{f:g}' for f in sank) or 'none'} Hz",
                         "lowest settling frequency within 1 Hz of 7 Hz agree (our model has no upper limit: no "
                         "cavity collapse), within 2 Hz partial", cl.judge(abs(low - 7.0), 1.0, 2.0),
                         cause="below 7 Hz the free body settles low, where the pads stay submerged through most of "
                         "the stroke" if low < 6.0 else "",
                         reading=f"hydrostatic={hyd}" + (" (default)" if hyd == default else "")))
    return rows, measures


def roll_rows(roll: xr.Dataset, moment: float, moment_peak: float) -> tuple[list[dict], dict]:
    """Roll moment, the minimum inertia by our criterion and by the paper's readings, the 3-D runs."""
    proto = float(roll["roll_inertia_assembled"].sel(inertia=3.99e-5, method="nearest").values.ravel()[0])
    i_min = roll["min_inertia"]
    table = roll["min_inertia_reading"]
    f_ends = [float(roll["frequency"].values.min()), float(roll["frequency"].values.max())]
    both = {}
    for reading in table["reading"].values:
        for unit in table["roll_unit"].values:
            v = table.sel(reading=reading, roll_unit=unit).sel(frequency=f_ends).values
            both[str(reading), str(unit)] = v
    repro = [f"{r} ({u})" for (r, u), v in both.items() if np.all(np.abs(v / PAPER_I_MIN - 1) <= 0.2)]
    pace = roll.sel(gait="pace")
    proto7 = pace.sel(inertia=3.99e-5, method="nearest").sel(frequency=7.0, method="nearest")
    cap, proto_roll = int(proto7["outcome"]), math.degrees(float(proto7["roll_max"]))
    heavy = pace["roll_amplitude"].sel(inertia=PAPER_I_MIN, method="nearest").sel(frequency=7.0, method="nearest")
    amp_deg = math.degrees(float(heavy))
    ours_range = f"{float(i_min.min()):.2e}-{float(i_min.max()):.2e} kg m^2"
    three_d = {float(f): cl.stable_above(roll, float(f)) for f in roll["frequency"].values}
    # Conservative at f: every swept inertia at or above the pendulum bound is stable in 3-D.
    outcome = pace["outcome"]
    conservative = [float(f) for f in roll["frequency"].values
                    if (outcome.sel(frequency=f).where(outcome["inertia"] >= float(i_min.sel(frequency=f)), drop=True)
                        == roll_exp.STABLE).all()]
    rows = [
        _row("mean water roll moment ~3.59e-2 N m (prototype, pace)", "3.59e-2 N m",
             f"{moment:.2e} N m mean |M| (peak {moment_peak:.2e}) at 7 Hz, 50 mm",
             "within 15% agree, 30% partial", cl.judge(abs(moment / 3.59e-2 - 1), 0.15, 0.30)),
        _row("roll acceleration > 900 rad/s^2 (the moment row over the roll inertia)", "> 900 rad/s^2",
             f"{moment / 3.99e-5:.0f} rad/s^2 on 3.99e-5 kg m^2 (Table I); {moment / proto:.0f} on the 3-D "
             f"prototype's assembled {proto:.2e}", "follows from the moment row", "derived"),
        _row("~1.2e-3 kg m^2 roll inertia needed for stability (§VI, Fig. 9)", "1.2e-3 kg m^2",
             f"{ours_range} at {f_ends[0]:g}-{f_ends[1]:g} Hz (f_max of four legs with pull-out, "
             "roll Hz vs running Hz)",
             "within 20% of 1.2e-3 at both ends of the range agree", cl.judge(
                 float(np.max(np.abs(i_min.sel(frequency=f_ends).values / PAPER_I_MIN - 1))), 0.2),
             cause=("readings that give 1.2e-3 +- 20% at both frequencies: " + ", ".join(repro)) if repro
             else "no reading in the table below gives 1.2e-3 +- 20% at both frequencies"),
        _row("the prototype (3.99e-5 kg m^2) is unstable in roll (§VI)", "unstable",
             f"3-D, pace, 7 Hz: {roll_exp.OUTCOMES[cap]}, largest |roll| {proto_roll:.1f} deg in "
             f"{float(proto7['sim_time']):.2f} s",
             "capsized, or |roll| past the pendulum's 30 deg design limit before the run ended, agrees",
             cl.judge(0.0 if cap == roll_exp.CAPSIZED or proto_roll > 30.0 else math.inf, 0.0)),
        _row("with 1.2e-3 kg m^2 the roll stays within about +-6 deg (Fig. 10)", "+-6 deg",
             f"+-{amp_deg:.1f} deg (3-D, pace, 7 Hz)", "amplitude <= 6.6 deg (6 deg + 10%) agree, <= 9 deg partial",
             cl.judge(max(amp_deg - 6.6, 0.0), 0.0, 9.0 - 6.6)),
        _row("the pendulum bound is conservative: the 3-D robot is stable above it (§VI)", "stable above",
             "; ".join(f"{f:g} Hz: pendulum {float(i_min.sel(frequency=f)):.2e}, 3-D stable from {s:.2e}"
                       for f, s in three_d.items()) + " (pace; the swept inertias)",
             "every swept inertia at or above the pendulum bound stable in 3-D, at every frequency, agrees; "
             "at some frequencies partial", cl.judge(len(three_d) - len(conservative), 0, len(three_d) - 1),
             cause=("not conservative at " + ", ".join(f"{f:g}" for f in three_d if f not in conservative)
                    + " Hz: the 3-D body capsizes above the bound there") if len(conservative) < len(three_d)
             else ""),
    ]
    return rows, {"readings": both, "reproduce": repro, "three_d": three_d, "prototype_assembled": proto}


def claims(cfgs: dict, ds: dict, fig3: dict) -> tuple[list[dict], dict]:
    """Every claim row (readings beside the defaults) and the measures behind them."""
    lift, w = ds["lift"], cfgs["lift"].water
    weight = float(lift.attrs["weight_N"])
    rows, m_lift = lift_rows(lift, w.hydrostatic, weight)
    comp, gains = compliant_rows(lift, w.hydrostatic, w.compliant_shape)
    vert, m_vert = vertical_rows(ds["height"], w.hydrostatic)
    at7 = {"footpad": "rigid", "water.hydrostatic": w.hydrostatic, "water.compliant_shape": w.compliant_shape}
    rm = lift["roll_moment_abs_mean"].sel(at7).sel(frequency=7.0, height=0.05, method="nearest")
    rm_max = lift["roll_moment_max"].sel(at7).sel(frequency=7.0, height=0.05, method="nearest")
    roll, m_roll = roll_rows(ds["roll"], float(rm), float(rm_max))
    d = 2 * w.radius
    re_mean, re_peak = (w.density * fig3[k] * d / WATER_VISCOSITY for k in ("mean_speed", "max_speed"))
    re_row = _row("Reynolds number 7.2e4 at 7 Hz (§IV-B)", "7.2e4",
                  f"{re_mean:.1e} at the mean pad speed {fig3['mean_speed']:.2f} m/s, {re_peak:.1e} at the peak "
                  f"{fig3['max_speed']:.2f} m/s (d = {d * 100:.0f} cm, mu = 1.0e-3 Pa s); the paper's value is "
                  f"{7.2e4 * WATER_VISCOSITY / (w.density * d):.2f} m/s",
                  "the paper's value within [mean, peak] agrees (the paper does not say which speed)",
                  cl.judge(0.0 if re_mean <= 7.2e4 <= re_peak else math.inf, 0.0))
    measures = {"lift": m_lift, "gain": gains, "vertical": m_vert, "roll": m_roll, "weight": weight,
                "roll_moment": float(rm), "reynolds": (re_mean, re_peak)}
    return rows + comp + vert + [re_row] + roll, measures


def _gain_table(gains: dict, lines: list[str]) -> None:
    for shape, gain in gains.items():
        g = gain.sel(frequency=slice(*cl.PAPER_BAND), height=slice(0.04, 0.07))
        lines += ["", f"Compliant / rigid - 1, `compliant_shape: {shape}` (rows: frequency, columns: COM height):", "",
                  "| Hz | " + " | ".join(f"{h * 1e3:.0f} mm" for h in g["height"].values) + " |",
                  "|---|" + "---|" * g.sizes["height"]]
        for f in g["frequency"].values:
            lines.append(f"| {f:g} | " + " | ".join(f"{100 * v:+.0f}%" for v in g.sel(frequency=f).values) + " |")


def _study_tables(ds: dict, readings: dict, lines: list[str]) -> None:
    """The tables docs/vertical.md and docs/roll.md quote: steady heights, pendulum, 3-D roll."""
    height, roll = ds["height"], ds["roll"]
    sh = height["steady_height"].sel({"velocity": 0.0, "water.hydrostatic": readings["hydrostatic"]})
    high = sh.sel(height=slice(0.06, None))
    freqs = sh["frequency"].values
    lines += ["", "## Steady heights (boundary condition II)", "",
              f"Steady COM height (mm) from rest at {high['height'].values.min() * 1e3:.0f}-"
              f"{high['height'].values.max() * 1e3:.0f} mm (mean; spread over initial heights in brackets), "
              f"hydrostatic={readings['hydrostatic']}; '-' = did not settle from every one of them:", "",
              "| pad | " + " | ".join(f"{f:g} Hz" for f in freqs) + " |", "|---|" + "---|" * len(freqs)]
    for pad in sh["footpad"].values:
        cells = []
        for f in freqs:
            v = high.sel(footpad=pad, frequency=f).values * 1e3
            cells.append("-" if not np.isfinite(v).all() else f"{v.mean():.1f} ({np.ptp(v):.1f})")
        lines.append(f"| {pad} | " + " | ".join(cells) + " |")
    outcome = height["outcome"].sel({"water.hydrostatic": readings["hydrostatic"]})
    for v0 in outcome["velocity"].values:
        lines += ["", f"Outcome by initial height (rows) and frequency, at initial velocity {v0:g} m/s, rigid pads "
                  "(S settled, x sank, F flew, D diverged, U unsettled):", "",
                  "| h0 | " + " | ".join(f"{f:g}" for f in freqs) + " |", "|---|" + "---|" * len(freqs)]
        marks = {vertical_exp.SETTLED: "S", vertical_exp.SANK: "x", vertical_exp.FLEW: "F",
                 vertical_exp.DIVERGED: "D", vertical_exp.UNSETTLED: "U"}
        for h0 in outcome["height"].values:
            row = outcome.sel(velocity=v0, footpad="rigid", height=h0).values
            lines.append(f"| {h0 * 1e3:.0f} mm | " + " | ".join(marks[int(o)] for o in row) + " |")
    lines += ["", "## Roll: pendulum and 3-D", "", "| f_run (Hz) | " + " | ".join(
        f"{f:g}" for f in roll["frequency"].values) + " |", "|---|" + "---|" * roll.sizes["frequency"],
              "| f_max (N) | " + " | ".join(f"{v:.2f}" for v in roll["f_max"].values) + " |",
              "| I_min (kg m^2) | " + " | ".join(f"{v:.2e}" for v in roll["min_inertia"].values) + " |"]
    for gait in roll["gait"].values:
        amp = roll["roll_amplitude"].sel(gait=gait)
        out = roll["outcome"].sel(gait=gait)
        lines += ["", f"3-D roll amplitude (deg) after the transient, {gait}; rows: running frequency, columns: "
                  "assembled roll inertia (kg m^2); x capsized, s sank:", "",
                  "| f | " + " | ".join(f"{i:.2e}" for i in roll["inertia"].values) + " |",
                  "|---|" + "---|" * roll.sizes["inertia"]]
        for f in roll["frequency"].values:
            cells = []
            for i in roll["inertia"].values:
                o = int(out.sel(frequency=f, inertia=i))
                cells.append({roll_exp.CAPSIZED: "x", roll_exp.SANK: "s"}.get(
                    o, f"{math.degrees(float(amp.sel(frequency=f, inertia=i))):.1f}"))
            lines.append(f"| {f:g} Hz | " + " | ".join(cells) + " |")


def write_markdown(rows, extra: dict, path: Path):
    command = "python -m wr_jax.report" + (" --quick" if extra["quick"] else "")
    counted = [r for r in rows if r["verdict"] != "derived"]
    tally = {v: sum(r["verdict"] == v for r in counted) for v in ("agree", "partial", "differ")}
    reused = f" ({extra['reused']} of 5 studies reused from an earlier run with --resume)" if extra["reused"] else ""
    lines = ["# wr_jax against the paper", "",
             f"Generated by `{command}` in {extra['wall_s']:.0f} s{reused}. Every 'ours' is computed from its "
             "datasets; every "
             "verdict follows from the rule beside it (`wr_jax/claims.py`). Rows marked with a reading show the "
             "paper's ambiguous passages read both ways; '(default)' is the reading the code uses.", "",
             "| claim | reading | paper | ours | rule | verdict | cause |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['claim']} | {r['reading']} | {r['paper']} | {r['ours']} | {r['rule']} | {r['verdict']} "
                     f"| {r['cause']} |")
    lines += ["", f"{tally['agree']} agree, {tally['partial']} partial, {tally['differ']} differ of {len(counted)} "
              "counted rows (derived rows are not counted).", "", "## Readings of the folded pad"]
    _gain_table(extra["measures"]["gain"], lines)
    lines += ["", "## Readings of the roll criterion (§VI)", "",
              "Pendulum minimum inertia (kg m^2) at the ends of the swept range for each f_max and each unit of the "
              "roll frequency (running frequency in Hz); 'reproduces' = within 20% of 1.2e-3 at both.", "",
              "| f_max | roll frequency in | I_min (low f) | I_min (high f) | reproduces 1.2e-3 |",
              "|---|---|---|---|---|"]
    for (reading, unit), v in extra["measures"]["roll"]["readings"].items():
        ok = bool(np.all(np.abs(v / PAPER_I_MIN - 1) <= 0.2))
        lines.append(f"| {reading} | {unit} | {v[0]:.2e} | {v[-1]:.2e} | {'yes' if ok else 'no'} |")
    _study_tables(extra["datasets"], extra["readings"], lines)
    lines += ["", "## Convergence", "",
              "Largest relative error over the rigid-pad points against the finest level:", ""]
    for axis, rows_c in extra["convergence"].items():
        lines.append(f"- {axis}: " + ", ".join(f"{r['level']:g}: {r['error']:.1e}" for r in rows_c)
                     + f"; finest two levels differ by {rows_c[-1].get('change_from_previous', float('nan')):.1e}")
    red = extra["reduced"]
    lines += ["", "## Reduced-order model vs MJX (fixed base)", "",
              f"Largest relative lift difference over the lift map's points: {red['max_error']:.2%} (median "
              f"{red['median_error']:.2%}); the reduced model shares `foot_wrench` with MJX, so this checks the "
              "dynamics (controller tracking, leg inertia, loop compliance), not the water model. "
              f"{red['points']:,} reduced points in {red['time_s']:.2f} s.", "",
              f"Vertical (1-D body ODE on the same lift vs the 3-D slide): steady heights differ by at most "
              f"{red['vertical_max_mm']:.2f} mm.", "",
              "## Figures", "", "![Fig. 3](fig3_foot_path.png)", "![Fig. 4](lift/lift_map.png)",
              "![Fig. 7](height/steady_height.png)", "![Fig. 9](roll/pendulum.png)",
              "![Fig. 10](roll/roll_vs_time.png)", "![convergence](convergence.png)"]
    path.write_text("\n".join(lines) + "\n")


def _study(cfg: config_mod.Config, out: Path, resume: bool, log) -> xr.Dataset:
    """The study's dataset: run it, or with ``resume`` read a finished one made from the same config."""
    done = out / "results.nc"
    if resume and done.exists():
        old = xr.load_dataset(done, engine="h5netcdf")
        if old.attrs.get("config") == results.config_text(cfg):
            log(f"report: {cfg.name}: reusing {done}")
            old.attrs["reused"] = 1
            return old
    log(f"report: running {cfg.name}")
    return grid_search(cfg, out=out, resume=resume)


def build(out: Path, quick: bool = False, log=print, resume: bool = False) -> dict:
    """Run (or, with ``resume``, reuse) every study, then write the figures and ``report.md``."""
    t0 = time.perf_counter()
    cfgs = _configs(quick)
    ds = {name: _study(cfgs[name], out / name, resume, log)
          for name in ("lift", "height", "roll", "conv_dt", "conv_strips")}
    rigid = {"footpad": "rigid"}
    studies = {"sim.timestep": convergence.study(ds["conv_dt"], "sim.timestep", where=rigid),
               "water.n_strips": convergence.study(ds["conv_strips"], "water.n_strips", where=rigid)}
    convergence_figure(studies, out / "convergence.png")
    fig3 = foot_path_figure(cfgs["lift"], 7.0, 0.05, out / "fig3_foot_path.png")
    rows, measures = claims(cfgs, ds, fig3)
    # The reduced model on the default readings' lift map.
    w = cfgs["lift"].water
    lift = ds["lift"].sel({"water.hydrostatic": w.hydrostatic, "water.compliant_shape": w.compliant_shape})
    f, h, p = np.meshgrid(lift["frequency"].values, lift["height"].values, lift["footpad"].values, indexing="ij")
    t = time.perf_counter()
    red = reduced.fixed_base(cfgs["lift"], f, h, p)
    t_red = time.perf_counter() - t
    err = np.abs(red["lift"] - lift["lift"].values) / np.abs(lift["lift"].values)
    # Vertical: the 1-D body ODE against the 3-D steady heights, from the highest initial height at rest.
    sh = ds["height"]["steady_height"].sel({"water.hydrostatic": w.hydrostatic})
    sh = sh.sel(velocity=0.0) if "velocity" in sh.dims else sh
    sh = sh.isel(height=-1) if "height" in sh.dims else sh
    fv, pv = np.meshgrid(sh["frequency"].values, sh["footpad"].values if "footpad" in sh.dims else ["rigid"],
                         indexing="ij")
    h0 = float(ds["height"]["height"].values[-1]) if "height" in ds["height"].dims else cfgs["height"].run.height
    red_v = reduced.vertical(cfgs["height"], fv, np.full(fv.shape, h0), pv)["steady_height"]
    dv = np.abs(red_v - sh.values.reshape(fv.shape)) * 1e3
    extra = {"quick": quick, "convergence": studies, "wall_s": time.perf_counter() - t0, "measures": measures,
             "datasets": ds, "readings": {"hydrostatic": w.hydrostatic, "compliant_shape": w.compliant_shape},
             "reused": sum(d.attrs.get("reused", 0) for d in ds.values()),
             "reduced": {"max_error": float(np.nanmax(err)), "median_error": float(np.nanmedian(err)),
                         "points": int(f.size), "time_s": t_red,
                         "vertical_max_mm": float(np.nanmax(dv)) if np.isfinite(dv).any() else math.nan}}
    write_markdown(rows, extra, out / "report.md")
    return {"claims": rows, **extra}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wr_jax.report", description=__doc__)
    ap.add_argument("--out", default="sweeps/paper", help="output directory (default sweeps/paper/)")
    ap.add_argument("--quick", action="store_true", help="small grids (for tests)")
    ap.add_argument("--resume", action="store_true",
                    help="reuse finished studies in --out made from the same configs; continue unfinished ones")
    args = ap.parse_args(argv)
    res = build(Path(args.out), args.quick, log=lambda m: print(m, file=sys.stderr, flush=True), resume=args.resume)
    counted = [r for r in res["claims"] if r["verdict"] != "derived"]
    tally = ", ".join(f"{sum(r['verdict'] == v for r in counted)} {v}" for v in ("agree", "partial", "differ"))
    print(f"{tally} of {len(counted)} claims; wrote {args.out}/report.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
