"""Validation report: ``python -m wr_jax report [--out DIR] [--quick]``.

Regenerates into DIR (default ``sweeps/paper/``) the paper's figures (Fig. 3, 4, 7, 9, 10), the
convergence study and the reduced-order cross-check, the films (``FILMS``), and ``report.md``: each
quantitative claim of the paper beside ours with a stated rule and the verdict it gives
(``wr_jax.paper.claims``), the readings of the paper's ambiguous passages side by side (hydrostatic
term, folded pad, roll criterion), and the tables the docs quote.
"""

from __future__ import annotations

import math
import re
import time
from pathlib import Path
from typing import get_args

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from wr_jax import config as config_mod
from wr_jax.backends import reduced
from wr_jax.experiments import roll as roll_exp
from wr_jax.experiments import vertical as vertical_exp
from wr_jax.output import results
from wr_jax.paper import claims as cl
from wr_jax.physics.kinematics import leg_pose, pad_axes_torso
from wr_jax.physics.model import links_of
from wr_jax.studies import convergence
from wr_jax.studies.search import compile_ahead, grid_search

# The readings the schema allows (the report runs each of them).
HYDROSTATIC = list(get_args(config_mod.Water.model_fields["hydrostatic"].annotation))
SHAPES = list(get_args(config_mod.Water.model_fields["compliant_shape"].annotation))
CAVITY = list(get_args(config_mod.Water.model_fields["cavity"].annotation))


def _readings_first(default: str, options: list[str]) -> list[str]:
    """The default reading first (the figures show the first value of an extra axis)."""
    return [default] + [o for o in options if o != default]


def _configs(quick: bool) -> dict[str, config_mod.Config]:
    lift = config_mod.load("lift")
    height = config_mod.load("height")
    window = config_mod.load("window")
    roll = config_mod.load("roll")
    conv_dt = config_mod.load("convergence_dt")
    conv_strips = config_mod.load("convergence_strips")
    # The Table I robot in pitch (its COM, no tail, pace): paper §VII's "pitch is unstable".
    pitch = config_mod.with_overrides(
        config_mod.load("pitch"), {"pitch.trajectories": [], "robot.tail.length": 0.0}
    )
    w = lift.water
    readings = {
        "water.hydrostatic": _readings_first(w.hydrostatic, HYDROSTATIC),
        "water.compliant_shape": _readings_first(w.compliant_shape, SHAPES),
        "water.cavity": _readings_first(w.cavity, CAVITY),
    }
    free = {
        k: readings[k] for k in ("water.hydrostatic", "water.cavity")
    }  # the window study's readings
    readings = {k: v for k, v in readings.items() if k != "water.cavity"}
    sweeps = {
        "lift": {**lift.sweep, **readings},
        "height": {**height.sweep, "water.hydrostatic": readings["water.hydrostatic"]},
        "window": {**window.sweep, **free},
        "roll": roll.sweep,
        "conv_dt": conv_dt.sweep,
        "conv_strips": conv_strips.sweep,
        "pitch": {"frequency": pitch.sweep["frequency"]},
    }
    if quick:
        sweeps = {
            "lift": {
                "frequency": [6.0, 7.0, 8.0, 10.0, 12.0],
                "height": [0.03, 0.04, 0.05, 0.06, 0.07],
                "footpad": ["rigid", "compliant"],
                **readings,
            },
            "height": {
                "frequency": [7.0, 11.0],
                "height": [0.07],
                "footpad": ["rigid"],
                "velocity": [0.0],
                "water.hydrostatic": readings["water.hydrostatic"],
            },
            "window": {
                "frequency": [5.0, 7.0, 12.0, 16.0],
                "height": [0.03, 0.07],
                "velocity": [-1.0, 0.0, 1.0],
                **free,
            },
            "roll": {"inertia": [3.99e-5, 1.2e-3], "frequency": [7.0, 12.0], "gait": ["pace"]},
            "conv_dt": {
                "sim.timestep": [1e-3, 5e-4, 2.5e-4],
                "frequency": [10.0],
                "height": [0.05],
                "footpad": ["rigid"],
            },
            "conv_strips": {
                "water.n_strips": [8, 16, 32],
                "frequency": [10.0],
                "height": [0.05],
                "footpad": ["rigid"],
            },
            "pitch": {"frequency": [7.0, 12.0]},
        }
        height = config_mod.with_overrides(
            height, {"vertical.max_time": 2.5, "vertical.trajectories": []}
        )
        window = config_mod.with_overrides(window, {"vertical.max_time": 2.5})
        roll = config_mod.with_overrides(
            roll,
            {
                "roll.max_time": 1.5,
                "roll.transient": 0.5,
                "roll.trajectories": roll.roll.trajectories[:1],
            },
        )
        fast = {"sim.warmup_cycles": 0.5, "sim.average_cycles": 1}
        lift, conv_dt, conv_strips = (
            config_mod.with_overrides(c, fast) for c in (lift, conv_dt, conv_strips)
        )
        # Seconds of simulation behind ~8 programs to compile: each compiled for compile time.
        lift, height, window, roll, conv_dt, conv_strips, pitch = (
            config_mod.with_overrides(c, {"sim.optimize_for": "compile"})
            for c in (lift, height, window, roll, conv_dt, conv_strips, pitch)
        )
    base = {
        "lift": lift,
        "height": height,
        "window": window,
        "roll": roll,
        "conv_dt": conv_dt,
        "conv_strips": conv_strips,
        "pitch": pitch,
    }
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
    x, z = (
        -foot[:, 0] * 100,
        (foot[:, 1] - r.h_com + height) * 100,
    )  # cm ahead of the crank, above water
    n = np.asarray(pad_axes_torso(pose.coupler_angle, np.radians(r.pad_angle)))[
        :, [0, 2], 2
    ]  # normal, (x, z)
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
        ax.plot(
            [x[i] - tang[i, 0], x[i] + tang[i, 0]],
            [z[i] - tang[i, 1], z[i] + tang[i, 1]],
            "b-",
            lw=1.5,
            alpha=0.6,
        )
    ax.plot(
        x[i_max],
        z[i_max],
        "^",
        color="tab:red",
        ms=10,
        label="maximum drag (plane normal to velocity)",
    )
    ax.plot(
        x[i_min],
        z[i_min],
        "o",
        color="tab:green",
        ms=9,
        label="minimum drag (velocity in the plane)",
    )
    ax.axhline(0, color="tab:blue", lw=1, ls="--", label="water surface")
    ax.set_aspect("equal")
    ax.set_xlabel("pad centre ahead of the crank axis (cm)")
    ax.set_ylabel("height above the water (cm)")
    ax.set_title(
        f"foot path, pad edge-on every 12 deg of crank; COM at {height * 1e3:.0f} mm", fontsize=9
    )
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return {"max_speed": float(speed.max()), "mean_speed": float(speed.mean())}


# The report's films: (file, title, config, points, cameras); each point is a column of sweepable
# keys.
FILMS = [
    (
        "pads_9Hz.mp4",
        "rigid (top) and compliant (bottom) pads at 9 Hz, 50 mm",
        "lift",
        [
            {"frequency": 9, "height": 0.05, "footpad": "rigid"},
            {"frequency": 9, "height": 0.05, "footpad": "compliant"},
        ],
        ("side",),
    ),
    (
        "roll_7Hz.mp4",
        "roll at 7 Hz, pace: the prototype's 3.99e-5 kg m^2 (top) rolls over, its hull's low side "
        "in "
        "the water, 1.2e-3 (bottom) does not",
        "roll",
        [
            {"frequency": 7, "inertia": 3.99e-5, "gait": "pace"},
            {"frequency": 7, "inertia": 1.2e-3, "gait": "pace"},
        ],
        ("front", "follow"),
    ),
    (
        "splash_12Hz.mp4",
        "12 Hz from 50 mm at rest: the cavity open (top) settles; with its lifetime (bottom) the "
        "pads re-enter their own cavities, the body flies and its hull splashes back",
        "window",
        [
            {"frequency": 12, "height": 0.05, "velocity": 0.0, "water.cavity": "open"},
            {"frequency": 12, "height": 0.05, "velocity": 0.0, "water.cavity": "lifetime"},
        ],
        ("side",),
    ),
    (
        "gait_prototype.mp4",
        "pace (top) and trot (bottom) at 7 Hz with the prototype's roll inertia",
        "roll",
        [
            {"frequency": 7, "inertia": 3.99e-5, "gait": "pace"},
            {"frequency": 7, "inertia": 3.99e-5, "gait": "trot"},
        ],
        ("front",),
    ),
]


def make_films(
    cfgs: dict, out: Path, size=(480, 360), duration: float | None = None, log=print
) -> list[dict]:
    """Render ``FILMS`` into ``out/films/``; return what each is, where, and its cost."""
    from wr_jax.output.film import render

    made = []
    for name, title, study, points, cameras in FILMS:
        log(f"report: film {name}")
        f = render(
            cfgs[study], points, out / "films" / name, cameras=cameras, size=size, duration=duration
        )
        made.append(
            {
                "title": title,
                "path": f.path.relative_to(out).as_posix(),
                "seconds": f.seconds,
                "mb": f.path.stat().st_size / 1e6,
                "render_s": f.render_s,
            }
        )
    return made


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


def _gain_table(gains: dict, lines: list[str]) -> None:
    for shape, gain in gains.items():
        g = gain.sel(frequency=slice(*cl.PAPER_BAND), height=slice(0.04, 0.07))
        lines += [
            "",
            f"Compliant / rigid - 1, `compliant_shape: {shape}` (rows: frequency, columns: COM "
            "height):",
            "",
            "| Hz | " + " | ".join(f"{h * 1e3:.0f} mm" for h in g["height"].values) + " |",
            "|---|" + "---|" * g.sizes["height"],
        ]
        for f in g["frequency"].values:
            lines.append(
                f"| {f:g} | "
                + " | ".join(f"{100 * v:+.0f}%" for v in g.sel(frequency=f).values)
                + " |"
            )


def _window_tables(measures: dict, lines: list[str]) -> None:
    """The window protocol per frequency (``claims.window_measures``), for each hydrostatic
    reading."""
    lines += [
        "",
        "## The running window (the paper's protocol, `configs/window.yaml`)",
        "",
        "Runs started above the rigid lift's optimum (every swept initial height above it, every "
        "initial "
        "velocity), by outcome; the recovery height is the lowest initial height (at rest) that "
        "settles. "
        "A frequency converges when every run started above the optimum settles with the hull dry.",
    ]
    for reading, m in measures.items():
        lines += [
            "",
            f"{reading}: window {m['window'][0]:g}-{m['window'][-1]:g} Hz"
            if m["window"]
            else f"{reading}: no frequency converges",
            "",
            "| Hz | optimum | started above | settled | sank | splashed | flew | unsettled | "
            "recovery height |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for f, p in m["per"].items():
            lines.append(
                f"| {f:g} | {p['optimum'] * 1e3:.0f} mm | {p['runs']} | {p['settled']} | "
                f"{p['sank']} | "
                f"{p['splashed']} | {p['flew']} | {p['unsettled']} | "
                + ("none" if not math.isfinite(p["recovery"]) else f"{p['recovery'] * 1e3:.0f} mm")
                + " |"
            )


def _study_tables(ds: dict, readings: dict, lines: list[str], extra_measures: dict) -> None:
    """The tables docs/vertical.md and docs/roll.md quote: steady heights, pendulum, 3-D roll."""
    height, roll = ds["height"], ds["roll"]
    sh = height["steady_height"].sel(
        {"velocity": 0.0, "water.hydrostatic": readings["hydrostatic"]}
    )
    high = sh.sel(height=slice(0.06, None))
    freqs = sh["frequency"].values
    lines += [
        "",
        "## Steady heights (boundary condition II)",
        "",
        f"Steady COM height (mm) from rest at {high['height'].values.min() * 1e3:.0f}-"
        f"{high['height'].values.max() * 1e3:.0f} mm (mean; spread over initial heights in "
        "brackets), "
        f"hydrostatic={readings['hydrostatic']}; '-' = did not settle from every one of them:",
        "",
        "| pad | " + " | ".join(f"{f:g} Hz" for f in freqs) + " |",
        "|---|" + "---|" * len(freqs),
    ]
    for pad in sh["footpad"].values:
        cells = []
        for f in freqs:
            v = high.sel(footpad=pad, frequency=f).values * 1e3
            cells.append("-" if not np.isfinite(v).all() else f"{v.mean():.1f} ({np.ptp(v):.1f})")
        lines.append(f"| {pad} | " + " | ".join(cells) + " |")
    outcome = height["outcome"].sel({"water.hydrostatic": readings["hydrostatic"]})
    for v0 in outcome["velocity"].values:
        lines += [
            "",
            f"Outcome by initial height (rows) and frequency, at initial velocity {v0:g} m/s, "
            "rigid pads "
            "(S settled with the hull dry, x sank, ~ splashed, F flew, D diverged, U unsettled):",
            "",
            "| h0 | " + " | ".join(f"{f:g}" for f in freqs) + " |",
            "|---|" + "---|" * len(freqs),
        ]
        marks = {
            vertical_exp.SETTLED: "S",
            vertical_exp.SANK: "x",
            vertical_exp.FLEW: "F",
            vertical_exp.DIVERGED: "D",
            vertical_exp.UNSETTLED: "U",
            vertical_exp.SPLASHED: "~",
        }
        for h0 in outcome["height"].values:
            row = outcome.sel(velocity=v0, footpad="rigid", height=h0).values
            lines.append(f"| {h0 * 1e3:.0f} mm | " + " | ".join(marks[int(o)] for o in row) + " |")
    _window_tables(extra_measures, lines)
    lines += [
        "",
        "## Roll: pendulum and 3-D",
        "",
        "| f_run (Hz) | " + " | ".join(f"{f:g}" for f in roll["frequency"].values) + " |",
        "|---|" + "---|" * roll.sizes["frequency"],
        "| f_max (N) | " + " | ".join(f"{v:.2f}" for v in roll["f_max"].values) + " |",
        "| I_min (kg m^2) | " + " | ".join(f"{v:.2e}" for v in roll["min_inertia"].values) + " |",
    ]
    for gait in roll["gait"].values:
        amp = roll["roll_amplitude"].sel(gait=gait)
        out = roll["outcome"].sel(gait=gait)
        lines += [
            "",
            f"3-D roll amplitude (deg) after the transient, {gait}; rows: running frequency, "
            "columns: "
            "assembled roll inertia (kg m^2); x capsized, s sank:",
            "",
            "| f | " + " | ".join(f"{i:.2e}" for i in roll["inertia"].values) + " |",
            "|---|" + "---|" * roll.sizes["inertia"],
        ]
        for f in roll["frequency"].values:
            cells = []
            for i in roll["inertia"].values:
                o = int(out.sel(frequency=f, inertia=i))
                cells.append(
                    {roll_exp.CAPSIZED: "x", roll_exp.SANK: "s"}.get(
                        o, f"{math.degrees(float(amp.sel(frequency=f, inertia=i))):.1f}"
                    )
                )
            lines.append(f"| {f:g} Hz | " + " | ".join(cells) + " |")


def _table_row(cells) -> str:
    """A markdown table row; a '|' inside a cell (|v_n|, |roll|) is escaped."""
    return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"


def write_markdown(rows, extra: dict, path: Path):
    command = "python -m wr_jax report" + (" --quick" if extra["quick"] else "")
    counted = [r for r in rows if r["verdict"] != "derived"]
    tally = {v: sum(r["verdict"] == v for r in counted) for v in ("agree", "partial", "differ")}
    n = len(extra["datasets"])
    reused = (
        f" ({extra['reused']} of {n} studies reused from an earlier run with --resume)"
        if extra["reused"]
        else ""
    )
    ds = extra["datasets"].values()
    reused += (
        f"; its programs compiled side by side in {extra.get('compile_ahead_s', 0):.0f} s before "
        "the "
        f"studies ran; their simulations ran {sum(float(d.attrs.get('run_s', 0)) for d in ds):.0f} "
        "s "
        f"(their datasets' run_s)"
    )
    lines = [
        "# wr_jax against the paper",
        "",
        f"Generated by `{command}` in {extra['wall_s']:.0f} s{reused}. Every 'ours' is computed "
        "from its "
        "datasets; every "
        "verdict follows from the rule beside it (`wr_jax/paper/claims.py`). Rows marked with a "
        "reading show the "
        "paper's ambiguous passages read both ways; '(default)' is the reading the code uses.",
        "",
        "| claim | reading | paper | ours | rule | verdict | cause |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            _table_row(
                r[k] for k in ("claim", "reading", "paper", "ours", "rule", "verdict", "cause")
            )
        )
    lines += [
        "",
        f"{tally['agree']} agree, {tally['partial']} partial, {tally['differ']} differ of "
        f"{len(counted)} "
        "counted rows (derived rows are not counted).",
    ]
    if extra["quick"]:
        lines += ["", *_quick_caveat(rows)]
    lines += ["", "## Readings of the folded pad"]
    _gain_table(extra["measures"]["gain"], lines)
    lines += [
        "",
        "## Readings of the roll criterion (§VI)",
        "",
        "Pendulum minimum inertia (kg m^2) at the ends of the swept range for each f_max and each "
        "unit of the "
        "roll frequency (running frequency in Hz); 'reproduces' = within 20% of 1.2e-3 at both.",
        "",
        "| f_max | roll frequency in | I_min (low f) | I_min (high f) | reproduces 1.2e-3 |",
        "|---|---|---|---|---|",
    ]
    for (reading, unit), v in extra["measures"]["roll"]["readings"].items():
        ok = bool(np.all(np.abs(v / cl.PAPER_I_MIN - 1) <= 0.2))
        lines.append(f"| {reading} | {unit} | {v[0]:.2e} | {v[-1]:.2e} | {'yes' if ok else 'no'} |")
    _study_tables(extra["datasets"], extra["readings"], lines, extra["measures"]["vertical"])
    lines += [
        "",
        "## Convergence",
        "",
        "Largest relative error over the rigid-pad points against the finest level:",
        "",
    ]
    for axis, rows_c in extra["convergence"].items():
        lines.append(
            f"- {axis}: "
            + ", ".join(f"{r['level']:g}: {r['error']:.1e}" for r in rows_c)
            + "; finest two levels differ by "
            f"{rows_c[-1].get('change_from_previous', float('nan')):.1e}"
        )
    red = extra["reduced"]
    lines += [
        "",
        "## Reduced-order model vs the 3-D engine (fixed base)",
        "",
        f"Largest relative lift difference over the lift map's points: {red['max_error']:.2%} "
        "(median "
        f"{red['median_error']:.2%}); the reduced model shares `foot_wrench` with the 3-D engines, "
        "so this "
        "checks the dynamics (controller tracking, leg inertia, loop compliance), not the water "
        "model. "
        f"{red['points']:,} reduced points in {red['time_s']:.2f} s.",
        "",
        "Vertical (1-D body ODE on the same lift vs the 3-D slide): steady heights differ by at "
        "most "
        f"{red['vertical_max_mm']:.2f} mm.",
        "",
        "## Figures",
        "",
        "![Fig. 3](fig3_foot_path.png)",
        "![Fig. 4](lift/lift_map.png)",
        "![Fig. 7](height/steady_height.png)",
        "![the running window](window/basin_map.png)",
        "![Fig. 9](roll/pendulum.png)",
        "![Fig. 10](roll/roll_vs_time.png)",
        "![convergence](convergence.png)",
    ]
    if extra.get("explorers"):
        lines += [
            "",
            "## Explorers",
            "",
            "Each study's interactive page (`wr-jax explore`, docs/explore.md): "
            + ", ".join(f"[{p.split('/')[0]}]({p})" for p in extra["explorers"])
            + ".",
        ]
    if extra["films"]:
        lines += [
            "",
            "## Films",
            "",
            "Made with `wr_jax.output.film.render` (`wr-jax render`, docs/render.md): pads grey in "
            "air, red pushing, green pulling out; arrows are the water force on each pad.",
            "",
        ]
        lines += [
            f"- [{f['path']}]({f['path']}): {f['title']} ({f['seconds']:.1f} s of film, "
            f"{f['mb']:.2f} MB)"
            for f in extra["films"]
        ]
    path.write_text("\n".join(lines) + "\n")
    # The compact table README.md shows (claim, reading, paper, ours, verdict), verbatim.
    short = [
        f"Generated by `{command}` with [report.md](report.md); {tally['agree']} agree, "
        f"{tally['partial']} "
        f"partial, {tally['differ']} differ of {len(counted)} counted rows.",
        "",
        "| claim | reading | paper | ours | verdict |",
        "|---|---|---|---|---|",
    ]
    short += [
        _table_row(r[k] for k in ("claim", "reading", "paper", "ours", "verdict")) for r in rows
    ]
    path.with_name("summary.md").write_text("\n".join(short) + "\n")


# The full report, the reference a quick one is read against (in a source checkout).
FULL_REPORT = Path(__file__).resolve().parents[2] / "docs" / "report.md"


def full_verdicts(path: Path | None = None) -> dict[tuple[str, str], str]:
    """{(claim, reading): verdict} of the full report's claims table (``FULL_REPORT``; empty where
    it is not at hand)."""
    try:
        text = (path or FULL_REPORT).read_text()
    except OSError:
        return {}
    out = {}
    for line in text.splitlines():
        cells = [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        if len(cells) == 7 and cells[5] in ("agree", "partial", "differ", "derived"):
            out[cells[0], cells[1]] = cells[5]
    return out


def _quick_caveat(rows) -> list[str]:
    """The quick report's small print: its grids are coarse, the full report is the reference, and
    which verdicts the coarse grids move."""
    full = full_verdicts()
    lines = [
        "**This is the quick report**: coarse grids and short averaging windows, a check that runs "
        "in "
        "minutes. The full report (`python -m wr_jax report`, docs/report.md) is the reference; a "
        "coarse "
        "grid can move a verdict."
    ]
    if not full:
        return lines + [
            "",
            "(The full report's verdicts are not at hand here: docs/report.md of a source "
            "checkout; no verdict is compared.)",
        ]
    moved = [
        (r, full[r["claim"], r["reading"]])
        for r in rows
        if (r["claim"], r["reading"]) in full and full[r["claim"], r["reading"]] != r["verdict"]
    ]
    missing = sum((r["claim"], r["reading"]) not in full for r in rows)
    lines += [
        "",
        f"Against the full report's verdicts (docs/report.md): {len(moved)} of "
        f"{len(rows) - missing} rows "
        "differ"
        + (f" ({missing} rows have no counterpart there)" if missing else "")
        + (":" if moved else "."),
    ]
    if moved:
        lines += ["", "| claim | reading | quick | full |", "|---|---|---|---|"]
        lines += [_table_row((r["claim"], r["reading"], r["verdict"], v)) for r, v in moved]
    return lines


def _finished(cfg: config_mod.Config, out: Path) -> xr.Dataset | None:
    """A finished dataset in ``out`` made from the same config, else None."""
    done = out / "results.nc"
    if done.exists():
        old = xr.load_dataset(done, engine="h5netcdf")
        if old.attrs.get("config") == results.config_text(cfg):
            return old
    return None


def _study(
    cfg: config_mod.Config, out: Path, resume: bool, log, old: xr.Dataset | None = None
) -> xr.Dataset:
    """The study's dataset: ``old`` (with ``resume``, a finished one made from the same config), or
    run it."""
    if old is not None:
        log(f"report: {cfg.name}: reusing {out / 'results.nc'}")
        old.attrs["reused"] = 1
        return old
    log(f"report: running {cfg.name}")
    # A finished study of another config is run again (the report owns its folders): resume applies
    # to unfinished ones only, since grid_search's resume of a finished run reads it back.
    return grid_search(cfg, out=out, resume=resume and not (out / "results.nc").exists())


def build(
    out: Path, quick: bool = False, log=print, resume: bool = False, films: bool | None = None
) -> dict:
    """Run (or, with ``resume``, reuse) every study, then write the figures, the films and
    ``report.md``.

    ``films`` defaults to on for the full report and off for ``quick`` (each film simulates and
    renders for ~20 s on the 2-core CPU).
    """
    t0 = time.perf_counter()
    cfgs = _configs(quick)
    names = ("lift", "height", "window", "roll", "conv_dt", "conv_strips", "pitch")
    # Every study's programs first, side by side (search.compile_ahead); then the studies run.
    done = {n: _finished(cfgs[n], out / n) for n in names} if resume else {}
    fresh, ahead_s = compile_ahead([cfgs[n] for n in names if done.get(n) is None])
    if fresh:
        log(f"report: compiled {fresh} programs side by side in {ahead_s:.0f} s")
    ds = {name: _study(cfgs[name], out / name, resume, log, done.get(name)) for name in names}
    rigid = {"footpad": "rigid"}
    studies = {
        "sim.timestep": convergence.study(ds["conv_dt"], "sim.timestep", where=rigid),
        "water.n_strips": convergence.study(ds["conv_strips"], "water.n_strips", where=rigid),
    }
    convergence_figure(studies, out / "convergence.png")
    fig3 = foot_path_figure(cfgs["lift"], 7.0, 0.05, out / "fig3_foot_path.png")
    rows, measures = cl.claims(cfgs, ds, fig3)
    # The reduced model on the default readings' lift map.
    w = cfgs["lift"].water
    lift = ds["lift"].sel(
        {"water.hydrostatic": w.hydrostatic, "water.compliant_shape": w.compliant_shape}
    )
    f, h, p = np.meshgrid(
        lift["frequency"].values, lift["height"].values, lift["footpad"].values, indexing="ij"
    )
    t = time.perf_counter()
    red = reduced.fixed_base(cfgs["lift"], f, h, p)
    t_red = time.perf_counter() - t
    err = np.abs(red["lift"] - lift["lift"].values) / np.abs(lift["lift"].values)
    # Vertical: the 1-D body ODE against the 3-D steady heights, from the highest initial height at
    # rest.
    sh = ds["height"]["steady_height"].sel({"water.hydrostatic": w.hydrostatic})
    sh = sh.sel(velocity=0.0) if "velocity" in sh.dims else sh
    sh = sh.isel(height=-1) if "height" in sh.dims else sh
    fv, pv = np.meshgrid(
        sh["frequency"].values,
        sh["footpad"].values if "footpad" in sh.dims else ["rigid"],
        indexing="ij",
    )
    h0 = (
        float(ds["height"]["height"].values[-1])
        if "height" in ds["height"].dims
        else cfgs["height"].run.height
    )
    red_v = reduced.vertical(cfgs["height"], fv, np.full(fv.shape, h0), pv)["steady_height"]
    dv = np.abs(red_v - sh.values.reshape(fv.shape)) * 1e3
    made = make_films(cfgs, out, log=log) if (not quick if films is None else films) else []
    extra = {
        "quick": quick,
        "convergence": studies,
        "wall_s": time.perf_counter() - t0,
        "measures": measures,
        "compile_ahead_s": ahead_s,
        "datasets": ds,
        "readings": {"hydrostatic": w.hydrostatic, "compliant_shape": w.compliant_shape},
        "reused": sum(d.attrs.get("reused", 0) for d in ds.values()),
        "reduced": {
            "max_error": float(np.nanmax(err)),
            "median_error": float(np.nanmedian(err)),
            "points": int(f.size),
            "time_s": t_red,
            "vertical_max_mm": float(np.nanmax(dv)) if np.isfinite(dv).any() else math.nan,
        },
    }
    extra["films"] = made
    extra["explorers"] = [
        f"{name}/explorer.html" for name in ds if (out / name / "explorer.html").exists()
    ]
    write_markdown(rows, extra, out / "report.md")
    return {"claims": rows, **extra}
