"""The reduced-order lift map's speed: each point alone vs series shared across frequencies.

``python -m benchmarks.reduced [--points N] [--out FILE]``

A grid of ~N points (frequencies x heights x both pads, 5-13 Hz, 20-90 mm), both paths of
``wr_jax.backends.reduced.fixed_base`` in one run: the compile (first call) and the best of three
compiled calls, and the largest difference between the two paths relative to the largest value.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from wr_jax import config
from wr_jax.backends import reduced

from .files import write_result


def grid(points: int):
    n_h = max(int(round(np.sqrt(points / 10))), 1)  # 5 frequencies per height, both pads: ~N points
    n_f = max(points // (2 * n_h), 1)
    return np.meshgrid(
        np.linspace(5, 13, n_f), np.linspace(0.02, 0.09, n_h), ["rigid", "compliant"], indexing="ij"
    )


def timed(cfg, f, h, p, shared: bool) -> tuple[dict, float, float]:
    t = time.perf_counter()
    out = reduced.fixed_base(cfg, f, h, p, shared=shared)
    first = time.perf_counter() - t
    best = np.inf
    for _ in range(3):
        t = time.perf_counter()
        out = reduced.fixed_base(cfg, f, h, p, shared=shared)
        best = min(best, time.perf_counter() - t)
    return out, first - best, best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="benchmarks.reduced", description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=100_000)
    ap.add_argument("--out", help="JSON file (default benchmarks/results/reduced-<time>.json)")
    args = ap.parse_args(argv)
    cfg = config.from_dict({})
    f, h, p = grid(args.points)
    res = {"points": int(f.size), "frequencies": int(f.shape[0]), "heights": int(f.shape[1])}
    outs = {}
    for name, shared in (("per_point", False), ("shared", True)):
        outs[name], compile_s, run_s = timed(cfg, f, h, p, shared)
        res[name] = {"compile_s": compile_s, "run_s": run_s, "points_per_s": f.size / run_s}
        print(
            f"{name}: {f.size:,} points in {run_s:.3f} s (compile and first call +{compile_s:.1f} "
            "s)",
            file=sys.stderr,
            flush=True,
        )
    res["speedup"] = res["per_point"]["run_s"] / res["shared"]["run_s"]
    res["difference"] = {
        k: float(
            np.max(np.abs(outs["shared"][k] - outs["per_point"][k]))
            / np.max(np.abs(outs["per_point"][k]))
        )
        for k in outs["shared"]
    }
    print(
        f"speed-up {res['speedup']:.0f}x; largest difference / largest value: "
        + ", ".join(f"{k} {v:.1e}" for k, v in res["difference"].items()),
        file=sys.stderr,
    )
    write_result(res, args.out, "reduced")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
