"""Every shipped config loads and builds; bad configs are refused with the key named."""

from __future__ import annotations

from pathlib import Path

import pytest

from wr_jax import config
from wr_jax.config import grid
from wr_jax.physics.model import compile_model

CONFIGS = sorted((Path(__file__).parents[2] / "configs").glob("*.yaml"))


@pytest.mark.parametrize("path", CONFIGS, ids=[p.name for p in CONFIGS])
def test_config_loads_and_builds(path):
    cfg = config.load(path)
    assert cfg.name == path.stem or cfg.name
    assert grid.design(cfg).n_points >= 1
    mj, lay = compile_model(cfg)
    assert mj.nu == 2


def test_there_are_configs():
    assert any(p.name == "lift.yaml" for p in CONFIGS)


@pytest.mark.parametrize(
    "data, fragment",
    [
        ({"robot": {"mas": 0.1}}, "did you mean 'robot.mass'"),
        ({"robot": {"mass": -1}}, "robot.mass"),
        ({"water": {"footpads": {"soft": 1.5}}}, "not in (0, 1]"),
        ({"sim": {"timestep": 0}}, "sim.timestep"),
        ({"run": {"footpad": "spiky"}}, "run.footpad"),
        ({"sweep": {"frequncy": [7]}}, "did you mean 'frequency'"),
        ({"sweep": {"frequency": []}}, "empty"),
        ({"sweep": {"frequency": {"start": 5, "stop": 6, "num": 0}}}, "sweep.frequency.num"),
        ({"sweep": {"height": [0.05, -0.01]}}, "sweep.height[1]"),
        ({"sweep": {"footpad": ["rigid", "spiky"]}}, "sweep.footpad[1]"),
        ({"sweep": {"robot": [1]}}, "is a section"),
        ({"experiment": "orbit"}, "experiment"),
        ({"robot": {"links": {"l2": 0.09}}}, "Grashof"),
    ],
)
def test_bad_configs_are_refused(data, fragment):
    with pytest.raises(config.ConfigError) as err:
        grid.axes(config.from_dict(data))
    assert fragment in str(err.value)


def test_overrides_revalidate():
    cfg = config.from_dict({})
    assert config.with_overrides(cfg, {"robot.inertia.roll": 1e-3}).robot.inertia.roll == 1e-3
    with pytest.raises(config.ConfigError, match="water.radius"):
        config.with_overrides(cfg, {"water.radius": 0})


def test_exponents_without_a_dot_are_numbers(tmp_path):
    # YAML 1.1 (PyYAML) reads 8e-5 as a string; a sweep of inertias written so must be numbers.
    assert config.read_yaml("[8e-5, 1.6E-4, 2.0e-3, .5, abc]") == [8e-5, 1.6e-4, 2.0e-3, 0.5, "abc"]
    path = tmp_path / "roll.yaml"
    path.write_text("experiment: roll\nsweep:\n  inertia: [8e-5, 1.6e-4]\n")
    assert config.load(path).sweep["inertia"] == [8e-5, 1.6e-4]


def test_a_local_folder_never_hides_a_shipped_config_and_a_local_file_says_so(
    tmp_path, monkeypatch, capsys
):
    from wr_jax.config import keys, schema

    monkeypatch.chdir(tmp_path)
    (tmp_path / "lift").mkdir()  # an output folder of an earlier run
    (tmp_path / "height").mkdir()
    assert schema.shipped("lift") == schema.SHIPPED / "lift.yaml"
    assert keys.load_with("height", []).name == "height" and capsys.readouterr().err == ""
    (tmp_path / "lift.yaml").write_text("name: mine\n")
    assert keys.load_with("lift", []).name == "mine"
    err = capsys.readouterr().err
    assert "using the local 'lift.yaml', not the shipped config 'lift.yaml'" in err, err
    assert schema.shadowed("configs/lift.yaml") is None  # the shipped one, by its path
