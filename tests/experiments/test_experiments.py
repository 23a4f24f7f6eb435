"""An experiment is one object, declared in its own module: adding one touches nothing else.

The heave probe (tests/fixtures/heave_probe.py) is registered at run time and runs through the
whole pipeline — the config, the MJCF, the engine's loop, the dataset, the summary and the
explorer — with no module of wr_jax naming it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import fast_config
from fixtures.heave_probe import HEAVE_PROBE

from wr_jax import config, experiments
from wr_jax.cli.sweep import highlights
from wr_jax.output import explore, plots
from wr_jax.studies.search import grid_search

PACKAGE = Path(__file__).resolve().parents[2] / "wr_jax"
SWEEP = {"frequency": [9.0, 11.0], "height": [0.04, 0.06]}


@pytest.fixture
def probe():
    experiments.register(HEAVE_PROBE)
    yield HEAVE_PROBE
    del experiments.REGISTRY[HEAVE_PROBE.name]


def test_a_registered_experiment_runs_the_whole_pipeline(probe, tmp_path):
    ds = grid_search(
        fast_config(experiment=probe.name, sweep=SWEEP), out=tmp_path / "p", quiet=True
    )
    assert list(ds.data_vars)[:2] == ["heave", "heave_peak"] and bool(ds["valid"].all())
    assert ds["heave"].attrs["units"] == "N"
    # The same loop and averaging window as the fixed experiment: its mean force is the lift, to
    # float32 rounding (another program, whose sums XLA orders otherwise: 2.6e-7 measured).
    fixed = grid_search(fast_config(sweep=SWEEP), quiet=True)
    np.testing.assert_allclose(ds["heave"].values, fixed["lift"].values, rtol=1e-6)
    assert np.all(ds["heave_peak"].values >= ds["heave"].values)
    assert highlights(ds)[0].startswith("heave probe: mean ")
    assert explore.payload(ds)["defaults"][:2] == ("heave", "height")
    assert (tmp_path / "p" / "results.nc").exists() and (tmp_path / "p" / "explorer.html").exists()


def test_no_module_of_the_package_names_the_probe():
    named = [
        p.relative_to(PACKAGE) for p in PACKAGE.rglob("*.py") if HEAVE_PROBE.name in p.read_text()
    ]
    assert not named, named


def test_an_unknown_experiment_is_refused_with_the_allowed_ones(probe):
    with pytest.raises(
        config.ConfigError, match="'orbit' is not an experiment; allowed are fixed, .*heave_probe"
    ):
        config.from_dict({"experiment": "orbit"})


def test_every_shipped_experiment_declares_what_the_package_asks():
    for name in experiments.BUILTIN:
        exp = experiments.get(name)
        assert exp.name == name and exp.variables and exp.summary is not None
        for figure in [*exp.figures, *([exp.trajectory_figure] if exp.trajectory_figure else [])]:
            assert callable(getattr(plots, figure.plot)), (name, figure)
        assert exp.settings in (None, "vertical", "roll", "pitch")
        assert not exp.views or set(exp.views[:1]) <= set(exp.variables)
