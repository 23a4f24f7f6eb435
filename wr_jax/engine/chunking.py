"""How many simulations a chunk holds: the platform's best batch, capped by a memory budget.

A chunk is the unit of work everywhere: one compiled batch, sharded over the local devices,
saved to the store when it finishes, and the share one process takes in a multi-host run.
"""

from __future__ import annotations

import math
import os

import jax
import jax.numpy as jnp
import numpy as np

from wr_jax.backends._mjx import mjx
from wr_jax.config import Config
from wr_jax.engine import rates

DEFAULT_CHUNK = {"cpu": 256, "gpu": 32768, "tpu": 8192}
# A simulation's working memory as a multiple of its mjx.Data: the compiled lift-map batch
# needed 1.4x (XLA's memory_analysis on the 2-core CPU, tests/engine/test_scale.py checks <= this).
DATA_FACTOR = 4.0


def chunk_size(cfg: Config) -> int:
    """Largest batch the platform runs well: the config's, or a per-platform default.

    On the 2-core CPU, batches of >= 512 were seen to stall (benchmarks/README.md); 256 gave the
    best throughput measured there.  On an H200 throughput grows to ~32k and then flattens
    (benchmarks/README.md).
    """
    if cfg.sim.chunk_size != "auto":
        return int(cfg.sim.chunk_size)
    return DEFAULT_CHUNK.get(jax.default_backend(), 128)


def memory_budget(cfg: Config) -> int:
    """Bytes one chunk's simulations may use over all local devices.

    'auto': half of each accelerator's memory (XLA keeps the rest for itself and for the
    compiled program), or a quarter of the host's RAM on a CPU, where the host runs everything.
    """
    if cfg.sim.memory_budget_mb != "auto":
        return int(cfg.sim.memory_budget_mb * 2**20)
    devices = jax.local_devices()
    limits = [(d.memory_stats() or {}).get("bytes_limit") for d in devices if d.platform != "cpu"]
    if limits and all(limits):
        return sum(int(b) for b in limits if b) // 2
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 4


def sim_bytes(model: mjx.Model, dtype, data: mjx.Data | None = None) -> int:
    """Estimated working memory of one simulation (DATA_FACTOR x its mjx.Data: MJX's own, or
    ``data``)."""
    data = mjx.make_data(model, device=jax.local_devices()[0]) if data is None else data
    itemsize = np.dtype(dtype).itemsize
    return int(
        DATA_FACTOR
        * sum(
            x.size * (itemsize if jnp.issubdtype(x.dtype, jnp.floating) else x.itemsize)
            for x in jax.tree_util.tree_leaves(data)
        )
    )


def chunk_len(cfg: Config, n_points: int, per_sim: int, steps_per_point: float = 0.0) -> int:
    """Batch length of a group: the platform's size, capped by the memory budget and by time.

    An explicit ``sim.chunk_size`` is kept even for a small grid (padded), so a point's result
    does not depend on how many others share its run.  'auto' splits the grid into equal chunks
    no larger than the platform's size, the budget and ``time_cap`` (270 points on CPU: 2 x 135,
    not 256 + 14 padded to 256).  Chunks are multiples of the local device count: a sharded
    batch splits evenly.
    """
    n_dev = jax.local_device_count()
    if cfg.sim.chunk_size != "auto":
        return math.ceil(chunk_size(cfg) / n_dev) * n_dev
    cap = max(
        n_dev,
        min(chunk_size(cfg), memory_budget(cfg) // max(per_sim, 1), time_cap(cfg, steps_per_point)),
    )
    size = math.ceil(n_points / math.ceil(n_points / cap))
    return math.ceil(size / n_dev) * n_dev


def time_cap(cfg: Config, steps_per_point: float) -> int:
    """Most simulations of ``steps_per_point`` steps a chunk may hold to last about
    ``sim.chunk_seconds`` at the rate last measured on this machine (``rates``; its conservative
    default before any run): an interrupted run then loses at most that much work.

    Off (no cap) under ``jax.distributed``, where every process must chunk alike and each
    measures its own rate.
    """
    if cfg.sim.chunk_seconds == "off" or steps_per_point <= 0 or jax.process_count() > 1:
        return 2**62
    dev = jax.local_devices()[0]
    rate = rates.lookup(jax.default_backend(), dev.device_kind, chunk_size(cfg), cfg.backend)[0]
    return max(1, int(cfg.sim.chunk_seconds * rate / steps_per_point))
