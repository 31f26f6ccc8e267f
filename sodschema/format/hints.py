"""Hints: what a field's type does not say about its plausible values, kept beside the field.

A field's type says what the layout can hold (any UINT16, any bytes in a name). Some fields
need more to make a file the game could load: a face index below the vertex count, a parent
that names an earlier node, a name in the game's character set. That knowledge is written in
the schema, on the field, as a :class:`Hint` carried by :class:`Hinted`::

    "parent" / Hinted(IDENTIFIER, refers_to="nodes.name", root=True) * "name of the parent node"

``Hinted`` is a ``Renamed`` with no name of its own, so parsing, building, sizing, construct's
compiler and every schema walker that looks through ``Renamed`` see the field exactly as if it
were not there. Readers that ask for ``hint`` use it: the Hypothesis strategies generate what
it calls plausible, :mod:`~sodschema.semantics.checks` reports what it calls implausible (the hints
that carry a ``code``), the model takes its defaults from it, and :func:`hinted_fields` walks
a model along its schema with each field's hint, for any such reader.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any, Iterator

from construct import Renamed

from .blocks import look_through
from .records import Record

__all__ = ["Hint", "Hinted", "hint_of", "field_hint", "Place", "hinted_fields"]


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
    basis (a rotation), the last a position (within ``floats`` when given); items of shape
    (4, 4) are those rows with a fourth column (0, 0, 0, 1)."""
    size: str | None = None
    """The size knob that bounds the length of this list or array (``nodes``, ``vertices``)."""
    items: tuple[int, int] | None = None
    """Plausible (fewest, most) items of a list or array, within the size knob."""
    code: str | tuple[str, ...] | None = None
    """The :mod:`~sodschema.semantics.checks` code of a value outside this hint: a reference to
    nothing (``refers_to``), an index beyond its field (``indexes``: one code per indexed
    field), an unknown enumeration member or a value not in ``values``. Only hints with a
    code are checked (other hints only shape what is generated)."""
    texture: bool = False
    """The identifier names a texture image by its base name (the engine loads
    ``Textures/RGB/<name>.tga``); null means untextured."""
    default: Any = None
    """The value a record made without this field gets, and what version conversion gives a
    field the source version lacks. Immutable: a tuple stands for an array of the field's
    type or a list (an entry of a list of records given as ``(field, value)`` pairs, such as
    ``(("name", ""),)``: a fresh record of them each time); a function stands for a value that depends on the version (it is
    called with the version name). ``None``: the field has no default (it must be given, or
    it is absent)."""

    def merged(self, other: "Hint") -> "Hint":
        """This hint with the parts ``other`` sets (the inner, more general hint is ``self``)."""
        changes = {f.name: getattr(other, f.name) for f in fields(other)
                   if getattr(other, f.name) != f.default}
        return replace(self, **changes)


class Hinted(Renamed):
    r"""A field with a :class:`Hint`: a nameless ``Renamed``, so everything else looks through it.

    >>> from construct import Int8ul
    >>> flags = "flags" / Hinted(Int8ul, values=(0, 2), default=0)
    >>> flags.parse(b"\x02"), field_hint(flags).values, field_hint(flags).default
    (2, (0, 2), 0)
    """

    passes_through = True
    parts = ("subcon",)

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

    def sizeof_value(self, obj, context, path, size_of):
        return size_of(self.subcon, obj, context, path)

    def __repr__(self) -> str:
        return f"<Hinted {self.hint}>"


def hint_of(con) -> Hint | None:
    """The hint carried by ``con`` itself (``None`` when it carries none)."""
    return con.__dict__.get("hint") if isinstance(con, Hinted) else None


_NONE = Hint()
_FIELD_HINTS: dict[int, tuple[Any, Hint]] = {}


def field_hint(con) -> Hint:
    """The hint of a field: the hints of its wrappers merged, the outer refining the inner."""
    found = _FIELD_HINTS.get(id(con))
    if found is not None:
        return found[1]
    hint = _NONE
    for own in reversed(look_through(con).hints):
        hint = hint.merged(own)
    _FIELD_HINTS[id(con)] = (con, hint)
    return hint


@dataclass(frozen=True)
class Place:
    """A record met by :func:`hinted_fields`: the record, its schema, its field path, its
    index in the list that holds it (``None`` if none), and the place of the record holding it."""

    record: Any
    con: Record
    path: str
    index: int | None
    outer: "Place | None"

    def lookup(self, name: str) -> Any:
        """Field ``name`` of the nearest record, from this one outwards, that has it."""
        place: Place | None = self
        while place is not None:
            if name in place.con.fields:
                return place.record.__dict__.get(name)
            place = place.outer
        return None

    def field_path(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name


def hinted_fields(con: Record, obj: Any, path: str = "", *, index: int | None = None,
                  outer: Place | None = None) -> Iterator[tuple[Place, str, Any, Hint]]:
    """Every field of the model ``obj`` (a record of ``con``) and of the records it holds, in
    the order of the bytes: ``(place, field name, value, hint)``. A value that is not a record
    where the schema has one (a malformed model) is not walked into."""
    place = Place(obj, con, path, index, outer)
    values = obj.__dict__
    for f in con.plan:
        value = values.get(f.name)
        yield place, f.name, value, field_hint(f.con)
        if f.children is None or value is None:
            continue
        here = place.field_path(f.name)
        if isinstance(value, f.children.cls):
            yield from hinted_fields(f.children, value, here, outer=place)
        elif isinstance(value, (list, tuple)):
            for i, item in enumerate(value):
                if isinstance(item, f.children.cls):
                    yield from hinted_fields(f.children, item, f"{here}[{i}]", index=i, outer=place)
