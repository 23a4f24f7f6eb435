"""Traced vs static by type: which axes vary per point, which build models, which compile again."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest
from conftest import fast_config

from wr_jax import config
from wr_jax.config import grid
from wr_jax.engine import programs, runner
from wr_jax.physics import params

# Same runs in a different batch: same float32 operations, but XLA may fuse and vectorise a
# batch differently, so agreement is to rounding (tests/engine/test_engine.py BATCH_RTOL).
BATCH_RTOL = 2e-4


def _two_values(cfg, key):
    v = config.get(cfg, key)
    if key == "run.footpad":
        return ["rigid", "compliant"]
    if key == "gait.crank_direction":
        return [1, -1]
    if key == "water.hydrostatic":
        return ["stroke", "always"]
    if key == "water.compliant_shape":
        return ["band", "disc"]
    if key == "water.cavity":
        return ["open", "lifetime"]
    if (
        key == "robot.tail.mass"
    ):  # a tail's mass needs a tail (a model axis then: its sphere's mass)
        return [0.0, 0.01]
    if isinstance(v, int):
        return [v, v + 1]
    return [v, v * 1.1] if v else [0.0, 2.0]


def test_every_traced_field_names_real_settings():
    assert set(params.SOURCES.values()) <= {f.name for f in fields(params.RunParams)}
    for key in params.SOURCES:
        assert config.resolve_axis(key) == key and config.is_sweepable(key)


MJCF_SHAPING = {
    "water.gravity": 1,
    "water.radius": 1,
    "robot.tail.plate_radius": 2,
    "run.pitch": 1,
    **{f"robot.links.l{i}": 1 for i in range(1, 6)},
    # the hull is the drawn torso; the mass is the torso's inertial (the sink rule reads it traced)
    **{
        k: 1
        for k in (
            "robot.length",
            "robot.width",
            "robot.hull.depth",
            "robot.hull.height",
            "robot.mass",
            "robot.tail.mass",
        )
    },
}


@pytest.mark.parametrize("key", sorted(params.SOURCES))
def test_a_traced_key_builds_one_model_unless_it_shapes_the_mjcf(key):
    cfg = fast_config()
    values = _two_values(cfg, key)
    if key == "robot.tail.plate_radius":  # a plate needs a tail
        cfg = config.with_overrides(cfg, {"robot.tail.length": 0.15})
        values = [0.0, 0.03]
    if key == "robot.tail.mass":
        cfg = config.with_overrides(cfg, {"robot.tail.length": 0.15})
    swept = cfg.model_copy(update={"sweep": {key: values}})
    plan = runner.plan(swept, grid.design(swept))
    # Gravity, the pad radius, the link lengths, the tail's plate and (for the fixed base) the
    # weld's pitch also enter the MJCF (option gravity, pad geom, body positions, equality
    # anchors, plate geom and site, torso euler): model axes.
    if key in MJCF_SHAPING:
        assert plan["models"] == 2
        # Array leaves of the MJX model stack into one program; a plate that appears changes
        # the model's structure, so it compiles again.
        assert plan["compiled_groups"] == MJCF_SHAPING[key]
    else:
        assert (plan["models"], plan["compiled_groups"]) == (1, 1)


def test_model_axes_stack_and_static_ones_compile_again():
    cfg = fast_config()
    # Stacked: inertias, masses, the leg planes' spacing, the COM offsets, link lengths, the time
    # step (array leaves of the MJX model; the link lengths are RunParams too, for the
    # controller's four-bar). Compiled again: the strip count and solver iterations.
    for key, values, groups in [
        ("robot.inertia.roll", [4e-5, 1e-3], 1),
        ("robot.mass", [0.06163, 0.07], 1),
        ("robot.leg_width", [0.05375, 0.06], 1),
        ("robot.h_com", [0.011, 0.015], 1),
        ("sim.timestep", [5e-4, 2.5e-4], 1),
        ("water.n_strips", [8, 16], 2),
        ("sim.iterations", [1, 2], 2),
        ("robot.links.l2", [0.0218, 0.02], 1),
    ]:
        swept = cfg.model_copy(update={"sweep": {key: values}})
        plan = runner.plan(swept, grid.design(swept))
        assert (plan["models"], plan["compiled_groups"]) == (2, groups), key


def test_execution_settings_cannot_be_swept():
    for key in ("sim.precision", "sim.chunk_size", "backend", "experiment"):
        with pytest.raises(config.ConfigError, match="cannot be swept"):
            grid.design(fast_config(sweep={key: [config.get(fast_config(), key)]}))


TRACED_SAMPLE = {
    "frequency": {"start": 8.0, "stop": 11.0},
    "height": {"start": 0.04, "stop": 0.06},
    "footpad": ["rigid", "compliant"],
    "water.density": {"start": 980.0, "stop": 1020.0},
    "water.drag_coefficient": {"start": 0.6, "stop": 0.8},
    "water.gravity": [9.81, 9.7],
    "control.natural_frequency": {"start": 120.0, "stop": 180.0},
    "gait": [0.0, 90.0, 180.0],
    "gait.initial_crank_angle": {"start": 0.0, "stop": 40.0},
    "sim.warmup_cycles": {"start": 0.4, "stop": 0.6},
    "robot.inertia.roll": [4e-5, 1e-3],
    # Geometry: body positions, the pad's size, the loops' anchors and the controller's four-bar
    # are arrays of the one program.
    "robot.links.l2": [0.0218, 0.0200],
    "water.radius": [0.020, 0.018],
    "robot.h_com": [0.011, 0.013],
}


def test_traced_axes_compile_once_and_equal_one_compile_per_point():
    cfg = fast_config(
        sim={"chunk_size": 3},
        sampling={"method": "random", "samples": 3, "seed": 2},
        sweep=TRACED_SAMPLE,
    )
    design = grid.design(cfg)
    programs.clear()
    flat, info = runner.run(cfg, design, quiet=True)
    assert info.compiles == 1 and runner.plan(cfg, design)["compiled_groups"] == 1
    assert flat["valid"].all()
    for i in range(design.n_points):
        point = {a.key: a.values[design.index[i, j]] for j, a in enumerate(design.axes)}
        alone = config.with_overrides(cfg, point, keep_sweep=False).model_copy(
            update={"sampling": config.Sampling()}
        )
        programs.clear()
        one, one_info = runner.run(alone, [], quiet=True)
        assert one_info.compiles == 1
        for k in ("lift", "thrust", "lift_max", "lift_min", "motor_power"):
            np.testing.assert_allclose(
                one[k][0], flat[k][i], rtol=BATCH_RTOL, atol=1e-6, err_msg=f"{k} at {point}"
            )
