"""How many simulations a chunk holds, and how many one call of its compiled program runs.

A chunk is the unit of work everywhere: saved to the store when it finishes, and one task of a
Dask cluster's run.  It runs as *blocks*: calls of one compiled program of a fixed
width (``block_size`` simulations on each local device), the last padded.  The width never follows
the chunk, so every point of every run, whatever its chunk, its place in it or the chunk plan of a
resumed run, goes through the same machine code and its numbers are the same to the bit (XLA
vectorises a batch by its width: a batch of another width rounds otherwise in float32).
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
# Simulations per device in one call.  On the 2-core CPU (two devices) a chunk of 256 ran at 218k,
# 242k, 277k and 299k env-steps/s in calls of 16, 32, 64 and 128 a device, against 285k for
# 1518d38's one batch of 256 (docs/scale.md): a call has a cost of its own (its segments, its
# transfers), so 64; a small study pads more (the lift map's 270 points: 384 simulated) but runs
# about as long as at 16 (288 at 218k).  On a GPU throughput grows to ~32k and then flattens.
DEFAULT_BLOCK = {"cpu": 64, "gpu": 32768, "tpu": 8192}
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


def call_width(cfg: Config, per_sim: int) -> int:
    """Simulations in one call of the compiled program: a block on each local device.

    The block is ``sim.block``, or (auto) the platform's (``DEFAULT_BLOCK``), made smaller only
    where the memory budget cannot hold a call of ``per_sim`` bytes a simulation (a call is what
    the devices hold at once).
    """
    n_dev = jax.local_device_count()
    if cfg.sim.block != "auto":
        return int(cfg.sim.block) * n_dev
    block = DEFAULT_BLOCK.get(jax.default_backend(), 128)
    return max(1, min(block, memory_budget(cfg) // max(per_sim * n_dev, 1))) * n_dev


def memory_budget(cfg: Config) -> int:
    """Bytes one call's simulations may use over all local devices.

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


def chunk_len(cfg: Config, n_points: int, width: int, steps_per_point: float = 0.0) -> int:
    """Chunk length of a group: a whole number of calls of ``width`` (``call_width``).

    An explicit ``sim.chunk_size`` is rounded up to whole calls.  'auto' splits the grid into
    equal chunks of whole calls no larger than the platform's size and ``time_cap``: 270 points
    on the 2-core CPU (calls of 128, chunks of at most 256) are chunks of 256 and 14, 384
    simulations in 3 calls.  A point's numbers depend on none of this (the call's width is fixed).
    """
    if cfg.sim.chunk_size != "auto":
        return math.ceil(chunk_size(cfg) / width) * width
    calls = max(1, min(chunk_size(cfg), time_cap(cfg, steps_per_point, width)) // width)
    size = math.ceil(n_points / math.ceil(n_points / (calls * width)))
    return math.ceil(size / width) * width


def time_cap(cfg: Config, steps_per_point: float, width: int) -> int:
    """Most simulations of ``steps_per_point`` steps a chunk may hold to last about
    ``sim.chunk_seconds`` at the rate last measured on this machine (``rates``; its conservative
    default before any run): an interrupted run then loses at most that much work.  On a Dask
    cluster the client's own rate decides (the workers' may differ: a chunk is then shorter or
    longer than asked, its numbers the same).
    """
    if cfg.sim.chunk_seconds == "off" or steps_per_point <= 0:
        return 2**62
    dev = jax.local_devices()[0]
    rate = rates.lookup(jax.default_backend(), dev.device_kind, width, cfg.backend)[0]
    return max(1, int(cfg.sim.chunk_seconds * rate / steps_per_point))
