"""The building blocks of the schema: SOD's primitive types as construct classes.

Each class here is a construct ``Construct`` or ``Adapter`` that parses and builds one kind
of value the format holds: the IDENTIFIER string, a float32 that keeps its exact bits, bulk
numpy arrays of floats or indices, counted lists whose error paths carry the index, fields
that exist only in some versions or node types or whose type changes with the version, and
the header's magic and version. What a record does with its values (its dataclass, defaults,
coercion, fitting to a version) is :mod:`sodschema.format.records`; the blocks of the game's
``.zfs`` archives are :mod:`sodschema.format.archiveblocks`.

They raise :class:`FieldError` (a construct error carrying the field path) and nothing else;
the codec turns that into :class:`~sodschema.base.errors.SodError` with the byte offset: into
the error's own kind (``TruncatedError``, ``BadMagicError`` ...) where the block names one.

Every class answers ``sizeof_value(obj, context, path, size_of)``: its size given the value
it would build, which the codec's size walk calls. Each also declares what kind of block it
is (``leaf``, ``same_in_every_version``, ``fast``, ``parts``, ``holds`` and ``value_kind``; see
:class:`sodschema.format.walk.Block`): every walker takes its rule for the block from that
where it has none of its own.
"""

from __future__ import annotations

import enum
import io
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..base import errors
from ..base.words import count as plural
from .valuekinds import Float, Integer, Text
from .versions import VersionSet, every_version, supported, version_named, version_of_bits
from construct.expr import ExprMixin
from construct import (
    Adapter,
    Const,
    Construct,
    ConstructError,
    GreedyBytes,
    Int16ul,
    Int32ul,
    ListContainer,
    Prefixed,
    Rebuild,
    Renamed,
    Select,
    StringEncoded,
    Subconstruct,
    evaluate,
    stream_read,
    stream_write,
)

__all__ = [
    "FieldError",
    "ArraySpec",
    "VEC2",
    "VEC3",
    "COLOUR",
    "MATRIX34",
    "MATRIX44",
    "FACE",
    "CORNER",
    "INDEX",
    "SCALAR",
    "BulkArray",
    "Float32",
    "Identifier",
    "IntEnumField",
    "StoredAs",
    "Items",
    "Guard",
    "ByVersion",
    "LenOf",
    "OptIn",
    "Count",
    "Unknown",
    "Magic",
    "VersionField",
    "VersionError",
    "Wrapped",
    "look_through",
    "bytes_left",
]


class FieldError(ConstructError):
    """A value that cannot be parsed or built, raised with the construct path of its field.

    ``kind`` is the :class:`~sodschema.base.errors.SodError` class the codec raises for it and
    ``fields`` that class's fields (the message is made from them, by the kind); without a
    kind, the codec raises the plain parse or build error with ``message``.

    >>> error = FieldError(kind=errors.TruncatedError, needed=4, available=1, path="(parsing) -> x")
    >>> error.kind.__name__, error.fields["needed"], error.message
    ('TruncatedError', 4, 'file ends inside this field: 4 bytes needed, 1 left')
    """

    def __init__(self, message: str = "", path: str | None = None, *,
                 kind: type[errors.SodError] | None = None, **fields: Any) -> None:
        if kind is not None and not message:
            message = kind.reason_of(**fields)  # type: ignore[attr-defined]
        super().__init__(message, path=path)
        self.message = message
        self.kind = kind
        self.fields = fields

    def at(self, path: str) -> "FieldError":
        """The same error, of the same kind, at ``path``."""
        return type(self)(self.message, path=path, kind=self.kind, **self.fields)


# --------------------------------------------------------------------------------------------
# bulk numpy arrays


@dataclass(frozen=True)
class ArraySpec:
    """The element type of a bulk array: a little-endian dtype and the shape of one item.

    >>> VEC3.item_size, FACE.item_shape, FACE.dtype.str
    (12, (3, 2), '<u2')
    >>> VEC2.coerce([[0, 1], [1, 0]]).dtype.str
    '<f4'
    """

    name: str
    """The format's name for one item: VECTOR3, FACE, MATRIX34 ..."""
    dtype: np.dtype
    item_shape: tuple[int, ...]
    parts: tuple[str, ...] = ()
    """Words for the axes of one item, outermost first (a FACE's three corners)."""

    @property
    def item_size(self) -> int:
        return int(self.dtype.itemsize * int(np.prod(self.item_shape, dtype=np.int64)))

    def coerce(self, value: Any, *, count: int | None = None) -> Any:
        """Turn a nested sequence into an array of this spec; keep an ndarray as it is.

        An ndarray is left alone so that its dtype and shape are checked, not silently
        converted, when it is built. ``count`` is the item count of a fixed-size value.
        """
        if isinstance(value, np.ndarray) or value is None:
            return value
        try:
            arr = np.array(value, dtype=self.dtype)
        except (TypeError, ValueError, OverflowError) as exc:
            raise ValueError(f"cannot make {self.name} items of {self.dtype} from {value!r}: {exc}") from None
        if arr.size == 0 and count is None:
            arr = arr.reshape((0, *self.item_shape))
        return arr

    def check(self, obj: Any, count: int | None, path: str) -> np.ndarray:
        """Validate an array to be built; ``count`` None means one item with no leading axis."""
        if not isinstance(obj, np.ndarray):
            raise FieldError(
                f"expected a numpy array of {self.name} ({self.dtype.str}), got {type(obj).__name__}",
                path=path,
            )
        shape = self.item_shape if count is None else (count, *self.item_shape)
        if obj.dtype != self.dtype:
            raise FieldError(
                f"expected dtype {self.dtype.str} ({self.dtype.name}), got {obj.dtype.str}: "
                f"convert it with .astype({self.dtype.str!r}) if that is what you mean",
                path=path,
            )
        if obj.shape != shape:
            want = ("n", *self.item_shape) if count is not None else self.item_shape
            raise FieldError(f"expected shape {_shape(want)}, got {_shape(obj.shape)}", path=path)
        return obj


def _shape(shape: tuple) -> str:
    return "(" + ", ".join(str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"


VEC2 = ArraySpec("VECTOR2", np.dtype("<f4"), (2,))
VEC3 = ArraySpec("VECTOR3", np.dtype("<f4"), (3,))
COLOUR = ArraySpec("COLOUR", np.dtype("<f4"), (3,))
MATRIX34 = ArraySpec("MATRIX34", np.dtype("<f4"), (4, 3))
MATRIX44 = ArraySpec("MATRIX44", np.dtype("<f4"), (4, 4))
FACE = ArraySpec("FACE", np.dtype("<u2"), (3, 2), ("corner",))
CORNER = ArraySpec("CORNER", np.dtype("<u2"), (2,))
INDEX = ArraySpec("UINT16", np.dtype("<u2"), ())
SCALAR = ArraySpec("FLOAT", np.dtype("<f4"), ())


def _read_array(stream, spec: ArraySpec, shape: tuple[int, ...], path: str) -> np.ndarray:
    want = spec.dtype.itemsize * int(np.prod(shape, dtype=np.int64))
    if want == 0:
        return np.empty(shape, dtype=spec.dtype)
    left = bytes_left(stream)
    if left is not None and left < want:
        # a count says more than the rest of the data holds: refuse before allocating. Reading
        # what is left puts the failure at this array's first byte, where the codec reports it.
        stream.read(left)
        raise FieldError(kind=errors.TruncatedError, needed=want, available=left, what=f"{spec.name} data", path=path)
    arr = np.empty(shape, dtype=spec.dtype)
    readinto = getattr(stream, "readinto", None)
    if readinto is not None:
        got = readinto(arr.reshape(-1).view(np.uint8).data)
        if got != want:
            raise FieldError(kind=errors.TruncatedError, needed=want, available=got, what=f"{spec.name} data",
                             path=path)
        return arr
    data = stream_read(stream, want, path)
    return np.frombuffer(data, dtype=spec.dtype).reshape(shape).copy()


def bytes_left(stream) -> int | None:
    """Bytes from the position to the end of a seekable stream; ``None`` if it cannot tell."""
    try:
        here = stream.tell()
        end = stream.seek(0, io.SEEK_END)
        stream.seek(here)
    except (AttributeError, OSError, ValueError):
        return None
    return end - here


class BulkArray(Construct):
    """``count`` items of one ``ArraySpec``, decoded and encoded in one step as a numpy array.

    With ``count=None`` the field is a single fixed-shape item (a MATRIX34, a COLOUR) with
    no leading axis. Float bits, NaN payloads included, pass through untouched.

    >>> from construct import Int16ul, Struct, this
    >>> points = Struct("count" / Int16ul, "xyz" / BulkArray(VEC3, this.count))
    >>> got = points.parse(bytes.fromhex("0100") + bytes(12))
    >>> got.xyz.shape, got.xyz.dtype.str
    ((1, 3), '<f4')
    >>> BulkArray(COLOUR).build(np.array([1.0, 0.5, 0.0], "<f4")).hex()
    '0000803f0000003f00000000'
    """

    leaf = True
    same_in_every_version = True

    def __init__(self, spec: ArraySpec, count: Any = None) -> None:
        super().__init__()
        self.spec = spec
        self.count = count

    def _shape(self, context) -> tuple[int, ...]:
        if self.count is None:
            return self.spec.item_shape
        return (int(evaluate(self.count, context)), *self.spec.item_shape)

    def _parse(self, stream, context, path):
        return _read_array(stream, self.spec, self._shape(context), path)

    def _build(self, obj, stream, context, path):
        count = None if self.count is None else evaluate(self.count, context)
        arr = self.spec.check(obj, count, path)
        stream_write(stream, arr.tobytes(), arr.nbytes, path)
        return obj

    def _sizeof(self, context, path):
        if self.count is None:
            return self.spec.item_size
        return super()._sizeof(context, path)

    def sizeof_value(self, obj, context, path, size_of):
        # the count field is derived from this array, so its length is the count
        count = None
        if self.count is not None:
            count = obj.shape[0] if isinstance(obj, np.ndarray) and obj.ndim else -1
        return self.spec.check(obj, count, path).nbytes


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
# counted lists and conditional fields


class Items(Subconstruct):
    r"""``count`` records one after another; a record's error path carries its index.

    A hostile count cannot make it loop or allocate beyond the data: nothing is reserved up
    front, and every record of the schema reads at least one byte, so the loop meets the end
    of the data after at most as many records as there are bytes left (the hostile-input
    tests check this for every counted list).

    >>> from construct import Int8ul, Struct, this
    >>> listed = Struct("n" / Int8ul, "entries" / Items(this.n, Struct("a" / Int8ul)))
    >>> [entry.a for entry in listed.parse(b"\x02\x05\x06").entries]
    [5, 6]
    """

    parts = ("subcon",)

    def __init__(self, count: Any, subcon) -> None:
        super().__init__(subcon)
        self.count = count

    def _parse(self, stream, context, path):
        count = evaluate(self.count, context)
        items = ListContainer()
        sub = self.subcon
        for i in range(count):
            context._index = i
            items.append(sub._parsereport(stream, context, f"{path}[{i}]"))
        return items

    def _build(self, obj, stream, context, path):
        count = evaluate(self.count, context)
        if not isinstance(obj, (list, tuple)):
            raise FieldError(f"expected a list, got {type(obj).__name__}", path=path)
        if len(obj) != count:
            raise FieldError(f"count {count} does not match {plural(len(obj), 'item')}", path=path)
        sub = self.subcon
        for i, item in enumerate(obj):
            context._index = i
            sub._build(item, stream, context, f"{path}[{i}]")
        return obj

    def _sizeof(self, context, path):
        return evaluate(self.count, context) * self.subcon._sizeof(context, path)

    def sizeof_value(self, obj, context, path, size_of):
        if not isinstance(obj, (list, tuple)):
            raise FieldError(f"expected a list, got {type(obj).__name__}", path=path)
        sub = self.subcon
        total = 0
        for i, item in enumerate(obj):
            context._index = i
            total += size_of(sub, item, context, f"{path}[{i}]")
        return total


class LenOf(ExprMixin):
    """The number of items in field ``name`` of the record being built: what a count counts.

    A construct expression (so compilable); documentation reads ``name``.

    >>> LenOf("names")({"names": ["a", "b"]}), LenOf("names")
    (2, len(this['names']))
    """

    def __init__(self, name: str) -> None:
        self.name = name

    def __call__(self, context, *args):
        value = context[self.name]
        try:
            return len(value)
        except TypeError:
            if value is None:
                raise FieldError("a value is required here (a list or array)") from None
            raise FieldError(f"expected a list or array, got {type(value).__name__}") from None

    def __repr__(self) -> str:
        return f"len(this[{self.name!r}])"


class OptIn(ExprMixin):
    """The condition of a field that exists only when the caller asks for it.

    Parsing: true when the parse was given the option ``option=value`` (passed to construct's
    ``parse_stream`` as a context keyword). Building and sizing: true when the record holds a
    value (not ``None``) for ``name``. A construct expression, like ``LenOf``.

    >>> from construct import GreedyBytes, Struct
    >>> tail = Struct("rest" / Guard(OptIn("trailing", "keep", "rest"), GreedyBytes, "unless asked for"))
    >>> tail.parse(b"xy").rest is None, tail.parse(b"xy", trailing="keep").rest
    (True, b'xy')
    """

    def __init__(self, option: str, value: Any, name: str) -> None:
        self.option = option
        self.value = value
        self.name = name

    def __call__(self, context, *args):
        if context.get("_parsing"):
            params = context.get("_params")
            return params is not None and params.get(self.option) == self.value
        return context.get(self.name) is not None

    def __repr__(self) -> str:
        return f"parse option {self.option}={self.value!r}"


class Count(Rebuild):
    """A count rebuilt from the length of the field it counts (``of``); never set by a user.

    An uncountable value is reported at the counted field's path, not the count's.

    >>> from construct import Int16ul, Struct, this
    >>> names = Struct("count" / Count(Int16ul, "names"), "names" / Items(this.count, Identifier()))
    >>> names.build({"names": ["a", "bc"]}).hex()                  # the count is written for you
    '020001006102006263'
    >>> Count(Int16ul, "names").largest
    65535
    """

    parts = ("subcon",)
    same_in_every_version = True

    def __init__(self, subcon, of: str) -> None:
        super().__init__(subcon, LenOf(of))
        self.of = of

    @property
    def largest(self) -> int:
        """The largest count the count's integer holds (65,535 for a UINT16)."""
        return (1 << (8 * self.subcon.sizeof())) - 1

    def _value(self, context, path):
        try:
            return evaluate(self.func, context)
        except FieldError as exc:
            raise exc.at(f"{_parent_path(path)} -> {self.of}") from None

    def _build(self, obj, stream, context, path):
        return self.subcon._build(self._value(context, path), stream, context, path)

    def sizeof_value(self, obj, context, path, size_of):
        return size_of(self.subcon, self._value(context, path), context, path)


def _last(path: str) -> str:
    return path.rsplit(" -> ", 1)[-1]


def _parent_path(path: str) -> str:
    """The path of the record holding the field at ``path`` (drops the field's own names)."""
    name = _last(path)
    while path.endswith(" -> " + name):
        path = path[: -len(" -> " + name)]
    return path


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


class Guard(Subconstruct):
    r"""A field that exists only when ``condition`` holds (a version set, a node type).

    Parsing gives ``None`` where the field is absent. Building refuses a value where the field
    cannot exist and a missing value where it must, instead of silently dropping or inventing
    bytes. ``condition`` is a construct expression, so the schema stays compilable.

    >>> from construct import Int8ul, Struct, this
    >>> rec = Struct("kind" / Int8ul, "size" / Guard(this.kind == 1, Int8ul, "where kind is not 1"))
    >>> rec.parse(b"\x01\x07").size, rec.parse(b"\x00").size
    (7, None)
    >>> try:
    ...     rec.build({"kind": 0, "size": 7})
    ... except FieldError as exc:
    ...     print(str(exc).splitlines()[-1])
    this field does not exist where kind is not 1 (this record); set it to None
    """

    parts = ("subcon",)

    flagbuildnone = True

    def __init__(self, condition: Any, subcon, absent: str) -> None:
        super().__init__(subcon)
        self.condition = condition
        self.absent = absent
        """Words for where the field does not exist: ``"before 1.9"``, ``"in non-mesh nodes"``."""
        self.derived = isinstance(look_through(subcon).inner, Rebuild)
        self.nested = bool(look_through(subcon).guards)
        """A guard around another guard: where this one holds, the inner one decides whether a
        value is required."""

    def _parse(self, stream, context, path):
        if evaluate(self.condition, context):
            return self.subcon._parsereport(stream, context, path)
        return None

    def _check(self, obj, context, path) -> bool:
        present = bool(evaluate(self.condition, context))
        if self.derived:
            return present
        if present and obj is None and not self.nested:
            raise FieldError(f"a value is required here ({self._where(context)})", path=path)
        if not present and obj is not None:
            raise FieldError(
                f"this field does not exist {self.absent} ({self._where(context)}); set it to None",
                path=path,
            )
        return present

    def _where(self, context) -> str:
        root = context.get("_root") or context
        version = root.get("version") if hasattr(root, "get") else None
        return f"version {version}" if version is not None else "this record"

    def _build(self, obj, stream, context, path):
        if self._check(obj, context, path):
            return self.subcon._build(obj, stream, context, path)
        return None

    def _sizeof(self, context, path):
        return self.subcon._sizeof(context, path) if evaluate(self.condition, context) else 0

    def sizeof_value(self, obj, context, path, size_of):
        if self._check(obj, context, path):
            return size_of(self.subcon, obj, context, path)
        return 0


class ByVersion(Construct):
    r"""A field whose type (or record) changes with the version: ``default``, except in the
    versions of a case ``(version_set, construct)``. ::

        "vertex_count" / Count(ByVersion(Int16ul, (since("1.94"), Int32ul)), "vertices")

    Each version has exactly one alternative (the case sets may not overlap). The version is
    the one the header put in the root context, as for a version ``Guard``; the schema's
    tools decide it per version (:func:`sodschema.format.walk.resolve`).

    >>> from construct import Int16ul, Int32ul
    >>> from sodschema.format.versions import since
    >>> count = ByVersion(Int16ul, (since("1.93"), Int32ul))
    >>> count.choice("1.8") is Int16ul, count.choice("1.93") is Int32ul
    (True, True)
    >>> count.parse(b"\x05\x00\x00\x00", version="1.93"), count.build(5, version="1.8")
    (5, b'\x05\x00')
    """

    def __init__(self, default, *cases: tuple[Any, Any]) -> None:
        super().__init__()
        seen: set[str] = set()
        for versions, _ in cases:
            if not isinstance(versions, VersionSet):
                raise TypeError(f"a ByVersion case needs a version set, not {versions!r}")
            if seen & versions.names:
                raise ValueError(f"ByVersion cases overlap in {sorted(seen & versions.names)}")
            seen |= versions.names
        self.default = default
        self.cases = tuple(cases)
        self.flagbuildnone = all(c.flagbuildnone for c in self.alternatives())

    def alternatives(self) -> list:
        """Every construct this field can be, the default first."""
        return [self.default, *(con for _, con in self.cases)]

    def by_versions(self) -> list[tuple[VersionSet, Any]]:
        """Each alternative with the versions that have it, the default first."""
        taken = set().union(*(versions.names for versions, _ in self.cases))
        rest = VersionSet(v for v in every_version().names if v not in taken)
        return [(rest, self.default), *self.cases]

    def choice(self, version: str):
        """The construct of this field in ``version``."""
        for versions, con in self.cases:
            if version in versions.names:
                return con
        return self.default

    def chosen(self, context):
        """The construct of this field in the version of ``context`` (its root's ``version``)."""
        root = context.get("_root") or context
        return self.choice(root.get("version"))

    def _parse(self, stream, context, path):
        return self.chosen(context)._parsereport(stream, context, path)

    def _build(self, obj, stream, context, path):
        return self.chosen(context)._build(obj, stream, context, path)

    def _sizeof(self, context, path):
        return self.chosen(context)._sizeof(context, path)

    def sizeof_value(self, obj, context, path, size_of):
        return size_of(self.chosen(context), obj, context, path)


# --------------------------------------------------------------------------------------------
# a field seen through its wrappers


@dataclass(frozen=True)
class Wrapped:
    """A field's construct seen through its wrappers (see :func:`look_through`)."""

    inner: Any
    """The construct under every ``Renamed`` (a ``Hinted`` is one) and ``Guard``."""
    guards: tuple[Guard, ...]
    """The guards on the way down, outermost first: the field exists where all of them hold."""
    hints: tuple[Any, ...]
    """The hints (:class:`~sodschema.format.hints.Hint`) on the way down, outermost first."""
    unnamed: Any
    """The construct under the names and hints only, above the first guard: what the field is
    before its conditions are looked through (``inner`` where it has no guard)."""


def look_through(con: Any) -> Wrapped:
    """The one way to look through a field's wrappers: its name and description (``Renamed``),
    its hints (``Hinted``, a nameless ``Renamed``) and its conditions (``Guard``).

    >>> from construct import Int16ul
    >>> from sodschema.format.versions import since
    >>> seen = look_through("extra" / Guard(since("1.9"), Int16ul, "before 1.9"))
    >>> seen.inner is Int16ul, len(seen.guards), seen.hints
    (True, 1, ())
    """
    guards: list[Guard] = []
    hints: list[Any] = []
    unnamed = None
    while isinstance(con, (Renamed, Guard)):
        if isinstance(con, Guard):
            if unnamed is None:
                unnamed = con
            guards.append(con)
        else:
            hint = con.__dict__.get("hint")  # a Hinted's (sodschema.format.hints, a layer up)
            if hint is not None:
                hints.append(hint)
        con = con.subcon
    return Wrapped(con, tuple(guards), tuple(hints), con if unnamed is None else unnamed)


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
