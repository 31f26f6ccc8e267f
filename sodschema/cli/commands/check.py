"""``sod check``: a whole mod checked against the game's textures, sprite tables and base files.

``sod check PATH... [--textures DIR]... [--sprites DIR]... [--base DIR]... [--json] [-q] [-v] [--strict]``

Every finding of ``sod validate`` for each file, then the checks of :mod:`sodschema.game.check`
(codes ``X7xx``): texture names against the ``.tga`` files of the texture folders, sprite and
emitter names against the sprite tables, lighting materials against the other files (those
of the check and of ``--base``, which are read for their lighting materials but get no
findings), duplicate hardpoint names. A check without ``--textures`` (``--sprites``) does not
check texture (sprite and emitter) names, and says so. Each of ``--textures``, ``--sprites`` and
``--base`` takes one folder and is given once per folder (``--textures mod --textures game``:
the first folder that has a name wins), so the PATHs may come before or after them. ``-v``
says on stderr which file each texture name was found as (the true-colour copy of the
game's ``RGB/`` folder is taken over an ``Index8/`` palette copy of the same name).

Printed like ``sod validate``: ``FILE: SEVERITY CODE PATH: message``, the sprite tables' own
findings first (their path is ``line N``), then each file in input order; ``--json`` prints one
document in ``validate --json``'s shape, a table's entry having ``"version": null``. A file that
cannot be read (one that does not parse, or of a version not supported) is reported on stderr
and fails the check, as in every command, and is listed in its place in the JSON document as
``{"file", "error"}``; a base file that cannot be read is reported and left out.

Exit status: 1 when any finding is an error (with ``--strict``, a warning too) or an input
cannot be read, 0 otherwise; 2 for a bad command line, or texture (sprite) folders that are
not there or hold no ``.tga`` (``.spr``) file at all.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..exits import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from ...game.check import FileFacts, check, file_facts, load_resources, table_findings
from ...codec import parse
from ._batch import Task, add_batch_arguments, run_batch
from ._findings import FindingsReport

HELP = "check SOD files against texture folders, sprite tables and each other (exit 1 on errors)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``PATH... [--textures DIR]... [--sprites DIR]... [--base DIR]... [--json] [-q] [-v] [--strict]``."""
    add_batch_arguments(parser)
    parser.add_argument("--textures", action="append", metavar="DIR",
                        help="a folder holding .tga textures; repeat it for several (the mod's, then the game's)")
    parser.add_argument("--sprites", action="append", metavar="DIR",
                        help="a folder holding .spr sprite tables (or a table, with what it includes); repeatable")
    parser.add_argument("--base", action="append", metavar="DIR", default=[],
                        help="the base game's SOD files (a folder or file; repeatable): their lighting materials "
                             "are compared, they get no findings")
    parser.add_argument("--json", action="store_true", help="print the findings as one JSON document")
    parser.add_argument("--strict", action="store_true", help="warnings count as errors for the exit status")
    parser.add_argument("-q", "--quiet", action="store_true", help="do not print info findings (still counted)")
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="say on stderr which .tga file each texture name was found as")


def check_facts(task: Task) -> FileFacts:
    """Parse one file and read what the checks need (validate's findings included)."""
    return file_facts(parse(task.path.read_bytes()))


def base_facts(task: Task) -> FileFacts:
    """Parse one base file and read its lighting materials only."""
    return file_facts(parse(task.path.read_bytes()), validated=False)


def run(args: argparse.Namespace) -> int:
    """Check every input, print the findings and a summary; the exit status."""
    err = sys.stderr
    try:
        resources = load_resources(args.textures, args.sprites)
    except OSError as exc:
        print(f"sod check: {exc}", file=err)
        return EXIT_USAGE
    for option, given, empty in (("--textures", args.textures, resources.textures is None or not resources.textures.files),
                                 ("--sprites", args.sprites, resources.sprites is None or not resources.sprites.tables)):
        if given is None:
            what = "texture names" if option == "--textures" else "sprite and emitter names"
            print(f"sod check: no {option}: {what} not checked", file=err)
        elif empty:
            kind = ".tga" if option == "--textures" else ".spr"
            print(f"sod check: {' '.join(f'{option} {folder}' for folder in given)}: no {kind} files there", file=err)
            return EXIT_USAGE

    facts: dict[Path, FileFacts] = {}
    order: list[Path | tuple[str, str]] = []  # each input in its place: a path, or (name, error)

    def report(task: Task, result: FileFacts) -> None:
        facts[task.path] = result
        order.append(task.path)

    def failed(name: str, message: str) -> None:
        order.append((name, message))

    status = run_batch("check", args, check_facts, report=report, failed=failed)
    if status == 2:
        return EXIT_USAGE
    base: dict[Path, FileFacts] = {}
    if args.base:
        checked = {path.resolve() for path in facts}
        base_args = argparse.Namespace(files=args.base, jobs=args.jobs, no_progress=args.no_progress)

        def keep(task: Task, result: FileFacts) -> None:
            if task.path.resolve() not in checked:
                base[task.path] = result

        run_batch("check --base", base_args, base_facts, report=keep)

    found = check(facts, resources, base)
    if args.verbose and resources.textures is not None:
        used: dict[str, str] = {}  # lower-cased name -> the name as first written
        for result in facts.values():
            for key, uses in result.textures.items():
                used.setdefault(key, uses[0][0])
        for key, name in used.items():
            if key in resources.textures.files:  # X701 speaks of the others
                print(f"sod check: {resources.textures.describe(name)}", file=err)
    findings = FindingsReport("check", as_json=args.json, strict=args.strict, quiet=args.quiet)
    for path, table in table_findings(resources).items():
        findings.add(str(path), None, table)
    for item in order:
        if isinstance(item, tuple):
            findings.add_failure(*item)
        else:
            findings.add(str(item), facts[item].version, found[item])
    bad_files = findings.finish()
    return EXIT_FAILED if status or bad_files else EXIT_OK
