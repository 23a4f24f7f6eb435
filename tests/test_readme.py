"""CI proves the README: .ci/run's command is the README's test command, verbatim."""

from pathlib import Path

ROOT = Path(__file__).parents[1]


def test_ci_runs_the_readme_test_command():
    command = (ROOT / ".ci" / "run").read_text().strip().splitlines()[-1]
    assert "pytest" in command
    assert command in (ROOT / "README.md").read_text()


def test_readme_shows_the_main_job():
    assert "python -m wr_jax.sweep configs/lift.yaml" in (ROOT / "README.md").read_text()
