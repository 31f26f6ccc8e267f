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

from typing import Any

import numpy as np
from construct import Construct, Renamed, evaluate

from .errors import SodError
from .model import Sod
from .primitives import Guard, Items, Record, _unwrap, declared_default, make_default
from .schema import SOD, TEXTURE_LISTS
from .versions import MAGICS, REFERENCE_VERSION, SUPPORTED, VersionSet, version_named

__all__ = ["convert_version", "DEFAULTS", "TEXTURE_LISTS"]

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



MAX_LISTED = 200
"""At most this many losses are spelled out in the error; the rest are counted."""


class _Walk:
    """One conversion: the two versions, the lossy switch and the losses found so far."""

    def __init__(self, source: str, target: str) -> None:
        self.source, self.target = source, target
        self.losses: list[str] = []

    # ----------------------------------------------------------------------------------------

    def value(self, con: Construct, obj: Any, src: dict, dst: dict, path: str) -> Any:
        """``obj`` (a value of ``con`` in the source version) as the target version holds it."""
        while isinstance(con, Renamed):
            con = con.subcon
        if isinstance(con, Record):
            return self.record(con, obj, src, dst, path)
        if isinstance(con, Guard):
            return self.value(con.subcon, obj, src, dst, path) if obj is not None else None
        if isinstance(con, Items):
            if obj is None:
                return None
            return [self.value(con.subcon, item, src, dst, f"{path}[{i}]") for i, item in enumerate(obj)]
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
            in_source = bool(evaluate(guard.condition, src_inner))
            in_target = present[name] = bool(evaluate(guard.condition, dst_inner))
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
                self.losses.append(f"{here}[{i}]: {_show(item)} (version {self.target} holds one texture per mesh)")
                continue
            for n, sc in _named(entry):
                if n != first and not _is_default(sc, n, item.__dict__[n]):
                    self.losses.append(f"{here}[0].{n}: {_show(item.__dict__[n])} "
                                       f"(version {self.target} has no texture flags)")
        return textures[0].__dict__[first]

    def lose(self, here: str, value: Any, guard: Guard) -> None:
        where = guard.condition.describe() if isinstance(guard.condition, VersionSet) else guard.absent
        if isinstance(value, list):
            for i, item in enumerate(value):
                self.losses.append(f"{here}[{i}]: {_show(item)} (version {self.target} has no {_last(here)}; "
                                   f"it exists in {where})")
        else:
            self.losses.append(f"{here}: {_show(value)} (version {self.target} has no such field; "
                               f"it exists in {where})")


# --------------------------------------------------------------------------------------------
# schema helpers


def _inner(context: dict | None, fields: dict, version: str) -> dict:
    """A record's context for evaluating conditions: its fields and the root's version."""
    inner = dict(fields)
    inner["_"] = context
    if context is None:
        inner["version"] = version
        inner["_root"] = inner
    else:
        inner["_root"] = context["_root"]
    return inner


_PLANS: dict[int, list[tuple[str, Construct, Guard | None]]] = {}


def _plan(con: Record) -> list[tuple[str, Construct, Guard | None]]:
    """A record's public fields in schema order, each with its ``Guard`` (or ``None``)."""
    plan = _PLANS.get(id(con))
    if plan is None:
        plan = _PLANS[id(con)] = [(name, sc, _guard(sc)) for name, sc in _named(con)]
    return plan


def _guard(sc: Construct) -> Guard | None:
    while isinstance(sc, Renamed):
        sc = sc.subcon
    return sc if isinstance(sc, Guard) else None


def _named(struct_record: Record):
    for sc in struct_record.subcon.subcons:
        if sc.name in struct_record.fields:
            yield sc.name, sc


def _field_names(record: Record) -> list[str]:
    return list(record.fields)


def _guard_of(con: Record, name: str) -> Guard | None:
    for n, sc in _named(con):
        if n == name:
            return _guard(sc)
    return None


def _items_record(guard: Guard | None) -> Record:
    con = _unwrap(guard.subcon) if guard is not None else None
    while isinstance(con, Renamed):
        con = con.subcon
    if not isinstance(con, Items):
        raise TypeError("a texture list must be a counted list of records")
    item = con.subcon
    while isinstance(item, Renamed):
        item = item.subcon
    return item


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
        raise SodError(f"unknown version {version!r}; versions: {', '.join(SUPPORTED)}") from None
    if not row.supported:
        raise SodError(f"version {row.name} cannot be written: {row.note}")
    if sod.version not in SUPPORTED:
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
        shown = walk.losses[:MAX_LISTED]
        more = len(walk.losses) - len(shown)
        raise SodError(
            f"version {row.name} cannot hold {len(walk.losses)} value(s) of this {sod.version} model "
            "(convert lossy to drop them): " + "; ".join(shown) + (f"; and {more} more" if more else ""),
            path=walk.losses[0].split(":", 1)[0],
            version=sod.version,
        )
    return converted, walk.losses


def _record(con: Construct) -> Record:
    while isinstance(con, Renamed):
        con = con.subcon
    assert isinstance(con, Record)
    return con


DEFAULTS: dict[str, Any] = _declared_defaults(SOD, {})
"""The defaults of the fields some versions lack, by field name, as the schema declares them
beside each field (``texture_material`` ``"default"``, ``extra`` 0 ...)."""
