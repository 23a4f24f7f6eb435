"""The robot's COM where Table I puts it, and the torso's hinges through the COM (issue 45).

Read from C MuJoCo's own subtree COM and hinge anchors (``mj_kinematics``, ``mj_comPos``), never
from our sums: at the reference pose the Table I robot (torso and legs) has its COM at the torso
origin, which ``robot.l_com`` / ``robot.h_com`` place relative to the crank axes, and every torso
hinge passes through the COM of what is simulated, tail included.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
from conftest import fast_config

from wr_jax import config
from wr_jax.config import grid
from wr_jax.physics.model import compile_model, turns
from wr_jax.physics.params import is_traced_per_point

CONFIGS = sorted((Path(__file__).resolve().parents[2] / "configs").glob("*.yaml"))
TOL = 1e-4  # m: the 0.1 mm
TAIL = {"length": 0.15, "mass": 0.005, "drop": 0.07}


def _com_and_hinges(mj: mujoco.MjModel) -> tuple[np.ndarray, list[np.ndarray]]:
    """The torso's subtree COM and its hinges' anchors (world = torso frame at qpos 0)."""
    d = mujoco.MjData(mj)
    mujoco.mj_kinematics(mj, d)
    mujoco.mj_comPos(mj, d)
    hinges = [
        j
        for j in range(mj.njnt)
        if mj.jnt_bodyid[j] == 1 and mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
    ]
    return d.subtree_com[1].copy(), [d.xanchor[j].copy() for j in hinges]


def _check(cfg: config.Config) -> None:
    """The claims of the module docstring for one model config (a turning torso's)."""
    mj, _ = compile_model(cfg)
    com, anchors = _com_and_hinges(mj)
    for a in anchors:
        assert np.linalg.norm(com - a) < TOL, (cfg.name, com, a)
    if cfg.robot.tail.length > 0:  # the Table I robot itself, the same but its tail
        data = cfg.model_dump(mode="json")
        data["robot"]["tail"] = {}
        mj = compile_model(config.from_dict(data))[0]
    assert np.linalg.norm(_com_and_hinges(mj)[0]) < TOL, (cfg.name, _com_and_hinges(mj)[0])


def _model_configs(cfg: config.Config) -> list[config.Config]:
    """One config per distinct combination of the model axes that ``cfg``'s design holds."""
    design = grid.design(cfg)
    cols = [
        i
        for i, a in enumerate(design.axes)
        if not is_traced_per_point(cfg, a.key, design.arrays[i])
    ]
    combos = np.unique(design.index[:, cols], axis=0) if cols else np.zeros((1, 0), int)
    return [
        config.with_overrides(
            cfg,
            {design.axes[i].key: design.axes[i].values[j] for i, j in zip(cols, row, strict=True)},
            keep_sweep=False,
        )
        for row in combos
    ]


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
def test_every_shipped_config_turns_about_its_com(path):
    cfg = config.load(path)
    models = _model_configs(cfg)
    assert models
    for c in models:
        if turns(c.experiment):
            _check(c)
        else:  # welded, or on its slide: nothing turns, no hinge to place (docs/model.md)
            mj, _ = compile_model(c)
            assert not _com_and_hinges(mj)[1]


@pytest.mark.parametrize("experiment", ["pitch", "roll", "free"])
def test_swept_model_values_keep_the_com_on_the_hinges(experiment):
    # What a user sweeps that moves mass: the COM's place, the leg masses, link lengths, the
    # crank heights, a tail (rigid or sprung, with its plate).
    cases = [
        {},
        {"robot.l_com": 0.09},
        {"robot.l_com": 0.21},
        {"robot.h_com": 0.02, "robot.rear.h_com": 0.0},
        {"robot.link_mass.rocker": 0.002, "robot.link_mass.coupler": 0.003},
        {"robot.links.l1": 0.07, "robot.links.l3": 0.08},
        {**{f"robot.tail.{k}": v for k, v in TAIL.items()}},
        {**{f"robot.tail.{k}": v for k, v in TAIL.items()}, "robot.tail.stiffness": 0.05},
        {**{f"robot.tail.{k}": v for k, v in TAIL.items()}, "robot.l_com": 0.17},
    ]
    base = fast_config(experiment=experiment)
    for case in cases:
        _check(config.with_overrides(base, case, keep_sweep=False))


def test_the_tail_moves_the_com_and_its_hinge():
    # A tail adds its mass where it hangs: the hinge moves from the Table I COM to the COM with the
    # tail, m_tail p_tail / (m + m_tail), the tip 0.15 + 0.15 m behind and 70 mm below the origin.
    cfg = fast_config(experiment="pitch", robot={"tail": TAIL})
    mj, _ = compile_model(cfg)
    _, (anchor,) = _com_and_hinges(mj)
    m, mt = cfg.robot.mass, TAIL["mass"]
    expected = mt * np.array([-(cfg.robot.length / 2 + TAIL["length"]), 0.0, -TAIL["drop"]])
    np.testing.assert_allclose(anchor, expected / (m + mt), atol=1e-9)


def test_a_torso_com_outside_its_hull_is_refused():
    # Heavy legs far behind the COM would need the torso's own COM ahead of the hull's nose.
    cfg = fast_config(
        experiment="pitch",
        robot={"l_com": 0.3, "link_mass": {"rocker": 0.004, "coupler": 0.005, "pad": 0.002}},
    )
    with pytest.raises(
        config.ConfigError, match=r"^robot\.link_mass: the legs' .* outside its hull"
    ):
        compile_model(cfg)
