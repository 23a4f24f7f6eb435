"""The hull (issue 34): buoyancy and drag on the underside, how they reach the free coordinates, the
sink rule."""

from __future__ import annotations

from types import SimpleNamespace

import jax
import numpy as np
import pytest
from conftest import fast_config

from wr_jax import config
from wr_jax.backends import exact
from wr_jax.config import grid
from wr_jax.engine import runner
from wr_jax.experiments import common
from wr_jax.experiments import vertical as settle
from wr_jax.physics import model
from wr_jax.physics.water import hull_wrench

RHO, G, CD = 1000.0, 9.81, 0.703
BOX = dict(
    length=0.30,
    width=0.0632,
    depth=0.015,
    height=0.025,
    drag_coefficient=CD,
    density=RHO,
    gravity=G,
)


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


@pytest.mark.parametrize("draft", [0.0005, 0.003, 0.0124, 0.040])
def test_buoyancy_of_a_level_box_at_rest_is_rho_g_v(draft):
    # Centre at depth - draft: the underside `draft` below the surface; at 40 mm the whole 25 mm box
    # is under.
    w = hull_wrench(
        np.array([0.0, 0.0, BOX["depth"] - draft]),
        np.eye(3),
        np.zeros(3),
        np.zeros(3),
        xp=np,
        **BOX,
    )
    volume = BOX["length"] * BOX["width"] * min(draft, BOX["height"])
    np.testing.assert_allclose(w.volume, volume, rtol=1e-6)
    np.testing.assert_allclose(w.force, [0.0, 0.0, RHO * G * volume], rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(w.torque, 0.0, atol=1e-12)
    np.testing.assert_allclose(w.clearance, -draft, rtol=1e-9)


def test_a_dry_hull_feels_nothing():
    w = hull_wrench(
        np.array([0.0, 0.0, 0.02]), np.eye(3), np.array([0.0, 0.0, -1.0]), np.zeros(3), xp=np, **BOX
    )
    assert w.volume == 0 and not np.any(w.force) and not np.any(w.torque)
    np.testing.assert_allclose(w.clearance, 0.005)


@pytest.mark.parametrize("v", [-0.4, 0.4])
def test_drag_resists_the_underside_both_ways(v):
    # Level, 3 mm under, moving vertically at v: buoyancy plus C_D rho S v|v| / 2 against the
    # motion.
    w = hull_wrench(
        np.array([0.0, 0.0, 0.012]), np.eye(3), np.array([0.0, 0.0, v]), np.zeros(3), xp=np, **BOX
    )
    s = BOX["length"] * BOX["width"]
    np.testing.assert_allclose(
        w.force[2], RHO * G * s * 0.003 - 0.5 * CD * RHO * s * v * abs(v), rtol=1e-9
    )


def test_a_pitched_hull_at_rest_rights_itself_by_its_first_moment():
    # Nose down by 2 deg, every cell wet: the column is linear along the body, so the cells' volume
    # is exact and the moment converges (midpoint rule, second order) to rho g times the first
    # moment.
    a = np.radians(2.0)
    centre = np.array([0.0, 0.0, 0.008])
    rot = _rot_y(a)  # +a about y turns the nose (+x) down
    half = BOX["length"] / 2
    xs = np.linspace(-half, half, 200_001)
    z = (
        centre[2] - xs * np.sin(a) - BOX["depth"] * np.cos(a)
    )  # the underside's height along the body
    assert z.max() < 0
    col = -z * np.cos(a) * BOX["width"]  # column x projected width per unit length along the body
    volume = np.trapezoid(col, xs)
    arm = xs * np.cos(a) - BOX["depth"] * np.sin(a)  # the cell's horizontal offset from the centre
    moment_y = (
        -RHO * G * np.trapezoid(col * arm, xs)
    )  # upward force ahead of the centre: nose up (-y)
    errors = []
    for cells in [(8, 2), (32, 2), (128, 2)]:
        w = hull_wrench(centre, rot, np.zeros(3), np.zeros(3), cells=cells, xp=np, **BOX)
        np.testing.assert_allclose(w.volume, volume, rtol=1e-6)
        errors.append(abs(w.torque[1] - moment_y) / abs(moment_y))
    assert errors[-1] < 2e-4 and errors[0] / errors[1] > 10  # second order in the cell count


def test_rolled_hull_converges_in_cells_to_the_wedge():
    # Rolled 20 deg with the water line across the underside: the wet part is a wedge whose volume
    # is the exact integral of the column over the underside's horizontal projection.
    a = np.radians(20.0)
    centre = np.array([0.0, 0.0, 0.012])
    rot = _rot_x(a)
    ys = np.linspace(-BOX["width"] / 2, BOX["width"] / 2, 400_001)
    z = centre[2] + ys * np.sin(a) - BOX["depth"] * np.cos(a)
    exact_v = BOX["length"] * np.trapezoid(np.clip(-z, 0, None) * np.cos(a), ys)
    err = [
        abs(
            hull_wrench(centre, rot, np.zeros(3), np.zeros(3), cells=(4, ny), xp=np, **BOX).volume
            - exact_v
        )
        for ny in (4, 16, 64, 256)
    ]
    assert err[-1] / exact_v < 1e-4 and all(b < a for a, b in zip(err, err[1:], strict=False))


def test_the_hull_reaches_the_free_coordinates_as_its_force_and_moment():
    # The exact engine's roll body, rolled 10 deg with the hull in the water: the generalized force
    # the hull adds (signals with it minus without) is its vertical force on the slide and its
    # moment about the roll axis (through the torso's origin) on the hinge; the shafts feel none.
    from wr_jax.physics import params as params_mod
    from wr_jax.physics.signals import signals

    cfg = fast_config(experiment="roll", run={"height": 0.013, "roll": 10.0})
    mj, lay = model.compile_model(cfg)
    static = params_mod.static_of(cfg, lay)
    p = params_mod.run_params(cfg)
    p = type(p)(**{k: np.asarray(v[0]) for k, v in p.__dict__.items()})
    from wr_jax.backends._mjx import mjx

    m = mjx.put_model(mj)

    @jax.jit  # one program: MJX op by op is slow
    def both(m, p):
        state = exact.initial_data(m, p, static)
        dyn = exact.dynamics(m, state, lay, p.link_lengths)
        basis = exact.shaft_basis(state)
        _, with_hull, out = signals(dyn.kinematics, dyn.mass, dyn.bias, basis, 0.0, p, static)
        _, without, _ = signals(
            dyn.kinematics._replace(torso_rot=None), dyn.mass, dyn.bias, basis, 0.0, p, static
        )
        return with_hull - without, out, dyn.kinematics

    extra, out, kin = both(m, p)
    extra = np.asarray(extra)
    free = list(exact.free_dofs(lay))
    z, roll = 2 + free.index(lay.torso_z_dof), 2 + free.index(lay.torso_roll_dof)
    w = hull_wrench(
        np.asarray(kin.origin),
        np.asarray(kin.torso_rot),
        np.asarray(kin.torso_jacp).T @ np.asarray(kin.qvel),
        np.asarray(kin.torso_jacr).T @ np.asarray(kin.qvel),
        xp=np,
        cells=static.hull_cells,
        length=cfg.robot.length,
        width=cfg.robot.width,
        depth=cfg.robot.hull.depth,
        height=cfg.robot.hull.height,
        drag_coefficient=cfg.robot.hull.drag_coefficient,
        density=RHO,
        gravity=G,
    )
    assert out.hull_volume > 0 and w.force[2] > 0
    np.testing.assert_allclose(extra[z], w.force[2], rtol=1e-5)
    np.testing.assert_allclose(extra[roll], w.torque[0], rtol=1e-5)
    np.testing.assert_allclose(extra[:2], 0.0, atol=1e-9)


def test_sink_rule_is_the_displacement():
    # Level hull of Table I's robot: it sinks at the draft m / (rho L W) = 3.25 mm, not before.
    m = 0.06163
    draft = m / (RHO * BOX["length"] * BOX["width"])
    params = SimpleNamespace(density=RHO, mass=m)
    for d, sank in ((0.98 * draft, False), (1.02 * draft, True)):
        w = hull_wrench(
            np.array([0.0, 0.0, BOX["depth"] - d]),
            np.eye(3),
            np.zeros(3),
            np.zeros(3),
            xp=np,
            **BOX,
        )
        assert bool(common.sank(SimpleNamespace(hull_volume=w.volume), params)) is sank
    np.testing.assert_allclose(draft, 3.25e-3, atol=5e-6)


def test_a_run_that_dips_its_hull_settles_only_after_it_is_dry():
    # Dropped at -1 m/s from 20 mm (the hull 5 mm above the water): at 6 Hz the body sinks; at 12 Hz
    # the hull slaps the water and the legs lift it out again; its steady cycles begin after the
    # last wet step.
    cfg = fast_config(
        experiment="vertical",
        sim={"chunk_size": 8},
        vertical={"max_time": 2.5},
        run={"height": 0.02, "velocity": -1.0},
        sweep={"frequency": [6.0, 12.0]},
    )
    flat, _ = runner.run(cfg, grid.axes(cfg), quiet=True)
    assert list(flat["outcome"]) == [settle.SANK, settle.SETTLED]
    assert (flat["hull_clearance_min"] < 0).all() and (flat["hull_force_max"] > 0).all()
    assert flat["settle_time"][1] >= flat["hull_last_wet"][1] > 0


def test_the_hull_is_drawn_with_its_outline():
    cfg = config.load("height")
    mj, _ = model.compile_model(cfg)
    gid = mj.geom("hull").id
    np.testing.assert_allclose(mj.geom_size[gid], [0.15, 0.0316, 0.0125])
    np.testing.assert_allclose(mj.geom_pos[gid][2], 0.0125 - 0.015)
