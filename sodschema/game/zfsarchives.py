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
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable

from ..base.errors import SodBuildError, SodError
from ..base.outputs import atomic_write
from ..base.paths import PathLike
from ..codec import build_with, parse_with, sizeof_with
from ..format.archive import ARCHIVE, MAGIC, Archive, Entry

__all__ = ["Archive", "Entry", "ARCHIVE", "MAGIC", "SUFFIX", "parse", "build", "sizeof", "load", "save",
           "from_files", "is_archive"]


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
    """Read and parse an archive file; an error names the file in its reason."""
    data = Path(path).read_bytes()
    try:
        return parse(data)
    except SodError as exc:
        raise type(exc)(f"{os.fspath(path)}: {exc.reason}", path=exc.path, offset=exc.offset) from None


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
        when = stamp if stamp is not None else min(max(int(path.stat().st_mtime), 0), UINT32_END - 1)
        archive.entries.append(Entry(name=name, id=i, stamp=when, data=path.read_bytes()))
    sizeof(archive)  # refuses here what build would refuse, with the entry's path
    return archive
