"""One way to walk the schema: the walker base and the one walk of this layer, one version's schema.

Every tool that reads the schema (the size walk, the fast path, the JSON form, the strategies,
``explain``, the docs, the Kaitai export, version conversion) stands on this module, and
imports what it needs of the walker layer from here:

* :data:`BLOCKS`, the closed vocabulary, with what each block declares (a leaf and the kind of
  value it holds, its parts, its size ...): :mod:`sodschema.format.vocabulary`.
* :class:`Walker`, the base of every walker, here: a table of rules per block, one rule per
  kind of value a leaf holds, a dispatch by the block's class, and the rule a block's
  declaration gives where the tables have none.
* :class:`Field`, one view of a field, :func:`fields_of`, and :func:`record_context`, the
  context a record's fields see (the shape construct's ``Struct`` makes, so ``this.``
  expressions and version sets evaluate alike): :mod:`sodschema.format.fieldview`.
* One translator of ``this.`` expressions with three outputs: Python source
  (:func:`expr_python`, for generated code), Kaitai (:func:`expr_kaitai`) and words
  (:func:`expr_words`, for the docs): :mod:`sodschema.format.expressions`.
* :func:`resolve`, here, a version's schema with its version guards decided and every
  ``ByVersion`` replaced by the version's own construct (a walker whose rules are for one
  version checks itself against it, so the walker base and this walk are one module).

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
from typing import Any, Callable, ClassVar, Iterator

from construct import Rebuild, Struct, Switch

from . import kinds
from .expressions import Code, EnumOf, Scope, expr_kaitai, expr_python, expr_words, kaitai_name, path_of, source
from .fieldview import Field, fields_of, record_context, root_context, unwrap
from .versions import VersionSet, supported
from .vocabulary import (
    BLOCKS,
    TEXT,
    Block,
    MissingRule,
    SchemaError,
    UnknownBlock,
    block_of,
    declared,
    reachable,
    value_of,
)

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
    "EnumOf",
    "source",
    "path_of",
    "expr_python",
    "expr_kaitai",
    "expr_words",
    "kaitai_name",
    "resolve",
    "decided",
    "records_in",
]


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
