"""wr_jax: JAX/MJX parameter sweeps of a basilisk-lizard-inspired water-running robot."""

import contextlib
import io

# mujoco.mjx prints "Failed to import warp: ..." to stdout when the optional MuJoCo Warp is
# absent; that is not ours to report (wr_jax does not use it), and stdout carries our results.
with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx  # noqa: F401

from .config import Config, ConfigError
from .config import load as load_config
from .search import grid_search
from .water import foot_wrench

__all__ = ["Config", "ConfigError", "load_config", "grid_search", "foot_wrench"]
