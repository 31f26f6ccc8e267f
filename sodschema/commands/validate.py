"""``sod validate``: checks beyond the layout (hierarchy, indices, names, matrices), by code.

Each finding is printed as ``FILE: SEVERITY CODE PATH: message`` (codes: see
:mod:`sodschema.validate`). ``--json`` prints one JSON document instead: ``{"files": [{"file",
"version", "findings": [{"severity", "code", "message", "path"}]}], "counts": {...}}``; a
file that does not parse (or an input that matched nothing) is listed in its place as
``{"file", "error"}`` and reported on stderr, as by every command.

``--quiet`` leaves out info findings (they are still counted in the summary).

Exit status: 1 when any file has an error finding (with ``--strict``, a warning too) or fails to
parse, 0 otherwise; 2 for a bad command line.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ..codec import parse
from ..validate import SEVERITIES, Finding, validate
from ._batch import Task, add_batch_arguments, run_batch
from ._words import count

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
    failing = {"error", "warning"} if args.strict else {"error"}
    totals = {severity: 0 for severity in SEVERITIES}
    files: list[dict[str, Any]] = []
    bad_files = 0

    def report(task: Task, result: tuple[str, list[Finding]]) -> None:
        nonlocal bad_files
        version, findings = result
        for finding in findings:
            totals[finding.severity] += 1
        if any(f.severity in failing for f in findings):
            bad_files += 1
        if args.json:
            files.append({"file": str(task.path), "version": version,
                          "findings": [f.to_dict() for f in findings]})
            return
        for f in findings:
            if args.quiet and f.severity == "info":
                continue
            print(f"{task.path}: {f.severity} {f.code} {f.path or '(file)'}: {f.message}")

    def failed(name: str, message: str) -> None:
        if args.json:
            files.append({"file": name, "error": message})

    status = run_batch("validate", args, validate_file, report=report, failed=failed)
    if args.json:
        json.dump({"files": files, "counts": totals}, sys.stdout, indent=1)
        print()
    checked = sum("findings" in f for f in files) if args.json else None
    summary = ", ".join(f"{n} {severity}{'s' if n != 1 and severity != 'info' else ''}"
                        for severity, n in totals.items())
    print(f"sod validate: {summary}" + (f" in {count(checked, 'file')}" if checked is not None else "")
          + (f"; {count(bad_files, 'file')} with {' or '.join(sorted(failing))}s" if bad_files else ""),
          file=sys.stderr)
    if status == 2:
        return 2
    return 1 if status or bad_files else 0
