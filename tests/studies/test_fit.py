"""wr-jax fit: its intervals cover a known truth, its Jacobian is the statistic's, it flags what
the data cannot determine, and bad data is one line with exit status 2."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from conftest import fast_config

from wr_jax import cli, config
from wr_jax.studies import fit, uncertainty

# A small lift table (2 heights x 3 frequencies x 2 pads, 12 rows) of short fast-config runs.
SWEEP = {"frequency": [8.0, 10.0, 12.0], "height": [0.04, 0.06], "footpad": ["rigid", "compliant"]}
PARAMS = {"water.drag_coefficient": [0.3, 1.5], "water.footpads.compliant": [0.05, 0.6]}
TRUTH = {"water.drag_coefficient": 0.85, "water.footpads.compliant": 0.35}


def _cfg(**extra):
    return fast_config(sweep=SWEEP, fit={"parameters": PARAMS}, **extra)


def _data(cfg, table, tmp_path, name="data.csv"):
    path = tmp_path / name
    table.to_csv(path, index=False)
    return fit.read_data(cfg, path)


def _fits(seeds, tmp_path, sd="2%"):
    cfg = _cfg()
    out = []
    for seed in seeds:
        table, _ = fit.synthesize(cfg, TRUTH, sd, seed)
        out.append(fit.run(cfg, _data(cfg, table, tmp_path)))
    return out


def _check_coverage(results, min_covered):
    truth = np.array(list(TRUTH.values()))
    theta = np.array([r.theta for r in results])
    se = np.array([r.se for r in results])
    level = results[0].cfg.fit.level
    covered = np.array([(r.low <= truth) & (truth <= r.high) for r in results])
    assert level == 0.95 and all(r.identified.all() for r in results)
    assert covered.sum(axis=0).min() >= min_covered, covered.sum(axis=0)
    # The estimates' scatter over the seeds against the errors the fits report: within 1.5x.
    ratio = theta.std(axis=0, ddof=1) / se.mean(axis=0)
    assert np.all((ratio > 1 / 1.5) & (ratio < 1.5)), ratio
    # chi^2 over the seeds: its mean is the degrees of freedom, within 3 standard errors.
    chi2, dof = np.array([r.chi2 for r in results]), results[0].dof
    assert abs(chi2.mean() - dof) < 3 * np.sqrt(2 * dof / len(results)), chi2


def test_intervals_cover_the_truth_in_20_seeds(tmp_path):
    # 95% intervals: >= 17 of 20 seeds (a binomial(20, 0.95) is below 17 with 1.6% probability).
    # Heteroscedastic noise (2% of each value): a fit that dropped the weights fails the scatter.
    _check_coverage(_fits(range(20), tmp_path), 17)


def test_jacobian_is_the_statistics_central_difference():
    from wr_jax.config.grid import design

    cfg = _cfg(sim={"precision": "float64"})

    d = design(cfg)
    rows = fit.Data(
        "(rows)",
        d,
        ["lift"],
        np.zeros((d.n_points, 1)),
        None,
        fit._footpads(cfg, d),
    )
    params = fit.parameters(cfg, rows)
    theta = np.array([0.8, 0.3])
    _, jac = fit.evaluate(cfg, rows, params, theta)
    for j in range(2):
        h = 1e-4 * theta[j]
        up, _ = fit.evaluate(cfg, rows, params, theta + h * np.eye(2)[j])
        down, _ = fit.evaluate(cfg, rows, params, theta - h * np.eye(2)[j])
        fd = (up - down)[:, 0] / (2 * h)
        assert np.max(np.abs(jac[:, 0, j] - fd)) <= 1e-6 * np.max(np.abs(fd)), j
    # The pad's ratio reaches the compliant rows only.
    assert np.all(jac[rows.footpads == "rigid", 0, 1] == 0)
    assert np.all(jac[rows.footpads == "compliant", 0, 1] != 0)


def test_the_hull_drag_of_a_fixed_base_is_flagged(tmp_path):
    cfg = fast_config(
        sweep=SWEEP,
        fit={"parameters": {"water.drag_coefficient": [0.3, 1.5], "hull_drag": [0.5, 2.0]}},
    )
    table, _ = fit.synthesize(cfg, {"water.drag_coefficient": 0.85}, "2%", 0)
    res = fit.run(cfg, _data(cfg, table, tmp_path))
    assert res.identified.tolist() == [True, False]
    assert np.isnan(res.se[1]) and np.isfinite(res.se[0])
    assert res.theta[1] == cfg.robot.hull.drag_coefficient  # held: no row responds to it
    assert res.starts[0].evaluations < 20
    assert "derivative is 0 at every row" in fit.summary(res)
    assert f"hull_drag = {cfg.robot.hull.drag_coefficient:.5g}: NOT DETERMINED" in fit.summary(res)


def test_two_parameters_that_trade_off_are_flagged():
    # Two columns in a fixed ratio (a constructed Jacobian): only their other combination is
    # determined; a third, independent one keeps its error bar.
    rng = np.random.default_rng(0)
    a, c = rng.normal(size=(2, 30))
    jw = np.stack([a, 2 * a, c], axis=1)
    got = fit.identify(jw, np.array([1.0, 0.5, 1.0]), np.ones(3), 1.0, 1.0)
    assert got.identified.tolist() == [False, False, True]
    assert np.isfinite(got.covariance[2, 2]) and np.isnan(got.covariance[0, 0])
    assert got.covariance[2, 2] == pytest.approx(1 / (c @ c))
    # Columns that differ: flagged exactly when the weakest direction's relative error s / S_min
    # passes the limit.
    jw[:, 1] += 0.3 * rng.normal(size=30)
    theta = np.array([1.0, 0.5, 1.0])
    weakest = 1 / np.linalg.svd(jw * theta, compute_uv=False).min()
    assert 1 < weakest < 3
    assert fit.identify(jw, theta, np.ones(3), 1.0, 1.1 * weakest).identified.all()
    assert not fit.identify(jw, theta, np.ones(3), 1.0, 0.9 * weakest).identified.all()


def test_cli_writes_the_fit_and_a_config_whose_uncertainty_loads(tmp_path):
    cfg_path = tmp_path / "fit.yaml"
    cfg_path.write_text(
        yaml.safe_dump(
            {
                **_cfg().model_dump(mode="json"),
                "fit": {"data": "rows.csv", "parameters": PARAMS},
            }
        )
    )
    assert (
        cli.main(
            [
                "fit",
                str(cfg_path),
                "--synthesize",
                str(tmp_path / "rows.csv"),
                "--sd",
                "0.02",
                "--truth",
                "water.drag_coefficient=0.85",
                "--truth",
                "water.footpads.compliant=0.35",
            ]
        )
        == 0
    )
    head = (tmp_path / "rows.csv").read_text().splitlines()[:4]
    assert head[0].startswith("# SYNTHETIC DATA") and "water.drag_coefficient = 0.85" in head[1]
    assert "--synthesize" in head[3]
    out = tmp_path / "out"
    assert cli.main(["fit", str(cfg_path), "--out", str(out), "--quiet"]) == 0
    got = json.loads((out / "fit.json").read_text())
    assert set(got["parameters"]) == set(PARAMS) and got["dof"] == 12 - 2
    assert {p.name for p in out.iterdir()} == {
        "fit.json",
        "config.yaml",
        "residuals.png",
        "fitted.png",
    }
    fitted = config.load(out / "config.yaml")
    d = got["parameters"]["water.drag_coefficient"]
    assert fitted.water.drag_coefficient == d["estimate"]
    ps = uncertainty.check(fitted.model_copy(update={"sweep": {"frequency": [10.0]}}))
    assert [p.is_normal for p in ps] == [True, True] and ps[0].sd == d["se"]
    assert fitted.uncertainty.correlation[0][1] == pytest.approx(got["correlation"][0][1])


def test_normal_uncertainty_draws_have_the_fits_mean_sd_and_correlation():
    cfg = fast_config(
        uncertainty={
            "parameters": {
                "water.drag_coefficient": {"mean": 0.85, "sd": 0.01},
                "water.footpads.compliant": {"mean": 0.35, "sd": 0.02},
            },
            "correlation": [[1.0, 0.6], [0.6, 1.0]],
            "samples": 1024,
        }
    )
    ps = uncertainty.parameters(cfg)
    u = uncertainty.unit_sample(cfg, ps)
    v = uncertainty.normal_values(cfg, ps, u)
    ab = u.reshape(-1, len(ps) + 2, len(ps))[:, [0, -1]].reshape(-1, len(ps))  # independent rows
    x = uncertainty.normal_values(cfg, ps, ab)
    assert np.mean(x[0]) == pytest.approx(0.85, abs=3 * 0.01 / np.sqrt(2048))
    assert np.std(x[1]) == pytest.approx(0.02, rel=0.05)
    assert np.corrcoef(x[0], x[1])[0, 1] == pytest.approx(0.6, abs=0.05)
    assert len(v[0]) == len(u)


@pytest.mark.parametrize(
    "rows, sets, message",
    [
        ("frequency,height,footpad\n10,0.05,rigid\n", [], "no measured statistic"),
        (
            "frequency,height,footpad,lift,colour\n10,0.05,rigid,1,red\n",
            [],
            "no such setting 'colour'",
        ),
        ("frequency,height,footpad,lift\n10,0.05,rigid,nan\n", [], "row 1, column 'lift'"),
        ("frequency,lift,lift_sd\n10,1.0,-0.1\n9,1,0.1\n", [], "an sd is positive"),
        ("frequency,lift,lift_sd\n10,1.0,0\n9,1,0.1\n", [], "an sd is positive"),
        ("frequency,lift,lift_sd\n-3,1.0,0.1\n9,1,0.1\n", [], "row 1, column 'frequency' = -3"),
        ("frequency,lift\n10,1.0\n9,1.1\n", [], "2 measured values for 2 parameters"),
        (
            "frequency,lift\n10,1.0\n9,1.1\n8,1.2\n",
            ["fit.parameters={water.seal_coefficient: [1, 3]}"],
            "water.seal_coefficient cannot be fitted: the cavity's seal is a switch in time",
        ),
        (
            "frequency,lift\n10,1.0\n9,1.1\n8,1.2\n",
            ["fit.parameters={frequency: [5, 12]}"],
            "is a column of the data",
        ),
        ("frequency,lift_sd\n10,1.0\n", [], "no measured statistic"),
    ],
)
def test_bad_data_is_one_line_and_exit_2(tmp_path, capsys, rows, sets, message):
    (tmp_path / "d.csv").write_text(rows)
    args = ["fit", "lift", "--data", str(tmp_path / "d.csv"), "--out", str(tmp_path / "o")]
    args += [
        "--set",
        "fit.parameters={water.drag_coefficient: [0.3, 1.5], pullout_ratio: [0.1, 0.5]}",
    ]
    for s in sets:
        args += ["--set", s]
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "o").exists()


def test_a_free_body_fits_its_steady_heights(tmp_path):
    # The vertical experiment's own derivative rule (every run to vertical.max_time).
    cfg = fast_config(
        experiment="vertical",
        vertical={"max_time": 1.5},
        run={"height": 0.06},
        sweep={"frequency": [10.0, 12.0], "footpad": ["rigid", "compliant"]},
        fit={"parameters": {"water.drag_coefficient": [0.3, 1.5]}},
    )
    table, _ = fit.synthesize(cfg, {"water.drag_coefficient": 0.85}, "0.002", 3)
    res = fit.run(cfg, _data(cfg, table, tmp_path))
    assert res.data.stats == ["steady_height"] and res.identified.all()
    assert res.low[0] < 0.85 < res.high[0] and 0.005 < res.se[0] < 0.2
