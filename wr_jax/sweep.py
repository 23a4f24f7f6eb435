"""Command line: ``python -m wr_jax.sweep CONFIG.yaml [--out DIR] [--set key=value ...] [--resume]``.

Exit status 0 on success, 2 for input that cannot be run (nothing is written), 1 if the
distributed runtime cannot start.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import yaml

from . import config as config_mod
from . import distributed, grid

# JAX, MuJoCo and the engine are imported only once the arguments and the config are checked:
# --help and a bad config answer without waiting for them.

# Larger grids need --yes: a typo in a range can ask for days of simulation.
MAX_POINTS = 100_000


def _parse_set(items: list[str]) -> dict:
    overrides = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise config_mod.ConfigError(f"--set {item!r}: expected key=value")
        config_mod.resolve_axis(key.strip(), where="--set ")
        overrides[key.strip()] = yaml.safe_load(value)
    return overrides


def _check_writable(out: Path) -> None:
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK):
        raise config_mod.ConfigError(f"--out {str(out)!r}: {str(probe)!r} is not a writable directory")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="wr_jax.sweep", description=__doc__)
    ap.add_argument("config", help="YAML config (see configs/)")
    ap.add_argument("--out", help="output directory (default sweeps/<config name>/)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a setting by dotted key, e.g. --set sim.timestep=2.5e-4")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    ap.add_argument("--dry-run", action="store_true", help="validate, print the grid size, chunking and an estimate")
    ap.add_argument("--yes", action="store_true", help=f"run sweeps larger than {MAX_POINTS:,} points")
    ap.add_argument("--resume", action="store_true",
                    help="continue an unfinished run in --out: keep its finished chunks, simulate the rest")
    distributed.add_arguments(ap)
    args = ap.parse_args(argv)
    try:
        dist = distributed.settings(args)  # checked before any file is read or JAX starts
        cfg = config_mod.load(args.config)
        cfg = config_mod.with_overrides(cfg, _parse_set(args.set))
        design = grid.design(cfg)
        n = design.n_points
        if n > MAX_POINTS and not args.yes:
            raise config_mod.ConfigError(
                f"sweep: the sweep has {n:,} points, more than the limit of {MAX_POINTS:,}; pass --yes to run it"
            )
        out = Path(args.out) if args.out else Path("sweeps") / cfg.name
        _check_writable(out)
        if cfg.model == "reduced" and (args.resume or dist):
            raise config_mod.ConfigError("model: reduced runs in one step; --resume and several processes "
                                         "apply to model: full")
        if args.dry_run:
            from . import engine

            p = engine.plan(cfg, design)
            over = ", ".join(f"{a.name} ({len(set(a.values))})" for a in design.axes)
            how = f"{cfg.sampling.method} samples" if design.sampled else "grid points"
            print(f"{cfg.name}: {p['points']:,} {how} over {over}; "
                  f"{p['compiled_groups']} compiled program(s), {p['models']} model(s); "
                  f"{p['chunks']} chunk(s) of up to {p['chunk_size']} (~{p['chunk_memory_mb']:.0f} MB each); "
                  f"results ~{p['result_memory_mb']:.1f} MB; at most {p['env_steps_max']:,} env-steps; "
                  f"estimate {p['estimate_s']:.0f} s on the 2-core CPU; output {out}/")
            return 0
    except config_mod.ConfigError as err:
        print(f"wr_jax.sweep: error: {err}", file=sys.stderr)
        return 2
    if dist is not None:
        try:
            distributed.initialize(dist)
        except Exception as err:  # the runtime's own errors: unreachable coordinator, port in use ...
            print(f"wr_jax.sweep: error: jax.distributed.initialize({dist}) failed: {err}", file=sys.stderr)
            return 1
    import jax

    from .results import summary
    from .search import grid_search, written_figures

    try:
        t = time.perf_counter()
        ds = grid_search(cfg, out=out, quiet=args.quiet, resume=args.resume)
    except config_mod.ConfigError as err:
        print(f"wr_jax.sweep: error: {err}", file=sys.stderr)
        return 2
    speed = (f" (compile {ds.attrs['compile_s']:.1f} s, {ds.attrs['env_steps_per_s']:,.0f} env-steps/s)"
             if ds.attrs["model"] == "full" else " (reduced model)")
    print(f"{summary(ds)}; wall {time.perf_counter() - t:.1f} s{speed}")
    if ds.attrs.get("processes", 1) > 1 and jax.process_index() != 0:
        print(f"process {jax.process_index()}: done; process 0 writes {out}/")
        return 0
    print(f"wrote {out}/: " + ", ".join(["results.nc", *written_figures(ds)]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
