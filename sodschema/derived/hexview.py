"""Where every field of a SOD file lies: byte ranges derived by parsing through the schema.

:func:`explain` parses a file by walking the schema (:data:`sodschema.format.schema.SOD`) itself, a
rule per construct class, the way :func:`sodschema.codec.size_of` sizes one. Records, counted
lists, conditional fields and switches are walked here, keeping a context like construct's own
so that ``this.`` expressions and version conditions see the fields parsed before them; every
other construct (numbers, floats, identifiers, byte strings, counts, the magic and the version)
is a leaf, parsed by the construct itself, and recorded as a :class:`Span` of the bytes it
read. A bulk array becomes one span per item (``nodes[3].mesh.vertices[17]``).

Since the spans come from the same constructs that parse, they cover the bytes the codec
reads, each once, in order. On a file the codec refuses, the spans stop where parsing stopped
and :attr:`Explanation.error` is the codec's own :class:`~sodschema.base.errors.SodError`.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from construct import ConstructError, Container, ListContainer, Renamed, Struct, Switch, evaluate

from ..format import kinds
from ..codec import parse, parse_with
from ..base.errors import SodError, SodParseError, TrailingBytesError
from ..format.model import Sod
from ..format.schema import SOD
from ..format.walk import Block, Walker, record_context, root_context

__all__ = ["Span", "Explanation", "explain"]


class Span(NamedTuple):
    """One field of a file: bytes ``start`` up to (not including) ``end``, and what they hold."""

    start: int
    end: int
    path: str
    """The field path, as in errors: ``nodes[1].mesh.vertices[2]``."""
    value: Any
    """The parsed value: an int or enum member, a numpy.float32, a str, bytes, an array item."""
    meaning: Any = None
    """Where the version stores an enumeration shifted (the old lighting-model byte), the
    member the stored value means there, or ``"unknown"``; else None."""


@dataclass(frozen=True)
class Explanation:
    """The fields of one file, in the order of the bytes, and why parsing stopped if it did."""

    data: bytes
    spans: list[Span]
    """Every field parsed, in file order; on a good file they tile ``data`` exactly."""
    error: SodError | None
    """The codec's error for this file, or None when it parses."""
    sod: Sod | None
    """The parsed file, or None when it does not parse."""

    @property
    def parsed_end(self) -> int:
        """The offset where the fields end: the file size on a good file."""
        return self.spans[-1].end if self.spans else 0

    def index_at_offset(self, offset: int) -> int:
        """Index of the first span that ends after ``offset`` (``len(spans)`` if none does)."""
        lo, hi = 0, len(self.spans)
        while lo < hi:
            mid = (lo + hi) // 2
            if self.spans[mid].end <= offset:
                lo = mid + 1
            else:
                hi = mid
        return lo

    def index_of_path(self, prefix: str) -> int | None:
        """Index of the first span at ``prefix`` or inside it (``nodes[3].mesh`` matches
        ``nodes[3].mesh.vertices[0]``, not ``nodes[3].mesh_x`` or ``nodes[30]``)."""
        prefix = prefix.strip().strip(".")
        for i, span in enumerate(self.spans):
            path = span.path
            if path == prefix or (path.startswith(prefix) and path[len(prefix)] in ".["):
                return i
        return None


def explain(data: bytes | bytearray | memoryview, *, schema: kinds.Record = SOD) -> Explanation:
    """The byte range, path and value of every field of a SOD file, as the schema parses it.

    Never raises for bad data: a file the codec refuses gives the spans up to the failure and
    the codec's :class:`~sodschema.base.errors.SodError` in ``error``. (``schema``: the schema to
    walk; the codec's error is given for :data:`~sodschema.format.schema.SOD` only.)
    """
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise TypeError(f"explain() takes bytes, not {type(data).__name__}")
    data = bytes(data)
    walker = _SpanReader(data)
    sod: Sod | None = None
    failure: Exception | None = None
    try:
        sod = walker.walk(schema, root_context(parsing=True), "")
    except Exception as exc:  # the codec says what went wrong, below
        failure = exc
    walker.spans.sort(key=lambda span: span.start)  # fields stored at an offset (At) in file order
    if failure is None and walker.stream.tell() == len(data):
        return Explanation(data, walker.spans, None, sod)
    end = walker.stream.tell()
    if schema is not SOD and failure is None:  # the codec of other schemas keeps no trailing bytes
        error: SodError = TrailingBytesError(len(data) - end, len(data), what="the data", offset=end)
        return Explanation(data, walker.spans, error, None)
    try:  # the codec's own error, of its kind, so that explain and parse word a failure the same way
        checked = parse(data) if schema is SOD else parse_with(schema, data)
    except SodError as exc:
        return Explanation(data, walker.spans, exc, None)
    # the walker stopped where the codec did not: a bug of this module, reported as such
    error = SodParseError(
        f"explain could not follow the schema here: {type(failure).__name__}: {failure}",
        path=walker.path, offset=end, version=getattr(checked, "version", None) if schema is SOD else None,
    )
    return Explanation(data, walker.spans, error, None)


class _SpanReader(Walker):
    """Parses by walking the schema, recording a span for every leaf it reads."""

    name = "explain"

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.stream = io.BytesIO(data)
        self.spans: list[Span] = []
        self.path = ""
        """The path of the field being read (where a failure happened)."""

    @classmethod
    def kind_rule(cls, block: Block) -> Any:
        return cls.leaf if block.leaf else None  # one field, parsed by the block itself

    def walk(self, con, context: Container, path: str) -> Any:
        return self.visit(con, context, path)

    def leaf(self, con, context: Container, path: str) -> Any:
        self.path = path
        start = self.stream.tell()
        value = con._parsereport(self.stream, context, path)
        meaning = None
        if isinstance(con, kinds.IntEnumField):
            version = context._root.get("version")
            if version is not None and con.shift(version):
                meant = con.meaning(value, version)
                meaning = "unknown" if meant is None else meant  # CONSTANT is 0: falsy
        self.spans.append(Span(start, self.stream.tell(), path, value, meaning))
        return value

    def renamed(self, con: Renamed, context, path):
        name = con.name
        if not name or path == name or path.endswith("." + name):  # a doc string is a second Renamed
            return self.walk(con.subcon, context, path)
        return self.walk(con.subcon, context, f"{path}.{name}" if path else name)

    def struct(self, con: Struct, context, path):
        # the context construct's Struct._parse makes, so `this.` and `_root` resolve the same
        obj = Container()
        inner = record_context(context, io=self.stream, subcons=con._subcons)
        for sc in con.subcons:
            value = self.walk(sc, inner, path)
            if sc.name:
                obj[sc.name] = value
                inner[sc.name] = value
        return obj

    def record(self, con: kinds.Record, context, path):
        return con._decode(self.walk(con.subcon, context, path), context, path)

    def items(self, con: kinds.Items, context, path):
        self.path = path
        values = ListContainer()
        for i in range(evaluate(con.count, context)):
            context._index = i
            values.append(self.walk(con.subcon, context, f"{path}[{i}]"))
        return values

    def guard(self, con: kinds.Guard, context, path):
        self.path = path
        return self.walk(con.subcon, context, path) if evaluate(con.condition, context) else None

    def switch(self, con: Switch, context, path):
        self.path = path
        return self.walk(con.cases.get(evaluate(con.keyfunc, context), con.default), context, path)

    def bulk_array(self, con: kinds.BulkArray, context, path):
        if con.count is None:  # one fixed item (a matrix, a colour): a single field
            return self.leaf(con, context, path)
        self.path = path
        start = self.stream.tell()
        try:
            array = con._parsereport(self.stream, context, path)
        except ConstructError:
            self._items(self._whole_items(con, context, start), start, con.spec.item_size, path)
            raise
        self._items(array, start, con.spec.item_size, path)
        return array

    def at(self, con: kinds.At, context, path):
        """A field stored elsewhere: its spans where its offset says (in file order at the end)."""
        self.path = path
        offset = con._offset(self.stream, context, path)
        here = self.stream.tell()
        if offset > len(self.data):
            return con._parsereport(self.stream, context, path)  # the block's own refusal
        self.stream.seek(offset)
        value = self.walk(con.subcon, context, path)
        self.stream.seek(here)
        return value

    def directory(self, con: kinds.Directory, context, path):
        """A chain of directory blocks, followed with the block's own checks; a span for each
        block's link and its empty slots, the records walked field by field."""
        self.path = path

        def empty(empty_path: str, size: int) -> bytes:
            start = self.stream.tell()
            rest = self.stream.read(size)
            if size:
                self.spans.append(Span(start, self.stream.tell(), _dotted(empty_path), rest))
            return rest

        return con.follow(self.stream, context, path,
                          lambda link_path: self.leaf(con.link, context, _dotted(link_path)),
                          lambda item_path: self.walk(con.item, context, item_path), empty)

    def _items(self, array, start: int, size: int, path: str) -> None:
        self.spans.extend(Span(start + i * size, start + (i + 1) * size, f"{path}[{i}]", item)
                          for i, item in enumerate(array))

    def _whole_items(self, con: kinds.BulkArray, context, start: int) -> np.ndarray:
        """The items of a cut-off array that are in the data in full: fields before the failure."""
        spec = con.spec
        try:
            wanted = int(evaluate(con.count, context))
        except Exception:
            return np.empty((0, *spec.item_shape), dtype=spec.dtype)
        whole = max(0, min(wanted, (len(self.data) - start) // spec.item_size))
        values = whole * (spec.item_size // spec.dtype.itemsize)
        flat = np.frombuffer(self.data, dtype=spec.dtype, count=values, offset=min(start, len(self.data)))
        return flat.reshape((whole, *spec.item_shape))


def _dotted(path: str) -> str:
    """``entries -> next_block[0]`` -> ``entries.next_block[0]``: a path as spans name it."""
    return path.replace(" -> ", ".")


_SpanReader.rules.update({
    Renamed: _SpanReader.renamed,
    Struct: _SpanReader.struct,
    kinds.Record: _SpanReader.record,
    kinds.Items: _SpanReader.items,
    kinds.Guard: _SpanReader.guard,
    kinds.ByVersion: lambda w, con, context, path: w.walk(con.chosen(context), context, path),
    Switch: _SpanReader.switch,
    kinds.BulkArray: _SpanReader.bulk_array,
    kinds.At: _SpanReader.at,
    kinds.Directory: _SpanReader.directory,
    # not leaves, but one field each here, parsed by the block itself (every leaf is one too)
    **{cls: _SpanReader.leaf for cls in (kinds.Count, kinds.IntEnumField, kinds.Ciphered, kinds.Placed)},
})
