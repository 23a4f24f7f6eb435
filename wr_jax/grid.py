"""Sweep axes from the config's ``sweep:`` mapping, and the full grid over them."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import ValidationError

from .config import AXIS_ALIASES, Config, ConfigError, Range, resolve_axis, with_overrides

# Axes that enter a batch as traced numbers; every other axis rebuilds the model.
RUN_KEYS = {"run.frequency", "run.height", "run.velocity", "run.roll", "run.footpad"}


@dataclass(frozen=True)
class Axis:
    name: str  # as written in the config ("frequency", "robot.mass")
    key: str  # full dotted key ("run.frequency")
    values: tuple[Any, ...]

    @property
    def is_run(self) -> bool:
        return self.key in RUN_KEYS


def _values(name: str, spec) -> list:
    if isinstance(spec, dict):
        try:
            spec = Range.model_validate(spec)
        except ValidationError as err:
            e = err.errors()[0]
            where = ".".join(str(p) for p in e["loc"])
            raise ConfigError(
                f"sweep.{name}.{where}: {e['msg']} (got {e.get('input')!r}); a range is {{start, stop, num >= 1}}"
            ) from None
    elif not isinstance(spec, list):
        raise ConfigError(f"sweep.{name}: {spec!r} is neither a list of values nor {{start, stop, num}}")
    if isinstance(spec, Range):
        for field in ("start", "stop"):
            v = getattr(spec, field)
            if not math.isfinite(v):
                raise ConfigError(f"sweep.{name}.{field}: {v} is not a finite number")
        # 12 significant digits: 0.05, not 0.049999999999999996, so ds.sel(height=0.05) works.
        return [float(f"{v:.12g}") for v in np.linspace(spec.start, spec.stop, spec.num)]
    if len(spec) == 0:
        raise ConfigError(f"sweep.{name}: the list of values is empty (give at least one value)")
    return list(spec)


def axes(cfg: Config) -> list[Axis]:
    """The sweep axes of ``cfg``, each value validated against the config schema."""
    out = []
    for name, spec in cfg.sweep.items():
        key = resolve_axis(name)
        vals = _values(name, spec)
        for i, v in enumerate(vals):
            if isinstance(v, float) and not math.isfinite(v):
                raise ConfigError(f"sweep.{name}[{i}]: {v} is not a finite number")
            try:
                with_overrides(cfg, {key: v})
            except ConfigError as err:
                raise ConfigError(f"sweep.{name}[{i}] = {v!r}: {err}") from None
        if len(set(map(repr, vals))) != len(vals):
            raise ConfigError(f"sweep.{name}: values {vals} repeat; each value may appear once")
        out.append(Axis(name, key, tuple(vals)))
    names = [AXIS_ALIASES.get(a.name, a.name) for a in out]
    if len(set(names)) != len(names):
        raise ConfigError(f"sweep: an axis is given twice (as an alias and as its dotted key): {names}")
    return out


def size(ax: list[Axis]) -> int:
    return int(np.prod([len(a.values) for a in ax], dtype=np.int64))


def index_grid(ax: list[Axis]) -> np.ndarray:
    """(n_points, n_axes) integer indices of every grid point, C order (last axis fastest)."""
    shape = [len(a.values) for a in ax]
    if not shape:
        return np.zeros((1, 0), np.int64)
    return np.stack(np.unravel_index(np.arange(size(ax)), shape), axis=-1)
