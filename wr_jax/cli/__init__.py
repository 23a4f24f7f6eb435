"""The command line: ``wr-jax COMMAND ...`` (also ``python -m wr_jax COMMAND ...``).

``COMMANDS`` is the one table of subcommands: each is a module of this package with
``add_arguments(parser)`` and ``run(args) -> int`` — the arguments, one call into the library,
the exit status.  Every error a user can cause ends here as one line, ``PROG: error: ...``, and
exit status 2: a ``ConfigError`` from a config file, ``--set``, ``--sweep`` or ``--at``
alike (their values are read by ``wr_jax.config``), or a ``CommandError`` of a command's own
arguments.  A Ctrl-C at any moment is one line and exit status 130 (``interrupt``).
"""

from __future__ import annotations

import argparse
import sys
from importlib import import_module

from wr_jax.cli import interrupt
from wr_jax.config import ConfigError

# name -> module of this package (each module's HELP is its line in ``wr-jax --help``)
COMMANDS = {
    "sweep": "sweep",
    "report": "report",
    "render": "render",
    "explore": "explore",
    "optimize": "optimize",
    "uncertainty": "uncertainty",
    "fit": "fit",
    "plot": "plot",
    "export": "export",
    "info": "info",
    "sensitivity": "sensitivity",
    "convergence": "convergence",
    "pitch-model": "pitch_model",
    "reference": "reference",
}


def study_arguments(ap: argparse.ArgumentParser, default: str, section: str) -> None:
    """CONFIG (default: the shipped ``default``), --out, --set and --quiet of a study command."""
    ap.add_argument(
        "config",
        nargs="?",
        default=default,
        help=f"a config with a section {section}: (default: the shipped {default}.yaml)",
    )
    ap.add_argument("--out", help=f"output folder (default: sweeps/<name>/{section})")
    ap.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a setting"
    )
    ap.add_argument("--quiet", action="store_true", help="no progress lines")


class CommandError(Exception):
    """Arguments a command cannot use (not a config's): one line and exit status 2."""


def main(argv: list[str] | None = None, prog: str = "wr-jax", command: str | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); ``command`` fixes the subcommand
    (``python -m wr_jax.sweep`` is ``main(argv, "wr_jax.sweep", "sweep")``)."""
    with interrupt.handled(prog):  # first: a Ctrl-C while JAX imports or XLA compiles is one line
        return _dispatch(sys.argv[1:] if argv is None else list(argv), prog, command)


def _module(name: str):
    return import_module(f"wr_jax.cli.{COMMANDS[name]}")


def _parser(module, prog: str, parent=None) -> argparse.ArgumentParser:
    kwargs = dict(description=module.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    if parent is None:
        ap = argparse.ArgumentParser(prog=prog, **kwargs)
    else:
        ap = parent.add_parser(prog, help=module.HELP, **kwargs)
    module.add_arguments(ap)
    ap.set_defaults(prog=ap.prog)  # the name a command's own messages start with
    return ap


def _dispatch(argv: list[str], prog: str, command: str | None) -> int:
    if command is None:
        ap = argparse.ArgumentParser(
            prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
        )
        ap.add_argument("--version", action="version", version=f"wr_jax {_version()}")
        sub = ap.add_subparsers(dest="command", metavar="COMMAND")
        # Only the command asked for is imported: its --help and errors do not wait for the others.
        wanted = [argv[0]] if argv and argv[0] in COMMANDS else list(COMMANDS)
        for name in wanted:
            _parser(_module(name), name, sub)
        args = ap.parse_args(argv)
        if args.command is None:
            ap.print_help()
            return 2
        command, where = args.command, f"{prog} {args.command}"
    else:
        args = _parser(_module(command), prog).parse_args(argv)
        where = prog
    try:
        return _module(command).run(args)
    except (ConfigError, CommandError) as err:
        print(f"{where}: error: {err}", file=sys.stderr)
        return 2


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("wr_jax")
    except PackageNotFoundError:
        return "unknown"
