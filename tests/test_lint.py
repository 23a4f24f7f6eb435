"""The code passes ruff (the rules in pyproject.toml), is in ruff format's one style, and passes
mypy (its basic mode, pyproject.toml's [tool.mypy]): CI runs all three through the test command."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TREES = ["wr_jax", "tests", "benchmarks"]


def _tool(name: str) -> str:
    return shutil.which(name) or str(Path(sys.executable).with_name(name))


def test_ruff_finds_nothing():
    proc = subprocess.run(
        [_tool("ruff"), "check", *TREES], cwd=ROOT, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_the_code_is_in_ruff_formats_style():
    proc = subprocess.run(
        [_tool("ruff"), "format", "--check", *TREES], cwd=ROOT, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_mypy_finds_nothing_in_the_package():
    proc = subprocess.run([_tool("mypy")], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-5000:] + proc.stderr
