"""Validation report: ``python -m wr_jax.report [--out DIR] [--quick]``.

Regenerates into DIR (default ``sweeps/paper/``) the paper's figures (Fig. 3, 4, 7, 9, 10), the
convergence study and the reduced-order cross-check, and ``report.md``: each quantitative
claim of the paper beside ours, agree/differ, and for each difference its cause.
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

from . import config as config_mod  # noqa: E402
from . import convergence, reduced  # noqa: E402
from .kinematics import leg_pose, pad_axes_torso  # noqa: E402
from .model import links_of  # noqa: E402
from .search import grid_search  # noqa: E402

WATER_VISCOSITY = 1.0e-3  # Pa s, water at 20 C (for the Reynolds number)
PADS = {"rigid": 1.0, "compliant": 0.25, "compliant_text": 0.56}


def _configs(quick: bool) -> dict[str, config_mod.Config]:
    lift_file = config_mod.load("configs/lift.yaml")
    lift = config_mod.with_overrides(lift_file, {"water.footpads": PADS})
    height = config_mod.load("configs/height.yaml")
    roll = config_mod.load("configs/roll.yaml")
    conv_dt = config_mod.load("configs/convergence_dt.yaml")
    conv_strips = config_mod.load("configs/convergence_strips.yaml")
    sweeps = {"lift": {**lift_file.sweep, "footpad": list(PADS)}, "height": height.sweep, "roll": roll.sweep,
              "conv_dt": conv_dt.sweep, "conv_strips": conv_strips.sweep}
    if quick:
        sweeps = {
            "lift": {"frequency": [6.0, 7.0, 8.0, 10.0], "height": [0.03, 0.05, 0.07], "footpad": list(PADS)},
            "height": {"frequency": [7.0, 11.0], "height": [0.07], "footpad": ["rigid"]},
            "roll": {"inertia": [3.99e-5, 1.2e-3], "frequency": [7.0], "gait": ["pace", "trot"]},
            "conv_dt": {"sim.timestep": [1e-3, 5e-4, 2.5e-4], "frequency": [10.0], "height": [0.05]},
            "conv_strips": {"water.n_strips": [8, 16, 32], "frequency": [10.0], "height": [0.05]},
        }
        height = config_mod.with_overrides(height, {"vertical.max_time": 2.5,
                                                    "vertical.trajectories": []})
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
        ax.set_ylabel("max |lift - finest| / max lift")
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _weight(ds):
    return float(ds.attrs["weight_N"])


def _interp_crossing(x, y, level):
    """First x where y falls through level (linear)."""
    for i in range(len(x) - 1):
        if (y[i] - level) * (y[i + 1] - level) <= 0 and y[i] != y[i + 1]:
            return float(x[i] + (level - y[i]) * (x[i + 1] - x[i]) / (y[i + 1] - y[i]))
    return math.nan


def claims(cfg: config_mod.Config, lift: xr.Dataset, height: xr.Dataset, roll: xr.Dataset, fig3: dict) -> list[dict]:
    """The paper's quantitative claims beside ours."""
    w = _weight(lift)
    rigid = lift["lift"].sel(footpad="rigid")
    at50 = rigid.sel(height=0.05, method="nearest")
    f_min = _interp_crossing(-at50["frequency"].values, -at50.values, -w)
    f_min = -f_min if not math.isnan(f_min) else float("nan")
    best = rigid["height"].values[rigid.argmax("height").values] * 1e3
    freqs = rigid["frequency"].values
    interior = [f"{f:g} Hz: {b:.0f} mm" for f, b in zip(freqs, best, strict=True) if f >= 8]
    ratio = (lift["lift"].sel(footpad="compliant") / rigid).sel(height=slice(0.04, 0.07))
    ratio_text = (lift["lift"].sel(footpad="compliant_text") / rigid).sel(height=slice(0.04, 0.07))
    comp = lift["lift"].sel(footpad="compliant")
    rising = bool((comp.diff("height") < 0).all())
    sh = height["steady_height"]
    if "velocity" in sh.dims:
        sh = sh.sel(velocity=0.0)
    settled_f = sorted({float(f) for f in sh["frequency"].values if np.isfinite(sh.sel(frequency=f).values).all()})
    rho, d = cfg.water.density, 2 * cfg.water.radius
    re = rho * fig3["max_speed"] * d / WATER_VISCOSITY
    at7 = {"frequency": 7.0, "height": 0.05}
    rm = float(lift["roll_moment_abs_mean"].sel(footpad="rigid").sel(at7, method="nearest"))
    rm_max = float(lift["roll_moment_max"].sel(footpad="rigid").sel(at7, method="nearest"))
    i_min = roll["min_inertia"].values
    pace = roll.sel(gait="pace").sel(frequency=7.0, method="nearest")
    amp = pace["roll_amplitude"].sel(inertia=1.2e-3, method="nearest")
    cap = pace["capsized"].sel(inertia=3.99e-5, method="nearest")
    rows = [
        ("~7 Hz is the minimum frequency to carry the ~0.6 N weight with rigid pads",
         "7 Hz", f"{f_min:.2f} Hz at 50 mm (weight {w:.3f} N); below 50 mm lift stays near the weight down to 5 Hz",
         abs(f_min - 7) < 0.5,
         "at 50 mm it agrees; our lift at 20-40 mm is flatter than the paper's (hydrostatic 2gd term)"),
        ("50-60 mm is the optimal separation (rigid pads)", "50-60 mm", "; ".join(interior) or "no interior maximum",
         all(45 <= b <= 65 for f, b in zip(freqs, best, strict=True) if f >= 8),
         "below 8 Hz our rigid lift has no interior maximum (it keeps rising to 20 mm)"),
        ("compliant pads give about +20% lift", "+20%",
         f"+{100 * (float(ratio.min()) - 1):.0f}% to +{100 * (float(ratio.max()) - 1):.0f}% (r_R = r/4, eq.); "
         f"+{100 * (float(ratio_text.min()) - 1):.0f}% to +{100 * (float(ratio_text.max()) - 1):.0f}% "
         "(area 69% smaller, text)", False,
         "the paper's two descriptions of the folded pad disagree; neither gives +20% over 40-70 mm here"),
        ("compliant-pad lift rises as the body nears the water", "monotone", "monotone" if rising else "not monotone",
         rising, ""),
        ("7-12 Hz is the range that converges to a steady height", "7-12 Hz",
         f"settles from rest at {min(settled_f):g}-{max(settled_f):g} Hz (all swept)" if settled_f else "none",
         False, "no upper limit: the air-cavity collapse that bounds 12 Hz is not modelled; no lower one from rest "
                "(see the 40 mm row)"),
        ("no recovery once below about 40 mm", "40 mm", "no static level: from rest it recovers from 10 mm; "
         "sinking needs downward speed (docs/vertical.md)", False,
         "the hydrostatic 2gd term of eq. 10 grows with depth, so deep pads lift more"),
        ("Reynolds number 7.2e4 at 7 Hz", "7.2e4", f"{re:.1e} (peak pad speed {fig3['max_speed']:.2f} m/s, d = 4 cm)",
         abs(math.log10(re / 7.2e4)) < 0.15, "" if abs(math.log10(re / 7.2e4)) < 0.15 else "speed definition"),
        ("mean water roll moment ~3.59e-2 N m (prototype, pace)", "3.59e-2 N m",
         f"{rm:.2e} N m mean |M| (peak {rm_max:.2e}) at 7 Hz, 50 mm", abs(rm / 3.59e-2 - 1) < 0.15, ""),
        ("roll acceleration > 900 rad/s^2 on 3.99e-5 kg m^2", "> 900 rad/s^2",
         f"{rm / 3.99e-5:.0f} mean, {rm_max / 3.99e-5:.0f} peak", rm / 3.99e-5 > 900, ""),
        ("~1.2e-3 kg m^2 roll inertia needed for stability", "1.2e-3 kg m^2",
         f"{i_min.min():.2e}-{i_min.max():.2e} kg m^2 (pendulum, Hz vs Hz)", False,
         "unexplained factor ~9; readings tried in docs/roll.md; the 3-D model agrees with our bound"),
        ("the prototype (3.99e-5 kg m^2) is unstable in roll", "capsizes", "capsizes (pace, 7 Hz)" if bool(cap)
         else "does not capsize", bool(cap), ""),
        ("with 1.2e-3 kg m^2 the roll stays within about +-6 deg", "+-6 deg",
         f"+-{math.degrees(float(amp)):.1f} deg (pace, 7 Hz)", math.degrees(float(amp)) <= 6.5, ""),
    ]
    return [{"claim": c, "paper": p, "ours": o, "agree": a, "cause": why} for c, p, o, a, why in rows]


def write_markdown(rows, extra: dict, path: Path):
    command = "python -m wr_jax.report" + (" --quick" if extra["quick"] else "")
    lines = ["# wr_jax against the paper", "", f"Generated by `{command}` in {extra['wall_s']:.0f} s.",
             "", "| claim | paper | ours | agree | cause of the difference |", "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['claim']} | {r['paper']} | {r['ours']} | {'agree' if r['agree'] else 'differ'} | "
                     f"{r['cause']} |")
    n_agree = sum(r["agree"] for r in rows)
    lines += ["", f"{n_agree} of {len(rows)} claims agree.", "", "## Convergence", ""]
    for axis, rows_c in extra["convergence"].items():
        lines.append(f"- {axis}: " + ", ".join(f"{r['level']:g}: {r['error']:.1e}" for r in rows_c)
                     + f"; finest two levels differ by {rows_c[-1].get('change_from_previous', float('nan')):.1e}")
    red = extra["reduced"]
    lines += ["", "## Reduced-order model vs MJX (fixed base)", "",
              f"Largest |lift difference| / largest lift over the lift map: {red['max_error']:.2%}; median "
              f"{red['median_error']:.2%}. Differences come from the controller's tracking (MJX cranks are not "
              "exactly at constant speed), the legs' inertia and the loop closures' compliance, absent in the "
              f"reduced model. {red['points']:,} reduced points in {red['time_s']:.2f} s.", "",
              f"Vertical (1-D body ODE on the same lift vs the 3-D slide): steady heights differ by at most "
              f"{red['vertical_max_mm']:.2f} mm.", "",
              "## Figures", "", "![Fig. 3](fig3_foot_path.png)", "![Fig. 4](lift/lift_map.png)",
              "![Fig. 7](height/steady_height.png)", "![Fig. 9](roll/pendulum.png)",
              "![Fig. 10](roll/roll_vs_time.png)",
              "![convergence](convergence.png)"]
    path.write_text("\n".join(lines) + "\n")


def build(out: Path, quick: bool = False, log=print) -> dict:
    t0 = time.perf_counter()
    cfgs = _configs(quick)
    ds = {}
    for name in ("lift", "height", "roll", "conv_dt", "conv_strips"):
        log(f"report: running {name}")
        ds[name] = grid_search(cfgs[name], out=out / name)
    studies = {"sim.timestep": convergence.study(ds["conv_dt"], "sim.timestep"),
               "water.n_strips": convergence.study(ds["conv_strips"], "water.n_strips")}
    convergence_figure(studies, out / "convergence.png")
    fig3 = foot_path_figure(cfgs["lift"], 7.0, 0.05, out / "fig3_foot_path.png")
    lift = ds["lift"]
    f, h, p = np.meshgrid(lift["frequency"].values, lift["height"].values, lift["footpad"].values, indexing="ij")
    t = time.perf_counter()
    red = reduced.fixed_base(cfgs["lift"], f, h, p)
    t_red = time.perf_counter() - t
    err = np.abs(red["lift"] - lift["lift"].values) / np.nanmax(np.abs(lift["lift"].values))
    rows = claims(cfgs["lift"], lift, ds["height"], ds["roll"], fig3)
    # Vertical: the 1-D body ODE against the 3-D steady heights, from the highest initial height at rest.
    sh = ds["height"]["steady_height"]
    sh = sh.sel(velocity=0.0) if "velocity" in sh.dims else sh
    sh = sh.isel(height=-1) if "height" in sh.dims else sh
    fv, pv = np.meshgrid(sh["frequency"].values, sh["footpad"].values if "footpad" in sh.dims else ["rigid"],
                         indexing="ij")
    h0 = float(ds["height"]["height"].values[-1]) if "height" in ds["height"].dims else cfgs["height"].run.height
    red_v = reduced.vertical(cfgs["height"], fv, np.full(fv.shape, h0), pv)["steady_height"]
    dv = np.abs(red_v - sh.values.reshape(fv.shape)) * 1e3
    extra = {"quick": quick, "convergence": studies, "wall_s": time.perf_counter() - t0,
             "reduced": {"max_error": float(np.nanmax(err)), "median_error": float(np.nanmedian(err)),
                         "points": int(f.size), "time_s": t_red,
                         "vertical_max_mm": float(np.nanmax(dv))}}
    write_markdown(rows, extra, out / "report.md")
    return {"claims": rows, **extra}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wr_jax.report", description=__doc__)
    ap.add_argument("--out", default="sweeps/paper", help="output directory (default sweeps/paper/)")
    ap.add_argument("--quick", action="store_true", help="small grids (for tests)")
    args = ap.parse_args(argv)
    res = build(Path(args.out), args.quick, log=lambda m: print(m, file=sys.stderr, flush=True))
    n = sum(r["agree"] for r in res["claims"])
    print(f"{n}/{len(res['claims'])} claims agree; wrote {args.out}/report.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
