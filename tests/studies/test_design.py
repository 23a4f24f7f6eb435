"""Design derivatives (wr_jax.studies.sensitivity) against central differences, and gradient-based
design."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import fast_config

from wr_jax import config
from wr_jax.config import grid
from wr_jax.engine import runner
from wr_jax.output import derivatives
from wr_jax.studies import optimize, sensitivity
from wr_jax.studies.search import grid_search

# Two points, nine parameters, float64: the derivative program compiles once for the module.
KEYS = [
    "frequency",
    "height",
    "radius",
    "l2",
    "l5",
    "front_rear_phase",
    "h_com",
    "pad_angle",
    "drag_coefficient",
]
# Central differences at this relative step (the builder's own tangents use 1e-3).
FD_STEP = 1e-4
# Claims of docs/design.md (python -m wr_jax sensitivity): AD equals central differences to 1%
# (the bar; measured <= 3e-3), and to 1e-6 for the drag coefficient, which scales
# every water force linearly (measured 1e-10).  The frequency moves the averaging window's edges
# over the time steps: the discrete mean has a kink wherever an edge lands on a step (round
# frequencies: 8 Hz with dt 0.5 ms puts both edges on steps), where AD gives a one-sided slope
# (docs/design.md). These frequencies put no edge on a step.
FREQUENCIES = [8.3, 9.7]
# For lift_per_watt the drag coefficient's derivative is ~0 (lift and power both scale with it, and
# the exact engine's cranks track the command whatever the load), so its 1e-6 is taken of the
# statistic's own scale, |value| / |parameter| (an elasticity of 1), not of the near-zero slope.
RTOL, LINEAR_RTOL = 1e-2, 1e-6


@pytest.fixture(scope="module")
def swept():
    cfg = fast_config(
        sim={"precision": "float64"},
        run={"height": 0.05},
        sweep={"frequency": FREQUENCIES},
        derivatives=KEYS,
    )
    return cfg, grid_search(cfg, quiet=True, explorer=False)


@pytest.fixture(scope="module")
def differences(swept):
    cfg, _ = swept
    return sensitivity.finite_differences(cfg, grid.design(cfg), KEYS, FD_STEP)


def test_sweep_adds_derivatives_with_units(swept):
    _, ds = swept
    d = ds["d_lift_d_radius"]
    assert (
        d.dims == ("frequency",)
        and d.attrs["units"] == "N/m"
        and d.attrs["parameter"] == "water.radius"
    )
    assert ds["d_power_d_front_rear_phase"].attrs["units"] == "W/deg"
    assert ds["d_lift_per_watt_d_l2"].attrs["units"] == "(N/W)/m"
    assert np.isfinite(d).all() and (d > 0).all()  # a bigger pad lifts more


def test_derivatives_equal_central_differences(swept, differences):
    cfg, ds = swept
    for stat in derivatives.statistics("fixed"):
        for j, name in enumerate(KEYS):
            key = config.design_key(name)
            ad = ds[derivatives.name_of(stat, key)].values
            linear = name == "drag_coefficient"
            scale = (
                np.abs(_value(ds, stat)).min() / derivatives.value_of(cfg, key) if linear else 0.0
            )
            np.testing.assert_allclose(
                ad,
                differences[stat][:, j],
                rtol=LINEAR_RTOL if linear else RTOL,
                atol=LINEAR_RTOL * scale,
                err_msg=f"d {stat} / d {key}",
            )


def _value(ds, stat: str) -> np.ndarray:
    """A differentiated statistic's own value from the dataset (``sensitivity.statistics``'
    names)."""
    power = ds["motor_power"].sum("motor").values
    return {
        "lift": ds["lift"].values,
        "thrust": ds["thrust"].values,
        "power": power,
        "lift_per_watt": ds["lift"].values / power,
    }[stat]


def test_the_programs_primal_is_the_sweeps_value(swept):
    cfg, ds = swept
    values, _ = sensitivity.derivatives(cfg, grid.design(cfg), KEYS)
    np.testing.assert_allclose(values["lift"], ds["lift"].values, rtol=1e-9)
    np.testing.assert_allclose(values["power"], ds["motor_power"].sum("motor").values, rtol=1e-9)


def test_lowering_the_legs_is_lowering_the_body(swept):
    """Fixed base: crank axes h_com lower under the COM = the whole robot lower (translation).

    Two independent routes agree: the height is a traced number (RunParams), h_com moves bodies
    of the compiled model (the builder's tangent)."""
    _, ds = swept
    for stat in ("lift", "thrust", "power"):
        np.testing.assert_allclose(
            ds[f"d_{stat}_d_h_com"].values, -ds[f"d_{stat}_d_height"].values, rtol=1e-6
        )


def test_every_design_parameter_is_documented():
    text = (Path(__file__).parents[2] / "docs" / "design.md").read_text()
    for key, (short, _) in config.DESIGN_PARAMETERS.items():
        assert f"`{short}`" in text and (key == "pullout_ratio" or f"`{key}`" in text), key


def test_design_parameters_are_checked():
    with pytest.raises(config.ConfigError, match="not a design parameter"):
        fast_config(derivatives=["pad_size"])
    cfg = fast_config(optimize={"bounds": {"l2": [0.02, 0.04]}})
    with pytest.raises(config.ConfigError, match="l2 = 0.04 is not a valid robot.*Grashof"):
        optimize.check(cfg)
    with pytest.raises(config.ConfigError, match="optimize.bounds: no design parameter"):
        optimize.check(fast_config())


@pytest.mark.slow
def test_optimize_improves_the_objective_and_keeps_the_constraint(tmp_path):
    cfg = fast_config(
        run={"frequency": 9.0, "height": 0.05},
        optimize={
            "bounds": {"radius": [0.014, 0.026], "l2": [0.017, 0.026]},
            "starts": 2,
            "max_iterations": 8,
        },
    )
    out = optimize.run(cfg)
    first, best = out.history[0], out.best
    assert best.values["lift_per_watt"] > first.values["lift_per_watt"]
    assert best.values["lift"] >= out.min_lift * (1 - 1e-4)
    written = optimize.write(out, tmp_path)
    assert all(p.exists() for p in written)
    again = config.load(tmp_path / "design.yaml")
    assert again.water.radius == pytest.approx(
        best.theta[0]
    ) and again.robot.links.l2 == pytest.approx(best.theta[1])


@pytest.mark.slow
def test_lowest_frequency_that_carries_the_weight_is_where_the_lift_crosses_it():
    """objective: frequency at a fixed height: the optimum is the root of lift(f) = weight, which
    the sweep engine's own lift confirms from both sides (0.05 Hz below: short of the weight; above:
    over it)."""
    cfg = fast_config(
        run={"frequency": 9.0, "height": 0.05},
        optimize={
            "objective": "frequency",
            "goal": "minimize",
            "bounds": {"frequency": [5.0, 12.0]},
            "starts": 1,
            "max_iterations": 20,
        },
    )
    out = optimize.run(cfg)
    best = out.best
    assert best.gradient["frequency"].tolist() == [1.0]
    assert best.values["lift"] == pytest.approx(out.min_lift, rel=1e-4)
    f = best.values["frequency"]
    swept = config.with_overrides(cfg, {}, keep_sweep=False).model_copy(
        update={"sweep": {"frequency": [round(f - 0.05, 4), round(f + 0.05, 4)]}}
    )
    flat, _ = runner.run(swept, grid.design(swept), quiet=True)
    assert flat["lift"][0] < out.min_lift < flat["lift"][1]


def test_free_body_steady_height_derivatives():
    """vertical: the crank axes lower by d and the start higher by d is the same run, d higher — so
    d steady height / d h_com + d / d initial height = 1 (two routes: the compiled model's moved
    bodies, the traced start); the start is nearly forgotten after 1 s; AD = central differences for
    the pad radius and the mass (same compiled program, float64)."""
    cfg = config.from_dict(
        {
            "experiment": "vertical",
            "sim": {"precision": "float64"},
            "run": {"frequency": 9.7, "height": 0.074},
            "vertical": {"max_time": 1.0},
        }
    )
    design = grid.design(cfg)
    keys = ["robot.h_com", "run.height", "water.radius", "robot.mass"]
    values, ad = sensitivity.derivatives(cfg, design, keys)
    fd = sensitivity.finite_differences(cfg, design, keys, 1e-4)["steady_height"][0]
    d = ad["steady_height"][0]
    assert (
        0.07 < values["steady_height"][0] < 0.08
    )  # docs/vertical.md: 73.3 mm at 9 Hz, 76.5 at 10 Hz
    assert d[0] + d[1] == pytest.approx(1.0, abs=1e-5)  # 4.2e-7 measured (1.5 s)
    assert abs(d[1]) < 0.05
    np.testing.assert_allclose(d[2:], fd[2:], rtol=1e-3)  # 5e-6, 1.4e-5 measured
    assert d[2] > 0 > d[3]  # a larger pad rides higher, a heavier body lower


@pytest.mark.slow
def test_designs_of_different_geometry_share_one_derivative_call():
    """derivatives_at: two designs (other pad radius and crank) in one compiled call, one model per
    point, equal each design's own derivative run (float32: the two programs round differently)."""
    base = fast_config(run={"frequency": 9.7, "height": 0.05})
    cfgs = [base, config.with_overrides(base, {"water.radius": 0.023, "robot.links.l2": 0.02})]
    keys = ["radius", "l2"]
    together = sensitivity.derivatives_at(cfgs, keys)
    for c, (values, derivs) in zip(cfgs, together, strict=True):
        alone_values, alone = sensitivity.derivatives(c, grid.design(c), keys)
        np.testing.assert_allclose(values["lift"], alone_values["lift"], rtol=1e-5)
        np.testing.assert_allclose(derivs["lift"], alone["lift"], rtol=1e-4)
    assert (
        abs(together[1][0]["lift"][0] / together[0][0]["lift"][0] - 1) > 0.1
    )  # the designs differ


@pytest.mark.slow
def test_batched_starts_follow_the_same_paths_as_one_after_another():
    cfg = fast_config(
        run={"frequency": 9.0, "height": 0.05},
        optimize={
            "bounds": {"radius": [0.014, 0.026], "l2": [0.017, 0.026]},
            "starts": 2,
            "max_iterations": 4,
        },
    )
    alone = optimize.run(cfg)
    together = optimize.run(config.with_overrides(cfg, {"optimize.batch_starts": True}))

    def path(
        outcome, start
    ):  # the designs a start visits, a repeated evaluation of one counted once
        out = []
        for e in outcome.history:
            if e.start == start and not (out and np.allclose(e.theta, out[-1], rtol=1e-4)):
                out.append(e.theta)
        return np.array(out)

    # The batched and the single-design programs round differently (float32): SLSQP visits the
    # same designs, but may evaluate a converged one again more often (measured: 11 repeats).
    for start in range(2):
        a, b = path(alone, start), path(together, start)
        assert a.shape == b.shape and a.shape[0] >= 3, (a, b)
        np.testing.assert_allclose(b, a, rtol=1e-3)
    for a, b in zip(alone.ends, together.ends, strict=True):
        np.testing.assert_allclose(b.theta, a.theta, rtol=1e-3)
        assert b.values["lift_per_watt"] == pytest.approx(a.values["lift_per_watt"], rel=1e-4)
