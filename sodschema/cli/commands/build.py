"""``sod build``: JSON forms (as ``sod dump`` writes them) back to SOD files."""

from __future__ import annotations

import argparse

from ...codec import build
from ...derived.jsonform import loads
from ...format.meshtables import derive_tables
from ...semantics.checks import validate
from ._batch import Task, WithWarnings, add_batch_arguments, run_batch, write_output
from ...base.words import count

HELP = ("write SOD files from their JSON form (bad JSON is reported with its JSON path; "
        "what sod validate calls an error is a warning)")

SUFFIX = ".sod"
INPUTS = (".json",)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``IN.json... [-o PATH] [--force] [--derive-tables]`` and the batch options."""
    add_batch_arguments(parser, outputs=SUFFIX)
    parser.add_argument(
        "--derive-tables", action="store_true",
        help="1.2 files: write the texture table and the lighting materials the meshes imply "
             "(post-order), keeping what the meshes cannot say; without it they are written as "
             "the JSON holds them, and where they do not follow the meshes that is a warning")
    for action in parser._actions:  # the inputs are JSON files, not SOD files
        if action.dest == "files":
            action.metavar = "IN.json"
            action.help = "JSON files, folders (searched recursively for .json) or globs"


def build_file(task: Task) -> WithWarnings:
    """Read one JSON form, build it and write the SOD file; the line to print, and the
    errors :func:`~sodschema.semantics.checks.validate` finds as warnings (the file is written as asked)."""
    sod = loads(task.path.read_bytes())  # a SodError names the JSON path
    mended = derive_tables(sod) if task.options else []
    written = write_output(task, build(sod))
    findings = validate(sod)
    errors = [f"{f.code} {f.path or '(file)'}: {f.message}" for f in findings if f.severity == "error"]
    tables = [f"{f.code} {f.path}: {f.message} (--derive-tables writes what the meshes imply)"
              for f in findings if f.code in TABLE_CODES]
    line = f"{task.path} -> {task.output} ({count(written, 'byte')})"
    if mended:
        line += f", tables derived from the meshes ({count(len(mended), 'entry', 'entries')} mended)"
    return WithWarnings(line, tuple(errors + tables))


TABLE_CODES = ("M208", "L303")
"""validate's codes of tables that do not follow the meshes."""


def run(args: argparse.Namespace) -> int:
    """Build every input; exit status 1 when any failed."""
    return run_batch("build", args, build_file, options=args.derive_tables, suffix=SUFFIX, inputs=INPUTS)
