"""The experiments: what a simulation measures, reduced inside the loop (no trajectories).

Each experiment is a module with the same small protocol (names at module level):

- ``VARIABLES``: result name -> (units, description), in dataset order;
- ``OUTCOMES``: outcome code -> name, or ``None`` when the experiment has no outcome classes;
- ``init(dtype) -> Stats``: the running statistics at t = 0 (a NamedTuple of arrays);
- ``update(stats, out, t, dt, params, state_ok) -> Stats``: fold the step [t, t + dt), ``out``
  being the step's ``signals.StepOut``;
- ``done(stats, t, params)``: whether the run may stop (the loop also stops when non-finite);
- ``horizon(params)``: the longest simulated time (s) a run needs (numpy in, numpy out);
- ``finalize(stats, params) -> dict``: the results, with ``valid`` and ``reason`` from
  :mod:`.common` (the same validity rule everywhere);
- optionally ``model_values(mj) -> dict``: numbers of each point's compiled MuJoCo model
  recorded beside its results (the roll experiment's assembled roll inertia).

The torso joints an experiment frees are written in ``model.TORSO_JOINTS`` (the MJCF room).
"""

from __future__ import annotations

from types import ModuleType

from . import common, fixed, pitch, roll, vertical

# ``free`` is ``pitch`` with the surge slide as well (model.TORSO_JOINTS): the same statistics.
EXPERIMENTS: dict[str, ModuleType] = {"fixed": fixed, "vertical": vertical, "roll": roll, "pitch": pitch,
                                      "free": pitch}
REASONS = common.REASONS


def get(name: str) -> ModuleType:
    """The experiment module of ``name`` (config ``experiment:``)."""
    return EXPERIMENTS[name]
