"""Where one chunk's time goes: XLA's cost analysis, a roofline fraction and the top kernels.

    python -m benchmarks.roofline [--batch N] [--steps N] [--out FILE] [--trace-dir DIR]
        [--set KEY=VALUE]

For the suite's workload (10 Hz fixed base, both pads, 16 strips) at one batch size:

- **cost analysis** of the compiled batch program: XLA counts a ``while_loop`` body once, so
  the program's flops and bytes are one step of the whole batch; divided by the batch they are
  per env-step (checked on the CPU: the figures do not change with the number of steps);
- **roofline**: the measured env-steps/s times those per-step figures, as a fraction of the
  device's memory bandwidth and FP32 rate (``PEAKS``: data-sheet figures, named beside them);
- **profile**: one run of the compiled program under ``jax.profiler.trace`` (Perfetto trace),
  the device's events summed by name: the top kernels and their share of device time;
- **memory**: the device's peak bytes in use (GPU), XLA's memory analysis per simulation.
"""

from __future__ import annotations

import argparse
import gzip
import json
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import jax

from wr_jax import config
from wr_jax.config import grid
from wr_jax.engine import programs as wr_programs
from wr_jax.engine import runner

from .files import write_result
from .suite import _workload

# Data-sheet peaks (dense FP32 without tensor cores; HBM bandwidth): NVIDIA H100 SXM5 and H200 SXM.
PEAKS = {
    "H100": {"bytes_per_s": 3.35e12, "flops": 67e12, "source": "H100 SXM5 data sheet"},
    "H200": {"bytes_per_s": 4.8e12, "flops": 67e12, "source": "H200 SXM data sheet"},
}


def peak_for(device_kind: str) -> dict | None:
    return next((v for k, v in PEAKS.items() if k in device_kind), None)


def cost(program) -> dict:
    """flops and bytes accessed of a compiled program (XLA's cost analysis; one while body)."""
    ca = program.cost_analysis()
    ca = ca[0] if isinstance(ca, list) else ca
    return {
        "flops": float(ca.get("flops", 0.0)),
        "bytes_accessed": float(ca.get("bytes accessed", 0.0)),
        "transcendentals": float(ca.get("transcendentals", 0.0)),
    }


def _program_of(cfg, ax):
    """Run the workload once; the compiled program it used, its RunInfo and the arguments'
    shapes."""
    wr_programs.clear()
    _, info = runner.run(cfg, ax, quiet=True)
    (program,) = wr_programs.table().values()
    return program, info


def top_kernels(trace_dir: Path, n: int = 12) -> list[dict]:
    """Device events of a Perfetto trace, summed by name: the ``n`` largest with their share."""
    path = next(trace_dir.rglob("perfetto_trace.json.gz"))
    events = json.loads(gzip.open(path).read())
    events = events["traceEvents"] if isinstance(events, dict) else events
    names = {
        e["pid"]: e["args"]["name"]
        for e in events
        if e.get("ph") == "M" and e.get("name") == "process_name"
    }
    device = [
        pid for pid, name in names.items() if "/device:" in name and "CPU" not in name.upper()
    ]
    pids = set(device) if device else set(names)  # on the CPU every op runs on host threads
    total, by_name = 0.0, defaultdict(float)
    for e in events:
        if e.get("ph") == "X" and e.get("pid") in pids and "dur" in e:
            by_name[e["name"]] += e["dur"]
            total += e["dur"]
    top = sorted(by_name.items(), key=lambda kv: -kv[1])[:n]
    return [{"name": k, "us": v, "share": v / total} for k, v in top] if total else []


def measure(
    batch: int, steps: int, trace_dir: Path | None = None, log=print, overrides: dict | None = None
) -> dict:
    cfg = _workload(batch, steps, overrides)
    ax = grid.axes(cfg)
    program, info = _program_of(cfg, ax)
    c = cost(program)
    # The rate of the compiled program: best of two further runs (the first included the compile).
    best = min((runner.run(cfg, ax, quiet=True)[1] for _ in range(2)), key=lambda i: i.run_s)
    rate = best.env_steps / best.run_s
    dev = jax.devices()[0]
    out = {
        "device": dev.device_kind,
        "platform": dev.platform,
        "jax": jax.__version__,
        "batch": batch,
        "steps": steps,
        "env_steps_per_s": rate,
        "compile_s": info.compile_s,
        "flops_per_env_step": c["flops"] / batch,
        "bytes_per_env_step": c["bytes_accessed"] / batch,
        "transcendentals_per_env_step": c["transcendentals"] / batch,
        "bytes_per_sim": info.bytes_per_sim,
        "overrides": overrides or {},
    }
    out["achieved_bytes_per_s"] = rate * out["bytes_per_env_step"]
    out["achieved_flops"] = rate * out["flops_per_env_step"]
    peak = peak_for(dev.device_kind)
    if peak:
        out["peak"] = peak
        out["bandwidth_fraction"] = out["achieved_bytes_per_s"] / peak["bytes_per_s"]
        out["flops_fraction"] = out["achieved_flops"] / peak["flops"]
    stats = dev.memory_stats() if hasattr(dev, "memory_stats") else None
    if stats and "peak_bytes_in_use" in stats:
        out["device_peak_bytes"] = int(stats["peak_bytes_in_use"])
    if trace_dir is not None:
        trace_dir.mkdir(parents=True, exist_ok=True)
        with jax.profiler.trace(str(trace_dir), create_perfetto_trace=True):
            t = time.perf_counter()
            runner.run(cfg, ax, quiet=True)
            out["traced_run_s"] = time.perf_counter() - t
        out["top_kernels"] = top_kernels(trace_dir)
    log(
        f"{dev.device_kind} batch {batch}: {rate:,.0f} env-steps/s; per env-step "
        f"{out['flops_per_env_step']:,.0f} "
        f"flops, {out['bytes_per_env_step']:,.0f} B"
        + (
            f"; {out['bandwidth_fraction']:.1%} of {peak['bytes_per_s'] / 1e12:.2f} TB/s, "
            f"{out['flops_fraction']:.2%} of {peak['flops'] / 1e12:.0f} TFLOP/s"
            if peak
            else ""
        )
    )
    for k in out.get("top_kernels", [])[:8]:
        log(f"  {k['share']:6.1%}  {k['name'][:90]}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="benchmarks.roofline", description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, nargs="*", default=[64], help="batch sizes (default 64)")
    ap.add_argument(
        "--steps", type=int, default=400, help="steps a run (default 400, as the suite)"
    )
    ap.add_argument(
        "--profile", action="store_true", help="also trace one run and list the top kernels"
    )
    ap.add_argument("--trace-dir", help="where the profile goes (default a temporary folder)")
    ap.add_argument("--out", help="JSON file (default benchmarks/results/roofline-<time>.json)")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a setting of the workload, e.g. --set sim.matmul_precision=default",
    )
    args = ap.parse_args(argv)
    overrides = config.set_values(args.set)
    log = lambda m: print(m, file=sys.stderr, flush=True)  # noqa: E731
    res = []
    for b in args.batch:
        trace = None
        if args.profile and b == args.batch[-1]:
            trace = (
                Path(args.trace_dir)
                if args.trace_dir
                else Path(tempfile.mkdtemp(prefix="wr_trace_"))
            )
        res.append(measure(b, args.steps, trace, log, overrides))
    write_result({"roofline": res}, args.out, "roofline")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
