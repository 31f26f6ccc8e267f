"""The version table: every SOD version, decided by the exact bits of its stored float.

The version is stored as a little-endian float32. Several values are not exactly
representable (float32(1.8) lies just below 1.8, float32(1.6) just above 1.6), so a version
is never compared as a widened float. It is looked up by its bit pattern here, and the
schema's version conditions are sets of names from this table.

Positive float32 bit patterns sort in the same order as the floats, so "since 1.9" is the set
of table entries at or after 1.9 in this order.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Iterable

from construct.expr import ExprMixin

__all__ = [
    "Version",
    "VERSIONS",
    "SUPPORTED",
    "VersionTable",
    "TABLE",
    "supported",
    "REFERENCE_VERSION",
    "MAGICS",
    "version_named",
    "version_of_bits",
    "VersionSet",
    "since",
    "until",
    "only",
    "every_version",
]


@dataclass(frozen=True)
class Version:
    """One row of the version table."""

    name: str
    """The version as modders write it: ``"1.8"``."""
    bits: int
    """The UINT32 bit pattern of the stored float32."""
    supported: bool
    """Whether the codec decodes this version."""
    verified: bool
    """Whether real files of this version have been read byte for byte by this codec."""
    note: str
    """Where the version is seen, and why it is unverified or unsupported."""
    magic: bytes | None = None
    """The magic every real file of this version carries; None where no real file is known."""

    @property
    def raw(self) -> bytes:
        """The four bytes on disk."""
        return struct.pack("<I", self.bits)

    @property
    def value(self) -> float:
        """The stored float32, widened (for display only, never for comparison)."""
        return struct.unpack("<f", self.raw)[0]

    def __str__(self) -> str:
        return self.name


def _v(name: str, supported: bool, verified: bool, note: str, magic: bytes | None = None) -> Version:
    return Version(name, struct.unpack("<I", struct.pack("<f", float(name)))[0], supported, verified, note, magic)


_OLD, _NEW = b"StarTrekDB", b"Storm3D_SW"  # the magics of real files: old ones up to 1.5, then the new


class VersionTable:
    """The version table: its rows in float order, and every lookup of it (by name, by the
    bits of the stored float, by order).

    The package reads the table only through :data:`TABLE` (as ``versions.TABLE`` or the
    functions below), never a copy of its tuples, so a new row, such as a test's made-up
    version (:meth:`with_row`), is one replacement of :data:`TABLE`.

    >>> TABLE.named("1.8").bits == 0x3FE66666, TABLE.of_bits(0x3FE66666).name
    (True, '1.8')
    >>> TABLE.supported[0], TABLE.supported[-1]
    ('1.0', '1.93')
    """

    def __init__(self, rows: Iterable[Version]) -> None:
        self.rows: tuple[Version, ...] = tuple(rows)
        """Every version, in the order of its float value (and so of its bits)."""
        self.supported: tuple[str, ...] = tuple(v.name for v in self.rows if v.supported)
        """Names of the versions the codec reads and writes, oldest first."""
        self._by_name = {v.name: v for v in self.rows}
        self._by_bits = {v.bits: v for v in self.rows}
        self._order = {v.name: i for i, v in enumerate(self.rows)}
        if list(self._by_bits) != sorted(self._by_bits):
            raise ValueError("the version table must be in float order")

    def named(self, name: str) -> Version:
        """The row for ``"1.8"`` and so on; ``KeyError`` for a name not in the table."""
        return self._by_name[name]

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    def of_bits(self, bits: int) -> Version | None:
        """The row whose stored float has exactly these bits, or ``None``."""
        return self._by_bits.get(bits)

    def order(self, name: str) -> int:
        """Where ``name`` is in the table (0 for the oldest); ``KeyError`` if it is not."""
        return self._order[name]

    def with_row(self, row: Version) -> "VersionTable":
        """This table with one more row (a version after the last, for a test)."""
        return VersionTable((*self.rows, row))


TABLE = VersionTable((
    _v("1.0", True, True, "StarTrekDB magic; decoded from a single stock Armada file (Wviracod): "
       "what its node type and the element order of its matrices mean is unknown", _OLD),
    _v("1.2", True, True, "StarTrekDB magic; stock Armada files (polygons, a texture table)", _OLD),
    _v("1.4", True, True, "StarTrekDB magic; stock Armada files", _OLD),
    _v("1.5", True, True, "StarTrekDB magic; stock Armada files", _OLD),
    _v("1.6", True, True, "stock Armada and Armada II files", _NEW),
    _v("1.7", True, True, "stock Armada files", _NEW),
    _v("1.8", True, True, "the reference version: the official 1.8 spec; Armada's main format", _NEW),
    _v("1.9", True, False, "no known real file; layout from other readers only"),
    _v("1.91", True, False, "no known real file; layout from other readers only"),
    _v("1.92", True, False, "no known real file; layout from other readers only (disputed)"),
    _v("1.93", True, True, "Armada II's main format (ship hulls)", _NEW),
))
"""The version table. Read it through this name (``versions.TABLE``), not a copy."""

if TYPE_CHECKING:
    VERSIONS: tuple[Version, ...]
    """Every version, in the order of its float value: ``TABLE.rows``."""
    SUPPORTED: tuple[str, ...]
    """Names of the versions the codec reads and writes, oldest first: ``TABLE.supported``."""


def __getattr__(name: str) -> Any:
    """``VERSIONS`` and ``SUPPORTED``, read from :data:`TABLE` each time (never a stale copy)."""
    if name == "VERSIONS":
        return TABLE.rows
    if name == "SUPPORTED":
        return TABLE.supported
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


REFERENCE_VERSION = "1.8"
"""The version the format documentation is written for; the others are told as differences."""

MAGICS: tuple[bytes, ...] = (_NEW, _OLD)
"""The two 10-byte magics. The layout after the magic does not depend on it."""


def supported() -> tuple[str, ...]:
    """Names of the versions the codec reads and writes, oldest first (``TABLE.supported``)."""
    return TABLE.supported


def version_named(name: str) -> Version:
    """The table row for ``"1.8"`` and so on; ``KeyError`` for a name not in the table."""
    return TABLE.named(name)


def version_of_bits(bits: int) -> Version | None:
    """The table row whose stored float has exactly these bits, or ``None``."""
    return TABLE.of_bits(bits)


class VersionSet(ExprMixin):
    """A schema condition: true when the file's version is one of ``names``.

    It is a construct expression, so the schema stays compilable: it reads the version name
    that the header put in the root context. Documentation and Kaitai export read ``names``.
    """

    def __init__(self, names: Iterable[str]) -> None:
        self.names = frozenset(names)
        unknown = {n for n in self.names if n not in TABLE}
        if unknown:
            raise ValueError(f"not in the version table: {sorted(unknown)}")

    def __call__(self, context, *args):
        return context["_root"]["version"] in self.names

    def __repr__(self) -> str:  # valid Python in construct's compiled code, where `this` is the context
        return f"(this['_root']['version'] in {set(self.ordered())!r})"

    def ordered(self) -> list[str]:
        """The names, oldest first."""
        return sorted(self.names, key=TABLE.order)

    def supported(self) -> list[str]:
        """The supported names, oldest first."""
        return [n for n in self.ordered() if TABLE.named(n).supported]

    def describe(self) -> str:
        """Human wording: ``"1.9 and later"``, ``"1.4 to 1.6"``, ``"1.91"``."""
        names = self.supported()
        if not names:
            return "no version"
        if names == list(TABLE.supported):
            return "all versions"
        first, last = TABLE.order(names[0]), TABLE.order(names[-1])
        span = [v.name for v in TABLE.rows[first : last + 1] if v.supported]
        if span == names:
            if len(names) == 1:
                return names[0]
            if names[-1] == TABLE.supported[-1]:
                return f"{names[0]} and later"
            return f"{names[0]} to {names[-1]}"
        return ", ".join(names)


def since(name: str) -> VersionSet:
    """This version and every later one."""
    return VersionSet(v.name for v in TABLE.rows[TABLE.order(name) :])


def until(name: str) -> VersionSet:
    """Every version up to and including this one."""
    return VersionSet(v.name for v in TABLE.rows[: TABLE.order(name) + 1])


def only(*names: str) -> VersionSet:
    """Exactly these versions."""
    return VersionSet(names)


def every_version() -> VersionSet:
    return VersionSet(v.name for v in TABLE.rows)
