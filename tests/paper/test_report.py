"""The validation report: its measures against independent computations, its verdicts from rules."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from wr_jax import config
from wr_jax.backends import reduced
from wr_jax.paper import claims, report
from wr_jax.physics import pendulum


def _curve(freqs, heights, values):
    return xr.DataArray(
        np.asarray(values, float),
        dims=("frequency", "height"),
        coords={"frequency": freqs, "height": heights},
    )


def test_judge_follows_its_limits():
    assert [claims.judge(e, 0.5, 1.0) for e in (0.0, 0.5, 0.7, 1.0, 1.5, math.nan)] == [
        "agree",
        "agree",
        "partial",
        "partial",
        "differ",
        "differ",
    ]
    assert claims.judge(0.1, 0.0) == "differ" and claims.judge(0.0, 0.0) == "agree"


def test_lift_curve_measures_on_a_hand_made_map():
    h = [0.02, 0.03, 0.04, 0.05, 0.06]
    # 7 Hz peaks at 50 mm above the weight 0.6; the lift falls through 0.6 between 30 and 40 mm;
    # 6 Hz never carries it; 8 Hz keeps rising to the lowest height (no interior optimum).
    rigid = _curve(
        [6.0, 7.0, 8.0],
        h,
        [[0.3, 0.35, 0.4, 0.45, 0.4], [0.5, 0.55, 0.65, 0.7, 0.6], [0.9, 0.85, 0.8, 0.75, 0.7]],
    )
    f_min = claims.best_lift_frequency(rigid, 0.6)
    assert f_min == pytest.approx(6.0 + (0.6 - 0.45) / (0.7 - 0.45))  # best lifts 0.45 -> 0.7
    opt = claims.optimum_heights(rigid)
    assert (
        opt[7.0] == pytest.approx(0.05) and opt[6.0] == pytest.approx(0.05) and math.isnan(opt[8.0])
    )
    low = claims.lower_equilibrium(rigid, 0.6)
    assert low[7.0] == pytest.approx(0.03 + (0.6 - 0.55) / (0.65 - 0.55) * 0.01)
    assert math.isnan(low[6.0]) and math.isnan(low[8.0])
    gain = _curve([7.0, 9.0, 12.0], h, [[0.5, 0.4, 0.3, 0.22, 0.19]] * 3)
    assert claims.heights_where(gain) == pytest.approx([0.05, 0.06])


# ~4 min: the whole quick report (CI ran it on 730e83c: passed); python -m pytest -m slow
@pytest.mark.slow
def test_quick_report_values_come_from_its_datasets(tmp_path):
    res = report.build(tmp_path, quick=True, log=lambda m: None)
    rows, m = res["claims"], res["measures"]
    assert {r["verdict"] for r in rows} <= {"agree", "partial", "differ", "derived"}
    assert all(r["rule"] and r["ours"] and r["paper"] for r in rows)
    text = (tmp_path / "report.md").read_text()
    assert "[lift](lift/explorer.html)" in text and (tmp_path / "lift" / "explorer.html").exists()
    for fig in (
        "fig3_foot_path.png",
        "lift/lift_map.png",
        "height/steady_height.png",
        "roll/pendulum.png",
        "roll/roll_vs_time.png",
        "convergence.png",
    ):
        assert (tmp_path / fig).stat().st_size > 1000, fig
    lift = xr.load_dataset(tmp_path / "lift" / "results.nc", engine="h5netcdf")
    roll = xr.load_dataset(tmp_path / "roll" / "results.nc", engine="h5netcdf")
    # The weight and the minimum frequency, recomputed here from the lift dataset.
    assert m["weight"] == pytest.approx(0.06163 * 9.81, rel=1e-6)
    rigid = lift["lift"].sel(
        {"footpad": "rigid", "water.hydrostatic": "stroke", "water.compliant_shape": "band"}
    )
    best = rigid.max("height").values
    f = rigid["frequency"].values
    i = int(np.argmax(best >= m["weight"]))
    expected = f[i - 1] + (m["weight"] - best[i - 1]) * (f[i] - f[i - 1]) / (best[i] - best[i - 1])
    assert m["lift"]["stroke"]["f_min"] == pytest.approx(expected, rel=1e-9)
    assert f"{expected:.2f} Hz" in text
    # The roll moment row is the dataset's value at 7 Hz, 50 mm.
    rm = float(
        lift["roll_moment_abs_mean"].sel(
            {
                "footpad": "rigid",
                "water.hydrostatic": "stroke",
                "water.compliant_shape": "band",
                "frequency": 7.0,
                "height": 0.05,
            }
        )
    )
    assert m["roll_moment"] == pytest.approx(rm, rel=1e-9) and f"{rm:.2e} N m mean" in text
    # The readings table is eq. 15 on the recorded f_max: rad/s is (2 pi)^2 times Hz.
    table = roll["min_inertia_reading"]
    for reading in table["reading"].values:
        fm = roll["f_max_reading"].sel(reading=reading).values
        hz = np.asarray(pendulum.minimum_inertia(roll["frequency"].values, fm, 0.05375))
        np.testing.assert_allclose(table.sel(reading=reading, roll_unit="Hz").values, hz, rtol=1e-6)
        np.testing.assert_allclose(
            table.sel(reading=reading, roll_unit="rad/s").values, hz * (2 * np.pi) ** 2, rtol=1e-6
        )
    # Converged as docs/validation.md claims: the default 0.5 ms step within float32 rounding of a
    # finer step at every rigid point (the full report's 5.6e-5 and 8.8e-5; here 0.5 -> 0.25 ms at
    # 10 Hz, measured 9.4e-5: held to 2e-4), 16 strips within 2e-4 (here 16 -> 32 strips).
    conv = res["convergence"]
    assert conv["sim.timestep"][-1]["change_from_previous"] < 2e-4
    assert conv["water.n_strips"][-1]["change_from_previous"] < 2e-4


def test_reduced_matches_the_3d_engine_on_a_small_grid(tiny_sweep):
    # docs/validation.md: the largest pointwise difference over configs/lift.yaml is 0.08% (the
    # report prints it); this short-window grid (half a warm-up cycle, one averaged cycle) is
    # held to the same claim (0.052% measured, at 12 Hz, 40 mm, rigid).
    cfg, ax, flat, _ = tiny_sweep
    f, h, pad = (
        np.asarray(a.values, dtype=object)[grid_idx]
        for a, grid_idx in zip(ax, np.stack(np.unravel_index(np.arange(8), (2, 2, 2))), strict=True)
    )
    red = reduced.fixed_base(cfg, f.astype(float), h.astype(float), pad.astype(str))
    assert np.max(np.abs(red["lift"] - flat["lift"]) / np.abs(flat["lift"])) < 8e-4


def test_reduced_shared_series_equal_the_per_point_path():
    # The map's series shared across frequencies (f^2 drag + hydrostatic) against each point's own;
    # issue 19's bar: 1e-6 of the largest value (2.2e-7 to 4.4e-7 measured, float32 rounding).
    cfg = config.from_dict({"gait": {"front_rear_phase": 90}})
    f, h, p = np.meshgrid(
        np.linspace(5, 13, 12), np.linspace(0.02, 0.09, 6), ["rigid", "compliant"], indexing="ij"
    )
    own = reduced.fixed_base(cfg, f, h, p, shared=False)
    shared = reduced.fixed_base(cfg, f, h, p)  # a grid: the shared path by default
    for k in ("lift", "thrust", "lift_max", "lift_min"):
        assert np.max(np.abs(shared[k] - own[k])) <= 1e-6 * np.max(np.abs(own[k])), k
    rng = np.random.default_rng(0)  # every point its own height: the per-point path, same numbers
    fr, hr = rng.uniform(5, 13, 8), rng.uniform(0.02, 0.09, 8)
    assert np.array_equal(
        reduced.fixed_base(cfg, fr, hr, "rigid")["lift"],
        reduced.fixed_base(cfg, fr, hr, "rigid", shared=False)["lift"],
    )


def test_report_films_are_made_and_listed(tmp_path):
    cfgs = report._configs(quick=True)
    made = report.make_films(cfgs, tmp_path, size=(64, 48), duration=0.03, log=lambda m: None)
    assert [f["path"] for f in made] == [f"films/{name}" for name, *_ in report.FILMS]
    assert all((tmp_path / f["path"]).stat().st_size > 1000 for f in made)


def test_the_quick_report_flags_verdicts_its_coarse_grids_move(tmp_path, monkeypatch):
    full = tmp_path / "report.md"
    full.write_text(
        "| claim | reading | paper | ours | rule | verdict | cause "
        "|\n|---|---|---|---|---|---|---|\n"
        "| weight from ~7 Hz | stroke | 7 | 7.7 | within 1 Hz | agree | |\n"
        "| roll \\|theta\\| small | - | 1e-3 | 2e-3 | within 20% | differ | x |\n"
    )
    assert report.full_verdicts(full) == {
        ("weight from ~7 Hz", "stroke"): "agree",
        ("roll |theta| small", "-"): "differ",
    }
    rows = [
        {"claim": "weight from ~7 Hz", "reading": "stroke", "verdict": "partial"},
        {"claim": "roll |theta| small", "reading": "-", "verdict": "differ"},
        {"claim": "a new claim", "reading": "-", "verdict": "agree"},
    ]
    monkeypatch.setattr(report, "FULL_REPORT", full)
    text = "\n".join(report._quick_caveat(rows))
    assert "This is the quick report" in text and "the reference" in text
    assert "1 of 2 rows differ (1 rows have no counterpart there)" in text
    assert (
        "| weight from ~7 Hz | stroke | partial | agree |" in text
        and "theta" not in text.split("|---|")[-1]
    )


def test_a_resumed_report_reruns_a_study_whose_config_changed(tmp_path):
    from wr_jax import grid_search

    study = {
        "model": "reduced",
        "sweep": {"frequency": [8.0, 10.0], "height": [0.04, 0.05], "footpad": ["rigid"]},
    }
    grid_search(study, out=tmp_path)
    changed = config.from_dict({**study, "sweep": {**study["sweep"], "frequency": [9.0]}})
    ds = report._study(changed, tmp_path, resume=True, log=lambda m: None)
    assert list(ds["frequency"].values) == [9.0]
    assert list(
        xr.load_dataset(tmp_path / "results.nc", engine="h5netcdf")["frequency"].values
    ) == [9.0]
