"""One way to walk the schema: its building blocks, a walker base, fields, expressions, versions.

Every tool that reads the schema (the size walk, the fast path, the JSON form, the strategies,
``explain``, the docs, the Kaitai export, version conversion) stands on this module:

* :data:`BLOCKS`, the closed vocabulary: every building block a schema may use, each with its
  children. A construct class not listed here is not part of the vocabulary, and a walker
  meeting one fails loudly (:class:`UnknownBlock`), as does a walker with no rule for a block
  (:class:`MissingRule`). :func:`reachable` lists the blocks a schema uses.
* :class:`Walker`, the base of every walker: a table of rules per block, a dispatch by the
  block's class, and :func:`record_context`, the context a record's fields see (the same
  shape construct's ``Struct`` makes, so ``this.`` expressions and version sets evaluate alike).
* :class:`Field`, one view of a field: its name, construct, conditions, version set, hint,
  description and the field it counts; :func:`fields_of` gives them for a record.
* One translator of ``this.`` expressions with three outputs: Python source
  (:func:`expr_python`, for generated code), Kaitai (:func:`expr_kaitai`) and words
  (:func:`expr_words`, for the docs).
* :func:`resolve`, a version's schema with its version guards decided and every ``ByVersion``
  replaced by the version's own construct.

>>> from construct import Int16ul
>>> block_of(Int16ul).name
'FormatField'
>>> from sodschema.format.schema import SOD
>>> {"Record", "Guard", "ByVersion", "Count"} <= {BLOCKS[cls].name for cls in reachable(SOD)}
True
>>> resolve(SOD, "1.8") is resolve(SOD, "1.8")      # one resolved copy per version
True
"""

from __future__ import annotations

import copy
import enum
import operator
import re
import struct
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Iterator

from construct import Bytes, Container, FormatField, GreedyBytes, Rebuild, Renamed, Struct, Switch, evaluate
from construct.expr import BinExpr, Path, UniExpr

from . import kinds
from ..base.errors import OutOfRangeError
from ..base.words import count
from .hints import Hint
from .blocks import FieldError, OptIn, look_through
from .valuekinds import Integer, Raw, Text, text_of
from .versions import VersionSet, supported, version_named

__all__ = [
    "Block",
    "BLOCKS",
    "TEXT",
    "declared",
    "block_of",
    "value_of",
    "reachable",
    "SchemaError",
    "UnknownBlock",
    "MissingRule",
    "Walker",
    "WALKERS",
    "root_context",
    "record_context",
    "Field",
    "fields_of",
    "unwrap",
    "Code",
    "Scope",
    "path_of",
    "expr_python",
    "expr_kaitai",
    "expr_words",
    "resolve",
    "decided",
]


# --------------------------------------------------------------------------------------------
# the vocabulary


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
        declared(kinds.FixedText, "FixedText", "a NUL-terminated name in a fixed number of bytes", holds=Text),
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


# --------------------------------------------------------------------------------------------
# the walker base


WALKERS: list[type["Walker"]] = []
"""Every walker class, in the order defined (the vocabulary test checks each)."""


class Walker:
    """The base of a schema walker: a rule per block, dispatched by the block's class.

    A subclass fills :attr:`rules` (``{block class: function(walker, con, *args)}``) and calls
    :meth:`visit`. A walker that keeps no state of its own (the size walk, the JSON form, the
    docs' wordings) may hold plain functions ``rule(con, *args)`` and find them with
    :meth:`rule_for`: the table, the check and the error are the same.

    Where the table has no rule for a block, the walker takes the rule of what the block
    declares (:class:`Block`): for a leaf, the rule of the kind of value it holds, from
    :attr:`values` (``{Integer: rule, Float: rule, Raw: rule, Text: rule}``; the rule reads
    the kind's parameters with :func:`value_of`); else :meth:`kind_rule` gives it (a leaf, a
    block the same in every version, one the fast path declines ...). A block that passes its value
    through (``Renamed``, ``Hinted``), or is in :attr:`through`, is then looked through: the
    rule of the construct inside it applies, with the same arguments (as construct's
    ``Subconstruct`` passes parse, build and sizeof to its inner construct). So a walker's
    table holds only the blocks that need a rule of their own in that walker. A walker whose
    :attr:`resolved` is true walks the output of :func:`resolve`, so it never meets a
    ``ByVersion``.
    """

    name: ClassVar[str] = "walker"
    """What the walker makes, for error messages: ``"sizeof"``, ``"JSON"``, ``"Kaitai"`` ..."""
    resolved: ClassVar[bool] = False
    rules: ClassVar[dict[type, Callable[..., Any]]] = {}
    values: ClassVar[dict[type, Callable[..., Any]]] = {}
    """One rule per kind of value a leaf holds (:mod:`sodschema.format.valuekinds`), for the
    leaves :attr:`rules` does not name."""
    through: ClassVar[frozenset[type]] = frozenset()
    """Blocks this walker looks through where it has no rule, beside those that pass their
    value through: a walker that does not care about a field's condition or its being a
    count adds ``Guard`` or ``Count``."""

    def __init_subclass__(cls, register: bool = True, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls.rules = dict(cls.rules)
        cls.values = dict(cls.values)
        cls._by_kind = {}
        if register:  # every tool's walker; a test's own walker passes register=False
            WALKERS.append(cls)

    @classmethod
    def kind_rule(cls, block: Block) -> Callable[..., Any] | None:
        """The rule for a block this walker's table does not name, from what the block
        declares; None where its declaration gives this walker no rule."""
        return None

    @classmethod
    def declared_rule(cls, block: Block) -> Callable[..., Any] | None:
        """The rule a block's declaration gives this walker: its kind of value's rule in
        :attr:`values`, else :meth:`kind_rule`'s."""
        rule = cls.values.get(block.holds) if block.holds is not None else None
        return rule if rule is not None else cls.kind_rule(block)

    _by_kind: ClassVar[dict[type, Callable[..., Any] | None]] = {}

    @classmethod
    def _rule(cls, con: Any) -> Callable[..., Any] | None:
        kind = type(con)
        rule = cls.rules.get(kind)
        if rule is None and kind in BLOCKS:
            if kind not in cls._by_kind:
                cls._by_kind[kind] = cls.declared_rule(BLOCKS[kind])
            rule = cls._by_kind[kind]
        return rule

    @classmethod
    def looks_through(cls, block: type) -> bool:
        """Whether this walker looks through ``block`` where it has no rule for it."""
        return block in cls.through or (block in BLOCKS and BLOCKS[block].passes_through)

    @classmethod
    def rule_for(cls, con: Any) -> tuple[Any, Callable[..., Any]]:
        """The rule for ``con`` and the construct it applies to: ``con`` itself, or the
        construct inside the blocks this walker looks through."""
        while True:
            rule = cls._rule(con)
            if rule is not None:
                return con, rule
            if not cls.looks_through(type(con)):
                raise cls.missing(con)
            con = con.subcon

    def visit(self, con: Any, *args: Any) -> Any:
        con, rule = self.rule_for(con)
        return rule(self, con, *args)

    @classmethod
    def missing(cls, con: Any) -> SchemaError:
        """The error for a construct this walker has no rule for."""
        block = block_of(con) if type(con) in BLOCKS else None
        if block is None:
            return UnknownBlock(f"the {cls.name} walker ({cls.__name__}) met {type(con).__name__}, which is "
                                "not a building block of the schema vocabulary (sodschema.format.walk.BLOCKS)")
        return MissingRule(f"the {cls.name} walker ({cls.__name__}) has no rule for the block {block.name}")

    @classmethod
    def check(cls, schema: Any) -> None:
        """Raise :class:`MissingRule` naming the first block of ``schema`` this walker lacks
        (a block it looks through counts as known)."""
        schemas = [resolve(schema, v) for v in supported()] if cls.resolved else [schema]
        for s in schemas:
            for block in reachable(s):
                if cls.rules.get(block) is None and cls.declared_rule(BLOCKS[block]) is None \
                        and not cls.looks_through(block):
                    raise MissingRule(f"the {cls.name} walker ({cls.__name__}) has no rule for the block "
                                      f"{BLOCKS[block].name}")


def root_context(*, parsing: bool = False, building: bool = False, sizing: bool = False,
                 params: Any = None, **values: Any) -> Container:
    """The context a whole file is walked in (construct's top-level context)."""
    return Container(_parsing=parsing, _building=building, _sizing=sizing,
                     _params=Container() if params is None else params, **values)


def record_context(parent: Container | None, values: Any = None, *, io: Any = None,
                   subcons: Any = None) -> Container:
    """The context a record's fields see: the shape construct's ``Struct`` gives it.

    ``_`` is the enclosing context, ``_root`` the outermost record's (where the version is),
    ``_params`` the parse options; ``values`` are the record's fields known so far.
    """
    if parent is None:
        parent = root_context()
    inner = Container(_=parent, _params=parent.get("_params"), _root=None,
                      _parsing=parent.get("_parsing", False), _building=parent.get("_building", False),
                      _sizing=parent.get("_sizing", False), _subcons=subcons, _io=io,
                      _index=parent.get("_index"))
    inner._root = parent.get("_root") or inner
    if values:
        inner.update(values)
    return inner


# --------------------------------------------------------------------------------------------
# one view of a field


@dataclass(frozen=True, eq=False)
class Field:
    """One field of a record as the schema declares it."""

    name: str
    """The field's name; empty for a nameless part of a struct."""
    con: Any
    """The field's construct under its ``Renamed``, ``Hinted`` and ``Guard`` wrappers."""
    declared: Any
    """The field as the struct holds it (with every wrapper)."""
    conditions: tuple[Any, ...]
    """Guard conditions, outermost first: ``VersionSet``s or construct expressions."""
    hint: Hint
    """The hints on the way down, merged (inner, more general, first)."""
    doc: str

    @property
    def versions(self) -> VersionSet | None:
        """The version set of this field, or None when every version has it."""
        sets = [c for c in self.conditions if isinstance(c, VersionSet)]
        if not sets:
            return None
        names = set(supported())
        for s in sets:
            names &= s.names
        return VersionSet(names)

    @property
    def other_conditions(self) -> tuple[Any, ...]:
        """The conditions that are not version sets (a node type, a parse option)."""
        return tuple(c for c in self.conditions if not isinstance(c, VersionSet))

    @property
    def counts(self) -> str | None:
        """The name of the field this count counts; None for a field that is not a count."""
        return self.con.of if isinstance(self.con, kinds.Count) else None

    @property
    def places(self) -> str | None:
        """The name of the field this offset places; None for a field that is not an offset."""
        return self.con.of if isinstance(self.con, kinds.Placed) else None

    @property
    def derived(self) -> bool:
        """Whether build derives the value (a count, an offset): the user never sets it."""
        return isinstance(self.con, (kinds.Count, kinds.Placed))

    @property
    def public(self) -> bool:
        """Named and not derived: a field of the record's dataclass."""
        return bool(self.name) and not self.name.startswith("_") and not self.derived


def unwrap(con: Any) -> tuple[Any, tuple[Any, ...], Hint]:
    """The construct under ``Renamed``/``Hinted``/``Guard`` wrappers, the guards' conditions
    (outermost first) and the hints merged (:func:`~sodschema.format.blocks.look_through`)."""
    seen = look_through(con)
    hint = Hint()
    for h in reversed(seen.hints):
        hint = hint.merged(h)
    return seen.inner, tuple(g.condition for g in seen.guards), hint


_FIELDS: dict[int, tuple[Any, list[Field]]] = {}


def fields_of(con: Any) -> list[Field]:
    """The fields of a record (or a struct), in the order of the bytes."""
    struct = con.subcon if isinstance(con, kinds.Record) else con
    found = _FIELDS.get(id(struct))
    if found is None:
        out = []
        for sc in struct.subcons:
            inner, conditions, hint = unwrap(sc)
            out.append(Field(sc.name or "", inner, sc, conditions, hint, getattr(sc, "docs", "") or ""))
        found = _FIELDS[id(struct)] = (struct, out)
    return found[1]


# --------------------------------------------------------------------------------------------
# expressions: one translator, three outputs


class _Keys:
    def __init__(self, keys: tuple = ()) -> None:
        self.keys = keys

    def __getitem__(self, key: Any) -> "_Keys":
        return _Keys((*self.keys, key))


def path_of(expr: Any) -> tuple[str, ...] | None:
    """The names of a ``this.`` path (``this._.vertex_count`` -> ``("_", "vertex_count")``);
    None for anything else. Read by calling the path on a recorder, its public behaviour."""
    if type(expr) is not Path:
        return None
    got = expr(_Keys())
    return got.keys if isinstance(got, _Keys) else None


_PYTHON_OPS = {
    operator.eq: "==", operator.ne: "!=", operator.lt: "<", operator.le: "<=",
    operator.gt: ">", operator.ge: ">=", operator.add: "+", operator.sub: "-",
    operator.mul: "*", operator.floordiv: "//", operator.mod: "%",
    operator.and_: "&", operator.or_: "|", operator.xor: "^",
}
_PYTHON_UNARY = {operator.neg: "-", operator.not_: "not ", operator.inv: "~"}
_WORD_OPS = {operator.eq: "==", operator.ne: "!=", operator.lt: "<", operator.le: "<=",
             operator.gt: ">", operator.ge: ">=", operator.and_: "and", operator.or_: "or"}
_KAITAI_OPS = dict(_WORD_OPS)


class Code:
    """A value known only at run time, as Python source (a local, or an expression)."""

    def __init__(self, src: str) -> None:
        self.src = src


class Scope(dict):
    """What an expression sees when translated to Python: the record's fields as static
    values or :class:`Code`, ``_`` the enclosing scope, ``_root`` (the version name),
    ``_parsing`` and ``_params`` (the parse options). A name it does not hold is a
    :class:`SchemaError`."""

    def __missing__(self, key: Any) -> Any:
        raise SchemaError(f"an expression reads {key!r}, which is not known where it is used")


def _literal(value: Any) -> str:
    if type(value) in (int, bool, str, bytes, float) or value is None:
        return repr(value)
    raise SchemaError(f"constant {value!r} in an expression")


def source(value: Any) -> str:
    """Python source of a translated value: a :class:`Code`'s text or a literal."""
    return value.src if isinstance(value, Code) else _literal(value)


def expr_python(expr: Any, scope: Scope) -> Any:
    """``expr`` over ``scope``: a static bool or int where it is decided, else :class:`Code`.

    Only the expressions of the vocabulary translate (``this.`` paths and operators, version
    sets, parse options); anything else is a :class:`SchemaError`.
    """
    if type(expr) in (int, bool):
        return expr
    if isinstance(expr, VersionSet):
        return scope["_root"]["version"] in expr.names
    if isinstance(expr, OptIn):
        if scope["_parsing"]:
            return scope["_params"].get(expr.option) == expr.value
        held = scope[expr.name]
        return False if held is None else Code(f"({held.src} is not None)")
    parts = path_of(expr)
    if parts is not None:
        value: Any = scope
        for part in parts:
            if not isinstance(value, dict):
                raise SchemaError(f"path {expr!r}")
            value = value[part]
        if isinstance(value, (Code, dict)) or type(value) in (int, bool, str):
            return value
        raise SchemaError(f"path {expr!r} gives {value!r}")
    if type(expr) is BinExpr and expr.op in _PYTHON_OPS:
        lhs, rhs = expr_python(expr.lhs, scope), expr_python(expr.rhs, scope)
        if not isinstance(lhs, Code) and not isinstance(rhs, Code):
            return expr.op(lhs, rhs)
        return Code(f"({source(lhs)} {_PYTHON_OPS[expr.op]} {source(rhs)})")
    if type(expr) is UniExpr and expr.op in _PYTHON_UNARY:
        operand = expr_python(expr.operand, scope)
        if not isinstance(operand, Code):
            return expr.op(operand)
        return Code(f"({_PYTHON_UNARY[expr.op]}{operand.src})")
    raise SchemaError(f"no Python translation of the expression {expr!r}")


EnumOf = Callable[[str], "type[enum.IntEnum] | None"]


def expr_words(expr: Any, enum_of: EnumOf | None = None) -> str:
    """``expr`` in plain words: ``this.vertex_count`` -> ``vertex_count``, ``node_type == 1
    (MESH)``, ``version 1.9 and later``. ``enum_of(name)`` names the enumeration of a field."""
    parts = path_of(expr)
    if parts is not None:
        return ".".join(parts)
    if isinstance(expr, BinExpr):
        lhs, rhs = expr_words(expr.lhs, enum_of), expr_words(expr.rhs, enum_of)
        text = f"{lhs} {_WORD_OPS.get(expr.op, str(expr.op))} {rhs}"
        enum_type = enum_of(lhs) if enum_of is not None and path_of(expr.lhs) is not None else None
        if enum_type is not None and isinstance(expr.rhs, int):
            try:
                text += f" ({enum_type(expr.rhs).name})"
            except ValueError:
                pass
        return text
    if isinstance(expr, VersionSet):
        return f"version {expr.describe()}"
    if isinstance(expr, OptIn):
        return f"only when parsed with {expr.option}={expr.value!r}"
    return str(expr)


def kaitai_name(name: str) -> str:
    """``LIGHTING_MATERIAL`` / ``LightingModel`` -> ``lighting_material`` / ``lighting_model``."""
    return re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", name).lower()


def _kaitai_versions(versions: VersionSet, bits: str) -> str:
    """A version set as comparisons of the version bits, one range per run of versions
    (positive float32 bit patterns sort like the floats)."""
    names = versions.supported()
    order = supported()
    if not names:
        return "false"
    runs: list[list[str]] = []
    for name in order:
        if name in names:
            if runs and runs[-1][-1] == order[order.index(name) - 1]:
                runs[-1].append(name)
            else:
                runs.append([name])
    parts = []
    for run in runs:
        bounds = []
        if run[0] != order[0]:
            bounds.append(f"{bits} >= 0x{version_named(run[0]).bits:08x}")
        if run[-1] != order[-1]:
            bounds.append(f"{bits} <= 0x{version_named(run[-1]).bits:08x}")
        parts.append(" and ".join(bounds) if bounds else "true")
    return " or ".join(f"({p})" if len(parts) > 1 and " and " in p else p for p in parts)


def expr_kaitai(expr: Any, enum_of: EnumOf | None = None, *, version_bits: str) -> str:
    """``expr`` as a Kaitai expression: ``_`` is ``_parent``, an enum value its ``enum::member``,
    a version set comparisons of ``version_bits`` (where the spec reads the version's raw
    bits). A :class:`SchemaError` where Kaitai has no translation."""
    if isinstance(expr, VersionSet):
        return _kaitai_versions(expr, version_bits)
    parts = path_of(expr)
    if parts is not None:
        return ".".join("_parent" if part == "_" else part for part in parts)
    if isinstance(expr, BinExpr):
        op = _KAITAI_OPS.get(expr.op)
        if op is None:
            raise SchemaError(f"no Kaitai operator for {expr_words(expr)}")
        lhs = expr_kaitai(expr.lhs, enum_of, version_bits=version_bits)
        rhs = expr_kaitai(expr.rhs, enum_of, version_bits=version_bits)
        enum_type = enum_of(lhs) if enum_of is not None and path_of(expr.lhs) is not None else None
        if enum_type is not None and isinstance(expr.rhs, int):
            rhs = f"{kaitai_name(enum_type.__name__)}::{enum_type(expr.rhs).name.lower()}"
        return f"{lhs} {op} {rhs}"
    if isinstance(expr, bool):
        return "true" if expr else "false"
    if isinstance(expr, int):
        return str(expr)
    raise SchemaError(f"no Kaitai expression for {expr!r}")


# --------------------------------------------------------------------------------------------
# one version's schema


def decided(condition: Any, version: str) -> Any:
    """A guard's condition in ``version``: True or False for a version set, else unchanged."""
    if isinstance(condition, VersionSet):
        return version in condition.names
    return condition


class _Resolve(Walker):
    """A version's copy of a schema: version guards decided, ``ByVersion`` chosen."""

    name = "resolve"

    def __init__(self, version: str) -> None:
        self.version = version
        self.done: dict[int, Any] = {}

    def visit(self, con: Any, *args: Any) -> Any:
        got = self.done.get(id(con))
        if got is None:
            got = self.done[id(con)] = super().visit(con)
        return got

    @classmethod
    def kind_rule(cls, block: Block) -> Callable[..., Any] | None:
        if block.leaf:
            return _leaf
        return _rebuilt if block.parts else None


def _leaf(w: Walker, con: Any) -> Any:
    return con


def _rebuilt(w: _Resolve, con: Any) -> Any:
    """The block with its inner blocks (its ``parts``) resolved: itself where none changes."""
    names = block_of(con).parts
    inner = {name: w.visit(getattr(con, name)) for name in names}
    if all(inner[name] is getattr(con, name) for name in names):
        return con
    copied = copy.copy(con)
    for name, value in inner.items():
        setattr(copied, name, value)
    if "subcon" in names and not isinstance(con, Rebuild):  # as construct's Subconstruct sets it
        copied.flagbuildnone = copied.subcon.flagbuildnone
    return copied


def _resolve_record(w: _Resolve, con: kinds.Record) -> Any:
    struct = w.visit(con.subcon)
    return con if struct is con.subcon else kinds.Record(con.cls, struct)


def _resolve_struct(w: _Resolve, con: Struct) -> Any:
    subs = [w.visit(sc) for sc in con.subcons]
    return con if all(a is b for a, b in zip(subs, con.subcons)) else Struct(*subs)


def _resolve_guard(w: _Resolve, con: kinds.Guard) -> Any:
    sub, condition = w.visit(con.subcon), decided(con.condition, w.version)
    if sub is con.subcon and condition is con.condition:
        return con
    return kinds.Guard(condition, sub, con.absent)


def _resolve_switch(w: _Resolve, con: Switch) -> Any:
    cases = {k: w.visit(v) for k, v in con.cases.items()}
    default = w.visit(con.default)
    if default is con.default and all(cases[k] is con.cases[k] for k in cases):
        return con
    return Switch(con.keyfunc, cases, default)


_Resolve.rules.update({
    kinds.Record: _resolve_record,
    Struct: _resolve_struct,
    kinds.Guard: _resolve_guard,
    kinds.ByVersion: lambda w, con: w.visit(con.choice(w.version)),
    Switch: _resolve_switch,
})

_RESOLVED: dict[tuple[int, str], tuple[Any, Any]] = {}


def resolve(schema: Any, version: str) -> Any:
    """``schema`` as ``version`` has it: every ``Guard`` on a version set decided (its
    condition ``True`` or ``False``: the field is there, or is ``None``), every ``ByVersion``
    replaced by the version's construct. Parts that do not change are the schema's own
    objects; the result is made once per schema and version."""
    key = (id(schema), version)
    found = _RESOLVED.get(key)
    if found is None:
        found = _RESOLVED[key] = (schema, _Resolve(version).visit(schema))
    return found[1]


def records_in(con: Any) -> Iterator[kinds.Record]:
    """The records a field's construct holds (a list of them, one, the cases of a switch or
    of a ``ByVersion``), in byte order, without going into the records themselves."""
    con = unwrap(con)[0]
    if isinstance(con, kinds.Record):
        yield con
        return
    if isinstance(con, Struct):
        return
    for child in block_of(con).children(con):
        yield from records_in(child)
