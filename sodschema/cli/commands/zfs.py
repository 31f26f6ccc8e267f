"""``sod zfs``: the game's ``.zfs`` archives: list, extract and pack them.

``sod zfs list ARCHIVE... [--json]`` prints each archive's header and entries (id, size, time
stamp, name); ``--json`` one document ``{"archives": [{"file", "version", "key", "entries":
[{"name", "id", "size", "stamp"}]}]}``, an input that failed listed as ``{"file", "error"}``.

``sod zfs extract ARCHIVE... -o DIR [--force]`` writes every entry's data (deciphered) into
``DIR`` under the entry's name. Nothing is written outside ``DIR``: a name that is not one
plain file name there is refused (the archive reader already refuses separators and ``..``).
Names are compared without case, as the game's Windows file system compares them: a file in
``DIR`` whose name differs only in case is not replaced without ``--force``, and a second
entry of the same name (in one archive or another of the same run) is refused even with
``--force``, since the game reads the first. Each file is written atomically.

``sod zfs pack FILE_OR_DIR... -o ARCHIVE [--key K] [--stamp T] [--force]`` makes an archive of
files (a folder: the files directly in it, by name), in the order given, with the stock
header; entries' ids are their positions, their stamps the files' modification times unless
``--stamp`` gives one for all (see :func:`sodschema.game.zfsarchives.from_files`). ``--key`` ciphers
the data (0, the default, stores it plain).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from ..exits import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from ...base.errors import SodError
from ...base.outputs import atomic_write, path_inside, refuse_overwriting_inputs, safe_name
from ...base.words import count
from ...game import zfsarchives
from ._batch import Task, run_batch

HELP = "list, extract and pack the game's .zfs archives"

INPUTS = (zfsarchives.SUFFIX,)
"""The suffix of archives taken from folders."""

UINT32_END = 1 << 32


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The three actions, each with its own arguments."""
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)

    listing = actions.add_parser("list", help="print the entries of archives", description="print the entries of archives")
    _archives(listing)
    listing.add_argument("--json", action="store_true", help="print one JSON document for all archives")
    listing.set_defaults(run_action=run_list)

    extract = actions.add_parser("extract", help="write the entries of archives into a folder",
                                 description="write the entries of archives (deciphered) into a folder")
    _archives(extract)
    extract.add_argument("-o", "--output", metavar="DIR", required=True, help="folder to write into (made if missing)")
    extract.add_argument("--force", action="store_true", help="replace files of the same names in DIR")
    extract.set_defaults(run_action=run_extract)

    pack = actions.add_parser("pack", help="make an archive of files", description="make an archive of files")
    pack.add_argument("inputs", nargs="+", metavar="FILE_OR_DIR",
                      help="files, or folders (the files directly in each, by name), in archive order")
    pack.add_argument("-o", "--output", metavar="ARCHIVE", required=True, help="the archive to write")
    pack.add_argument("--key", type=_uint32, default=0, metavar="K",
                      help="cipher key, a UINT32 (decimal or 0x hex); 0, the default, stores the data plain")
    pack.add_argument("--stamp", type=_uint32, metavar="T",
                      help="every entry's time stamp (Unix time); default: each file's modification time")
    pack.add_argument("--force", action="store_true", help="replace ARCHIVE if it exists")
    pack.set_defaults(run_action=run_pack)


def _archives(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="ARCHIVE", help="archives, folders (searched recursively "
                        f"for {zfsarchives.SUFFIX} files) or globs")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def _uint32(text: str) -> int:
    try:
        value = int(text, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not 0 <= value < UINT32_END:
        raise argparse.ArgumentTypeError(f"{text} is not a UINT32 (0 to {UINT32_END - 1})")
    return value


def run(args: argparse.Namespace) -> int:
    return int(args.run_action(args))


# --------------------------------------------------------------------------------------------
# list


def list_archive(task: Task) -> Any:
    """One archive: its text lines, or (``task.options`` true) a JSON-ready dict."""
    archive = zfsarchives.load(task.path)
    if task.options:
        return {"file": str(task.path), "version": archive.version, "key": archive.key,
                "entries": [{"name": e.name, "id": e.id, "size": len(e.data), "stamp": e.stamp}
                            for e in archive.entries]}
    lines = [f"{task.path}: ZFS archive version {archive.version}, {count(len(archive.entries), 'entry', 'entries')}, "
             + (f"ciphered (key 0x{archive.key:08X})" if archive.key else "not ciphered")]
    width = max((len(str(e.id)) for e in archive.entries), default=1)
    size_width = max((len(f"{len(e.data):,}") for e in archive.entries), default=1)
    for e in archive.entries:
        lines.append(f"  {e.id:>{width}}  {len(e.data):>{size_width},}  {e.stamp:>10}  {_time(e.stamp)}  {e.name}")
    return lines


def _time(stamp: int) -> str:
    """A stamp as the UTC time it would be (stock stamps are Unix times)."""
    return time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(stamp))


def run_list(args: argparse.Namespace) -> int:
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

    status = run_batch("zfs list", args, list_archive, options=bool(args.json), report=report, failed=failed,
                       inputs=INPUTS)
    if args.json:
        json.dump({"archives": listed}, sys.stdout, indent=1)
        print()
    return status


# --------------------------------------------------------------------------------------------
# extract


def read_archive(task: Task) -> list[tuple[str, bytes]]:
    """An archive's entries as (name, data), in directory order."""
    return [(e.name, e.data) for e in zfsarchives.load(task.path).entries]


class _Extraction:
    """Writes entries into one folder, refusing what would leave it, replace a file without
    ``--force`` or write one name twice (names compared without case)."""

    def __init__(self, folder: Path, force: bool) -> None:
        self.folder = folder
        self.force = force
        self.written: dict[str, str] = {}
        """Name without case -> the archive that wrote it in this run."""
        self.present = {p.name.lower(): p.name for p in folder.iterdir()} if folder.is_dir() else {}
        self.failures = 0

    def fail(self, archive: Path, name: str, why: str) -> None:
        self.failures += 1
        print(f"sod zfs extract: {archive}: {name!r}: {why}", file=sys.stderr)

    def write(self, archive: Path, name: str, data: bytes) -> bool:
        key = name.lower()
        if safe_name(name) != name:
            self.fail(archive, name, "not a plain file name here; not extracted")
            return False
        try:
            target = path_inside(self.folder, name)
        except OSError as exc:
            self.fail(archive, name, str(exc))
            return False
        if key in self.written:
            self.fail(archive, name, f"a second entry of this name (the first came from {self.written[key]}); "
                      "not extracted")
            return False
        if key in self.present and not self.force:
            shown = self.present[key]
            self.fail(archive, name, f"{self.folder / shown} exists; refusing to replace it (use --force)")
            return False
        try:
            atomic_write(target, data)
        except OSError as exc:
            self.fail(archive, name, str(exc))
            return False
        self.written[key] = str(archive)
        return True


def run_extract(args: argparse.Namespace) -> int:
    folder = Path(args.output)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"sod zfs extract: -o {args.output}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    if not folder.is_dir():
        print(f"sod zfs extract: -o {args.output}: not a folder", file=sys.stderr)
        return EXIT_USAGE
    out = _Extraction(folder.resolve(), args.force)

    def report(task: Task, entries: list[tuple[str, bytes]]) -> None:
        done = sum(out.write(task.path, name, data) for name, data in entries)
        print(f"{task.path}: extracted {done} of {count(len(entries), 'entry', 'entries')} into {folder}")

    status = run_batch("zfs extract", args, read_archive, report=report, inputs=INPUTS)
    return EXIT_FAILED if status or out.failures else EXIT_OK


# --------------------------------------------------------------------------------------------
# pack


def pack_inputs(inputs: list[str]) -> tuple[list[Path], list[str]]:
    """The files to pack, in order (a folder's own files by name, without case), and the
    inputs that named nothing to pack."""
    files: list[Path] = []
    problems: list[str] = []
    for item in inputs:
        path = Path(item)
        if path.is_dir():
            found = sorted((p for p in path.iterdir() if p.is_file()), key=lambda p: (p.name.lower(), p.name))
            files.extend(found)
            if not found:
                problems.append(f"{item}: folder holds no files")
        elif path.is_file():
            files.append(path)
        else:
            problems.append(f"{item}: no such file")
    return files, problems


def run_pack(args: argparse.Namespace) -> int:
    files, problems = pack_inputs(args.inputs)
    for problem in problems:
        print(f"sod zfs pack: {problem}", file=sys.stderr)
    if problems:
        return EXIT_FAILED
    output = Path(args.output)
    try:
        refuse_overwriting_inputs(output, files)
        if output.exists() and not args.force:
            raise OSError(f"{output} exists; refusing to replace it (use --force)")
        archive = zfsarchives.from_files(files, key=args.key, stamp=args.stamp)
        size = zfsarchives.save(archive, output)
    except (SodError, OSError) as exc:
        print(f"sod zfs pack: {exc}", file=sys.stderr)
        return EXIT_FAILED
    print(f"{output}: {count(len(archive.entries), 'entry', 'entries')}, {size:,} bytes"
          + (f", ciphered (key 0x{args.key:08X})" if args.key else ""))
    return EXIT_OK
