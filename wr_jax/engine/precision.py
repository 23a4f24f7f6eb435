"""The config's numeric precision: the dtype of a run's arrays and the context JAX traces it in."""

from __future__ import annotations

import contextlib

import jax
import jax.numpy as jnp

from wr_jax.config import Config


def dtype_of(cfg: Config):
    return jnp.float64 if cfg.sim.precision == "float64" else jnp.float32


@contextlib.contextmanager
def precision(cfg: Config):
    """A context in which JAX traces and computes at the config's precision: float64 needs x64 on
    (only there), and float32 matrix products at ``sim.matmul_precision`` (a GPU's default is
    TF32)."""
    with (
        jax.enable_x64(cfg.sim.precision == "float64"),
        jax.default_matmul_precision(cfg.sim.matmul_precision),
    ):
        yield
