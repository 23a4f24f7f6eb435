"""Every finished chunk on disk, so a killed sweep resumes where it stopped.

Layout of ``OUT/chunks/`` while a sweep runs (removed once ``results.nc`` is written):

- ``manifest.json``: the resolved config (sweep and sampling included), the chunk plan
  ([points, chunk length] per compiled group), the package version and a hash of its source;
- ``GGG-CCCCCC.npz``: chunk ``C`` of group ``G``, its design point indices and its results,
  written to a hidden temporary file and renamed, so a chunk file is either whole or absent.
  It carries the run's key (a hash of the manifest's config, chunk plan and code), its own name
  and a sha256 of all of that and its arrays: a resume reads every chunk back and recomputes one
  that is unreadable, damaged or not this run's (another config's, another chunk's, another
  code's), with one line naming it.  A disk, a copy or a hand can spoil a file the rename kept
  whole.

While a run writes the folder it holds ``OUT/.wr_jax.lock`` (an ``flock``, which the kernel
frees when the process ends however it ends, so a stale lock is never left to clear) and
``OUT/.wr_jax.owner`` says who: a second run into the folder is refused with that, not
computed twice.  The workers of a Dask cluster's run write their chunks into the folder
(``wr_jax.engine.cluster``); the client holds the lock for all of them.

A run finds an existing manifest only if an earlier one did not finish: without ``resume``
it refuses to overwrite it; with ``resume`` the config and the chunk plan must equal the old
ones, the code that computed them must be this code (same package version and source hash),
and the chunks on disk that pass their check are read back instead of simulated.  Chunks are
pure functions of the config, the chunk plan and the code (and a point's numbers do not depend on
its chunk: ``wr_jax.engine.chunking``), so the resumed dataset equals an uninterrupted one.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import shutil
import socket
import time
import zipfile
import zlib
from collections.abc import Iterator
from datetime import UTC, datetime
from functools import cache
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import filelock
import numpy as np

from wr_jax.config import Config, ConfigError

FORMAT = 2  # 2: chunks carry their run's key and a checksum
LOCK, OWNER = ".wr_jax.lock", ".wr_jax.owner"
_NAME = re.compile(r"^(\d{3})-(\d{6})\.npz$")
RUN, SHA = "__run__", "__sha256__"  # a chunk file's seal: its run's key and name, its checksum


def _flat(tree, prefix: str = "") -> dict:
    if isinstance(tree, dict):
        out = {}
        for k, v in tree.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: tree}


def differences(old: dict, new: dict) -> list[str]:
    """'key: old -> new' for every setting that differs between two config dumps."""
    a, b = _flat(old), _flat(new)
    return [
        f"{k}: {a.get(k, '<unset>')!r} -> {b.get(k, '<unset>')!r}"
        for k in sorted(set(a) | set(b))
        if a.get(k) != b.get(k)
    ]


def recorded_config(cfg: Config) -> dict:
    """The config as a run is recorded and compared (its dump without ``sim.compile_cache`` and
    ``cluster``: where compiled programs are cached and which workers run the chunks cannot
    change a result, so a resume may use others)."""
    dump = cfg.model_dump(mode="json")
    dump["sim"].pop("compile_cache", None)
    dump.pop("cluster", None)
    return dump


def package_version() -> str:
    try:
        return version("wr_jax")
    except PackageNotFoundError:
        return "unknown"


@cache
def code_hash() -> str:
    """First 16 hex digits of the sha256 of the package's source files (paths and contents)."""
    root = Path(__file__).resolve().parents[1]  # wr_jax/, every layer
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode() + b"\0" + p.read_bytes())
    return h.hexdigest()[:16]


class ChunkStore:
    """Chunk files of one sweep under ``out/chunks`` (shared by a cluster's workers)."""

    def __init__(self, out: str | Path, cfg: Config, resume: bool = False):
        self.out = Path(out)
        self.dir = self.out / "chunks"
        self.config = recorded_config(cfg)
        self.resume = resume
        self.done: set[tuple[int, int]] = set()
        self.key = ""  # the run's key (``run_key``), once ``open`` knows the chunk plan
        self.rejected: list[str] = []  # one line for each chunk on disk a resume recomputes
        self.plan: set[tuple[int, int]] = set()  # (group, chunk) of the run, once opened

    @property
    def manifest(self) -> Path:
        return self.dir / "manifest.json"

    def previous_plan(self) -> list[list[int]] | None:
        """The chunk plan of the unfinished run being resumed (None: no such run).  A resumed run
        with ``sim.chunk_size: auto`` takes it, so that rates measured since (``chunking.time_cap``)
        do not change how the rest is cut."""
        if not (self.resume and self.manifest.exists()):
            return None
        try:
            return json.loads(self.manifest.read_text())["chunk_plan"]
        except (OSError, ValueError, KeyError):
            return None

    def open(self, plan: list[list[int]]) -> None:
        """Check an earlier unfinished run against this one; note its finished chunks."""
        n_chunks = sum(-(-points // size) for points, size in plan)
        self.key = run_key(self.config, plan)
        self.plan = {(g, c) for g, (p, size) in enumerate(plan) for c in range(-(-p // size))}
        if self.manifest.exists():
            found = self._found()
            if not self.resume:
                raise ConfigError(
                    f"--out {str(self.out)!r} holds an unfinished run ({len(found)} chunk(s) "
                    "done); pass --resume "
                    f"to continue it, or delete {str(self.dir)!r} to start again"
                )
            old = self._old_manifest()
            if old is None:  # each chunk still carries its run's key: checked one by one below
                self.rejected.append("manifest.json is unreadable: written again")
            else:
                self._same_run(old, plan)
            for gc in sorted(found & self.plan):
                why = self._fault(*gc)
                if why is None:
                    self.done.add(gc)
                else:
                    self.rejected.append(f"chunk {_name(*gc)} {why}: computing it again")
        if not self.manifest.exists() or self._old_manifest() is None:
            self.dir.mkdir(parents=True, exist_ok=True)
            manifest = {
                "format": FORMAT,
                "config": self.config,
                "chunk_plan": plan,
                "chunks": n_chunks,
                "wr_jax_version": package_version(),
                "code_hash": code_hash(),
            }
            _atomic(self.manifest, lambda f: f.write(json.dumps(manifest, indent=1).encode()))
        self.dir.mkdir(parents=True, exist_ok=True)

    def _old_manifest(self) -> dict | None:
        try:
            old = json.loads(self.manifest.read_text())
            return old if isinstance(old, dict) and "chunk_plan" in old else None
        except (OSError, ValueError):
            return None

    def _same_run(self, old: dict, plan: list[list[int]]) -> None:
        """Refuse to resume a run of other code, another config or another chunk plan."""
        code = (old.get("wr_jax_version"), old.get("code_hash"))
        if code != (package_version(), code_hash()):
            raise ConfigError(
                f"--resume: the chunks in {str(self.out)!r} were computed by other code "
                f"(wr_jax {code[0]}, source "
                f"{code[1]}) than this (wr_jax {package_version()}, source {code_hash()}); "
                "their results may "
                f"differ: delete {str(self.dir)!r} to start again, or resume with that code"
            )
        diff = differences(old.get("config", {}), self.config)
        if diff:
            more = f" and {len(diff) - 5} more" if len(diff) > 5 else ""
            raise ConfigError(
                f"--resume: {str(self.out)!r} holds a run of a different config "
                f"({'; '.join(diff[:5])}{more}); "
                f"use another --out, or delete {str(self.dir)!r} to start again"
            )
        if old["chunk_plan"] != plan:
            raise ConfigError(
                f"--resume: {str(self.out)!r} was chunked as {old['chunk_plan']} ([points, "
                "chunk length] per "
                f"compiled group), this machine would chunk it as {plan}; set sim.chunk_size "
                "to "
                f"{old['chunk_plan'][0][1]} (and the same device count) to resume it"
            )

    def _found(self) -> set[tuple[int, int]]:
        return {(int(m[1]), int(m[2])) for p in self.dir.iterdir() if (m := _NAME.match(p.name))}

    def chunks(self) -> list[tuple[int, int]]:
        """(group, chunk) of every chunk file on disk that the plan has, in order."""
        return sorted(self._found() & self.plan)

    def has(self, group: int, chunk: int) -> bool:
        return (group, chunk) in self.done

    def save(self, group: int, chunk: int, points: np.ndarray, out: dict[str, np.ndarray]) -> None:
        arrays = {"__points__": np.asarray(points), **{k: np.asarray(v) for k, v in out.items()}}
        seal = {RUN: np.array(f"{self.key}/{_name(group, chunk)}")}
        seal[SHA] = np.array(_digest({**arrays, **seal}))
        _atomic(
            self.dir / _name(group, chunk),
            lambda f: np.savez(f, **arrays, **seal),  # type: ignore[arg-type]  # numpy's stub
        )

    def _read(self, group: int, chunk: int) -> dict[str, np.ndarray]:
        with np.load(self.dir / _name(group, chunk)) as z:
            return {k: z[k] for k in z.files}

    def load(self, group: int, chunk: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        out = {k: v for k, v in self._read(group, chunk).items() if k not in (RUN, SHA)}
        return out.pop("__points__"), out

    def _fault(self, group: int, chunk: int) -> str | None:
        """Why the chunk file on disk cannot be merged into this run (None: it can)."""
        try:
            z = self._read(group, chunk)
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as err:
            return f"is unreadable ({type(err).__name__}: {err})"
        if SHA not in z or RUN not in z:
            return "has no checksum (written by other code)"
        digest = str(z.pop(SHA))
        if _digest(z) != digest:
            return "is damaged (its checksum does not match its contents)"
        if str(z[RUN]) != f"{self.key}/{_name(group, chunk)}":
            return "belongs to another run or place (another config, chunk plan, code or name)"
        return None

    def finish(self) -> None:
        """Remove the chunks (the dataset is written)."""
        shutil.rmtree(self.dir, ignore_errors=True)


def _name(group: int, chunk: int) -> str:
    return f"{group:03d}-{chunk:06d}.npz"


def run_key(config: dict, plan: list[list[int]]) -> str:
    """First 16 hex digits of the sha256 of what a chunk's numbers are a function of: the recorded
    config, the chunk plan and the code."""
    what = {"config": config, "plan": plan, "code": [package_version(), code_hash()]}
    return hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()[:16]


def _digest(arrays: dict[str, np.ndarray]) -> str:
    """sha256 of named arrays: each name, dtype, shape and bytes, in name order."""
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(f"{k}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def make_folder(out: str | Path) -> Path:
    """``out``, created if need be; a folder that cannot be made is a ``ConfigError`` (one line)."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(
            f"--out {str(out)!r}: cannot create the output directory ({err.strerror})"
        ) from None
    return out


@contextlib.contextmanager
def folder_lock(out: str | Path) -> Iterator[Path]:
    """The output folder for this run alone while the block runs (a cluster's client holds it
    for its workers); a folder another live run holds is a ``ConfigError`` naming that run."""
    created = not Path(out).exists()
    out = make_folder(out)
    lock = filelock.FileLock(out / LOCK, timeout=0)
    try:
        lock.acquire()
    except filelock.Timeout:
        raise ConfigError(
            f"--out {str(out)!r} is in use by {_owner(out)}; wait for that run to end, or choose "
            "another --out"
        ) from None
    except OSError as err:
        raise ConfigError(
            f"--out {str(out)!r}: cannot lock the output directory ({err.strerror})"
        ) from None
    try:
        owner = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "since": datetime.now(UTC).isoformat("T", "seconds"),
        }
        _atomic(out / OWNER, lambda f: f.write(json.dumps(owner).encode()))
        yield out
    except BaseException:
        # A folder this run made goes again if the run failed before writing into it (bad input
        # found late, e.g. a device setting): nothing is half-written.  Removed while the lock is
        # held, so no other run is inside it.
        if created and set(os.listdir(out)) <= {LOCK, OWNER}:
            shutil.rmtree(out, ignore_errors=True)
        raise
    finally:
        (out / OWNER).unlink(missing_ok=True)
        lock.release()


def _owner(out: Path, wait_s: float = 2.0) -> str:
    """Who holds the folder's lock, as its owner file says (waited for: the owner writes it just
    after taking the lock)."""
    deadline = time.monotonic() + wait_s
    while True:
        try:
            o = json.loads((out / OWNER).read_text())
            return f"process {o['pid']} on host {o['host']} since {o['since']}"
        except (OSError, ValueError, KeyError):
            if time.monotonic() > deadline:
                return "another run"
            time.sleep(0.05)


def _atomic(path: Path, write) -> None:
    """Write through a hidden temporary file, flushed to disk, then renamed over ``path``."""
    # host and process: the workers of a cluster write into one shared folder
    tmp = path.with_name(f".{path.name}.{socket.gethostname()}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:  # a full disk, a fault: no partial file left behind
        tmp.unlink(missing_ok=True)
        raise
