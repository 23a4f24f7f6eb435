"""What one simulation takes: traced numbers (:class:`RunParams`) and static settings
(:class:`Static`).

The type decides what a sweep may vary without recompiling.  Every ``RunParams`` field names
the config key(s) it is computed from (``sources``); a sweep axis whose key is a source, and
that leaves the MJCF unchanged, is **traced per point**: its values enter a batch as numbers.
Every other axis changes the model: points get one MuJoCo model per distinct setting, and
models whose MJX pytrees share a structure are stacked along the batch (traced too: their
differing leaves are arrays); only what changes ``Static`` or the model's static (numpy) fields
— the strip count, solver iterations, the integrator — compiles again
(``groups.py``).  ``Static`` is hashable and keys the compile cache.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import NamedTuple, TypeAlias

import jax
import numpy as np

from wr_jax import experiments
from wr_jax.config import Config, get, with_overrides
from wr_jax.physics.kinematics import LinkLengths
from wr_jax.physics.model import Layout, build_mjcf, reach, shaft_phases


def _from(*sources: str, convert=None, doc: str = ""):
    """A traced field computed from config keys; ``convert(cfg, *columns)`` combines them."""
    return field(metadata={"sources": sources, "convert": convert, "doc": doc})


def _radians(cfg, deg):
    return np.radians(deg)


def _ratio(cfg, footpad):
    return cfg.water.pullout_ratio(footpad)


def _phase0(cfg, initial, front_rear):
    return shaft_phases(initial, front_rear)


def _is(value):
    def convert(cfg, names):
        return (np.asarray(names) == value).astype(float)

    return convert


def _by_experiment(cfg, vertical, roll, pitch):
    """The free body's setting of the running experiment (vertical, roll, or pitch for pitch and
    free)."""
    return {"roll": roll, "pitch": pitch}.get(experiments.get(cfg.experiment).settings, vertical)


def _transient(cfg, roll, pitch):
    return pitch if experiments.get(cfg.experiment).settings == "pitch" else roll


def _links(cfg, l1, l2, l3, l4, l5):
    return np.stack([l1, l2, l3, l4, l5], axis=-1)


def _sum(cfg, *parts):
    return sum(parts)


def _reach(cfg):
    return reach(cfg)


# A field's value: one number per point of a chunk, numpy on the host, a JAX array when traced.
Value: TypeAlias = np.ndarray | jax.Array


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class RunParams:
    """What one simulation of a batch may vary without recompiling (SI units, rad)."""

    frequency: Value = _from("run.frequency", doc="Hz")
    height: Value = _from(
        "run.height", doc="COM above the free surface (initial, if the body moves), m"
    )
    velocity: Value = _from("run.velocity", doc="initial vertical COM velocity, m/s")
    roll0: Value = _from("run.roll", convert=_radians, doc="initial roll angle, rad")
    pitch0: Value = _from("run.pitch", convert=_radians, doc="initial pitch angle, nose up, rad")
    speed: Value = _from("run.speed", doc="initial forward speed, m/s (free)")
    pullout_ratio: Value = _from(
        "run.footpad", convert=_ratio, doc="pad radius ratio while pulling out"
    )
    hydrostatic_stroke: Value = _from(
        "water.hydrostatic", convert=_is("stroke"), doc="1: 2 g d only while pushing"
    )
    compliant_band: Value = _from(
        "water.compliant_shape", convert=_is("band"), doc="1: folded pad is the band"
    )
    cavity_lifetime: Value = _from(
        "water.cavity", convert=_is("lifetime"), doc="1: the air cavity seals"
    )
    seal_coefficient: Value = _from("water.seal_coefficient", doc="the seal time over sqrt(r / g)")
    radius: Value = _from("water.radius", doc="m")
    tail_radius: Value = _from("robot.tail.plate_radius", doc="m, the tail's drag plate (0: none)")
    drag_coefficient: Value = _from("water.drag_coefficient")
    density: Value = _from("water.density", doc="kg/m^3")
    gravity: Value = _from("water.gravity", doc="m/s^2")
    phase0: Value = _from(
        "gait.initial_crank_angle",
        "gait.front_rear_phase",
        convert=_phase0,
        doc="(2,) shaft angles at t = 0, rad",
    )
    direction: Value = _from("gait.crank_direction", doc="+1 / -1")
    natural_frequency: Value = _from("control.natural_frequency", doc="rad/s")
    warmup_cycles: Value = _from("sim.warmup_cycles")
    average_cycles: Value = _from("sim.average_cycles")
    max_loop_gap: Value = _from("limits.max_loop_gap", doc="m")
    max_tracking_error: Value = _from("limits.max_tracking_error")
    max_time: Value = _from(
        "vertical.max_time",
        "roll.max_time",
        "pitch.max_time",
        convert=_by_experiment,
        doc="s, free body: longest run",
    )
    transient: Value = _from(
        "roll.transient",
        "pitch.transient",
        convert=_transient,
        doc="s, roll, pitch, free: time before statistics",
    )
    capsize_angle: Value = _from("roll.capsize_angle", convert=_radians, doc="rad")
    pitch_limit: Value = _from(
        "pitch.limit_angle", convert=_radians, doc="rad, |pitch| past which it pitched over"
    )
    settle_tolerance: Value = _from("vertical.settle_tolerance", doc="m")
    settle_cycles: Value = _from("vertical.settle_cycles")
    mass: Value = _from(
        "robot.mass", "robot.tail.mass", convert=_sum, doc="kg, the whole robot (the sink rule)"
    )
    body_length: Value = _from("robot.length", doc="m, the hull's length")
    body_width: Value = _from("robot.width", doc="m, the hull's width")
    hull_depth: Value = _from("robot.hull.depth", doc="m, the hull's underside below the COM")
    hull_height: Value = _from("robot.hull.height", doc="m, the hull box's height")
    hull_drag: Value = _from("robot.hull.drag_coefficient", doc="the underside's C_D")
    links: Value = _from(
        *(f"robot.links.l{i}" for i in range(1, 6)),
        convert=_links,
        doc="(5,) l1..l5 of the four-bar and the coupler's extension, m (the MJCF too)",
    )
    # From the model's geometry (link lengths, h_com, pad radius): a model axis, one value per
    # model.
    reach: Value = _from(convert=_reach, doc="m, COM height above which no pad reaches the water")

    @property
    def link_lengths(self) -> LinkLengths:
        """The four-bar's lengths as the closed-form kinematics takes them (traced where the leaf
        is)."""
        return LinkLengths(*(self.links[..., i] for i in range(5)))


SOURCES: dict[str, str] = {k: f.name for f in fields(RunParams) for k in f.metadata["sources"]}
# A footpad's own ratio (``water.footpads.compliant``) is traced too: it feeds ``pullout_ratio`` at
# the points that run that footpad (an uncertainty study draws it per point).
FOOTPAD_RATIO = "water.footpads."


def _is_source(key: str) -> bool:
    return key in SOURCES or key.startswith(FOOTPAD_RATIO)


class Static(NamedTuple):
    """What shapes the compiled program (hashable: it keys the jit cache)."""

    layout: Layout
    n_strips: int
    feedforward: bool
    integrator: str
    exact_loops: bool = True
    experiment: str = "fixed"
    backend: str = (
        "exact"  # config ``backend``: whose state and step the loop runs (rollout._backend)
    )
    hull_cells: tuple[int, int] = (16, 4)  # robot.hull.cells
    unroll: int = 1  # sim.unroll: steps per iteration of the batch loop (rollout.batch_advance)
    water_kernel: str = (
        "xla"  # sim.water_kernel: how the pads' wrench is computed (signals.signals)
    )


def static_of(cfg: Config, layout: Layout) -> Static:
    """The static settings of ``cfg`` for a model compiled with ``layout``."""
    return Static(
        layout,
        cfg.water.n_strips,
        cfg.control.feedforward,
        cfg.sim.integrator,
        cfg.sim.exact_loops,
        cfg.experiment,
        cfg.backend,
        (cfg.robot.hull.cells[0], cfg.robot.hull.cells[1]),
        cfg.sim.unroll,
        cfg.sim.water_kernel,
    )


def run_params(
    cfg: Config, columns: dict[str, np.ndarray] | None = None, n: int | None = None
) -> RunParams:
    """RunParams (numpy, float64) of ``n`` points sharing ``cfg``, traced keys set from ``columns``.

    ``columns`` maps config keys (``"run.frequency"``) to per-point values; every other source
    takes its value from ``cfg``.  Without columns: one point at the config's own values.
    """
    columns = columns or {}
    if n is None:
        n = len(next(iter(columns.values()))) if columns else 1
    unknown = {k for k in columns if not _is_source(k)}
    if unknown:
        raise ValueError(
            f"not traced per point: {sorted(unknown)} (traced keys: {sorted(SOURCES)})"
        )
    values = {}
    for f in fields(RunParams):
        srcs, convert = f.metadata["sources"], f.metadata["convert"]
        cols = [np.asarray(columns[k]) if k in columns else np.full(n, get(cfg, k)) for k in srcs]
        v = np.asarray(convert(cfg, *cols) if convert else cols[0], float)
        values[f.name] = (
            np.broadcast_to(v, (n, *v.shape[1:])).copy() if v.ndim else np.full(n, float(v))
        )
    footpad = np.asarray(columns.get("run.footpad", np.full(n, cfg.run.footpad)))
    for key, ratio in columns.items():
        if key.startswith(FOOTPAD_RATIO):
            here = footpad == key[len(FOOTPAD_RATIO) :]
            values["pullout_ratio"][here] = np.asarray(ratio, float)[here]
    return RunParams(**values)


def is_traced_per_point(cfg: Config, key: str, values) -> bool:
    """Whether axis ``key`` over ``values`` can vary per point with one model.

    It must feed a RunParams field and leave the MJCF as it is (``water.gravity`` and
    ``water.radius`` feed both: they are model axes, stacked).
    """
    if not _is_source(key):
        return False
    base = build_mjcf(cfg)
    probes = {repr(v): v for v in (values[0], values[-1])}.values()
    return all(build_mjcf(with_overrides(cfg, {key: v}, keep_sweep=False)) == base for v in probes)
