"""Records: the edge where a struct's fields become a dataclass, and what a record does with
its values.

:class:`Record` is the construct block that parses a struct into a dataclass and builds one
back; it also tells the dataclass what the schema says of each field: how an assigned value
becomes the format's type (coercion), the default declared beside the field for each version
(:data:`DEFAULT`, :func:`make_default`) and how a record is fitted to a version
(:meth:`Record.fit`). :class:`Model` is the base of those dataclasses.

What a field holds whatever the record (:data:`DEFAULT`, equality by bits, coercion) is
:mod:`sodschema.format.fieldvalues`, importable from here too; the ``__init__`` a record gives
its dataclass is :mod:`sodschema.format.modelinit`.
"""

from __future__ import annotations

import copy
import dataclasses
import enum
import operator
import struct
from dataclasses import dataclass
from itertools import repeat
from typing import Any, Callable, ClassVar

import numpy as np
from construct import Adapter, Rebuild, Struct, evaluate

from .blocks import BulkArray, ByVersion, FieldError, Float32, Guard, Items, Magic, VersionField, look_through
from .fieldvalues import DEFAULT, DEFAULTED, coercion as _coercion, declared_default, same_value
from .modelinit import direct_init as _direct_init
from .versions import REFERENCE_VERSION, Version, VersionSet, supported, version_of_bits

__all__ = [
    "Record",
    "Model",
    "public_fields",
    "DEFAULT",
    "DEFAULTED",
    "same_value",
    "declared_default",
    "make_default",
    "version_offset",
    "version_in",
]


def public_fields(struct: Struct) -> list[str]:
    """The fields of a struct that a user sets: named, and not derived by ``Rebuild``."""
    names = []
    for sc in struct.subcons:
        if sc.name and not sc.name.startswith("_") and not isinstance(look_through(sc).inner, Rebuild):
            names.append(sc.name)
    return names


def make_default(con: Any, declared: Any, version: str) -> Any:
    """A fresh value of the declared default ``declared`` of field ``con`` for ``version``."""
    value = declared(version) if callable(declared) and not isinstance(declared, enum.Enum) else declared
    inner = look_through(con).inner
    while isinstance(inner, ByVersion):
        inner = look_through(inner.choice(version)).inner
    if isinstance(inner, Items):
        item = look_through(inner.subcon).inner
        if isinstance(item, Record):  # each entry given as (field, value) pairs: a fresh record of them
            return [item.cls(**dict(entry)) if isinstance(entry, tuple) else entry for entry in value]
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
    versions: frozenset[str] | None = None
    """The versions in which the field exists, where its guards are all version conditions
    (decided without the record's values: ``version in versions`` is what each guard's
    VersionSet evaluates to), else None."""

    @property
    def guard(self) -> Guard | None:
        """The outermost guard, or None for a field every record has."""
        return self.guards[0] if self.guards else None


class Record(Adapter):
    r"""A struct whose parsed value is a dataclass: the edge where a Container becomes a model.

    The dataclass must have exactly the struct's public fields, in the same order (checked
    here, once), so the model and the schema cannot drift apart. Derived counts are not in
    the dataclass: build computes them. The record also gives its dataclass what the schema
    says of each field: how an assigned value becomes the format's type (``coerce``) and
    the default declared beside the field, per version (``defaults``, ``fit``).

    >>> from dataclasses import dataclass
    >>> from construct import Int8ul, Struct
    >>> @dataclass
    ... class Pair:
    ...     a: int
    ...     b: int
    >>> PAIR = Record(Pair, Struct("a" / Int8ul, "b" / Int8ul))
    >>> PAIR.parse(b"\x01\x02")
    Pair(a=1, b=2)
    >>> PAIR.build(Pair(a=3, b=4))
    b'\x03\x04'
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
        self._fitted = tuple(f for f in self.plan if (f.guards and f.default is not None) or f.per_version
                             or f.by_version or f.children is not None)
        """The fields :meth:`fit` can change or must go into: the others are left as they are."""
        self.field_of = {f.name: f for f in self.plan}
        self._shapes: dict[tuple[str, str], tuple[int, ...]] = {}
        self._defaults: dict[tuple[str, str], Any] = {}
        if "__schema__" not in cls.__dict__:  # the schema's own record, not a version's resolved copy
            cls.__schema__ = self  # type: ignore[attr-defined]  # the class is made in the module of its record
            if issubclass(cls, Model):
                made = _direct_init(cls, self.coercions)
                if made is not None:
                    cls.__init__ = made  # type: ignore[method-assign]  # the dataclass's, without a __setattr__ per field

    @staticmethod
    def _field(sc: Any) -> _Field:
        seen = look_through(sc)
        con = seen.inner
        children = None
        if isinstance(con, Record):
            children = con
        elif isinstance(con, Items):
            item = look_through(con.subcon).inner
            children = item if isinstance(item, Record) else None
        default = declared_default(sc)
        by_version = isinstance(look_through(sc).inner, ByVersion) and default is not None
        per_version = callable(default) and not isinstance(default, enum.Enum)
        versions = None
        if seen.guards and all(isinstance(g.condition, VersionSet) for g in seen.guards):
            versions = frozenset.intersection(*(g.condition.names for g in seen.guards))
        return _Field(sc.name, sc, seen.guards, default, _coercion(sc), children, by_version, per_version, versions)

    def _decode(self, obj, context, path):
        record = self._new(self.cls)
        d = record.__dict__
        for name in self.fields:
            d[name] = obj[name]
        return record

    def sizeof_value(self, obj, context, path, size_of):
        return size_of(self.subcon, self._encode(obj, context, path), context, path)

    def _encode(self, obj, context, path):
        if not isinstance(obj, self.cls):
            raise FieldError(f"expected a {self.cls.__name__}, got {type(obj).__name__}", path=path)
        d = obj.__dict__
        return {name: d[name] for name in self.fields}

    # -- the model's side ----------------------------------------------------------------------

    def default(self, f: _Field, version: str) -> Any:
        """A fresh value of field ``f``'s declared default for ``version``, as
        :func:`make_default` makes it: made once per version, then copied (arrays and lists;
        the other defaults are immutable values)."""
        key = (f.name, version)
        try:
            made = self._defaults[key]
        except KeyError:
            made = self._defaults[key] = make_default(f.con, f.default, version)
        if isinstance(made, np.ndarray):
            return made.copy()
        if isinstance(made, list):
            return [copy.copy(item) if isinstance(item, Model) else item for item in made]  # records are mutable
        return made

    def resolve(self, record: Any, version: str, parent: Any = None) -> None:
        """Replace every :data:`DEFAULT` of ``record`` by the schema's default for ``version``:
        the declared default where the version (or node type) has the field, else ``None``."""
        d = record.__dict__
        if not any(map(operator.is_, map(d.get, self.fields), repeat(DEFAULT))):
            return  # nothing left at DEFAULT (the common case), found without a Python loop
        for f, value in zip(self.plan, map(d.get, self.fields)):
            if value is DEFAULT:
                present = version in f.versions if f.versions is not None else _holds(f.guards, d, version, parent)
                value = d[f.name] = self.default(f, version) if present and f.default is not None else None
                if f.coerce is not None and value is not None:
                    value = d[f.name] = f.coerce(value, record)
                if f.per_version and value is not None:
                    # remembered, so that fitting the record to another version re-takes it
                    d.setdefault(DEFAULTED, {})[f.name] = value

    def _default_shape(self, f: _Field, version: str) -> tuple[int, ...]:
        """The shape of a field's default in ``version``, made once."""
        key = (f.name, version)
        shape = self._shapes.get(key)
        if shape is None:
            shape = self._shapes[key] = np.shape(self.default(f, version))
        return shape

    def has_in(self, name: str, version: str) -> bool:
        """Whether records of ``version`` have the field ``name``: no version condition of its
        guards leaves it out (any other condition, a node type, is for the record's values).

        >>> from sodschema.format.schema import MESH
        >>> MESH.has_in("polygons", "1.2"), MESH.has_in("polygons", "1.8")
        (True, False)
        """
        return all(version in g.condition.names for g in self.field_of[name].guards
                   if isinstance(g.condition, VersionSet))

    def fit(self, record: Any, version: str, parent: Any = None) -> None:
        """Fit ``record`` and every record it holds to ``version``: a field the version has that
        holds ``None`` gets its declared default, a field it lacks that holds its default
        becomes ``None``. Any other value is left for build to accept or refuse."""
        d = record.__dict__
        self.resolve(record, version, parent)
        taken = d.get(DEFAULTED) or {}  # fitting changes its values, never its keys (per_version fields)
        for f in self._fitted:
            value = d.get(f.name)
            if f.guards and f.default is not None:
                present = version in f.versions if f.versions is not None else _holds(f.guards, d, version, parent)
                if present and value is None:
                    value = d[f.name] = self.default(f, version)
                elif not present and value is not None and same_value(value, self.default(f, version)):
                    value = d[f.name] = None
            if f.name in taken and value is not None and same_value(value, taken[f.name]):
                value = d[f.name] = taken[f.name] = self.default(f, version)
            elif f.by_version and value is not None and _shape(value) != self._default_shape(f, version):
                # a value of another version's type that is that version's default (an
                # identity given as 12 FLOATs in a 1.0 file) becomes this version's default;
                # a value of this version's type is left alone, without building any default
                if any(same_value(value, self.default(f, other)) for other in supported()):
                    value = d[f.name] = self.default(f, version)
            if f.children is not None and value is not None:
                items = value if isinstance(value, (list, tuple)) else [value]
                for item in items:
                    if isinstance(item, f.children.cls):
                        f.children.fit(item, version, d)


def _shape(value: Any) -> tuple[int, ...]:
    return value.shape if isinstance(value, np.ndarray) else np.shape(value)


def _holds(guards: tuple[Guard, ...], fields: dict, version: str, parent: Any) -> bool:
    """Whether every one of ``guards`` holds for a record of these fields in a file of ``version``."""
    context = _Context(fields)
    context["_"] = parent
    context["_root"] = {"version": version}
    context["_parsing"] = False
    for guard in guards:
        try:
            if not evaluate(guard.condition, context):
                return False
        except (KeyError, AttributeError, TypeError):
            pass
    return True


class _Context(dict):
    """What a guard's condition is evaluated in: the record's fields by key or by attribute,
    as a construct ``Container`` gives them (a plain dict is far cheaper to copy)."""

    __slots__ = ()

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None


def version_offset(schema: Record) -> int:
    """Where the version field starts: the fixed sizes of the fields before it (-1: unknown)."""
    offset = 0
    for sc in schema.subcon.subcons:
        con = look_through(sc).inner
        if isinstance(con, VersionField):
            return offset
        if isinstance(con, Magic) and len({len(v) for v in con.values}) == 1:
            offset += con.length
            continue
        return -1
    return -1


def version_in(data: bytes, schema: Record) -> Version | None:
    """The table row of the version a file's bytes name: read from its bits, where ``schema``
    puts the version field (``None`` when the data is too short or the bits are not a version).

    >>> from sodschema.format.schema import SOD
    >>> version_in(b"Storm3D_SW" + bytes.fromhex("6666e63f"), SOD).name
    '1.8'
    """
    found = _OFFSETS.get(id(schema))
    if found is None:
        found = _OFFSETS[id(schema)] = (schema, version_offset(schema))
    offset = found[1]
    if offset < 0 or len(data) < offset + 4:
        return None
    return version_of_bits(struct.unpack_from("<I", data, offset)[0])


_OFFSETS: dict[int, tuple[Record, int]] = {}
"""The version field's offset by schema (the schema kept, so its id stays its own)."""


class Model:
    """The base of the dataclasses users hold (:mod:`sodschema.format.model`): what every record
    shares, read from its schema, the :class:`Record` of its layout, which the module defining
    the class makes right after it (``__schema__``): a value assigned to a field becomes the
    format's type the same way in the constructor and afterwards (a list of numbers an array,
    a number a FLOAT); a field left at :data:`DEFAULT` takes the default the schema declares
    beside it; value equality (bitwise for arrays and floats) and a short repr."""

    __schema__: ClassVar[Record]
    """The record of this class's layout: :class:`Record` sets it when it is made, in the module
    that defines the class, so a class is never without it."""

    def __setattr__(self, name: str, value: Any) -> None:
        if value is not DEFAULT:
            rule = self.__schema__.coercions.get(name)
            if rule is not None:
                value = rule(value, self)
        defaulted = self.__dict__.get(DEFAULTED)
        if defaulted:
            defaulted.pop(name, None)  # set by the user: no longer the default
        object.__setattr__(self, name, value)

    def __post_init__(self) -> None:
        type(self).__schema__.resolve(self, REFERENCE_VERSION)

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(same_value(self.__dict__[f.name], other.__dict__[f.name]) for f in _fields(self))

    __hash__ = None  # type: ignore[assignment]  # mutable

    def __repr__(self) -> str:
        parts = []
        for f in _fields(self):
            value = self.__dict__[f.name]
            if value is None:
                continue
            parts.append(f"{f.name}={_short(value)}")
        return f"{type(self).__name__}({', '.join(parts)})"


def _fields(record: Any) -> tuple[dataclasses.Field, ...]:
    return dataclasses.fields(record)


def _short(value: Any) -> str:
    if isinstance(value, np.ndarray):
        if value.size <= 6:
            return np.array2string(value, separator=", ").replace("\n", "")
        return f"<{value.dtype.name} array {'x'.join(map(str, value.shape))}>"
    if isinstance(value, np.floating):
        return repr(float(value))
    if isinstance(value, enum.Enum):
        return f"{type(value).__name__}.{value.name}"
    if isinstance(value, list):
        if len(value) <= 2:
            return "[" + ", ".join(_short(v) for v in value) + "]"
        kinds = {type(v).__name__ for v in value}
        return f"[<{len(value)} {'/'.join(sorted(kinds))}>]"
    return repr(value)
