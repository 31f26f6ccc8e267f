"""One view of a field of a record, and the context a record's fields see.

:class:`Field` is a field as the schema declares it: its name, its construct under its
wrappers, its conditions and version set, its hints, its description and the field it counts;
:func:`fields_of` gives them for a record. :func:`record_context` makes the context a
record's fields see (the shape construct's ``Struct`` makes, so ``this.`` expressions and
version sets evaluate alike); :func:`root_context` the context of a whole file.

>>> from sodschema.format.schema import SOD
>>> fields_of(SOD)[0].name, fields_of(SOD)[0].public
('magic', True)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from construct import Container

from . import kinds
from .blocks import look_through
from .hints import Hint
from .versions import VersionSet, supported

__all__ = ["root_context", "record_context", "Field", "unwrap", "fields_of"]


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
