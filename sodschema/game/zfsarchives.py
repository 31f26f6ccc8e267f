"""The game's ``.zfs`` archives: read, write and make them.

The layout is declared once, in :mod:`sodschema.format.archive` (``ARCHIVE``), in the vocabulary
of the SOD schema; parse, build and sizeof here go through it, so every failure is a located
:class:`~sodschema.base.errors.SodError` (what, the field path, the byte offset)::

    archive = load("assets.zfs")
    entry = archive.get("craft.odf")          # names compared without case
    entry.name, entry.id, entry.stamp, entry.data   # data deciphered

``build(parse(b)) == b`` for an archive laid out as the stock ones are (each directory block,
then the data of its entries in order, then the next block); an archive laid out otherwise
is read through its offsets and written back in that layout, with the same entries.

An extraction (``sod zfs extract``) writes beside the entries' files a description of the
archive, :func:`describe` (its header values and each entry's name, id, stamp and reserved
word, in directory order, with each file's size and SHA-256), saved as ``STEM.zfs.json``
(:func:`extraction_name`); :func:`from_extraction` makes the archive of it and the files
again, the same bytes for files left as extracted. :func:`add_files` replaces or adds entries.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import fields
from pathlib import Path
from typing import Any, Iterable

from ..base.errors import SodBuildError, SodError
from ..base.outputs import atomic_write
from ..base.paths import PathLike
from ..codec import build_with, parse_with, sizeof_with
from ..format.archive import ARCHIVE, MAGIC, Archive, Entry

__all__ = ["Archive", "Entry", "ARCHIVE", "MAGIC", "SUFFIX", "parse", "build", "sizeof", "load", "save",
           "from_files", "is_archive", "file_stamp", "add_files", "describe", "from_extraction", "extraction_name",
           "EXTRACTION_SUFFIX", "EXTRACTION_FORMAT"]


SUFFIX = ".zfs"
"""The suffix of archive files."""

UINT32_END = 1 << 32


def parse(data: bytes | bytearray | memoryview) -> Archive:
    """Read a whole archive from its bytes; entries' data come deciphered.

    Raises:
        SodParseError: not an archive, or one that is truncated, corrupt or hostile (a block
            chain that loops, an offset past the end, a count larger than the file, a name
            that is not one safe file name), with the field path and byte offset.
    """
    return parse_with(ARCHIVE, data)


def build(archive: Archive) -> bytes:
    """The bytes of ``archive``: counts and offsets derived, data ciphered with its key.

    Raises:
        SodBuildError: a value the layout cannot hold (a name too long, a key beyond UINT32),
            with its field path.
    """
    return build_with(ARCHIVE, archive)


def sizeof(archive: Archive) -> int:
    """The number of bytes ``build(archive)`` makes, from the schema, without building."""
    return sizeof_with(ARCHIVE, archive)


def load(path: PathLike) -> Archive:
    """Read and parse an archive file; an error names the file in its ``file`` (and message)."""
    data = Path(path).read_bytes()
    try:
        return parse(data)
    except SodError as exc:
        raise exc.in_file(path) from None


def save(archive: Archive, path: PathLike) -> int:
    """Build ``archive`` and write it to ``path`` atomically; the number of bytes written."""
    return atomic_write(path, build(archive))


def is_archive(data: bytes) -> bool:
    """Whether ``data`` starts as an archive does (its magic)."""
    return bytes(data[: len(MAGIC)]) == MAGIC


def from_files(files: Iterable[PathLike], *, key: int = 0, stamp: int | None = None) -> Archive:
    """A new archive of ``files``, in the order given, each under its own file name.

    Ids are the entries' positions (0, 1, 2 ...), as in both stock archives. ``stamp`` is
    the time value of every entry; by default each file's modification time in whole seconds
    (Unix time, as the stock stamps are), limited to what a UINT32 holds. The other header
    values are the stock ones (:class:`Archive`'s defaults).

    Raises:
        SodBuildError: two files whose names differ only in case (the game could reach only
            one), or a name the archive cannot hold (checked as build checks it).
        OSError: a file that cannot be read.
    """
    archive = Archive(key=key)
    seen: dict[str, str] = {}
    for i, file in enumerate(files):
        path = Path(file)
        name = path.name
        other = seen.get(name.lower())
        if other is not None:
            raise SodBuildError(f"{path}: the name {name!r} is taken by {other} already (names are compared "
                                "without case)", path=f"entries[{i}].name")
        seen[name.lower()] = os.fspath(path)
        when = stamp if stamp is not None else file_stamp(path)
        archive.entries.append(Entry(name=name, id=i, stamp=when, data=path.read_bytes()))
    sizeof(archive)  # refuses here what build would refuse, with the entry's path
    return archive


def file_stamp(path: PathLike) -> int:
    """A file's modification time as an entry's stamp: whole seconds of Unix time, limited to
    what a UINT32 holds."""
    return min(max(int(os.stat(path).st_mtime), 0), UINT32_END - 1)


# --------------------------------------------------------------------------------------------
# changing entries in place


def add_files(archive: Archive, files: Iterable[PathLike], *, stamp: int | None = None) -> tuple[list[str], list[str]]:
    """Put ``files`` into ``archive`` (changed in place), each under its file name: an entry
    whose name is the file's, compared without case as the game compares names, gets the
    file's data and stamp and keeps its name, id, place and reserved word; any other file
    becomes a new entry after the last, its id one above the highest (its position, in an
    archive numbered as the stock ones are). Stamps are the files' modification times unless
    ``stamp`` gives one for all. Returns the names of the entries replaced and of those added.

    Raises:
        SodBuildError: two files whose names differ only in case, or a name the archive
            cannot hold (checked as build checks it, before anything is changed).
        OSError: a file that cannot be read.
    """
    changes: list[tuple[Entry | None, Entry]] = []
    seen: dict[str, str] = {}
    for file in files:
        path = Path(file)
        other = seen.get(path.name.lower())
        if other is not None:
            raise SodBuildError(f"{path}: the name {path.name!r} is taken by {other} already (names are compared "
                                "without case)", path="entries")
        seen[path.name.lower()] = os.fspath(path)
        when = stamp if stamp is not None else file_stamp(path)
        changes.append((archive.get(path.name), Entry(name=path.name, stamp=when, data=path.read_bytes())))
    trial = Archive(**{f.name: getattr(archive, f.name) for f in fields(Archive) if f.name != "entries"})
    trial.entries = [*archive.entries, *(new for old, new in changes if old is None)]
    sizeof(trial)  # refuses a name the layout cannot hold before anything changes
    replaced, added = [], []
    next_id = max((e.id for e in archive.entries), default=-1) + 1
    for old, new in changes:
        if old is not None:
            old.data, old.stamp = new.data, new.stamp
            replaced.append(old.name)
        else:
            new.id, next_id = next_id, next_id + 1
            archive.entries.append(new)
            added.append(new.name)
    return replaced, added


# --------------------------------------------------------------------------------------------
# extractions: what packing the files again needs beside them


EXTRACTION_SUFFIX = ".zfs.json"
"""The end of an extraction's description's file name: ``assets.zfs.json`` for ``assets.zfs``."""

EXTRACTION_FORMAT = "sodschema zfs extraction 1"
"""The ``format`` value of a description; another value is refused."""

_HEADER = tuple(f.name for f in fields(Archive) if f.name != "entries")
"""The header values a description keeps: the archive's own values (the schema derives the
rest: the entry count and the offsets)."""
_ENTRY = tuple(f.name for f in fields(Entry) if f.name != "data")
"""The values of an entry a description keeps besides its file."""
_CHECKS = ("size", "sha256")
"""What a description says of each entry's data, to tell a file left as extracted."""


def extraction_name(archive_path: PathLike) -> str:
    """The file name of the description of an archive's extraction (``assets.zfs.json``)."""
    return Path(archive_path).stem + EXTRACTION_SUFFIX


def describe(archive: Archive) -> dict[str, Any]:
    """A JSON-ready description of ``archive`` without its entries' data: the header values,
    and each entry's values in directory order with its data's size and SHA-256."""
    return {"format": EXTRACTION_FORMAT,
            "header": {name: getattr(archive, name) for name in _HEADER},
            "entries": [{**{name: getattr(e, name) for name in _ENTRY}, "size": len(e.data),
                         "sha256": hashlib.sha256(e.data).hexdigest()} for e in archive.entries]}


def from_extraction(description: Any, folder: PathLike, *, key: int | None = None,
                    stamp: int | None = None) -> tuple[Archive, list[str]]:
    """The archive a description (:func:`describe`, read from its JSON) and the files of its
    entries in ``folder`` make, and the names of the entries whose file has changed.

    Each entry's file is the one of its name in ``folder``, else the one whose name differs
    only in case. A file that still holds the data described (size and SHA-256) gives the
    entry as described, its stamp included, so an extraction left as it was packs to the
    same bytes (for an archive in the stock layout, as both stock archives are); a changed
    file gives its data and its modification time as the stamp. ``key`` replaces the
    described key, ``stamp`` every stamp.

    Raises:
        SodError: a description that is not one (not this format, a value missing or of
            the wrong type), with its JSON path; an entry with no file; a value the layout
            cannot hold (as build refuses it).
        OSError: a file that cannot be read.
    """
    _check(description)
    root = Path(folder)
    listing = {p.name.lower(): p for p in root.iterdir() if p.is_file()} if root.is_dir() else {}
    header = dict(description["header"])
    if key is not None:
        header["key"] = key
    archive = Archive(**header)
    changed = []
    for i, item in enumerate(description["entries"]):
        name = item["name"]
        path = root / name
        if not path.is_file():
            path = listing.get(name.lower(), path)
        if not path.is_file():
            raise SodError(f"no file {name!r} in {root} (the extraction lists it; take its entry out of the "
                           "description to leave it out)", path=f"entries[{i}]")
        data = path.read_bytes()
        entry = Entry(**{n: item[n] for n in _ENTRY}, data=data)
        if len(data) != item["size"] or hashlib.sha256(data).hexdigest() != item["sha256"]:
            entry.stamp = file_stamp(path)
            changed.append(name)
        if stamp is not None:
            entry.stamp = stamp
        archive.entries.append(entry)
    sizeof(archive)  # refuses here what build would refuse, with the entry's path
    return archive, changed


def _check(description: Any) -> None:
    """Refuse what is not a description, naming the JSON path of the first value wrong."""
    def need(value: Any, kind: type, path: str) -> Any:
        if not isinstance(value, kind) or isinstance(value, bool):
            raise SodError(f"expected {kind.__name__}, got {type(value).__name__} (not an extraction description "
                           f"of this format, {EXTRACTION_FORMAT!r})", path=path)
        return value

    def keys(value: dict, wanted: tuple[str, ...], path: str) -> None:
        missing = [k for k in wanted if k not in value]
        extra = [k for k in value if k not in wanted]
        if missing or extra:
            said = "; ".join(part for part in (f"missing {', '.join(missing)}" if missing else "",
                                                f"unknown {', '.join(extra)}" if extra else "") if part)
            raise SodError(f"{said} (an extraction description holds {', '.join(wanted)})", path=path)

    need(description, dict, "")
    if description.get("format") != EXTRACTION_FORMAT:
        raise SodError(f"not an extraction description of this format: format is {description.get('format')!r}, "
                       f"expected {EXTRACTION_FORMAT!r}", path="format")
    keys(description, ("format", "header", "entries"), "")
    header = need(description["header"], dict, "header")
    keys(header, _HEADER, "header")
    for name in _HEADER:
        need(header[name], type(getattr(Archive(), name)), f"header.{name}")
    for i, item in enumerate(need(description["entries"], list, "entries")):
        need(item, dict, f"entries[{i}]")
        keys(item, (*_ENTRY, *_CHECKS), f"entries[{i}]")
        for name in _ENTRY:
            need(item[name], type(getattr(Entry(), name)), f"entries[{i}].{name}")
        need(item["size"], int, f"entries[{i}].size")
        need(item["sha256"], str, f"entries[{i}].sha256")
