"""The command line end to end: a tiny sweep writes a dataset that re-opens correctly."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

BAD = Path(__file__).resolve().parents[1] / "config" / "bad_configs" / "56_integrator_rk4.yaml"


def _write(tmp_path, data):
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_cli_tiny_sweep_writes_dataset(tmp_path):
    cfg = {
        "sim": {"warmup_cycles": 0.5, "average_cycles": 1},
        "sweep": {
            "frequency": [8.0],
            "height": {"start": 0.04, "stop": 0.06, "num": 2},
            "footpad": ["rigid"],
        },
    }
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "wr_jax.sweep", str(_write(tmp_path, cfg)), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    assert "2 runs: 2 ok" in proc.stdout and "chunk 1/1" in proc.stderr
    # stdout carries only our lines: mujoco.mjx's "Failed to import warp" is kept off it.
    assert "warp" not in proc.stdout and proc.stdout.splitlines()[0].startswith("2 runs")
    ds = xr.open_dataset(out / "results.nc", engine="h5netcdf")
    assert dict(ds.sizes) == {
        "frequency": 1,
        "height": 2,
        "footpad": 1,
        "leg": 4,
        "motor": 2,
        "side": 2,
    }
    # CF conventions and provenance: coded variables carry flags, the command and versions are kept.
    assert ds.attrs["Conventions"] == "CF-1.10" and "python -m wr_jax.sweep" in ds.attrs["history"]
    assert ds.attrs["date_created"] and ds.attrs["jax_version"] and ds.attrs["mujoco_version"]
    assert list(ds["reason"].attrs["flag_values"]) == [0, 1, 2, 3]
    assert ds["reason"].attrs["flag_meanings"].split()[0] == "ok"
    assert (
        float(ds["weight"]) == pytest.approx(0.06163 * 9.81) and ds["weight"].attrs["units"] == "N"
    )
    assert "units" not in ds["footpad"].attrs and ds["frequency"].attrs["units"] == "Hz"
    np.testing.assert_allclose(ds["height"].values, [0.04, 0.06])
    assert ds["lift"].attrs["units"] == "N" and ds["height"].attrs["units"] == "m"
    assert ds["valid"].values.all() and np.isfinite(ds["lift"].values).all()
    resolved = yaml.safe_load(ds.attrs["config"])
    assert resolved["sim"]["average_cycles"] == 1 and resolved["robot"]["mass"] == 0.06163
    assert (out / "lift_map.png").stat().st_size > 1000
    assert not list(out.glob("*.tmp"))


def test_cli_bad_config_exits_2_and_writes_nothing(tmp_path):
    out = tmp_path / "never"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "wr_jax.sweep",
            str(_write(tmp_path, {"sweep": {"hieght": [0.05]}})),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "sweep.hieght" in proc.stderr and "did you mean 'height'" in proc.stderr
    assert not out.exists()


def test_help_and_config_errors_do_not_wait_for_jax(tmp_path):
    # --help and a bad config answer before JAX and MuJoCo are imported (benchmarks/compile.py
    # measures the time); the bad config still exits 2 with its one-line message.
    code = (
        "import sys\n"
        "from wr_jax.cli import main\n"
        f"rc = main(['sweep', {str(BAD)!r}])\n"
        "try:\n"
        "    main(['sweep', '--help'])\n"
        "except SystemExit:\n"
        "    pass\n"
        "print(rc, 'jax' in sys.modules, 'mujoco' in sys.modules)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "2 False False"
    assert "sim.integrator: Input should be 'euler' or 'implicitfast'" in proc.stderr


def _cli(*args, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", "wr_jax.sweep", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_sweep_axes_from_the_command_line():
    lift = Path(__file__).parents[2] / "configs" / "lift.yaml"
    proc = _cli(
        lift,
        "--sweep",
        "frequency=7,9",
        "--set",
        "sweep.height=[0.05]",
        "--set",
        "water.density=998",
        "--print-config",
    )
    assert proc.returncode == 0, proc.stderr
    cfg = yaml.safe_load(proc.stdout)
    assert cfg["sweep"] == {
        "height": [0.05],
        "footpad": ["rigid", "compliant"],
        "frequency": [7, 9],
    }
    assert cfg["water"]["density"] == 998 and cfg["name"] == "lift"
    # A swept key cannot be --set (it would be silently overridden by the axis).
    proc = _cli(lift, "--set", "frequency=9")
    assert (
        proc.returncode == 2
        and "--set frequency: the config sweeps it (sweep.frequency)" in proc.stderr
    )
    proc = _cli(lift, "--set", "sweep=1")
    assert (
        proc.returncode == 2
        and "'sweep' holds the axes" in proc.stderr
        and "did you mean" not in proc.stderr
    )
    proc = _cli(lift, "--sweep", "frequncy=7")
    assert proc.returncode == 2 and "did you mean 'frequency'" in proc.stderr


def test_a_finished_dataset_is_not_overwritten_without_force(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.nc").write_text("a finished run")
    lift = Path(__file__).parents[2] / "configs" / "lift.yaml"
    proc = _cli(lift, "--out", out)
    assert proc.returncode == 2 and "holds a finished run (results.nc); pass --force" in proc.stderr
    assert (out / "results.nc").read_text() == "a finished run"
    assert _cli(lift, "--out", out, "--dry-run").returncode == 0  # looking is allowed


def test_one_command_line_plots_exports_and_informs(tmp_path):
    from wr_jax import grid_search

    # A dataset in a second from the reduced model; the commands work on any results.nc.
    grid_search(
        {
            "model": "reduced",
            "sweep": {"frequency": [8.0, 10.0], "height": [0.04, 0.05, 0.06], "footpad": ["rigid"]},
        },
        out=tmp_path / "d",
    )
    run = [sys.executable, "-m", "wr_jax"]
    version = subprocess.run([*run, "--version"], capture_output=True, text=True, timeout=60)
    assert version.returncode == 0 and version.stdout.startswith("wr_jax ")
    info = subprocess.run([*run, "info"], capture_output=True, text=True, timeout=120)
    assert info.returncode == 0 and "compilation cache:" in info.stdout and "lift" in info.stdout
    export = subprocess.run(
        [*run, "export", tmp_path / "d" / "results.nc", "--out", tmp_path / "d.csv"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert export.returncode == 0, export.stderr
    import pandas as pd

    frame = pd.read_csv(tmp_path / "d.csv")
    assert len(frame) == 6 and {"frequency", "height", "footpad", "lift"} <= set(frame.columns)
    ds = xr.load_dataset(tmp_path / "d" / "results.nc", engine="h5netcdf")
    row = frame[(frame.frequency == 10.0) & (frame.height == 0.05)]
    expected = float(ds["lift"].sel(frequency=10.0, height=0.05, footpad="rigid"))
    assert float(row["lift"].iloc[0]) == pytest.approx(expected, rel=1e-6)
    plot = subprocess.run(
        [*run, "plot", tmp_path / "d" / "results.nc", "--out", tmp_path / "figs"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert plot.returncode == 0 and (tmp_path / "figs" / "lift_map.png").stat().st_size > 1000
    bad = subprocess.run(
        [*run, "plot", tmp_path / "missing.nc"], capture_output=True, text=True, timeout=60
    )
    assert bad.returncode == 2 and "missing.nc' does not exist" in bad.stderr
    # A shipped config by its name, from any directory.
    dry = subprocess.run(
        [*run, "sweep", "lift", "--dry-run"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert dry.returncode == 0 and dry.stdout.startswith("lift: 270 grid points"), dry.stderr


def test_summary_labels_unset_axis_values():
    from wr_jax.experiments.text import label as _label

    assert [_label(v) for v in (None, float("nan"), 0.02, 7, "rigid")] == [
        "null",
        "null",
        "0.02",
        "7",
        "rigid",
    ]


def _run(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "wr_jax", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=cwd,
    )


def test_a_config_without_a_sweep_runs_its_point_and_resume_reads_it_back(tmp_path):
    import pandas as pd

    path = _write(tmp_path, {"name": "one", "sim": {"warmup_cycles": 0.5, "average_cycles": 1}})
    out = tmp_path / "out"
    first = _run("sweep", path, "--out", out)
    assert first.returncode == 0, first.stderr
    assert "1 runs: 1 ok" in first.stdout and "\nlift 0." in first.stdout
    assert (
        "weight compared with: 0.6046 N = (robot.mass 61.63 g + robot.tail.mass 0 g)"
        in first.stdout
    )
    ds = xr.load_dataset(out / "results.nc", engine="h5netcdf")
    assert ds["lift"].dims == () and (out / "explorer.html").stat().st_size > 1000
    assert '"point_dims":[]' in (out / "explorer.html").read_text()
    again = _run("sweep", path, "--out", out, "--resume")
    assert again.returncode == 0, again.stderr
    assert "the run finished earlier (nothing to resume); 1 runs: 1 ok" in again.stdout
    other = _run("sweep", path, "--out", out, "--resume", "--set", "run.frequency=9")
    assert (
        other.returncode == 2
        and "holds a finished run of a different config (run.frequency: 7.0 -> 9.0)" in other.stderr
    )
    assert _run("export", out / "results.nc").returncode == 0
    frame = pd.read_csv(out / "results.csv")
    assert (
        len(frame) == 1
        and frame["reason"].tolist() == ["ok"]
        and frame["weight_N"].iloc[0] == pytest.approx(0.6045903, rel=1e-6)
    )


def test_dense_sweeps_summarise_in_ranges_and_draw_a_map(tmp_path):
    out = tmp_path / "dense"
    proc = _run(
        "sweep",
        "reduced_lift",
        "--out",
        out,
        "--yes",
        "--no-explorer",
        "--sweep",
        "frequency={start: 5, stop: 13, num: 200}",
        "--sweep",
        "height={start: 0.02, stop: 0.1, num: 50}",
    )
    assert proc.returncode == 0, proc.stderr
    rigid = next(ln for ln in proc.stdout.splitlines() if ln.startswith("rigid:"))
    assert (
        "over 200 frequencies 5-13 Hz" in rigid
        and "carries the weight from 7.6" in rigid
        and len(rigid) < 200
    )
    from matplotlib import image

    assert image.imread(out / "lift_map.png").shape[1] > 600
    from wr_jax.output import plots

    ds = xr.load_dataset(out / "results.nc", engine="h5netcdf")
    fig = plots.lift_map(ds)
    assert len(fig.axes) == 3 and not fig.axes[0].get_legend()  # two maps and a colour bar
    assert fig.axes[1].get_legend().get_title().get_text().startswith("dashed: weight 0.605 N")
    few = plots.lift_map(ds.isel(frequency=slice(0, 10)))
    assert (
        len(few.axes) == 2 and len(few.axes[1].get_legend().get_texts()) == 11
    )  # 10 curves and the weight
    csv = _run("export", out / "results.nc")
    assert csv.returncode == 0 and "20,000 rows" in csv.stdout


def test_malformed_command_line_yaml_is_one_line(tmp_path):
    lift = Path(__file__).parents[2] / "configs" / "lift.yaml"
    for args in (["--set", "sweep.height=[0.05,"], ["--sweep", "height={start: 0.03"]):
        proc = _cli(lift, *args, "--dry-run")
        assert (
            proc.returncode == 2
            and "is not a valid YAML value" in proc.stderr
            and "Traceback" not in proc.stderr
        )


def test_the_report_finds_its_configs_from_any_directory(tmp_path, monkeypatch):
    from wr_jax.paper import report

    monkeypatch.chdir(tmp_path)
    cfgs = report._configs(quick=True)
    assert cfgs["lift"].experiment == "fixed" and cfgs["height"].experiment == "vertical"


def test_a_swept_mass_gives_each_point_its_own_weight(tmp_path):
    import pandas as pd

    from wr_jax import grid_search

    fast = {"sim": {"warmup_cycles": 0.5, "average_cycles": 1}}
    ds = grid_search(
        {
            **fast,
            "sweep": {
                "robot.mass": [0.05, 0.07],
                "frequency": [8.0, 10.0],
                "height": [0.04, 0.05],
                "footpad": ["rigid"],
            },
        },
        out=tmp_path / "d",
        explorer=False,
    )
    assert ds["weight"].dims == ("robot.mass",)
    np.testing.assert_allclose(ds["weight"].values, np.array([0.05, 0.07]) * 9.81, rtol=1e-12)
    sampled = grid_search(
        {
            **fast,
            "sampling": {"method": "random", "samples": 4, "seed": 1},
            "sweep": {"robot.mass": {"start": 0.05, "stop": 0.08}, "height": [0.05]},
        }
    )
    np.testing.assert_allclose(
        sampled["weight"].values, sampled["robot.mass"].values * 9.81, rtol=1e-12
    )
    assert _run("export", tmp_path / "d" / "results.nc").returncode == 0
    frame = pd.read_csv(tmp_path / "d" / "results.csv")
    np.testing.assert_allclose(frame["weight_N"], frame["robot.mass"] * 9.81, rtol=1e-6)
    from wr_jax.cli.sweep import highlights

    lines = highlights(ds)
    assert "each point's own, 0.4905-0.6867 N over the swept robot.mass" in lines[-1]
    assert "(each line above with its own values' weight)" in lines[-1]
    for mass in ("0.05", "0.07"):  # a line for each swept mass, naming it
        assert any(f"robot.mass {mass}" in line for line in lines[:-1]), lines


@pytest.mark.parametrize(
    "argv",
    [
        ["sweep", "lift", "--set", "sweep.height=[0.05,"],
        ["sweep", "lift", "--sweep", "height=[0.05,"],
        ["sweep", "lift", "--set", "run.frequency"],
        ["sweep", "no/such/config.yaml"],
        ["sweep", "BROKEN_YAML"],
        ["render", "lift", "--at", "frequency=[9"],
        ["render", "lift", "--size", "big"],
        ["optimize", "--set", "optimize.starts=["],
        ["uncertainty", "--set", "no.such.key=1"],
        ["pitch-model", "--frequency", "seven"],
        ["sensitivity", "--steps", "abc"],
        ["explore", "no/such/results.nc"],
        ["plot", "no/such/results.nc"],
        ["export", "no/such/results.nc"],
        ["convergence", "no/such/results.nc", "frequency"],
    ],
)
def test_every_bad_command_line_value_is_one_line_and_exit_2(argv, tmp_path, capsys):
    from wr_jax.cli import main

    broken = tmp_path / "broken.yaml"
    broken.write_text("sweep: {frequency: [7, 9\n")
    argv = [str(broken) if a == "BROKEN_YAML" else a for a in argv]
    assert main([*argv, *(["--out", str(tmp_path / "o")] if argv[0] == "sweep" else [])]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"wr-jax {argv[0]}: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err and not (tmp_path / "o").exists()


def test_the_wrote_line_names_the_trajectories_and_their_figure():
    from wr_jax import config
    from wr_jax.studies.search import written_trajectories as tracks

    assert tracks(config.load("roll")) == ["trajectories.nc", "roll_vs_time.png"]
    assert tracks(config.load("height")) == ["trajectories.nc", "height_vs_time.png"]
    assert tracks(config.load("lift")) == []
