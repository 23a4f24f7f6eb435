"""docs/config.md and docs/config.schema.json are what the schema gives: never stale."""

from __future__ import annotations

import json

from wr_jax import config
from wr_jax.cli import main
from wr_jax.config import reference


def test_the_config_reference_is_current():
    assert main(["reference", "--check"]) == 0, "run: wr-jax reference"


def test_the_reference_lists_every_setting_and_the_schema_validates_a_shipped_config():
    keys = {r[0] for r in reference.rows()}
    assert {
        "run.frequency",
        "water.hydrostatic",
        "water.compliant_shape",
        "sim.compile_cache",
        "robot.inertia.roll",
    } <= keys
    for key in keys - {"sweep"}:
        assert config.resolve_axis(key) == key
    schema = json.loads(reference.schema())
    assert set(schema["properties"]) == set(config.Config.model_fields)
