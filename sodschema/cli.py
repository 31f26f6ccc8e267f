"""The ``sod`` command line. Each subcommand lives in ``sodschema.commands.<name>``.

A command module provides ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int`` (the exit status). Only this layer prints.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from typing import Sequence

from . import __version__

COMMANDS: tuple[str, ...] = ("info", "explain", "doc", "dump", "build", "convert", "render", "validate", "check", "generate")
"""Subcommand modules, in the order ``sod --help`` lists them."""

EXIT_OK = 0
EXIT_FAILED = 1  # some input failed (parse error, validation error)
EXIT_USAGE = 2  # bad command line (argparse's own code)


def make_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The ``sod`` parser with every subcommand, or with only the subcommand ``only``: a run
    of one command imports that command's module alone, so start-up stays short."""
    parser = argparse.ArgumentParser(
        prog="sod",
        description="Inspect, check and convert Storm3D SOD models (Star Trek: Armada I and II).",
    )
    parser.add_argument("--version", action="version", version=f"sodschema {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS if only is None else (only,):
        module = importlib.import_module(f"sodschema.commands.{name}")
        command = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(command)
        command.set_defaults(run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    # numpy's OpenBLAS starts a thread per core at import, which a command's small matrices do
    # not use and which costs every start-up (bench/README.md); a value the user set is kept
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    argv = list(sys.argv[1:] if argv is None else argv)
    first = next((a for a in argv if not a.startswith("-")), None)
    args = make_parser(first if first in COMMANDS else None).parse_args(argv)
    try:
        return int(args.run(args))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `sod info x | head`
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
