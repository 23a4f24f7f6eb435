"""Shared fixtures: small, fast configurations and one compiled tiny sweep."""

from __future__ import annotations

import pytest

from wr_jax import config, engine, grid

# Short windows keep each simulation ~0.25 s of model time; the physics is the default's.
FAST = {"sim": {"warmup_cycles": 0.5, "average_cycles": 1}}


def fast_config(**sections) -> config.Config:
    data = {k: dict(v) for k, v in FAST.items()}
    for k, v in sections.items():
        data.setdefault(k, {})
        if isinstance(v, dict):
            data[k].update(v)
        else:
            data[k] = v
    return config.from_dict(data)


@pytest.fixture(scope="session")
def tiny_sweep():
    """A 2 x 2 x 2 grid (frequency x height x footpad) run through the engine once."""
    cfg = fast_config(sweep={"frequency": [7.0, 12.0], "height": [0.04, 0.06], "footpad": ["rigid", "compliant"]})
    ax = grid.axes(cfg)
    flat, info = engine.run(cfg, ax, quiet=True)
    return cfg, ax, flat, info
