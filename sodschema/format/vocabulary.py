"""The closed vocabulary of the schema: every building block a schema may use, and what each declares.

:data:`BLOCKS` lists every building block with its children and the facts it declares of
itself (:class:`Block`: a leaf, the kind of value it holds, passes its value through, the same
in every version, compiled by the fast path, its parts and its size). A construct class not
listed is not part of the vocabulary, and a walker meeting one fails loudly
(:class:`UnknownBlock`), as does a walker with no rule for a block (:class:`MissingRule`).
:func:`reachable` lists the blocks a schema uses; :func:`value_of` the kind of value a leaf
holds. The walkers (:mod:`sodschema.format.walk`) take their rules from these declarations.

>>> from construct import Int16ul
>>> block_of(Int16ul).name, value_of(Int16ul)
('FormatField', Integer(size=2, signed=False, order='little'))
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Any, Callable

from construct import Bytes, FormatField, GreedyBytes, Renamed, Struct, Switch, evaluate

from . import kinds
from ..base.errors import OutOfRangeError
from ..base.words import count
from .blocks import FieldError
from .fieldview import record_context
from .valuekinds import Integer, Raw, Text, text_of

__all__ = ["TEXT", "Block", "declared", "BLOCKS", "SchemaError", "UnknownBlock", "MissingRule", "block_of",
           "value_of", "reachable"]


TEXT = Text
"""The kind of value a leaf of text holds (:class:`~sodschema.format.valuekinds.Text`), by its
older name."""


@dataclass(frozen=True)
class Block:
    """One building block a schema may use: its construct class, what it holds, and what it
    declares of itself, from which every walker takes its rule where it has none of its own.

    A class of this package declares its facts as class attributes of the same names
    (``leaf``, ``passes_through``, ``same_in_every_version``, ``fast``, ``parts``, ``holds``),
    the kind of its value as a method ``value_kind()`` and its size as
    ``sizeof_value(obj, context, path, size_of)``; construct's own classes have theirs given
    here, in :data:`BLOCKS`.
    """

    cls: type
    name: str
    what: str
    children: Callable[[Any], list]
    """The constructs this block holds that are blocks of their own (walked into)."""
    leaf: bool = False
    """It holds no block: its value is made by the block itself."""
    passes_through: bool = False
    """Its value is its ``subcon``'s, unchanged (a field's name, its hints): a walker with no
    rule of its own looks through it, as construct's ``Subconstruct`` passes through."""
    same_in_every_version: bool = False
    """Its value means the same in every version (version conversion copies it as it is)."""
    fast: bool = True
    """The generated fast path compiles it; where false, the generated code declines it and
    the interpreted schema reads and writes it."""
    parts: tuple[str, ...] = ()
    """The attributes that hold its inner blocks: a version's copy (:func:`resolve`) is the
    block with these replaced."""
    holds: type | None = None
    """The kind of value a leaf holds, where walkers share a rule for it: one of
    :data:`~sodschema.format.valuekinds.VALUE_KINDS` (``Integer``, ``Float``, ``Raw``,
    ``Text``), or None."""
    value: Callable[[Any], Any] | None = None
    """``value(con)``: the kind with its parameters, read from the construct (an ``Integer``
    of 2 bytes, ``Raw`` bytes of an earlier field's length); :func:`value_of` asks it."""
    size: Callable[..., int] | None = None
    """``size(con, obj, context, path, size_of)``: the bytes ``obj`` takes when built; by
    default the class's ``sizeof_value``."""


def _facts(cls: type) -> dict[str, Any]:
    """The facts a class of this package declares of itself (see :class:`Block`)."""
    names = ("leaf", "passes_through", "same_in_every_version", "fast", "parts", "holds")
    facts = {name: getattr(cls, name) for name in names if hasattr(cls, name)}
    if hasattr(cls, "sizeof_value"):
        facts["size"] = lambda con, obj, context, path, size_of: con.sizeof_value(obj, context, path, size_of)
    if hasattr(cls, "value_kind"):
        facts["value"] = lambda con: con.value_kind()
    return facts


def declared(cls: type, name: str, what: str, children: Callable[[Any], list] | None = None,
             **given: Any) -> Block:
    """The :class:`Block` of ``cls``: the facts given here, else those the class declares;
    its children by default the blocks its ``parts`` hold."""
    facts = {**_facts(cls), **given}
    if facts.get("holds") is Text and facts.get("value") is None:
        facts["value"] = text_of  # a leaf of text: its encoding, length and max_length
    if facts.get("holds") is not None and facts.get("value") is None:
        raise TypeError(f"{name} holds {facts['holds'].__name__} values but gives no value(con) of their kind")
    if children is None:
        names = facts.get("parts", ())
        children = (lambda con: [getattr(con, n) for n in names]) if names else _none
    return Block(cls, name, what, children, **facts)


def _none(con) -> list:
    return []


# the sizes of construct's own blocks (a class of this package answers ``sizeof_value``)


def _size_renamed(con, obj, context, path, size_of):
    return size_of(con.subcon, obj, context, f"{path} -> {con.name}" if con.name else path)


def _size_struct(con, obj, context, path, size_of):
    inner = record_context(context, obj)
    return sum(size_of(sc, obj.get(sc.name) if sc.name else None, inner, path) for sc in con.subcons)


def _size_format(con, obj, context, path, size_of):
    try:
        struct.pack(con.fmtstr, obj)
    except struct.error as exc:
        span = _int_range(con.fmtstr)
        if span is None or isinstance(obj, bool) or not isinstance(obj, int):
            raise FieldError(f"cannot store {obj!r} as {con.fmtstr}: {exc}", path=path) from None
        raise FieldError(kind=OutOfRangeError, what="value", value=obj, path=path,
                         allowed=f"{span[0]:,} to {span[1]:,}, what {con.length} bytes hold") from None
    return con.length


def _int_range(fmtstr: str) -> tuple[int, int] | None:
    """The values an integer ``struct`` format holds (``"<H"``: 0 to 65,535); ``None`` for others."""
    code = fmtstr[-1]
    if code not in "bhilqBHILQ":
        return None
    bits = 8 * struct.calcsize(fmtstr)
    return (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if code.islower() else (0, (1 << bits) - 1)


def _format_integer(con: FormatField) -> Integer:
    """The integer a ``FormatField`` holds, read from its ``struct`` format (``"<H"``)."""
    if con.fmtstr[-1] not in "bhilqBHILQ" or con.fmtstr[0] not in "<>":
        raise SchemaError(f"FormatField {con.fmtstr!r} is not an integer of a byte order (the schema uses "
                          "Float32 for FLOATs)")
    return Integer(con.length, con.fmtstr[-1].islower(), "little" if con.fmtstr[0] == "<" else "big")


def _size_bytes(con, obj, context, path, size_of):
    length = evaluate(con.length, context)
    if not isinstance(obj, (bytes, bytearray)) or len(obj) != length:
        raise FieldError(f"expected {count(length, 'byte')}, got {obj!r}", path=path)
    return length


def _size_switch(con, obj, context, path, size_of):
    return size_of(con.cases.get(evaluate(con.keyfunc, context), con.default), obj, context, path)


BLOCKS: dict[type, Block] = {
    b.cls: b
    for b in (
        declared(kinds.Record, "Record", "a record: a struct whose value is a dataclass; its children are the fields",
                 lambda con: list(con.subcon.subcons)),
        declared(Struct, "Struct", "fields one after another", lambda con: list(con.subcons),
                 size=_size_struct, same_in_every_version=True),
        declared(Renamed, "Renamed", "a field's name and description", passes_through=True, parts=("subcon",),
                 size=_size_renamed),
        declared(kinds.Hinted, "Hinted", "a field's plausible values (sodschema.format.hints)"),
        declared(kinds.Guard, "Guard", "a field present only under a condition (a version set, a node type)"),
        declared(kinds.ByVersion, "ByVersion", "a field whose type or record changes with the version",
                 lambda con: con.alternatives()),
        declared(kinds.Count, "Count", "a count, written from the length of the field it counts"),
        declared(kinds.Items, "Items", "a counted list of records"),
        declared(Switch, "Switch", "one of several types, chosen by an earlier field",
                 lambda con: [*con.cases.values(), con.default], size=_size_switch, same_in_every_version=True),
        declared(kinds.IntEnumField, "IntEnumField", "an integer whose known values are an enumeration"),
        declared(FormatField, "FormatField", "a fixed-size integer (UINT8, UINT16, UINT32)", leaf=True,
                 size=_size_format, same_in_every_version=True, holds=Integer, value=_format_integer),
        declared(kinds.Float32, "Float32", "a FLOAT, kept bit for bit"),
        declared(kinds.Identifier, "Identifier", "an IDENTIFIER: a length, then that many bytes of text"),
        declared(kinds.BulkArray, "BulkArray", "a numpy array of fixed-size items"),
        declared(Bytes, "Bytes", "a fixed number of raw bytes", leaf=True, size=_size_bytes, same_in_every_version=True,
                 holds=Raw, value=lambda con: Raw(con.length)),
        declared(type(GreedyBytes), "GreedyBytes", "raw bytes to the end of the data", leaf=True,
                 size=lambda con, obj, context, path, size_of: len(obj), same_in_every_version=True,
                 holds=Raw, value=lambda con: Raw()),
        declared(kinds.Magic, "Magic", "one of several constant byte strings"),
        declared(kinds.VersionField, "VersionField", "the version FLOAT, decided by its bits"),
        declared(kinds.Unknown, "Unknown", "a case the format does not define: refused"),
        declared(kinds.FixedText, "FixedText", "a NUL-terminated name in a fixed number of bytes"),
        declared(kinds.Ciphered, "Ciphered", "bytes stored ciphered: 32-bit words XORed with a key"),
        declared(kinds.At, "At", "a field stored at the offset an earlier field gives"),
        declared(kinds.Placed, "Placed", "an offset, written from where the layout places a field"),
        declared(kinds.Directory, "Directory", "records listed in a chain of directory blocks"),
    )
}
"""Every building block a schema may use, by construct class, with what each declares."""


class SchemaError(Exception):
    """The schema holds something a walker cannot walk: a fault of the schema or the tool."""


class UnknownBlock(SchemaError):
    """A construct class that is not a block of the vocabulary (:data:`BLOCKS`)."""


class MissingRule(SchemaError):
    """A walker with no rule for a block of the vocabulary."""


def block_of(con: Any) -> Block:
    """The block ``con`` is; :class:`UnknownBlock` for a class outside the vocabulary."""
    block = BLOCKS.get(type(con))
    if block is None:
        raise UnknownBlock(f"{type(con).__name__} is not a building block of the schema vocabulary "
                           f"(sodschema.format.walk.BLOCKS)")
    return block


_VALUES: dict[int, tuple[Any, Any]] = {}


def value_of(con: Any) -> Any:
    """The kind of value the leaf ``con`` holds, with its parameters (``Integer(2)`` for a
    UINT16): what its block's ``value`` reads from it, once per construct."""
    found = _VALUES.get(id(con))
    if found is None:
        block = block_of(con)
        if block.value is None:
            raise SchemaError(f"the block {block.name} declares no kind of value")
        found = _VALUES[id(con)] = (con, block.value(con))
    return found[1]


def reachable(schema: Any) -> list[type]:
    """The block classes ``schema`` uses, in the order first met."""
    found: dict[type, None] = {}
    seen: set[int] = set()
    todo = [schema]
    while todo:
        con = todo.pop()
        if id(con) in seen:
            continue
        seen.add(id(con))
        block = block_of(con)
        found.setdefault(block.cls)
        todo.extend(reversed(block.children(con)))
    return list(found)
