"""The pads' water wrench alone: XLA's fusion of ``water.foot_wrench`` against the Pallas kernel.

``python -m benchmarks.water_kernel [--pads 4096 65536 524288] [--repeat 20] [--interpret]``

The same random pads (dry, wet, both stroke signs) for both, each jitted, timed after a warm-up as
the best of ``--repeat`` calls; prints pads/s of each, their ratio and the largest difference.
On a CPU the kernel runs in interpret mode (``--interpret`` is implied there): a check, not a speed.
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp
import numpy as np

from wr_jax.physics import water
from wr_jax.physics.water_kernel import foot_wrench_pallas

PARAMS = {
    "radius": 0.02,
    "drag_coefficient": 0.703,
    "density": 1000.0,
    "gravity": 9.81,
    "pullout_radius_ratio": 1.0,
    "hydrostatic_stroke": 0.0,
    "compliant_band": 0.0,
    "hydrostatic_on": 1.0,
}


def pads(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(n, 3, 3)))
    pos = np.column_stack([rng.normal(scale=0.02, size=(n, 2)), rng.uniform(-0.03, 0.03, n)])
    return tuple(
        jnp.asarray(a, jnp.float32)
        for a in (pos, q, rng.normal(scale=1.5, size=(n, 3)), rng.normal(scale=30.0, size=(n, 3)))
    )


def best_time(fn, args, repeat: int) -> float:
    jax.block_until_ready(fn(*args))
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - t)
    return min(times)


def measure(n: int, repeat: int, interpret: bool) -> dict:
    args = pads(n)
    xla = jax.jit(lambda *a: water.foot_wrench(*a, **PARAMS))
    kernel = jax.jit(lambda *a: foot_wrench_pallas(*a, interpret=interpret, **PARAMS))
    t_xla, t_kernel = best_time(xla, args, repeat), best_time(kernel, args, repeat)
    diff = max(float(jnp.abs(a - b).max()) for a, b in zip(xla(*args), kernel(*args), strict=True))
    return {
        "pads": n,
        "xla_pads_per_s": n / t_xla,
        "pallas_pads_per_s": n / t_kernel,
        "pallas_over_xla": t_xla / t_kernel,
        "max_abs_diff": diff,
        "device": jax.devices()[0].device_kind,
        "interpret": interpret,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="benchmarks.water_kernel", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--pads", type=int, nargs="*", default=[4096, 65536, 524288])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument(
        "--interpret", action="store_true", help="Pallas' interpret mode (always on a CPU)"
    )
    ap.add_argument("--out", help="JSON file")
    args = ap.parse_args(argv)
    interpret = args.interpret or jax.default_backend() == "cpu"
    rows = []
    for n in args.pads:
        r = measure(n, args.repeat, interpret)
        rows.append(r)
        print(
            f"{r['device']} {n} pads: XLA {r['xla_pads_per_s']:,.0f} pads/s, Pallas "
            f"{r['pallas_pads_per_s']:,.0f} "
            f"({r['pallas_over_xla']:.2f}x{', interpret mode' if interpret else ''}); "
            f"max |diff| {r['max_abs_diff']:.2g}"
        )
    if args.out:
        with open(args.out, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
