"""``sod explain``: an annotated hex view of a SOD file, field by field, from the schema; a
``.zfs`` archive (told by its magic) through the archive schema the same way."""

from __future__ import annotations

import argparse
import enum
import sys
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from ..exits import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from ...base.errors import SodError
from ...derived.hexview import Explanation, explain
from ...format.archive import ARCHIVE
from ...game import zfsarchives
from ._inputs import SOD_SUFFIXES, expand_inputs, missing_reason
from ...base.words import count

HELP = "show a SOD file (or a .zfs archive) field by field: offset, raw bytes, field path and decoded value"

SUFFIXES = (*SOD_SUFFIXES, zfsarchives.SUFFIX)
"""The files taken from folders: SOD files and archives."""

BYTES_PER_LINE = 16
MAX_LINES_PER_FIELD = 8  # a longer field shows its first bytes and how many more there are
VALUE_WIDTH = 64
PATH_WIDTH = 56  # the path column grows to the longest shown path, up to this



def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE",
                        help="SOD files or .zfs archives, folders (searched recursively) or globs")
    start = parser.add_mutually_exclusive_group()
    start.add_argument("--offset", type=_offset, metavar="N",
                       help="start at the field holding byte N (decimal, or hex as 0x...)")
    start.add_argument("--path", metavar="PATH",
                       help="start at the first field at or inside PATH, e.g. nodes[3].mesh")
    parser.add_argument("--limit", type=_count, metavar="N", help="show at most N fields")


def _offset(text: str) -> int:
    try:
        value = int(text, 16) if text.lower().startswith("0x") else int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a byte offset: {text!r} (use 123 or 0x7b)") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"a byte offset is not negative: {text!r}")
    return value


def _count(text: str) -> int:
    try:
        value = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"a limit is not negative: {text!r}")
    return value


def run(args: argparse.Namespace) -> int:
    """Explain every input in turn (a blank line between files); the worst exit status."""
    paths, missing = expand_inputs(args.files, SUFFIXES)
    status = EXIT_OK
    for item in missing:
        print(f"sod explain: {item}: {missing_reason(item, SUFFIXES)}", file=sys.stderr)
        status = EXIT_FAILED
    for n, path in enumerate(paths):
        if n:
            print()
        status = max(status, _explain_file(path, args))
        sys.stdout.flush()
    return status


def _explain_file(path: Path, args: argparse.Namespace) -> int:
    try:
        data = path.read_bytes()
    except OSError as exc:
        print(f"sod explain: {path}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_FAILED
    archive = zfsarchives.is_archive(data)
    result = explain(data, schema=ARCHIVE) if archive else explain(data)
    if archive and result.error is not None:
        try:  # the reader's own error, so that explain and parse word a failure the same way
            zfsarchives.parse(data)
        except SodError as exc:
            result = Explanation(result.data, result.spans, exc, None)
    first = 0
    if args.offset is not None:
        if args.offset >= len(data):
            print(f"sod explain: {path}: offset {args.offset} is past the end of the file "
                  f"({count(len(data), 'byte')})", file=sys.stderr)
            return EXIT_USAGE
        first = result.index_at_offset(args.offset)
    elif args.path is not None:
        found = result.index_of_path(args.path)
        if found is None:
            where = f"; parsing stopped at {result.error.path or 'the start'}" if result.error else ""
            print(f"sod explain: {path}: no field at {args.path}{where}", file=sys.stderr)
            return EXIT_FAILED if result.error else EXIT_USAGE
        first = found
    for line in render(result, str(path), first=first, limit=args.limit, kind="ZFS archive version" if archive else "SOD"):
        print(line)
    if result.error is not None:
        sys.stdout.flush()
        print(f"sod explain: {path}: {result.error}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def render(result: Explanation, title: str, *, first: int = 0, limit: int | None = None,
           kind: str = "SOD") -> Iterator[str]:
    """The lines ``sod explain`` prints: a title, the fields from index ``first``, and where
    parsing stopped on a broken file. ``kind`` names the format (``SOD``, ``ZFS archive``)."""
    version = result.sod.version if result.sod is not None else (result.error.version if result.error else None)
    yield (f"{title}: {kind} {version or '(version unknown)'}, {count(len(result.data), 'byte')}, "
           f"{count(len(result.spans), 'field')}" + ("" if result.error is None else ", does not parse"))
    stop = len(result.spans) if limit is None else min(len(result.spans), first + limit)
    shown = result.spans[first:stop]
    width = min(PATH_WIDTH, max([len(s.path) for s in shown] + [len("field")]))
    yield f"{'offset':<8}  {'bytes':<{BYTES_PER_LINE * 3 - 1}}  {'field':<{width}}  value"
    for span in shown:
        yield from _rows(result.data, span.start, span.end, span.path, format_value(span.value, span.meaning), width,
                         _line_bytes(span.value))
    if stop < len(result.spans):
        yield f"... {count(len(result.spans) - stop, 'more field', 'more fields')} (see --offset, --path, --limit)"
    elif result.error is not None:
        start = result.parsed_end
        left = len(result.data) - start
        what = f"not parsed: {count(left, 'byte')}" if left else "file ends here"
        yield from _rows(result.data, start, min(start + BYTES_PER_LINE, len(result.data)),
                         result.error.path or "(file)", f"<- {what}: {result.error.reason}", width)


def _line_bytes(value: Any) -> int:
    """Bytes per hex line: a matrix or a face wraps at its rows, so each line is one row."""
    if isinstance(value, np.ndarray) and value.ndim >= 2 and 0 < value[0].nbytes <= BYTES_PER_LINE:
        return int(value[0].nbytes)
    return BYTES_PER_LINE


def _rows(data: bytes, start: int, end: int, path: str, value: str, width: int,
          line_bytes: int = BYTES_PER_LINE) -> Iterator[str]:
    hex_width = BYTES_PER_LINE * 3 - 1
    line_starts = range(start, max(end, start + 1), line_bytes)
    for n, at in enumerate(line_starts):
        chunk = data[at : min(at + line_bytes, end)]
        if n == MAX_LINES_PER_FIELD:
            yield f"{at:08x}  ... {count(end - at, 'more byte', 'more bytes')}"
            return
        head = f"{at:08x}  {chunk.hex(' '):<{hex_width}}"
        yield f"{head}  {path:<{width}}  {value}" if n == 0 else head.rstrip()


def format_value(value: Any, meaning: Any = None) -> str:
    """A short one-line form of a parsed value (with what it means in its version, where that
    is not its own number's member)."""
    if meaning is not None:
        text = f"{int(value)} (means {getattr(meaning, 'name', meaning)} in this version)"
    else:
        text = _text(value)
    return text if len(text) <= VALUE_WIDTH else text[: VALUE_WIDTH - 3] + "..."


def _text(value: Any) -> str:
    if isinstance(value, enum.IntEnum):
        return f"{int(value)} ({value.name})"
    if isinstance(value, str):
        return f"{value!r} (null)" if value == "" else repr(value)
    if isinstance(value, (bytes, bytearray)):
        return f"({count(len(value), 'byte')})"
    if isinstance(value, np.ndarray):
        return _array_text(value)
    return str(value)


def _array_text(array: np.ndarray) -> str:
    if array.ndim == 0:
        return str(array[()])
    if array.ndim == 1:
        return " ".join(str(v) for v in array)
    return " ".join(f"({_array_text(row)})" for row in array)

