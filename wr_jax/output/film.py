"""Films: ``wr-jax render CONFIG --at frequency=9 height=0.05 footpad=compliant [--at ...]``.

Each ``--at`` is one point (any sweepable keys, by axis name or dotted key; the rest from the
config); several points play side by side, one row each, one column per camera.  The point is
simulated with the sweep's own step (``rollout.track``: the state every ``every`` steps), then
drawn through ``scene`` (MuJoCo's Renderer).  MP4 (H.264, through imageio-ffmpeg's bundled ffmpeg) or GIF (Pillow), by
the file's suffix; where no ffmpeg can run, an .mp4 request writes a GIF and says so.

Playback: ``--slow S`` plays the film S times slower than simulated time (default 10 for the
fixed base, whose crank cycles last ~0.1 s, 2 for vertical and roll, 4 for pitch and free).  Exit status
2 for input that cannot be used or no OpenGL backend.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import config as config_mod

CAMERA_NAMES = ("side", "front", "follow")  # scene._VIEW's keys, here so that --help needs no MuJoCo

DEFAULT_SLOW = {"fixed": 10.0, "vertical": 2.0, "roll": 2.0, "pitch": 4.0, "free": 4.0}


@dataclass(frozen=True)
class Film:
    path: Path
    frames: int
    fps: float
    seconds: float  # of film
    simulated_s: float
    render_s: float  # wall time spent rendering and encoding (simulation excluded)
    simulate_s: float


def slug(case: dict) -> str:
    """File-name stem of one point, independent of key order: 'footpad=rigid_frequency=9_height=0.05'."""
    def fmt(v):
        return f"{v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)

    return "_".join(f"{k}={fmt(v)}" for k, v in sorted(case.items()))


def frame_step(dt: float, fps: float, slow: float) -> tuple[int, float]:
    """(steps per frame, exact fps) so that the film plays ``slow`` times slower than simulated time."""
    every = max(1, round(1.0 / (fps * slow * dt)))
    return every, 1.0 / (every * dt * slow)


def _label(case: dict) -> str:
    return ", ".join(f"{k} {v}" for k, v in case.items()) or "default point"


def _overlay(tile: np.ndarray, lines: list[str]) -> np.ndarray:
    from PIL import Image, ImageDraw, ImageFont

    h = tile.shape[0]
    if h < 120:  # too small for legible text (the tests' 64 x 48 films)
        return tile
    img = Image.fromarray(tile)
    draw = ImageDraw.Draw(img)
    font = ImageFont.load_default(size=max(10, h // 22))
    y = 4
    for line in lines:
        draw.text((6, y), line, fill=(20, 20, 20), font=font)
        y += int(font.size * 1.25)
    return np.asarray(img)


def frames(tracks, labels, cameras, size, arrow_scale, slow):
    """Yield (H, W, 3) uint8 frames: every track's views tiled, rows = tracks, columns = cameras.

    A generator (one renderer per track, all open at once), so a long film is never held in memory.
    """
    from .scene import camera, open_scene, pose

    width, height = size
    n = max(len(t.time) for t in tracks)
    scenes = [open_scene(t, width, height, arrow_scale) for t in tracks]
    try:
        cams = [{c: camera(sc, c) for c in cameras} for sc in scenes]
        for i in range(n):
            rows = []
            for sc, views, label in zip(scenes, cams, labels, strict=True):
                t = sc.track
                last = t.n_finite - 1
                j = min(i, last)  # a shorter or diverged run holds its last good frame
                crank = np.degrees(t.out.shaft[j, t.layout.leg_motor[0]]) % 360
                tiles = []
                for c in cameras:
                    pose(sc, j, views[c])
                    note = [f"{label}  [{c}]", f"t = {t.time[j]:.3f} s  (x1/{slow:g})  front crank {crank:05.1f} deg",
                            f"pads FL FR RL RR: {' '.join(sc.states)}; arrows {arrow_scale * 1e3:g} mm/N"]
                    if j < i and last < len(t.time) - 1:
                        note.append(f"diverged at t = {t.time[last + 1]:.3f} s")
                    tiles.append(_overlay(sc.renderer.render(), note))
                rows.append(np.concatenate(tiles, axis=1))
            frame = np.concatenate(rows, axis=0)
            # H.264 in yuv420p needs even sides
            yield np.pad(frame, ((0, frame.shape[0] % 2), (0, frame.shape[1] % 2), (0, 0)), mode="edge")
    finally:
        for sc in scenes:
            sc.renderer.close()


def _ffmpeg() -> str | None:
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return None


def write(path: Path, film, fps: float) -> tuple[Path, int]:
    """Write frames (an iterable of (H, W, 3) uint8) as MP4 (H.264) or GIF, by suffix; return (path, frames).

    An MP4 without ffmpeg falls back to GIF.  The file appears only when complete (written
    beside it, then renamed).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".mp4" and _ffmpeg() is None:
        path = path.with_suffix(".gif")
        print(f"wr-jax render: no ffmpeg (pip install imageio-ffmpeg); writing {path} instead", file=sys.stderr)
    partial = path.with_name(f".{path.stem}.partial{path.suffix}")
    n, writer = 0, None
    try:
        if path.suffix.lower() == ".mp4":
            import imageio_ffmpeg

            for frame in film:
                if writer is None:
                    h, w = frame.shape[:2]
                    writer = imageio_ffmpeg.write_frames(
                        str(partial), (w, h), fps=fps, codec="libx264", pix_fmt_out="yuv420p", macro_block_size=1,
                        quality=7, ffmpeg_log_level="error")
                    with warnings.catch_warnings():
                        # JAX warns at every fork; this one only execs ffmpeg (imageio-ffmpeg's preexec_fn)
                        warnings.filterwarnings("ignore", "os.fork", RuntimeWarning)
                        writer.send(None)
                writer.send(np.ascontiguousarray(frame))
                n += 1
            writer.close()
        else:
            from PIL import Image

            images = [Image.fromarray(f) for f in film]
            n = len(images)
            images[0].save(partial, format="GIF", save_all=True, append_images=images[1:], duration=1000.0 / fps,
                           loop=0, optimize=True)
        os.replace(partial, path)
    finally:
        if writer is not None:
            writer.close()  # ends ffmpeg (a no-op after the normal close)
        partial.unlink(missing_ok=True)
    return path, n


FILM_SUFFIXES = (".mp4", ".gif")


def render(cfg, points: list[dict], out: str | Path | None = None, *, cameras=("side",), size=(480, 360),
           fps: float = 30.0, slow: float | None = None, duration: float | None = None,
           arrow_scale: float = 0.03) -> Film:
    """Simulate each point of ``cfg`` and write one film of them side by side; return what was written.

    ``points`` are dicts of sweepable keys (``{"frequency": 9, "footpad": "compliant"}``); the
    film lasts ``duration`` simulated seconds (default: the longest point's experiment horizon).
    """
    from .scene import check_gl
    from .traces import horizon, point_config, record

    cfg = config_mod.load(cfg) if isinstance(cfg, (str, Path)) else cfg
    points = [dict(p) for p in points] or [{}]
    bad = [c for c in cameras if c not in CAMERA_NAMES]
    if bad or not cameras:
        raise config_mod.ConfigError(f"--camera {','.join(cameras)!r}: allowed are {', '.join(CAMERA_NAMES)}")
    if out is not None and Path(out).suffix.lower() not in FILM_SUFFIXES:
        raise config_mod.ConfigError(f"--out {str(out)!r}: a film is written as {' or '.join(FILM_SUFFIXES)} (by its "
                                     f"suffix), not {Path(out).suffix or 'a name without a suffix'!r}")
    if min(size) < 16 or max(size) > 4096:
        raise config_mod.ConfigError(f"--size {size[0]}x{size[1]}: allowed are 16 to 4096 pixels a side")
    for name, v in (("--fps", fps), ("--slow", slow), ("--duration", duration), ("--arrow-scale", arrow_scale)):
        if v is not None and not (v > 0 and math.isfinite(v)):
            raise config_mod.ConfigError(f"{name} {v}: allowed is a positive number")
    runs = [point_config(cfg, p, f"--at {slug(p)}") for p in points]
    dt = {c.sim.timestep for c in runs}
    if len(dt) > 1:
        raise config_mod.ConfigError(f"--at: the points' sim.timestep differ ({sorted(dt)}); a film needs one")
    dt = dt.pop()
    slow = DEFAULT_SLOW[cfg.experiment] if slow is None else slow
    duration = max(horizon(c) for c in runs) if duration is None else duration
    every, fps = frame_step(dt, fps, slow)
    check_gl()  # before minutes of simulation
    n_frames = max(2, math.ceil(duration / (every * dt)))
    t0 = time.perf_counter()
    tracks = [record(c, n_frames, every) for c in runs]
    t1 = time.perf_counter()
    film = frames(tracks, [_label(p) for p in points], list(cameras), size, arrow_scale, slow)
    path = Path(out) if out else Path("sweeps") / cfg.name / "films" / ("+".join(slug(p) for p in points) + ".mp4")
    path, n = write(path, film, fps)
    return Film(path, n, fps, n / fps, n_frames * every * dt, time.perf_counter() - t1, t1 - t0)


def _points(groups: list[list[str]]) -> list[dict]:
    return [{k: config_mod.read_yaml(v) for k, v in config_mod.key_values(group, "--at")} for group in groups]


def _size(text: str) -> tuple[int, int]:
    w, sep, h = text.lower().partition("x")
    if not (sep and w.isdigit() and h.isdigit()):
        raise config_mod.ConfigError(f"--size {text!r}: expected WIDTHxHEIGHT in pixels, e.g. 480x360")
    return int(w), int(h)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="wr-jax render", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("config", help="YAML config or a shipped config's name (e.g. lift)")
    ap.add_argument("--at", action="append", nargs="+", default=[], metavar="KEY=VALUE",
                    help="one point (repeat --at for films side by side)")
    ap.add_argument("--out", help="film file, .mp4 or .gif (default sweeps/<name>/films/<point>.mp4)")
    ap.add_argument("--camera", default="side", help=f"comma-separated views from {', '.join(CAMERA_NAMES)}")
    ap.add_argument("--size", default="480x360", help="pixels of each view, WIDTHxHEIGHT")
    ap.add_argument("--fps", type=float, default=30.0, help="target frames per second of film")
    ap.add_argument("--slow", type=float,
                    help="slow-motion factor (default 10 fixed base, 2 vertical and roll, 4 pitch and free)")
    ap.add_argument("--duration", type=float, help="simulated seconds (default: the experiment's horizon)")
    ap.add_argument("--arrow-scale", type=float, default=0.03, help="force arrows, metres per newton")
    ap.add_argument("--figures", action="store_true", help="also draw the foot-path and force-vs-phase figures")
    args = ap.parse_args(argv)
    try:
        import mujoco  # noqa: F401  (it picks its OpenGL backend on import, and fails there for a missing one)
    except Exception as err:
        print(f"wr-jax render: error: mujoco does not import with MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r} "
              f"({type(err).__name__}: {err}); use MUJOCO_GL=egl with Mesa's EGL (Debian: apt install libegl1)",
              file=sys.stderr)
        return 2
    try:
        cfg = config_mod.load(args.config)
        points = _points(args.at)
        film = render(cfg, points, args.out, cameras=tuple(c.strip() for c in args.camera.split(",")),
                      size=_size(args.size), fps=args.fps, slow=args.slow, duration=args.duration,
                      arrow_scale=args.arrow_scale)
    except config_mod.ConfigError as err:
        print(f"wr-jax render: error: {err}", file=sys.stderr)
        return 2
    except RuntimeError as err:
        from .scene import RenderError

        if not isinstance(err, RenderError):
            raise
        print(f"wr-jax render: error: {err}", file=sys.stderr)
        return 2
    mb = film.path.stat().st_size / 1e6
    print(f"wrote {film.path}: {film.frames} frames, {film.seconds:.1f} s of film at {film.fps:.1f} fps "
          f"({film.simulated_s:.3f} s simulated; simulate {film.simulate_s:.1f} s, render {film.render_s:.1f} s; "
          f"{mb:.2f} MB)")
    if args.figures:
        from .footpath import foot_path_figure, force_phase_figure
        from .traces import horizon, point_config, record

        for p in points or [{}]:
            c = point_config(cfg, p)
            stem = film.path.parent / (slug(p) or "default")
            track = record(c, int(np.ceil(horizon(c) / c.sim.timestep)))
            figures = [Path(f"{stem}.footpath.png"), Path(f"{stem}.forces.png")]
            foot_path_figure(track, figures[0])
            force_phase_figure(track, figures[1])
            print("wrote " + ", ".join(map(str, figures)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
