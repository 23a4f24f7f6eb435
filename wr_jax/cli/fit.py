"""Calibrate the model to measurements: ``wr-jax fit [CONFIG] [--data CSV] [--out DIR]``.

Weighted nonlinear least squares (scipy's trust region, bounds) of the config's ``fit``
parameters to the measured statistics of ``fit.data``, with the exact Jacobian of every row by
forward-mode AD through the rollout; the estimates' standard errors, correlation, chi^2 and
the parameters the data cannot determine (docs/fit.md).  Writes fit.json, config.yaml (the
model at the estimates, their uncertainty as an ``uncertainty:`` section), residuals.png and
fitted.png to --out (default sweeps/<name>/fit/).

    wr-jax fit CONFIG --synthesize FILE --truth KEY=VALUE ... --sd SD [--seed N]

writes synthetic data instead: the model over the config's sweep at a known truth plus noise,
labelled as such in its header (to try a fit whose answer is known).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from wr_jax import config as config_mod
from wr_jax.cli import CommandError, study_arguments
from wr_jax.config.schema import shipped

HELP = "calibrate constants to measured lift or heights (least squares, AD Jacobian)"


def add_arguments(ap: argparse.ArgumentParser) -> None:
    study_arguments(ap, "fit_lift", "fit")
    ap.add_argument("--data", help="the measurements (CSV; default: the config's fit.data)")
    ap.add_argument("--synthesize", metavar="FILE", help="write synthetic data to FILE instead")
    ap.add_argument(
        "--truth", action="append", default=[], metavar="KEY=VALUE", help="--synthesize's truth"
    )
    ap.add_argument("--sd", default="2%", help="--synthesize's noise: a number or a percentage")
    ap.add_argument("--seed", type=int, default=0, help="--synthesize's noise seed")
    ap.add_argument(
        "--statistics",
        default="",
        help="--synthesize's statistics, comma-separated (default: the experiment's first)",
    )


def run(args: argparse.Namespace) -> int:
    from wr_jax.studies import fit

    cfg = config_mod.load_with(args.config, args.set)
    if args.synthesize:
        return _synthesize(args, cfg)
    if args.truth:
        raise CommandError("--truth is --synthesize's; a fit finds the values")
    data_path = _data_path(args, cfg)
    data = fit.read_data(cfg, data_path)
    fit.check(cfg, data)

    def progress(start: int, evaluations: int, chi2: float):
        print(f"start {start}: {evaluations} evaluations, chi^2 {chi2:.5g}", file=sys.stderr)

    res = fit.run(cfg, data, None if args.quiet else progress)
    folder = Path(args.out) if args.out else Path("sweeps") / cfg.name / "fit"
    written = fit.write(res, folder)
    print(fit.summary(res))
    print(f"wrote {folder}/: " + ", ".join(p.name for p in written))
    return 0


def _data_path(args, cfg) -> Path:
    if args.data:
        return Path(args.data)
    if cfg.fit.data is None:
        raise CommandError("fit.data: no measurements named (set fit.data or give --data CSV)")
    path = Path(cfg.fit.data)
    # A config's own data file sits beside it: relative to the config's folder, as written.
    return path if path.is_absolute() else shipped(args.config).parent / path


def _synthesize(args, cfg) -> int:
    from wr_jax.studies import fit

    truth = {}
    for key, raw in config_mod.key_values(args.truth, "--truth"):
        try:
            truth[key] = float(raw)
        except ValueError:
            raise CommandError(f"--truth {key}={raw}: a number") from None
    if not truth:
        raise CommandError("--synthesize needs the truth: --truth KEY=VALUE for each parameter")
    stats = [s.strip() for s in args.statistics.split(",") if s.strip()]
    table, header = fit.synthesize(cfg, truth, args.sd, args.seed, stats)
    words = [args.config, "--synthesize", args.synthesize]
    words += [w for t in args.truth for w in ("--truth", t)]
    words += [w for t in args.set for w in ("--set", t)]
    words += ["--sd", args.sd, "--seed", str(args.seed)]
    words += ["--statistics", args.statistics] if args.statistics else []
    command = "wr-jax fit " + " ".join(shlex.quote(w) for w in words)
    out = Path(args.synthesize)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    with open(tmp, "w", newline="") as fh:
        for line in [*header, f"made by: {command}"]:
            fh.write(f"# {line}\n")
        table.to_csv(fh, index=False, float_format="%.9g")
    tmp.replace(out)
    print(f"wrote {out}: {len(table)} rows of synthetic data ({', '.join(table.columns)})")
    return 0
