"""Derivatives checked.

    wr-jax sensitivity [CONFIG] [--params radius,l2,...] [--steps 1e-3,1e-4,1e-5]

Forward-mode derivatives of the fixed-base statistics at the config's run point, against
central differences of the whole pipeline at several relative steps (float64; docs/design.md).
"""

from __future__ import annotations

import argparse

from wr_jax import config as config_mod
from wr_jax.cli import CommandError
from wr_jax.config import DESIGN_PARAMETERS

HELP = "AD derivatives against central differences at one point"


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument(
        "config", nargs="?", default="lift", help="a fixed-experiment config (default: lift)"
    )
    ap.add_argument(
        "--params",
        default=",".join(s for s, _ in DESIGN_PARAMETERS.values()),
        help="design parameters, comma-separated (default: all)",
    )
    ap.add_argument(
        "--steps", default="1e-3,1e-4,1e-5", help="relative steps of the central differences"
    )
    ap.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a setting"
    )


def run(args: argparse.Namespace) -> int:
    from wr_jax.output.derivatives import value_of
    from wr_jax.studies.sensitivity import check

    # the run point of the config (its sweep is dropped), with --set applied to it
    cfg = config_mod.with_overrides(
        config_mod.load(args.config), config_mod.set_values(args.set), keep_sweep=False
    )
    keys = [config_mod.design_key(k.strip(), "--params") for k in args.params.split(",")]
    try:
        steps = [float(s) for s in args.steps.split(",")]
    except ValueError:
        raise CommandError(
            f"--steps {args.steps!r}: expected comma-separated numbers, e.g. 1e-3,1e-4"
        ) from None
    res = check(cfg, keys, steps)
    cfg, values, ad, fds = res["config"], res["values"], res["ad"], res["fd"]
    r = cfg.run
    print(
        f"{cfg.experiment} at {r.frequency:g} Hz, {r.height * 1e3:g} mm, {r.footpad} pad, dt "
        f"{cfg.sim.timestep:g} s, "
        f"{cfg.water.n_strips} strips, float64: "
        + ", ".join(f"{k} {v[0]:.6g}" for k, v in values.items())
    )
    print(
        f"AD (values + {len(keys)} tangents): {res['first_s']:.1f} s with the compile, "
        f"{res['again_s']:.2f} s again; "
        f"one set of central differences ({2 * len(keys)} runs, compiled) {res['fd_s']:.2f} s"
    )
    head = " | ".join(f"FD {h:g} | rel. diff" for h in steps)
    print(f"| statistic | parameter | AD | {head} |")
    print("|---|---|---|" + "---|---|" * len(steps))
    for stat in values:
        for j, key in enumerate(keys):
            a = ad[stat][0, j]
            # A derivative that is 0 (the welded torso's mass): both below 1e-8 statistic /
            # parameter.
            theta = abs(value_of(cfg, key)) or 1.0
            zero = 1e-8 * abs(values[stat][0]) / theta
            cells = " | ".join(
                f"{fds[h][stat][0, j]:.6g} | "
                + (
                    "both 0"
                    if max(abs(a), abs(fds[h][stat][0, j])) < zero
                    else f"{abs(a - fds[h][stat][0, j]) / abs(a):.1e}"
                )
                for h in steps
            )
            print(f"| {stat} | {key} | {a:.6g} | {cells} |")
    return 0
