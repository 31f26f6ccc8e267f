"""Hints: what a field's type does not say about its plausible values, kept beside the field.

A field's type says what the layout can hold (any UINT16, any bytes in a name). Some fields
need more to make a file the game could load: a face index below the vertex count, a parent
that names an earlier node, a name in the game's character set. That knowledge is written in
the schema, on the field, as a :class:`Hint` carried by :class:`Hinted`::

    "parent" / Hinted(IDENTIFIER, refers_to="nodes.name", root=True) * "name of the parent node"

``Hinted`` is a ``Renamed`` with no name of its own, so parsing, building, sizing, construct's
compiler and every schema walker that looks through ``Renamed`` see the field exactly as if it
were not there. Only readers that ask for ``hint`` (the Hypothesis strategies) use it.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

from construct import Renamed

__all__ = ["Hint", "Hinted", "hint_of"]


@dataclass(frozen=True)
class Hint:
    """Plausible values of one field. Every part is optional; unset parts say nothing."""

    text: str | None = None
    """The characters a plausible identifier is made of."""
    min_length: int | None = None
    """The shortest plausible identifier (1: never the null identifier)."""
    values: tuple[Any, ...] = ()
    """Plausible values, as the parsed field holds them (names, flag words, small ints)."""
    refers_to: str | None = None
    """``"list.field"``: the value is ``field`` of an item of the nearest enclosing ``list``
    (only items built before this one, so references always point backwards in the file)."""
    root: bool = False
    """With ``refers_to``: the first item of its list is null (the root), every later one refers."""
    optional: bool = False
    """With ``refers_to``: the null identifier is plausible too ("null means default")."""
    unique: bool = False
    """The value differs from the same field of every earlier item of the list."""
    indexes: tuple[str, ...] = ()
    """Bulk indices: column ``i`` of the last axis is an index into the nearest enclosing
    field ``indexes[i]`` (an index below that field's length)."""
    floats: tuple[float, float] | None = None
    """Plausible range of a float field or of every float of a float array."""
    rotation: bool = False
    """Items of shape (4, 3) are transforms: the first three rows an orthonormal right-handed
    basis (a rotation), the last a position (within ``floats`` when given)."""
    size: str | None = None
    """The size knob that bounds the length of this list or array (``nodes``, ``vertices``)."""
    items: tuple[int, int] | None = None
    """Plausible (fewest, most) items of a list or array, within the size knob."""
    default: Any = None
    """The value a record made without this field gets, and what version conversion gives a
    field the source version lacks. Immutable: a tuple stands for an array of the field's
    type or an empty list; a function stands for a value that depends on the version (it is
    called with the version name). ``None``: the field has no default (it must be given, or
    it is absent)."""

    def merged(self, other: "Hint") -> "Hint":
        """This hint with the parts ``other`` sets (the inner, more general hint is ``self``)."""
        changes = {f.name: getattr(other, f.name) for f in fields(other)
                   if getattr(other, f.name) != f.default}
        return replace(self, **changes)


class Hinted(Renamed):
    """A field with a :class:`Hint`: a nameless ``Renamed``, so everything else looks through it."""

    def __init__(self, subcon, hint: Hint | None = None, **parts: Any) -> None:
        super().__init__(subcon)
        self.hint = Hint(**parts) if hint is None else hint.merged(Hint(**parts))

    # Renamed adds its name to the error path; a hint has none, so the path passes unchanged.
    def _parse(self, stream, context, path):
        return self.subcon._parsereport(stream, context, path)

    def _build(self, obj, stream, context, path):
        return self.subcon._build(obj, stream, context, path)

    def _sizeof(self, context, path):
        return self.subcon._sizeof(context, path)

    def __repr__(self) -> str:
        return f"<Hinted {self.hint}>"


def hint_of(con) -> Hint | None:
    """The hint carried by ``con`` itself (``None`` when it carries none)."""
    return con.__dict__.get("hint") if isinstance(con, Hinted) else None
