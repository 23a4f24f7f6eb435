"""The grid-search API: a config in, a labelled Dataset out (and, on request, files)."""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import xarray as xr
import yaml

from wr_jax import config as config_mod
from wr_jax import experiments
from wr_jax.backends import mjwarp, reduced
from wr_jax.config import grid
from wr_jax.engine import cluster, compile_cache, runner, store, traces
from wr_jax.output import derivatives, explore, plots, results
from wr_jax.studies import roll_boundary, sensitivity


def figures(experiment: str) -> list[tuple[str, Callable, frozenset]]:
    """(file, drawing function, what the dataset needs) of each figure the experiment declares."""
    return [(f.file, getattr(plots, f.plot), f.needs) for f in experiments.get(experiment).figures]


def grid_search(
    config_or_path,
    *,
    out: str | Path | None = None,
    quiet: bool | None = None,
    resume: bool = False,
    progress: bool | None = None,
    explorer: bool = True,
    client=None,
) -> xr.Dataset:
    """Run the sweep of a config (YAML path, mapping or Config) and return its Dataset.

    The points are the full grid of the ``sweep`` axes (a dim per axis), or, with
    ``sampling.method`` random / sobol / lhs, ``sampling.samples`` drawn points (a ``sample``
    dim, the axes as coordinates along it).  ``roll`` experiments also carry the pendulum
    analysis (f_max, min_inertia, the Fig. 9 curves).

    With ``out``, every finished chunk is kept under ``out/chunks/`` until the sweep is done
    (``resume=True`` continues a killed run there); then the experiment's figures are written,
    configured trajectories to ``out/trajectories.nc`` and a figure, (``explorer=True``) the
    interactive page ``out/explorer.html`` (``wr_jax.output.explore``) and, last,
    ``out/results.nc``. Nothing but chunks is written unless the whole sweep finished, and a failure
    while writing leaves the chunks and no ``results.nc``: the run resumes.

    ``client``: a ``distributed.Client``; the chunks then run as tasks on its Dask cluster, each
    worker saving its chunks into ``out`` (which every worker must reach; ``wr_jax.engine.
    cluster``).  Without one, a config's ``cluster:`` section (a scheduler's address, a local
    or a batch cluster) is connected to, or started, for the run.

    One run at a time writes an ``out`` (``store.folder_lock``).  ``resume=True`` on a folder
    whose run finished returns that run's Dataset (it must be a run of the same config), so a
    script that always resumes can run again.

    ``progress``: progress lines on stderr (compiling, each chunk); by default shown on a
    terminal or in a notebook.  ``quiet=True`` silences them whatever ``progress`` says.
    """
    quiet = _quiet(quiet, progress)
    cfg = config_mod.load(config_or_path)
    design = _prepare(cfg)
    if out is None:
        if client is not None or cluster.requested(cfg):
            raise config_mod.ConfigError(
                "cluster: a run on a Dask cluster needs an output directory its workers share "
                "(--out / out=)"
            )
        return _simulate(cfg, design, None, quiet, resume, stream=False)
    with store.folder_lock(out) as out:  # this run's alone while it writes
        if resume and (out / "results.nc").exists():
            return _finished_again(cfg, out)
        stream = streams(cfg, design, out)
        with contextlib.ExitStack() as stack:
            if client is None and cluster.requested(cfg) and cfg.model == "full":
                client = stack.enter_context(cluster.connect(cfg, quiet))
            ds = _simulate(cfg, design, out, quiet, resume, stream, client)
        _keep(cfg, ds, out, explorer, stream)
    return ds


def _quiet(quiet: bool | None, progress: bool | None) -> bool:
    """``quiet`` as given; else progress lines on a terminal or in a notebook, not in scripts'
    logs."""
    if quiet is not None:
        return quiet
    return not (progress if progress is not None else _interactive())


def _prepare(cfg: config_mod.Config) -> grid.Design:
    """The compile cache set up (before any compile, the reduced model's included), the design
    (refused first if its points would not fit the host's memory) and the backend's package
    checked (before anything is written)."""
    compile_cache.configure(cfg.sim.compile_cache)
    design = grid.design(cfg)
    if cfg.backend == "warp" and cfg.model == "full":
        mjwarp.require()
    return design


def _finished_again(cfg: config_mod.Config, out: Path) -> xr.Dataset:
    """A finished run's Dataset (of the same config), its chunks gone (a run stopped while it
    cleaned up may have left them)."""
    ds = finished(cfg, out)
    shutil.rmtree(out / "chunks", ignore_errors=True)
    return ds


def _keep(cfg: config_mod.Config, ds: xr.Dataset, out: Path, explorer: bool, stream: bool) -> None:
    """The files are written; then the chunks go, only once every file is written (a failure
    leaves them, and the run resumes)."""
    _write(cfg, ds, out, explorer, stream)
    if cfg.model == "full":
        store.ChunkStore(out, cfg).finish()


def _simulate(
    cfg: config_mod.Config,
    design: grid.Design,
    out: Path | None,
    quiet: bool,
    resume: bool,
    stream: bool,
    client=None,
) -> xr.Dataset:
    """The sweep's Dataset; with ``out``, every finished chunk kept under ``out/chunks``;
    ``stream``: written from them into ``out/STREAMED`` and opened lazily."""
    if cfg.model == "reduced":
        t = time.perf_counter()
        flat = reduced.run_grid(cfg, design)
        info = runner.RunInfo(
            n_points=design.n_points, run_s=time.perf_counter() - t, platform="reduced"
        )
    else:
        chunks = store.ChunkStore(out, cfg, resume) if out is not None else None
        # A roll sweep's fixed-base run and any trajectories are programs beside the sweep's own:
        # compiled side by side first (not when resuming: the sweep's may not be needed).
        tracks = bool(_trajectory_cases(cfg)) and out is not None  # run by _write
        several = _roll_boundary(cfg) or tracks
        fresh, ahead_s = compile_ahead([cfg], quiet, tracks) if several and not resume else (0, 0.0)
        elsewhere = None if client is None else cluster.on(client)
        flat, info = runner.run(
            cfg, design, quiet=quiet, store=chunks, gather=not stream, chunks_elsewhere=elsewhere
        )
        info.compile_s += ahead_s
        info.compiles += fresh
        if (
            stream
        ):  # written from the chunks on disk, opened lazily: memory does not grow with points
            assert out is not None  # streamed only into an output folder (streams)
            return results.write_streamed(cfg, design, info, chunks, out / STREAMED)
        if (
            cfg.derivatives
        ):  # after the values: a second program, values and tangents (not chunk-stored)
            if not quiet:
                print(
                    f"derivatives of {design.n_points} points with respect to "
                    f"{', '.join(cfg.derivatives)} (forward mode)...",
                    file=sys.stderr,
                    flush=True,
                )
            flat.update(sensitivity.flat(cfg, design))
    ds = results.to_dataset(cfg, design, flat, info)
    if _roll_boundary(cfg) and cfg.model == "full":
        ds = ds.merge(
            roll_boundary.pendulum_dataset(cfg, _pendulum_frequencies(cfg, design)),
            combine_attrs="override",
        )
    return ds


# Past this many points a stored sweep's dataset is written from its chunks straight into the
# file, never gathered in memory (``results.write_streamed``), and returned opened lazily.  Below,
# the in-memory path is faster (one write) and the dataset is loaded.
STREAM_POINTS = 200_000
STREAMED = ".results.nc.partial"  # where it is written; renamed to results.nc last


def streams(cfg: config_mod.Config, design: grid.Design, out: Path | None) -> bool:
    """Whether ``grid_search`` writes this sweep's dataset chunk by chunk (``STREAM_POINTS``): a
    full-model sweep into a folder, without the programs of derivatives or the roll
    study's pendulum merged into its dataset."""
    return (
        out is not None
        and cfg.model == "full"
        and design.n_points > STREAM_POINTS
        and not cfg.derivatives
        and not _roll_boundary(cfg)
    )


def _write(cfg: config_mod.Config, ds: xr.Dataset, out: Path, explorer: bool, stream: bool) -> None:
    """The figures, trajectories and explorer, then ``results.nc`` last: a folder holding it is
    finished."""
    cases = _trajectory_cases(cfg)
    draw_figures(ds, out)
    if cases:
        tr = results.trajectory_dataset(cfg, traces.trajectories(cfg, cases))
        results.write(tr, out / "trajectories.nc")
        figure = experiments.get(cfg.experiment).trajectory_figure
        assert figure is not None  # cases come only with a trajectory figure
        getattr(plots, figure.plot)(tr, out / figure.file)
    if explorer and explore.fits(
        ds
    ):  # a larger page would take gigabytes to build (explore.MAX_POINTS)
        explore.write(ds, out / "explorer.html", out / "films")
    if stream:  # written chunk by chunk already
        os.replace(out / STREAMED, out / "results.nc")
    else:
        results.write(ds, out / "results.nc")


def finished(cfg: config_mod.Config, out: Path) -> xr.Dataset:
    """The finished run in ``out`` (``resume`` of a run that ended), if it is a run of ``cfg``."""
    ds = explore.read(out / "results.nc", lazy=True)
    old = yaml.safe_load(ds.attrs.get("config", "")) or {}
    old.get("sim", {}).pop("compile_cache", None)  # as store.recorded_config leaves them out
    old.pop("cluster", None)
    diff = store.differences(old, store.recorded_config(cfg))
    if diff:
        more = f" and {len(diff) - 5} more" if len(diff) > 5 else ""
        raise config_mod.ConfigError(
            f"--resume: {str(out)!r} holds a finished run of a different config "
            f"({'; '.join(diff[:5])}{more}); "
            "pass --force to overwrite it, or choose another --out"
        )
    return ds


def _pendulum_frequencies(cfg: config_mod.Config, design: grid.Design) -> list[float]:
    """A roll sweep's frequency axis (the pendulum analysis's), or the run's one frequency."""
    axis = [a for a in design.axes if a.name == "frequency"] if not design.sampled else []
    return [float(f) for f in axis[0].values] if axis else [cfg.run.frequency]


def _roll_boundary(cfg: config_mod.Config) -> bool:
    """Whether the roll boundary study follows the sweep (``Experiment.roll_boundary``)."""
    return experiments.get(cfg.experiment).roll_boundary


def _trajectory_cases(cfg: config_mod.Config) -> list[dict]:
    exp = experiments.get(cfg.experiment)
    if exp.trajectory_figure is None or exp.settings is None:
        return []
    return getattr(cfg, exp.settings).trajectories


def compile_jobs(cfg: config_mod.Config, trajectories: bool = True) -> list:
    """The compiles a full-model ``grid_search`` of ``cfg`` makes, each a call: its batch programs,
    a roll sweep's fixed-base run (f_max) and (``trajectories``) its trajectory runs, which a
    search with an output directory records (not derivatives' programs)."""
    design = grid.design(cfg)
    jobs = [lambda: runner.compile_programs(cfg, design)]
    if _roll_boundary(cfg):
        fixed = roll_boundary.fixed_base_config(cfg, _pendulum_frequencies(cfg, design))
        jobs.append(lambda: runner.compile_programs(fixed, grid.axes(fixed)))
    cases = _trajectory_cases(cfg) if trajectories else []
    if cases:
        runs, n_steps = traces.runs_of(cfg, cases)
        jobs += [lambda c=c: traces.compile_record(c, n_steps) for c in runs]
    return jobs


def compile_ahead(
    cfgs: list[config_mod.Config], quiet: bool = True, trajectories: bool = True
) -> tuple[int, float]:
    """Compile every program the grid searches of ``cfgs`` need, side by side in
    ``runner.compile_threads`` threads (one traces, in Python, while XLA compiles another);
    the searches then find them compiled in this process.  Returns (programs compiled now,
    wall seconds).

    (On the 2-core CPU XLA's compile of one batch program keeps 1.1 cores busy and its tracing
    is a third of a program's cold compile: benchmarks/README.md.)"""
    jobs = [job for c in cfgs if c.model == "full" for job in compile_jobs(c, trajectories)]
    for c in cfgs:  # the cache's place is process-wide: set before any thread compiles
        compile_cache.configure(c.sim.compile_cache)
    t = time.perf_counter()
    if not jobs:
        return 0, 0.0
    threads = runner.compile_threads(len(jobs))
    if not quiet:
        print(
            f"compiling the programs of {len(jobs)} runs, {threads} at a time ...",
            file=sys.stderr,
            flush=True,
        )
    with ThreadPoolExecutor(threads, thread_name_prefix="wr_jax-compile") as pool:
        fresh = sum(pool.map(lambda job: job(), jobs))
    if not quiet and fresh:
        print(
            f"compiled {fresh} programs in {time.perf_counter() - t:.1f} s",
            file=sys.stderr,
            flush=True,
        )
    return fresh, time.perf_counter() - t


def _interactive() -> bool:
    """A terminal on stderr, or an IPython kernel (a notebook)."""
    return sys.stderr.isatty() or "ipykernel" in sys.modules


def written_figures(ds: xr.Dataset) -> list[str]:
    """Names of the figures ``grid_search`` draws for this dataset."""
    have = (
        set(ds.dims)
        | set(ds.data_vars)
        | ({"derivatives"} if derivatives.derivative_names(ds) else set())
    )
    have |= (
        {"pitch_x"} if plots.pitch_x_axis(ds) else set()
    )  # the pitch map's x: the COM offset or another axis
    return [name for name, _, need in figures(ds.attrs["experiment"]) if need <= have]


def written_trajectories(cfg: config_mod.Config) -> list[str]:
    """Names of the trajectory files ``grid_search`` writes for ``cfg`` (its configured cases):
    the dataset and its figure."""
    figure = experiments.get(cfg.experiment).trajectory_figure
    return ["trajectories.nc", figure.file] if figure and _trajectory_cases(cfg) else []


def draw_figures(ds, out: Path) -> list[str]:
    """Draw every figure that applies to ``ds`` (``written_figures``) into ``out``; their names."""
    out.mkdir(parents=True, exist_ok=True)
    draw = {name: f for name, f, _ in figures(ds.attrs["experiment"])}
    names = written_figures(ds)
    for name in names:
        draw[name](ds, out / name)
    return names
