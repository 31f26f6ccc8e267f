"""``sod doc``: write the format documentation (Markdown, Kaitai Struct, SVG) from the schema.

``-o DIR`` is the folder of the files; ``--format F -o -`` prints the one file of ``F`` to
standard output instead (``--format all`` is several files, and ``--check`` compares a
folder's, so neither goes with ``-o -``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..exits import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from ...base.outputs import atomic_write
from ...base.words import count
from ...derived.spec import FILES, FORMATS, generate

HELP = "write the format documentation generated from the schemas (spec/sod.md, sod.ksy, sod.svg, zfs.md, zfs.ksy)"

DEFAULT_DIR = "spec"

STDOUT = "-"
"""The ``-o`` value that names standard output."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--format", choices=[*FORMATS, "all"], default="all",
                        help="which file to write (default: all)")
    parser.add_argument("-o", "--output", metavar="DIR", default=DEFAULT_DIR,
                        help=f"folder to write into, made if missing (default: {DEFAULT_DIR}/); - prints the one "
                             "file of a --format to standard output")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 if a file in DIR differs from what would be written")


def run(args: argparse.Namespace) -> int:
    formats = FORMATS if args.format == "all" else (args.format,)
    if args.output == STDOUT:
        if args.check:
            print("sod doc: -o -: --check compares the files of a folder with what would be written; name the "
                  "folder", file=sys.stderr)
            return EXIT_USAGE
        if args.format == "all":
            print(f"sod doc: -o -: standard output takes one file, and --format all writes "
                  f"{count(len(FORMATS), 'file')}; say which (--format {'|'.join(FORMATS)}), or name a folder",
                  file=sys.stderr)
            return EXIT_USAGE
        [text] = generate(formats).values()
        sys.stdout.write(text)
        return EXIT_OK
    folder = Path(args.output)
    written = {Path(name).suffix.lower() for name, _ in FILES.values()}
    if folder.suffix.lower() in written and not folder.is_dir():  # `sod doc --format md -o x.md`
        names = ", ".join(FILES[f][0] for f in formats)
        print(f"sod doc: -o {args.output}: names a file, but -o is a folder: it gets {names} (the files keep "
              "these names, by which they link each other)", file=sys.stderr)
        return EXIT_USAGE
    files = generate(formats)
    if args.check:
        stale = [name for name, text in files.items() if _current(folder / name) != text]
        for name in stale:
            print(f"sod doc: {folder / name} is not current (run `sod doc -o {folder}`)", file=sys.stderr)
        return EXIT_FAILED if stale else EXIT_OK
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for name, text in files.items():
            path = folder / name
            if _current(path) == text:
                print(f"{path}: unchanged")
                continue
            size = atomic_write(path, text.encode("utf-8"))
            print(f"{path}: wrote {count(size, 'byte')}")
    except OSError as exc:
        print(f"sod doc: {exc}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _current(path: Path) -> str | None:
    """The file's text, or None when it is missing or not readable as UTF-8."""
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None
