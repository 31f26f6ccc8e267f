"""The one exception family of sodschema.

Every failure the package raises on purpose for bad input or a refused output is a
:class:`SodError`. It says what went wrong (``reason``), where (``path``, the field path such
as ``nodes[3].mesh.vertex_lighting_groups[0].faces``, and ``offset``, the byte offset in the
file), for which format version, and from which ``file`` (set by the loaders, not written into
the reason). A wrong *argument* (``parse(42)``, an unknown option) stays Python's
``TypeError``/``ValueError``, as for any library.

The kinds a caller meets have their own classes, with fields, as kaitaistruct's
``EndOfStreamError(bytes_needed, bytes_available)`` has: a caller catches the kind it can
handle and reads the numbers; the message is made from the fields, once (:meth:`reason_of`).

* :class:`SodParseError`: the bytes cannot be read.

  * :class:`TruncatedError` (``needed``, ``available``): the data ends inside a field.
  * :class:`BadMagicError` (``expected``, ``actual``): not the kind of file it must be.
  * :class:`TrailingBytesError` (``count``, ``size``): bytes after the end of the data.
  * :class:`ParseOutOfRangeError` (``value``, ``allowed``): a stored value the format has no
    meaning for; :class:`UnsupportedVersionError` is one (a version not in the table, or
    not decoded yet).
  * :class:`ArchiveError`, an archive's own structure: :class:`DirectoryError` (the chain of
    directory blocks) and :class:`EntryNameError` (an entry's fixed-size name).

* :class:`SodBuildError`: the object cannot be encoded; :class:`BuildOutOfRangeError`
  (``value``, ``allowed``) a value its field cannot hold.
* :class:`OutOfRangeError` is the kind of both out-of-range classes, for a caller that does not
  care which way the value went.
"""

from __future__ import annotations

import copy
import os
from typing import Any, ClassVar, TypeVar

from .words import count as _count

__all__ = [
    "SodError",
    "SodParseError",
    "SodBuildError",
    "TruncatedError",
    "BadMagicError",
    "TrailingBytesError",
    "OutOfRangeError",
    "ParseOutOfRangeError",
    "BuildOutOfRangeError",
    "UnsupportedVersionError",
    "ArchiveError",
    "DirectoryError",
    "EntryNameError",
]

_E = TypeVar("_E", bound="SodError")


class SodError(ValueError):
    """A SOD file or object that the codec cannot handle.

    Attributes:
        reason: what is wrong, in words.
        path: the field path, e.g. ``nodes[3].mesh.texcoords``; ``""`` for the whole file.
        offset: the byte offset in the file (parse) or in the output (build), or ``None``.
        version: the format version involved (``"1.8"``), or ``None`` where unknown.
        file: the file that was read or written, or ``None`` (bytes in memory).
    """

    reason: str
    path: str
    offset: int | None
    version: str | None
    file: str | None

    def __init__(
        self,
        reason: str,
        *,
        path: str = "",
        offset: int | None = None,
        version: str | None = None,
        file: str | os.PathLike[str] | None = None,
    ) -> None:
        self.reason = reason
        self.path = path
        self.offset = offset
        self.version = version
        self.file = os.fspath(file) if file is not None else None
        super().__init__(self._message())

    def _message(self) -> str:
        where = []
        if self.path:
            where.append(f"at {self.path}")
        if self.offset is not None:
            where.append(f"byte offset {self.offset} (0x{self.offset:x})")
        if self.version is not None:
            where.append(f"version {self.version}")
        text = f"{self.reason} [{', '.join(where)}]" if where else self.reason
        return f"{self.file}: {text}" if self.file is not None else text

    def _with_fields(self, where: dict[str, Any], **fields: Any) -> None:
        """Keep a kind's ``fields`` as attributes and make its reason from them (``reason_of``)."""
        self.__dict__.update(fields)
        SodError.__init__(self, type(self).reason_of(**fields), **where)  # type: ignore[attr-defined]

    def in_file(self: _E, file: str | os.PathLike[str]) -> _E:
        """This error, of the same class and fields, naming ``file`` (what a loader raises)."""
        other = copy.copy(self)
        other.file = os.fspath(file)
        other.args = (other._message(),)
        return other

    def __reduce__(self):  # every attribute, kinds' fields included, through pickling (multiprocessing)
        return (_rebuild, (type(self), dict(self.__dict__)))


def _rebuild(cls: type[SodError], state: dict[str, Any]) -> SodError:
    # a class that is an OSError too (OutputError) takes OSError's allocation, as Python requires
    error = (OSError if issubclass(cls, OSError) else cls).__new__(cls)
    error.__dict__.update(state)
    Exception.__init__(error, error._message())
    return error


class SodParseError(SodError):
    """The bytes are not a SOD file (or archive) this codec can read."""


class SodBuildError(SodError):
    """The object cannot be encoded: a value the format or its version cannot hold."""


class TruncatedError(SodParseError):
    """The data ends inside a field: ``needed`` bytes it takes, ``available`` bytes left."""

    needed: int
    available: int
    what: str

    def __init__(self, needed: int, available: int, *, what: str = "this field", **where: Any) -> None:
        self._with_fields(where, needed=needed, available=available, what=what)

    @staticmethod
    def reason_of(*, needed: int, available: int, what: str = "this field") -> str:
        return f"file ends inside {what}: {_count(needed, 'byte')} needed, {available} left"


class BadMagicError(SodParseError):
    """The data does not start with the magic of ``what``: ``actual`` is what is there,
    ``expected`` the magics it may be."""

    expected: tuple[bytes, ...]
    actual: bytes
    what: str

    def __init__(self, expected: tuple[bytes, ...], actual: bytes, *, what: str = "a SOD file", **where: Any) -> None:
        self._with_fields(where, expected=tuple(expected), actual=actual, what=what)

    @staticmethod
    def reason_of(*, expected: tuple[bytes, ...], actual: bytes, what: str = "a SOD file") -> str:
        return f"not {what}: it starts with {actual!r}, expected " + " or ".join(repr(v) for v in expected)


class TrailingBytesError(SodParseError):
    """``count`` bytes after the end of the data (``what``), in a file of ``size`` bytes
    (``offset`` is where they start)."""

    count: int
    size: int
    what: str

    def __init__(self, count: int, size: int, *, what: str = "the SOD data", **where: Any) -> None:
        self._with_fields(where, count=count, size=size, what=what)

    @staticmethod
    def reason_of(*, count: int, size: int, what: str = "the SOD data") -> str:
        return f"{_count(count, 'byte')} after the end of {what} (file is {_count(size, 'byte')})"


class OutOfRangeError(SodError):
    """A value outside what its field allows: ``value``, and ``allowed`` in words.

    The kind of :class:`ParseOutOfRangeError` (a stored value) and :class:`BuildOutOfRangeError`
    (a value to store); catch this one for either."""

    value: Any
    allowed: str
    what: str

    def __init__(self, value: Any, allowed: str, *, what: str = "value", **where: Any) -> None:
        self._with_fields(where, value=value, allowed=allowed, what=what)

    @staticmethod
    def reason_of(*, value: Any, allowed: str, what: str = "value") -> str:
        return f"{what} {value!r} is out of range ({allowed})"


class ParseOutOfRangeError(OutOfRangeError, SodParseError):
    """A stored value the format has no meaning for (an unknown animation channel type, an
    offset past the end of the data)."""


class BuildOutOfRangeError(OutOfRangeError, SodBuildError):
    """A value its field cannot hold (a float beyond float32, a name longer than its field)."""


class UnsupportedVersionError(ParseOutOfRangeError):
    """The file's version is known but not decoded yet (1.0, 1.2), or not known at all.

    ``value`` is the version as a float (``2.2``), ``bits`` its UINT32 bits, ``allowed`` the
    versions the codec reads, ``note`` why a known version is not read (``None`` for an unknown
    one)."""

    bits: int
    note: str | None

    def __init__(self, value: float | str, allowed: str, *, bits: int, note: str | None = None,
                 what: str = "SOD version", **where: Any) -> None:
        self._with_fields(where, value=value, allowed=allowed, bits=bits, note=note, what=what)

    @staticmethod
    def reason_of(*, value: Any, allowed: str, bits: int = 0, note: str | None = None, what: str = "") -> str:
        if note is not None:
            return f"SOD version {value} is not supported yet: {note}"
        return f"unknown SOD version {value:.6g} (float bits 0x{bits:08X}); known versions: {allowed}"


class ArchiveError(SodParseError):
    """An archive whose own structure is wrong: its directory or an entry."""


class DirectoryError(ArchiveError):
    """The chain of directory blocks is broken: ``problem`` says how (a key of
    :data:`PROBLEMS`), ``block`` which block (``None`` for the whole chain), ``at`` the offset
    it names; ``records`` and ``blocks`` the counts the chain must hold; ``size`` a block's
    size and ``end`` the data's (where a block ends past it)."""

    problem: str
    block: int | None
    at: int | None
    records: int | None
    blocks: int | None
    size: int | None
    end: int | None

    PROBLEMS: ClassVar[dict[str, str]] = {
        "short": "the directory ends after {block} blocks: {records:,} records take {blocks}",
        "loop": "the directory block chain loops back to offset {at:,}",
        "past_end": "directory block {block} at offset {at:,} ends past the end of the data "
                    "({size:,} bytes from there, {end:,} in all)",
        "not_empty": "a slot of directory block {block} after the last record is not empty",
        "long": "the directory goes on past the last record (next block at offset {at:,}): "
                "{records:,} records take {blocks} blocks",
        "no_slots": "{at!r} records per directory block: there must be at least 1",
    }

    def __init__(self, problem: str, *, block: int | None = None, at: int | None = None,
                 records: int | None = None, blocks: int | None = None, size: int | None = None,
                 end: int | None = None, **where: Any) -> None:
        self._with_fields(where, problem=problem, block=block, at=at, records=records, blocks=blocks, size=size,
                          end=end)

    @classmethod
    def reason_of(cls, *, problem: str, **fields: Any) -> str:
        return cls.PROBLEMS[problem].format(**fields)


class EntryNameError(ArchiveError):
    """An entry's fixed-size name that is not one safe file name: ``name`` (as read) and
    ``problem`` (what is wrong with it, in words)."""

    name: str
    problem: str

    def __init__(self, name: str, problem: str, **where: Any) -> None:
        self._with_fields(where, name=name, problem=problem)

    @staticmethod
    def reason_of(*, name: str, problem: str) -> str:
        return f"name {name!r} {problem}"
