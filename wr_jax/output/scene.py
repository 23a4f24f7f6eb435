"""The MuJoCo scene of a recorded ``traces.Track``: cameras, water, pad colours, force arrows,
projection.

A posed frame shows the robot as compiled, the free surface as a translucent slab whose top face
is the water line (over an unlit backdrop), every pad coloured by its state (in air / pushing /
pulling out) and the water force on it as an arrow (``arrow_scale`` metres per newton).
``project`` maps world points to pixels through the scene's camera (the tests check it against
segmentation renders).

OpenGL: MuJoCo picks its backend from ``MUJOCO_GL`` when ``mujoco`` is first imported; wr_jax
sets ``egl`` on Linux when it is unset (``wr_jax/__init__.py``), which renders offscreen on a
CPU (Mesa) or a GPU (the driver).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from wr_jax.engine.traces import Track

STATES = ("air", "push", "pull")
STATE_NAMES = {"air": "in air", "push": "pushing", "pull": "pulling out"}
PAD_RGBA = {
    "air": (0.75, 0.75, 0.75, 1.0),
    "push": (0.90, 0.20, 0.15, 1.0),
    "pull": (0.10, 0.80, 0.25, 1.0),
}
WATER_RGBA = (0.20, 0.45, 0.80, 0.35)
ARROW_RGBA = (0.05, 0.05, 0.05, 1.0)  # dark: it stays legible under the water's tint
ARROW_WIDTH = 0.002  # m
SKY_RGBA = (0.86, 0.90, 0.95, 1.0)
# azimuth, elevation (deg) and distance (x the model's extent) of each view; x is forward, so
# 'side' sees the robot run to the right with the water line edge-on, 'front' sees it coming
_VIEW = {"side": (90.0, 0.0, 1.1), "front": (180.0, -5.0, 0.9), "follow": (90.0, 0.0, 1.1)}


class RenderError(RuntimeError):
    """No OpenGL context could be made (the message says what to install or set)."""


def pad_geoms(mj: mujoco.MjModel, track: Track) -> np.ndarray:
    """(4,) id of each pad's disc (the cylinder geom of the pad's coupler body)."""
    disc = mj.geom_type == mujoco.mjtGeom.mjGEOM_CYLINDER
    return np.array(
        [np.flatnonzero(disc & (mj.geom_bodyid == body))[0] for body in track.layout.pad_body]
    )


def pad_states(force: ArrayLike, normal: ArrayLike, velocity: ArrayLike) -> list[str]:
    """State of each pad: 'air' (no water force), 'push' (face moving into the water), 'pull'.

    The same sign rule as the water wrench: a wet part pushes while v_n = n . v >= 0.
    """
    wet = np.linalg.norm(np.asarray(force), axis=-1) > 0
    v_n = np.einsum("ki,ki->k", np.asarray(normal), np.asarray(velocity))
    return ["air" if not w else "push" if v >= 0 else "pull" for w, v in zip(wet, v_n, strict=True)]


@dataclass
class Scene:
    """A renderer over one track's model, its data, and what the last ``pose`` put in the scene."""

    track: Track
    renderer: mujoco.Renderer
    data: mujoco.MjData
    pads: np.ndarray
    arrow_scale: float
    states: list[str] | None = None
    arrows: list[tuple[np.ndarray, np.ndarray]] | None = (
        None  # (from, to) of each drawn force arrow
    )


def _context_error(err: Exception) -> RenderError:
    return RenderError(
        f"cannot make an OpenGL context for rendering ({type(err).__name__}: {err}); MuJoCo reads "
        "MUJOCO_GL "
        "when first imported: set MUJOCO_GL=egl before Python starts (or import wr_jax before "
        "mujoco) and "
        "install Mesa's EGL (Debian: apt install libegl1 libgl1), or use MUJOCO_GL=osmesa with "
        "libosmesa6"
    )


def check_gl() -> None:
    """Raise ``RenderError`` now, before any simulation, if no OpenGL context can be made."""
    mj = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
    try:
        with warnings.catch_warnings():  # GLFW warns before it fails; the error says it all
            warnings.simplefilter("ignore")
            mujoco.Renderer(mj, height=16, width=16).close()
    except Exception as err:  # no display, no EGL/OSMesa library, a bad MUJOCO_GL ...
        raise _context_error(err) from None


def open_scene(track: Track, width: int, height: int, arrow_scale: float = 0.03) -> Scene:
    mj = track.model
    mj.vis.global_.offwidth = max(mj.vis.global_.offwidth, width)
    mj.vis.global_.offheight = max(mj.vis.global_.offheight, height)
    mj.vis.headlight.ambient[:] = (
        0.45  # the model's one overhead light leaves the legs' sides black
    )
    mj.vis.headlight.diffuse[:] = 0.55
    try:
        renderer = mujoco.Renderer(mj, height=height, width=width)
    except Exception as err:
        raise _context_error(err) from None
    return Scene(track, renderer, mujoco.MjData(mj), pad_geoms(mj, track), arrow_scale)


def camera(scene: Scene, name: str) -> mujoco.MjvCamera:
    """The named view, aimed between the torso's start and the water line."""
    t, cam = scene.track, mujoco.MjvCamera()
    z0 = 0.0 if t.layout.torso_z_dof < 0 else float(t.qpos[0, t.layout.torso_z_dof])
    cam.azimuth, cam.elevation, reach = _VIEW[name]
    cam.distance = reach * float(t.model.stat.extent)
    if name == "follow" and t.layout.torso_z_dof >= 0:
        cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        cam.trackbodyid = 1
    else:
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = (0.0, 0.0, 0.5 * (z0 + t.surface_z))
    return cam


def pose(scene: Scene, i: int, cam: mujoco.MjvCamera, decorate: bool = True) -> mujoco.MjvScene:
    """Put frame ``i`` of the track in the scene: the robot, the water, pad colours, force arrows.

    ``decorate=False`` leaves out the backdrop, the water and the arrows (for segmentation renders,
    where the water slab would hide the submerged pads).
    """
    t, d, r = scene.track, scene.data, scene.renderer
    d.qpos[:] = t.qpos[i]
    mujoco.mj_forward(t.model, d)
    r.update_scene(d, camera=cam)
    s = r.scene
    normals = d.site_xmat[t.layout.pad_site].reshape(4, 3, 3)[:, :, 2]
    force = t.out.pad_force[i]
    scene.states = pad_states(force, normals, t.out.pad_vel[i])
    for g in s.geoms[: s.ngeom]:
        if g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.objid in scene.pads:
            g.rgba[:] = PAD_RGBA[scene.states[int(np.flatnonzero(scene.pads == g.objid)[0])]]
    scene.arrows = []
    if not decorate:
        return s
    # Both boxes are aligned with the view: x along the camera's horizontal gaze.  The water's near
    # face stands between the camera and the robot (a camera inside a box would see it from within).
    span = 4.0 * float(t.model.stat.extent)
    az = np.radians(cam.azimuth)
    gaze = np.array([np.cos(az), np.sin(az), 0.0])
    frame = np.column_stack([gaze, [-gaze[1], gaze[0], 0.0], [0.0, 0.0, 1.0]]).ravel()
    look = np.asarray(cam.lookat)
    near = 0.7 * cam.distance
    back = _add(
        s,
        mujoco.mjtGeom.mjGEOM_BOX,
        size=(span, 4 * span, 4 * span),
        rgba=SKY_RGBA,
        pos=look + (cam.distance + 2 * span) * gaze,
        mat=frame,
    )
    back.emission = 1.0  # unlit: a uniform sky for the translucent water to blend with
    water = look - near * gaze + 0.5 * (near + span) * gaze
    sea = _add(
        s,
        mujoco.mjtGeom.mjGEOM_BOX,
        size=(0.5 * (near + span), span, span),
        rgba=WATER_RGBA,
        pos=(water[0], water[1], t.surface_z - span),
        mat=frame,
    )
    sea.emission, sea.specular = 0.6, 0.0  # nearly unlit: the spotlight's cone would band its faces
    start = d.site_xpos[t.layout.pad_site]
    for k in range(4):
        magnitude = float(np.linalg.norm(force[k]))
        if magnitude == 0.0:
            continue
        end = start[k] + scene.arrow_scale * force[k]
        g = _add(s, mujoco.mjtGeom.mjGEOM_ARROW, size=(0, 0, 0), rgba=ARROW_RGBA, pos=(0, 0, 0))
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, ARROW_WIDTH, start[k], end)
        scene.arrows.append((start[k].copy(), end))
    return s


def _add(s: mujoco.MjvScene, kind, size, rgba, pos, mat=None) -> mujoco.MjvGeom:
    if s.ngeom >= s.maxgeom:
        raise RenderError(f"the scene holds at most {s.maxgeom} geoms")
    g = s.geoms[s.ngeom]
    mat = np.eye(3).ravel() if mat is None else np.asarray(mat, float)
    mujoco.mjv_initGeom(
        g, kind, np.asarray(size, float), np.asarray(pos, float), mat, np.asarray(rgba, np.float32)
    )
    g.category = mujoco.mjtCatBit.mjCAT_DECOR
    s.ngeom += 1
    return g


def project(s: mujoco.MjvScene, points: np.ndarray, width: int, height: int) -> np.ndarray:
    """(n, 2) pixel coordinates (column, row from the top) of world points in the scene's camera.

    The camera is the mean of the scene's two (stereo) GL cameras; the frustum's half-width
    follows the image's aspect ratio, as ``mjr_render`` makes it when ``frustum_width`` is 0.
    """
    cams = [s.camera[0], s.camera[1]]
    pos = np.mean([c.pos for c in cams], axis=0)
    fwd = np.mean([c.forward for c in cams], axis=0)
    up = np.mean([c.up for c in cams], axis=0)
    c = cams[0]
    right = np.cross(fwd, up)
    rel = np.atleast_2d(points) - pos
    depth = rel @ fwd
    x = (rel @ right) * c.frustum_near / depth
    y = (rel @ up) * c.frustum_near / depth
    half_h = 0.5 * (c.frustum_top - c.frustum_bottom)
    half_w = c.frustum_width if c.frustum_width > 0 else half_h * width / height
    u = (x - c.frustum_center + half_w) / (2 * half_w) * width
    v = (c.frustum_top - y) / (2 * half_h) * height
    return np.stack([u, v], axis=-1)
