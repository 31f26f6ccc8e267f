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

import enum
import operator
import re
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Iterator

from construct import Bytes, Container, FormatField, GreedyBytes, Renamed, Struct, Switch
from construct.expr import BinExpr, Path, UniExpr

from .hints import Hint, Hinted
from .primitives import (
    At,
    BulkArray,
    ByVersion,
    Ciphered,
    Count,
    Directory,
    FixedText,
    Float32,
    Guard,
    Identifier,
    IntEnumField,
    Items,
    Magic,
    OptIn,
    Placed,
    Unknown,
    VersionField,
    look_through,
)
from .records import Record
from .versions import VersionSet, supported, version_named

__all__ = [
    "Block",
    "BLOCKS",
    "block_of",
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


@dataclass(frozen=True)
class Block:
    """One building block a schema may use: its construct class and what it holds."""

    cls: type
    name: str
    what: str
    children: Callable[[Any], list]
    """The constructs this block holds that are blocks of their own (walked into)."""


def _none(con) -> list:
    return []


def _sub(con) -> list:
    return [con.subcon]


BLOCKS: dict[type, Block] = {
    b.cls: b
    for b in (
        Block(Record, "Record", "a record: a struct whose value is a dataclass; its children are the fields",
              lambda con: list(con.subcon.subcons)),
        Block(Struct, "Struct", "fields one after another", lambda con: list(con.subcons)),
        Block(Renamed, "Renamed", "a field's name and description", _sub),
        Block(Hinted, "Hinted", "a field's plausible values (sodschema.format.hints)", _sub),
        Block(Guard, "Guard", "a field present only under a condition (a version set, a node type)", _sub),
        Block(ByVersion, "ByVersion", "a field whose type or record changes with the version",
              lambda con: con.alternatives()),
        Block(Count, "Count", "a count, written from the length of the field it counts", _sub),
        Block(Items, "Items", "a counted list of records", _sub),
        Block(Switch, "Switch", "one of several types, chosen by an earlier field",
              lambda con: [*con.cases.values(), con.default]),
        Block(IntEnumField, "IntEnumField", "an integer whose known values are an enumeration", _sub),
        Block(FormatField, "FormatField", "a fixed-size integer (UINT8, UINT16, UINT32)", _none),
        Block(Float32, "Float32", "a FLOAT, kept bit for bit", _none),
        Block(Identifier, "Identifier", "an IDENTIFIER: a length, then that many bytes of text", _none),
        Block(BulkArray, "BulkArray", "a numpy array of fixed-size items", _none),
        Block(Bytes, "Bytes", "a fixed number of raw bytes", _none),
        Block(type(GreedyBytes), "GreedyBytes", "raw bytes to the end of the data", _none),
        Block(Magic, "Magic", "one of several constant byte strings", _none),
        Block(VersionField, "VersionField", "the version FLOAT, decided by its bits", _none),
        Block(Unknown, "Unknown", "a case the format does not define: refused", _none),
        Block(FixedText, "FixedText", "a NUL-terminated name in a fixed number of bytes", _none),
        Block(Ciphered, "Ciphered", "bytes stored ciphered: 32-bit words XORed with a key", _sub),
        Block(At, "At", "a field stored at the offset an earlier field gives", _sub),
        Block(Placed, "Placed", "an offset, written from where the layout places a field", _sub),
        Block(Directory, "Directory", "records listed in a chain of directory blocks",
              lambda con: [con.item, con.link]),
    )
}
"""Every building block a schema may use, by construct class."""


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
    :meth:`rule_for`: the table, the check and the error are the same. A block in
    :attr:`through` that the walker has no rule for is looked through: the rule of the
    construct inside it applies, with the same arguments (as construct's ``Subconstruct``
    passes parse, build and sizeof to its inner construct). A walker whose :attr:`resolved`
    is true walks the output of :func:`resolve`, so it never meets a ``ByVersion``.
    """

    name: ClassVar[str] = "walker"
    """What the walker makes, for error messages: ``"sizeof"``, ``"JSON"``, ``"Kaitai"`` ..."""
    resolved: ClassVar[bool] = False
    rules: ClassVar[dict[type, Callable[..., Any]]] = {}
    through: ClassVar[frozenset[type]] = frozenset({Renamed, Hinted})
    """The wrappers this walker looks through where it has no rule of its own: by default a
    field's name and its hints, which change nothing of its value. A walker that also does
    not care about a field's condition or its being a count adds ``Guard`` or ``Count``."""

    def __init_subclass__(cls, register: bool = True, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls.rules = dict(cls.rules)
        if register:  # every tool's walker; a test's own walker passes register=False
            WALKERS.append(cls)

    @classmethod
    def rule_for(cls, con: Any) -> tuple[Any, Callable[..., Any]]:
        """The rule for ``con`` and the construct it applies to: ``con`` itself, or the
        construct inside the wrappers of :attr:`through` that have no rule here."""
        rules = cls.rules
        while True:
            rule = rules.get(type(con))
            if rule is not None:
                return con, rule
            if type(con) not in cls.through:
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
                if block not in cls.rules and block not in cls.through:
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
        return self.con.of if isinstance(self.con, Count) else None

    @property
    def places(self) -> str | None:
        """The name of the field this offset places; None for a field that is not an offset."""
        return self.con.of if isinstance(self.con, Placed) else None

    @property
    def derived(self) -> bool:
        """Whether build derives the value (a count, an offset): the user never sets it."""
        return isinstance(self.con, (Count, Placed))

    @property
    def public(self) -> bool:
        """Named and not derived: a field of the record's dataclass."""
        return bool(self.name) and not self.name.startswith("_") and not self.derived


def unwrap(con: Any) -> tuple[Any, tuple[Any, ...], Hint]:
    """The construct under ``Renamed``/``Hinted``/``Guard`` wrappers, the guards' conditions
    (outermost first) and the hints merged (:func:`~sodschema.format.primitives.look_through`)."""
    seen = look_through(con)
    hint = Hint()
    for h in reversed(seen.hints):
        hint = hint.merged(h)
    return seen.inner, tuple(g.condition for g in seen.guards), hint


_FIELDS: dict[int, tuple[Any, list[Field]]] = {}


def fields_of(con: Any) -> list[Field]:
    """The fields of a record (or a struct), in the order of the bytes."""
    struct = con.subcon if isinstance(con, Record) else con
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


def _resolve_record(w: _Resolve, con: Record) -> Any:
    struct = w.visit(con.subcon)
    return con if struct is con.subcon else Record(con.cls, struct)


def _resolve_struct(w: _Resolve, con: Struct) -> Any:
    subs = [w.visit(sc) for sc in con.subcons]
    return con if all(a is b for a, b in zip(subs, con.subcons)) else Struct(*subs)


def _resolve_renamed(w: _Resolve, con: Renamed) -> Any:
    sub = w.visit(con.subcon)
    return con if sub is con.subcon else Renamed(sub, newname=con.name, newdocs=con.docs)


def _resolve_hinted(w: _Resolve, con: Hinted) -> Any:
    sub = w.visit(con.subcon)
    return con if sub is con.subcon else Hinted(sub, con.hint)


def _resolve_guard(w: _Resolve, con: Guard) -> Any:
    sub, condition = w.visit(con.subcon), decided(con.condition, w.version)
    if sub is con.subcon and condition is con.condition:
        return con
    return Guard(condition, sub, con.absent)


def _resolve_count(w: _Resolve, con: Count) -> Any:
    sub = w.visit(con.subcon)
    return con if sub is con.subcon else Count(sub, con.of)


def _resolve_items(w: _Resolve, con: Items) -> Any:
    sub = w.visit(con.subcon)
    return con if sub is con.subcon else Items(con.count, sub)


def _resolve_switch(w: _Resolve, con: Switch) -> Any:
    cases = {k: w.visit(v) for k, v in con.cases.items()}
    default = w.visit(con.default)
    if default is con.default and all(cases[k] is con.cases[k] for k in cases):
        return con
    return Switch(con.keyfunc, cases, default)


def _resolve_enum(w: _Resolve, con: IntEnumField) -> Any:
    sub = w.visit(con.subcon)
    return con if sub is con.subcon else IntEnumField(sub, con.enum_type)


def _leaf(w: Walker, con: Any) -> Any:
    return con


def _resolve_ciphered(w: _Resolve, con: Ciphered) -> Any:
    sub = w.visit(con.subcon)
    return con if sub is con.subcon else Ciphered(con.key, sub)


def _resolve_at(w: _Resolve, con: At) -> Any:
    sub = w.visit(con.subcon)
    return con if sub is con.subcon else At(con.offset, sub)


def _resolve_placed(w: _Resolve, con: Placed) -> Any:
    sub = w.visit(con.subcon)
    return con if sub is con.subcon else Placed(sub, con.of, follows=con.follows)


def _resolve_directory(w: _Resolve, con: Directory) -> Any:
    item, link = w.visit(con.item), w.visit(con.link)
    if item is con.item and link is con.link:
        return con
    return Directory(con.first, con.count, con.per_block, item, link)


_Resolve.rules.update({
    Record: _resolve_record,
    Struct: _resolve_struct,
    Renamed: _resolve_renamed,
    Hinted: _resolve_hinted,
    Guard: _resolve_guard,
    ByVersion: lambda w, con: w.visit(con.choice(w.version)),
    Count: _resolve_count,
    Items: _resolve_items,
    Switch: _resolve_switch,
    IntEnumField: _resolve_enum,
    Ciphered: _resolve_ciphered,
    At: _resolve_at,
    Placed: _resolve_placed,
    Directory: _resolve_directory,
    **{cls: _leaf for cls in (FormatField, Float32, Identifier, BulkArray, Bytes, type(GreedyBytes), Magic,
                              VersionField, Unknown, FixedText)},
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


def records_in(con: Any) -> Iterator[Record]:
    """The records a field's construct holds (a list of them, one, the cases of a switch or
    of a ``ByVersion``), in byte order, without going into the records themselves."""
    con = unwrap(con)[0]
    if isinstance(con, Record):
        yield con
        return
    if isinstance(con, Struct):
        return
    for child in block_of(con).children(con):
        yield from records_in(child)
