"""Uncertainty of a map: ``wr-jax uncertainty [CONFIG] [--set KEY=VALUE ...] [--out DIR]``.

Every point of the config's map runs the same Saltelli sample of the uncertain physics of its
``uncertainty`` section, in one engine call; writes each point's Sobol indices (SALib) and the
band of the statistic to --out (default sweeps/<name>/uncertainty/; docs/design.md).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from wr_jax import config as config_mod
from wr_jax.cli import study_arguments

HELP = "Sobol indices and bands of the uncertain physics"


def add_arguments(ap: argparse.ArgumentParser) -> None:
    study_arguments(ap, "uncertainty", "uncertainty")


def run(args: argparse.Namespace) -> int:
    from wr_jax.config.grid import design
    from wr_jax.studies import uncertainty

    cfg = config_mod.load_with(args.config, args.set)
    params = uncertainty.check(cfg)
    n_map = design(cfg).n_points
    rows = cfg.uncertainty.samples * (len(params) + 2)
    print(
        f"{cfg.name}: {n_map} map points x {rows} drawn runs + {n_map} nominal = "
        f"{n_map * (rows + 1):,} runs",
        file=sys.stderr,
        flush=True,
    )
    ds = uncertainty.run(cfg, quiet=args.quiet)
    folder = Path(args.out) if args.out else Path("sweeps") / cfg.name / "uncertainty"
    written = uncertainty.write(ds, folder)
    print(uncertainty.summary(ds))
    print(f"wrote {folder}/: " + ", ".join(p.name for p in written))
    return 0
