"""The building blocks of the schema: SOD's primitive types as construct classes.

Each class is a construct ``Construct`` or ``Adapter`` that parses and builds one kind of
value the format holds. This module holds the structural ones: counted lists whose error paths
carry the index (:class:`Items`), derived counts (:class:`Count`), fields that exist only in
some versions or node types (:class:`Guard`) or whose type changes with the version
(:class:`ByVersion`), and :func:`look_through`, the one way to see a field through its name,
hints and conditions. The blocks of one value each (the IDENTIFIER string, a float32 that keeps
its exact bits, enumerations, the header's magic and version) are
:mod:`sodschema.format.leaves`, the bulk numpy arrays :mod:`sodschema.format.arrays`; every
name is importable from here too. What a record does with its values (its dataclass, defaults,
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

from dataclasses import dataclass
from typing import Any

from construct import (
    Construct,
    ListContainer,
    Rebuild,
    Renamed,
    Subconstruct,
    evaluate,
)
from construct.expr import ExprMixin

from ..base.words import count as plural
from .arrays import CORNER, COLOUR, FACE, INDEX, MATRIX34, MATRIX44, SCALAR, VEC2, VEC3, ArraySpec, BulkArray
from .blockbase import FieldError, bytes_left
from .leaves import FLOAT32_MAX, Float32, Identifier, IntEnumField, Magic, StoredAs, Unknown, VersionError, VersionField
from .versions import VersionSet, every_version

__all__ = [
    "FieldError", "ArraySpec", "VEC2", "VEC3", "COLOUR", "MATRIX34", "MATRIX44", "FACE", "CORNER", "INDEX",
    "SCALAR", "BulkArray", "Float32", "FLOAT32_MAX", "Identifier", "IntEnumField", "StoredAs", "Items", "Guard",
    "ByVersion", "LenOf", "OptIn", "Count", "Unknown", "Magic", "VersionField", "VersionError", "Wrapped",
    "look_through", "bytes_left",
]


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
