"""Shared fixtures: small, fast configurations and one compiled tiny sweep."""

from __future__ import annotations

import os
import tempfile

# Two CPU devices on every machine (CI's count): chunk counts the tests name are then the same
# everywhere (a call is a block on each device; wr_jax.engine.chunking).
os.environ.setdefault("WR_JAX_CPU_DEVICES", "2")

import jax  # noqa: E402  (after the device count)
import pytest
from hypothesis import settings

from wr_jax import config
from wr_jax.config import grid
from wr_jax.engine import runner

# Compiled programs are cached for the whole test session (subprocesses inherit it) in a fresh
# directory: fast, and nothing is written into the user's own cache.
os.environ.setdefault("WR_JAX_CACHE_DIR", tempfile.mkdtemp(prefix="wr_jax_test_cache_"))
# Measured rates (--dry-run's estimate) likewise go to a file of the session, not the user's.
os.environ.setdefault(
    "WR_JAX_RATES", os.path.join(tempfile.mkdtemp(prefix="wr_jax_test_rates_"), "rates.json")
)

# Under CI the property tests draw the same examples every run (a red CI is then reproducible).
settings.register_profile("ci", derandomize=True, print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "default")

# Short windows keep each simulation ~0.25 s of model time; the physics is the default's.  Calls
# of 4 a device keep small grids from padding to the platform's block (the default's numbers:
# tests/engine/test_invariance.py).
FAST = {"sim": {"warmup_cycles": 0.5, "average_cycles": 1, "block": 4}}


def fast_config(**sections) -> config.Config:
    data = {k: dict(v) for k, v in FAST.items()}
    for k, v in sections.items():
        data.setdefault(k, {})
        if isinstance(v, dict):
            data[k].update(v)
        else:
            data[k] = v
    return config.from_dict(data)


@pytest.fixture
def x64():
    """64-bit JAX for one test (a context: nothing global is flipped)."""
    with jax.enable_x64(True):
        yield


@pytest.fixture(scope="session")
def tiny_sweep():
    """A 2 x 2 x 2 grid (frequency x height x footpad) run through the engine once."""
    cfg = fast_config(
        sweep={"frequency": [7.0, 12.0], "height": [0.04, 0.06], "footpad": ["rigid", "compliant"]}
    )
    ax = grid.axes(cfg)
    flat, info = runner.run(cfg, ax, quiet=True)
    return cfg, ax, flat, info
