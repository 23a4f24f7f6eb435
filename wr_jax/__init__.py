"""wr_jax: JAX/MJX parameter sweeps of a basilisk-lizard-inspired water-running robot."""

from .config import Config, ConfigError
from .config import load as load_config
from .search import grid_search
from .water import foot_wrench

__all__ = ["Config", "ConfigError", "load_config", "grid_search", "foot_wrench"]
