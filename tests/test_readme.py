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


def _common_tasks() -> list[list[str]]:
    """The commands of the README's "Common tasks" table, split as a shell would."""
    import re
    import shlex

    text = (ROOT / "README.md").read_text()
    table = text[text.index("## Common tasks") :].split("\n## ")[0]
    return [shlex.split(c) for c in re.findall(r"^\|[^|]+\| `([^`]+)` \|", table, re.M)]


def test_every_common_task_of_the_readme_runs(tmp_path, monkeypatch, capsys):
    """Sweeps run as --dry-run (config, --set and --sweep checked, the run planned); the other
    commands have their arguments parsed and their config and points read, as they would be."""
    from wr_jax import cli, config
    from wr_jax.engine import traces
    from wr_jax.output.film import CAMERA_NAMES

    monkeypatch.chdir(tmp_path)  # from any directory: the shipped configs by name
    tasks = _common_tasks()
    assert len(tasks) >= 14 and ["python", "-m", "wr_jax.sweep", "configs/lift.yaml"] in tasks
    for argv in tasks:
        name, args = (
            ("sweep", argv[3:])
            if argv[:3] == ["python", "-m", "wr_jax.sweep"]
            else (argv[1], argv[2:])
        )
        assert argv[0] in ("python", "wr-jax"), argv
        if name == "sweep":
            assert cli.main([*args, "--dry-run"], prog="wr_jax.sweep", command="sweep") == 0, argv
            continue
        parsed = cli._parser(cli._module(name), name).parse_args(args)
        if name == "render":
            cfg = config.load_with(parsed.config, getattr(parsed, "set", []))
            for group in parsed.at:
                traces.point_config(cfg, config.set_values(group, "--at"))
            assert set(parsed.camera.split(",")) <= set(CAMERA_NAMES), argv
        elif name == "fit":  # from any directory: the shipped config finds its data beside it
            from wr_jax.cli.fit import _data_path
            from wr_jax.studies import fit

            cfg = config.load_with(parsed.config, parsed.set)
            fit.check(cfg, fit.read_data(cfg, _data_path(parsed, cfg)))
        elif name == "info":
            assert cli.main(args, command="info") == 0
    capsys.readouterr()
