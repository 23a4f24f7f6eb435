"""Installed from a built wheel, as from a package index, the command line finds its shipped
configs."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

ROOT = Path(__file__).parents[1]


# ~15 s: builds the wheel (setuptools from the registry) and a fresh environment
def test_a_wheel_installed_in_a_fresh_environment_runs_from_an_empty_folder(tmp_path):
    # Built from a copy of the source alone: a checkout's own build/ would lend the wheel old files.
    src = tmp_path / "src"
    shutil.copytree(
        ROOT,
        src,
        symlinks=True,
        ignore=shutil.ignore_patterns(
            ".git",
            ".venv",
            "build",
            "sweeps",
            "*.egg-info",
            "__pycache__",
            ".pytest_cache",
            ".ruff_cache",
            ".whl",
        ),
    )
    wheels = tmp_path / "wheels"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-q", "-w", str(wheels)],
        check=True,
        timeout=600,
    )
    wheel = next(wheels.glob("wr_jax-*.whl"))
    env_dir = tmp_path / "env"
    subprocess.run([sys.executable, "-m", "venv", str(env_dir)], check=True, timeout=300)
    py = env_dir / "bin" / "python"
    # The dependencies (jax, mujoco ...) from this environment, not downloaded again: its
    # site-packages on the new one's path, after the new one's own (which holds the wheel). The
    # editable install of this checkout is a .pth hook there, which a path entry does not run.
    site = subprocess.run(
        [py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    Path(site, "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [py, "-m", "pip", "install", "--no-deps", "-q", str(wheel)], check=True, timeout=300
    )
    empty = tmp_path / "empty"
    empty.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
    where = subprocess.run(
        [py, "-c", "import wr_jax, sys; print(wr_jax.__file__)"],
        cwd=empty,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert where.startswith(site), where  # the wheel's copy, not this checkout
    dry = subprocess.run(
        [env_dir / "bin" / "wr-jax", "sweep", "lift", "--dry-run"],
        cwd=empty,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert dry.returncode == 0, dry.stderr
    assert dry.stdout.startswith("lift: 270 grid points"), dry.stdout
    info = subprocess.run(
        [env_dir / "bin" / "wr-jax", "info"],
        cwd=empty,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert info.returncode == 0, info.stderr
    assert (
        f"shipped configs ({site}/wr_jax/configs" in info.stdout and "lift, million" in info.stdout
    )
    assert list(empty.iterdir()) == []  # a dry run writes nothing
