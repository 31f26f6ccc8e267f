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
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

from ..exits import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from ...base.errors import SodError
from ...base.outputs import OutputError, atomic_write, path_inside, refuse_overwriting_inputs, safe_name, same_file_name
from ...base.words import count
from ...game import zfsarchives
from ._batch import Task, run_batch, run_listing

HELP = "list, extract, pack and change the game's .zfs archives"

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
# extract


def read_archive(task: Task) -> zfsarchives.Archive:
    """An archive, its entries in directory order."""
    return zfsarchives.load(task.path)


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

    def write(self, archive: Path, name: str, data: bytes, stamp: int | None = None) -> bool:
        """Write one file (its modification time ``stamp``, when given); whether it was written."""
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
            if stamp is not None:
                os.utime(target, (stamp, stamp))
        except OSError as exc:
            self.fail(archive, name, str(exc))
            return False
        self.written[key] = str(archive)
        return True


def _description_text(description: dict[str, Any]) -> str:
    """A description as JSON a person can read and edit: one line for the header, one per entry."""
    lines = [f"{json.dumps(k)}: {json.dumps(v)}" for k, v in description.items() if k != "entries"]
    entries = ",\n".join(f"  {json.dumps(e)}" for e in description["entries"])
    return "{\n " + ",\n ".join(lines) + ',\n "entries": [\n' + entries + ("\n" if entries else "") + " ]\n}\n"


def run_extract(args: argparse.Namespace) -> int:
    if args.output == "-":
        print("sod zfs extract: -o -: the entries are several files, not for standard output; name a folder",
              file=sys.stderr)
        return EXIT_USAGE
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

    def report(task: Task, archive: zfsarchives.Archive) -> None:
        entries = archive.entries
        done = sum(out.write(task.path, e.name, e.data, e.stamp) for e in entries)
        described = zfsarchives.extraction_name(task.path)
        said = f"{task.path}: extracted {done} of {count(len(entries), 'entry', 'entries')} into {folder}"
        if done < len(entries):  # a description packs the files it lists: all of them, or none
            print(f"{said}; {described} not written, since not every entry was")
            return
        if described.lower() in {e.name.lower() for e in entries}:  # the entry's file is there: not replaced
            out.fail(task.path, described, "an entry of this name holds the name of the archive's description; "
                     "not written (pack the files by name, or rename the archive)")
            print(said)
            return
        wrote = out.write(task.path, described, _description_text(zfsarchives.describe(archive)).encode("utf-8"))
        print(said + (f", the archive's order and header in {described}" if wrote else ""))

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
    if args.output == "-":
        print("sod zfs pack: -o -: an archive is binary, not for standard output; name a file (./- for one "
              "named -)", file=sys.stderr)
        return EXIT_USAGE
    try:
        described = find_extraction(args.inputs)
    except (SodError, OSError) as exc:
        print(f"sod zfs pack: {exc}", file=sys.stderr)
        return EXIT_FAILED
    if described is not None:
        return _pack_extraction(args, described)
    files, problems = pack_inputs(args.inputs)
    for problem in problems:
        print(f"sod zfs pack: {problem}", file=sys.stderr)
    if problems:
        return EXIT_FAILED
    output = Path(args.output)
    key = args.key if args.key is not None else 0
    try:
        refuse_overwriting_inputs(output, files)
        if output.exists() and not args.force:
            raise OutputError(f"{output} exists; refusing to replace it (use --force)")
        archive = zfsarchives.from_files(files, key=key, stamp=args.stamp)
        size = zfsarchives.save(archive, output)
    except (SodError, OSError) as exc:
        print(f"sod zfs pack: {exc}", file=sys.stderr)
        return EXIT_FAILED
    print(f"{output}: {count(len(archive.entries), 'entry', 'entries')}, {size:,} bytes"
          + (f", ciphered (key 0x{key:08X})" if key else ""))
    return EXIT_OK


def _described(path: Path) -> bool:
    return path.name.lower().endswith(zfsarchives.EXTRACTION_SUFFIX)


def find_extraction(inputs: list[str]) -> Path | None:
    """The description to pack (``STEM.zfs.json``, as extract writes it): one named alone, or
    the one in the folder named alone; ``None`` for inputs that are files to pack.

    Raises:
        SodError: a description beside other inputs, or a folder of several descriptions (say
            which), or of one beside other inputs (the description would be packed as a file).
    """
    paths = [Path(item) for item in inputs]
    named = [p for p in paths if p.is_file() and _described(p)]
    if named and len(paths) > 1:
        raise SodError(f"{named[0]}: an extraction's description packs its own files; give it alone")
    if named:
        return named[0]
    for folder in (p for p in paths if p.is_dir()):
        found = sorted((p for p in folder.iterdir() if p.is_file() and _described(p)), key=lambda p: p.name.lower())
        if not found:
            continue
        if len(found) > 1:
            raise SodError(f"{folder}: holds the extractions of {count(len(found), 'archive')} "
                          f"({', '.join(p.name for p in found)}); name the one to pack")
        if len(paths) > 1:
            raise SodError(f"{folder}: holds an extraction ({found[0].name}); pack it alone, or name the files")
        return found[0]
    return None


def _pack_extraction(args: argparse.Namespace, described: Path) -> int:
    """Pack the files an extraction's description lists, as it lists them."""
    output = Path(args.output)
    folder = described.parent
    try:
        try:
            description = json.loads(described.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise SodError(f"{described}: not JSON: {exc}") from None
        try:
            archive, changed = zfsarchives.from_extraction(description, folder, key=args.key, stamp=args.stamp)
        except SodError as exc:
            raise type(exc)(f"{described}: {exc.reason}", path=exc.path, offset=exc.offset) from None
        listed = {e.name.lower() for e in archive.entries}
        inputs = [described, *(p for p in folder.iterdir() if p.is_file() and p.name.lower() in listed)]
        refuse_overwriting_inputs(output, inputs)
        if output.exists() and not args.force:
            raise OutputError(f"{output} exists; refusing to replace it (use --force)")
        size = zfsarchives.save(archive, output)
    except (SodError, OSError) as exc:
        print(f"sod zfs pack: {exc}", file=sys.stderr)
        return EXIT_FAILED
    others: set[str] = set()  # the files of other extractions into the same folder are theirs, not left out
    for other in (p for p in folder.iterdir() if p.is_file() and _described(p) and p != described):
        try:
            others.update(str(e.get("name", "")).lower() for e in json.loads(other.read_text("utf-8"))["entries"])
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            pass
    left = sorted(p.name for p in folder.iterdir() if p.is_file() and p.name.lower() not in listed | others
                  and not _described(p))
    key = archive.key
    print(f"{output}: {count(len(archive.entries), 'entry', 'entries')}, {size:,} bytes"
          + (f", ciphered (key 0x{key:08X})" if key else "") + f", as {described} lists them"
          + (f"; {count(len(changed), 'file')} changed since extraction, stamped with their modification times: "
             + ", ".join(changed[:5]) + (" ..." if len(changed) > 5 else "") if changed else ""))
    if left:
        print(f"  left out {count(len(left), 'file')} of {folder} that the extraction does not list: "
              + ", ".join(left[:5]) + (" ..." if len(left) > 5 else "") + " (sod zfs add puts them in)")
    return EXIT_OK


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
