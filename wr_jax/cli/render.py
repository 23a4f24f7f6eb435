"""Films: ``wr-jax render CONFIG --at frequency=9 height=0.05 footpad=compliant [--at ...]``.

Each ``--at`` is one point (any sweepable keys, by axis name or dotted key; the rest from the
config); several points play side by side, one row each, one column per camera.  MP4 or GIF by
the file's suffix (docs/render.md).  ``--slow S`` plays the film S times slower than simulated
time (default: the experiment's own).  Exit status 2 for input that cannot be used or no OpenGL
backend.
"""

from __future__ import annotations

import argparse
import os

from wr_jax import config as config_mod
from wr_jax.cli import CommandError
from wr_jax.output.film import CAMERA_NAMES

HELP = "a film of simulated points (MP4 or GIF)"


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("config", help="YAML config or a shipped config's name (e.g. lift)")
    ap.add_argument(
        "--at",
        action="append",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="one point (repeat --at for films side by side)",
    )
    ap.add_argument(
        "--out", help="film file, .mp4 or .gif (default sweeps/<name>/films/<point>.mp4)"
    )
    ap.add_argument(
        "--camera", default="side", help=f"comma-separated views from {', '.join(CAMERA_NAMES)}"
    )
    ap.add_argument("--size", default="480x360", help="pixels of each view, WIDTHxHEIGHT")
    ap.add_argument("--fps", type=float, default=30.0, help="target frames per second of film")
    ap.add_argument("--slow", type=float, help="slow-motion factor (default: the experiment's)")
    ap.add_argument(
        "--duration", type=float, help="simulated seconds (default: the experiment's horizon)"
    )
    ap.add_argument(
        "--arrow-scale", type=float, default=0.03, help="force arrows, metres per newton"
    )
    ap.add_argument(
        "--figures", action="store_true", help="also draw the foot-path and force-vs-phase figures"
    )


def _size(text: str) -> tuple[int, int]:
    w, sep, h = text.lower().partition("x")
    if not (sep and w.isdigit() and h.isdigit()):
        raise CommandError(f"--size {text!r}: expected WIDTHxHEIGHT in pixels, e.g. 480x360")
    return int(w), int(h)


def run(args: argparse.Namespace) -> int:
    cfg = config_mod.load(args.config)
    points = [config_mod.set_values(group, "--at") for group in args.at]
    size = _size(args.size)
    try:
        import mujoco  # noqa: F401  (it picks its OpenGL backend on import, and fails there for a missing one)
    except Exception as err:
        raise CommandError(
            f"mujoco does not import with MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r} "
            f"({type(err).__name__}: {err}); use MUJOCO_GL=egl with Mesa's EGL "
            "(Debian: apt install libegl1)"
        ) from None
    from wr_jax.output.film import render
    from wr_jax.output.scene import RenderError

    try:
        film = render(
            cfg,
            points,
            args.out,
            cameras=tuple(c.strip() for c in args.camera.split(",")),
            size=size,
            fps=args.fps,
            slow=args.slow,
            duration=args.duration,
            arrow_scale=args.arrow_scale,
        )
    except RenderError as err:
        raise CommandError(str(err)) from None
    mb = film.path.stat().st_size / 1e6
    print(
        f"wrote {film.path}: {film.frames} frames, {film.seconds:.1f} s of film at {film.fps:.1f} "
        "fps "
        f"({film.simulated_s:.3f} s simulated; simulate {film.simulate_s:.1f} s, render "
        f"{film.render_s:.1f} s; "
        f"{mb:.2f} MB)"
    )
    if args.figures:
        from wr_jax.output.film import figures

        for written in figures(cfg, points, film.path.parent):
            print("wrote " + ", ".join(map(str, written)))
    return 0
