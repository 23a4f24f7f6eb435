"""The import graph follows the layers of docs/architecture.md: no cycle, no arrow back up.

The tree in docs/architecture.md lists the layers (packages) in the order the data flows: a module
imports only from layers listed before its own and, inside its package, from modules listed
before it.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "wr_jax"


def _order() -> list[str]:
    """Package and module names (``physics``, ``physics.water``) in the order docs/architecture.md
    lists them."""
    tree = (ROOT / "docs" / "architecture.md").read_text().split("```")[1]
    out, package = [], None
    for line in tree.splitlines():
        entry = line.strip().split("  ")[0]
        indent = len(line) - len(line.lstrip())
        if not entry or entry.startswith("wr_jax/") or indent < 2:
            continue
        for m in re.finditer(r"\b([a-z_]+)(\.py|/)", entry):
            name = m.group(1)
            if indent == 2:
                package = name if m.group(2) == "/" else None
                out.append(name)
            elif package:
                out.append(f"{package}.{name}")
    return out


def _name(path: Path) -> str:
    return ".".join(path.relative_to(PKG).with_suffix("").parts).removesuffix(".__init__")


MODULES = {_name(p): p for p in PKG.rglob("*.py") if _name(p) != "__init__"}


def _imports(path: Path) -> set[str]:
    """The wr_jax modules a source file imports (every import is absolute:
    ``from wr_jax.x import y``)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            raise AssertionError(
                f"{_name(path)}: relative import (the layers are read from absolute ones)"
            )
        names = []
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "wr_jax":
            base = node.module.removeprefix("wr_jax").lstrip(".")
            names = [f"{base}.{a.name}".lstrip(".") for a in node.names]
            names = [n if n in MODULES else base for n in names]
        elif isinstance(node, ast.Import):
            names = [
                a.name.removeprefix("wr_jax.") for a in node.names if a.name.startswith("wr_jax.")
            ]
        found |= {n for n in names if n}
    return found


def _layer(name: str) -> str:
    return name.split(".")[0]


def test_every_module_is_listed_and_imports_only_what_stands_above_it():
    order = _order()
    rank = {name: i for i, name in enumerate(order)}
    assert set(MODULES) <= set(rank), (
        f"not in docs/architecture.md: {sorted(set(MODULES) - set(rank))}"
    )
    assert not set(rank) - set(MODULES), f"listed but absent: {sorted(set(rank) - set(MODULES))}"
    for name, path in MODULES.items():
        for dep in _imports(path):
            if dep == name or dep.startswith(name + "."):  # a package importing its own modules
                continue
            if _layer(dep) != _layer(name):
                assert rank[_layer(dep)] < rank[_layer(name)], (
                    f"{name} imports {dep}, a layer listed after its own"
                )
            elif dep in rank and name in rank and dep != _layer(name):
                assert rank[dep] < rank[name], (
                    f"{name} imports {dep}, listed after it in its package"
                )


def test_the_layers_are_the_packages():
    # Below wr_jax/ there are packages only (and the two entry points of ``python -m``).
    flat = sorted(p.name for p in PKG.glob("*.py"))
    assert flat == ["__init__.py", "__main__.py", "sweep.py"], flat


def test_the_tests_mirror_the_layers():
    # tests/<layer>/ holds the tests of wr_jax/<layer>/; the repository-wide checks stay at the top.
    layers = {p.name for p in PKG.iterdir() if (p / "__init__.py").exists()}
    folders = {p.name for p in (ROOT / "tests").iterdir() if p.is_dir() and p.name != "__pycache__"}
    assert folders - {"fixtures"} <= layers, sorted(folders - {"fixtures"} - layers)


def test_no_library_module_parses_arguments():
    # The command line is wr_jax/cli alone: no other module builds a parser or has a main().
    for name, path in MODULES.items():
        if _layer(name) in ("cli", "sweep", "__main__"):
            continue
        text = path.read_text()
        assert "argparse" not in text and "def main(" not in text, name
