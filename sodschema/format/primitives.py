"""The building blocks of the schema: SOD's primitive types as construct classes.

Each class here is a construct ``Construct`` or ``Adapter`` that parses and builds one kind
of value the format holds: the IDENTIFIER string, a float32 that keeps its exact bits, bulk
numpy arrays of floats or indices, counted lists whose error paths carry the index, fields
that exist only in some versions or node types, and records that become dataclasses.

They raise :class:`FieldError` (a construct error carrying the field path) and nothing else;
the codec turns that into :class:`~sodschema.base.errors.SodError` with the byte offset.

Every class that holds variable-size data also answers ``sizeof_value(obj, context, path,
size_of)``: its size given the value it would build, which the codec's size walker calls.
"""

from __future__ import annotations

import dataclasses
import enum
import io
import struct
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from . import versions as _table
from .versions import SUPPORTED, VersionSet, version_named, version_of_bits
from construct.expr import ExprMixin
from construct import (
    Container,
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
    Struct,
    Subconstruct,
    Switch,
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
    "FixedText",
    "Ciphered",
    "At",
    "Placed",
    "Directory",
    "VersionField",
    "VersionError",
    "Record",
    "public_fields",
    "DEFAULT",
    "same_value",
    "declared_default",
    "make_default",
    "version_offset",
]


class FieldError(ConstructError):
    """A value that cannot be parsed or built, raised with the construct path of its field."""


# --------------------------------------------------------------------------------------------
# bulk numpy arrays


@dataclass(frozen=True)
class ArraySpec:
    """The element type of a bulk array: a little-endian dtype and the shape of one item."""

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
    left = _bytes_left(stream)
    if left is not None and left < want:
        # a count says more than the rest of the data holds: refuse before allocating. Reading
        # what is left puts the failure at this array's first byte, where the codec reports it.
        stream.read(left)
        raise FieldError(f"file ends inside {spec.name} data: {want} bytes needed, {left} left", path=path)
    arr = np.empty(shape, dtype=spec.dtype)
    readinto = getattr(stream, "readinto", None)
    if readinto is not None:
        got = readinto(arr.reshape(-1).view(np.uint8).data)
        if got != want:
            raise FieldError(f"file ends inside {spec.name} data: {want} bytes needed, {got} left", path=path)
        return arr
    data = stream_read(stream, want, path)
    return np.frombuffer(data, dtype=spec.dtype).reshape(shape).copy()


def _bytes_left(stream) -> int | None:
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
    """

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
    """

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


def _float32(obj, path) -> np.float32:
    if isinstance(obj, np.float32):
        return obj
    if isinstance(obj, (bool, np.bool_)) or not isinstance(obj, (int, float, np.floating, np.integer)):
        raise FieldError(f"expected a float, got {type(obj).__name__}", path=path)
    with np.errstate(over="raise"):
        try:
            return np.float32(obj)
        except (FloatingPointError, OverflowError):
            raise FieldError(f"{obj!r} is outside the float32 range", path=path) from None


# --------------------------------------------------------------------------------------------
# IDENTIFIER


class Identifier(StringEncoded):
    """IDENTIFIER: a UINT16 byte length and that many bytes, no terminating NUL.

    The null identifier ``00 00`` is the empty string. Text is mapped byte for byte to
    characters U+0000 to U+00FF (latin-1), so names with any byte values round-trip.
    """

    def __init__(self, length: Construct = Int16ul, encoding: str = "latin-1") -> None:
        super().__init__(Prefixed(length, GreedyBytes), encoding)
        self.length_field = length
        """The integer field that holds the byte length (UINT16)."""
        self.max_length = (1 << (8 * length.sizeof())) - 1
        """The longest identifier in bytes: what the length field can hold (65,535)."""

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
            raise FieldError(f"identifier of {len(data)} bytes is longer than {self.max_length:,} bytes", path=path)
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
    member's value plus ``plus`` (the stored value itself is what the model keeps)."""

    versions: Any
    """The :class:`~sodschema.format.versions.VersionSet` where the stored value is shifted."""
    plus: int
    evidence: str = ""
    """Why, and how sure (a reference section)."""


class IntEnumField(Adapter):
    """An integer field whose known values are an ``IntEnum``; unknown values stay plain ints.

    ``stored`` says where the stored value means another member than its own number
    (:class:`StoredAs`): :meth:`meaning` and :meth:`stored_values` read it, so every tool that
    asks what a stored value means, per version, gets one answer.
    """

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
    """``count`` records one after another; a record's error path carries its index.

    A hostile count cannot make it loop or allocate beyond the data: nothing is reserved up
    front, and every record of the schema reads at least one byte, so the loop meets the end
    of the data after at most as many records as there are bytes left (the hostile-input
    tests check this for every counted list).
    """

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
            raise FieldError(f"count {count} does not match {len(obj)} items", path=path)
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
    """

    def __init__(self, subcon, of: str) -> None:
        super().__init__(subcon, LenOf(of))
        self.of = of

    def _value(self, context, path):
        try:
            return evaluate(self.func, context)
        except FieldError as exc:
            raise FieldError(str(exc), path=f"{_parent_path(path)} -> {self.of}") from None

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
    """A case the format does not define (an unknown channel type): refused with a reason."""

    def __init__(self, what: str) -> None:
        super().__init__()
        self.what = what

    def _parse(self, stream, context, path):
        raise FieldError(self.what, path=path)

    def _build(self, obj, stream, context, path):
        raise FieldError(self.what, path=path)

    def sizeof_value(self, obj, context, path, size_of):
        raise FieldError(self.what, path=path)


class Guard(Subconstruct):
    """A field that exists only when ``condition`` holds (a version set, a node type).

    Parsing gives ``None`` where the field is absent. Building refuses a value where the field
    cannot exist and a missing value where it must, instead of silently dropping or inventing
    bytes. ``condition`` is a construct expression, so the schema stays compilable.
    """

    flagbuildnone = True

    def __init__(self, condition: Any, subcon, absent: str) -> None:
        super().__init__(subcon)
        self.condition = condition
        self.absent = absent
        """Words for where the field does not exist: ``"before 1.9"``, ``"in non-mesh nodes"``."""
        self.derived = isinstance(_unwrap(subcon), Rebuild)
        inner = subcon
        while isinstance(inner, Renamed):
            inner = inner.subcon
        self.nested = isinstance(inner, Guard)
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
    """A field whose type (or record) changes with the version: ``default``, except in the
    versions of a case ``(version_set, construct)``. ::

        "vertex_count" / Count(ByVersion(Int16ul, (since("1.94"), Int32ul)), "vertices")

    Each version has exactly one alternative (the case sets may not overlap). The version is
    the one the header put in the root context, as for a version ``Guard``; the schema's
    tools decide it per version (:func:`sodschema.format.walk.resolve`).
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
        rest = VersionSet(v.name for v in _table.VERSIONS if v.name not in taken)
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
# records


def public_fields(struct: Struct) -> list[str]:
    """The fields of a struct that a user sets: named, and not derived by ``Rebuild``."""
    names = []
    for sc in struct.subcons:
        if sc.name and not sc.name.startswith("_") and not isinstance(_unwrap(sc), Rebuild):
            names.append(sc.name)
    return names


def _unwrap(con):
    while isinstance(con, (Renamed, Guard)):
        con = con.subcon
    return con


DEFAULTED = "_defaulted"
"""The key under which a record remembers the fields that took a version's default (and the
value taken), so that a record made on its own and then put in a file of another version takes
that version's default instead (a lighting model's byte, a 16-FLOAT transform)."""


class _Default:
    """The marker of a model field whose default the schema declares (see :data:`DEFAULT`)."""

    _instance = None

    def __new__(cls):
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "DEFAULT"

    def __reduce__(self):
        return (_Default, ())


DEFAULT: Any = _Default()
"""A dataclass field's default that says "the schema's default for this field": the record
takes the value declared beside the field in the schema (``Hint.default``), for the version
it is made for, when it is made."""


def same_value(a: Any, b: Any) -> bool:
    """Equality by value and by bits: arrays by dtype, shape and bytes, floats by their bits."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray)
            and isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and a.tobytes() == b.tobytes()
        )
    if isinstance(a, np.floating) or isinstance(b, np.floating):
        if isinstance(a, np.floating) and isinstance(b, np.floating):
            return a.dtype == b.dtype and a.tobytes() == b.tobytes()
        return bool(a == b)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same_value(x, y) for x, y in zip(a, b))
    return bool(a == b)


def _coerce_float(value: Any, record: Any) -> Any:
    if isinstance(value, (int, float)) and not isinstance(value, bool) and not isinstance(value, np.float32):
        with np.errstate(over="raise"):
            try:
                return np.float32(value)
            except (FloatingPointError, OverflowError):
                pass
    return value  # checked, with its field path, when built


def _array_rule(spec: ArraySpec, single: bool) -> Callable[[Any, Any], Any]:
    # A value that cannot be converted is kept as it is: build refuses it, naming its field.
    def bulk(value: Any, record: Any) -> Any:
        try:
            with np.errstate(over="raise"):
                return spec.coerce(value)
        except (ValueError, FloatingPointError):
            return value

    def single_item(value: Any, record: Any) -> Any:
        # one fixed-shape item (a COLOUR, a MATRIX34) is a value, as a float is: any numbers
        # of its shape become a fresh array of the format's type
        if value is None or (isinstance(value, np.ndarray) and value.dtype == spec.dtype):
            return value
        try:
            with np.errstate(over="raise"):
                return np.array(value, dtype=spec.dtype)
        except (TypeError, ValueError, OverflowError, FloatingPointError):
            return value

    return single_item if single else bulk


def _switch_rule(con: Any) -> Callable[[Any, Any], Any] | None:
    cases = {key: _coercion(case) for key, case in con.cases.items()}
    if not any(cases.values()):
        return None

    def by_key(value: Any, record: Any) -> Any:
        try:
            key = evaluate(con.keyfunc, record.__dict__)
        except (KeyError, AttributeError, TypeError):
            return value  # the key is not set yet
        rule = cases.get(key)
        return value if rule is None else rule(value, record)

    return by_key


def _coercion(con: Any) -> Callable[[Any, Any], Any] | None:
    """How a value assigned to a field of construct ``con`` becomes the format's type: lists
    of numbers become arrays, numbers FLOATs (``None`` where nothing is coerced)."""
    while isinstance(con, (Renamed, Guard)):
        con = con.subcon
    if isinstance(con, BulkArray):
        return _array_rule(con.spec, con.count is None)
    if isinstance(con, Float32):
        return _coerce_float
    if isinstance(con, Switch):
        return _switch_rule(con)
    if isinstance(con, ByVersion):
        # a record does not know its file's version: alternatives that coerce alike share a rule
        arrays = [_unwrap_all(alt) for alt in con.alternatives()]
        if all(isinstance(a, BulkArray) for a in arrays) and len({(a.spec.dtype, a.count is None) for a in arrays}) == 1:
            return _coercion(arrays[0])
    return None


def declared_default(con: Any) -> Any:
    """The default declared beside a field (``Hint.default``, outer hints first); ``None``."""
    while isinstance(con, (Renamed, Guard)):
        hint = con.__dict__.get("hint")
        if hint is not None and hint.default is not None:
            return hint.default
        con = con.subcon
    return None


def make_default(con: Any, declared: Any, version: str) -> Any:
    """A fresh value of the declared default ``declared`` of field ``con`` for ``version``."""
    value = declared(version) if callable(declared) and not isinstance(declared, enum.Enum) else declared
    inner = _unwrap_all(con)
    while isinstance(inner, ByVersion):
        inner = _unwrap_all(inner.choice(version))
    if isinstance(inner, Items):
        return list(value)
    if isinstance(inner, BulkArray):
        return _fresh_array(inner, value)
    if isinstance(inner, Float32):
        return np.float32(value)
    return value


def _fresh_array(con: BulkArray, value: tuple) -> np.ndarray:
    arr = np.array(value, dtype=con.spec.dtype)
    if arr.size == 0 and con.count is not None:
        arr = arr.reshape((0, *con.spec.item_shape))
    return arr


def _unwrap_all(con: Any) -> Any:
    while isinstance(con, (Renamed, Guard)):
        con = con.subcon
    return con


@dataclass(frozen=True)
class _Field:
    """What a record knows of one of its fields."""

    name: str
    con: Any
    guards: tuple[Guard, ...]
    """The guards around the field, outermost first; it exists where all of them hold."""
    default: Any
    coerce: Callable[[Any, Any], Any] | None
    children: Any
    """The record construct of a field that holds records (one, or a list of them), else None."""
    by_version: bool = False
    """Whether the field's type changes with the version (a ``ByVersion``) and it has a default."""
    per_version: bool = False
    """Whether the declared default depends on the version (a function of it)."""

    @property
    def guard(self) -> Guard | None:
        """The outermost guard, or None for a field every record has."""
        return self.guards[0] if self.guards else None


class Record(Adapter):
    """A struct whose parsed value is a dataclass: the edge where a Container becomes a model.

    The dataclass must have exactly the struct's public fields, in the same order (checked
    here, once), so the model and the schema cannot drift apart. Derived counts are not in
    the dataclass: build computes them. The record also gives its dataclass what the schema
    says of each field: how an assigned value becomes the format's type (``coerce``) and
    the default declared beside the field, per version (``defaults``, ``fit``).
    """

    def __init__(self, cls: type, struct: Struct) -> None:
        super().__init__(struct)
        self.cls = cls
        self.fields = public_fields(struct)
        model = [f.name for f in dataclasses.fields(cls)]
        if model != self.fields:
            raise TypeError(
                f"{cls.__name__} fields {model} do not match its schema's fields {self.fields} (names and order)"
            )
        self._new = object.__new__
        self.plan: tuple[_Field, ...] = tuple(self._field(sc) for sc in struct.subcons if sc.name in self.fields)
        self.coercions = {f.name: f.coerce for f in self.plan if f.coerce is not None}
        self.field_of = {f.name: f for f in self.plan}
        self._shapes: dict[tuple[str, str], tuple[int, ...]] = {}
        if "__schema__" not in cls.__dict__:  # the schema's own record, not a version's resolved copy
            cls.__schema__ = self  # type: ignore[attr-defined]

    @staticmethod
    def _field(sc: Any) -> _Field:
        guards = []
        con = sc
        while isinstance(con, (Renamed, Guard)):
            if isinstance(con, Guard):
                guards.append(con)
            con = con.subcon
        children = None
        if isinstance(con, Record):
            children = con
        elif isinstance(con, Items):
            item = _unwrap_all(con.subcon)
            children = item if isinstance(item, Record) else None
        default = declared_default(sc)
        by_version = isinstance(_unwrap_all(sc), ByVersion) and default is not None
        per_version = callable(default) and not isinstance(default, enum.Enum)
        return _Field(sc.name, sc, tuple(guards), default, _coercion(sc), children, by_version, per_version)

    def _decode(self, obj, context, path):
        record = self._new(self.cls)
        d = record.__dict__
        for name in self.fields:
            d[name] = obj[name]
        return record

    def _encode(self, obj, context, path):
        if not isinstance(obj, self.cls):
            raise FieldError(f"expected a {self.cls.__name__}, got {type(obj).__name__}", path=path)
        d = obj.__dict__
        return {name: d[name] for name in self.fields}

    # -- the model's side ----------------------------------------------------------------------

    def resolve(self, record: Any, version: str, parent: Any = None) -> None:
        """Replace every :data:`DEFAULT` of ``record`` by the schema's default for ``version``:
        the declared default where the version (or node type) has the field, else ``None``."""
        d = record.__dict__
        for f in self.plan:
            if d.get(f.name) is DEFAULT:
                present = _holds(f.guards, d, version, parent)
                d[f.name] = make_default(f.con, f.default, version) if present and f.default is not None else None
                if f.coerce is not None and d[f.name] is not None:
                    d[f.name] = f.coerce(d[f.name], record)
                if f.per_version and d[f.name] is not None:
                    # remembered, so that fitting the record to another version re-takes it
                    d.setdefault(DEFAULTED, {})[f.name] = d[f.name]

    def _default_shape(self, f: _Field, version: str) -> tuple[int, ...]:
        """The shape of a field's default in ``version``, made once."""
        key = (f.name, version)
        shape = self._shapes.get(key)
        if shape is None:
            shape = self._shapes[key] = np.shape(make_default(f.con, f.default, version))
        return shape

    def fit(self, record: Any, version: str, parent: Any = None) -> None:
        """Fit ``record`` and every record it holds to ``version``: a field the version has that
        holds ``None`` gets its declared default, a field it lacks that holds its default
        becomes ``None``. Any other value is left for build to accept or refuse."""
        d = record.__dict__
        self.resolve(record, version, parent)
        for f in self.plan:
            value = d.get(f.name)
            if f.guards and f.default is not None:
                present = _holds(f.guards, d, version, parent)
                if present and value is None:
                    value = d[f.name] = make_default(f.con, f.default, version)
                elif not present and value is not None and same_value(value, make_default(f.con, f.default, version)):
                    value = d[f.name] = None
            taken = d.get(DEFAULTED, {})
            if f.name in taken and value is not None and same_value(value, taken[f.name]):
                value = d[f.name] = taken[f.name] = make_default(f.con, f.default, version)
            elif f.by_version and value is not None and np.shape(value) != self._default_shape(f, version):
                # a value of another version's type that is that version's default (an
                # identity given as 12 FLOATs in a 1.0 file) becomes this version's default;
                # a value of this version's type is left alone, without building any default
                if any(same_value(value, make_default(f.con, f.default, other)) for other in SUPPORTED):
                    value = d[f.name] = make_default(f.con, f.default, version)
            if f.children is not None and value is not None:
                items = value if isinstance(value, (list, tuple)) else [value]
                for item in items:
                    if isinstance(item, f.children.cls):
                        f.children.fit(item, version, d)


def _holds(guards: tuple[Guard, ...], fields: dict, version: str, parent: Any) -> bool:
    """Whether every one of ``guards`` holds for a record of these fields in a file of ``version``."""
    context = Container(fields)
    context._ = parent
    context._root = {"version": version}
    context._parsing = False
    for guard in guards:
        try:
            if not evaluate(guard.condition, context):
                return False
        except (KeyError, AttributeError, TypeError):
            pass
    return True


def version_offset(schema: Record) -> int:
    """Where the version field starts: the fixed sizes of the fields before it (-1: unknown)."""
    offset = 0
    for sc in schema.subcon.subcons:
        con = sc
        while isinstance(con, Renamed):
            con = con.subcon
        if isinstance(con, VersionField):
            return offset
        if isinstance(con, Magic) and len({len(v) for v in con.values}) == 1:
            offset += con.length
            continue
        return -1
    return -1


# --------------------------------------------------------------------------------------------
# the header's two fields


class Magic(Adapter):
    """One of several constant byte strings (``Select`` of ``Const``), as a str."""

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
            raise FieldError(
                f"not {self.what}: it starts with {head!r}, expected "
                + " or ".join(repr(v) for v in self.values),
                path=path,
            ) from None

    def _decode(self, obj, context, path):
        return obj.decode("latin-1")

    def _encode(self, obj, context, path):
        data = obj.encode("latin-1") if isinstance(obj, str) else obj
        if data not in self.values:
            raise FieldError(f"magic must be one of {[v.decode() for v in self.values]}, got {obj!r}", path=path)
        return data


class VersionField(Adapter):
    """The version FLOAT, decided by its exact UINT32 bits through the version table.

    Parses to the version's name (``"1.8"``); build takes the name back to its bits.
    """

    def __init__(self) -> None:
        super().__init__(Int32ul)

    def _decode(self, obj, context, path):
        version = version_of_bits(obj)
        if version is None:
            value = struct.unpack("<f", struct.pack("<I", obj))[0]
            raise VersionError(
                f"unknown SOD version {value:.6g} (float bits 0x{obj:08X}); known versions: "
                + ", ".join(SUPPORTED),
                path=path,
            )
        if not version.supported:
            raise VersionError(f"SOD version {version.name} is not supported yet: {version.note}", path=path)
        return version.name

    def _encode(self, obj, context, path):
        try:
            version = version_named(obj)
        except (KeyError, TypeError):
            raise FieldError(f"unknown version {obj!r}; versions: {', '.join(SUPPORTED)}", path=path) from None
        if not version.supported:
            raise FieldError(f"version {version.name} cannot be written: {version.note}", path=path)
        return version.bits


class VersionError(FieldError):
    """A version that is not in the table, or not supported."""


# --------------------------------------------------------------------------------------------
# archives: fixed-size names, ciphered data, data placed by offset, a chain of directory blocks


class FixedText(Construct):
    r"""A name in a fixed number of bytes: the text, then NUL bytes to the end of the field (a
    name that fills the field has no NUL). Text is latin-1, byte for byte.

    Refused, reading and writing alike: a NUL inside the name, padding that is not all NUL
    (bytes a rewrite would lose) and a name no file could safely take: empty, ``.`` or ``..``,
    holding a path separator (``/``, ``\``), a drive colon or a control character.

    ``length`` is an expression (an earlier field); ``file_name=False`` takes any name.
    """

    UNSAFE = frozenset("/\\:") | frozenset(chr(c) for c in range(32))
    """The characters a file name may not hold: separators, the drive colon, controls."""

    def __init__(self, length: Any, *, file_name: bool = True, encoding: str = "latin-1") -> None:
        super().__init__()
        self.length = length
        self.file_name = file_name
        self.encoding = encoding

    def _size(self, context, path) -> int:
        size = evaluate(self.length, context)
        if isinstance(size, bool) or not isinstance(size, int) or size < 1:
            raise FieldError(f"a name field of {size!r} bytes cannot hold a name", path=path)
        return size

    def check(self, text: str, path: str) -> None:
        """Refuse a name that is no safe file name (where ``file_name`` is true)."""
        if not self.file_name:
            return
        if text in ("", ".", ".."):
            raise FieldError(f"name {text!r} is not a file name", path=path)
        bad = sorted(set(text) & self.UNSAFE)
        if bad:
            raise FieldError(f"name {text!r} holds {', '.join(repr(c) for c in bad)}: a name is one file name, "
                             "with no path separator, drive colon or control character", path=path)

    def _parse(self, stream, context, path):
        size = self._size(context, path)
        left = _bytes_left(stream)
        if left is not None and left < size:
            stream.read(left)
            raise FieldError(f"file ends inside a name: {size} bytes needed, {left} left", path=path)
        raw = stream_read(stream, size, path)
        end = raw.find(b"\0")
        if end < 0:
            end = size  # a name that fills the field has no NUL (one stock name does)
        if raw[end:].strip(b"\0"):
            raise FieldError(f"name {raw[:end]!r} is followed by bytes other than NUL padding: {raw[end:]!r}",
                             path=path)
        text = raw[:end].decode(self.encoding)
        self.check(text, path)
        return text

    def _encode(self, obj, context, path) -> bytes:
        if not isinstance(obj, str):
            raise FieldError(f"expected a str, got {type(obj).__name__}", path=path)
        self.check(obj, path)
        try:
            data = obj.encode(self.encoding)
        except UnicodeEncodeError as exc:
            raise FieldError(f"character {obj[exc.start]!r} in {obj!r} cannot be stored: names are 8-bit "
                             "(one byte per character, U+0000 to U+00FF)", path=path) from None
        if b"\0" in data:
            raise FieldError(f"name {obj!r} holds a NUL", path=path)
        size = self._size(context, path)
        if len(data) > size:
            raise FieldError(f"name {obj!r} is {len(data)} bytes: at most {size} fit", path=path)
        return data + bytes(size - len(data))

    def _build(self, obj, stream, context, path):
        data = self._encode(obj, context, path)
        stream_write(stream, data, len(data), path)
        return obj

    def _sizeof(self, context, path):
        return self._size(context, path)

    def sizeof_value(self, obj, context, path, size_of):
        return len(self._encode(obj, context, path))


class Ciphered(Subconstruct):
    """Bytes stored ciphered: every whole 32-bit little-endian word XORed with the key, the
    last ``size % 4`` bytes stored as they are. A key of 0 stores them unchanged; the cipher
    is its own inverse.

    The value is the plain bytes; ``key`` is an expression (an earlier field).
    """

    WORD = 4
    """The bytes of one ciphered word."""

    def __init__(self, key: Any, subcon) -> None:
        super().__init__(subcon)
        self.key = key

    @classmethod
    def apply(cls, data: bytes, key: int) -> bytes:
        """``data`` ciphered (or deciphered) with ``key``."""
        whole = len(data) - len(data) % cls.WORD
        if not key or not whole:
            return bytes(data)
        words = np.frombuffer(data, dtype="<u4", count=whole // cls.WORD) ^ np.uint32(key)
        return words.tobytes() + bytes(data[whole:])

    def _key(self, context, path) -> int:
        key = evaluate(self.key, context)
        if isinstance(key, bool) or not isinstance(key, int) or not 0 <= key < 1 << 32:
            raise FieldError(f"the key must be a UINT32, got {key!r}", path=path)
        return key

    def _parse(self, stream, context, path):
        return self.apply(self.subcon._parsereport(stream, context, path), self._key(context, path))

    def _build(self, obj, stream, context, path):
        if not isinstance(obj, (bytes, bytearray)):
            raise FieldError(f"expected bytes, got {type(obj).__name__}", path=path)
        self.subcon._build(self.apply(obj, self._key(context, path)), stream, context, path)
        return obj

    def _sizeof(self, context, path):
        return self.subcon._sizeof(context, path)

    def sizeof_value(self, obj, context, path, size_of):
        if not isinstance(obj, (bytes, bytearray)):
            raise FieldError(f"expected bytes, got {type(obj).__name__}", path=path)
        self._key(context, path)
        return len(obj)  # the cipher keeps the length


def _find(context, key: str) -> Any:
    """``key`` of the nearest context, from ``context`` outwards; ``None`` where none holds it."""
    while context is not None:
        if key in context:
            return context[key]
        context = context.get("_")
    return None


CURSOR = "_cursor"
"""The context key where a :class:`Directory` being built keeps the offset where the next
placed data goes (a one-item list, moved on by each :class:`At`)."""


class At(Subconstruct):
    """A field stored elsewhere: at the absolute byte offset ``offset`` (an expression, an
    earlier field), not where it is declared, where it takes no bytes.

    Reading, an offset past the end of the data is refused. Building writes the field at its
    offset and, inside a :class:`Directory`, moves the directory's cursor past it.
    """

    def __init__(self, offset: Any, subcon) -> None:
        super().__init__(subcon)
        self.offset = offset

    def _offset(self, stream, context, path) -> int:
        offset = evaluate(self.offset, context)
        if isinstance(offset, bool) or not isinstance(offset, int) or offset < 0:
            raise FieldError(f"offset {offset!r} is not a byte offset", path=path)
        return offset

    def _parse(self, stream, context, path):
        offset = self._offset(stream, context, path)
        here = stream.tell()
        end = here + (_bytes_left(stream) or 0)
        if offset > end:
            raise FieldError(f"offset {offset:,} is past the end of the data ({end:,} bytes)", path=path)
        stream.seek(offset)
        value = self.subcon._parsereport(stream, context, path)
        stream.seek(here)
        return value

    def _build(self, obj, stream, context, path):
        offset = self._offset(stream, context, path)
        here = stream.tell()
        stream.seek(offset)
        self.subcon._build(obj, stream, context, path)
        cursor = _find(context, CURSOR)
        if cursor is not None:
            cursor[0] = max(cursor[0], stream.tell())
        stream.seek(here)
        return obj

    def _sizeof(self, context, path):
        return 0  # none where it is declared

    def sizeof_value(self, obj, context, path, size_of):
        return size_of(self.subcon, obj, context, path)  # the bytes it adds to the file


class Placed(Rebuild):
    """An offset, written from where the layout places the field ``of``; never set by a user.

    ``follows``: the field ``of`` starts right after this one. Otherwise it is placed data
    (an :class:`At` field) of a record in a :class:`Directory`, which goes where the
    directory's cursor is: after its directory block and the data placed before it.
    """

    def __init__(self, subcon, of: str, *, follows: bool = False) -> None:
        super().__init__(subcon, 0)
        self.of = of
        self.follows = follows

    def _value(self, stream, context, path) -> int:
        if self.follows:
            return stream.tell() + self.subcon.sizeof()
        cursor = _find(context, CURSOR)
        if cursor is None:
            raise FieldError(f"the offset of {self.of} is placed by a directory, and there is none here", path=path)
        return cursor[0]

    def _build(self, obj, stream, context, path):
        return self.subcon._build(self._value(stream, context, path), stream, context, path)

    def sizeof_value(self, obj, context, path, size_of):
        return self.subcon.sizeof()


class Directory(Construct):
    """Records listed in a chain of directory blocks. A block is the offset of the next block
    (0 after the last), then a fixed number of record slots; the records fill the slots in
    order, block after block, and the slots after the last record are zero bytes. There are
    as many blocks as the records take, and one even for no record.

    Reading follows the offsets wherever they point, and refuses a chain that loops, a block
    past the end of the data, fewer or more blocks than the records take, slots after the
    last record that are not empty, and more records than the data could hold (before
    reading any). Building places each block, then the data its records hold at an offset,
    in order, then the next block: the layout of both stock archives.

    ``first`` (the first block's offset), ``count`` and ``per_block`` are expressions; the
    value is the records as one list, ``item`` their record, ``link`` the link's integer.
    """

    LINK = "next_block"
    """The name of a block's link in field paths (``entries -> next_block[2]``)."""
    EMPTY = "empty_slots"
    """The name of a block's slots after the last record in field paths."""

    def __init__(self, first: Any, count: Any, per_block: Any, item, link=Int32ul) -> None:
        super().__init__()
        self.first = first
        self.count = count
        self.per_block = per_block
        self.item = item
        self.link = link

    def blocks(self, count: int, per_block: int) -> int:
        """How many blocks ``count`` records take."""
        return max(1, -(-count // per_block))

    def _shape(self, context, path) -> tuple[int, int]:
        """(records per block, bytes of one slot)."""
        per = evaluate(self.per_block, context)
        if isinstance(per, bool) or not isinstance(per, int) or per < 1:
            raise FieldError(f"{per!r} records per directory block: there must be at least 1", path=path)
        return per, self.item._sizeof(context, path)

    def block_size(self, per_block: int, slot: int) -> int:
        return self.link.sizeof() + per_block * slot

    def _parse(self, stream, context, path):
        return self.follow(stream, context, path,
                           lambda link_path: self.link._parsereport(stream, context, link_path),
                           lambda item_path: self.item._parsereport(stream, context, item_path),
                           lambda empty_path, size: stream_read(stream, size, empty_path))

    def follow(self, stream, context, path: str, read_link: Callable[[str], int], read_item: Callable[[str], Any],
               read_empty: Callable[[str, int], bytes]) -> ListContainer:
        """Read the directory by following its chain, with every check: ``read_link(path)``
        reads a block's link, ``read_item(path)`` one record, ``read_empty(path, size)`` the
        empty slots after the last record, each where the stream is. The parse reads with the
        blocks themselves; a tool that records what it reads passes its own readers."""
        count = evaluate(self.count, context)
        per, slot = self._shape(context, path)
        here = stream.tell()
        end = here + (_bytes_left(stream) or 0)
        if count * slot > end:
            raise FieldError(f"{count:,} records of {slot} bytes cannot fit in {end:,} bytes of data", path=path)
        size = self.block_size(per, slot)
        want = self.blocks(count, per)
        items = ListContainer()
        seen: set[int] = set()
        at = evaluate(self.first, context)
        link_at = None
        for block in range(want):
            if at == 0:
                _fail_at(stream, link_at, f"the directory ends after {block} blocks ({len(items):,} records): "
                         f"{count:,} records take {want}", path)
            if at in seen:
                _fail_at(stream, link_at, f"the directory block chain loops back to offset {at:,}", path)
            if at + size > end:
                _fail_at(stream, link_at, f"directory block {block} at offset {at:,} ends past the end of the data "
                         f"({size:,} bytes from there, {end:,} in all)", path)
            seen.add(at)
            stream.seek(at)
            link_at = at
            following = read_link(f"{path} -> {self.LINK}[{block}]")
            used = min(per, count - len(items))
            for _ in range(used):
                index = context._index = len(items)
                items.append(read_item(f"{path}[{index}]"))
            empty_at = stream.tell()
            rest = read_empty(f"{path} -> {self.EMPTY}[{block}]", (per - used) * slot)
            if rest.strip(b"\0"):
                _fail_at(stream, empty_at + len(rest) - len(rest.lstrip(b"\0")),
                         f"a slot of directory block {block} after the last record is not empty", path)
            at = following
        if at in seen:
            _fail_at(stream, link_at, f"the directory block chain loops back to offset {at:,}", path)
        if at != 0:
            _fail_at(stream, link_at, f"the directory goes on past the last record (next block at offset {at:,}): "
                     f"{count:,} records take {want} blocks", path)
        stream.seek(end)
        return items

    def _build(self, obj, stream, context, path):
        if not isinstance(obj, (list, tuple)):
            raise FieldError(f"expected a list, got {type(obj).__name__}", path=path)
        count = evaluate(self.count, context)
        per, slot = self._shape(context, path)
        if count != len(obj):
            raise FieldError(f"count {count} does not match {len(obj)} records", path=path)
        size = self.block_size(per, slot)
        cursor = [stream.tell()]
        context[CURSOR] = cursor
        want = self.blocks(count, per)
        for block in range(want):
            at = cursor[0]
            cursor[0] = at + size
            stream.seek(at)
            stream_write(stream, bytes(self.link.sizeof()), self.link.sizeof(), path)
            group = obj[block * per:(block + 1) * per]
            for i, item in enumerate(group):
                index = context._index = block * per + i
                self.item._build(item, stream, context, f"{path}[{index}]")
            stream_write(stream, bytes((per - len(group)) * slot), (per - len(group)) * slot, path)
            stream.seek(at)
            self.link._build(cursor[0] if block + 1 < want else 0, stream, context, path)
        stream.seek(cursor[0])
        del context[CURSOR]
        return obj

    def _sizeof(self, context, path):
        raise FieldError("the size of a directory depends on its records", path=path)

    def sizeof_value(self, obj, context, path, size_of):
        if not isinstance(obj, (list, tuple)):
            raise FieldError(f"expected a list, got {type(obj).__name__}", path=path)
        per, slot = self._shape(context, path)
        want = self.blocks(len(obj), per)
        total = want * self.link.sizeof() + (want * per - len(obj)) * slot
        for i, item in enumerate(obj):
            context._index = i
            total += size_of(self.item, item, context, f"{path}[{i}]")
        return total


def _fail_at(stream, offset: int | None, reason: str, path: str) -> None:
    """Raise ``reason`` for the bytes at ``offset`` (a read there, so the codec reports it)."""
    if offset is not None:
        stream.seek(offset)
        stream.read(0)
    raise FieldError(reason, path=path)
