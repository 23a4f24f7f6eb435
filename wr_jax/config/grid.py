"""Sweep axes from the config's ``sweep:`` mapping, and the points drawn from them.

A :class:`Design` is the axes plus an integer table ``index`` (one row per point, one column
per axis) into each axis's values.  A full grid has every combination (C order, last axis
fastest); a sampled design (``sampling.method`` random / sobol / lhs) has one row per sample,
where a range axis holds the drawn values themselves and a list axis its listed values.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from pydantic import ValidationError

from wr_jax.config import (
    AXIS_ALIASES,
    Config,
    ConfigError,
    Range,
    get,
    is_sweepable,
    resolve_axis,
    with_overrides,
)


@dataclass(frozen=True)
class Axis:
    name: str  # as written in the config ("frequency", "robot.mass")
    key: str  # full dotted key ("run.frequency")
    values: tuple[Any, ...]


def _values(name: str, spec, sampled: bool = False, section: str = "sweep") -> list | Range:
    """Checked values of a list axis, or the Range itself when points are sampled from it."""
    if isinstance(spec, dict):
        try:
            spec = Range.model_validate(spec)
        except ValidationError as err:
            e = err.errors()[0]
            where = ".".join(str(p) for p in e["loc"])
            raise ConfigError(
                f"{section}.{name}.{where}: {e['msg']} (got {e.get('input')!r}); a range is "
                "{start, stop, num >= 1}"
            ) from None
    elif not isinstance(spec, list):
        raise ConfigError(
            f"{section}.{name}: {spec!r} is neither a list of values nor {{start, stop, num}}"
        )
    if isinstance(spec, Range):
        for field in ("start", "stop"):
            v = getattr(spec, field)
            if not math.isfinite(v):
                raise ConfigError(f"{section}.{name}.{field}: {v} is not a finite number")
        if sampled:
            return spec
        if spec.num is None:
            raise ConfigError(
                f"{section}.{name}.num: Field required for a full grid (sampling.method: grid); "
                "a range is {start, stop, num >= 1}"
            )
        # 12 significant digits: 0.05, not 0.049999999999999996, so ds.sel(height=0.05) works.
        return [float(f"{v:.12g}") for v in np.linspace(spec.start, spec.stop, spec.num)]
    if len(spec) == 0:
        raise ConfigError(
            f"{section}.{name}: the list of values is empty (give at least one value)"
        )
    return list(spec)


def axes(cfg: Config) -> list[Axis]:
    """The sweep axes of a full grid over ``cfg``, each value validated against the config
    schema."""
    return [a for a, _ in checked_axes(cfg, sampled=False)]


def checked_axes(
    cfg: Config, sampled: bool, spec_of: dict | None = None, where: str = "sweep"
) -> list[tuple[Axis, Range | None]]:
    """(axis, its range when sampled) pairs; a sampled range is checked at both ends.

    ``spec_of`` (default ``cfg.sweep``) maps axis names to their specs; ``where`` names that
    mapping in messages (``uncertainty.parameters`` draws its parameters the same way).
    """
    out = []
    for name, spec in (cfg.sweep if spec_of is None else spec_of).items():
        key = resolve_axis(name, f"{where}.")
        if key.startswith("sampling."):
            raise ConfigError(
                f"{where}.{name}: the sampling settings choose the points; they cannot be swept"
            )
        if not is_sweepable(key):
            raise ConfigError(
                f"{where}.{name}: {key} chooses how the sweep runs, not what it simulates; "
                "it cannot be swept (run one config per value)"
            )
        spec_vals = _values(name, spec, sampled, where)
        rng = spec_vals if isinstance(spec_vals, Range) else None
        vals = [rng.start, rng.stop] if rng is not None else list(spec_vals)
        for i, v in enumerate(vals):
            at = f"{where}.{name}.{('start', 'stop')[i]}" if rng else f"{where}.{name}[{i}]"
            if isinstance(v, float) and not math.isfinite(v):
                raise ConfigError(f"{at}: {v} is not a finite number")
            try:
                with_overrides(cfg, {key: v})
            except ConfigError as err:
                raise ConfigError(f"{at} = {v!r}: {err}") from None
        if rng is None and len(set(map(repr, vals))) != len(vals):
            raise ConfigError(f"{where}.{name}: values {vals} repeat; each value may appear once")
        out.append((Axis(name, key, tuple(vals)), rng))
    names = [AXIS_ALIASES.get(a.name, a.name) for a, _ in out]
    if len(set(names)) != len(names):
        raise ConfigError(
            f"{where}: an axis is given twice (as an alias and as its dotted key): {names}"
        )
    return out


def size(ax: list[Axis]) -> int:
    return int(np.prod([len(a.values) for a in ax], dtype=np.int64))


def index_grid(ax: list[Axis]) -> np.ndarray:
    """(n_points, n_axes) integer indices of every grid point, C order (last axis fastest)."""
    shape = [len(a.values) for a in ax]
    if not shape:
        return np.zeros((1, 0), np.int64)
    return np.stack(np.unravel_index(np.arange(size(ax)), shape), axis=-1)


@dataclass(frozen=True)
class Design:
    """The points of a sweep: axes, and per point the index of its value on each axis.

    A full grid keeps only its axes (``table`` None): its size, and the index rows of any
    points (:meth:`rows`), come from them, so a sweep's size and its guards cost nothing per
    point.  A sampled design holds its drawn table.
    """

    axes: list[Axis]
    table: np.ndarray | None = (
        None  # (n_points, n_axes) integers; None: the full grid over ``axes``
    )
    sampled: bool = False

    @property
    def n_points(self) -> int:
        return size(self.axes) if self.table is None else len(self.table)

    def rows(self, points: np.ndarray) -> np.ndarray:
        """(len(points), n_axes) index rows of the given points."""
        if self.table is not None:
            return self.table[points]
        shape = [len(a.values) for a in self.axes]
        points = np.asarray(points, np.int64)
        return (
            np.stack(np.unravel_index(points, shape), axis=-1)
            if shape
            else np.zeros((len(points), 0), np.int64)
        )

    @cached_property
    def index(self) -> np.ndarray:
        """Every point's index row (made on first use: n_points x n_axes integers)."""
        return index_grid(self.axes) if self.table is None else self.table

    @cached_property
    def arrays(self) -> tuple[np.ndarray, ...]:
        """Each axis's values as an array, made once (a sampled axis has a value per sample)."""
        return tuple(np.asarray(a.values) for a in self.axes)


def as_design(design: Design | list[Axis]) -> Design:
    """A Design; a plain list of axes stands for the full grid over them."""
    return design if isinstance(design, Design) else Design(list(design))


# Host bytes a point costs while a sweep runs, besides its chunk: its index row (8 B an axis),
# the engine's bookkeeping (group position, model slot, step count and their sort: 40 B), and the
# gathered statistics, twice (the per-point arrays, and the copy netCDF writes): the fixed
# experiment's, the largest, 129 B a point in its dataset (32 four-byte values and `valid`),
# with the engine's step count 133.  The 10^6-point sweep (configs/million.yaml) grew by ~150 MB
# over a 270-point one (benchmarks/README.md), inside this estimate's 330 MB.
POINT_BOOKKEEPING_BYTES = 40
RESULT_BYTES_PER_POINT = 136


def point_bytes(n_axes: int, sampled: bool = False) -> int:
    """Host bytes per point of a design over ``n_axes`` axes beyond the chunk in flight (an upper
    estimate).  A sampled axis also holds each drawn value, as a Python float (24 B, its tuple's
    8 B pointer) and in its array (8 B): 48 B an axis with the index column."""
    return (48 if sampled else 8) * n_axes + POINT_BOOKKEEPING_BYTES + 2 * RESULT_BYTES_PER_POINT


def host_budget(cfg: Config) -> tuple[int, str]:
    """(bytes, where the number comes from) the points of a sweep may hold on the host."""
    if cfg.sim.host_memory_mb != "auto":
        return int(cfg.sim.host_memory_mb * 2**20), "sim.host_memory_mb"
    return available_memory() // 2, "half the host's available memory"


def available_memory() -> int:
    """Bytes the host can give without swapping (MemAvailable; all physical memory where
    unknown)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def check_memory(cfg: Config, n_points: int, n_axes: int, sampled: bool = False) -> None:
    """Refuse, before anything per point is made, a sweep whose points would not fit the host
    budget."""
    each = point_bytes(n_axes, sampled)
    need = n_points * each
    budget, source = host_budget(cfg)
    if need > budget:
        raise ConfigError(
            f"sweep: {n_points:,} points need ~{_size(need)} of host memory ({each} B a point: "
            f"index, bookkeeping, results), more than the budget of {_size(budget)} ({source}); "
            "sweep fewer "
            "points, split the sweep into several configs, or raise sim.host_memory_mb"
        )


def planned_points(cfg: Config) -> int:
    """How many points ``cfg`` asks for, known before any is made (a grid from its axes, samples
    from
    ``sampling.samples``): the size guards answer before a design is drawn."""
    n = cfg.sampling.samples
    return size(axes(cfg)) if cfg.sampling.method == "grid" or n is None else n


def _size(n: int) -> str:
    return f"{n / 2**30:.1f} GB" if n >= 2**30 else f"{n / 2**20:.0f} MB"


def design(cfg: Config) -> Design:
    """The points ``cfg`` asks for: the full grid, or ``sampling.samples`` drawn points."""
    s = cfg.sampling
    if s.method == "grid":
        ax = axes(cfg)
        check_memory(cfg, size(ax), len(ax))
        return Design(ax)
    pairs = checked_axes(cfg, sampled=True)
    n = s.samples
    assert n is not None  # the schema sets it for every sampled method
    if not pairs:
        raise ConfigError(f"sampling.method {s.method!r}: the sweep has no axes to sample")
    check_memory(cfg, n, len(pairs), sampled=True)  # before the samples are drawn
    u = unit_samples(s.method, n, len(pairs), s.seed)
    ax, cols = [], []
    for j, (a, rng) in enumerate(pairs):
        if rng is None:  # a list: each value an equal share of [0, 1)
            cols.append(np.minimum((u[:, j] * len(a.values)).astype(np.int64), len(a.values) - 1))
            ax.append(a)
        else:  # a range: the drawn values are the axis, one per sample
            if _is_int_setting(cfg, a.key):
                raise ConfigError(
                    f"sweep.{a.name}: {a.key} takes whole numbers; sample it from a list of values"
                )
            vals = rng.start + u[:, j] * (rng.stop - rng.start)
            cols.append(np.arange(n))
            ax.append(Axis(a.name, a.key, tuple(vals.tolist())))
    return Design(ax, np.stack(cols, axis=-1), sampled=True)


def _is_int_setting(cfg: Config, key: str) -> bool:
    node = get(cfg, key)
    return isinstance(node, int) and not isinstance(node, bool)


def unit_samples(method: str, n: int, d: int, seed: int) -> np.ndarray:
    """(n, d) points in the unit cube: uniform random, scrambled Sobol or Latin hypercube."""
    if method == "random":
        return np.random.default_rng(seed).random((n, d))
    from scipy.stats import qmc  # only sampled designs need it (a second of import time)

    if method == "sobol":
        return qmc.Sobol(d, scramble=True, rng=np.random.default_rng(seed)).random(n)
    if method == "lhs":
        return qmc.LatinHypercube(d, rng=np.random.default_rng(seed)).random(n)
    raise ValueError(f"unknown sampling method {method!r}")


def slug(case: dict) -> str:
    """File-name stem of one point, independent of key order:
    'footpad=rigid_frequency=9_height=0.05'."""

    def fmt(v):
        return f"{v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)

    return "_".join(f"{k}={fmt(v)}" for k, v in sorted(case.items()))
