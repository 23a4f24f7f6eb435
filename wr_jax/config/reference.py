"""The config reference, generated from the schema: ``python -m wr_jax reference [--check]``.

Writes ``docs/config.md`` (every key: type, default, allowed values, description) and
``docs/config.schema.json`` (JSON Schema, for editors' completion and checking of YAML
configs).  ``--check`` exits 1 when either file differs from what the schema gives
(``tests/config/test_reference.py`` runs it), so the reference cannot go stale.
"""

from __future__ import annotations

import json
import typing
from pathlib import Path

from pydantic import BaseModel

from wr_jax.config import AXIS_ALIASES, Config

ROOT = Path(__file__).resolve().parents[2]
MARKDOWN, SCHEMA = ROOT / "docs" / "config.md", ROOT / "docs" / "config.schema.json"


def _type(ann) -> str:
    origin = typing.get_origin(ann)
    if origin is typing.Literal:
        return "one of " + ", ".join(f"`{a}`" for a in typing.get_args(ann))
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        return " or ".join(_type(a) for a in typing.get_args(ann))
    if origin is not None:
        args = ", ".join(_type(a) for a in typing.get_args(ann))
        return f"{origin.__name__}[{args}]"
    return getattr(ann, "__name__", str(ann))


def _bounds(info) -> str:
    marks = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}
    out = []
    for m in info.metadata:
        for attr, sign in marks.items():
            v = getattr(m, attr, None)
            if v is not None:
                out.append(f"{sign} {v:g}" if isinstance(v, float) else f"{sign} {v}")
    return ", ".join(out)


def rows(model: type[BaseModel] = Config, prefix: str = "") -> list[tuple[str, str, str, str, str]]:
    """(key, type, default, allowed, description) of every setting, sections flattened."""
    out = []
    for name, info in model.model_fields.items():
        key = prefix + name
        ann = info.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            out += rows(ann, key + ".")
            continue
        default = info.get_default(call_default_factory=True)
        extra = info.json_schema_extra
        note = (
            " (not sweepable)"
            if isinstance(extra, dict) and extra.get("sweepable") is False
            else ""
        )
        out.append(
            (
                key,
                _type(ann),
                json.dumps(default, default=str),
                _bounds(info),
                ((info.description or "") + note).strip(),
            )
        )
    return out


def markdown() -> str:
    lines = [
        "# Config reference",
        "",
        "Generated from the schema by `python -m wr_jax reference` (do not edit: "
        "`tests/config/test_reference.py` fails when this page is stale). Units are SI unless the "
        "description says otherwise; every key can be set in YAML, by `--set KEY=VALUE`, and "
        "swept (`sweep: {KEY: [...]}`) unless marked not sweepable. "
        "[`config.schema.json`](config.schema.json) is the same schema for editors.",
        "",
        "Short axis names: " + ", ".join(f"`{a}` = `{k}`" for a, k in AXIS_ALIASES.items()) + ".",
        "",
        "| key | type | default | bounds | description |",
        "|---|---|---|---|---|",
    ]
    for key, typ, default, bounds, desc in rows():
        cells = [f"`{key}`", typ, f"`{default}`", bounds, desc]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines) + "\n"


def schema() -> str:
    return json.dumps(Config.model_json_schema(), indent=1) + "\n"


def stale() -> list[Path]:
    """The generated files (relative to the checkout) whose text is not what the schema gives."""
    return [
        p.relative_to(ROOT)
        for p, text in ((MARKDOWN, markdown()), (SCHEMA, schema()))
        if not p.exists() or p.read_text() != text
    ]


def write() -> list[Path]:
    """Write docs/config.md and docs/config.schema.json; the paths written (relative to the
    checkout)."""
    MARKDOWN.write_text(markdown())
    SCHEMA.write_text(schema())
    return [MARKDOWN.relative_to(ROOT), SCHEMA.relative_to(ROOT)]
