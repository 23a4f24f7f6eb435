"""Bad input gets one clear message; diverging runs never spoil a batch; numerics are guarded."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import fast_config
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from wr_jax import config
from wr_jax.config import grid
from wr_jax.engine import runner
from wr_jax.experiments.common import LOOP_GAP, NONFINITE, OK, TRACKING
from wr_jax.physics.water import foot_wrench

CORPUS = sorted((Path(__file__).resolve().parents[1] / "config" / "bad_configs").glob("*.yaml"))


def test_corpus_is_large_enough():
    assert len(CORPUS) >= 30


@pytest.mark.parametrize("path", CORPUS, ids=[p.stem for p in CORPUS])
def test_malformed_config_is_refused_with_a_clear_message(path):
    expected = path.read_text().splitlines()[0].removeprefix("# expect: ").strip()
    with pytest.raises(config.ConfigError) as err:
        grid.design(config.load(path))
    message = str(err.value)
    assert expected in message
    assert "\n" not in message  # one message, one line


def test_cli_refuses_bad_config_exit_2_and_writes_nothing(tmp_path):
    out = tmp_path / "out"
    for path in CORPUS[:3]:
        proc = subprocess.run(
            [sys.executable, "-m", "wr_jax.sweep", str(path), "--out", str(out)],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.startswith("wr_jax.sweep: error: ") and "Traceback" not in proc.stderr
    assert not out.exists()


def test_cli_limits_dry_run_and_unwritable_output(tmp_path):
    big = tmp_path / "big.yaml"
    big.write_text(
        "sweep:\n  frequency: {start: 5, stop: 13, num: 1000}\n"
        "  height: {start: 0.02, stop: 0.09, num: 1000}\n"
    )
    proc = subprocess.run(
        [sys.executable, "-m", "wr_jax.sweep", str(big), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and "pass --yes" in proc.stderr and not (tmp_path / "o").exists()
    lift = Path(__file__).parents[2] / "configs" / "lift.yaml"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "wr_jax.sweep",
            str(lift),
            "--dry-run",
            "--out",
            str(tmp_path / "d"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0 and "270 grid points" in proc.stdout and "estimate" in proc.stdout
    assert not (tmp_path / "d").exists()
    blocker = tmp_path / "file"
    blocker.write_text("")
    proc = subprocess.run(
        [sys.executable, "-m", "wr_jax.sweep", str(lift), "--out", str(blocker / "x")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and "not a writable directory" in proc.stderr


def test_diverging_points_leave_the_rest_bit_identical():
    # The exact engine: a crank gain of 1e4 rad/s (omega_n dt = 5, past the explicit feedback's
    # stability) goes non-finite; water 1e12 times as dense loses crank tracking (its cranks track
    # 100x water: the feedforward is the exact inverse dynamics; at 1e12 the float32 cancellation of
    # the water's torque fails).  The soft-loop engine: density 1e5 opens its loops or loses crank
    # tracking, solref 0.2 s opens them.  The good points share their chunk with the bad ones and
    # must match a run of the good points alone.
    common = {"sim": {"chunk_size": 8}}
    bad = fast_config(
        **common,
        sweep={
            "water.density": [1000.0, 1e12],
            "control.natural_frequency": [150.0, 1e4],
            "frequency": [7.0, 9.0],
        },
    )
    flat, _ = runner.run(bad, grid.axes(bad), quiet=True)
    reason = flat["reason"].reshape(2, 2, 2)
    assert (
        np.all(reason[0, 0] == OK)
        and np.all(reason[1, 0] == TRACKING)
        and np.all(reason[:, 1] == NONFINITE)
    )
    lift = flat["lift"].reshape(2, 2, 2)
    assert np.isnan(lift[1]).all() and np.isnan(lift[:, 1]).all() and flat["valid"].sum() == 2
    good = fast_config(
        **common,
        sweep={
            "water.density": [1000.0],
            "control.natural_frequency": [150.0],
            "frequency": [7.0, 9.0],
        },
    )
    alone, _ = runner.run(good, grid.axes(good), quiet=True)
    for k in ("lift", "thrust", "lift_max", "leg_lift", "loop_gap_max"):
        rest = flat[k].shape[1:]
        np.testing.assert_array_equal(
            flat[k].reshape(2, 2, 2, *rest)[0, 0], alone[k].reshape(2, *rest)
        )
    # The heavy water opens the soft loops at 7 Hz before the tracking check; at 9 Hz both limits
    # are crossed within a few steps of each other, and which is first depends on float32 rounding
    # (tracking on one CPU device, the loop gap on two: each vectorises its share of the chunk).
    soft = fast_config(
        **common, backend="mjx-soft", sweep={"water.density": [1e5], "frequency": [7.0, 9.0]}
    )
    flat, _ = runner.run(soft, grid.axes(soft), quiet=True)
    assert flat["reason"][0] == LOOP_GAP and flat["reason"][1] in (LOOP_GAP, TRACKING)
    soft = fast_config(
        **common,
        backend="mjx-soft",
        sweep={"sim.solref": [[0.002, 1.0], [0.2, 1.0]], "frequency": [9.0]},
    )
    flat, _ = runner.run(soft, grid.axes(soft), quiet=True)
    assert list(flat["reason"]) == [OK, LOOP_GAP]


def test_float64_is_scoped_to_its_run(tmp_path):
    # In a fresh process: float32, float64, float32 again. Precision is a context of each run
    # (nothing global is flipped): the float32 runs are bit-identical and the float64 one agrees
    # with them to float32 rounding of the statistics (benchmarks/README.md: ~1e-5).
    code = (
        "from wr_jax import config; from wr_jax.config import grid; from wr_jax.engine import "
        "runner;"
        "base = {'sim': {'warmup_cycles': 0.5, 'average_cycles': 1}, 'sweep': {'frequency': "
        "[7.0]}};"
        "c32 = config.from_dict(base);"
        "c64 = config.from_dict({**base, 'sim': {**base['sim'], 'precision': 'float64'}});"
        "out = [runner.run(c, grid.axes(c), quiet=True)[0]['lift'] for c in (c32, c64, c32)];"
        "print(*(f'{x.dtype}:{float(x[0])!r}' for x in out))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    (d1, a), (d2, b), (d3, c) = (x.split(":") for x in proc.stdout.strip().splitlines()[-1].split())
    assert (d1, d2, d3) == ("float32", "float64", "float32") and a == c
    assert abs(float(b) / float(a) - 1) < 1e-4


# --- property-based tests -------------------------------------------------------------------

_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-5, 5),
    st.text(max_size=5),
    st.booleans(),
    st.none(),
    st.lists(st.floats(-1, 1), max_size=3),
)
_keys = st.sampled_from(
    [
        "robot.mass",
        "robot.inertia.roll",
        "water.radius",
        "water.n_strips",
        "sim.timestep",
        "run.frequency",
        "run.height",
        "gait.front_rear_phase",
        "sim.solref",
        "robot.masss",
        "experiment",
        "sweep.frequency",
    ]
)


@settings(max_examples=150, deadline=None)
@given(st.dictionaries(_keys, _values, max_size=4))
def test_config_loader_accepts_or_refuses_cleanly(flat):
    data: dict = {}
    for key, value in flat.items():
        node = data
        *parents, leaf = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    try:
        cfg = config.from_dict(data)
        grid.axes(cfg)
    except config.ConfigError as err:
        assert str(err) and "\n" not in str(err)
        return
    assert cfg.robot.mass > 0 and cfg.water.radius > 0 and cfg.sim.timestep > 0
    assert math.isfinite(cfg.run.frequency) and 0 < cfg.run.height <= 1


_vec = st.lists(st.floats(-5, 5), min_size=3, max_size=3).map(np.array)


@settings(max_examples=200, deadline=None)
@given(
    st.integers(0, 2**31 - 1),
    st.floats(-0.1, 0.1),
    _vec,
    _vec.map(lambda w: 20 * w),
    st.sampled_from([1.0, 0.56, 0.25]),
)
def test_foot_wrench_properties(seed, z, v, w, ratio):
    rot = Rotation.random(random_state=seed).as_matrix()
    f, t = foot_wrench(np.array([0.0, 0.0, z]), rot, v, w, pullout_radius_ratio=ratio)
    f, t = np.asarray(f, float), np.asarray(t, float)
    assert np.isfinite(f).all() and np.isfinite(t).all()
    if z > 0.02:  # the whole disc is above the water
        assert not f.any() and not t.any()
    n = rot[:, 2]
    # Pressure acts along the normal only: no tangential force (float32 rounding aside).
    assert np.linalg.norm(np.cross(f, n)) <= 1e-5 * (1 + np.linalg.norm(f))


def test_unreadable_configs_get_one_line_and_status_2(tmp_path):
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(bytes(range(256)) * 4)
    grashof = tmp_path / "links.yaml"
    grashof.write_text("robot: {links: {l2: 0.05}}\n")
    for path, message in (
        (tmp_path, "is a directory"),
        (binary, "cannot be read as a UTF-8 text file"),
        (grashof, "robot.links: links l1..l4"),
    ):
        proc = subprocess.run(
            [sys.executable, "-m", "wr_jax.sweep", str(path)],
            capture_output=True,
            text=True,
            timeout=120,
        )
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1 and message in lines[0], proc.stderr
        assert "Value error" not in lines[0] and "Traceback" not in proc.stderr
