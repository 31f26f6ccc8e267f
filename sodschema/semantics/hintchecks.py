"""The checks the schema's hints state: each hint that carries a code, checked on a model.

A hint (:mod:`sodschema.format.hints`) says what a field's type does not: that a name refers to
an item of a list, that an index is below a length, which values an enumeration or a name may
take, how many items a list holds. Plausible generation keeps to the hints; :func:`check_hints`
reports, with the hint's code, where a model does not.
"""

from __future__ import annotations

import re
from typing import Any, Iterator

import numpy as np

from ..base.words import count as counted
from ..format.blocks import BulkArray, IntEnumField, Items, look_through
from ..format.hints import Hint, Place, hinted_fields
from ..format.records import Record
from .finding import Finding, finding

__all__ = ["check_hints"]


def check_hints(schema: Record, model: Any) -> list[Finding]:
    """The findings of the hints of ``schema`` that carry a code, for ``model`` (a record of
    it), in the order of the bytes: what plausible generation keeps to, checked.

    - ``refers_to="list.field"``: the value names ``field`` of an item of the nearest
      enclosing ``list`` (null passes where the hint says ``optional`` or ``root``);
    - ``indexes``: every index below the length of the field it indexes (one code each);
    - an enumeration: the stored value means a member in the file's version;
    - ``values``: the value is one of them (null passes where the hint says ``optional``);
    - ``items`` on a list of records: it holds that many (fewest, most).
    """
    version = model.__dict__.get("version")
    found: list[Finding] = []
    for place, name, value, hint in hinted_fields(schema, model):
        if hint.code is None or value is None:
            continue
        codes = (hint.code,) if isinstance(hint.code, str) else tuple(hint.code)
        con = _inner(place.con.field_of[name].con)
        path = place.field_path(name)
        if hint.refers_to:
            found.extend(_reference(place, name, value, hint, codes[0], path))
        elif hint.indexes and isinstance(con, BulkArray) and isinstance(value, np.ndarray):
            found.extend(_indexes(place, name, value, hint, codes, path, con))
        elif isinstance(con, IntEnumField):
            found.extend(_member(place, name, value, con, codes[0], path, version))
        elif hint.items is not None and isinstance(value, list) \
                and isinstance(look_through(place.con.field_of[name].con).inner, Items):
            fewest, most = hint.items
            if not fewest <= len(value) <= most:
                found.append(finding(codes[0], f"{_label(place)} has {counted(len(value), _singular(name))}, "
                                                f"not {fewest} to {most}", path))
        elif hint.values:
            if not (hint.optional and value == "") and value not in hint.values:
                found.append(finding(codes[0], f"{_label(place)} has {_words(name)} {value!r}, not one of: "
                                                f"{', '.join(str(v) for v in hint.values)}", path))
    return found


def _inner(con: Any) -> Any:
    while hasattr(con, "subcon") and not isinstance(con, (BulkArray, IntEnumField, Record)):
        con = con.subcon
    return con


def _reference(place: Place, name: str, value: Any, hint: Hint, code: str, path: str) -> Iterator[Finding]:
    if value == "" and (hint.optional or hint.root):
        return  # null: the default, or the root
    assert hint.refers_to is not None
    list_name, field_name = hint.refers_to.split(".", 1)
    items = place.lookup(list_name)
    if items is not None and any(getattr(item, field_name, None) == value for item in items):
        return
    yield finding(code, f"{_label(place)} names {_words(name)} {value!r}, which no {_item_words(place, list_name)} "
                         "has", path)


def _indexes(place: Place, name: str, value: np.ndarray, hint: Hint, codes: tuple[str, ...], path: str,
             con: BulkArray) -> Iterator[Finding]:
    if not value.size or value.ndim == 0:
        return
    for column, (target, code) in enumerate(zip(hint.indexes, codes)):
        indexed = place.lookup(target)
        count = 0 if indexed is None else len(indexed)
        indices = value[..., column] if len(hint.indexes) > 1 else value
        out = indices >= count
        if not out.any():
            continue
        first = tuple(int(x) for x in np.argwhere(out)[0])
        item = _singular(name)
        within = "".join(f" {part} {k}" for part, k in zip(con.spec.parts, first[1:]))
        bad = int(out.reshape(len(out), -1).any(axis=1).sum())
        items = counted(bad, item, item + "es" if item.endswith("x") else None)
        verb = "indexes" if bad == 1 else "index"
        yield finding(code, f"{items} of {_label(place)} {verb} beyond its {count} {_words(target)} "
                             f"(first: {item} {first[0]}{within}, index {int(indices[first])})", f"{path}[{first[0]}]")


def _member(place: Place, name: str, value: Any, con: IntEnumField, code: str, path: str,
            version: Any) -> Iterator[Finding]:
    shown = version if isinstance(version, str) else ""
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool) and con.meaning(value, shown) is not None:
        return
    known = ", ".join(f"{stored} {m.name.lower().replace('_', ' ')}"
                      for stored, m in zip(con.stored_values(shown), con.enum_type))
    number = int(value) if isinstance(value, (int, np.integer)) else repr(value)
    yield finding(code, f"{_label(place)} has {_words(name)} {number} (known: {known})", path)


def _item_words(place: Place | None, list_name: str) -> str:
    """The items of list field ``list_name`` in words: what their record is called."""
    while place is not None:
        if list_name in place.con.fields:
            children = place.con.field_of[list_name].children
            if children is not None:
                return _class_words(children.cls)
        place = place.outer
    return _singular(list_name)


def _class_words(cls: type) -> str:
    return re.sub(r"(?<!^)(?=[A-Z])", " ", cls.__name__).lower()


def _words(name: str) -> str:
    return name.replace("_", " ")


def _singular(name: str) -> str:
    """``nodes`` -> ``node``, ``end_indices`` -> ``end index``, ``lighting_materials`` -> ..."""
    words = _words(name)
    if words.endswith("ices"):
        return words[:-4] + "ex"
    return words[:-1] if words.endswith("s") else words


def _label(place: Place) -> str:
    """A record in words: ``node 'hp01'``, ``animation channel 3``, ``mesh of node 'm_hull'``."""
    words = _class_words(type(place.record))
    name = place.record.__dict__.get("name") if "name" in place.con.fields else None
    if isinstance(name, str) and name:
        return f"{words} {name!r}"
    own = words if place.index is None else f"{words} {place.index}"
    if place.outer is None or place.outer.outer is None:  # held by the file itself
        return own
    return f"{own} of {_label(place.outer)}"
