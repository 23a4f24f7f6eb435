"""How many devices JAX makes of the host CPU: one per core, at least two (``WR_JAX_CPU_DEVICES``).

XLA runs one program on one CPU device with its own intra-op threads; split over one device
per core (a 1-D mesh over the batch, ``batch._shardings``), each device runs its share of the
batch in a thread of its own.  On this 2-core CPU that ran the MJX batch 1.66x faster
(``python -m benchmarks.cpu_devices``, best of two rounds; benchmarks/README.md).

Every device runs the same per-device program (XLA's partition of the batch program, a block of
``sim.block`` simulations each), so results are bit-identical over 2, 3, 4 ... devices
(tests/engine/test_invariance.py).  One device runs the unpartitioned program, which XLA fuses
otherwise: its results differ at float32 rounding.  So ``auto`` makes at least two devices, even
of one core (two device threads then share it), and ``1`` is a setting for benchmarks.

The count must be known before JAX starts its CPU backend, so it is set through ``XLA_FLAGS``
when ``wr_jax`` is imported, which imports no JAX.  ``WR_JAX_CPU_DEVICES``: ``auto`` (default:
the cores this process may run on, at least 2) or a whole number (``1``: XLA's own threading on
one device).  A device count already in ``XLA_FLAGS`` wins, and a process whose JAX computed
before ``wr_jax`` was imported keeps the devices it started with.  No effect on an accelerator:
the count applies to the CPU platform only.
"""

from __future__ import annotations

import os

ENV = "WR_JAX_CPU_DEVICES"
FLAG = "--xla_force_host_platform_device_count"


def wanted(raw: str | None = None) -> int | None:
    """The device count ``WR_JAX_CPU_DEVICES`` asks for (None: not a valid setting)."""
    raw = (os.environ.get(ENV, "") if raw is None else raw).strip().lower() or "auto"
    if raw == "auto":  # at least two: the partitioned program's numbers on any machine
        return max(
            2,
            len(os.sched_getaffinity(0))
            if hasattr(os, "sched_getaffinity")
            else (os.cpu_count() or 1),
        )
    return int(raw) if raw.isdigit() and int(raw) >= 1 else None


def apply() -> None:
    """Put the device count into ``XLA_FLAGS`` unless it holds one already (or the setting is bad:
    ``check`` reports that when a run starts)."""
    flags = os.environ.get("XLA_FLAGS", "")
    n = wanted()
    if n is not None and n > 1 and FLAG not in flags:
        os.environ["XLA_FLAGS"] = f"{flags} {FLAG}={n}".strip()


def check() -> None:
    """Raise ``ConfigError`` for a ``WR_JAX_CPU_DEVICES`` that is neither auto nor a whole number >=
    1."""
    if wanted() is None:
        from wr_jax.config import ConfigError

        raise ConfigError(
            f"environment {ENV}={os.environ.get(ENV)!r}: expected auto or a whole number >= 1"
        )
