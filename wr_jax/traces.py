"""Per-step trajectories of a few runs, for figures (not the sweep path: nothing is reduced)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from . import config as config_mod
from . import experiments
from ._mjx import mjx
from .batch import cast
from .config import Config
from .engine import dtype_of, precision
from .model import compile_model
from .params import run_params, static_of
from .rollout import trajectory

_TRAJECTORY: dict = {}


def trajectories(cfg: Config, cases: list[dict]) -> dict[str, np.ndarray]:
    """Per-step COM height, roll angle and total lift of a few runs.

    Each case sets any sweepable keys (``frequency``, ``height``, ``robot.inertia.roll`` ...);
    the rest come from ``cfg``.  Arrays have shape (n_cases, n_steps), with the time axis.
    """
    runs = []
    for i, case in enumerate(cases):
        try:
            runs.append(config_mod.with_overrides(cfg, dict(case), keep_sweep=False))
        except config_mod.ConfigError as err:
            raise config_mod.ConfigError(f"{cfg.experiment}.trajectories[{i}]: {err}") from None
    horizon = max(float(experiments.get(c.experiment).horizon(run_params(c))[0]) for c in runs)
    n_steps = int(np.ceil(horizon / cfg.sim.timestep))
    height, roll, lift = [], [], []
    with precision(cfg):
        dtype = dtype_of(cfg)
        for c in runs:
            mj, lay = compile_model(c)
            m = cast(mjx.put_model(mj, device=jax.local_devices()[0]), dtype)
            static = static_of(c, lay)
            p = jax.tree.map(lambda x: jnp.asarray(x[0], dtype), run_params(c))
            key = (static, n_steps, str(dtype))
            if key not in _TRAJECTORY:
                _TRAJECTORY[key] = jax.jit(lambda m, p, static=static: trajectory(m, p, static, n_steps))
            out = _TRAJECTORY[key](m, p)
            height.append(np.asarray(out.height))
            roll.append(np.asarray(out.roll_angle))
            lift.append(np.asarray(out.pad_force[..., 2].sum(-1)))
    return {
        "time": np.arange(n_steps) * cfg.sim.timestep,
        "height": np.stack(height),
        "roll": np.stack(roll),
        "lift": np.stack(lift),
        "label": np.array([", ".join(f"{k} {v}" for k, v in case.items()) for case in cases]),
    }
