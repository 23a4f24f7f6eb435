"""Versions, devices, the compilation cache and the shipped configs: ``wr-jax info``."""

from __future__ import annotations

import argparse

HELP = "versions, devices, the compilation cache, the shipped configs"


def add_arguments(ap: argparse.ArgumentParser) -> None:
    pass


def run(args: argparse.Namespace) -> int:
    from importlib.metadata import version

    from wr_jax.cli import _version
    from wr_jax.config import SHIPPED
    from wr_jax.engine import compile_cache

    lines = [f"wr_jax {_version()}"]
    try:
        import jax
        import mujoco

        lines += [
            f"jax {jax.__version__}, mujoco {mujoco.__version__}, mujoco-mjx "
            f"{version('mujoco-mjx')}",
            f"devices: {', '.join(f'{d.platform}:{d.device_kind}' for d in jax.devices())}",
        ]
    except Exception as err:  # an install problem is exactly what info should show
        lines.append(f"jax/mujoco not importable: {err}")
    where = compile_cache.cache_dir()
    lines.append(f"compilation cache: {where if where else 'off'} ({compile_cache.ENV} to change)")
    if SHIPPED.is_dir():
        lines.append(
            f"shipped configs ({SHIPPED}; give the name, e.g. 'wr-jax sweep lift'): "
            + ", ".join(p.stem for p in sorted(SHIPPED.glob("*.yaml")))
        )
    print("\n".join(lines))
    return 0
