"""Films and gait figures (issue 17): frames, projection, arrows, encoders, the command line."""

import os
import subprocess
import sys

import imageio_ffmpeg
import jax
import mujoco
import numpy as np
import pytest
from PIL import Image, ImageSequence

from wr_jax import config
from wr_jax.backends._mjx import put_model
from wr_jax.backends.rollout import trajectory
from wr_jax.cli import main
from wr_jax.config import grid
from wr_jax.engine import traces
from wr_jax.engine.batch import cast
from wr_jax.output import film, footpath, scene
from wr_jax.physics.params import run_params, static_of

POINT = {"frequency": 9.0, "height": 0.05, "footpad": "compliant"}
DURATION = 0.03  # s: 9 frames of 7 steps at 30 fps, 10x slow


@pytest.fixture(scope="module")
def cfg():
    return config.load("configs/lift.yaml")


@pytest.fixture(scope="module")
def made(cfg, tmp_path_factory):
    out = tmp_path_factory.mktemp("film") / "f.mp4"
    return film.render(cfg, [POINT], out, size=(64, 48), duration=DURATION)


@pytest.fixture(scope="module")
def rec(cfg, made):
    """The same point, recorded as render() records it (the compiled track is reused)."""
    every, _ = film.frame_step(cfg.sim.timestep, 30.0, 10.0)
    return traces.record(traces.point_config(cfg, POINT), made.frames, every)


def _read_mp4(path, w, h):
    """Decode with the ffmpeg binary itself (imageio-ffmpeg's reader leaves its pipes open)."""
    raw = subprocess.run(
        [
            imageio_ffmpeg.get_ffmpeg_exe(),
            "-loglevel",
            "error",
            "-i",
            str(path),
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "-",
        ],
        capture_output=True,
        check=True,
    ).stdout
    return np.frombuffer(raw, np.uint8).reshape(-1, h, w, 3)


def test_frame_step_plays_slow_times_slower():
    every, fps = film.frame_step(5e-4, 30.0, 10.0)
    assert every == 7 and every * 5e-4 * 10.0 * fps == pytest.approx(1.0)
    assert film.frame_step(5e-4, 30.0, 1000.0)[0] == 1  # never fewer than one step per frame


def test_slug_is_independent_of_key_order():
    assert grid.slug({"height": 0.05, "frequency": 9.0}) == grid.slug(
        {"frequency": 9, "height": 0.05}
    )
    assert grid.slug({"frequency": 9.0, "footpad": "rigid"}) == "footpad=rigid_frequency=9"


def test_film_has_the_expected_frames_not_blank_and_moving(made, cfg):
    every, fps = film.frame_step(cfg.sim.timestep, 30.0, 10.0)
    n = int(np.ceil(DURATION / (every * cfg.sim.timestep)))
    assert made.frames == n and made.fps == pytest.approx(fps)
    frames = _read_mp4(made.path, 64, 48)
    assert frames.shape == (n, 48, 64, 3)
    assert all(f.std() > 20 for f in frames)  # robot, water and sky: far from one flat colour
    change = np.abs(frames[-1].astype(int) - frames[0].astype(int)).mean()
    assert change > 1.0  # the legs moved


def test_track_is_the_sweeps_step_sampled_every_k_steps(rec):
    """The film's frames are every k-th step of the per-step trajectory (the sweep's ``step``)."""
    c = rec.cfg
    every = round(rec.time[1] / c.sim.timestep)
    static = static_of(c, rec.layout)
    m = cast(put_model(rec.model), np.float32)  # the model traces.record runs
    p = jax.tree.map(lambda x: np.asarray(x[0], np.float32), run_params(c))
    each = jax.jit(lambda m, p: trajectory(m, p, static, every * len(rec.time)))(m, p)
    # The same steps in two XLA programs (a scan of scans, a flat scan): float32 rounding of
    # differently fused arithmetic (measured 6e-7 relative), far below one step's change.
    forces, shafts = np.asarray(each.pad_force), np.asarray(each.shaft)
    np.testing.assert_allclose(rec.out.pad_force, forces[::every], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(rec.out.shaft, shafts[::every], rtol=1e-5, atol=1e-6)
    assert np.abs(rec.out.shaft - shafts[1::every]).max() > 1e-3  # one step later is told apart
    assert rec.qpos.shape == (len(rec.time), rec.model.nq) and np.isfinite(rec.qpos).all()


def _polygon_centroid(p):
    x, y = p[:, 0], p[:, 1]
    a = x * np.roll(y, -1) - np.roll(x, -1) * y
    return np.array([((x + np.roll(x, -1)) * a).sum(), ((y + np.roll(y, -1)) * a).sum()]) / (
        3 * a.sum()
    )


def test_projected_pad_matches_the_rendered_pad(rec):
    """Segmentation renders of each pad alone against ``project`` of the simulated pad.

    The disc is the simulated centre (MJX's pad position) plus radius r along the pad's axes; its
    projected rim is an ellipse whose area centroid must be the centroid of the pad's pixels.  (The
    projected centre itself sits ~1 px off that centroid for a near, tilted disc: perspective.)
    """
    w, h = 320, 240
    r = rec.cfg.water.radius
    rim = np.linspace(0.0, 2 * np.pi, 721)[:-1]
    sc = scene.open_scene(rec, w, h)
    sc.renderer.enable_segmentation_rendering()
    cam = scene.camera(sc, "front")  # the pads face it: hundreds of pixels each
    errors = []
    for i in (0, rec.n_finite // 2, rec.n_finite - 1):
        centre = rec.out.pad_pos[i] + np.array([0.0, 0.0, rec.surface_z])
        for k, geom in enumerate(sc.pads):
            s = scene.pose(sc, i, cam, decorate=False)
            for g in s.geoms[
                : s.ngeom
            ]:  # every other geom out of the way: nothing occludes the pad
                if g.objid != geom:
                    g.pos[:] = (0.0, 0.0, 1e3)
            seg = sc.renderer.render()
            rows, cols = np.nonzero(
                (seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM) & (seg[..., 0] == geom)
            )
            axes = sc.data.site_xmat[rec.layout.pad_site[k]].reshape(3, 3)
            disc = centre[k] + r * (
                np.cos(rim)[:, None] * axes[:, 0] + np.sin(rim)[:, None] * axes[:, 1]
            )
            predicted = _polygon_centroid(scene.project(s, disc, w, h))
            assert len(rows) > 150
            errors.append(np.linalg.norm(np.array([cols.mean(), rows.mean()]) + 0.5 - predicted))
    sc.renderer.close()
    assert max(errors) < 0.2  # pixels (measured <= 0.09), of pads 15-45 px across


def test_arrows_follow_the_simulated_forces(rec):
    sc = scene.open_scene(rec, 64, 48, arrow_scale=0.05)
    cam = scene.camera(sc, "side")
    drawn = 0
    for i in range(rec.n_finite):
        s = scene.pose(sc, i, cam)
        arrows = [g for g in s.geoms[: s.ngeom] if g.type == mujoco.mjtGeom.mjGEOM_ARROW]
        force = rec.out.pad_force[i]
        wet = np.flatnonzero(np.linalg.norm(force, axis=1) > 0)
        assert len(arrows) == len(wet)
        for g, k in zip(arrows, wet, strict=True):
            assert g.size[2] == pytest.approx(
                0.05 * np.linalg.norm(force[k]), rel=1e-5
            )  # length, m
            direction = np.asarray(g.mat).reshape(3, 3)[:, 2]
            np.testing.assert_allclose(direction, force[k] / np.linalg.norm(force[k]), atol=1e-5)
            np.testing.assert_allclose(g.pos, sc.data.site_xpos[rec.layout.pad_site[k]], atol=1e-6)
        drawn += len(wet)
    sc.renderer.close()
    assert drawn > 0


def test_pad_states_follow_the_wrench_sign_rule():
    n = np.array([[0, 0, 1.0]] * 3)
    f = np.array([[0, 0, 0.0], [0, 0, -1.0], [0, 0, 0.5]])
    v = np.array([[0, 0, -1.0], [0, 0, 1.0], [0, 0, -1.0]])
    assert scene.pad_states(f, n, v) == ["air", "push", "pull"]


def test_gif_and_the_mp4_fallback(tmp_path, monkeypatch):
    frames = np.random.default_rng(0).integers(0, 255, (5, 48, 64, 3), dtype=np.uint8)
    # 28.6 fps asked: a GIF holds whole 10 ms, so 30 ms frames (33.3 fps) are written and said
    gif, n, fps = film.write(tmp_path / "a.gif", iter(frames), 28.6)
    with Image.open(gif) as im:
        assert n == 5 and sum(1 for _ in ImageSequence.Iterator(im)) == 5
        assert im.info["duration"] == 30 and fps == pytest.approx(100 / 3)
    monkeypatch.setattr(film, "_ffmpeg", lambda: None)
    out, _, _ = film.write(tmp_path / "b.mp4", frames, 20.0)
    assert out.suffix == ".gif" and out.exists() and not (tmp_path / "b.mp4").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif", "b.gif"]  # no partial file left


def test_an_interrupted_film_leaves_no_file(tmp_path):
    def broken():
        yield np.zeros((48, 64, 3), np.uint8)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        film.write(tmp_path / "a.mp4", broken(), 20.0)
    assert list(tmp_path.iterdir()) == []


def test_gait_figures_cover_the_last_cycle(cfg, tmp_path):
    c = traces.point_config(cfg, {"frequency": 9.0, "height": 0.05})
    rec = traces.record(c, 400)
    idx = footpath._last_cycle(rec)
    assert abs(len(idx) - 1 / 9.0 / c.sim.timestep) < 1  # one whole crank cycle of steps
    angle = footpath.leg_crank_angle(rec)
    assert angle.shape == (400, 4) and angle.min() >= 0 and angle.max() < 360
    for draw, name in (
        (footpath.foot_path_figure, "a.png"),
        (footpath.force_phase_figure, "b.png"),
    ):
        with Image.open(draw(rec, tmp_path / name)) as im:
            assert im.size[0] > 500


def test_camera_names_are_the_views():
    assert set(film.CAMERA_NAMES) == set(scene._VIEW)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--at", "frequency=-1"], "frequency"),
        (["--at", "frequency"], "expected KEY=VALUE"),
        (["--camera", "top"], "allowed are side, front, follow"),
        (["--size", "10x10"], "16 to 4096"),
        (["--size", "big"], "WIDTHxHEIGHT"),
        (["--slow", "0"], "--slow"),
    ],
)
def test_bad_input_exits_2_naming_it(args, needle, capsys):
    assert main(["render", "lift", *args]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1


def test_no_opengl_backend_is_one_line_and_exit_2():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MUJOCO_GL"] = "glfw"  # GLFW needs a display, and there is none
    r = subprocess.run(
        [sys.executable, "-m", "wr_jax", "render", "lift"],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and "MUJOCO_GL=egl" in r.stderr


def test_render_refuses_an_unknown_suffix(tmp_path):
    for name in ("film.avi", "film"):
        proc = subprocess.run(
            [sys.executable, "-m", "wr_jax", "render", "lift", "--out", tmp_path / name],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert proc.returncode == 2 and "a film is written as .mp4 or .gif" in proc.stderr, (
            proc.stderr
        )
    assert list(tmp_path.iterdir()) == []
