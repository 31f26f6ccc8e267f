"""The batch runner every ``sod`` command uses: many files, all cores, one failure at a time.

A command hands it the inputs from its command line (files, folders, globs) and a per-file
function; the runner expands the inputs, plans where outputs go, runs the function on every
file (in a process pool when there are many), reports each failing file with its name and
goes on, and ends with a summary and the exit status.

API
---

``add_batch_arguments(parser, *, outputs=None)``
    Adds ``--jobs N`` and ``--no-progress``; with ``outputs=".json"`` (the suffix of the
    files the command writes) also ``-o/--output PATH`` and ``--force``.

``run_batch(command, args, work, *, options=None, suffix=None, report=None, inputs=SOD_SUFFIXES) -> int``
    ``command`` is the name used in messages (``"dump"``); ``args`` the parsed namespace (its
    ``files``, and the options ``add_batch_arguments`` added); ``work`` a *module-level*
    function (it is pickled to worker processes) called as ``work(task)`` with a
    :class:`Task`; it returns a picklable result or raises. ``report(task, result)`` runs in
    the main process, in input order, as each result arrives (it does the printing); the
    default prints a result that is a non-empty ``str``. Returns ``0`` when every file
    succeeded, ``1`` when any input failed or matched nothing, ``2`` for an output plan that
    cannot work (``-o FILE`` with several inputs). ``inputs`` are the suffixes of the files
    taken from folders (``(".json",)`` for ``sod build``).

``write_output(task, data)``
    For ``work``: writes ``data`` to ``task.output`` atomically (the plan already refused
    outputs that are inputs unless ``--force``).

Failures: a ``SodError`` or ``OSError`` from ``work`` is that file's failure, printed as
``sod COMMAND: PATH: message``; any other exception is a bug, reported the same way as an
internal error (with its type) so that one bad file never stops a batch of thousands.

Outputs (commands that write files): with no ``-o`` each output goes beside its input with
the command's suffix (``ship.sod`` -> ``ship.json``); ``-o PATH`` with one input that is not
an existing folder names that output; ``-o DIR`` (an existing folder, or any ``-o`` with
several inputs) puts every output in ``DIR`` under ``safe_name(stem + suffix)``, checked with
``path_inside``. An output that is one of the inputs is refused unless ``--force``; two
inputs that would write the same output are refused (the second fails).

Parallelism: ``--jobs N`` (default: all cores); the pool is used only when there are at
least ``PARALLEL_FROM`` files (or ``--jobs`` is given and above 1), since starting workers
costs more than parsing a few files. Progress: a one-line bar on stderr for batches of at
least ``PROGRESS_FROM`` files when stderr is a terminal, unless ``--no-progress``.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, TextIO

from ..errors import SodError
from ..outputs import atomic_write, path_inside, refuse_overwriting_inputs
from ._files import SOD_SUFFIXES, expand_inputs

__all__ = ["Task", "add_batch_arguments", "run_batch", "write_output", "PARALLEL_FROM", "PROGRESS_FROM"]

PARALLEL_FROM = 16
"""Fewest files for which the process pool is used when ``--jobs`` is not given."""
PROGRESS_FROM = 8
"""Fewest files for which a progress bar is shown (on a terminal)."""


@dataclass(frozen=True)
class Task:
    """One file of a batch, as the per-file function receives it."""

    path: Path
    """The input file."""
    output: Path | None
    """Where this file's output goes (planned and checked), or ``None`` for commands without."""
    options: Any = None
    """The command's own options (picklable), the same for every file."""


def add_batch_arguments(parser: argparse.ArgumentParser, *, outputs: str | None = None) -> None:
    """The options every batch command shares; ``outputs`` is the suffix of written files."""
    parser.add_argument("files", nargs="+", metavar="FILE", help="SOD files, folders (searched recursively) or globs")
    if outputs is not None:
        parser.add_argument(
            "-o", "--output", metavar="PATH",
            help=f"output file (one input) or folder; default: beside each input, as NAME{outputs}",
        )
        parser.add_argument("--force", action="store_true", help="allow an output to replace an input file")
    parser.add_argument("-j", "--jobs", type=_positive, metavar="N", help="worker processes (default: all cores)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError("must be at least 1")
    return value


def write_output(task: Task, data: bytes) -> int:
    """Write one task's output atomically; returns the number of bytes written."""
    if task.output is None:
        raise ValueError("this task has no planned output")
    return atomic_write(task.output, data)


# --------------------------------------------------------------------------------------------
# planning outputs


class _PlanError(Exception):
    """An output plan that cannot work for any file (exit status 2)."""


def _plan(paths: list[Path], output: str | None, suffix: str | None, force: bool) -> list[Path | None | OSError]:
    """Each input's output path, or the error that refuses it."""
    if suffix is None:
        return [None] * len(paths)
    if output is not None and len(paths) > 1 and Path(output).exists() and not Path(output).is_dir():
        raise _PlanError(f"-o {output}: with several inputs -o must be a folder")
    to_folder = output is not None and (len(paths) > 1 or Path(output).is_dir() or output.endswith(("/", os.sep)))
    if to_folder:
        assert output is not None  # to_folder says so
        Path(output).mkdir(parents=True, exist_ok=True)
    planned: list[Path | None | OSError] = []
    claimed: dict[Path, Path] = {}
    for path in paths:
        try:
            if output is None:
                target = path.with_name(path.stem + suffix)
            elif to_folder:
                target = path_inside(output, path.stem + suffix)
            else:
                target = Path(output)
            refuse_overwriting_inputs(target, paths, force=force)
            key = target.resolve()
            if key in claimed:
                raise OSError(f"output {target} is already written for {claimed[key]}")
            claimed[key] = path
            planned.append(target)
        except OSError as exc:
            planned.append(exc)
    return planned


# --------------------------------------------------------------------------------------------
# running


def _call(work: Callable[[Task], Any], task: Task) -> tuple[bool, Any]:
    """Run one task; ``(True, result)`` or ``(False, message)``. Runs in a worker process."""
    try:
        return True, work(task)
    except (SodError, OSError) as exc:
        message = str(exc)
        name = str(task.path)
        return False, message if name in message else f"{name}: {message}"
    except Exception as exc:  # a bug, but one file must not stop a batch
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return False, (f"{task.path}: internal error {type(exc).__name__}: {exc} "
                       f"({Path(where.filename).name}:{where.lineno}; please report it)")


def _results(work, tasks: list[Task], jobs: int) -> Iterator[tuple[bool, Any]]:
    if jobs <= 1 or len(tasks) <= 1:
        for task in tasks:
            yield _call(work, task)
        return
    chunk = max(1, min(8, len(tasks) // (jobs * 4)))
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        try:
            yield from pool.map(_call, [work] * len(tasks), tasks, chunksize=chunk)
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


class _Progress:
    """``[#####.....] 45/207 name`` redrawn in place on a terminal; silent otherwise."""

    def __init__(self, stream: TextIO, total: int, enabled: bool) -> None:
        self.stream, self.total, self.enabled, self.shown = stream, total, enabled, False

    def update(self, done: int, name: str) -> None:
        if not self.enabled:
            return
        width = 30
        filled = width * done // self.total
        line = f"[{'#' * filled}{'.' * (width - filled)}] {done}/{self.total} {name}"
        self.stream.write("\r\x1b[K" + line[:100])
        self.stream.flush()
        self.shown = True

    def clear(self) -> None:
        if self.shown:
            self.stream.write("\r\x1b[K")
            self.stream.flush()
            self.shown = False


def _print_result(task: Task, result: Any) -> None:
    if isinstance(result, str) and result:
        print(result)


def run_batch(
    command: str,
    args: argparse.Namespace,
    work: Callable[[Task], Any],
    *,
    options: Any = None,
    suffix: str | None = None,
    report: Callable[[Task, Any], None] | None = None,
    inputs: tuple[str, ...] = SOD_SUFFIXES,
) -> int:
    """Run ``work`` over every input of ``args.files``; see the module docstring."""
    err: TextIO = sys.stderr
    report = report or _print_result
    paths, missing = expand_inputs(args.files, inputs)
    for item in missing:
        print(f"sod {command}: {item}: no such file", file=err)
    try:
        plan = _plan(paths, getattr(args, "output", None), suffix, getattr(args, "force", False))
    except (_PlanError, OSError) as exc:
        print(f"sod {command}: {exc}", file=err)
        return 2
    failures = len(missing)
    tasks: list[Task] = []
    for path, target in zip(paths, plan):
        if isinstance(target, OSError):
            print(f"sod {command}: {path}: {target}", file=err)
            failures += 1
        else:
            tasks.append(Task(path, target, options))

    jobs_given = getattr(args, "jobs", None)
    jobs = jobs_given or _cores()
    if jobs_given is None and len(tasks) < PARALLEL_FROM:
        jobs = 1
    jobs = min(jobs, max(1, len(tasks)))
    show = (not getattr(args, "no_progress", False) and len(tasks) >= PROGRESS_FROM
            and getattr(err, "isatty", lambda: False)())
    progress = _Progress(err, len(tasks), bool(show))
    for done, (task, (ok, value)) in enumerate(zip(tasks, _results(work, tasks, jobs)), 1):
        progress.clear()
        if ok:
            report(task, value)
        else:
            failures += 1
            print(f"sod {command}: {value}", file=err)
        sys.stdout.flush()
        progress.update(done, task.path.name)
    progress.clear()
    total = len(paths) + len(missing)
    if total > 1 or failures:
        print(f"sod {command}: {total} input(s), {total - failures} ok, {failures} failed", file=err)
    return 1 if failures else 0
