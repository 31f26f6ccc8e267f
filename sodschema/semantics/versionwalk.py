"""The walk of a version conversion: a model's fields, one by one, from one version to another.

:class:`ConversionWalk` walks the schema with the model and asks every version condition twice,
once for the source version and once for the target: a field both have is copied (records and
lists walked into), a field only the target has gets the default the schema declares beside it
(:func:`default_for`), a field only the source has is dropped, silently where its value is the
default, else as a loss (:meth:`~ConversionWalk.lost`). It re-stores the enumerations whose
stored value shifts between versions, turns 1.93's texture list into the single texture of the
older versions and back, and hands a value of a field whose type changes, and the records whose
shape changes between layouts, to the hooks its subclass declares (:attr:`~ConversionWalk.shapes`,
:attr:`~ConversionWalk.reshapes`: :mod:`sodschema.semantics.versionshapes`). The rules and their
reasons are told in :mod:`sodschema.semantics.versionconv`.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from construct import Construct, evaluate

from ..format.blocks import BulkArray, ByVersion, Guard, IntEnumField, Items
from ..format.records import Record, declared_default, make_default
from ..format.schema import TEXTURE_LISTS
from ..format.versions import REFERENCE_VERSION, VersionSet
from ..format.walk import Block, Walker, record_context, root_context, unwrap

__all__ = ["ConversionWalk", "default_for", "texture_list", "exists", "inner", "show", "MAX_VALUES"]

MAX_VALUES = 3
"""Values shown for one kind of loss."""


class ConversionWalk(Walker, register=False):
    """One conversion: the two versions, the lossy switch and the losses found so far.

    A rule per block, ``rule(walk, con, obj, src, dst, path)``: ``obj`` (a value of ``con`` in
    the source version) as the target version holds it. The records whose shape changes
    between layouts (the file, its nodes' meshes) have a hook of their own (:attr:`shapes`)
    that says which target fields it decides (``given``) and which source fields it has
    accounted for (``consumed``); the generic :meth:`record` does the rest."""

    name = "version conversion"
    shapes: ClassVar[dict[type, Any]] = {}
    """The records whose shape changes between layouts, each with its hook
    ``hook(walk, con, obj, src, dst, path)``."""
    reshapes: ClassVar[dict[tuple[str, str], Any]] = {}
    """How a value of one alternative of a ``ByVersion`` field becomes another's, by array type:
    ``reshape(walk, obj, path)``."""

    def __init__(self, source: str, target: str) -> None:
        self.source, self.target = source, target
        self.losses: list[str] = []
        self.kinds: list[tuple[str, str, str]] = []  # (path, value shown, why) of each loss
        self.notes: list[str] = []  # what changed without losing anything

    def lost(self, path: str, shown: str, why: str) -> None:
        self.losses.append(f"{path}: {shown} ({why})")
        self.kinds.append((path, shown, why))

    # ----------------------------------------------------------------------------------------

    def value(self, con: Construct, obj: Any, src: dict, dst: dict, path: str) -> Any:
        """``obj`` (a value of ``con`` in the source version) as the target version holds it."""
        return self.visit(con, obj, src, dst, path)

    @classmethod
    def kind_rule(cls, block: Block) -> Any:
        # a block the same in every version (``same_in_every_version``): its value is copied
        return cls.copy if block.same_in_every_version else None

    def items(self, con: Items, obj: Any, src: dict, dst: dict, path: str) -> Any:
        if obj is None:
            return None
        return [self.value(con.subcon, item, src, dst, f"{path}[{i}]") for i, item in enumerate(obj)]

    def copy(self, con: Construct, obj: Any, src: dict, dst: dict, path: str) -> Any:
        if isinstance(obj, np.ndarray):
            return obj.copy()
        if isinstance(obj, list):
            return list(obj)
        return obj  # str, int, enum, numpy.float32, bytes: immutable

    def shaped(self, con: Record, obj: Any, src: dict | None, dst: dict | None, path: str) -> Any:
        """The rule for records: the record's hook where its shape changes, else :meth:`record`."""
        hook = self.shapes.get(con.cls)
        if hook is not None:
            return hook(self, con, obj, src, dst, path)
        return self.record(con, obj, src, dst, path)

    def record(self, con: Record, obj: Any, src: dict | None, dst: dict | None, path: str,
               given: dict[str, Any] | None = None, consumed: frozenset[str] = frozenset()) -> Any:
        """A record field by field. ``given``: target fields already decided (their guards are
        evaluated with them); ``consumed``: source fields whose values went elsewhere."""
        fields = obj.__dict__
        given = given or {}
        src_inner = inner(src, fields, self.source)
        dst_inner = inner(dst, {**fields, **given}, self.target)
        out: dict[str, Any] = {}
        present: dict[str, bool] = {}
        moved: list[tuple[str, Any, str, Guard]] = []
        for f in con.plan:
            name, sc, guards = f.name, f.con, f.guards
            value = fields[name]
            if name in given:
                present[name] = True
                out[name] = given[name]
                continue
            if not guards:
                present[name] = True
                out[name] = self.value(sc, value, src_inner, dst_inner, f"{path}.{name}" if path else name)
                continue
            in_source = all(evaluate(g.condition, src_inner) for g in guards)
            in_target = present[name] = all(evaluate(g.condition, dst_inner) for g in guards)
            guard = next((g for g in guards if not evaluate(g.condition, dst_inner)), guards[0])
            here = f"{path}.{name}" if path else name
            if in_source and in_target:
                out[name] = self.value(sc, value, src_inner, dst_inner, here)
            else:
                out[name] = None  # a field only the target has is filled below
                if not in_target and value is not None and name not in consumed:
                    moved.append((name, value, here, guard))
        for name, value, here, guard in moved:
            listed = TEXTURE_LISTS.get(name)
            if listed is not None and present.get(listed) and out[listed] is None:
                out[listed] = self.to_list(con, listed, value)
                continue
            single = _single_for(name)
            if single is not None and present.get(single) and out[single] is None:
                out[single] = self.from_list(con, name, value, here)
                continue
            if not _is_default(guard.subcon, name, value):
                self.lose(here, value, guard)
        for f in con.plan:
            if out[f.name] is None and present[f.name]:
                out[f.name] = default_for(f.con, f.name, self.target)
        record: Any = object.__new__(con.cls)
        record.__dict__.update(out)
        return record

    def empty(self, con: Record, **values: Any) -> Any:
        """A record of the target version made of the schema's defaults, and ``values``."""
        out: dict[str, Any] = {}
        for f in con.plan:
            if f.name in values:
                out[f.name] = values[f.name]
            else:
                out[f.name] = default_for(f.con, f.name, self.target) if exists(con, f.name, self.target, out) else None
        record: Any = object.__new__(con.cls)
        record.__dict__.update(out)
        return record

    # stored meanings: a byte that means a member plus a version's shift --------------------

    def enum(self, con: IntEnumField, obj: Any, src: dict, dst: dict, path: str) -> Any:
        mine, theirs = con.shift(self.source), con.shift(self.target)
        if mine == theirs or isinstance(obj, bool) or not isinstance(obj, (int, np.integer)):
            return obj
        meaning = con.meaning(obj, self.source)
        if meaning is not None:
            stored = int(meaning) + theirs
            if 0 <= stored < 1 << (8 * con.subcon.sizeof()):
                return con.members.get(stored, stored)
        kind = con.enum_type.__name__
        self.lost(path, show(obj), f"no known {kind} in version {self.source}, which stores them as "
                  f"{_listed(con.stored_values(self.source))}; version {self.target} stores them as "
                  f"{_listed(con.stored_values(self.target))}, so its meaning there is unknown (kept as stored)")
        return obj

    # a field whose type changes: the 16 FLOATs of the oldest transforms ---------------------

    def by_version(self, con: ByVersion, obj: Any, src: dict, dst: dict, path: str) -> Any:
        mine, theirs = con.choice(self.source), con.choice(self.target)
        if mine is theirs or obj is None:
            return self.value(theirs, obj, src, dst, path)
        pair = (_spec_of(mine), _spec_of(theirs))
        reshape = self.reshapes.get(pair)
        if reshape is None:
            raise TypeError(f"no conversion of {pair[0]} to {pair[1]} (at {path})")
        return reshape(self, obj, path)

    # 1.93's texture list -------------------------------------------------------------------

    def to_list(self, con: Record, listed: str, texture: str) -> list:
        return texture_list(con, listed, texture, self.target)

    def from_list(self, con: Record, listed: str, textures: list, here: str) -> str:
        if not textures:
            return ""
        entry = _items_record(con.field_of[listed].guard)
        first = entry.fields[0]
        for i, item in enumerate(textures):
            if i:
                self.lost(f"{here}[{i}]", show(item), f"version {self.target} holds one texture per mesh")
                continue
            for f in entry.plan:
                n = f.name
                if n != first and not _is_default(f.con, n, item.__dict__[n]):
                    self.lost(f"{here}[0].{n}", show(item.__dict__[n]), f"version {self.target} has no texture flags")
        return textures[0].__dict__[first]

    def lose(self, here: str, value: Any, guard: Guard) -> None:
        where = guard.condition.describe() if isinstance(guard.condition, VersionSet) else guard.absent
        if isinstance(value, list):
            for i, item in enumerate(value):
                self.lost(f"{here}[{i}]", show(item), f"version {self.target} has no {_last(here)}; it exists in {where}")
        else:
            self.lost(here, show(value), f"version {self.target} has no such field; it exists in {where}")


ConversionWalk.rules.update({
    Record: ConversionWalk.shaped,
    Guard: lambda walk, con, obj, src, dst, path: None if obj is None else walk.value(con.subcon, obj, src, dst, path),
    ByVersion: ConversionWalk.by_version,
    IntEnumField: ConversionWalk.enum,
    Items: ConversionWalk.items,
})


# --------------------------------------------------------------------------------------------
# schema helpers


def inner(context: Any, fields: dict, version: str) -> Any:
    """A record's context for evaluating conditions: its fields and the root's version."""
    if context is None:
        return record_context(root_context(), {**fields, "version": version})
    return record_context(context, fields)


def exists(con: Record, name: str, version: str, fields: dict | None = None) -> bool:
    """Whether field ``name`` of record ``con`` exists in ``version`` (for a record of these
    ``fields``, where a guard asks another field): every guard around it holds."""
    context = record_context(record_context(root_context(), {"version": version}), fields or {})
    return all(evaluate(g.condition, context) for g in con.field_of[name].guards)


def texture_list(con: Record, listed: str, texture: str, version: str) -> list:
    """The texture list ``listed`` of record ``con`` (:data:`TEXTURE_LISTS`) that holds the
    single ``texture``: one entry of that name, the others of its fields at their defaults; for
    an untextured record (a null ``texture``) the list's declared default, one entry with a null
    name (every reader of 1.93 reads at least one entry)."""
    if not texture:
        return default_for(con.field_of[listed].con, listed, version)
    entry = _items_record(con.field_of[listed].guard)
    first = entry.fields[0]  # the entry's name
    values = {f.name: (texture if f.name == first else default_for(f.con, f.name)) for f in entry.plan}
    item: Any = object.__new__(entry.cls)
    item.__dict__.update(values)
    return [item]


def _items_record(guard: Guard | None) -> Record:
    con = unwrap(guard.subcon)[0] if guard is not None else None
    if not isinstance(con, Items):
        raise TypeError("a texture list must be a counted list of records")
    return unwrap(con.subcon)[0]


def _single_for(listed: str) -> str | None:
    for single, name in TEXTURE_LISTS.items():
        if name == listed:
            return single
    return None


def default_for(con: Construct, name: str, version: str = REFERENCE_VERSION) -> Any:
    """The value a field the source lacks gets: the default the schema declares beside it, for
    ``version`` (a lighting model's default is stored as that version stores it)."""
    declared = declared_default(con)
    if declared is None:
        raise TypeError(f"no default declared for field {name}")
    return make_default(con, declared, version)


def _is_default(con: Construct, name: str, value: Any) -> bool:
    """Whether dropping ``value`` loses nothing: it is the default (or the null identifier
    where the default is a name, since a null texture material means ``default``)."""
    try:
        default = default_for(con, name)
    except TypeError:
        return False
    if isinstance(default, str) and value == "":
        return True
    if isinstance(default, np.floating):
        return isinstance(value, np.floating) and value.tobytes() == np.float32(default).tobytes()
    if isinstance(default, list):
        return isinstance(value, list) and not value
    if isinstance(default, np.ndarray):
        return isinstance(value, np.ndarray) and value.tobytes() == default.tobytes() and value.shape == default.shape
    return type(value) is not bool and value == default


def _spec_of(con: Construct) -> str:
    """The array type of one alternative of a ``ByVersion`` field (``MATRIX34``)."""
    inner = unwrap(con)[0]
    if not isinstance(inner, BulkArray):
        raise TypeError(f"no conversion between alternatives of {type(inner).__name__}")
    return inner.spec.name


def _listed(values: tuple[int, ...]) -> str:
    return ", ".join(str(v) for v in values)


def _last(path: str) -> str:
    return path.rsplit(".", 1)[-1]


def show(value: Any) -> str:
    if hasattr(value, "__dataclass_fields__"):
        return repr(value)[:100]
    if isinstance(value, np.floating):
        return repr(float(value))
    if isinstance(value, int) and not isinstance(value, bool):
        return f"{int(value)} (0x{int(value):x})" if int(value) > 9 else str(int(value))
    return repr(value)[:100]


