"""Ctrl-C on the command line: one line, exit status 130, at any moment.

Python runs a signal handler only in the main thread and only between bytecodes, so a handler
waits while the main thread sits in XLA (a compile, a chunk) and an exception it raises can
land inside a garbage-collector callback ("Exception ignored in _xla_gc_callback"), where it
is swallowed.  The command line therefore installs :func:`install` first, before JAX or
MuJoCo is imported, and runs its work with :func:`call` in a worker thread while the main
thread only waits: a Ctrl-C is then handled at once, and the handler never raises; it writes
one line and ends the process with ``os._exit(130)``.

Ending the process abruptly is safe because every file a run keeps is written to a hidden
temporary name and renamed into place (``store._atomic``, ``results.write``): a chunk, the
manifest and ``results.nc`` are whole or absent, whatever moment the signal comes.  The
library itself (``grid_search`` in a notebook) keeps Python's default: a KeyboardInterrupt
once the chunk in flight returns.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading

EXIT_STATUS = 130  # 128 + SIGINT, the shell's convention
_STATE: dict = {"prog": "wr-jax", "saved": None}


def install(prog: str):
    """Handle SIGINT from now on: ``PROG: interrupted; <what was saved>`` and exit 130; the handler
    before."""
    _STATE.update(prog=prog, saved=None)
    return signal.signal(signal.SIGINT, _handler)


@contextlib.contextmanager
def handled(prog: str):
    """:func:`install` for the block, then the handler before it back (a command line called from
    Python, e.g. by a test, leaves its caller's Ctrl-C as it was)."""
    if (
        threading.current_thread() is not threading.main_thread()
    ):  # only the main thread handles signals
        yield
        return
    before = install(prog)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, before)
        _STATE["saved"] = None


def report_saved(describe) -> None:
    """``describe()`` says, when a Ctrl-C comes, what the run has kept and how to continue."""
    _STATE["saved"] = describe


def _handler(signum, frame) -> None:
    try:
        saved = _STATE["saved"]() if _STATE["saved"] else ""
    except Exception:  # a message must never stop the exit
        saved = ""
    try:
        sys.stdout.flush()  # lines already printed (a summary) reach a pipe
    except Exception:
        pass
    os.write(2, f"\n{_STATE['prog']}: interrupted{'; ' + saved if saved else ''}\n".encode())
    os._exit(EXIT_STATUS)


def call(fn, *args, **kwargs):
    """``fn(*args, **kwargs)`` in a worker thread, the main thread waiting interruptibly; its
    value, or its exception re-raised here."""
    box: dict = {}

    def work():
        try:
            box["value"] = fn(*args, **kwargs)
        except BaseException as err:  # handed to the caller, whatever it is
            box["error"] = err

    worker = threading.Thread(
        target=work, name="wr_jax-work", daemon=True
    )  # daemon: exit never waits on it
    worker.start()
    while worker.is_alive():
        worker.join(0.2)
    if "error" in box:
        raise box["error"]
    return box["value"]
