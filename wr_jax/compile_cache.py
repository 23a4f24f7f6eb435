"""JAX's persistent compilation cache, on by default: a program compiled once is read back later.

Where it lives (first that applies): ``sim.compile_cache`` when it is a path or ``off``; the
environment variable ``WR_JAX_CACHE_DIR`` (a path, or ``off``); else the per-user cache
directory ``$XDG_CACHE_HOME/wr_jax/jax`` (``~/.cache/wr_jax/jax``).  A cached program is the
same XLA executable, so results are bit-identical with and without it.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import jax
from jax.experimental.compilation_cache import compilation_cache

ENV = "WR_JAX_CACHE_DIR"
# A size limit turns on JAX's LRU eviction and, with it, its file lock (the filelock package):
# processes of one sweep that compile the same program then never read a half-written entry.
MAX_BYTES = 2 * 2**30
_ACTIVE: dict = {}


def cache_dir(setting: str = "auto") -> Path | None:
    """The cache directory a ``sim.compile_cache`` setting resolves to (None: off)."""
    if setting == "off":
        return None
    if setting != "auto":
        return Path(setting).expanduser()
    env = os.environ.get(ENV, "").strip()
    if env:
        return None if env == "off" else Path(env).expanduser()
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "wr_jax" / "jax"


def configure(setting: str = "auto") -> Path | None:
    """Point JAX's persistent cache at the setting's directory (or switch it off); the directory."""
    where = cache_dir(setting)
    if where is not None:
        try:
            where.mkdir(parents=True, exist_ok=True)
        except OSError as err:  # a read-only home must not stop a run: compile without the cache
            print(f"wr_jax: compilation cache off: cannot create {str(where)!r} ({err.strerror})", file=sys.stderr)
            where = None
    if _ACTIVE.get("dir", "unset") == where:
        return where
    if _ACTIVE:  # JAX reads the settings once; a new directory needs a fresh cache object
        compilation_cache.reset_cache()
    jax.config.update("jax_enable_compilation_cache", where is not None)
    jax.config.update("jax_compilation_cache_dir", str(where) if where is not None else None)
    # Cache every program that took noticeable time (ours take ~10 s; tiny helpers are not worth a file).
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.2)
    jax.config.update("jax_compilation_cache_max_size", MAX_BYTES)
    _ACTIVE["dir"] = where
    return where
