"""Per-point results as a labelled xarray Dataset, and writing it without half-written files."""

from __future__ import annotations

import os
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import xarray as xr
import yaml

from .config import Config
from .engine import RunInfo
from .grid import Axis
from .metrics import REASONS

# name -> (units, description); extra dims of vector-valued variables.
VARIABLES = {
    "lift": ("N", "mean total vertical water force over whole crank cycles"),
    "thrust": ("N", "mean total forward (+x) water force"),
    "lift_max": ("N", "cycle maximum of the total lift"),
    "lift_min": ("N", "cycle minimum of the total lift"),
    "leg_lift": ("N", "mean vertical water force on each leg"),
    "tracking_error_rms": ("1", "RMS crank-speed error relative to the commanded speed (worse motor)"),
    "tracking_error_max": ("1", "largest relative crank-speed error in the averaging window"),
    "motor_power": ("W", "mean mechanical power of each motor"),
    "roll_moment": ("N m", "mean water moment about the COM's roll (x) axis"),
    "roll_moment_max": ("N m", "largest |water roll moment| in the averaging window"),
    "loop_gap_max": ("m", "largest loop-closure gap over the whole run"),
    "valid": ("1", "run finished finite, loops closed and cranks tracked within limits"),
    "reason": ("1", "0 ok, 1 non-finite state, 2 loop gap over limit, 3 crank tracking lost"),
}
EXTRA_DIMS = {"leg_lift": ("leg", ["front_left", "front_right", "rear_left", "rear_right"]),
              "motor_power": ("motor", ["front", "rear"])}
COORD_UNITS = {"frequency": "Hz", "height": "m", "footpad": ""}


def _package_version() -> str:
    try:
        return version("wr_jax")
    except PackageNotFoundError:
        return "unknown"


def to_dataset(cfg: Config, ax: list[Axis], flat: dict[str, np.ndarray], info: RunInfo) -> xr.Dataset:
    """Reshape flat per-point arrays (grid C order) into a Dataset with one dim per axis."""
    dims = [a.name for a in ax]
    shape = [len(a.values) for a in ax]
    coords = {a.name: (a.name, list(a.values), {"units": COORD_UNITS.get(a.name, ""), "key": a.key}) for a in ax}
    data_vars = {}
    for name, (units, desc) in VARIABLES.items():
        v = flat[name]
        extra = EXTRA_DIMS.get(name)
        vdims = dims + ([extra[0]] if extra else [])
        data_vars[name] = (vdims, v.reshape(shape + list(v.shape[1:])), {"units": units, "long_name": desc})
    for extra_dim, labels in EXTRA_DIMS.values():
        coords[extra_dim] = (extra_dim, labels)
    weight = cfg.robot.mass * cfg.water.gravity
    attrs = {
        "title": f"wr_jax {cfg.experiment} sweep '{cfg.name}'",
        "experiment": cfg.experiment,
        "config": yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False),
        "weight_N": weight,
        "wr_jax_version": _package_version(),
        "platform": info.platform,
        "device_kind": info.device_kind,
        "n_points": info.n_points,
        "env_steps": info.env_steps,
        "compile_s": info.compile_s,
        "run_s": info.run_s,
        "env_steps_per_s": info.env_steps_per_s,
        "chunk_size": info.chunk_size,
        "reason_codes": "; ".join(f"{k} {v}" for k, v in REASONS.items()),
    }
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def write(ds: xr.Dataset, path: Path) -> None:
    """Write ``ds`` to netCDF atomically (temporary file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    ds.to_netcdf(tmp, engine="h5netcdf")
    os.replace(tmp, path)


def summary(ds: xr.Dataset) -> str:
    """One line: how many runs were invalid, by reason."""
    reason = ds["reason"].values.ravel()
    bad = {REASONS[k]: int((reason == k).sum()) for k in REASONS if k != 0 and (reason == k).any()}
    if not bad:
        return f"all {reason.size} runs valid"
    return f"{reason.size - sum(bad.values())}/{reason.size} runs valid; invalid: " + ", ".join(
        f"{n} {why}" for why, n in bad.items()
    )
