"""Expanding command-line inputs (files, folders, globs) into SOD file paths."""

from __future__ import annotations

import glob
from pathlib import Path
from typing import Iterable

SOD_SUFFIXES = (".sod",)


def missing_reason(item: str, suffixes: tuple[str, ...] = SOD_SUFFIXES) -> str:
    """Why an input that :func:`expand_inputs` listed as matching nothing gave no file."""
    if Path(item).is_dir():
        kinds = "SOD" if suffixes == SOD_SUFFIXES else " or ".join(suffixes)
        return f"folder holds no {kinds} files"
    if any(c in item for c in "*?[") and not Path(item).exists():  # a glob (the characters glob reads)
        return "no file matches"
    return "no such file"


def expand_inputs(inputs: Iterable[str], suffixes: tuple[str, ...] = SOD_SUFFIXES) -> tuple[list[Path], list[str]]:
    """Files named, files with one of ``suffixes`` under folders named (recursively), and glob matches.

    Returns the paths in a stable order and the inputs that matched nothing.
    """
    paths: list[Path] = []
    missing: list[str] = []
    for item in inputs:
        path = Path(item)
        if path.is_dir():
            found = sorted(p for p in path.rglob("*") if p.is_file() and p.suffix.lower() in suffixes)
            paths.extend(found)
            if not found:
                missing.append(item)
        elif path.exists():
            paths.append(path)
        else:
            matches = sorted(Path(m) for m in glob.glob(item, recursive=True) if Path(m).is_file())
            paths.extend(matches)
            if not matches:
                missing.append(item)
    return paths, missing
