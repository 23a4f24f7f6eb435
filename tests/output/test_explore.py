"""The interactive explorer (issue 20): its data, and the page itself driven in a real Chromium.

The browser is Debian's ``chromium`` with ``chromium-driver``, driven by Selenium.  When they are
missing, the ``browser`` fixture installs them with apt-get (as root); where that cannot be done
the browser tests skip with the reason, except under CI (``CI=true``), where they must run.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import tempfile
import time

import numpy as np
import pytest

from wr_jax import config
from wr_jax.cli import main
from wr_jax.config.grid import slug
from wr_jax.output import explore, film
from wr_jax.studies.search import grid_search

TINY = {"name": "tiny", "sim": {"warmup_cycles": 0.5, "average_cycles": 1}}
GRID = {
    **TINY,
    "sweep": {
        "frequency": [8.0, 10.0],
        "height": [0.04, 0.05, 0.06],
        "footpad": ["rigid", "compliant"],
    },
}
SAMPLED = {
    **TINY,
    "sampling": {"method": "random", "samples": 12, "seed": 1},
    "sweep": {
        "frequency": {"start": 7, "stop": 11},
        "height": {"start": 0.03, "stop": 0.07},
        "footpad": ["rigid", "compliant"],
    },
}
CHROMIUM, DRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    out = tmp_path_factory.mktemp("grid")
    ds = grid_search(GRID, out=out, quiet=True)
    return ds, out


@pytest.fixture(scope="module")
def sampled(tmp_path_factory):
    out = tmp_path_factory.mktemp("sampled")
    return grid_search(SAMPLED, out=out, quiet=True), out


def _install_browser() -> str | None:
    """Install Chromium and its driver if missing; the reason they cannot be, or None."""
    if os.path.exists(CHROMIUM) and os.path.exists(DRIVER):
        return None
    if os.geteuid() != 0 or not shutil.which("apt-get"):
        return (
            "no Chromium, and no root or apt-get to install Debian's chromium and chromium-driver"
        )
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    cmd = ["apt-get", "install", "-y", "-qq", "chromium", "chromium-driver"]
    if subprocess.run(cmd, env=env, capture_output=True).returncode != 0:  # a stale package index
        subprocess.run(["apt-get", "update", "-qq"], env=env, capture_output=True)
        r = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if r.returncode != 0:
            return f"apt-get install chromium chromium-driver failed: {r.stderr.strip()[-300:]}"
    return None


@pytest.fixture(scope="module")
def browser():
    why = _install_browser()
    if why:
        if os.environ.get("CI") == "true":
            pytest.fail(f"the browser tests must run under CI: {why}")
        print(f"skipping the browser tests: {why}")
        pytest.skip(why)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    profile = tempfile.mkdtemp()
    # No network here: without the background-networking flags Chromium keeps dialling out.
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--enable-unsafe-swiftshader",
        "--window-size=1200,1600",
        f"--user-data-dir={profile}",
    ):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(DRIVER), options=opts)
    yield driver
    driver.quit()
    shutil.rmtree(profile, ignore_errors=True)


def _open(driver, path):
    driver.get(path.resolve().as_uri())
    for _ in range(100):  # plotly draws after load
        if driver.execute_script(
            "return document.querySelectorAll('.plot .main-svg, .plot canvas').length > 0"
        ):
            break
        time.sleep(0.1)
    return [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def _curves(driver):
    return driver.execute_script(
        "return document.getElementById('curves').data.filter(t => t.meta !== 'reference')"
        ".map(t => ({name: t.name, x: t.x, y: t.y}))"
    )


def test_payload_holds_every_per_point_variable(grid):
    ds, _ = grid
    data = explore.payload(ds)
    names = {v["name"] for v in data["vars"]}
    assert {"lift", "thrust", "valid", "leg_lift[front_left]", "motor_power[rear]"} <= names
    lift = next(v for v in data["vars"] if v["name"] == "lift")
    np.testing.assert_array_equal(np.array(lift["data"], np.float32), ds["lift"].values.ravel())
    assert lift["units"] == "N" and data["weight"] == pytest.approx(float(ds["weight"]))
    assert [a["name"] for a in data["axes"]] == ["frequency", "height", "footpad"]
    json.dumps(data, allow_nan=False)  # no NaN literal: JSON.parse would refuse the page


def test_films_beside_the_dataset_are_matched_to_their_points(grid, tmp_path):
    ds, _ = grid
    point = {"frequency": 10.0, "height": 0.05, "footpad": "compliant"}
    films = tmp_path / "films"
    films.mkdir()
    (films / f"{slug(point)}.mp4").write_bytes(b"x")
    data = explore.payload(ds, films)
    flat = np.ravel_multi_index((1, 1, 1), ds["lift"].shape)
    assert data["films"] == {flat: f"films/{slug(point)}.mp4"}


def test_explore_command_writes_the_page_and_refuses_bad_input(grid, tmp_path, capsys):
    _, out = grid
    assert (out / "explorer.html").stat().st_size > 1e6  # written by the sweep itself
    assert main(["explore", str(out / "results.nc"), "--out", str(tmp_path / "e.html")]) == 0
    text = (tmp_path / "e.html").read_text()
    assert (
        "<script src" not in text and "<link" not in text
    )  # self-contained: nothing loaded from elsewhere
    assert main(["explore", str(tmp_path / "missing.nc")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_page_loads_and_curves_follow_the_dataset(grid, browser):
    ds, out = grid
    assert _open(browser, out / "explorer.html") == []
    curves = _curves(browser)
    assert [c["name"] for c in curves] == list(ds["footpad"].values)  # one curve per footpad
    for k, f in enumerate(ds["frequency"].values):
        browser.execute_script(
            "const r = document.getElementById('slider-frequency'); r.value = arguments[0];"
            "r.dispatchEvent(new Event('input'));",
            k,
        )
        for c in _curves(browser):
            want = ds["lift"].sel(frequency=f, footpad=c["name"]).values
            np.testing.assert_allclose(np.array(c["y"], float), want, rtol=1e-6)
            assert c["x"] == pytest.approx(list(ds["height"].values))
    browser.execute_script("document.getElementById('toggle-footpad-rigid').click()")
    assert [c["name"] for c in _curves(browser)] == ["compliant"]
    assert [e for e in browser.get_log("browser") if e["level"] == "SEVERE"] == []


def test_hover_shows_the_value_with_units(grid, browser):
    ds, out = grid
    _open(browser, out / "explorer.html")
    browser.execute_script("Plotly.Fx.hover('curves', [{curveNumber: 0, pointNumber: 1}])")
    text = browser.execute_script("return document.querySelector('#curves .hovertext').textContent")
    k = int(browser.execute_script("return document.getElementById('slider-frequency').value"))
    value = float(ds["lift"].isel(frequency=k, height=1).sel(footpad="rigid"))
    assert f"lift = {value:.4g} N" in text and "height = 0.05 m" in text


def test_a_clicked_point_shows_its_command_and_its_film(grid, browser):
    ds, out = grid
    point = {"frequency": 8.0, "height": 0.06, "footpad": "rigid"}
    films = out / "films"
    films.mkdir(exist_ok=True)
    frames = np.random.default_rng(0).integers(0, 255, (3, 48, 64, 3), dtype=np.uint8)
    film.write(films / f"{slug(point)}.mp4", frames, 10.0)
    page = explore.write(ds, out / "with_film.html", films)
    _open(browser, page)
    flat = int(np.ravel_multi_index((0, 2, 0), ds["lift"].shape))
    browser.execute_script(
        "document.getElementById('curves').emit('plotly_click', {points: [{customdata: "
        "arguments[0]}]})",
        flat,
    )
    command = browser.execute_script("return document.getElementById('render-command').textContent")
    src = browser.execute_script(
        "const v = document.getElementById('film'); return v ? v.getAttribute('src') : null"
    )
    assert src == f"films/{slug(point)}.mp4"
    at = re.search(r"--at (.*)", command).group(1).split()
    assert slug(config.set_values(at, "--at")) == slug(point)  # running the command makes that film


def test_map_cells_are_the_dataset_values(grid, browser):
    ds, out = grid
    _open(browser, out / "explorer.html")
    z = browser.execute_script("return document.getElementById('map').data[0].z")
    at = browser.execute_script("return document.getElementById('map-at-footpad').value")
    want = ds["lift"].sel(footpad=at).transpose("frequency", "height").values
    np.testing.assert_allclose(np.array(z, float), want, rtol=1e-6)


def test_sampled_design_brushing_selects_the_points_in_range(sampled, browser):
    ds, out = sampled
    assert _open(browser, out / "explorer.html") == []
    lo, hi = 8.0, 10.0
    browser.execute_script(
        "Plotly.restyle('parcoords', {'dimensions[0].constraintrange': [[arguments[0], "
        "arguments[1]]]})",
        lo,
        hi,
    )
    rows = browser.execute_script(
        "return document.querySelectorAll('#selected tr[data-point]').length"
    )
    f = ds["frequency"].values
    assert rows == int(((f >= lo) & (f <= hi)).sum()) and 0 < rows < len(f)
    shown = browser.execute_script("return document.getElementById('selected-count').textContent")
    assert shown.startswith(f"{rows} of {len(f)} samples")


def test_a_page_past_its_point_limit_is_refused_and_a_sweep_skips_it(tmp_path, monkeypatch):
    from wr_jax import ConfigError, grid_search

    monkeypatch.setattr(explore, "MAX_POINTS", 5)
    ds = grid_search(
        {
            "model": "reduced",
            "sweep": {"frequency": [8.0, 10.0], "height": [0.04, 0.05, 0.06], "footpad": ["rigid"]},
        },
        out=tmp_path / "d",
    )
    assert (tmp_path / "d" / "results.nc").exists() and not (
        tmp_path / "d" / "explorer.html"
    ).exists()
    with pytest.raises(ConfigError, match="6 points are more than a page holds"):
        explore.write(ds, tmp_path / "page.html")
    assert not (tmp_path / "page.html").exists()
