"""Time to a first result: cold and warm compiles, import and ``--help`` time, in child processes.

``python -m benchmarks.compile [--out FILE]``

Cold: a fresh, empty compilation cache (``WR_JAX_CACHE_DIR``); warm: a second process over
the same cache.  Compile times are the dataset's own ``compile_s`` (the ahead-of-time
``lower().compile()``, or the cache read); the bit-identity of the two datasets is checked.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr

from .scale import sweep
from .suite import write_result

ONE_POINT = "sim: {warmup_cycles: 0.5, average_cycles: 1}\nsweep: {frequency: [9.0]}\n"


def cold_and_warm(config: str, work: Path) -> dict:
    """Run ``config`` twice in fresh processes over one new cache: compile, wall, and equality."""
    env = {"WR_JAX_CACHE_DIR": str(work / "cache")}
    out = {}
    for run in ("cold", "warm"):
        r = sweep(config, work / run, env=env)
        ds = xr.load_dataset(work / run / "results.nc", engine="h5netcdf")
        out[run] = {"compile_s": float(ds.attrs["compile_s"]), "wall_s": r["wall_s"],
                    "cache_entries": len(list((work / "cache").glob("*-cache")))}
        out[run + "_lift"] = ds["lift"].values
    out["bit_identical"] = bool(np.array_equal(out.pop("cold_lift"), out.pop("warm_lift"), equal_nan=True))
    return out


def _wall(cmd: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - t


def run(log=print) -> dict:
    res = {"python": sys.version.split()[0]}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        one = work / "one.yaml"
        one.write_text(ONE_POINT)
        for name, cfg in (("lift map", "configs/lift.yaml"), ("1-point sweep", str(one))):
            log(f"compile: {name}")
            res[name] = cold_and_warm(cfg, work / name.replace(" ", "_"))
        res["import_s"] = min(_wall([sys.executable, "-c", "import wr_jax"]) for _ in range(3))
        res["help_s"] = min(_wall([sys.executable, "-m", "wr_jax.sweep", "--help"]) for _ in range(3))
    return res


def table(res: dict) -> str:
    lines = ["| case | cold compile (s) | warm compile (s) | cold wall (s) | warm wall (s) | bit-identical |",
             "|---|---|---|---|---|---|"]
    for name in ("lift map", "1-point sweep"):
        r = res[name]
        same = "yes" if r["bit_identical"] else "NO"
        lines.append(f"| {name} | {r['cold']['compile_s']:.1f} | {r['warm']['compile_s']:.2f} | "
                     f"{r['cold']['wall_s']:.1f} | {r['warm']['wall_s']:.1f} | {same} |")
    lines.append(f"\nimport wr_jax: {res['import_s']:.1f} s; python -m wr_jax.sweep --help: {res['help_s']:.1f} s "
                 "(best of 3, fresh processes)")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="benchmarks.compile", description=__doc__)
    ap.add_argument("--out", help="JSON file (default benchmarks/results/compile-<time>.json)")
    args = ap.parse_args(argv)
    res = run(log=lambda m: print(m, file=sys.stderr, flush=True))
    print(table(res))
    write_result(res, args.out, "compile")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
