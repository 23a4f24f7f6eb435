"""Trajectories of a few runs, for figures and films (not the sweep path: nothing is reduced)."""

from __future__ import annotations

from dataclasses import dataclass

import jax
import mujoco
import numpy as np

from wr_jax import config as config_mod
from wr_jax import experiments
from wr_jax.backends import mjwarp
from wr_jax.backends.rollout import track
from wr_jax.config import Config
from wr_jax.engine import programs
from wr_jax.engine.batch import cast
from wr_jax.engine.groups import optimization
from wr_jax.engine.precision import dtype_of, precision
from wr_jax.physics.model import Layout, compile_model
from wr_jax.physics.params import run_params, static_of
from wr_jax.physics.signals import StepOut


@dataclass(frozen=True)
class Track:
    """One run recorded every ``every`` steps: what a film or a gait figure is drawn from."""

    cfg: Config  # the point's own config (the case applied)
    model: mujoco.MjModel  # the compiled model it ran on
    layout: Layout
    time: np.ndarray  # (n,) s
    qpos: np.ndarray  # (n, nq)
    qvel: np.ndarray  # (n, nv)
    out: StepOut  # numpy leaves with a leading (n,) axis
    surface_z: float  # world z of the undisturbed free surface (m)

    @property
    def n_finite(self) -> int:
        """Frames before the first non-finite state (all of them for a run that did not diverge)."""
        bad = ~np.isfinite(self.qpos).all(axis=1)
        return int(np.argmax(bad)) if bad.any() else len(self.time)


def point_config(cfg: Config, case: dict, where: str = "case") -> Config:
    """``cfg`` at one point: ``case`` sets sweepable keys by axis name or dotted key."""
    try:
        return config_mod.with_overrides(cfg, dict(case), keep_sweep=False)
    except config_mod.ConfigError as err:
        raise config_mod.ConfigError(f"{where}: {err}") from None


def horizon(cfg: Config) -> float:
    """The simulated time (s) the point's experiment runs for at most."""
    return float(experiments.get(cfg.experiment).horizon(run_params(cfg))[0])


def _program(c: Config, n_frames: int, every: int):
    """(compiled trajectory program, its model, its params, the MuJoCo model, layout, compiled
    now?) of point ``c`` (the program layer's: compiled once per shape in a process, exported to
    the compile cache)."""
    dtype = dtype_of(c)
    mj, lay = compile_model(c)
    # Cast on the host (batch.cast), then put on the first device once.
    model = cast(mjwarp.device_model(mj, lay, c.backend), dtype)
    point = jax.tree.map(lambda x: np.asarray(x[0], dtype), run_params(c))
    m, p = jax.device_put((model, point), jax.local_devices()[0])
    static = static_of(c, lay)
    program, fresh = programs.function(
        "track",
        static,
        lambda m, p: track(m, p, static, n_frames, every),
        (m, p),
        extra=(n_frames, every),
        optimize=optimization(c, n_frames * every),
    )
    return program, m, p, mj, lay, fresh


def compile_record(c: Config, n_frames: int, every: int = 1) -> int:
    """Compile ``record``'s program for point ``c`` ahead of the call (``search.compile_ahead``);
    1 if it was compiled now, 0 if this process had it."""
    with precision(c):
        return int(_program(c, n_frames, every)[-1])


def record(c: Config, n_frames: int, every: int = 1) -> Track:
    """Simulate the point ``c`` with the sweep's step for ``n_frames`` x ``every`` steps."""
    with precision(c):
        program, m, p, mj, lay, _ = _program(c, n_frames, every)
        qpos, qvel, out = jax.device_get(program(m, p))
    surface = -c.run.height if lay.torso_z_dof < 0 else 0.0  # the fixed torso sits at the origin
    time = np.arange(n_frames) * every * c.sim.timestep
    return Track(
        c,
        mj,
        lay,
        time,
        np.asarray(qpos, np.float64),
        np.asarray(qvel, np.float64),
        jax.tree.map(np.asarray, out),
        surface,
    )


def runs_of(cfg: Config, cases: list[dict]) -> tuple[list[Config], int]:
    """The points of ``trajectories``' cases, and the steps each runs (the longest horizon's)."""
    runs = [
        point_config(cfg, case, f"{cfg.experiment}.trajectories[{i}]")
        for i, case in enumerate(cases)
    ]
    return runs, int(np.ceil(max(horizon(c) for c in runs) / cfg.sim.timestep))


def trajectories(cfg: Config, cases: list[dict]) -> dict[str, np.ndarray]:
    """Per-step COM height, roll and pitch angles and total lift of a few runs.

    Each case sets any sweepable keys (``frequency``, ``height``, ``robot.inertia.roll`` ...);
    the rest come from ``cfg``.  Arrays have shape (n_cases, n_steps), with the time axis.
    """
    runs, n_steps = runs_of(cfg, cases)
    tracks = [record(c, n_steps) for c in runs]
    return {
        "time": np.arange(n_steps) * cfg.sim.timestep,
        "height": np.stack([t.out.height for t in tracks]),
        "roll": np.stack([t.out.roll_angle for t in tracks]),
        "pitch": np.stack([t.out.pitch_angle for t in tracks]),
        "lift": np.stack([t.out.pad_force[..., 2].sum(-1) for t in tracks]),
        "label": np.array([", ".join(f"{k} {v}" for k, v in case.items()) for case in cases]),
    }
