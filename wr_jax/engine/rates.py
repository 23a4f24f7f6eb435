"""Measured simulation rates per machine, for ``--dry-run``'s time estimate.

Every run of the engine that simulated for a noticeable time records its rate and compile time
under this machine's key (platform, device kind, CPU count) and the width of its program's calls
(rounded down to a power of two: throughput depends on the width, not on the chunk).  The rate is
in *lane-steps* a second: every simulation a call steps, its padding included, so a small run
(a few points padded to a whole call) measures the program's speed, not its padding.
``--dry-run`` then estimates the lane-steps of the plan from the nearest recorded width, and says
where the rate came from (and when it is another width's); with nothing recorded it falls back
to ``DEFAULT`` and says so.  The file is ``$XDG_CACHE_HOME/wr_jax/rates.json``
(``~/.cache/wr_jax/rates.json``); ``WR_JAX_RATES`` names another file, or ``off``.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

ENV = "WR_JAX_RATES"
# The 2-core CPU's figures before any run was measured (benchmarks/README.md): a conservative guess.
DEFAULT = {"env_steps_per_s": 25_000.0, "compile_s": 20.0}
MIN_RUN_S = 0.5  # shorter runs are mostly overhead: not a rate worth keeping


def path() -> Path | None:
    env = os.environ.get(ENV, "").strip()
    if env:
        return None if env == "off" else Path(env).expanduser()
    return (
        Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "wr_jax" / "rates.json"
    )


def machine(platform: str, device_kind: str, backend: str = "exact") -> str:
    """The key of a machine and backend (each backend has its own rate).  Every key names its
    backend: the key without one held the soft-loop engine's rates when it was the default (before
    the exact engine), which must not estimate the exact engine's runs."""
    return f"{platform}/{device_kind}/{os.cpu_count()} cpus/{backend}"


def _bucket(chunk: int) -> int:
    return 1 << max(int(chunk).bit_length() - 1, 0)


def _load(p: Path) -> dict:
    try:
        return json.loads(p.read_text())
    except (OSError, ValueError):
        return {}


def record(
    platform: str,
    device_kind: str,
    chunk_size: int,
    env_steps_per_s: float,
    compile_s: float | None,
    run_s: float,
    backend: str = "exact",
    cold: bool = False,
) -> None:
    """Keep this run's rate (and its compile time, when it compiled) for the machine and chunk size.

    ``cold``: the compile traced its program (none in the compile cache); its time is kept apart
    (``cold_compile_s``), since a warm compile reads the cache and takes a fraction of it."""
    p = path()
    if p is None or run_s < MIN_RUN_S or not env_steps_per_s > 0:
        return
    data = _load(p)
    entry = data.setdefault(machine(platform, device_kind, backend), {})
    entry[str(_bucket(chunk_size))] = {
        "env_steps_per_s": env_steps_per_s,
        "date": time.strftime("%Y-%m-%d"),
    }
    if compile_s:
        entry["cold_compile_s" if cold else "compile_s"] = compile_s
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(data, indent=1))
        os.replace(tmp, p)
    except OSError:  # a read-only home: no calibration, the run itself is unaffected
        pass


def lookup(
    platform: str, device_kind: str, chunk_size: int, backend: str = "exact"
) -> tuple[float, float, str]:
    """(env-steps/s, compile s, where they come from) for a run of ``chunk_size`` on this
    machine."""
    p = path()
    entry = _load(p).get(machine(platform, device_kind, backend), {}) if p is not None else {}
    sizes = sorted(int(k) for k in entry if k.isdigit())
    if not sizes:
        return (
            DEFAULT["env_steps_per_s"],
            DEFAULT["compile_s"],
            f"no run measured on this machine yet: the defaults {DEFAULT['env_steps_per_s']:,.0f} "
            "env-steps/s "
            f"and {DEFAULT['compile_s']:.0f} s a compile",
        )
    want = _bucket(chunk_size)
    near = max((s for s in sizes if s <= want), default=sizes[0])
    rate = entry[str(near)]
    compile_s = entry.get("compile_s", DEFAULT["compile_s"])
    other = (
        f" (extrapolated: no run at width {want} measured, {near} is the nearest; the rate "
        f"changes with the width, x{want / near:.3g} here)"
        if near != want
        else ""
    )
    return (
        rate["env_steps_per_s"],
        compile_s,
        f"measured here at call width {near} on {rate['date']}: {rate['env_steps_per_s']:,.0f} "
        f"lane-steps/s, {compile_s:.1f} s a compile{other}",
    )


def cold_compile(platform: str, device_kind: str, backend: str = "exact") -> tuple[float, str]:
    """(seconds, where from) of a compile with nothing in the cache on this machine: the last one
    measured, else ``DEFAULT``'s."""
    p = path()
    entry = _load(p).get(machine(platform, device_kind, backend), {}) if p is not None else {}
    if "cold_compile_s" in entry:
        return entry[
            "cold_compile_s"
        ], f"{entry['cold_compile_s']:.1f} s, the last cold compile measured here"
    return DEFAULT["compile_s"], f"{DEFAULT['compile_s']:.0f} s, no cold compile measured here yet"
