"""The import graph follows the data flow of docs/architecture.md: no cycle, no arrow back up."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "wr_jax"


def _order() -> list[str]:
    """Module names in the order docs/architecture.md lists them."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    tree = text.split("```")[1]
    out, sub = [], None
    for line in tree.splitlines():
        stripped = line.strip()
        if not stripped or stripped.startswith("wr_jax/"):
            continue
        indent = len(line) - len(line.lstrip())
        for m in re.finditer(r"\b([a-z_]+)(\.py|/)", stripped.split("  ")[0]):
            name = m.group(1)
            if m.group(2) == "/":
                sub = name
                out.append(name)
            elif indent > 2 and sub:
                out.append(f"{sub}.{name}")
            else:
                sub = None if indent <= 2 else sub
                out.append(name)
    return out


def _imports(path: Path) -> set[str]:
    """wr_jax modules imported by a source file (relative imports resolved)."""
    rel = path.relative_to(PKG).with_suffix("")
    package = list(rel.parts[:-1])
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package[: len(package) - (node.level - 1)]
            mod = base + (node.module.split(".") if node.module else [])
            if node.module is None or (PKG.joinpath(*mod).is_dir()):
                for alias in node.names:
                    if PKG.joinpath(*mod, alias.name + ".py").exists():
                        found.add(".".join([*mod, alias.name]))
                    elif mod:
                        found.add(".".join(mod))
            else:
                found.add(".".join(mod))
    return found


def test_every_module_is_listed_and_imports_only_those_above_it():
    order = _order()
    rank = {name: i for i, name in enumerate(order)}
    modules = {".".join(p.relative_to(PKG).with_suffix("").parts) for p in PKG.rglob("*.py")}
    modules = {m.removesuffix(".__init__") for m in modules if m != "__init__"}
    assert modules <= set(rank), f"not in docs/architecture.md: {sorted(modules - set(rank))}"
    for path in PKG.rglob("*.py"):
        name = ".".join(path.relative_to(PKG).with_suffix("").parts).removesuffix(".__init__")
        if name == "__init__":
            continue
        for dep in _imports(path):
            if dep == name or dep.startswith(name + "."):  # a package importing its own modules
                continue
            assert rank[dep] < rank[name], f"{name} imports {dep}, which stands below it in the data flow"
