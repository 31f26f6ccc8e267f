"""``sod dump``: SOD files to their JSON form (lossless; ``sod build`` turns it back).

``-o -`` writes the JSON of one input to standard output (the same bytes as the file), and
the line saying so to stderr."""

from __future__ import annotations

import argparse

from ...codec import parse
from ...derived.jsonform import dumps
from ._batch import Task, add_batch_arguments, run_batch, write_output
from ...base.words import count

HELP = "write SOD files as JSON (every byte kept: sod build gives the same file back)"

SUFFIX = ".json"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``FILE... [-o PATH] [--force]`` and the batch options."""
    add_batch_arguments(parser, outputs=SUFFIX, stdout=True)


def dump_file(task: Task) -> str:
    """Parse one SOD file and write its JSON form to the task's output; the line to print."""
    sod = parse(task.path.read_bytes())  # a SodError is this file's failure; the runner names the file
    written = write_output(task, dumps(sod).encode("utf-8"))
    return f"{task.path} -> {task.output} ({count(written, 'byte')})"


def run(args: argparse.Namespace) -> int:
    """Dump every input; exit status 1 when any failed."""
    return run_batch("dump", args, dump_file, suffix=SUFFIX, stdout=True)
