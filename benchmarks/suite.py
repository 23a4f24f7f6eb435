"""The benchmark suite: baseline, native backend, the exact engine and the soft-loop MJX engine side
by side.

Every measurement runs the same model (configs' defaults), time step and water wrench on a
fixed-base workload of 10 Hz runs spread over heights 30-80 mm and both footpads, for
``steps`` steps each.  Compile time is measured apart from run time (ahead-of-time compile);
each MJX/native figure is the best of ``repeats`` runs of the compiled program.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import time

import jax
import numpy as np

from wr_jax import config
from wr_jax.config import grid
from wr_jax.engine import runner
from wr_jax.studies.search import grid_search

from . import baseline

FREQ = 10.0


def _workload(
    batch: int, steps: int, overrides: dict | None = None, backend: str = "exact"
) -> config.Config:
    """``batch`` fixed-base runs of exactly ``steps`` steps: the horizon is warm-up + 1 averaged
    cycle."""
    overrides = dict(overrides or {})
    dt = overrides.get("sim.timestep", 5e-4)
    cycles = steps * dt * FREQ
    if cycles < 1:
        raise ValueError(f"{steps} steps of {dt} s are less than one 10 Hz cycle")
    heights = np.round(
        np.linspace(0.03, 0.08, max(batch // 2, 1)), 9
    ).tolist()  # distinct up to 131 k
    pads = ["rigid", "compliant"] if batch > 1 else ["rigid"]
    cfg = config.from_dict(
        {
            "backend": backend,
            "run": {"frequency": FREQ},
            "sim": {"chunk_size": batch, "warmup_cycles": cycles - 1, "average_cycles": 1},
        }
    )
    cfg = config.with_overrides(cfg, overrides)
    return cfg.model_copy(update={"sweep": {"height": heights, "footpad": pads}})


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def measure(
    batch: int, steps: int, overrides: dict | None = None, backend: str = "exact", repeats: int = 2
) -> dict:
    """env-steps/s of one compiled batch (best of ``repeats``), its compile time and lift values."""
    cfg = _workload(batch, steps, overrides, backend)
    ax = grid.axes(cfg)
    best, compile_s, flat = None, 0.0, None
    for _ in range(repeats):
        flat, info = runner.run(cfg, ax, quiet=True)
        compile_s += info.compile_s
        best = info if best is None or info.run_s < best.run_s else best
    return {
        "backend": backend,
        "batch": batch,
        "steps": steps,
        "overrides": overrides or {},
        "compile_s": compile_s,
        "run_s": best.run_s,
        "env_steps_per_s": best.env_steps / best.run_s,
        "lift": flat["lift"].tolist(),
        "valid": bool(flat["valid"].all()),
        "device": best.device_kind,
        "peak_rss_mb": peak_rss_mb(),
    }


def measure_subprocess(batch: int, steps: int, overrides: dict) -> dict:
    """``measure`` in a fresh process (float64 switches JAX's x64 mode for the whole process)."""
    code = (
        "import json, sys; from benchmarks.suite import measure; "
        f"print('RESULT' + json.dumps(measure({batch}, {steps}, {overrides!r})))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(
        next(line[6:] for line in proc.stdout.splitlines() if line.startswith("RESULT"))
    )


def accuracy(result: dict, reference: dict) -> float:
    """Largest lift difference from the reference relative to the largest reference lift."""
    a, b = np.asarray(result["lift"]), np.asarray(reference["lift"])
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def lift_map_wall(quick: bool) -> dict:
    """Wall time of the standard lift map (configs/lift.yaml), or a 3 x 4 x 2 version in quick
    mode."""
    cfg = config.load("configs/lift.yaml")
    if quick:
        cfg = cfg.model_copy(
            update={
                "sweep": {
                    "frequency": [7.0, 10.0, 13.0],
                    "height": [0.03, 0.05, 0.07, 0.09],
                    "footpad": ["rigid", "compliant"],
                }
            }
        )
    t = time.perf_counter()
    ds = grid_search(cfg)
    return {
        "points": int(ds.attrs["n_points"]),
        "wall_s": time.perf_counter() - t,
        "compile_s": float(ds.attrs["compile_s"]),
        "env_steps_per_s": float(ds.attrs["env_steps_per_s"]),
        "quick": quick,
    }


def run_suite(quick: bool = True, gpu: bool = False, batches=None, log=print) -> dict:
    """All measurements; returns a JSON-able dict (see benchmarks/README.md for the table)."""
    steps = 200 if quick else 400
    out: dict = {
        "platform": jax.default_backend(),
        "device": jax.devices()[0].device_kind,
        "quick": quick,
        "steps_per_run": steps,
        "jax": jax.__version__,
    }
    if not gpu:
        cfg = config.from_dict({})
        n_base = 1 if quick else 3
        runs = [baseline.run(cfg, FREQ, h, "rigid", steps) for h in np.linspace(0.04, 0.06, n_base)]
        out["baseline"] = {
            "env_steps_per_s": float(np.mean([r["env_steps_per_s"] for r in runs])),
            "runs": n_base,
            "lift": [r["lift"] for r in runs],
        }
        out["mj_step_alone_per_core"] = baseline.mj_step_rate(cfg, 2000 if quick else 20000)
        log(
            f"baseline (a): {out['baseline']['env_steps_per_s']:,.0f} env-steps/s; "
            f"bare mj_step {out['mj_step_alone_per_core']:,.0f}/s"
        )
        out["native"] = []
        for b in [64] if quick else [64, 256]:
            r = measure(b, steps, backend="native")
            out["native"].append(r)
            log(f"native (b) batch {b}: {r['env_steps_per_s']:,.0f} env-steps/s")
    sizes = batches or (
        [1024, 4096, 16384, 32768] if gpu else ([16, 64, 128] if quick else [16, 64, 128, 256])
    )
    for key, backend, label in (
        ("exact", "exact", "exact (c)"),
        ("mjx_soft", "mjx-soft", "mjx-soft (d)"),
    ):
        out[key] = []
        for b in sizes:
            r = measure(b, steps, backend=backend)
            out[key].append(r)
            log(
                f"{label} batch {b}: {r['env_steps_per_s']:,.0f} env-steps/s, compile "
                f"{r['compile_s']:.1f} s, "
                f"peak RSS {r['peak_rss_mb']:.0f} MB"
            )
    # The soft engine's own settings (solver iterations, its J-dot term) and the strip count, each
    # against the soft engine's defaults at one batch.
    ref_batch = 128 if not gpu else sizes[-1]
    reference = next((r for r in out["mjx_soft"] if r["batch"] == ref_batch), out["mjx_soft"][-1])
    settings = [
        {"sim.iterations": 2, "sim.ls_iterations": 4},
        {"sim.iterations": 4, "sim.ls_iterations": 4},
        {"sim.exact_loops": False},
        {"water.n_strips": 8},
    ]
    if not quick:
        settings += [
            {"sim.iterations": 1, "sim.ls_iterations": 1},
            {"sim.solver": "cg"},
            {"sim.iterations": 8, "sim.ls_iterations": 8},
        ]
    out["settings"] = []
    for s in settings:
        r = measure(reference["batch"], steps, s, backend="mjx-soft")
        r["lift_error_vs_default"] = accuracy(r, reference)
        out["settings"].append(r)
        log(
            f"mjx-soft settings {s}: {r['env_steps_per_s']:,.0f} env-steps/s, lift differs by "
            f"{r['lift_error_vs_default']:.1e}"
        )
    if not gpu:
        r = measure_subprocess(64, steps, {"sim.precision": "float64"})
        ref64 = next(x for x in out["exact"] if x["batch"] == 64)
        r["lift_error_vs_default"] = accuracy(r, ref64)
        out["float64"] = r
        log(
            f"exact float64 batch 64: {r['env_steps_per_s']:,.0f} env-steps/s "
            f"(float32 {ref64['env_steps_per_s']:,.0f})"
        )
    out["lift_map"] = lift_map_wall(quick)
    log(f"lift map ({out['lift_map']['points']} points): wall {out['lift_map']['wall_s']:.1f} s")
    best = {k: max(r["env_steps_per_s"] for r in out[k]) for k in ("exact", "mjx_soft")}
    out["best_env_steps_per_s"] = best
    out["exact_over_soft"] = best["exact"] / best["mjx_soft"]
    if not gpu:
        base = out["baseline"]["env_steps_per_s"]
        nat = max(r["env_steps_per_s"] for r in out["native"])
        out["ratios"] = {
            "exact_over_baseline": best["exact"] / base,
            "exact_over_native": best["exact"] / nat,
            "exact_over_soft": out["exact_over_soft"],
            "native_over_baseline": nat / base,
        }
        log("ratios: " + ", ".join(f"{k} {v:.2f}" for k, v in out["ratios"].items()))
    out["peak_rss_mb"] = peak_rss_mb()
    return out
