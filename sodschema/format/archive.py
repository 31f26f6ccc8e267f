"""The ZFS archive layout (the game's ``.zfs`` files), written once, top-down in the order of
the bytes, in the same vocabulary as the SOD schema.

An archive is a header, a chain of directory blocks (each the offset of the next block and a
fixed number of entry slots) and the data of every entry, stored at the offset its entry
gives and ciphered with the header's key. Offsets and counts are derived fields: build places
each directory block, then the data of its entries in order, then the next block, which is
how both stock archives are laid out; parse follows the offsets wherever they point.

What is known comes from the two stock archives only (see ``docs/game-data.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from construct import Bytes, Int32ul, Struct, this

from .hints import Hinted
from .blocks import Count, Magic
from .archiveblocks import At, Ciphered, Directory, FixedText, Placed
from .records import Record

__all__ = ["Archive", "Entry", "ENTRY", "ARCHIVE", "MAGIC", "NAME_CHARACTERS"]

MAGIC = b"ZFSF"
"""The four bytes an archive starts with."""

NAME_CHARACTERS = "abcdefghijklmnopqrstuvwxyz0123456789_."
"""The characters of the stock entries' names (``craft.odf``, ``b1ob1.txt``): lower case."""


@dataclass
class Entry:
    """One file of an archive: its name, its id, its time stamp and its data (deciphered).

    ``stamp`` is the value some call a hash; in both stock archives it is a Unix time
    (March 2000). ``reserved`` is 0 in every stock entry, and kept as it is.
    """

    name: str = ""
    id: int = 0
    stamp: int = 0
    reserved: int = 0
    data: bytes = b""


@dataclass
class Archive:
    """A whole archive: the header's values and its entries, in directory order.

    Defaults are those of both stock archives: version 1, names of up to 16 bytes, 100
    entries per directory block, and no cipher (key 0).
    """

    magic: str = MAGIC.decode("latin-1")
    version: int = 1
    name_length: int = 16
    entries_per_block: int = 100
    key: int = 0
    entries: list[Entry] = field(default_factory=list)

    def get(self, name: str) -> Entry | None:
        """The entry called ``name``, compared without case (as the game, on Windows, looks a
        file up); the first of two such entries; ``None`` if there is none."""
        folded = name.lower()
        return next((e for e in self.entries if e.name.lower() == folded), None)

    def names(self) -> list[str]:
        """The entries' names, in directory order."""
        return [e.name for e in self.entries]


def uint32(default: int, *values: int, size: str | None = None) -> Hinted:
    """A UINT32 with its default and its plausible values (``size``: the knob of a size)."""
    return Hinted(Int32ul, values=values, default=default, size=size)


ENTRY = Record(Entry, Struct(
    "name" / Hinted(FixedText(this._root.name_length), text=NAME_CHARACTERS, unique=True, min_length=1) * "file name, NUL-padded (no NUL where it fills the field); no path",
    "data_offset" / Placed(Int32ul, "data") * "offset of the entry's data from the start of the archive",
    "id" / uint32(0) * "the entry's number: its index in the directory in both stock archives",
    "size" / Count(Int32ul, "data") * "the data's size in bytes",
    "stamp" / uint32(0) * "a value some call a hash: a Unix time (March 2000) in both stock archives",
    "reserved" / uint32(0, 0) * "0 in every stock entry",
    "data" / Hinted(At(this.data_offset, Ciphered(this._root.key, Bytes(this.size))), size="data", default=b"")
    * "the entry's bytes at data_offset, each whole 32-bit word XORed with the key, the last size % 4 bytes plain",
))
"""One directory entry and the data it points to."""

ARCHIVE = Record(Archive, Struct(
    "magic" / Hinted(Magic((MAGIC,), what="a ZFS archive"), default=MAGIC.decode("latin-1")) * "ZFSF; no length, no NUL",
    "version" / uint32(1, 1) * "format version: 1 in both stock archives",
    "name_length" / uint32(16, 16, size="name") * "bytes of an entry's name field",
    "entries_per_block" / uint32(100, 100, size="block") * "entry slots in each directory block",
    "entry_count" / Count(Int32ul, "entries") * "number of entries",
    "key" / uint32(0) * "the cipher key of the data; 0: stored plain",
    "first_block" / Placed(Int32ul, "entries", follows=True) * "offset of the first directory block",
    "entries" / Hinted(Directory(this.first_block, this.entry_count, this.entries_per_block, ENTRY), size="entries",
                       default=())
    * "the entries, entries_per_block to a directory block; each block a UINT32 offset of the next (0 after the last) "
      "then its slots, those after the last entry zero",
))
"""The whole archive."""
