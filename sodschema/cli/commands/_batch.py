"""The batch runner every ``sod`` command uses: many files, all cores, one failure at a time.

A command hands it the inputs from its command line (files, folders, globs) and a per-file
function; the runner expands the inputs, plans where outputs go, runs the function on every
file (in a process pool when there are many), reports each failing file with its name and
goes on, and ends with a summary and the exit status.

API
---

``add_batch_arguments(parser, *, outputs=None, stdout=False)``
    Adds ``--jobs N`` and ``--no-progress``; with ``outputs=".json"`` (the suffix of the
    files the command writes) also ``-o/--output PATH`` and ``--force`` (``stdout``: its help
    says ``-o -`` is standard output).

``run_batch(command, args, work, *, options=None, suffix=None, report=None, failed=None, inputs=SOD_SUFFIXES, writes=(), stdout=False) -> int``
    ``command`` is the name used in messages (``"dump"``); ``args`` the parsed namespace (its
    ``files``, and the options ``add_batch_arguments`` added); ``work`` a *module-level*
    function (it is pickled to worker processes) called as ``work(task)`` with a
    :class:`Task`; it returns a picklable result or raises. ``report(task, result)`` runs in
    the main process, in input order, as each result arrives (it does the printing); the
    default prints a result that is a non-empty ``str``. Returns ``0`` when every file
    succeeded, ``1`` when any input failed or matched nothing, ``2`` for an output plan that
    cannot work (``-o FILE`` with several inputs). ``inputs`` are the suffixes of the files
    taken from folders (``(".json",)`` for ``sod build``); ``writes`` the other suffixes an
    ``-o`` file may have (``sod render``: every picture format). ``failed(name, message)`` hears
    of each input that failed. ``stdout``: ``True`` where the output is one file of text or
    JSON, which ``-o -`` sends to standard output (``write_output`` writes it there, and what
    ``report`` prints goes to stderr); else, a string, why ``-o -`` is refused (by default:
    the output is binary).

``write_output(task, data)``
    For ``work``: writes ``data`` to ``task.output`` atomically (the plan already refused
    outputs that are inputs unless ``--force``).

Failures: a ``SodError`` or ``OSError`` from ``work`` is that file's failure, printed as
``sod COMMAND: PATH: message``; any other exception is a bug, reported the same way as an
internal error (with its type) so that one bad file never stops a batch of thousands.

Outputs (commands that write files): planned before any file runs, beside each input or
under ``-o``, with what ``--force`` allows and what it refuses, as
:mod:`sodschema.cli.commands._output_plan` says.

Results: ``work`` may return :class:`WithWarnings` to add warnings about a file that succeeded;
they are printed on stderr as ``sod COMMAND: PATH: warning: ...`` and the result goes on to
``report``. ``failed(name, message)`` (optional) is told about every input that failed or
matched nothing, in order, so a command writing one JSON document can list them too.

Parallelism: ``--jobs N`` (default: all cores); the pool is used only when there are at
least ``PARALLEL_FROM`` files (or ``--jobs`` is given and above 1), since starting workers
costs more than parsing a few files. Progress: a one-line bar on stderr for batches of at
least ``PROGRESS_FROM`` files when stderr is a terminal, unless ``--no-progress``.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Collection, Iterator, TextIO

from ..exits import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from ...base.errors import SodError
from ...base.outputs import atomic_write
from ._inputs import SOD_SUFFIXES, expand_inputs, missing_reason
from ._output_plan import STDOUT, PlanError as _PlanError, output_is_folder, plan_outputs as _plan
from ...base.words import count

__all__ = ["Task", "WithWarnings", "add_batch_arguments", "run_batch", "run_listing", "write_output",
           "output_is_folder", "PARALLEL_FROM", "PROGRESS_FROM"]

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
    to_stdout: bool = False
    """The output goes to standard output (``-o -``; ``output`` is then ``-``), which
    :func:`write_output` writes to."""


@dataclass(frozen=True)
class WithWarnings:
    """A file's result with warnings about it (the file still succeeded)."""

    result: Any
    warnings: tuple[str, ...] = ()


def add_batch_arguments(parser: argparse.ArgumentParser, *, outputs: str | None = None, stdout: bool = False) -> None:
    """The options every batch command shares; ``outputs`` is the suffix of written files,
    ``stdout`` whether ``-o -`` may send one to standard output."""
    parser.add_argument("files", nargs="+", metavar="FILE", help="SOD files, folders (searched recursively) or globs")
    if outputs is not None:
        parser.add_argument(
            "-o", "--output", metavar="PATH",
            help="output file (one input), or a folder: an existing one or a name ending with /; "
                 + ("- for standard output (one input); " if stdout else "")
                 + f"default: beside each input, as NAME{outputs}",
        )
        parser.add_argument("--force", action="store_true",
                            help="allow an output to replace an existing file, an input too")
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
    """Write one task's output atomically, or to standard output for ``-o -`` (a plan of one
    input, run in this process); returns the number of bytes written."""
    if task.output is None:
        raise ValueError("this task has no planned output")
    if task.to_stdout:
        sys.stdout.flush()
        sys.stdout.buffer.write(data)
        sys.stdout.buffer.flush()
        return len(data)
    return atomic_write(task.output, data)


# --------------------------------------------------------------------------------------------
# running


def _call(work: Callable[[Task], Any], task: Task) -> tuple[bool, Any]:
    """Run one task; ``(True, result)`` or ``(False, message)``. Runs in a worker process."""
    try:
        return True, work(task)
    except (SodError, OSError) as exc:
        return False, str(exc)
    except Exception as exc:  # a bug, but one file must not stop a batch
        import traceback

        where = traceback.extract_tb(exc.__traceback__)[-1]
        return False, (f"internal error {type(exc).__name__}: {exc} "
                       f"({Path(where.filename).name}:{where.lineno}; please report it)")


def _named(name: str, message: str) -> str:
    return message if name in message else f"{name}: {message}"


def _results(work, tasks: list[Task], jobs: int) -> Iterator[tuple[bool, Any]]:
    if jobs <= 1 or len(tasks) <= 1:
        for task in tasks:
            yield _call(work, task)
        return
    from concurrent.futures import ProcessPoolExecutor  # not imported by a run of a few files (start-up)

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
    failed: Callable[[str, str], None] | None = None,
    inputs: tuple[str, ...] = SOD_SUFFIXES,
    writes: Collection[str] = (),
    stdout: bool | str = False,
) -> int:
    """Run ``work`` over every input of ``args.files``; see the module docstring."""
    err: TextIO = sys.stderr
    report = report or _print_result
    # each input in its place: a path to run, or an input that matched nothing
    slots: list[Path | str] = []
    for item in args.files:
        found, unmatched = expand_inputs([item], inputs)
        slots.extend(found or unmatched)
    paths = [slot for slot in slots if isinstance(slot, Path)]
    missing = [slot for slot in slots if isinstance(slot, str)]
    try:
        plan = _plan(paths, getattr(args, "output", None), suffix, getattr(args, "force", False), writes, stdout)
    except (_PlanError, OSError) as exc:
        print(f"sod {command}: {exc}", file=err)
        return EXIT_USAGE
    failures = 0

    def fail(name: str, message: str) -> None:
        nonlocal failures
        failures += 1
        print(f"sod {command}: {_named(name, message)}", file=err)
        if failed is not None:
            failed(name, message)

    to_stdout = getattr(args, "output", None) == STDOUT and suffix is not None
    planned = dict(zip(map(id, paths), plan))
    tasks: list[Task] = []
    refused: dict[int, str] = {}  # slot index -> why (matched nothing, or its output is refused)
    for n, slot in enumerate(slots):
        if isinstance(slot, str):
            refused[n] = missing_reason(slot, inputs)
        elif isinstance(target := planned[id(slot)], OSError):
            refused[n] = str(target)
        else:
            tasks.append(Task(slot, target, options, to_stdout=to_stdout))

    jobs_given = getattr(args, "jobs", None)
    jobs = jobs_given or _cores()
    if jobs_given is None and len(tasks) < PARALLEL_FROM:
        jobs = 1
    jobs = min(jobs, max(1, len(tasks)))
    show = (not getattr(args, "no_progress", False) and len(tasks) >= PROGRESS_FROM
            and getattr(err, "isatty", lambda: False)())
    progress = _Progress(err, len(tasks), bool(show))
    # results first: the generator is then run to its end below, so the pool is shut down in
    # the normal way, not as an abandoned generator (which cancels and can fail at exit)
    results = zip(_results(work, tasks, jobs), tasks)
    done = 0
    for n, slot in enumerate(slots):
        if n in refused:
            progress.clear()
            fail(str(slot), refused[n])
            continue
        (ok, value), task = next(results)
        done += 1
        progress.clear()
        if ok:
            if isinstance(value, WithWarnings):
                sys.stdout.flush()
                for warning in value.warnings:
                    print(f"sod {command}: {task.path}: warning: {warning}", file=err)
                value = value.result
            if task.to_stdout:  # standard output holds the file: what the command says goes to stderr
                with contextlib.redirect_stdout(err):
                    report(task, value)
            else:
                report(task, value)
        else:
            sys.stdout.flush()
            fail(str(task.path), value)
        sys.stdout.flush()
        progress.update(done, task.path.name)
    next(results, None)  # every task had its result: let the pool close
    progress.clear()
    total = len(paths) + len(missing)
    if total > 1 or failures:
        print(f"sod {command}: {count(total, 'input')}, {total - failures} ok, {failures} failed", file=err)
    return EXIT_FAILED if failures else EXIT_OK


def run_listing(command: str, args: argparse.Namespace, work: Callable[[Task], Any], key: str, **batch: Any) -> int:
    """:func:`run_batch` for a command that describes its inputs: ``work`` gives an input's lines,
    printed with a blank line between inputs; with ``--json`` it gives the input's JSON, and the
    command prints one document ``{key: [...]}`` after, a failed input in it as ``{"file", "error"}``."""
    listed: list[Any] = []

    def report(task: Task, result: Any) -> None:
        if args.json:
            listed.append(result)
            return
        if listed:
            print()
        listed.append(task.path)
        print("\n".join(result))

    def failed(name: str, message: str) -> None:
        if args.json:
            listed.append({"file": name, "error": message})

    status = run_batch(command, args, work, options=bool(args.json), report=report, failed=failed, **batch)
    if args.json:
        import json

        json.dump({key: listed}, sys.stdout, indent=1)
        print()
    return status
