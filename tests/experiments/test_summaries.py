"""Every summary line speaks for every swept axis (issue 44): with an extra axis of 2 values a line
for each, naming it; of 30 values, ranges over it, naming it.  Datasets are made by hand, with
numbers whose summary is known in closed form."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
import yaml

from wr_jax.cli.sweep import highlights

MASS, G = 0.06163, 9.81
WEIGHT = MASS * G
FREQ = np.array([7.0, 9.0, 11.0, 13.0])
HEIGHT = np.array([0.04, 0.05, 0.06])


def _coords(n: int) -> dict:
    return {
        "frequency": ("frequency", FREQ, {"key": "frequency"}),
        "height": ("height", HEIGHT, {"key": "height"}),
        "footpad": ("footpad", np.array(["rigid", "compliant"]), {"key": "footpad"}),
        "density": ("density", 1000.0 + np.arange(n), {"key": "water.density"}),
    }


def _attrs(experiment: str) -> dict:
    config = {"robot": {"mass": MASS, "tail": {"mass": 0.0}}, "water": {"gravity": G}}
    return {"experiment": experiment, "weight_N": WEIGHT, "config": yaml.safe_dump(config)}


def _lift_map(n: int) -> xr.Dataset:
    """Lift = W (f / 10 Hz)(rho / 1000)(1 - 10 |h - 0.05|), the compliant pad at half: the best
    height is 50 mm; the rigid pad carries the weight from 10^4 / rho Hz (linear between 9 and 11
    Hz), the compliant one from 2 x that (past the swept 13 Hz: never)."""
    c = _coords(n)
    f = FREQ[:, None, None, None] / 10
    h = 1 - 10 * np.abs(HEIGHT[None, :, None, None] - 0.05)
    pad = np.array([1.0, 0.5])[None, None, :, None]
    rho = c["density"][1][None, None, None, :] / 1000
    lift = xr.DataArray(WEIGHT * f * h * pad * rho, dims=list(c), coords=c)
    return xr.Dataset({"lift": lift}, attrs=_attrs("fixed"))


def test_a_lift_map_with_an_extra_axis_of_two_has_a_line_for_each_value():
    lines = highlights(_lift_map(2))
    assert len(lines) == 5  # 2 footpads x 2 densities, then the weight
    for pad in ("rigid", "compliant"):
        for rho in (1000, 1001):
            (line,) = [ln for ln in lines if ln.startswith(f"{pad}, water.density {rho}:")]
            assert "best height 7 Hz 50 mm, 9 Hz 50 mm" in line
            if pad == "rigid":
                assert f"carries the weight from {1e4 / rho:.2f} Hz" in line, line
            else:
                assert "never carries the weight" in line, line


def test_a_lift_map_with_an_extra_axis_of_thirty_gives_ranges_over_it():
    lines = highlights(_lift_map(30))
    assert len(lines) == 3  # a line per footpad, then the weight
    rigid = lines[0]
    assert rigid.startswith("rigid: best height 50-50 mm;")
    assert f"carries the weight from {1e4 / 1029:.2f}-{10:.2f} Hz" in rigid, rigid
    assert rigid.endswith("over the 30 values of water.density (1000-1029)")
    assert "never carries the weight" in lines[1] and lines[1].startswith("compliant:")


def _vertical(n: int) -> xr.Dataset:
    """Steady height = 30 mm + f + (rho - 1000) / 10 mm."""
    c = {k: v for k, v in _coords(n).items() if k != "height"}
    sh = (30 + FREQ[:, None, None] + (c["density"][1][None, None, :] - 1000) / 10) * 1e-3
    sh = np.broadcast_to(sh, (len(FREQ), 2, n))
    da = xr.DataArray(sh, dims=list(c), coords=c)
    return xr.Dataset({"steady_height": da}, attrs=_attrs("vertical"))


def test_steady_heights_with_an_extra_axis_of_two_and_of_thirty():
    two = highlights(_vertical(2))
    assert len(two) == 4
    assert (
        "rigid, water.density 1001: steady height (from rest, highest start) 7 Hz 37 mm" in (two[1])
    )
    thirty = highlights(_vertical(30))
    assert len(thirty) == 2  # a line per footpad
    assert thirty[0] == (
        "rigid: steady height (from rest, highest start) 37-46 mm over 7-13 Hz over the 30 "
        "values of water.density (1000-1029)"
    )


@pytest.mark.parametrize("n", [2, 30])
def test_the_roll_pendulum_line_says_it_does_not_follow_the_extra_axis(n):
    c = _coords(n)
    amp = xr.DataArray(
        np.zeros((len(FREQ), 2, n)),
        dims=("frequency", "inertia", "density"),
        coords={"frequency": c["frequency"], "inertia": [1e-5, 2e-5], "density": c["density"]},
    )
    ds = xr.Dataset(
        {"roll_amplitude": amp, "min_inertia": ("frequency", np.full(len(FREQ), 3e-5))},
        attrs=_attrs("roll"),
    )
    (line,) = highlights(ds)
    assert line.endswith("(at the config's own water.density: f_max is not swept)"), line


@pytest.mark.parametrize("n", [2, 30])
def test_pitch_counts_speak_for_every_run(n):
    c = _coords(n)
    shape = (len(FREQ), n)
    coords = {"frequency": c["frequency"], "density": c["density"]}
    ds = xr.Dataset(
        {
            "outcome": (("frequency", "density"), np.full(shape, 2)),
            "failure_time": (("frequency", "density"), np.full(shape, 0.5)),
        },
        coords=coords,
        attrs=_attrs("pitch"),
    )
    lines = highlights(ds)
    assert f"{len(FREQ) * n} " in lines[0], lines
    by = [ln for ln in lines if "by density" in ln]
    assert len(by) == (1 if n == 2 else 0)


def test_the_lift_map_figure_says_which_value_of_an_extra_axis_it_shows(tmp_path):
    from wr_jax.output import plots

    fig = plots.lift_map(_lift_map(2), tmp_path / "lift_map.png")
    title = fig._suptitle.get_text()
    assert title == "at water.density = 1000 (the first of 2; results.nc holds all)", title
