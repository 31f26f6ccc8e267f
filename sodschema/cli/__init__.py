"""The ``sod`` command line. Each subcommand lives in ``sodschema.cli.commands.<name>``.

A command module provides ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int`` (the exit status). Only this layer prints.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import os
import sys
from typing import NoReturn, Sequence

from .. import __version__
from .exits import EXIT_INTERRUPTED, EXIT_OK

COMMANDS: tuple[str, ...] = ("info", "explain", "doc", "dump", "build", "convert", "render", "validate", "check", "generate",
                             "zfs", "blender", "ready")
"""Subcommand modules, in the order ``sod --help`` lists them."""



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
        module = importlib.import_module(f"sodschema.cli.commands.{name}")
        command = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(command)
        command.set_defaults(run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``sod`` command line ``argv`` (default: ``sys.argv[1:]``) and return its exit
    status. For programs that call it in their own process; the ``sod`` program is :func:`run`."""
    return _execute(_prepare(argv))


def run() -> NoReturn:
    """The ``sod`` program (its console script, and ``python -m sodschema``): :func:`main` in a
    process of its own, which ends when the command does.

    Setting up a command (numpy, construct, the schema, the command's module) makes some tens of
    thousands of objects that all live until the process ends. The garbage collector is paused
    while they are made and then told to leave them out of every later collection
    (:func:`gc.freeze`), so a short command does not spend its time scanning them again and again
    (about 20 to 40 ms a command, bench/README.md). The price is the set-up's own cyclic garbage,
    frozen with the rest and never freed (about 0.25 MB, where a collection to free it would cost
    15 to 20 ms). The command itself runs with the collector on, as ever. :func:`main` leaves the
    collector alone: freezing a caller's objects would keep them from ever being collected."""
    gc.disable()
    try:
        args = _prepare(None)
    finally:
        gc.freeze()
        gc.enable()
    sys.exit(_execute(args))


def _prepare(argv: Sequence[str] | None) -> argparse.Namespace:
    """The parsed command line, with the command's module imported (argparse exits on a usage error)."""
    # numpy's OpenBLAS starts a thread per core at import, which a command's small matrices do
    # not use and which costs every start-up (bench/README.md); a value the user set is kept
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    argv = list(sys.argv[1:] if argv is None else argv)
    first = next((a for a in argv if not a.startswith("-")), None)
    parser = make_parser(first if first in COMMANDS else None)
    args, extras = parser.parse_known_args(argv)
    return _after_double_dash(parser, args, extras)


_FILE_LISTS = ("files", "inputs")
"""The names commands give their many positional files (``sod zfs pack`` takes ``inputs``)."""


def _after_double_dash(parser: argparse.ArgumentParser, args: argparse.Namespace,
                       extras: list[str]) -> argparse.Namespace:
    """``--`` ends the options wherever it stands: what follows it is files, also after the
    files before it (``sod check A.sod --json -- -B.sod``), and a trailing one ends nothing
    (``sod check A.sod --``), where argparse calls what it left over unrecognized."""
    if "--" in extras:
        at = extras.index("--")
        extras, files = extras[:at], extras[at + 1:]
        positional = next((value for name in _FILE_LISTS if isinstance(value := getattr(args, name, None), list)), None)
        if files and positional is not None:
            positional.extend(files)
        else:
            extras += files
    if extras:
        parser.error(f"unrecognized arguments: {' '.join(extras)}")
    return args


def _execute(args: argparse.Namespace) -> int:
    try:
        return int(args.run(args))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # `sod info x | head`
        return EXIT_OK


if __name__ == "__main__":
    run()
