"""Dotted keys of a Config: read one, override some, and apply a command line's --set and --sweep.

``get(cfg, "water.radius")`` reads a setting; ``with_overrides(cfg, {"water.radius": 0.02})``
is a validated copy; ``with_command_line`` / ``load_with`` apply ``--set KEY=VALUE`` and
``--sweep AXIS=V1,V2`` as every command does (values read as YAML; malformed: a ConfigError).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from wr_jax.config.schema import (
    Config,
    ConfigError,
    _format_error,
    from_dict,
    load,
    read_yaml,
    resolve_axis,
    shadowed,
    shipped,
)


def key_values(items: Sequence[str], flag: str) -> list[tuple[str, str]]:
    """Command-line ``KEY=VALUE`` items as (key, raw value) pairs; ConfigError naming ``flag`` if
    malformed."""
    out = []
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"{flag} {item!r}: expected KEY=VALUE")
        out.append((key.strip(), value))
    return out


def with_command_line(cfg: Config, sets: list[str], sweeps: Sequence[str] = ()) -> Config:
    """``cfg`` with --set overrides and --sweep / --set sweep.AXIS axes applied (each checked)."""
    axes = dict(cfg.sweep)
    swept = {resolve_axis(a): a for a in axes}
    overrides = {}
    for key, value in key_values(sets, "--set"):
        if key.startswith("sweep."):
            axes[key.removeprefix("sweep.")] = _cli_yaml(value, f"--set {key}")
            continue
        full = resolve_axis(key, where="--set ")
        if full in swept:
            raise ConfigError(
                f"--set {key}: the config sweeps it (sweep.{swept[full]}); replace the axis with "
                "--sweep "
                f"{swept[full]}={value} or --set sweep.{swept[full]}=[...], or drop it from the "
                "sweep"
            )
        overrides[key] = _cli_yaml(value, f"--set {key}")
    for key, value in key_values(sweeps, "--sweep"):
        full = resolve_axis(key, where="--sweep ")
        for old in [a for a in axes if resolve_axis(a) == full]:
            del axes[old]  # the same axis under another name (alias or dotted key) is replaced
        parsed = _cli_yaml(value, f"--sweep {key}")
        axes[key] = (
            parsed
            if isinstance(parsed, (list, dict))
            else [_cli_yaml(v, f"--sweep {key}") for v in value.split(",")]
        )
    cfg = with_overrides(cfg, overrides)
    return from_dict({**cfg.model_dump(mode="json"), "sweep": axes})


def _cli_yaml(text: str, where: str):
    """A command-line value read as YAML (``[7, 9]``, ``{start: 5, ...}``, ``0.05``); malformed: a
    ConfigError."""
    try:
        return read_yaml(text)
    except yaml.YAMLError as err:
        problem = getattr(err, "problem", None) or type(err).__name__
        raise ConfigError(
            f"{where}: {text!r} is not a valid YAML value ({problem}); e.g. a number, "
            "a list [7, 9] or a range '{start: 5, stop: 13, num: 9}'"
        ) from None


def set_values(items: list[str], flag: str = "--set") -> dict[str, Any]:
    """Command-line ``KEY=VALUE`` items as a mapping, each value read as YAML (``0.02``, ``[7, 9]``,
    ``null``)."""
    return {key: _cli_yaml(raw, f"{flag} {key}") for key, raw in key_values(items, flag)}


def load_with(path_or_name: str | Path, sets: list[str], sweeps: Sequence[str] = ()) -> Config:
    """A config file (or shipped name) with the command line's ``--set KEY=VALUE`` overrides and
    ``--sweep AXIS=V1,V2`` axes applied (``with_command_line``).  Where a local file takes the
    place of a shipped config of the same name, one line on stderr says which was used."""
    other = shadowed(path_or_name)
    if other is not None:
        print(
            f"wr_jax: using the local {str(shipped(path_or_name))!r}, not the shipped config "
            f"{other.name!r} (give its path to use that one: {other})",
            file=sys.stderr,
        )
    return with_command_line(load(path_or_name), sets, sweeps)


def get(cfg: Config, key: str) -> Any:
    """The value of a dotted key (``"robot.inertia.roll"``)."""
    node: Any = cfg
    for p in key.split("."):
        node = node[p] if isinstance(node, dict) else getattr(node, p)
    return node


def with_overrides(cfg: Config, overrides: dict[str, Any], keep_sweep: bool = True) -> Config:
    """A copy of ``cfg`` with dotted keys set and the whole config validated again.

    ``keep_sweep=False`` drops the ``sweep`` (the config of one point of a sweep).
    """
    if not overrides:
        return cfg if keep_sweep else cfg.model_copy(update={"sweep": {}})
    data = cfg.model_dump()
    for key, value in overrides.items():
        node = data
        *parents, leaf = resolve_axis(key, where="").split(".")
        for p in parents:
            node = node[p]
        node[leaf] = value
    if not keep_sweep:
        data["sweep"] = {}
    try:
        return Config.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format_error(err, data)) from None
