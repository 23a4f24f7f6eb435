"""The experiments: what a simulation measures, and everything else the package asks about it.

An experiment is one ``Experiment`` object, declared in its own module and registered here.
It holds the statistics protocol, run inside the loop (no trajectories):

- ``variables``: result name -> (units, description), in dataset order;
- ``outcomes``: outcome code -> name, or ``None`` when the experiment has no outcome classes;
- ``init(dtype) -> Stats``: the running statistics at t = 0 (a NamedTuple of arrays);
- ``update(stats, out, t, dt, params, state_ok) -> Stats``: fold the step [t, t + dt), ``out``
  being the step's ``physics.signals.StepOut``;
- ``done(stats, t, params)``: whether the run may stop (the loop also stops when non-finite);
- ``horizon(params)``: the longest simulated time (s) a run needs (numpy in, numpy out);
- ``finalize(stats, params) -> dict``: the results, with ``valid`` and ``reason`` from
  :mod:`.common` (the same validity rule everywhere);
- ``model_values(mj) -> dict`` (optional): numbers of each point's compiled MuJoCo model
  recorded beside its results (the roll experiment's assembled roll inertia);

and what the layers above read from it: the torso joints it frees (``joints``, for the MJCF),
the config section of its free-body settings (``settings``), its figures (by the name of the
``output.plots`` function that draws each), the explorer's default views, its films'
slow-motion factor, the statistics it differentiates (and how from a run's results), its
end-of-run summary and whether the roll boundary study follows its sweep.  Adding an experiment is
its module and one line in ``BUILTIN`` (``register`` does the same at run time:
tests/experiments/test_experiments.py adds one that way). The config checks of an experiment stay in
the schema (config/schema.py): a check declared here would import JAX to validate a YAML file.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import import_module
from typing import Any

# (name, MJCF type, axis) of a torso joint.  A hinge about +y turns the nose down for a positive
# angle: pitch (nose up) is minus the coordinate.
TORSO_Z = ("torso_z", "slide", "0 0 1")
TORSO_X = ("torso_x", "slide", "1 0 0")
TORSO_ROLL = ("torso_roll", "hinge", "1 0 0")
TORSO_PITCH = ("torso_pitch", "hinge", "0 1 0")


@dataclass(frozen=True)
class Figure:
    """A figure of a dataset: its file name, the ``wr_jax.output.plots`` function that draws it,
    and the dims or variables the dataset must have for it (``derivatives``: any derivative)."""

    file: str
    plot: str
    needs: frozenset[str] = frozenset()


@dataclass(frozen=True)
class Experiment:
    name: str
    variables: dict[str, tuple[str, str]]
    outcomes: dict[int, str] | None
    init: Callable
    update: Callable
    done: Callable
    horizon: Callable
    finalize: Callable
    model_values: Callable | None = None
    joints: tuple[tuple[str, str, str], ...] = ()  # the torso's joints; () welds it (fixed base)
    settings: str | None = None  # config section of its free body ("vertical", "roll", "pitch")
    figures: tuple[Figure, ...] = ()
    trajectory_figure: Figure | None = None  # drawn from the settings' ``trajectories`` runs
    views: tuple[str, str, str, str, str] | None = None  # explorer: curve var, x; map var, x, y
    slow: float = 4.0  # films play this many times slower than simulated time
    derivatives: dict[str, tuple[str, str]] = field(
        default_factory=dict
    )  # statistic -> units, desc
    derivative_values: Callable | None = None  # a run's results -> those statistics (traced)
    derivative_run: Callable = lambda params: params  # RunParams -> those of a derivative's run
    summary: Callable[[Any], list[str]] | None = None  # Dataset -> the end-of-run summary lines
    # Its full-model sweep is followed by the fixed-base run behind f_max and the pendulum
    # boundary (studies.roll_boundary), merged into its dataset.
    roll_boundary: bool = False


def declare(module: dict[str, Any], **what: Any) -> Experiment:
    """An experiment whose statistics protocol is its module's names (``VARIABLES``, ``OUTCOMES``,
    ``init``, ``update``, ``done``, ``horizon``, ``finalize``, optionally ``model_values``):
    ``FIXED = declare(globals(), name="fixed", figures=...)``."""
    protocol = {k: module[k] for k in ("init", "update", "done", "horizon", "finalize")}
    return Experiment(
        variables=module["VARIABLES"],
        outcomes=module["OUTCOMES"],
        model_values=module.get("model_values"),
        **protocol,
        **what,
    )


# The shipped experiments: name -> (module of this package, its Experiment).  Their modules are
# imported on first use (they import JAX), so the config schema can name them without JAX.
BUILTIN = {
    "fixed": ("fixed", "FIXED"),
    "vertical": ("vertical", "VERTICAL"),
    "roll": ("roll", "ROLL"),
    "pitch": ("pitch", "PITCH"),
    "free": ("pitch", "FREE"),
}
REGISTRY: dict[str, Experiment] = {}  # the ones in use, and those added by ``register``


def register(experiment: Experiment) -> None:
    """Add (or replace) an experiment: from now on ``experiment: <name>`` runs it."""
    REGISTRY[experiment.name] = experiment


def get(name: str) -> Experiment:
    """The experiment of ``name`` (config ``experiment:``)."""
    if name not in REGISTRY:
        module, attr = BUILTIN[name]
        REGISTRY[name] = getattr(import_module(f"wr_jax.experiments.{module}"), attr)
    return REGISTRY[name]


def names() -> list[str]:
    """Every experiment a config may name: the shipped ones, then those registered."""
    return [*BUILTIN, *(n for n in REGISTRY if n not in BUILTIN)]
