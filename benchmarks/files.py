"""What every benchmark shares that needs neither JAX nor wr_jax: a revision's tree, the result
file.

Kept apart so that a benchmark measuring child processes (``benchmarks.guards``) stays small
itself: a forked child's peak resident memory counts its parent's pages until it execs.
"""

from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def extract(rev: str, dest: Path) -> Path:
    """``wr_jax/`` and ``configs/`` of git revision ``rev`` written into ``dest`` (a baseline
    tree)."""
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", rev, "wr_jax", "configs"],
        check=True,
        capture_output=True,
    ).stdout
    dest.mkdir(parents=True, exist_ok=True)
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    return dest


def child_json(code: str, cwd: Path) -> dict:
    """Run ``code`` in a fresh Python with the compile cache off and benchmarks/ importable (the
    caller's PYTHONPATH after it: a device's installed packages); its last stdout line as JSON."""
    import os
    import sys

    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    env = {**os.environ, "WR_JAX_CACHE_DIR": "off", "PYTHONPATH": path}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=cwd, env=env
    )
    if out.returncode:
        raise RuntimeError(out.stderr[-3000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def write_result(res: dict, out: str | None, stem: str) -> Path:
    """Write a result as JSON to ``out``, or to benchmarks/results/<stem>-<time>.json."""
    path = (
        Path(out)
        if out
        else Path("benchmarks/results") / f"{stem}-{time.strftime('%Y%m%d-%H%M%S')}.json"
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(res, indent=1))
    print(f"wrote {path}")
    return path
