"""Gradient-based design: ``wr-jax optimize [CONFIG] [--set KEY=VALUE ...] [--out DIR]``.

SLSQP on the config's ``optimize`` section (objective, bounds, constraints) with exact
gradients by forward-mode AD through the rollout (docs/design.md).  Writes the optimised
design as a config, the history (CSV and a figure) and a before/after figure to --out
(default sweeps/<name>/optimize/).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from wr_jax import config as config_mod
from wr_jax.cli import study_arguments

HELP = "gradient-based design (SLSQP with AD gradients)"


def add_arguments(ap: argparse.ArgumentParser) -> None:
    study_arguments(ap, "design", "optimize")


def run(args: argparse.Namespace) -> int:
    from wr_jax.studies import optimize

    cfg = config_mod.load_with(args.config, args.set)
    optimize.check(cfg)

    def progress(e: optimize.Evaluation, out: optimize.Outcome):
        print(
            f"start {e.start} evaluation {out.evaluations}: {cfg.optimize.objective} "
            f"{e.values[cfg.optimize.objective]:.5g}, lift {e.values['lift']:.4f} N",
            file=sys.stderr,
            flush=True,
        )

    out = optimize.run(cfg, None if args.quiet else progress)
    folder = Path(args.out) if args.out else Path("sweeps") / cfg.name / "optimize"
    written = optimize.write(out, folder)
    print(optimize.summary(out))
    print(
        "  the sweep engine's own run of the optimised design at "
        f"{out.optimum.values['frequency']:.5g} Hz "
        f"(float32): lift {out.engine_lift:.4f} N"
    )
    print(f"wrote {folder}/: " + ", ".join(p.name for p in written))
    return 0
