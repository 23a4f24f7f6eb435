"""Per-point results as a labelled xarray Dataset, and writing it without half-written files."""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
from datetime import UTC, datetime
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import xarray as xr
import yaml

from wr_jax import experiments
from wr_jax.config import Config
from wr_jax.config.grid import Axis, Design, as_design
from wr_jax.engine.runner import RunInfo
from wr_jax.engine.store import code_hash, package_version
from wr_jax.experiments.common import REASONS
from wr_jax.output import derivatives
from wr_jax.physics.model import LEGS

# Extra dims of vector-valued variables.
EXTRA_DIMS = {
    "leg_lift": ("leg", list(LEGS)),
    "motor_power": ("motor", ["front", "rear"]),
    "side_lift_max": ("side", ["left", "right"]),
    "side_lift_min": ("side", ["left", "right"]),
    "leg_lift_max": ("leg", list(LEGS)),
    "leg_lift_min": ("leg", list(LEGS)),
}
COORD_UNITS = {
    "frequency": "Hz",
    "height": "m",
    "velocity": "m/s",
    "roll": "deg",
    "inertia": "kg m^2",
    "robot.inertia.roll": "kg m^2",
    "gait": "deg or name",
    "robot.mass": "kg",
    "pitch": "deg",
    "speed": "m/s",
    "com": "m",
    "robot.l_com": "m",
    "robot.tail.length": "m",
    "robot.tail.mass": "kg",
    "robot.inertia.pitch": "kg m^2",
    "gait.front_rear_phase": "deg",
    "robot.h_com": "m",
    "robot.rear.h_com": "m",
    "robot.pad_angle": "deg",
    "robot.rear.pad_angle": "deg",
    "robot.tail.plate_radius": "m",
    "robot.tail.stiffness": "N m/rad",
}


def _coords(design: Design) -> tuple[list[str], list[int], dict]:
    """Dims, shape and coordinates: one dim per axis for a grid, one ``sample`` dim otherwise."""
    ax = design.axes
    # CF: a coordinate without a physical unit (names, readings) has no units attribute at all.
    attrs = {
        a.name: {
            "key": a.key,
            **({"units": COORD_UNITS[a.name]} if COORD_UNITS.get(a.name) else {}),
        }
        for a in ax
    }
    if not design.sampled:
        return (
            [a.name for a in ax],
            [len(a.values) for a in ax],
            {a.name: (a.name, list(a.values), attrs[a.name]) for a in ax},
        )
    coords: dict[str, tuple] = {"sample": ("sample", np.arange(design.n_points))}
    for i, a in enumerate(ax):
        coords[a.name] = ("sample", design.arrays[i][design.index[:, i]], attrs[a.name])
    return ["sample"], [design.n_points], coords


def _flags(name: str, exp) -> dict:
    """CF flag_values / flag_meanings for the coded variables (outcome, reason)."""
    codes = {"outcome": exp.outcomes, "reason": REASONS}.get(name)
    if not codes:
        return {}
    return {
        "flag_values": np.array(list(codes), np.int32),
        "flag_meanings": " ".join(v.replace(" ", "_").replace("-", "_") for v in codes.values()),
    }


def _command() -> str:
    """This process's command line, as typed (``python -m wr_jax.sweep ...`` for a module run)."""
    argv = list(sys.argv) or ["python"]
    first = Path(argv[0])
    if first.parent.name == "wr_jax" and first.suffix == ".py":
        argv[:1] = ["python", "-m", f"wr_jax.{first.stem}"]
    return shlex.join(argv)


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _versions() -> dict:
    """Versions of what computed the dataset, and the git commit of a source checkout."""
    import jax
    import mujoco

    out = {"jax_version": jax.__version__, "mujoco_version": mujoco.__version__}
    try:
        out["mujoco_mjx_version"] = version("mujoco-mjx")
    except PackageNotFoundError:
        pass
    root = Path(__file__).resolve().parents[2]  # the checkout, if this is one
    if (root / ".git").exists():
        proc = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True
        )
        if proc.returncode == 0:
            dirty = subprocess.run(
                ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                capture_output=True,
                text=True,
            ).stdout.strip()
            out["git_commit"] = proc.stdout.strip() + ("-dirty" if dirty else "")
    return out


def config_text(cfg: Config) -> str:
    """The resolved config as the dataset records it (YAML)."""
    return yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False)


def to_dataset(
    cfg: Config, design: Design | list[Axis], flat: dict[str, np.ndarray], info: RunInfo
) -> xr.Dataset:
    """Per-point arrays (design order) as a Dataset: one dim per grid axis, or ``sample``."""
    design = as_design(design)
    dims, shape, coords = _coords(design)
    data_vars = {}
    exp = experiments.get(cfg.experiment)
    for name, (units, desc) in exp.variables.items():
        if name not in flat:  # the reduced model gives a subset
            continue
        v = flat[name]
        extra = EXTRA_DIMS.get(name)
        vdims = dims + ([extra[0]] if extra else [])
        data_vars[name] = (
            vdims,
            v.reshape(shape + list(v.shape[1:])),
            {"units": units, "long_name": desc, **_flags(name, exp)},
        )
    for name, (units, desc, extra_attrs) in derivatives.variables(cfg).items():
        if name in flat:
            data_vars[name] = (
                dims,
                flat[name].reshape(shape),
                {"units": units, "long_name": desc, **extra_attrs},
            )
    for name, (extra_dim, labels) in EXTRA_DIMS.items():
        if name in data_vars:
            coords[extra_dim] = (extra_dim, labels)
    weight = (cfg.robot.mass + cfg.robot.tail.mass) * cfg.water.gravity
    data_vars["weight"] = _weight(cfg, design)
    attrs = {
        "title": f"wr_jax {cfg.experiment} sweep '{cfg.name}'",
        "Conventions": "CF-1.10",
        "history": f"{_now()}: {_command()}",  # the command that made it
        "date_created": _now(),
        "source": f"wr_jax simulation ({cfg.model} model, {cfg.backend} backend)",
        "experiment": cfg.experiment,
        "model": cfg.model,
        "config": config_text(cfg),
        "weight_N": weight,  # of the config's own masses and gravity (the variable: each point's)
        "wr_jax_version": package_version(),
        "code_hash": code_hash(),
        **_versions(),
        "platform": info.platform,
        "device_kind": info.device_kind,
        "n_points": info.n_points,
        "env_steps": info.env_steps,
        "compile_s": info.compile_s,
        "run_s": info.run_s,
        "env_steps_per_s": info.env_steps_per_s,
        "chunk_size": info.chunk_size,
        "bytes_per_sim": info.bytes_per_sim,
        "devices": info.devices,
        "sampling": cfg.sampling.method,
        # a Dask cluster's workers that ran chunks, and how many each (wr_jax.engine.cluster)
        **({"workers": json.dumps(info.workers)} if info.workers else {}),
    }
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


# The settings a robot's weight is made of: an axis over any of them makes the weight vary with it.
WEIGHT_KEYS = ("robot.mass", "robot.tail.mass", "water.gravity")


def _weight(cfg: Config, design: Design) -> tuple:
    """(dims, values, attrs) of the weight the lift is compared with: a scalar, or over the axes
    that set a mass or gravity (each point's own weight; a sampled design: per sample)."""
    attrs = {
        "units": "N",
        "long_name": "robot weight, (robot.mass + robot.tail.mass) x water.gravity",
    }
    base = {
        "robot.mass": cfg.robot.mass,
        "robot.tail.mass": cfg.robot.tail.mass,
        "water.gravity": cfg.water.gravity,
    }
    swept = [(i, a) for i, a in enumerate(design.axes) if a.key in WEIGHT_KEYS]
    if not swept:
        return (), (base["robot.mass"] + base["robot.tail.mass"]) * base["water.gravity"], attrs
    if design.sampled:
        part = {a.key: design.arrays[i][design.index[:, i]].astype(float) for i, a in swept}
        where = ["sample"]
    else:  # over the swept weight axes alone, broadcast against the others by xarray
        grids = np.meshgrid(*[np.asarray(a.values, float) for _, a in swept], indexing="ij")
        part = {a.key: g for (_, a), g in zip(swept, grids, strict=True)}
        where = [a.name for _, a in swept]
    v = {**base, **part}
    return where, (v["robot.mass"] + v["robot.tail.mass"]) * v["water.gravity"], attrs


def write(ds: xr.Dataset, path: Path) -> None:
    """Write ``ds`` to netCDF atomically (temporary file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    try:
        ds.to_netcdf(tmp, engine="h5netcdf")
        os.replace(tmp, path)
    except BaseException:  # a full disk, a fault: no partial file left behind
        tmp.unlink(missing_ok=True)
        raise


def write_streamed(cfg: Config, design: Design, info: RunInfo, store, path: Path) -> xr.Dataset:
    """The dataset of a stored run written to ``path`` chunk by chunk, never gathered in memory;
    returned opened lazily from the file (the caller renames it into place when it is done).

    The file is first written whole as ``to_dataset`` writes it, every per-point value zero (a
    broadcast array: one variable's worth of memory at a time, in the netCDF writer); then each
    chunk file's values go to their points by HDF5 point selection.  The result is the file the
    in-memory path writes, bit for bit (``tests/engine/test_scale.py``).
    """
    import h5py

    path = Path(path)
    chunks = store.chunks()
    _, first = store.load(*chunks[0])
    n = design.n_points
    template = {
        k: np.broadcast_to(np.zeros(v.shape[1:], v.dtype), (n, *v.shape[1:]))
        for k, v in first.items()
    }
    to_dataset(cfg, design, template, info).to_netcdf(path, engine="h5netcdf")
    shape = (n,) if design.sampled else tuple(len(a.values) for a in design.axes)
    with h5py.File(path, "r+") as f:
        names = [k for k in first if k in f and f[k].shape[: len(shape)] == shape]
        for gc in chunks:
            points, out = store.load(*gc)
            rows = points[:, None] if design.sampled else design.rows(points)
            for k in names:
                _write_points(f[k], rows, out[k])
    return xr.open_dataset(path, engine="h5netcdf")


def _write_points(dset, rows: np.ndarray, values: np.ndarray) -> None:
    """``values[i]`` (a scalar or a vector along the variable's extra dim) at point ``rows[i]`` of
    an HDF5 dataset, by one point selection."""
    import h5py

    extra = dset.shape[rows.shape[1] :]
    if extra:  # every point x every label of the extra dim
        k = int(np.prod(extra))
        rows = np.concatenate(
            [
                np.repeat(rows, k, axis=0),
                np.tile(np.indices(extra).reshape(len(extra), -1).T, (len(rows), 1)),
            ],
            axis=1,
        )
    data = np.ascontiguousarray(values.reshape(len(rows)), dset.dtype)
    space = dset.id.get_space()
    space.select_elements(np.ascontiguousarray(rows, np.uint64))
    dset.id.write(h5py.h5s.create_simple((len(rows),)), space, data)


def summary(ds: xr.Dataset) -> str:
    """One line: how many runs were invalid (by reason) or, for a free body, each outcome."""
    exp = experiments.get(ds.attrs["experiment"])
    if "outcome" in ds and exp.outcomes:
        codes, names = ds["outcome"].values.ravel(), exp.outcomes
    elif "reason" in ds:
        codes, names = ds["reason"].values.ravel(), REASONS
    else:
        return f"{ds['valid'].size} runs: {int(ds['valid'].values.sum())} valid"
    counts = {names[k]: int((codes == k).sum()) for k in names if (codes == k).any()}
    return f"{codes.size} runs: " + ", ".join(f"{n} {why}" for why, n in counts.items())


def trajectory_dataset(cfg: Config, tr: dict[str, np.ndarray]) -> xr.Dataset:
    """Trajectories of chosen runs as a Dataset (case x time)."""
    return xr.Dataset(
        {
            "height": (
                ("case", "time"),
                tr["height"],
                {"units": "m", "long_name": "COM height above the water"},
            ),
            "lift": (
                ("case", "time"),
                tr["lift"],
                {"units": "N", "long_name": "total vertical water force"},
            ),
            "roll": (
                ("case", "time"),
                tr["roll"],
                {"units": "rad", "long_name": "torso roll angle"},
            ),
            "pitch": (
                ("case", "time"),
                tr["pitch"],
                {"units": "rad", "long_name": "torso pitch angle, nose up"},
            ),
        },
        coords={"time": ("time", tr["time"], {"units": "s"}), "label": ("case", tr["label"])},
        attrs={"config": yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False)},
    )


def tidy(ds):
    """One row per point: the swept coordinates, then every variable (a column per label of an extra
    dim), coded variables (outcome, reason) by their names, and the weight the lift is compared
    with."""
    import pandas as pd

    point_dims = [d for d in ds["valid"].dims]
    columns = {}

    def series(da):  # a single point (a config without a sweep) has no index: one row
        return da.transpose(*point_dims).to_series() if point_dims else pd.Series([da.item()])

    for name, da in ds.data_vars.items():
        if not set(point_dims) <= set(da.dims) or name == "weight":
            continue  # scalars (weight: below) and the pendulum curves are not per point
        extra = [d for d in da.dims if d not in point_dims]
        if "flag_values" in da.attrs and not extra:  # CF flags: the code's meaning, as a name
            meanings = dict(
                zip(
                    np.atleast_1d(da.attrs["flag_values"]).tolist(),
                    [m.replace("_", " ") for m in str(da.attrs["flag_meanings"]).split()],
                    strict=True,
                )
            )
            columns[name] = series(da).map(meanings)
        elif not extra:
            columns[name] = series(da)
        elif len(extra) == 1:
            for label in da[extra[0]].values:
                columns[f"{name}[{label}]"] = series(da.sel({extra[0]: label}))
    frame = pd.DataFrame(columns)
    if "weight" in ds:  # a swept mass or gravity: each point's own
        w = ds["weight"]
        frame["weight_N"] = (
            float(w) if w.ndim == 0 else series(w.broadcast_like(ds["valid"])).to_numpy()
        )
    return frame.reset_index() if point_dims else frame
