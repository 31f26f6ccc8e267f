"""The building blocks of one value each: a FLOAT kept bit for bit (:class:`Float32`), the
IDENTIFIER string (:class:`Identifier`), an integer whose known values are an enumeration
(:class:`IntEnumField`, with :class:`StoredAs` where a version shifts the stored value), the
header's magic (:class:`Magic`) and version (:class:`VersionField`), and a case the format
does not define (:class:`Unknown`). Each declares the kind of value it holds where walkers
share a rule for it (``holds``, ``value_kind``; :mod:`sodschema.format.valuekinds`)."""

from __future__ import annotations

import enum
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np
from construct import (
    Adapter,
    Const,
    Construct,
    ConstructError,
    GreedyBytes,
    Int16ul,
    Int32ul,
    Prefixed,
    Select,
    StringEncoded,
    evaluate,
    stream_read,
    stream_write,
)

from ..base import errors
from .blockbase import FieldError
from .valuekinds import Float, Integer, Text
from .versions import supported, version_named, version_of_bits

__all__ = ["Float32", "FLOAT32_MAX", "Identifier", "StoredAs", "IntEnumField", "Unknown", "Magic", "VersionField",
           "VersionError"]


class Float32(Construct):
    """A FLOAT kept as ``numpy.float32``, so that its exact bits (signalling NaNs too) survive.

    Building accepts any real number and rounds it to float32; a value outside the float32
    range is refused rather than turned into infinity.

    >>> Float32().build(1.5).hex()
    '0000c03f'
    >>> Float32().parse(bytes.fromhex("0100c07f")).tobytes().hex()   # a NaN, payload and all
    '0100c07f'
    """

    leaf = True
    same_in_every_version = True
    holds = Float

    def value_kind(self) -> Float:
        return Float(4)

    def _parse(self, stream, context, path):
        return np.frombuffer(stream_read(stream, 4, path), dtype="<f4")[0]

    def _build(self, obj, stream, context, path):
        stream_write(stream, _float32(obj, path).tobytes(), 4, path)
        return obj

    def _sizeof(self, context, path):
        return 4

    def sizeof_value(self, obj, context, path, size_of):
        _float32(obj, path)
        return 4


FLOAT32_MAX = float(np.finfo(np.float32).max)


def _float32(obj, path) -> np.float32:
    if isinstance(obj, np.float32):
        return obj
    if isinstance(obj, (bool, np.bool_)) or not isinstance(obj, (int, float, np.floating, np.integer)):
        raise FieldError(f"expected a float, got {type(obj).__name__}", path=path)
    with np.errstate(over="raise"):
        try:
            return np.float32(obj)
        except (FloatingPointError, OverflowError):
            raise FieldError(kind=errors.OutOfRangeError, what="float", value=obj,
                             allowed=f"the float32 range is ±{FLOAT32_MAX:.8g}", path=path) from None


# --------------------------------------------------------------------------------------------
# IDENTIFIER


class Identifier(StringEncoded):
    r"""IDENTIFIER: a UINT16 byte length and that many bytes, no terminating NUL.

    The null identifier ``00 00`` is the empty string. Text is mapped byte for byte to
    characters U+0000 to U+00FF (latin-1), so names with any byte values round-trip.

    >>> Identifier().build("hull").hex()
    '040068756c6c'
    >>> Identifier().parse(b"\x00\x00")                  # the null identifier
    ''
    >>> Identifier().max_length
    65535
    """

    leaf = True
    same_in_every_version = True
    holds = Text

    def __init__(self, length: Construct = Int16ul, encoding: str = "latin-1") -> None:
        super().__init__(Prefixed(length, GreedyBytes), encoding)
        self.length_field = length
        """The integer field that holds the byte length (UINT16)."""
        self.max_length = (1 << (8 * length.sizeof())) - 1
        """The longest identifier in bytes: what the length field can hold (65,535)."""

    def value_kind(self) -> Text:
        """Text stored with its own length: a little-endian unsigned integer before it."""
        return Text(self.encoding, None, self.max_length, Integer(self.length_field.sizeof()))

    def _encode(self, obj, context, path):
        if not isinstance(obj, str):
            raise FieldError(f"expected a str, got {type(obj).__name__}", path=path)
        try:
            data = obj.encode(self.encoding)
        except UnicodeEncodeError as exc:
            raise FieldError(
                f"character {obj[exc.start]!r} in {obj!r} cannot be stored: identifiers are 8-bit "
                "(one byte per character, U+0000 to U+00FF)",
                path=path,
            ) from None
        if len(data) > self.max_length:
            raise FieldError(kind=errors.OutOfRangeError, what="identifier length", value=len(data),
                             allowed=f"at most {self.max_length:,} bytes", path=path)
        return data

    def _decode(self, obj, context, path):
        return obj.decode(self.encoding)

    def sizeof_value(self, obj, context, path, size_of):
        return self.length_field.sizeof() + len(self._encode(obj, context, path))


# --------------------------------------------------------------------------------------------
# enumerations


@dataclass(frozen=True)
class StoredAs:
    """A meaning that depends on the version: in ``versions`` an enumeration field stores its
    member's value plus ``plus`` (the stored value itself is what the model keeps).

    >>> import enum
    >>> from construct import Int8ul
    >>> from sodschema.format.versions import until
    >>> class Model(enum.IntEnum):
    ...     CONSTANT = 0
    ...     LAMBERT = 1
    >>> byte = IntEnumField(Int8ul, Model, stored=(StoredAs(until("1.4"), 1),))
    >>> byte.meaning(2, "1.4"), byte.meaning(1, "1.8"), byte.stored_value(Model.LAMBERT, "1.4")
    (<Model.LAMBERT: 1>, <Model.LAMBERT: 1>, 2)
    """

    versions: Any
    """The :class:`~sodschema.format.versions.VersionSet` where the stored value is shifted."""
    plus: int
    evidence: str = ""
    """Why, and how sure (a reference section)."""


class IntEnumField(Adapter):
    r"""An integer field whose known values are an ``IntEnum``; unknown values stay plain ints.

    ``stored`` says where the stored value means another member than its own number
    (:class:`StoredAs`): :meth:`meaning` and :meth:`stored_values` read it, so every tool that
    asks what a stored value means, per version, gets one answer.

    >>> import enum
    >>> from construct import Int16ul
    >>> class Kind(enum.IntEnum):
    ...     NULL = 0
    ...     MESH = 1
    >>> kind = IntEnumField(Int16ul, Kind)
    >>> kind.parse(b"\x01\x00"), kind.parse(b"\x07\x00")      # an unknown value stays an int
    (<Kind.MESH: 1>, 7)
    >>> kind.build(Kind.MESH)
    b'\x01\x00'
    """

    parts = ("subcon",)

    def __init__(self, subcon, enum_type: type[enum.IntEnum], stored: tuple[StoredAs, ...] = ()) -> None:
        super().__init__(subcon)
        self.enum_type = enum_type
        self.stored = stored
        self.members = {int(m): m for m in enum_type}
        """The known values: int -> enum member."""

    def _decode(self, obj, context, path):
        return self.members.get(obj, obj)

    def _encode(self, obj, context, path):
        if isinstance(obj, (bool, np.bool_)) or not isinstance(obj, (int, np.integer)):
            raise FieldError(f"expected an int or {self.enum_type.__name__}, got {type(obj).__name__}", path=path)
        return int(obj)

    def sizeof_value(self, obj, context, path, size_of):
        return size_of(self.subcon, self._encode(obj, context, path), context, path)

    def shift(self, version: str) -> int:
        """What the stored value adds to the member's value in ``version``."""
        return sum(s.plus for s in self.stored if version in s.versions.names)

    def meaning(self, stored: Any, version: str) -> enum.IntEnum | None:
        """The member a stored value means in a file of ``version``; ``None`` if none."""
        return self.members.get(int(stored) - self.shift(version))

    def stored_value(self, member: enum.IntEnum, version: str) -> Any:
        """What the field stores for ``member`` in ``version`` (the inverse of :meth:`meaning`),
        as a parse gives it: the member of the stored number where there is one, else the int."""
        stored = int(member) + self.shift(version)
        return self.members.get(stored, stored)

    def stored_values(self, version: str) -> tuple[int, ...]:
        """The stored values that mean a member in ``version``, in the order of the members."""
        shift = self.shift(version)
        return tuple(int(m) + shift for m in self.enum_type)


# --------------------------------------------------------------------------------------------
# a case the format does not define


class Unknown(Construct):
    """A case the format does not define (an unknown channel type): refused with a reason.

    >>> try:
    ...     Unknown("unknown animation channel type").parse(b"")
    ... except FieldError as exc:
    ...     print(str(exc).splitlines()[-1])
    unknown animation channel type
    """

    leaf = True
    same_in_every_version = True

    def __init__(self, what: str, *, value: Any = None, named: str = "", allowed: str = "") -> None:
        super().__init__()
        self.what = what
        self.value = value
        """An expression of the value that chose this case (the channel type), if any: the
        error is then a value out of range, of the field ``named``, with that value and
        ``allowed`` (the values the format defines, in words)."""
        self.named = named
        self.allowed = allowed

    def _refuse(self, context, path):
        if self.value is None:
            raise FieldError(self.what, path=path)
        raise FieldError(kind=errors.OutOfRangeError, what=self.named, value=int(evaluate(self.value, context)),
                         allowed=self.allowed, path=path)

    def _parse(self, stream, context, path):
        self._refuse(context, path)

    def _build(self, obj, stream, context, path):
        self._refuse(context, path)

    def sizeof_value(self, obj, context, path, size_of):
        self._refuse(context, path)


# --------------------------------------------------------------------------------------------
# the header's two fields


class Magic(Adapter):
    """One of several constant byte strings (``Select`` of ``Const``), as a str.

    >>> magic = Magic((b"Storm3D_SW", b"StarTrekDB"))
    >>> magic.parse(b"StarTrekDB"), magic.build("Storm3D_SW")
    ('StarTrekDB', b'Storm3D_SW')
    """

    leaf = True
    same_in_every_version = True

    def __init__(self, values: tuple[bytes, ...], what: str = "a SOD file") -> None:
        super().__init__(Select(*(Const(v) for v in values)))
        self.values = values
        self.length = len(values[0])
        self.what = what
        """What a file with this magic is, for the error of one without it."""

    def _parse(self, stream, context, path):
        start = stream.tell()
        try:
            return self._decode(self.subcon._parsereport(stream, context, path), context, path)
        except ConstructError:
            stream.seek(start)
            head = stream.read(self.length)
            raise FieldError(kind=errors.BadMagicError, expected=self.values, actual=head, what=self.what,
                             path=path) from None

    def _decode(self, obj, context, path):
        return obj.decode("latin-1")

    def _encode(self, obj, context, path):
        data = obj.encode("latin-1") if isinstance(obj, str) else obj
        if data not in self.values:
            raise FieldError(f"magic must be one of {[v.decode() for v in self.values]}, got {obj!r}", path=path)
        return data

    def sizeof_value(self, obj, context, path, size_of):
        self._encode(obj, context, path)  # refuses what build refuses
        return self.length


class VersionField(Adapter):
    """The version FLOAT, decided by its exact UINT32 bits through the version table.

    Parses to the version's name (``"1.8"``); build takes the name back to its bits.

    >>> VersionField().parse(bytes.fromhex("6666e63f"))
    '1.8'
    >>> VersionField().build("1.93").hex()
    '3d0af73f'
    """

    leaf = True
    same_in_every_version = True

    def __init__(self) -> None:
        super().__init__(Int32ul)

    def _decode(self, obj, context, path):
        version = version_of_bits(obj)
        if version is None:
            value = struct.unpack("<f", struct.pack("<I", obj))[0]
            raise VersionError(kind=errors.UnsupportedVersionError, value=value, bits=obj,
                               allowed=", ".join(supported()), path=path)
        if not version.supported:
            raise VersionError(kind=errors.UnsupportedVersionError, value=version.name, bits=obj,
                               allowed=", ".join(supported()), note=version.note, path=path)
        return version.name

    def _encode(self, obj, context, path):
        try:
            version = version_named(obj)
        except (KeyError, TypeError):
            raise FieldError(f"unknown version {obj!r}; versions: {', '.join(supported())}", path=path) from None
        if not version.supported:
            raise FieldError(f"version {version.name} cannot be written: {version.note}", path=path)
        return version.bits

    def sizeof_value(self, obj, context, path, size_of):
        return size_of(self.subcon, self._encode(obj, context, path), context, path)


class VersionError(FieldError):
    """A version that is not in the table, or not supported."""
