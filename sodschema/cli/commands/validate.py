"""``sod validate``: checks beyond the layout (hierarchy, indices, names, matrices), by code.

Each finding is printed as ``FILE: SEVERITY CODE PATH: message`` (codes: see
:mod:`sodschema.semantics.checks`). ``--json`` prints one JSON document instead: ``{"files": [{"file",
"version", "findings": [{"severity", "code", "message", "path"}]}], "counts": {...}}``; a
file that does not parse (or an input that matched nothing) is listed in its place as
``{"file", "error"}`` and reported on stderr, as by every command.

``--quiet`` leaves out info findings (they are still counted in the summary).

Exit status: 1 when any file has an error finding (with ``--strict``, a warning too) or fails to
parse, 0 otherwise; 2 for a bad command line.
"""

from __future__ import annotations

import argparse

from ..exits import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from ...codec import parse
from ...semantics.checks import Finding, validate
from ._batch import Task, add_batch_arguments, run_batch
from ._findings import FindingsReport

HELP = "check SOD files beyond the layout: hierarchy, indices, names, matrices (exit 1 on errors)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``FILE... [--json] [--strict]`` and the batch options."""
    add_batch_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print the findings as one JSON document")
    parser.add_argument("--strict", action="store_true", help="warnings count as errors for the exit status")
    parser.add_argument("-q", "--quiet", action="store_true", help="do not print info findings (still counted)")


def validate_file(task: Task) -> tuple[str, list[Finding]]:
    """Parse one file and validate it: its version and its findings."""
    sod = parse(task.path.read_bytes())
    return sod.version, validate(sod)


def run(args: argparse.Namespace) -> int:
    """Validate every input, print the findings and a summary; the exit status."""
    findings = FindingsReport("validate", as_json=args.json, strict=args.strict, quiet=args.quiet)

    def report(task: Task, result: tuple[str, list[Finding]]) -> None:
        findings.add(str(task.path), *result)

    status = run_batch("validate", args, validate_file, report=report, failed=findings.add_failure)
    bad_files = findings.finish()
    if status == 2:
        return EXIT_USAGE
    return EXIT_FAILED if status or bad_files else EXIT_OK
