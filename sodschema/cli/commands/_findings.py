"""How ``sod validate`` and ``sod check`` print findings: lines or one JSON document, and a summary.

Text: one line per finding, ``FILE: SEVERITY CODE PATH: message`` (``--quiet`` leaves out info
findings, still counted). JSON (``--json``): ``{"files": [{"file", "version", "findings":
[{"severity", "code", "message", "path"}]}], "counts": {...}}``, an input that failed listed in
its place as ``{"file", "error"}``. The summary goes to stderr: the counts by severity and how
many files have a finding that fails the run (an error; with ``--strict`` a warning too).
"""

from __future__ import annotations

import json
import sys
from typing import Any

from ...semantics.checks import SEVERITIES, Finding
from ...base.words import count

__all__ = ["FindingsReport"]


class FindingsReport:
    """Collects the findings of a run, file by file in input order, and prints them."""

    def __init__(self, command: str, *, as_json: bool, strict: bool, quiet: bool) -> None:
        self.command, self.as_json, self.quiet = command, as_json, quiet
        self.failing = {"error", "warning"} if strict else {"error"}
        self.totals = {severity: 0 for severity in SEVERITIES}
        self.files: list[dict[str, Any]] = []
        self.bad_files = 0

    def add(self, name: str, version: str | None, findings: list[Finding]) -> None:
        """One file's findings: printed now as text, or kept for the JSON document."""
        for finding in findings:
            self.totals[finding.severity] += 1
        if any(f.severity in self.failing for f in findings):
            self.bad_files += 1
        if self.as_json:
            self.files.append({"file": name, "version": version, "findings": [f.to_dict() for f in findings]})
            return
        for f in findings:
            if not (self.quiet and f.severity == "info"):
                print(f"{name}: {f.severity} {f.code} {f.path or '(file)'}: {f.message}")

    def add_failure(self, name: str, message: str) -> None:
        """An input that failed (the batch runner has reported it on stderr)."""
        if self.as_json:
            self.files.append({"file": name, "error": message})

    def finish(self) -> int:
        """Print the JSON document (with ``--json``) and the summary; the number of files with
        a finding that fails the run."""
        if self.as_json:
            json.dump({"files": self.files, "counts": self.totals}, sys.stdout, indent=1)
            print()
        checked = sum("findings" in f for f in self.files) if self.as_json else None
        summary = ", ".join(f"{n} {severity}{'s' if n != 1 and severity != 'info' else ''}"
                            for severity, n in self.totals.items())
        print(f"sod {self.command}: {summary}" + (f" in {count(checked, 'file')}" if checked is not None else "")
              + (f"; {count(self.bad_files, 'file')} with {' or '.join(sorted(self.failing))}s"
                 if self.bad_files else ""), file=sys.stderr)
        return self.bad_files
