"""``sod zfs``: the game's ``.zfs`` archives: list, extract, pack and change them.

``sod zfs list ARCHIVE... [--json]`` prints each archive's header and entries (id, size, time
stamp, name); ``--json`` one document ``{"archives": [{"file", "version", "key", "entries":
[{"name", "id", "size", "stamp"}]}]}``, an input that failed listed as ``{"file", "error"}``.

``sod zfs extract ARCHIVE... -o DIR [--force]`` writes every entry's data (deciphered) into
``DIR`` under the entry's name, its modification time the entry's stamp, and beside them
``STEM.zfs.json``, the archive's description (:func:`sodschema.game.zfsarchives.describe`: header
values and the entries in directory order). Nothing is written outside ``DIR``: a name that
is not one plain file name there is refused (the archive reader already refuses separators
and ``..``). Names are compared without case, as the game's Windows file system compares
them: a file in ``DIR`` whose name differs only in case is not replaced without ``--force``,
and a second entry of the same name (in one archive or another of the same run) is refused
even with ``--force``, since the game reads the first. Each file is written atomically.

``sod zfs pack FILE_OR_DIR... -o ARCHIVE [--key K] [--stamp T] [--force]`` makes an archive of
files (a folder: the files directly in it, by name), in the order given, with the stock
header; entries' ids are their positions, their stamps the files' modification times unless
``--stamp`` gives one for all (see :func:`sodschema.game.zfsarchives.from_files`). ``--key`` ciphers
the data (0, the default, stores it plain). An extraction (its ``STEM.zfs.json`` named alone,
or a folder holding one, named alone) is packed as its description says
(:func:`sodschema.game.zfsarchives.from_extraction`): the same bytes for files left as they were.

``sod zfs add ARCHIVE FILE... [--stamp T]`` replaces the entries of the files' names
(compared without case) and adds the others after the last entry
(:func:`sodschema.game.zfsarchives.add_files`), rewriting the archive atomically.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from ..exits import EXIT_FAILED, EXIT_OK
from ...base.errors import SodError
from ...base.outputs import OutputError, same_file_name
from ...base.words import count
from ...game import zfsarchives
from ._batch import Task, run_listing
from ._zfs_extraction import INPUTS, run_extract, run_pack

HELP = "list, extract, pack and change the game's .zfs archives"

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
                      help="files, or folders (the files directly in each, by name), in archive order; or an "
                           "extraction (its folder, or its STEM.zfs.json), packed as the archive was")
    pack.add_argument("-o", "--output", metavar="ARCHIVE", required=True, help="the archive to write")
    pack.add_argument("--key", type=_uint32, metavar="K",
                      help="cipher key, a UINT32 (decimal or 0x hex); 0 stores the data plain; default: an "
                           "extraction's own key, else 0")
    pack.add_argument("--stamp", type=_uint32, metavar="T",
                      help="every entry's time stamp (Unix time); default: each file's modification time")
    pack.add_argument("--force", action="store_true", help="replace ARCHIVE if it exists")
    pack.set_defaults(run_action=run_pack)

    add = actions.add_parser("add", help="replace or add entries of an archive, in place",
                             description="replace entries of an archive by files of the same names (compared without "
                                         "case), and add the others after the last entry; the archive is rewritten "
                                         "atomically, the rest of it as it was")
    add.add_argument("archive", metavar="ARCHIVE", help="the archive to change")
    add.add_argument("files", nargs="+", metavar="FILE", help="files, each under its file name")
    add.add_argument("--stamp", type=_uint32, metavar="T",
                     help="the time stamp of every entry written (Unix time); default: each file's modification time")
    add.set_defaults(run_action=run_add)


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
    return run_listing("zfs list", args, list_archive, "archives", inputs=INPUTS)


# --------------------------------------------------------------------------------------------
# add


def run_add(args: argparse.Namespace) -> int:
    target = Path(args.archive)
    files = [Path(f) for f in args.files]
    problems = [f"{f}: {'a folder; name the files' if f.is_dir() else 'no such file'}" for f in files if not f.is_file()]
    for problem in problems:
        print(f"sod zfs add: {problem}", file=sys.stderr)
    if problems:
        return EXIT_FAILED
    try:
        if any(same_file_name(f.resolve(), target.resolve()) for f in files):
            raise OutputError(f"{target} is one of the files to add to it")
        data = target.read_bytes()
        try:
            archive = zfsarchives.parse(data)
        except SodError as exc:
            raise type(exc)(f"{target}: {exc.reason}", path=exc.path, offset=exc.offset) from None
        stock = zfsarchives.build(archive) == data
        replaced, added = zfsarchives.add_files(archive, files, stamp=args.stamp)
        size = zfsarchives.save(archive, target)
    except (SodError, OSError) as exc:
        print(f"sod zfs add: {exc}", file=sys.stderr)
        return EXIT_FAILED
    if not stock:
        print(f"sod zfs add: {target}: warning: it was not laid out as the stock archives are; written in their "
              "layout (each directory block, then its entries' data), so its offsets changed", file=sys.stderr)
    done = [f"replaced {count(len(replaced), 'entry', 'entries')} ({', '.join(replaced)})" if replaced else "",
            f"added {count(len(added), 'entry', 'entries')} ({', '.join(added)})" if added else ""]
    print(f"{target}: {'; '.join(part for part in done if part)}; "
          f"{count(len(archive.entries), 'entry', 'entries')}, {size:,} bytes")
    return EXIT_OK
