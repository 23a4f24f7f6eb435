"""JAX's persistent compilation cache, on by default: a program compiled once is read back later.

Where it lives (first that applies): ``sim.compile_cache`` when it is a path or ``off``; the
environment variable ``WR_JAX_CACHE_DIR`` (a path, or ``off``); else the per-user cache
directory ``$XDG_CACHE_HOME/wr_jax/jax`` (``~/.cache/wr_jax/jax``).  A cached program is the
same XLA executable, so results are bit-identical with and without it.

JAX looks its cache up by the lowered program, so a warm run still traces and lowers the whole
rollout in Python first (~2-3 s of this CPU's 3 s).  Our programs (``engine.programs``: the
batch, derivative and trajectory programs) are therefore kept a step earlier as well: ``programs/``
beside JAX's entries holds each one's exported StableHLO (``jax.export``), under a digest of
everything that shapes it — the static settings, the argument shapes, the device, the precision, the
versions of jax, jaxlib and mujoco, and the source of this package (an edit to any module is a new
program).  A warm run reads it back and compiles it (JAX's cache: a file read) without tracing.
"""

from __future__ import annotations

import hashlib
import os
import sys
import threading
from pathlib import Path

import jax
import jaxlib
import mujoco
import numpy as np
from jax.experimental.compilation_cache import compilation_cache

from wr_jax.engine.store import code_hash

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
            print(
                f"wr_jax: compilation cache off: cannot create {str(where)!r} ({err.strerror})",
                file=sys.stderr,
            )
            where = None
    if _ACTIVE.get("dir", "unset") == where:
        return where
    if _ACTIVE:  # JAX reads the settings once; a new directory needs a fresh cache object
        compilation_cache.reset_cache()
    jax.config.update("jax_enable_compilation_cache", where is not None)
    jax.config.update("jax_compilation_cache_dir", str(where) if where is not None else None)
    # Cache every program that took noticeable time (ours take ~10 s; tiny helpers are not worth a
    # file).
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.2)
    jax.config.update("jax_compilation_cache_max_size", MAX_BYTES)
    _ACTIVE["dir"] = where
    return where


def _canonical(x) -> str:
    """A text for ``x`` that is the same in every process: pytree structures walked node by
    node, numpy arrays written whole (MJX keeps its static arrays in hashable wrappers whose
    repr is an address)."""
    if isinstance(x, jax.tree_util.PyTreeDef):
        if x.num_nodes == 1 and x.num_leaves <= 1:
            return "*" if x.num_leaves else repr(x)
        kind, data = x.node_data()
        children = ",".join(map(_canonical, x.children()))
        return f"{kind.__module__}.{kind.__qualname__}({_canonical(data)};{children})"
    if isinstance(getattr(x, "array", None), np.ndarray):
        x = x.array
    if isinstance(x, np.ndarray):
        return f"{x.dtype}{x.shape}{hashlib.sha256(np.ascontiguousarray(x).tobytes()).hexdigest()}"
    if isinstance(x, (tuple, list)):
        return "(" + ",".join(map(_canonical, x)) + ")"
    if isinstance(x, dict):
        return "{" + ",".join(f"{_canonical(k)}:{_canonical(v)}" for k, v in x.items()) + "}"
    return repr(x)


def exportable(static) -> bool:
    """Whether a program of ``static`` can go through ``jax.export`` (and so into the cache).
    Not MuJoCo Warp's (its FFI targets exist only in the process that registered them), nor the
    Pallas water kernel's: on a GPU it is a Triton custom call, which export's safety check
    refuses.  Those programs are jitted in each process instead."""
    return static.backend != "warp" and static.water_kernel != "pallas"


def program_key(*parts) -> str | None:
    """A file name for a program shaped by ``parts`` on this machine and code (None: no stable
    name, so the program is traced each time)."""
    dev = jax.local_devices()[0]
    ident = _canonical(
        (
            parts,
            jax.__version__,
            jaxlib.__version__,
            mujoco.__version__,
            dev.platform,
            dev.device_kind,
            jax.config.jax_enable_x64,  # type: ignore[attr-defined]  # a context flag
            code_hash(),
        )
    )
    if " at 0x" in ident:  # an object known only by its address: no name is the same tomorrow
        return None
    return hashlib.sha256(ident.encode()).hexdigest()[:40]


def _program_file(key: str | None) -> Path | None:
    where = _ACTIVE.get("dir")
    return None if where is None or key is None else where / "programs" / f"{key}.jaxexport"


def has_program(key: str | None) -> bool:
    """Whether the cache holds the exported program of ``key``."""
    path = _program_file(key)
    return path is not None and path.is_file()


def load_program(key: str | None):
    """The exported program of ``key`` from the cache (None when absent, off, or unreadable)."""
    path = _program_file(key)
    if path is None or not path.is_file():
        return None
    try:
        return jax.export.deserialize(bytearray(path.read_bytes()))
    except Exception as err:  # a truncated or foreign file: trace anew (and overwrite it)
        print(
            f"wr_jax: ignoring unreadable cached program {str(path)!r} ({type(err).__name__})",
            file=sys.stderr,
        )
        return None


def exported_program(key: str | None, export):
    """The exported program of ``key``: read from the cache, else ``export()`` and saved under
    it."""
    exported = load_program(key)
    if exported is None:
        exported = export()
        save_program(key, exported)
    return exported


def save_program(key: str | None, exported) -> None:
    """Write an exported program under ``key`` (atomically; silently skipped when off or
    unwritable)."""
    path = _program_file(key)
    if path is None:
        return
    tmp = path.with_suffix(
        f".{os.getpid()}.{threading.get_ident()}.tmp"
    )  # threads compile side by side
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_bytes(exported.serialize())
        os.replace(tmp, path)
    except (
        OSError,
        ImportError,
    ):  # unwritable, or no flatbuffers (serialization's): trace next time
        tmp.unlink(missing_ok=True)
