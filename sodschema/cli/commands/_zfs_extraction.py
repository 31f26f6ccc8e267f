"""``sod zfs extract`` and ``sod zfs pack`` (:mod:`sodschema.cli.commands.zfs` says what each
does): an archive's entries written into a folder with the archive's description beside
them, and files, or such an extraction, packed into an archive.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from ..exits import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from ...base.errors import SodError
from ...base.outputs import OutputError, atomic_write, path_inside, refuse_overwriting_inputs, safe_name
from ...base.words import count
from ...game import zfsarchives
from ._batch import Task, run_batch

__all__ = ["INPUTS", "find_extraction", "pack_inputs", "read_archive", "run_extract", "run_pack"]

INPUTS = (zfsarchives.SUFFIX,)
"""The suffix of archives taken from folders."""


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
