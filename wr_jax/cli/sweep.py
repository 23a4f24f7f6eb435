"""Command line: ``python -m wr_jax.sweep CONFIG.yaml [--out DIR] [--set key=value ...] [--resume]``.

Exit status 0 on success, 2 for input that cannot be run (nothing is written), 1 if the
distributed runtime cannot start.
"""

from __future__ import annotations

if __name__ == "__main__":  # before any other import: a Ctrl-C from the first moment is one line (wr_jax.interrupt)
    from wr_jax import interrupt as _interrupt

    _interrupt.install("wr_jax.sweep")

import argparse
import errno
import os
import sys
import time
import traceback
from pathlib import Path

import numpy as np
import yaml

from . import config as config_mod
from . import distributed, grid, interrupt

# JAX, MuJoCo and the engine are imported only once the arguments and the config are checked:
# --help and a bad config answer without waiting for them.

PROG = "wr_jax.sweep"
# Larger grids need --yes: a typo in a range can ask for days of simulation.
MAX_POINTS = 100_000


def _apply_cli(cfg, sets: list[str], sweeps: list[str]):
    """``cfg`` with --set overrides and --sweep / --set sweep.AXIS axes applied (each checked)."""
    axes = dict(cfg.sweep)
    swept = {config_mod.resolve_axis(a): a for a in axes}
    overrides = {}
    for key, value in config_mod.key_values(sets, "--set"):
        if key.startswith("sweep."):
            axes[key.removeprefix("sweep.")] = _yaml(value, f"--set {key}")
            continue
        full = config_mod.resolve_axis(key, where="--set ")
        if full in swept:
            raise config_mod.ConfigError(
                f"--set {key}: the config sweeps it (sweep.{swept[full]}); replace the axis with --sweep "
                f"{swept[full]}={value} or --set sweep.{swept[full]}=[...], or drop it from the sweep")
        overrides[key] = _yaml(value, f"--set {key}")
    for key, value in config_mod.key_values(sweeps, "--sweep"):
        full = config_mod.resolve_axis(key, where="--sweep ")
        for old in [a for a in axes if config_mod.resolve_axis(a) == full]:
            del axes[old]  # the same axis under another name (alias or dotted key) is replaced
        parsed = _yaml(value, f"--sweep {key}")
        axes[key] = (parsed if isinstance(parsed, (list, dict))
                     else [_yaml(v, f"--sweep {key}") for v in value.split(",")])
    cfg = config_mod.with_overrides(cfg, overrides)
    return config_mod.from_dict({**cfg.model_dump(mode="json"), "sweep": axes})


def _yaml(text: str, where: str):
    """A command-line value read as YAML (``[7, 9]``, ``{start: 5, ...}``, ``0.05``); malformed: a ConfigError."""
    try:
        return config_mod.read_yaml(text)
    except yaml.YAMLError as err:
        problem = getattr(err, "problem", None) or type(err).__name__
        raise config_mod.ConfigError(f"{where}: {text!r} is not a valid YAML value ({problem}); e.g. a number, "
                                     "a list [7, 9] or a range '{start: 5, stop: 13, num: 9}'") from None


def _first(da, keep: set[str]):
    """``da`` at the first value of every dim not in ``keep``."""
    return da.isel({d: 0 for d in da.dims if d not in keep})


def _label(v) -> str:
    """An axis value as the summary prints it (null: an unset option, e.g. a rigid tail's stiffness)."""
    if v is None or (isinstance(v, float) and v != v):
        return "null"
    return f"{v:g}" if isinstance(v, int | float | np.number) else str(v)


# Past this many frequencies a summary line gives ranges, not every value.
MAX_LISTED = 10


def _series(freqs, values, unit: str) -> str:
    """Per-frequency values ('7 Hz 41 mm, 9 Hz 37 mm'); past MAX_LISTED, their range over the
    frequency range and how many runs have none ('-': sank, or no valid run)."""
    if len(freqs) <= MAX_LISTED:
        return ", ".join(f"{f:g} Hz {'-' if v != v else f'{v:.0f} {unit}'}" for f, v in zip(freqs, values, strict=True))
    ok = np.isfinite(values)
    if not ok.any():
        return f"none over {freqs.min():g}-{freqs.max():g} Hz"
    lo, hi = values[ok][np.argmin(values[ok])], values[ok][np.argmax(values[ok])]
    at = f"({freqs[ok][np.argmin(values[ok])]:g} Hz) -> {hi:.0f} {unit} ({freqs[ok][np.argmax(values[ok])]:g} Hz)"
    return (f"{lo:.0f} {unit} {at} over {len(freqs)} frequencies {freqs.min():g}-{freqs.max():g} Hz"
            + (f", none at {(~ok).sum()} of them" if not ok.all() else ""))


def _weight_text(ds) -> str:
    """The weight the lift is compared with, and the masses behind it (from the run's config)."""
    from .results import weight_at_first

    w = ds["weight"] if "weight" in ds else None
    if w is not None and w.ndim:  # a swept mass or gravity: each point's own weight
        first = ", ".join(f"{d} = {_label(w[d].values[0])}" for d in w.dims if d != "sample")
        return (f"each point's own, {float(w.min()):.4g}-{float(w.max()):.4g} N over the swept "
                f"{', '.join(str(w[d].attrs.get('key', d)) for d in w.dims)}, (robot.mass + robot.tail.mass) x "
                f"water.gravity" + (f" (the lines above: at {first}, {weight_at_first(ds):.4g} N)" if first else ""))
    cfg = yaml.safe_load(ds.attrs.get("config", "")) or {}
    robot, g = cfg.get("robot", {}), cfg.get("water", {}).get("gravity")
    if "mass" not in robot or g is None:
        return f"{weight_at_first(ds):.4g} N"
    tail = robot.get("tail", {}).get("mass", 0.0)
    return (f"{weight_at_first(ds):.4g} N = (robot.mass {robot['mass'] * 1e3:.4g} g + robot.tail.mass "
            f"{tail * 1e3:.4g} g) x water.gravity {g:g} m/s^2")


def highlights(ds) -> list[str]:
    """The end-of-run summary of each experiment, for a grid over the axes it needs."""
    from . import claims
    from .results import weight_at_first

    exp, dims, lines = ds.attrs["experiment"], set(ds.dims), []
    pads = [str(p) for p in ds["footpad"].values] if "footpad" in dims else [None]
    for pad in pads:
        at = {"footpad": pad} if pad else {}
        if exp == "fixed" and {"frequency", "height"} <= dims:
            lift = _first(ds["lift"].sel(at), {"frequency", "height"})
            best = lift.idxmax("height")
            f_min = claims.best_lift_frequency(lift, weight_at_first(ds))
            carries = ("never carries the weight" if f_min != f_min else "carries the weight at every swept frequency"
                       if f_min <= float(lift["frequency"].min()) else f"carries the weight from {f_min:.2f} Hz")
            lines.append(f"{pad or 'lift'}: best height " + _series(best["frequency"].values, best.values * 1e3, "mm")
                         + f"; {carries}")
        elif exp == "fixed":  # a single point, or axes without the lift map's two
            lift = ds["lift"].sel(at).values
            span = (f"{np.nanmin(lift):.4g}-{np.nanmax(lift):.4g} N over {lift.size} runs" if lift.size > 1
                    else f"{lift.ravel()[0]:.4g} N")
            lines.append(f"{pad or 'lift'}: " + (f"lift {span}" if np.isfinite(lift).any() else "no valid run"))
        elif exp == "vertical" and "frequency" in dims:
            sh = ds["steady_height"].sel(at)
            sh = sh.sel(velocity=0.0) if "velocity" in sh.dims and 0.0 in sh["velocity"] else sh
            sh = sh.isel(height=-1) if "height" in sh.dims else sh
            sh = _first(sh, {"frequency"})
            lines.append(f"{pad or 'steady'}: steady height (from rest, highest start) "
                         + _series(sh["frequency"].values, sh.values * 1e3, "mm"))
    if exp == "fixed":
        lines.append(f"weight compared with: {_weight_text(ds)}")
    if exp in ("pitch", "free"):
        from .experiments.pitch import OUTCOMES

        codes = ds["outcome"].values.ravel()
        fail = ds["failure_time"].values.ravel()
        counts = ", ".join(f"{(codes == k).sum()} {name}" for k, name in OUTCOMES.items() if (codes == k).any())
        lines.append(f"pitch: {counts}" + (f"; time to failure {np.nanmin(fail):.3f}-{np.nanmax(fail):.3f} s"
                                            if np.isfinite(fail).any() else ""))
        for dim in [d for d in ds["outcome"].dims if d != "frequency"]:
            ranges = []
            for v in ds[dim].values:
                f = ds["failure_time"].sel({dim: v}).values
                span = f"{np.nanmin(f):.3f}-{np.nanmax(f):.3f} s" if np.isfinite(f).any() else "-"
                ranges.append(f"{_label(v)}: {span}")
            lines.append(f"  time to failure by {dim}: " + ", ".join(ranges))
        steady = ds["outcome"].values == 0
        if steady.any():
            pm, hm = np.degrees(ds["pitch_mean"].values[steady]), ds["height_mean"].values[steady] * 1e3
            amp = np.degrees(ds["pitch_amplitude"].values[steady])
            lines.append(f"  steady runs (below the limit to the end): pitch mean {np.nanmin(pm):.1f}-"
                         f"{np.nanmax(pm):.1f} deg nose up, amplitude up to {np.nanmax(amp):.1f} deg, COM height "
                         f"{np.nanmin(hm):.0f}-{np.nanmax(hm):.0f} mm")
        if exp == "free" and np.isfinite(ds["forward_speed"].values).any():
            lines.append(f"forward speed of steady runs up to {np.nanmax(ds['forward_speed'].values):.2f} m/s")
        if exp == "free" and np.isfinite(ds["forward_speed_max"].values).any():
            v = ds["forward_speed_max"].values
            lines.append(f"largest forward speed reached, every run: {np.nanmin(v):.2f}-{np.nanmax(v):.2f} m/s")
    from .plots import derivative_names, elasticity

    stat = "steady_height" if exp == "vertical" else "lift"
    for name in derivative_names(ds, stat):
        e, per_unit = elasticity(ds, name)
        what = "relative change per unit" if per_unit else "elasticity"
        lines.append(f"  {stat.replace('_', ' ')} {what} to {ds[name].attrs['parameter']}: {float(e.min()):.3g} .. "
                     f"{float(e.max()):.3g}")
    if exp == "roll" and "min_inertia" in ds:
        lines.append("pendulum minimum roll inertia: " + ", ".join(
            f"{f:g} Hz {v:.2e}" for f, v in zip(ds["frequency"].values, ds["min_inertia"].values, strict=True))
            + " kg m^2")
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
        raise config_mod.ConfigError(f"--out {str(out)!r}: {str(probe)!r} is not a writable directory")


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__)
    ap.add_argument("config", help="YAML config (see configs/)")
    ap.add_argument("--out", help="output directory (default sweeps/<config name>/)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a setting by dotted key, e.g. --set sim.timestep=2.5e-4 (or an axis: "
                         "--set sweep.frequency=[7,9])")
    ap.add_argument("--sweep", action="append", default=[], metavar="AXIS=V1,V2",
                    help="replace or add a sweep axis, e.g. --sweep frequency=7,9 or --sweep "
                         "'height={start: 0.03, stop: 0.07, num: 5}'")
    ap.add_argument("--print-config", action="store_true", help="print the resolved config (YAML) and exit")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    ap.add_argument("--no-explorer", action="store_true", help="do not write explorer.html beside results.nc")
    ap.add_argument("--dry-run", action="store_true", help="validate, print the grid size, chunking and an estimate")
    ap.add_argument("--yes", action="store_true", help=f"run sweeps larger than {MAX_POINTS:,} points")
    ap.add_argument("--force", action="store_true", help="overwrite a finished results.nc in --out")
    ap.add_argument("--resume", action="store_true",
                    help="continue an unfinished run in --out: keep its finished chunks, simulate the rest (a "
                         "finished run of the same config: print its summary)")
    distributed.add_arguments(ap)
    return ap


def _checked(args):
    """(config, design, output folder, distributed settings) of the arguments; ConfigError if they cannot run."""
    dist = distributed.settings(args)  # checked before any file is read or JAX starts
    cfg = config_mod.load(args.config)
    cfg = _apply_cli(cfg, args.set, args.sweep)
    n = grid.planned_points(cfg)
    if n > MAX_POINTS and not (args.yes or args.print_config):  # before a design is drawn
        raise config_mod.ConfigError(
            f"sweep: the sweep has {n:,} points, more than the limit of {MAX_POINTS:,}; pass --yes to run it")
    design = grid.design(cfg)  # refused if its points would not fit the host's memory
    if args.print_config:
        return cfg, design, None, dist
    out = Path(args.out) if args.out else Path("sweeps") / cfg.name
    _check_writable(out)
    if (out / "results.nc").exists() and not (args.force or args.dry_run or args.resume):
        raise config_mod.ConfigError(
            f"--out {str(out)!r} holds a finished run (results.nc); pass --force to overwrite it, --resume to "
            "read it back, or choose another --out")
    if cfg.model == "reduced" and (args.resume or dist):
        raise config_mod.ConfigError("model: reduced runs in one step; --resume and several processes "
                                     "apply to model: full")
    return cfg, design, out, dist


def _dry_run(cfg, design, out: Path) -> None:
    from . import engine

    p = engine.plan(cfg, design)
    over = ", ".join(f"{a.name} ({len(set(a.values))})" for a in design.axes) or "no axis (a single point)"
    how = f"{cfg.sampling.method} samples" if design.sampled else "grid points"
    print(f"{cfg.name}: {p['points']:,} {how} over {over}; "
          f"{p['compiled_groups']} compiled program(s), {p['models']} model(s); "
          f"{p['chunks']} chunk(s) of up to {p['chunk_size']} (~{p['chunk_memory_mb']:.0f} MB each); "
          f"host memory of the points ~{p['result_memory_mb']:.1f} MB; {'about' if p['sampled'] else 'at most'} "
          f"{p['env_steps_max']:,} env-steps; "
          f"estimate {p['estimate_s']:.0f} s ({p['estimate_source']}); output {out}/")


def main(argv: list[str] | None = None) -> int:
    with interrupt.handled(PROG):  # first: a Ctrl-C while JAX imports or XLA compiles is one line and exit 130
        return _main(argv)


def _main(argv: list[str] | None) -> int:
    args = _parser().parse_args(argv)
    try:
        cfg, design, out, dist = _checked(args)
        if args.print_config:
            print(yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False), end="")
            return 0
        if args.dry_run:
            _dry_run(cfg, design, out)
            return 0
    except config_mod.ConfigError as err:
        return _error(err)
    if dist is not None:
        try:
            distributed.initialize(dist)
        except Exception as err:  # the runtime's own errors: unreachable coordinator, port in use ...
            print(f"{PROG}: error: jax.distributed.initialize({dist}) failed: {err}", file=sys.stderr)
            return 1
    import jax

    from .results import summary
    from .search import grid_search, written_figures

    interrupt.report_saved(lambda: _saved(out))
    done_before = args.resume and (out / "results.nc").exists()
    try:
        t = time.perf_counter()
        ds = interrupt.call(grid_search, cfg, out=out, quiet=args.quiet, resume=args.resume,
                            progress=not args.quiet, explorer=not args.no_explorer)
    except config_mod.ConfigError as err:
        return _error(err)
    except OSError as err:
        if err.errno not in (errno.ENOSPC, errno.EDQUOT):
            raise
        print(f"{PROG}: error: {err.strerror} writing {err.filename or out}; {_saved(out)} once space is free",
              file=sys.stderr)  # the disk filled: nothing half-written is kept, so say it in one line
        return 1
    except Exception as err:  # a fault after (or while) simulating: say what is kept and how to go on
        traceback.print_exc()
        print(f"{PROG}: error: {type(err).__name__}: {err}; {_saved(out)}", file=sys.stderr)
        return 1
    if done_before:
        print(f"{out}/results.nc: the run finished earlier (nothing to resume); {summary(ds)}")
    else:
        speed = (f" (compile {ds.attrs['compile_s']:.1f} s, {ds.attrs['env_steps_per_s']:,.0f} env-steps/s)"
                 if ds.attrs["model"] == "full" else " (reduced model)")
        print(f"{summary(ds)}; wall {time.perf_counter() - t:.1f} s{speed}")
    for line in highlights(ds):
        print(line)
    if ds.attrs.get("processes", 1) > 1 and jax.process_index() != 0:
        print(f"process {jax.process_index()}: done; process 0 writes {out}/")
        return 0
    if not done_before:
        from .explore import MAX_POINTS as PAGE_POINTS
        from .explore import fits

        page = ([] if args.no_explorer else ["explorer.html (open it in a browser)"] if fits(ds)
                else [f"no explorer.html (more than {PAGE_POINTS:,} points)"])
        print(f"wrote {out}/: " + ", ".join(["results.nc", *written_figures(ds)] + page))
    return 0


def _error(err) -> int:
    print(f"{PROG}: error: {err}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
