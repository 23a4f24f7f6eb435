"""CI proves the README: .ci/run's command is the README's test command, verbatim."""

from pathlib import Path

ROOT = Path(__file__).parents[1]


def test_ci_runs_the_readme_test_command():
    command = (ROOT / ".ci" / "run").read_text().strip().splitlines()[-1]
    assert "pytest" in command
    assert command in (ROOT / "README.md").read_text()


def test_readme_shows_the_main_job():
    assert "python -m wr_jax.sweep configs/lift.yaml" in (ROOT / "README.md").read_text()


def test_every_relative_link_in_the_docs_resolves():
    """Figures and pages the README and docs/ link to exist (generated outputs under sweeps/
    aside)."""
    import re

    missing = []
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)#\s]+)\)", page.read_text()):
            if "://" in target or "sweeps/" in target:
                continue
            if not (page.parent / target).exists():
                missing.append(f"{page.relative_to(ROOT)} -> {target}")
    assert missing == []
