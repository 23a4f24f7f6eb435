"""Run a sweep.

    wr-jax sweep CONFIG [--out DIR] [--set KEY=VALUE ...] [--sweep AXIS=V1,V2 ...] [--resume]
                        [--scheduler tcp://HOST:8786 | --cluster local:N]

CONFIG is a YAML file or a shipped config's name (``lift``).  Writes results.nc, its figures
and explorer.html to --out (default sweeps/<config name>/).  Exit status 0 on success, 2 for
input that cannot be run (nothing is written: an unreachable scheduler too), 1 if the run fails
after it started (what it kept is said).  ``--scheduler`` and ``--cluster`` run the chunks on a
Dask cluster (docs/scale.md, "On a cluster").
"""

from __future__ import annotations

import argparse
import errno
import json
import os
import sys
import time
import traceback
from pathlib import Path

import yaml

from wr_jax import config as config_mod
from wr_jax.cli import interrupt
from wr_jax.config import grid

# JAX, MuJoCo and the engine are imported only once the arguments and the config are checked:
# --help and a bad config answer without waiting for them.

# Larger grids need --yes: a typo in a range can ask for days of simulation.
MAX_POINTS = 100_000
# A sampled design's --dry-run draws at most this many of its samples (runner.PLAN_SAMPLE).
DRY_RUN_SAMPLES = 65_536


def highlights(ds) -> list[str]:
    """The end-of-run summary: the experiment's own lines, then the range of each derivative's
    elasticity."""
    from wr_jax import experiments
    from wr_jax.output.derivatives import derivative_names, elasticity

    exp = experiments.get(ds.attrs["experiment"])
    lines = exp.summary(ds) if exp.summary else []
    stat = next(iter(exp.derivatives), "lift")
    for name in derivative_names(ds, stat):
        e, per_unit = elasticity(ds, name)
        what = "relative change per unit" if per_unit else "elasticity"
        lines.append(
            f"  {stat.replace('_', ' ')} {what} to {ds[name].attrs['parameter']}: "
            f"{float(e.min()):.3g} .. {float(e.max()):.3g}"
        )
    return lines


def _saved(out: Path) -> str:
    """What an interrupted run left: its finished chunks, and how to continue."""
    import json

    manifest = out / "chunks" / "manifest.json"
    if (out / "results.nc").exists() and not manifest.exists():
        return f"the run had finished: {out / 'results.nc'}"
    if not manifest.exists():
        return "nothing was saved (no chunk had finished)"
    total = json.loads(manifest.read_text())["chunks"]
    done = len(list((out / "chunks").glob("[0-9]*-[0-9]*.npz")))
    return f"{done} of {total} chunks saved in {out / 'chunks'}; rerun with --resume to continue"


def _check_writable(out: Path) -> None:
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK):
        raise config_mod.ConfigError(
            f"--out {str(out)!r}: {str(probe)!r} is not a writable directory"
        )


HELP = "run a sweep of a config: results.nc, figures, explorer.html"


def _cluster_arguments(ap: argparse.ArgumentParser) -> None:
    g = ap.add_argument_group("a Dask cluster (docs/scale.md, 'On a cluster')")
    g.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the chunks on the Dask scheduler at ADDRESS, e.g. tcp://node0:8786 "
        "(= --set cluster.scheduler=ADDRESS)",
    )
    g.add_argument(
        "--cluster",
        metavar="local:N",
        help="run the chunks on N local Dask worker processes (= --set cluster.kind=local "
        "--set cluster.workers=N); a batch system's cluster: the config's cluster: section",
    )


def _cluster_overrides(args) -> dict:
    """The ``cluster`` settings of --scheduler / --cluster."""
    if args.scheduler and args.cluster:
        raise config_mod.ConfigError(
            "--scheduler and --cluster: give a running scheduler or a cluster to start, not both"
        )
    if args.scheduler:
        return {"cluster.kind": "none", "cluster.scheduler": args.scheduler}
    if args.cluster:
        kind, _, n = args.cluster.partition(":")
        if kind != "local" or not n.isdigit() or int(n) < 1:
            raise config_mod.ConfigError(
                f"--cluster {args.cluster!r}: expected local:N (N worker processes, e.g. "
                "local:4); a batch system's cluster is the config's cluster: section"
            )
        return {"cluster.kind": "local", "cluster.workers": int(n), "cluster.scheduler": None}
    return {}


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("config", help="YAML config (see configs/)")
    ap.add_argument("--out", help="output directory (default sweeps/<config name>/)")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a setting by dotted key, e.g. --set sim.timestep=2.5e-4 (or an axis: "
        "--set sweep.frequency=[7,9])",
    )
    ap.add_argument(
        "--sweep",
        action="append",
        default=[],
        metavar="AXIS=V1,V2",
        help="replace or add a sweep axis, e.g. --sweep frequency=7,9 or --sweep "
        "'height={start: 0.03, stop: 0.07, num: 5}'",
    )
    ap.add_argument(
        "--print-config", action="store_true", help="print the resolved config (YAML) and exit"
    )
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    ap.add_argument(
        "--no-explorer", action="store_true", help="do not write explorer.html beside results.nc"
    )
    ap.add_argument(
        "--dry-run",
        action="store_true",
        help="validate, print the grid size, chunking and an estimate",
    )
    ap.add_argument(
        "--yes", action="store_true", help=f"run sweeps larger than {MAX_POINTS:,} points"
    )
    ap.add_argument("--force", action="store_true", help="overwrite a finished results.nc in --out")
    ap.add_argument(
        "--resume",
        action="store_true",
        help="continue an unfinished run in --out: keep its finished chunks, simulate the rest (a "
        "finished run of the same config: print its summary)",
    )
    _cluster_arguments(ap)


def _checked(args):
    """(config, design, output folder, whether a cluster runs it) of the arguments; ConfigError if
    they cannot run."""
    cfg = config_mod.load_with(args.config, args.set, args.sweep)
    from wr_jax.engine.cluster import requested  # the config layer only: no JAX yet

    cfg = config_mod.with_overrides(cfg, _cluster_overrides(args))
    dist = requested(cfg)
    n = grid.planned_points(cfg)
    if n > MAX_POINTS and not (args.yes or args.print_config):  # before a design is drawn
        raise config_mod.ConfigError(
            f"sweep: the sweep has {n:,} points, more than the limit of {MAX_POINTS:,}; pass --yes "
            "to run it"
        )
    if args.dry_run and cfg.sampling.method != "grid" and n > DRY_RUN_SAMPLES:
        # planned from a sample of the count (as a large grid's plan is): drawing every sample
        # took 30.8 s and 2.87 GB for 2^24 Sobol points
        grid.check_memory(cfg, n, len(grid.axes(cfg)), sampled=True)
        small = config_mod.with_overrides(cfg, {"sampling.samples": DRY_RUN_SAMPLES})
        design = grid.design(small)
    else:
        design = grid.design(cfg)  # refused if its points would not fit the host's memory
    if args.print_config:
        return cfg, design, None, dist
    out = Path(args.out) if args.out else Path("sweeps") / cfg.name
    _check_writable(out)
    if (out / "results.nc").exists() and not (args.force or args.dry_run or args.resume):
        raise config_mod.ConfigError(
            f"--out {str(out)!r} holds a finished run (results.nc); pass --force to overwrite it, "
            "--resume to "
            "read it back, or choose another --out"
        )
    if cfg.model == "reduced" and (args.resume or dist):
        raise config_mod.ConfigError(
            "model: reduced runs in one step; --resume and a cluster apply to model: full"
        )
    return cfg, design, out, dist


def _dry_run(cfg, design, out: Path) -> None:
    from wr_jax.engine import runner

    p = runner.plan(cfg, design, total=grid.planned_points(cfg))
    over = (
        ", ".join(f"{a.name} ({len(set(a.values))})" for a in design.axes)
        or "no axis (a single point)"
    )
    how = f"{cfg.sampling.method} samples" if design.sampled else "grid points"
    print(
        f"{cfg.name}: {p['points']:,} {how} over {over}; "
        f"{p['compiled_groups']} compiled program(s), {p['models']} model(s); "
        f"{p['chunks']} chunk(s) of up to {p['chunk_size']} in calls of {p['call_width']} "
        f"(~{p['call_memory_mb']:.0f} MB a call); "
        f"host memory of the points ~{p['result_memory_mb']:.1f} MB; "
        f"{'about' if p['sampled'] else 'at most'} "
        f"{p['env_steps_max']:,} env-steps; "
        f"estimate {p['estimate_s']:.0f} s ({p['estimate_source']}); output {out}/"
    )


def run(args: argparse.Namespace) -> int:
    cfg, design, out, dist = _checked(args)
    if args.print_config:
        print(yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False), end="")
        return 0
    if args.dry_run:
        _dry_run(cfg, design, out)
        return 0
    from wr_jax.engine.cluster import ChunkFailed, served
    from wr_jax.output.results import summary
    from wr_jax.studies.search import grid_search, written_figures, written_trajectories

    interrupt.report_saved(lambda: _saved(out))
    done_before = args.resume and (out / "results.nc").exists()
    try:
        t = time.perf_counter()
        ds = interrupt.call(
            grid_search,
            cfg,
            out=out,
            quiet=args.quiet,
            resume=args.resume,
            progress=not args.quiet,
            explorer=not args.no_explorer,
        )
    except config_mod.ConfigError:
        raise  # input the run refused: one line and exit 2 (wr_jax.cli)
    except ChunkFailed as err:  # a chunk failed on every try: the others are kept
        print(f"{args.prog}: error: {err}; {_saved(out)}", file=sys.stderr)
        return 1
    except OSError as err:
        if err.errno not in (errno.ENOSPC, errno.EDQUOT):
            raise
        print(
            f"{args.prog}: error: {err.strerror} writing {err.filename or out}; {_saved(out)} once "
            "space is free",
            file=sys.stderr,
        )  # the disk filled: nothing half-written is kept, so say it in one line
        return 1
    except (
        Exception
    ) as err:  # a fault after (or while) simulating: say what is kept and how to go on
        traceback.print_exc()
        print(f"{args.prog}: error: {type(err).__name__}: {err}; {_saved(out)}", file=sys.stderr)
        return 1
    if done_before:
        print(f"{out}/results.nc: the run finished earlier (nothing to resume); {summary(ds)}")
    else:
        speed = (
            f" (compile {ds.attrs['compile_s']:.1f} s, {ds.attrs['env_steps_per_s']:,.0f} "
            "env-steps/s)"
            if ds.attrs["model"] == "full"
            else " (reduced model)"
        )
        print(f"{summary(ds)}; wall {time.perf_counter() - t:.1f} s{speed}")
    for line in highlights(ds):
        print(line)
    if not done_before and "workers" in ds.attrs:
        print(served(json.loads(ds.attrs["workers"])))
    if not done_before:
        from wr_jax.output.explore import MAX_POINTS as PAGE_POINTS
        from wr_jax.output.explore import fits

        page = (
            []
            if args.no_explorer
            else ["explorer.html (open it in a browser)"]
            if fits(ds)
            else [f"no explorer.html (more than {PAGE_POINTS:,} points)"]
        )
        print(
            f"wrote {out}/: "
            + ", ".join(["results.nc", *written_figures(ds), *written_trajectories(cfg)] + page)
        )
    return 0
