"""Films: ``wr-jax render CONFIG --at frequency=9 height=0.05 footpad=compliant [--at ...]``.

Each ``--at`` is one point (any sweepable keys, by axis name or dotted key; the rest from the
config); several points play side by side, one row each, one column per camera.  The point is
simulated with the sweep's own step (``rollout.track``: the state every ``every`` steps), then
drawn through ``scene`` (MuJoCo's Renderer).  MP4 (H.264, through imageio-ffmpeg's bundled ffmpeg)
or GIF (Pillow), by the file's suffix; where no ffmpeg can run, an .mp4 request writes a GIF and
says so.

Playback: ``--slow S`` plays the film S times slower than simulated time (default 10 for the
fixed base, whose crank cycles last ~0.1 s, 2 for vertical and roll, 4 for pitch and free).  Exit
status 2 for input that cannot be used or no OpenGL backend.
"""

from __future__ import annotations

import math
import os
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from wr_jax import config as config_mod
from wr_jax import experiments
from wr_jax.config import grid

CAMERA_NAMES = (
    "side",
    "front",
    "follow",
)  # scene._VIEW's keys, here so that --help needs no MuJoCo


@dataclass(frozen=True)
class Film:
    path: Path
    frames: int
    fps: float
    seconds: float  # of film
    simulated_s: float
    render_s: float  # wall time spent rendering and encoding (simulation excluded)
    simulate_s: float


def frame_step(dt: float, fps: float, slow: float) -> tuple[int, float]:
    """(steps per frame, exact fps) so that the film plays ``slow`` times slower than simulated
    time."""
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
    size = max(10, h // 22)
    font = ImageFont.load_default(size=size)
    y = 4
    for line in lines:
        draw.text((6, y), line, fill=(20, 20, 20), font=font)
        y += int(size * 1.25)
    return np.asarray(img)


def frames(tracks, labels, cameras, size, arrow_scale, slow):
    """Yield (H, W, 3) uint8 frames: every track's views tiled, rows = tracks, columns = cameras.

    A generator (one renderer per track, all open at once), so a long film is never held in memory.
    """
    from wr_jax.output.scene import camera, open_scene, pose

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
                    note = [
                        f"{label}  [{c}]",
                        f"t = {t.time[j]:.3f} s  (x1/{slow:g})  front crank {crank:05.1f} deg",
                        f"pads FL FR RL RR: {' '.join(sc.states)}; arrows {arrow_scale * 1e3:g} "
                        "mm/N",
                    ]
                    if j < i and last < len(t.time) - 1:
                        note.append(f"diverged at t = {t.time[last + 1]:.3f} s")
                    tiles.append(_overlay(sc.renderer.render(), note))
                rows.append(np.concatenate(tiles, axis=1))
            frame = np.concatenate(rows, axis=0)
            # H.264 in yuv420p needs even sides
            yield np.pad(
                frame, ((0, frame.shape[0] % 2), (0, frame.shape[1] % 2), (0, 0)), mode="edge"
            )
    finally:
        for sc in scenes:
            sc.renderer.close()


def _ffmpeg() -> str | None:
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return None


def gif_frame_ms(fps: float) -> int:
    """The frame duration a GIF can hold nearest 1/``fps``: whole hundredths of a second (at least
    2: browsers slow shorter ones to 10), in ms.  An integer: Pillow truncates its duration to
    10 ms, so 1000 / 33.33 (29.99...) would be written as 20 ms."""
    return 10 * max(2, round(100.0 / fps))


def gif_fps(fps: float) -> float:
    """The frame rate a GIF of ``fps`` plays at (``gif_frame_ms``)."""
    return 1000.0 / gif_frame_ms(fps)


def write(path: Path, film, fps: float) -> tuple[Path, int, float]:
    """Write frames (an iterable of (H, W, 3) uint8) as MP4 (H.264) or GIF, by suffix; return (path,
    frames, the frame rate written: a GIF's is ``gif_fps``).

    An MP4 without ffmpeg falls back to GIF.  The file appears only when complete (written
    beside it, then renamed).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".mp4" and _ffmpeg() is None:
        path = path.with_suffix(".gif")
        print(
            f"wr-jax render: no ffmpeg (pip install imageio-ffmpeg); writing {path} instead",
            file=sys.stderr,
        )
    partial = path.with_name(f".{path.stem}.partial{path.suffix}")
    n, writer = 0, None
    try:
        if path.suffix.lower() == ".mp4":
            import imageio_ffmpeg

            for frame in film:
                if writer is None:
                    h, w = frame.shape[:2]
                    writer = imageio_ffmpeg.write_frames(
                        str(partial),
                        (w, h),
                        fps=fps,
                        codec="libx264",
                        pix_fmt_out="yuv420p",
                        macro_block_size=1,
                        quality=7,
                        ffmpeg_log_level="error",
                    )
                    with warnings.catch_warnings():
                        # JAX warns at every fork; this one only execs ffmpeg (imageio-ffmpeg's
                        # preexec_fn)
                        warnings.filterwarnings("ignore", "os.fork", RuntimeWarning)
                        writer.send(None)
                writer.send(np.ascontiguousarray(frame))
                n += 1
            if writer is not None:  # None for a film without frames
                writer.close()
        else:
            from PIL import Image

            images = [Image.fromarray(f) for f in film]
            n = len(images)
            images[0].save(
                partial,
                format="GIF",
                save_all=True,
                append_images=images[1:],
                duration=gif_frame_ms(fps),  # whole 10 ms: what the file holds
                loop=0,
                optimize=True,
            )
        os.replace(partial, path)
    finally:
        if writer is not None:
            writer.close()  # ends ffmpeg (a no-op after the normal close)
        partial.unlink(missing_ok=True)
    return path, n, gif_fps(fps) if path.suffix.lower() == ".gif" else fps


FILM_SUFFIXES = (".mp4", ".gif")


def render(
    cfg,
    points: list[dict],
    out: str | Path | None = None,
    *,
    cameras=("side",),
    size=(480, 360),
    fps: float = 30.0,
    slow: float | None = None,
    duration: float | None = None,
    arrow_scale: float = 0.03,
) -> Film:
    """Simulate each point of ``cfg`` and write one film of them side by side; return what was
    written.

    ``points`` are dicts of sweepable keys (``{"frequency": 9, "footpad": "compliant"}``); the
    film lasts ``duration`` simulated seconds (default: the longest point's experiment horizon).
    """
    from wr_jax.engine.traces import horizon, point_config, record
    from wr_jax.output.scene import check_gl

    cfg = config_mod.load(cfg) if isinstance(cfg, (str, Path)) else cfg
    points = [dict(p) for p in points] or [{}]
    bad = [c for c in cameras if c not in CAMERA_NAMES]
    if bad or not cameras:
        raise config_mod.ConfigError(
            f"--camera {','.join(cameras)!r}: allowed are {', '.join(CAMERA_NAMES)}"
        )
    if out is not None and Path(out).suffix.lower() not in FILM_SUFFIXES:
        raise config_mod.ConfigError(
            f"--out {str(out)!r}: a film is written as {' or '.join(FILM_SUFFIXES)} (by its "
            f"suffix), not {Path(out).suffix or 'a name without a suffix'!r}"
        )
    if min(size) < 16 or max(size) > 4096:
        raise config_mod.ConfigError(
            f"--size {size[0]}x{size[1]}: allowed are 16 to 4096 pixels a side"
        )
    for name, v in (
        ("--fps", fps),
        ("--slow", slow),
        ("--duration", duration),
        ("--arrow-scale", arrow_scale),
    ):
        if v is not None and not (v > 0 and math.isfinite(v)):
            raise config_mod.ConfigError(f"{name} {v}: allowed is a positive number")
    runs = [point_config(cfg, p, f"--at {grid.slug(p)}") for p in points]
    steps = {c.sim.timestep for c in runs}
    if len(steps) > 1:
        raise config_mod.ConfigError(
            f"--at: the points' sim.timestep differ ({sorted(steps)}); a film needs one"
        )
    dt = steps.pop()
    slow = experiments.get(cfg.experiment).slow if slow is None else slow
    duration = max(horizon(c) for c in runs) if duration is None else duration
    every, fps = frame_step(dt, fps, slow)
    check_gl()  # before minutes of simulation
    n_frames = max(2, math.ceil(duration / (every * dt)))
    t0 = time.perf_counter()
    tracks = [record(c, n_frames, every) for c in runs]
    t1 = time.perf_counter()
    film = frames(tracks, [_label(p) for p in points], list(cameras), size, arrow_scale, slow)
    path = (
        Path(out)
        if out
        else Path("sweeps") / cfg.name / "films" / ("+".join(grid.slug(p) for p in points) + ".mp4")
    )
    path, n, fps = write(path, film, fps)
    return Film(path, n, fps, n / fps, n_frames * every * dt, time.perf_counter() - t1, t1 - t0)


def figures(cfg, points: list[dict], folder: Path) -> list[list[Path]]:
    """The foot-path and force-vs-phase figures of each point (``footpath``), beside its film."""
    from wr_jax.engine.traces import horizon, point_config, record
    from wr_jax.output.footpath import foot_path_figure, force_phase_figure

    written = []
    for p in points or [{}]:
        c = point_config(cfg, p)
        stem = folder / (grid.slug(p) or "default")
        track = record(c, int(np.ceil(horizon(c) / c.sim.timestep)))
        paths = [Path(f"{stem}.footpath.png"), Path(f"{stem}.forces.png")]
        foot_path_figure(track, paths[0])
        force_phase_figure(track, paths[1])
        written.append(paths)
    return written
