"""The reduced pitch model against the 3-D simulation.

    wr-jax pitch-model [CONFIG] [--frequency 7,9,12] [--com 0.09,0.129,0.21] [--set KEY=VALUE ...]

At each (frequency, COM position) point: the fixed base's pitch moments (water, motors), the
linear model M0 + k theta, its verdict, and the 3-D run's outcome (docs/pitch.md).
"""

from __future__ import annotations

import argparse
import math

from wr_jax import config as config_mod
from wr_jax.cli import CommandError

HELP = "the reduced pitch model's verdicts beside the 3-D pitch simulation"


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument(
        "config",
        nargs="?",
        default="configs/pitch.yaml",
        help="a pitch config (default: pitch.yaml)",
    )
    ap.add_argument("--frequency", default="7,9,12", help="frequencies to compare (Hz)")
    ap.add_argument("--com", default="0.09,0.129,0.21", help="COM positions to compare (m)")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a setting, e.g. --set robot.tail.length=0 (the Table I robot); a swept one "
        "through its axis: --set 'sweep.robot.tail.plate_radius=[0.03]' (a one-valued axis is a "
        "setting here; the others are held at the config's own value)",
    )


def _numbers(flag: str, text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise CommandError(
            f"{flag} {text!r}: expected comma-separated numbers, e.g. 7,9,12"
        ) from None


def run(args: argparse.Namespace) -> int:
    from wr_jax.paper.pitch_model import compare, settings_of

    cfg = config_mod.load_with(args.config, args.set)
    _, held = settings_of(cfg)
    rows = compare(cfg, _numbers("--frequency", args.frequency), _numbers("--com", args.com))
    print(
        "| f (Hz) | COM (mm) | water (N m) | motors (N m) | M0 (N m) | k (N m/rad) | reduced | 3-D "
        "|"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        simulated = r["simulated"] + (
            f" at {r['simulated_time']:.3f} s"
            if r["simulated"] in ("nose down", "nose up")
            else f", mean {math.degrees(r['pitch_mean']):.1f} deg"
            if r["simulated"] in ("steady", "on its hull")
            else ""
        )
        t = r["reduced_time"]
        reduced = (
            f" at {t:.3f} s"
            if t == t
            else f", theta* {math.degrees(-r['M0'] / r['k']):.1f} deg"
            if r["k"] < 0
            else ""
        )
        print(
            f"| {r['frequency']:g} | {r['com'] * 1e3:.0f} | {r['water']:+.4f} | {r['motor']:+.4f} "
            f"| {r['M0']:+.4f} "
            f"| {r['k']:+.3f} | {r['reduced']}{reduced} | {simulated} |"
        )
    agree = sum(r["reduced"] == r["simulated"] for r in rows)
    print(
        f"outcome agrees at {agree} of {len(rows)} points (limit {cfg.pitch.limit_angle:g} deg, "
        "from rest and "
        f"level at {cfg.run.height * 1e3:.0f} mm)"
        + (f"; at the config's own {', '.join(held)}: not swept here" if held else "")
    )
    return 0
