"""The config reference: docs/config.md and docs/config.schema.json from the schema.

    wr-jax reference [--check]

It writes both in a checkout; ``--check`` writes nothing and exits 1 if they are stale."""

from __future__ import annotations

import argparse
import sys

HELP = (
    "regenerate docs/config.md and docs/config.schema.json from the schema (--check: only compare)"
)


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument(
        "--check", action="store_true", help="exit 1 if the files are stale; write nothing"
    )


def run(args: argparse.Namespace) -> int:
    from wr_jax.config import reference

    stale = reference.stale()
    if args.check:
        for p in stale:
            print(f"{p} is stale: run wr-jax reference", file=sys.stderr)
        return 1 if stale else 0
    print("wrote " + ", ".join(map(str, reference.write())))
    return 0
