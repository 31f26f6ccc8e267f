"""Where the outputs of a batch go (:mod:`sodschema.cli.commands._batch` plans them before it
runs any file): each input's output path, or why it is refused.

Outputs (commands that write files): with no ``-o`` each output goes beside its input, named
after it: the input's own name when the output has the input's suffix (compared without case:
``Ship.SOD`` converted stays ``Ship.SOD``), else its stem and the command's suffix (``ship.sod``
-> ``ship.json``). ``-o PATH`` is a folder when it is an existing folder or ends with a path
separator (``/``; ``\\`` too on Windows), and every output goes into it under the same name
(made safe with ``safe_name``, checked with ``path_inside``); otherwise ``-o`` names the one
output of a single input, and several inputs with such an ``-o`` are a usage error (exit 2), as is
``-o -`` (standard output; ``./-`` names a file ``-``) unless the command writes text or JSON
(``stdout=True``: ``sod dump``) and there is one input, and an ``-o``
file whose suffix names another format a ``sod`` command writes (``sod dump -o ship.sod``; see
:data:`sodschema.base.outputs.FILE_FORMATS`); a suffix of no such format is the user's to choose.
Unless ``--force``, an output is refused when it is one of the inputs or when a file of that
name exists (names compared without case, as Windows and macOS file systems compare them); with
``--force`` such a file is replaced under its own name (``ship.sod`` beside ``Ship.SOD`` writes
``Ship.SOD``, as on those systems, not a second file); two inputs that would write the same
output are refused even with ``--force`` (the second fails).

A plan that cannot work for any file (``-o FILE`` with several inputs, ``-o -`` for a binary
output) raises :class:`PlanError`; an output refused for one input is that input's ``OSError``
in the plan.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Collection

from ...base.outputs import FILE_FORMATS, OutputError, path_inside, refuse_overwriting_inputs
from ...base.words import count

__all__ = ["STDOUT", "PlanError", "output_is_folder", "plan_outputs"]

STDOUT = "-"
"""The ``-o`` value that names standard output."""


class PlanError(Exception):
    """An output plan that cannot work for any file (exit status 2)."""


def output_is_folder(output: str) -> bool:
    """``-o`` names a folder: an existing one, or a name ending with a path separator."""
    separators = tuple(sep for sep in ("/", os.sep, os.altsep) if sep)
    return Path(output).is_dir() or output.endswith(separators)


def _output_name(path: Path, suffix: str) -> str:
    """The input's own name when only the content changes, else its stem and ``suffix``."""
    return path.name if path.suffix.lower() == suffix.lower() else path.stem + suffix


class _Existing:
    """Whether a file of a name exists, the name compared without case (listings cached)."""

    def __init__(self) -> None:
        self.listings: dict[Path, dict[str, str]] = {}

    def __call__(self, target: Path) -> str | None:
        """The existing file's name, or ``None``."""
        if target.exists():
            return target.name
        folder = target.parent
        if folder not in self.listings:
            try:
                self.listings[folder] = {p.name.casefold(): p.name for p in folder.iterdir()}
            except OSError:
                self.listings[folder] = {}
        return self.listings[folder].get(target.name.casefold())


def plan_outputs(paths: list[Path], output: str | None, suffix: str | None, force: bool,
                 writes: Collection[str] = (), stdout: bool | str = False) -> list[Path | None | OSError]:
    """Each input's output path, or the error that refuses it."""
    if suffix is None:
        return [None] * len(paths)
    if output == STDOUT:  # the usual name of standard output
        if stdout is not True:
            kind = FILE_FORMATS.get(suffix.lower())
            why = stdout or f"this writes {kind or suffix} files ({suffix}), not text"
            raise PlanError(f"-o -: the output is a file, not standard output: {why}; name a file (./- for one "
                             "named -) or a folder")
        if len(paths) != 1:
            raise PlanError(f"-o -: standard output takes the output of one input, not of "
                             f"{count(len(paths), 'input')}; name a folder for several")
        return [Path(STDOUT)]
    to_folder = output is not None and output_is_folder(output)
    named = Path(output).suffix.lower() if output is not None and not to_folder else ""
    if named in FILE_FORMATS and named not in {suffix.lower(), *writes}:  # `sod dump -o ship.sod`
        kind = FILE_FORMATS.get(suffix.lower())
        raise PlanError(f"-o {output}: a {named} name says {FILE_FORMATS[named]}, but this writes "
                         f"{f'{kind} ({suffix})' if kind else f'{suffix} files'}; name it {suffix}")
    if output is not None and len(paths) > 1 and not to_folder:
        raise PlanError(f"-o {output}: {count(len(paths), 'input')} need a folder: an existing one, "
                         "or a name ending with /")
    if to_folder:
        assert output is not None
        Path(output).mkdir(parents=True, exist_ok=True)
    existing = _Existing()
    planned: list[Path | None | OSError] = []
    claimed: dict[str, Path] = {}
    for path in paths:
        try:
            if output is None:
                target = path.with_name(_output_name(path, suffix))
            elif to_folder:
                target = path_inside(output, _output_name(path, suffix))
            else:
                target = Path(output)
            refuse_overwriting_inputs(target, paths, force=force)
            key = str(target.resolve()).casefold()
            if key in claimed:
                raise OutputError(f"output {target} is already written for {claimed[key]}")
            if (found := existing(target)) is not None:
                if not force:
                    shown = target if found == target.name else f"{target} (as {found})"
                    raise OutputError(f"{shown} exists; refusing to replace it (use --force)")
                # the existing file is replaced under its own name, as Windows and macOS would:
                # writing `ship.sod` beside `Ship.SOD` on Linux would leave two files
                target = target.with_name(found)
            claimed[key] = path
            planned.append(target)
        except OSError as exc:
            planned.append(exc)
    return planned
