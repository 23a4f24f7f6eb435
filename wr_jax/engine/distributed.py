"""Many hosts: JAX's own distributed runtime, set up from flags or the environment.

Every process runs the same command; ``jax.distributed.initialize`` connects them through the
coordinator (process 0's ``host:port``).  The engine then gives each process every P-th
chunk, and the chunks meet in the shared output directory (``wr_jax.engine.store``).

Where the three numbers come from, first found wins:

- flags ``--coordinator HOST:PORT --num-processes P --process-id I``;
- the environment: ``JAX_COORDINATOR_ADDRESS`` (read by JAX itself), ``JAX_NUM_PROCESSES`` and
  ``JAX_PROCESS_ID`` (read here, named after it);
- with ``--cluster``, JAX's cluster detection (SLURM, Open MPI, Kubernetes ...) fills in
  whatever is still unset.

With none of them the run is a single process and nothing is initialised.
"""

from __future__ import annotations

import os

from wr_jax.config import ConfigError


def _env_int(name: str) -> int | None:
    raw = os.environ.get(name)
    if raw is None:
        return None
    try:
        return int(raw)
    except ValueError:
        raise ConfigError(f"environment {name}={raw!r}: expected a whole number") from None


def settings(
    coordinator: str | None = None,
    num_processes: int | None = None,
    process_id: int | None = None,
    cluster: bool = False,
) -> dict | None:
    """Keyword arguments for ``jax.distributed.initialize``, or None for a single process: the
    flags' values where given, else the environment's (messages name the flags)."""
    coordinator = coordinator or os.environ.get("JAX_COORDINATOR_ADDRESS")
    num = num_processes if num_processes is not None else _env_int("JAX_NUM_PROCESSES")
    pid = process_id if process_id is not None else _env_int("JAX_PROCESS_ID")
    given = {"--coordinator": coordinator, "--num-processes": num, "--process-id": pid}
    if not cluster:
        if all(v is None for v in given.values()) or num == 1:
            return None
        missing = [k for k, v in given.items() if v is None]
        if missing:
            raise ConfigError(
                f"{', '.join(missing)}: required for a run over several processes "
                f"(or pass --cluster to detect them from SLURM / Open MPI)"
            )
    if num is not None and num < 1:
        raise ConfigError(f"--num-processes {num}: must be at least 1")
    if pid is not None and num is not None and not 0 <= pid < num:
        raise ConfigError(f"--process-id {pid}: must be in 0..{num - 1} for --num-processes {num}")
    if coordinator is not None:
        host, _, port = coordinator.rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ConfigError(
                f"--coordinator {coordinator!r}: expected HOST:PORT, e.g. node0:12355"
            )
    return {"coordinator_address": coordinator, "num_processes": num, "process_id": pid}


def initialize(kwargs: dict) -> None:
    """Join the run ``settings`` described (before JAX touches a device)."""
    import jax  # here, not at the top: the CLI checks its flags before JAX is imported

    jax.distributed.initialize(**kwargs)
