"""CPU devices: the exact and the soft-loop MJX engines on one JAX device and on one per core,
against native.

``python -m benchmarks.cpu_devices [--batch 256] [--steps 1000] [--repeat 2] [--out FILE]``

Each case is ``suite.measure`` (the suite's fixed-base workload, best of two runs of the
compiled batch) in a fresh child process with ``WR_JAX_CPU_DEVICES`` set, the cases interleaved
over ``--repeat`` rounds so that a noisy minute hits all of them; each figure is the best of
its rounds; the compile cache is off, so every compile is a cold one.  Ratios are to the
native backend (``mujoco.batch``, all cores) of the same run.
The lifts of one device and of several are compared as well (float32 rounding).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np

from .files import write_result

CODE = (
    "import json; from benchmarks.suite import measure; "
    "print('RESULT' + json.dumps(measure({batch}, {steps}, backend={backend!r})))"
)


def case(backend: str, devices: str, batch: int, steps: int) -> dict:
    """``suite.measure`` of one backend under ``WR_JAX_CPU_DEVICES=devices``, in a child process."""
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    env.update(WR_JAX_CPU_DEVICES=devices, WR_JAX_CACHE_DIR="off")  # every compile a cold one
    proc = subprocess.run(
        [sys.executable, "-c", CODE.format(batch=batch, steps=steps, backend=backend)],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    return json.loads(
        next(line[6:] for line in proc.stdout.splitlines() if line.startswith("RESULT"))
    )


def run(batch: int = 256, steps: int = 1000, repeat: int = 2, log=print) -> dict:
    cores = str(len(os.sched_getaffinity(0)))
    cases = [
        ("native", "1"),
        ("exact", "1"),
        ("exact", cores),
        ("mjx-soft", "1"),
        ("mjx-soft", cores),
    ]
    best: dict = {}
    for r in range(repeat):
        for backend, devices in cases:
            res = case(backend, devices, batch, steps)
            key = f"{backend}, {devices} device" + ("s" if devices != "1" else "")
            log(
                f"round {r + 1}: {key}: {res['env_steps_per_s']:,.0f} env-steps/s, compile "
                f"{res['compile_s']:.1f} s"
            )
            if key not in best or res["env_steps_per_s"] > best[key]["env_steps_per_s"]:
                best[key] = res
    native = best["native, 1 device"]["env_steps_per_s"]
    rows = [
        {
            "case": k,
            "env_steps_per_s": v["env_steps_per_s"],
            "over_native": v["env_steps_per_s"] / native,
            "compile_s": v["compile_s"],
        }
        for k, v in best.items()
    ]
    lift = {
        b: float(
            np.max(
                np.abs(
                    np.subtract(
                        best[f"{b}, {cores} devices"]["lift"], best[f"{b}, 1 device"]["lift"]
                    )
                )
                / np.max(np.abs(best[f"{b}, 1 device"]["lift"]))
            )
        )
        for b in ("exact", "mjx-soft")
    }
    return {
        "batch": batch,
        "steps": steps,
        "repeat": repeat,
        "cores": int(cores),
        "rows": rows,
        "lift_difference_over_largest": lift,
        "device": best["exact, 1 device"]["device"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="benchmarks.cpu_devices", description=__doc__)
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--out", help="JSON file (default benchmarks/results/cpu-devices-<time>.json)")
    args = ap.parse_args(argv)
    res = run(
        args.batch, args.steps, args.repeat, log=lambda m: print(m, file=sys.stderr, flush=True)
    )
    print(
        f"| case (batch {res['batch']}, {res['cores']} cores) | env-steps/s | over native | "
        "compile (s) |"
    )
    print("|---|---|---|---|")
    for r in res["rows"]:
        print(
            f"| {r['case']} | {r['env_steps_per_s']:,.0f} | {r['over_native']:.2f} | "
            f"{r['compile_s']:.1f} |"
        )
    print(
        "lift, several devices vs one (max / largest): "
        + ", ".join(f"{b} {v:.1e}" for b, v in res["lift_difference_over_largest"].items())
    )
    write_result(res, args.out, "cpu-devices")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
