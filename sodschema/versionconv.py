"""Converting a SOD model between format versions, the way the old Storm3D Tool upgraded to 1.8.

:func:`convert_version` walks the schema (:data:`sodschema.schema.SOD`) with the model and
asks every version condition twice, once for the model's version and once for the target:

- a field both versions have is copied (records and lists are walked into);
- a field only the target has gets its default (below);
- a field only the source has is dropped. Dropping a value equal to the field's default is
  silent (a 1.8 material's missing extra byte is the same as a 1.93 extra of 0); dropping any
  other value is a *loss*.

Losses raise one :class:`~sodschema.errors.SodError` listing every one of them by field path,
unless ``lossy=True``, which drops them and returns their list. Nothing about a version's layout
is written here: which fields exist in which version is read from the schema's ``Guard``
conditions, so a version added to the schema converts without touching this module.

Defaults of fields the source lacks are the ones the schema declares beside each field (the
same the constructors use, :data:`DEFAULTS`). So a 1.6 mesh going to 1.8 gets
``texture_material = "default"``, a 1.8 material going to 1.93 ``extra = 0``, a 1.7 animation
reference going to 1.8 ``playback_offset = 0.0``, a 1.93 mesh ``mesh_flags = 0`` (no bump map,
the diffuse alpha is not self-illumination), a null ``assimilation_texture`` and
``texture_trailer = 0``, and a file going to 1.6 or older an empty legacy table.

One change is not a field appearing or vanishing: 1.93 replaced the mesh's ``texture`` with a
texture list (:data:`TEXTURE_LISTS`). Going to 1.93 the texture becomes a one-entry list (no
entry for an untextured mesh); going back the first entry's name becomes the texture, and the
bump map (the second entry) and any non-zero texture flags are losses.

The magic: a model whose version changes gets the magic real files of the target version carry
(the version table's ``magic``: ``StarTrekDB`` up to 1.5, ``Storm3D_SW`` after), and
``Storm3D_SW`` for a version with no known file; the layout does not depend on the magic, so
this loses nothing. Node types and animation channel
types have no version condition in the schema: every version can hold every node (1.4 and 1.5
files show no emitters, but nothing says they cannot have them), so none is dropped.
"""

from __future__ import annotations

import re

from typing import Any

import numpy as np
from construct import Bytes, Construct, FormatField, GreedyBytes, Renamed, Struct, Switch, evaluate

from .errors import SodError
from .hints import Hinted
from .model import Sod
from .primitives import (
    BulkArray,
    ByVersion,
    Count,
    Float32,
    Guard,
    Identifier,
    IntEnumField,
    Items,
    Magic,
    Record,
    Unknown,
    VersionField,
    declared_default,
    make_default,
)
from .schema import SOD, TEXTURE_LISTS
from . import versions as version_table
from .versions import MAGICS, REFERENCE_VERSION, VersionSet, version_named
from .walk import Walker, fields_of, record_context, root_context, unwrap

__all__ = ["convert_version", "summarise_losses", "DEFAULTS", "TEXTURE_LISTS"]

def _declared_defaults(con: Construct, out: dict[str, Any]) -> dict[str, Any]:
    while isinstance(con, (Renamed, Guard, Items)):
        con = con.subcon
    if isinstance(con, Record):
        for name, sc in _named(con):
            guard = _guard(sc)
            if guard is not None and isinstance(guard.condition, VersionSet) and declared_default(sc) is not None:
                out.setdefault(name, _default(sc, name))
            _declared_defaults(sc, out)
    return out



MAX_LISTED = 8
"""At most this many kinds of loss (field path pattern and reason) are spelled out in the
error, each with a count and its first few values; the rest are counted."""
MAX_VALUES = 3
"""Values shown for one kind of loss."""


class _Walk(Walker):
    """One conversion: the two versions, the lossy switch and the losses found so far.

    A rule per block, ``rule(walk, con, obj, src, dst, path)``: ``obj`` (a value of ``con`` in
    the source version) as the target version holds it."""

    name = "version conversion"

    def __init__(self, source: str, target: str) -> None:
        self.source, self.target = source, target
        self.losses: list[str] = []
        self.kinds: list[tuple[str, str, str]] = []  # (path, value shown, why) of each loss

    def lost(self, path: str, shown: str, why: str) -> None:
        self.losses.append(f"{path}: {shown} ({why})")
        self.kinds.append((path, shown, why))

    # ----------------------------------------------------------------------------------------

    def value(self, con: Construct, obj: Any, src: dict, dst: dict, path: str) -> Any:
        """``obj`` (a value of ``con`` in the source version) as the target version holds it."""
        return self.visit(con, obj, src, dst, path)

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

    def record(self, con: Record, obj: Any, src: dict | None, dst: dict | None, path: str) -> Any:
        fields = obj.__dict__
        src_inner = _inner(src, fields, self.source)
        dst_inner = _inner(dst, fields, self.target)
        plan = _plan(con)
        out: dict[str, Any] = {}
        present: dict[str, bool] = {}
        moved: list[tuple[str, Any, str, Guard]] = []
        for name, sc, guard in plan:
            value = fields[name]
            if guard is None:
                present[name] = True
                out[name] = self.value(sc, value, src_inner, dst_inner, f"{path}.{name}" if path else name)
                continue
            guards = _guards(sc)
            in_source = all(evaluate(g.condition, src_inner) for g in guards)
            in_target = present[name] = all(evaluate(g.condition, dst_inner) for g in guards)
            guard = next((g for g in guards if not evaluate(g.condition, dst_inner)), guard)
            here = f"{path}.{name}" if path else name
            if in_source and in_target:
                out[name] = self.value(sc, value, src_inner, dst_inner, here)
            else:
                out[name] = None  # a field only the target has is filled below
                if not in_target and value is not None:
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
        for name, sc, guard in plan:
            if out[name] is None and present[name]:
                out[name] = _default(sc, name, self.target)
        record: Any = object.__new__(con.cls)
        record.__dict__.update(out)
        return record

    # 1.93's texture list -------------------------------------------------------------------

    def to_list(self, con: Record, listed: str, texture: str) -> list:
        entry = _items_record(_guard_of(con, listed))
        if not texture:
            return []
        first = _field_names(entry)[0]  # the entry's name
        values = {n: (texture if n == first else _default(sc, n)) for n, sc in _named(entry)}
        item: Any = object.__new__(entry.cls)
        item.__dict__.update(values)
        return [item]

    def from_list(self, con: Record, listed: str, textures: list, here: str) -> str:
        if not textures:
            return ""
        entry = _items_record(_guard_of(con, listed))
        first = _field_names(entry)[0]
        for i, item in enumerate(textures):
            if i:
                self.lost(f"{here}[{i}]", _show(item), f"version {self.target} holds one texture per mesh")
                continue
            for n, sc in _named(entry):
                if n != first and not _is_default(sc, n, item.__dict__[n]):
                    self.lost(f"{here}[0].{n}", _show(item.__dict__[n]), f"version {self.target} has no texture flags")
        return textures[0].__dict__[first]

    def lose(self, here: str, value: Any, guard: Guard) -> None:
        where = guard.condition.describe() if isinstance(guard.condition, VersionSet) else guard.absent
        if isinstance(value, list):
            for i, item in enumerate(value):
                self.lost(f"{here}[{i}]", _show(item), f"version {self.target} has no {_last(here)}; it exists in {where}")
        else:
            self.lost(here, _show(value), f"version {self.target} has no such field; it exists in {where}")


def _through(walk: _Walk, con: Construct, obj: Any, src: Any, dst: Any, path: str) -> Any:
    return walk.value(con.subcon, obj, src, dst, path)


_Walk.rules.update({
    Renamed: _through,
    Hinted: _through,
    Record: _Walk.record,
    Guard: lambda walk, con, obj, src, dst, path: None if obj is None else _through(walk, con, obj, src, dst, path),
    ByVersion: lambda walk, con, obj, src, dst, path: walk.value(con.chosen(dst), obj, src, dst, path),
    Items: _Walk.items,
    **{cls: _Walk.copy for cls in (Struct, Count, Switch, IntEnumField, FormatField, Float32, Identifier,
                                   BulkArray, Bytes, type(GreedyBytes), Magic, VersionField, Unknown)},
})


# --------------------------------------------------------------------------------------------
# schema helpers


def _inner(context: Any, fields: dict, version: str) -> Any:
    """A record's context for evaluating conditions: its fields and the root's version."""
    if context is None:
        return record_context(root_context(), {**fields, "version": version})
    return record_context(context, fields)


_PLANS: dict[int, list[tuple[str, Construct, Guard | None]]] = {}


def _plan(con: Record) -> list[tuple[str, Construct, Guard | None]]:
    """A record's public fields in schema order, each with its ``Guard`` (or ``None``)."""
    plan = _PLANS.get(id(con))
    if plan is None:
        plan = _PLANS[id(con)] = [(name, sc, _guard(sc)) for name, sc in _named(con)]
    return plan


def _guards(sc: Construct) -> list[Guard]:
    """The guards around a field, outermost first (a field exists where all of them hold)."""
    found = []
    while type(sc) in (Renamed, Hinted, Guard):
        if type(sc) is Guard:
            found.append(sc)
        sc = sc.subcon
    return found


def _guard(sc: Construct) -> Guard | None:
    while type(sc) in (Renamed, Hinted):
        sc = sc.subcon
    return sc if isinstance(sc, Guard) else None


def _named(struct_record: Record):
    for f in fields_of(struct_record):
        if f.name in struct_record.fields:
            yield f.name, f.declared


def _field_names(record: Record) -> list[str]:
    return list(record.fields)


def _guard_of(con: Record, name: str) -> Guard | None:
    for n, sc in _named(con):
        if n == name:
            return _guard(sc)
    return None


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


def _default(con: Construct, name: str, version: str = REFERENCE_VERSION) -> Any:
    """The value a field the source lacks gets: the default the schema declares beside it."""
    declared = declared_default(con)
    if declared is None:
        raise TypeError(f"no default declared for field {name}")
    return make_default(con, declared, version)


def _is_default(con: Construct, name: str, value: Any) -> bool:
    """Whether dropping ``value`` loses nothing: it is the default (or the null identifier
    where the default is a name, since a null texture material means ``default``)."""
    try:
        default = _default(con, name)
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


def _last(path: str) -> str:
    return path.rsplit(".", 1)[-1]


def _show(value: Any) -> str:
    if hasattr(value, "__dataclass_fields__"):
        return repr(value)[:100]
    if isinstance(value, np.floating):
        return repr(float(value))
    if isinstance(value, int) and not isinstance(value, bool):
        return f"{int(value)} (0x{int(value):x})" if int(value) > 9 else str(int(value))
    return repr(value)[:100]


# --------------------------------------------------------------------------------------------
# public API


def convert_version(sod: Sod, version: str, *, lossy: bool = False) -> tuple[Sod, list[str]]:
    """``sod`` as a new :class:`Sod` of format ``version``, and the list of what was dropped.

    The input is not changed, and the result shares no arrays with it. Converting to the
    model's own version gives an equal copy.

    Raises:
        SodError: ``version`` is not a supported version; or the target cannot hold some
            values of the model and ``lossy`` is false. The error lists every such value by
            field path (``nodes[4].mesh.textures[1]: ...``); ``path`` is the first of them.
    """
    if not isinstance(sod, Sod):
        raise SodError(f"convert_version() takes a Sod, not {type(sod).__name__}")
    try:
        row = version_named(version)
    except (KeyError, TypeError):
        raise SodError(f"unknown version {version!r}; versions: {', '.join(version_table.SUPPORTED)}") from None
    if not row.supported:
        raise SodError(f"version {row.name} cannot be written: {row.note}")
    if sod.version not in version_table.SUPPORTED:
        raise SodError(f"the model's version {sod.version!r} is not a supported version", path="version")
    walk = _Walk(sod.version, row.name)
    try:
        converted = walk.record(_record(SOD), sod, None, None, "")
    except (AttributeError, KeyError, TypeError) as exc:  # not a well-formed model
        raise SodError(f"cannot convert: the model is malformed ({type(exc).__name__}: {exc})",
                       version=sod.version) from None
    converted.version = row.name
    if row.name != sod.version:
        converted.magic = (row.magic or MAGICS[0]).decode("latin-1")
    if walk.losses and not lossy:
        n = len(walk.losses)
        raise SodError(
            f"version {row.name} cannot hold {n} {'value' if n == 1 else 'values'} of this {sod.version} model "
            "(lossy=True drops them): " + "; ".join(_summary(walk.kinds)),
            path=walk.kinds[0][0],
            version=sod.version,
        )
    return converted, walk.losses


def summarise_losses(losses: list[str]) -> list[str]:
    """What ``convert_version(..., lossy=True)`` dropped, short: one line per field path
    (indices as ``[*]``) and reason, with the count and the first few values."""
    kinds = []
    for loss in losses:
        path, _, rest = loss.partition(": ")
        shown, _, why = rest.rpartition(" (")
        kinds.append((path, shown, why[:-1] if why.endswith(")") else why))
    return _summary(kinds)


def _summary(kinds: list[tuple[str, str, str]]) -> list[str]:
    groups: dict[tuple[str, str], list[tuple[str, str]]] = {}
    for path, shown, why in kinds:
        groups.setdefault((re.sub(r"\[\d+\]", "[*]", path), why), []).append((path, shown))
    lines = []
    for (pattern, why), items in list(groups.items())[:MAX_LISTED]:
        first = ", ".join(f"{path} = {_short(shown)}" for path, shown in items[:MAX_VALUES])
        more = f", ... {len(items) - MAX_VALUES} more" if len(items) > MAX_VALUES else ""
        lines.append(f"{pattern}: {len(items)} ({why}; {first}{more})")
    if len(groups) > MAX_LISTED:
        rest = sum(len(items) for items in list(groups.values())[MAX_LISTED:])
        lines.append(f"and {rest} more in {len(groups) - MAX_LISTED} other fields")
    return lines


def _short(text: str, width: int = 48) -> str:
    return text if len(text) <= width else text[: width - 3] + "..."


def _record(con: Construct) -> Record:
    while isinstance(con, Renamed):
        con = con.subcon
    assert isinstance(con, Record)
    return con


DEFAULTS: dict[str, Any] = _declared_defaults(SOD, {})
"""The defaults of the fields some versions lack, by field name, as the schema declares them
beside each field (``texture_material`` ``"default"``, ``extra`` 0 ...)."""
