"""wr_jax: JAX/MJX parameter sweeps of a basilisk-lizard-inspired water-running robot.

The public names are loaded on first use (PEP 562), so ``import wr_jax.config`` and the
command line's ``--help`` and config errors do not wait for JAX and MuJoCo to import.
"""

import os
import sys
from importlib import import_module

if sys.platform.startswith("linux") and "mujoco" not in sys.modules:
    # MuJoCo chooses its OpenGL backend when first imported; EGL renders offscreen without a
    # display (Mesa on a CPU, the driver on a GPU).  A user's own MUJOCO_GL wins.
    os.environ.setdefault("MUJOCO_GL", "egl")

# One JAX device per CPU core, set before JAX starts its CPU backend (wr_jax.engine.devices).
import_module(".engine.devices", __name__).apply()

_PUBLIC = {
    "Config": ("config", "Config"),
    "ConfigError": ("config", "ConfigError"),
    "load_config": ("config", "load"),
    "grid_search": ("studies.search", "grid_search"),
    "foot_wrench": ("physics.water", "foot_wrench"),
    "foot_wrench_numpy": ("physics.water", "foot_wrench_numpy"),
    "render": ("output.film", "render"),
}
__all__ = list(_PUBLIC)


def __getattr__(name: str):
    if name not in _PUBLIC:
        raise AttributeError(f"module 'wr_jax' has no attribute {name!r}")
    module, attr = _PUBLIC[name]
    return getattr(import_module(f".{module}", __name__), attr)


def __dir__():
    return sorted(__all__)
