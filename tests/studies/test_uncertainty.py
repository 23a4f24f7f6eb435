"""The uncertainty study: Saltelli rows reach the right runs, Sobol indices against their formulas,
bad input."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import fast_config

from wr_jax import config
from wr_jax.config import grid
from wr_jax.engine import runner
from wr_jax.studies import uncertainty

# The rigid pad never folds, so the compliant pad's ratio is inert for it: with the drag
# coefficient the only active parameter, every index has a closed form in the A and B runs.
STUDY = {
    "run": {"footpad": "rigid", "frequency": 9.7},
    "sweep": {"frequency": [9.7], "footpad": ["rigid"]},
    "uncertainty": {
        "samples": 16,
        "parameters": {
            "water.drag_coefficient": {"start": 0.56, "stop": 0.84},
            "water.footpads.compliant": {"start": 0.15, "stop": 0.35},
        },
    },
}


@pytest.fixture(scope="module")
def study():
    cfg = fast_config(**STUDY)
    return cfg, uncertainty.run(cfg, quiet=True)


def test_indices_equal_their_closed_forms_for_one_active_parameter(study):
    cfg, ds = study
    ab = ds["lift_samples"].values.astype(float).reshape(-1, 2)  # (N, [A, B]) of the one map point
    assert ab.shape == (16, 2) and np.ptp(ab) > 0
    # SALib standardises all N (D + 2) outputs; here they are A, AB_drag = B, AB_ratio = A, B.
    # The AB runs equal their A or B twin to float32 rounding only (other lanes of a vectorised
    # batch: 1.1e-6 on S1, measured), hence rel=1e-5 and abs=1e-9 below.
    z = (ab - ab.mean()) / ab.std()
    a, b = z[:, 0], z[:, 1]
    var = np.var(np.r_[a, b])
    s1, st = ds["S1"].squeeze(), ds["ST"].squeeze()
    drag, ratio = "water.drag_coefficient", "water.footpads.compliant"
    assert float(s1.sel(parameter=drag)) == pytest.approx(np.mean(b * (b - a)) / var, rel=1e-5)
    assert float(st.sel(parameter=drag)) == pytest.approx(
        0.5 * np.mean((a - b) ** 2) / var, rel=1e-5
    )
    assert abs(float(s1.sel(parameter=ratio))) < 1e-9 and abs(float(st.sel(parameter=ratio))) < 1e-9
    assert int(ds["runs_invalid"].sum()) == 0 and ds.attrs["uncertainty_runs"] == 16 * 4 + 1


def test_drawn_runs_equal_sweeps_at_the_drawn_values(study):
    # Runs of other batch shapes agree to float32 rounding (XLA vectorises each shape its own
    # way: 3.2e-6 measured here), a wrongly mapped row by ~10%: rel=1e-5.
    cfg, ds = study
    params = uncertainty.check(cfg)
    u = uncertainty.unit_sample(cfg, params)
    d = len(params)
    for base in (0, 5):  # the A and B rows of two base samples
        for col, row in ((0, base * (d + 2)), (1, base * (d + 2) + d + 1)):
            point = {p.key: float(p.values(u[row, j])) for j, p in enumerate(params)}
            one = config.with_overrides(cfg, point, keep_sweep=False)
            flat, _ = runner.run(one, grid.design(one), quiet=True)
            assert float(ds["lift_samples"].squeeze()[2 * base + col]) == pytest.approx(
                float(flat["lift"][0]), rel=1e-5
            )
    nominal, _ = runner.run(cfg, grid.design(cfg), quiet=True)
    assert float(ds["lift"].squeeze()) == pytest.approx(float(nominal["lift"][0]), rel=1e-5)
    draws = ds["lift_samples"].squeeze().values
    assert float(ds["lift_low"].squeeze()) == pytest.approx(np.quantile(draws, 0.05), rel=1e-12)
    assert float(ds["lift_high"].squeeze()) == pytest.approx(np.quantile(draws, 0.95), rel=1e-12)


def test_figures_and_dataset_are_written(study, tmp_path):
    _, ds = study
    written = uncertainty.write(ds, tmp_path)
    assert [p.name for p in written] == ["uncertainty.nc", "band.png", "sobol.png"]
    assert all(p.stat().st_size > 1000 for p in written)
    assert "mean total index: water.drag_coefficient" in uncertainty.summary(ds)


def test_a_footpads_ratio_is_traced_and_equals_its_own_config():
    base = fast_config(run={"frequency": 9.7})
    swept = base.model_copy(
        update={
            "sweep": {"footpad": ["rigid", "compliant"], "water.footpads.compliant": [0.2, 0.3]}
        }
    )
    flat, info = runner.run(swept, grid.design(swept), quiet=True)
    assert info.compiles <= 1
    lift = flat["lift"].reshape(2, 2)
    assert lift[0, 0] == lift[0, 1]  # the rigid pad ignores the compliant pad's ratio
    for j, q in enumerate((0.2, 0.3)):
        own = config.with_overrides(
            base, {"water.footpads": {"rigid": 1.0, "compliant": q}, "run.footpad": "compliant"}
        )
        ref, _ = runner.run(own, grid.design(own), quiet=True)
        assert lift[1, j] == pytest.approx(
            float(ref["lift"][0]), rel=1e-5
        )  # float32, other batch shape


def test_bootstrap_intervals_are_reproducible():
    params = [uncertainty.Parameter("a", "a", 0.0, 1.0), uncertainty.Parameter("b", "b", 0.0, 1.0)]
    y = np.random.default_rng(1).random(16 * 4)
    first, again = uncertainty.indices(y, params, 0), uncertainty.indices(y, params, 0)
    assert all(np.array_equal(first[k], again[k]) for k in first)


def test_readings_are_equally_likely():
    p = uncertainty.Parameter(
        "water.hydrostatic", "water.hydrostatic", readings=("always", "stroke")
    )
    assert list(p.values(np.array([0.0, 0.49, 0.5, 0.999, 1.0]))) == [
        "always",
        "always",
        "stroke",
        "stroke",
        "stroke",
    ]


def _normal(drag: dict, correlation=None) -> dict:
    """An uncertainty section of two normal parameters, the drag coefficient's spec changed."""
    return {
        "uncertainty": {
            "parameters": {
                "water.drag_coefficient": {"mean": 0.8, "sd": 0.05, **drag},
                "water.density": {"mean": 997.0, "sd": 1.0},
            },
            "correlation": correlation,
        }
    }


def test_a_normal_draw_outside_the_setting_is_refused():
    cfg = config.from_dict({**STUDY, **_normal({"sd": 0.3})})  # 0.8 - 4.75 sd < 0
    ps = uncertainty.check(cfg)
    with pytest.raises(
        config.ConfigError, match="a draw of -0.*is outside what the setting allows"
    ):
        uncertainty.design(cfg, ps, uncertainty.unit_sample(cfg, ps))


@pytest.mark.parametrize(
    "change, fragment",
    [
        ({"uncertainty": {"parameters": {}}}, "no parameter to draw"),
        (
            {"uncertainty": {"parameters": {"water.drag_coeficient": {"start": 0.5, "stop": 0.9}}}},
            "did you mean 'water.drag_coefficient'",
        ),
        (
            {"uncertainty": {"parameters": {"frequency": {"start": 7, "stop": 9}}}},
            "is also a sweep axis",
        ),
        ({"uncertainty": {"parameters": {"water.hydrostatic": ["always"]}}}, "is one reading"),
        (
            {
                "uncertainty": {
                    "parameters": {"water.footpads.compliant": {"start": 0.2, "stop": 1.3}}
                }
            },
            "uncertainty.parameters.water.footpads.compliant.stop = 1.3",
        ),
        ({"experiment": "roll"}, "fixed-base statistics"),
        (_normal({"sd": 0.0}), "sd 0.0: both finite, sd > 0"),
        (_normal({"mean": -1.0}), "water.drag_coefficient.mean = -1.0"),
        (_normal({"spread": 1.0}), "a normal parameter is {mean, sd}"),
        (_normal({}, [[1.0]]), "it is 2 x 2, over the normal parameters"),
        (_normal({}, [[1.0, 0.5], [0.4, 1.0]]), "symmetric with ones on its diagonal"),
        (_normal({}, [[1.0, 1.0], [1.0, 1.0]]), "not positive definite"),
        (
            {
                "sampling": {"method": "sobol", "samples": 8},
                "sweep": {"frequency": {"start": 7, "stop": 9}},
            },
            "the map of an uncertainty study is a grid",
        ),
    ],
)
def test_bad_input_is_refused(change, fragment):
    data = {**STUDY, **change}
    with pytest.raises(config.ConfigError) as err:
        uncertainty.check(config.from_dict(data))
    assert fragment in str(err.value) and "\n" not in str(err.value)


def test_cli_exit_2_writes_nothing(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("uncertainty: {parameters: {water.hydrostatic: [always]}}\n")
    proc = subprocess.run(
        [sys.executable, "-m", "wr_jax", "uncertainty", str(bad), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and proc.stderr.startswith(
        "wr-jax uncertainty: error: uncertainty.parameters"
    )
    assert "Traceback" not in proc.stderr and not (tmp_path / "o").exists()
