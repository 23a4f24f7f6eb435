"""Film cost: render and encode time per second of film, and file sizes, on this machine.

``python -m benchmarks.render [--out FILE]``

One point (the lift config's default point, 10x slow, ~28.6 fps) is recorded once; then each
case renders its frames (``film.frames``) and writes them as MP4 and as GIF (``film.write``).
Seconds are wall time over the film's length in seconds; the simulation (compile included) is
reported apart.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

from wr_jax import config, experiments
from wr_jax.engine import traces
from wr_jax.output import film

from .files import write_result

CASES = [
    ((320, 240), ("side",)),
    ((480, 360), ("side",)),
    ((640, 480), ("side",)),
    ((480, 360), ("side", "front")),
]


def measure(cases=CASES, duration: float | None = None) -> dict:
    cfg = config.load("configs/lift.yaml")
    point = traces.point_config(cfg, {})
    every, fps = film.frame_step(cfg.sim.timestep, 30.0, experiments.get("fixed").slow)
    n = math.ceil((duration or traces.horizon(point)) / (every * cfg.sim.timestep))
    t = time.perf_counter()
    track = traces.record(point, n, every)
    rows = {
        "simulate_s": time.perf_counter() - t,
        "frames": n,
        "fps": fps,
        "film_s": n / fps,
        "cases": [],
    }
    with tempfile.TemporaryDirectory() as tmp:
        for size, cams in cases:
            t = time.perf_counter()
            frames = list(film.frames([track], ["default point"], list(cams), size, 0.03, 10.0))
            render_s = time.perf_counter() - t
            row = {
                "size": f"{size[0]}x{size[1]}",
                "cameras": len(cams),
                "render_s_per_film_s": render_s / rows["film_s"],
            }
            for suffix in ("mp4", "gif"):
                t = time.perf_counter()
                path, *_ = film.write(Path(tmp) / f"f.{suffix}", frames, fps)
                row[f"{suffix}_encode_s_per_film_s"] = (time.perf_counter() - t) / rows["film_s"]
                row[f"{suffix}_mb"] = path.stat().st_size / 1e6
            rows["cases"].append(row)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="benchmarks.render", description=__doc__)
    ap.add_argument("--out", help="JSON file (default benchmarks/results/render-<date>.json)")
    args = ap.parse_args(argv)
    r = measure()
    print(
        f"default point of configs/lift.yaml: {r['frames']} frames = {r['film_s']:.1f} s of film "
        "at "
        f"{r['fps']:.1f} fps; simulate (compile included) {r['simulate_s']:.1f} s"
    )
    print(
        "| view size | cameras | render s per film s | MP4 encode s per film s | MP4 MB | GIF "
        "encode s per film s "
        "| GIF MB |\n|---|---|---|---|---|---|---|"
    )
    for c in r["cases"]:
        print(
            f"| {c['size']} | {c['cameras']} | {c['render_s_per_film_s']:.2f} | "
            f"{c['mp4_encode_s_per_film_s']:.2f} "
            f"| {c['mp4_mb']:.2f} | {c['gif_encode_s_per_film_s']:.2f} | {c['gif_mb']:.2f} |"
        )
    write_result(r, args.out, "render")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
