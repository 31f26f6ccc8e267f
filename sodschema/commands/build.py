"""``sod build``: JSON forms (as ``sod dump`` writes them) back to SOD files."""

from __future__ import annotations

import argparse

from ..codec import build
from ..jsonform import loads
from ..validate import validate
from ._batch import Task, WithWarnings, add_batch_arguments, run_batch, write_output
from ..words import count

HELP = ("write SOD files from their JSON form (bad JSON is reported with its JSON path; "
        "what sod validate calls an error is a warning)")

SUFFIX = ".sod"
INPUTS = (".json",)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``IN.json... [-o PATH] [--force]`` and the batch options."""
    add_batch_arguments(parser, outputs=SUFFIX)
    for action in parser._actions:  # the inputs are JSON files, not SOD files
        if action.dest == "files":
            action.metavar = "IN.json"
            action.help = "JSON files, folders (searched recursively for .json) or globs"


def build_file(task: Task) -> WithWarnings:
    """Read one JSON form, build it and write the SOD file; the line to print, and the
    errors :func:`~sodschema.validate.validate` finds as warnings (the file is written as asked)."""
    sod = loads(task.path.read_bytes())  # a SodError names the JSON path
    written = write_output(task, build(sod))
    errors = [f"{f.code} {f.path or '(file)'}: {f.message}" for f in validate(sod) if f.severity == "error"]
    return WithWarnings(f"{task.path} -> {task.output} ({count(written, 'byte')})", tuple(errors))


def run(args: argparse.Namespace) -> int:
    """Build every input; exit status 1 when any failed."""
    return run_batch("build", args, build_file, suffix=SUFFIX, inputs=INPUTS)
