"""Scale benchmarks: a 1e6-point sweep's time and peak memory; sharded vs one device.

``python -m benchmarks.scale [--skip-million | --growth] [--config configs/lift.yaml] [--out FILE]``

Every case runs the real command line (``python -m wr_jax.sweep``) in a child process, so its
peak resident memory is the child's own (``wait4``'s rusage) and nothing of this process counts.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr

from .files import write_result


def sweep(
    config: str, out: Path, *args: str, env: dict | None = None, cwd: Path | None = None
) -> dict:
    """Run the sweep CLI once (in ``cwd``: that tree's wr_jax); wall time, peak RSS, stdout's
    tail."""
    t = time.perf_counter()
    with (
        tempfile.TemporaryFile() as so,
        tempfile.TemporaryFile() as se,
    ):  # files: a full pipe cannot block
        proc = subprocess.Popen(
            [sys.executable, "-m", "wr_jax.sweep", config, "--out", str(out), "--quiet", *args],
            env={**os.environ, **(env or {})},
            stdout=so,
            stderr=se,
            cwd=cwd,
        )
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        wall = time.perf_counter() - t
        so.seek(0), se.seek(0)
        stdout, stderr = so.read().decode(), se.read().decode()
    if proc.returncode != 0:
        raise RuntimeError(f"{config} {args} failed:\n{stderr[-3000:]}")
    lines = stdout.strip().splitlines()  # the summary line first, the files written last
    return {"wall_s": wall, "peak_rss_mb": usage.ru_maxrss / 1024, "stdout": lines[:1] + lines[-1:]}


def _dataset(out: Path) -> xr.Dataset:
    return xr.load_dataset(out / "results.nc", engine="h5netcdf")


def million(config: str, work: Path) -> dict:
    r = sweep(config, work / "million", "--yes")
    ds = _dataset(work / "million")
    r.update(
        points=int(ds["lift"].size),
        env_steps=int(ds.attrs["env_steps"]),
        env_steps_per_s=float(ds.attrs["env_steps_per_s"]),
        compile_s=float(ds.attrs["compile_s"]),
        chunk_size=int(ds.attrs["chunk_size"]),
        bytes_per_sim=float(ds.attrs["bytes_per_sim"]),
        valid_fraction=float(ds["valid"].mean()),
        results_mb=ds.nbytes / 2**20,
    )
    return r


def growth(config: str, work: Path) -> dict:
    """The 1e6-point config at a quarter of its heights and whole: the child's peak RSS should grow
    by the per-point bookkeeping only (its dataset is written from the chunks:
    ``search.STREAM_POINTS``)."""
    runs = {}
    for share, heights in (("quarter", 250), ("whole", 1000)):
        out = work / f"growth_{share}"
        runs[share] = sweep(
            config,
            out,
            "--yes",
            "--no-explorer",
            "--sweep",
            f"height={{start: 0.03, stop: 0.08, num: {heights}}}",
        )
        runs[share]["points"] = int(_dataset(out)["lift"].size)
    added = runs["whole"]["points"] - runs["quarter"]["points"]
    runs["rss_bytes_per_added_point"] = (
        (runs["whole"]["peak_rss_mb"] - runs["quarter"]["peak_rss_mb"]) * 2**20 / added
    )
    return runs


def _lift_difference(a: xr.Dataset, b: xr.Dataset) -> float:
    return float(
        np.nanmax(np.abs(a["lift"].values - b["lift"].values)) / np.nanmax(np.abs(b["lift"].values))
    )


def sharded(config: str, work: Path, devices: int) -> dict:
    """One device vs ``devices`` forced host devices (a 1-D mesh over the batch), same sweep."""
    runs = {}
    for n in (1, devices):
        out = work / f"devices{n}"
        runs[n] = sweep(
            config, out, env={"XLA_FLAGS": f"--xla_force_host_platform_device_count={n}"}
        )
        ds = _dataset(out)
        runs[n].update(
            env_steps_per_s=float(ds.attrs["env_steps_per_s"]),
            compile_s=float(ds.attrs["compile_s"]),
        )
    return {
        "runs": runs,
        "lift_rel_difference": _lift_difference(
            _dataset(work / f"devices{devices}"), _dataset(work / "devices1")
        ),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="benchmarks.scale", description=__doc__)
    ap.add_argument("--million", default="configs/million.yaml", help="the 1e6-point config")
    ap.add_argument("--skip-million", action="store_true", help="only the device comparison")
    ap.add_argument("--config", default="configs/lift.yaml", help="sweep for the device comparison")
    ap.add_argument(
        "--devices", type=int, default=2, help="forced host devices to compare with one"
    )
    ap.add_argument(
        "--growth",
        action="store_true",
        help="only the memory growth: the 1e6-point config at 2.5e5 and 1e6 points (~7 min)",
    )
    ap.add_argument("--out", help="JSON file (default benchmarks/results/scale-<time>.json)")
    args = ap.parse_args(argv)
    res: dict = {"config": args.config}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        if args.growth:
            res["growth"] = growth(args.million, work)
            print("growth:", json.dumps(res["growth"]), file=sys.stderr, flush=True)
            write_result(res, args.out, "scale")
            return 0
        if not args.skip_million:
            res["million"] = million(args.million, work)
            print("million:", json.dumps(res["million"]), file=sys.stderr, flush=True)
        res["sharded"] = sharded(args.config, work, args.devices)
        print("sharded:", json.dumps(res["sharded"]), file=sys.stderr, flush=True)
    write_result(res, args.out, "scale")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
