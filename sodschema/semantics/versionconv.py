"""Converting a SOD model between format versions, the way the old Storm3D Tool upgraded to 1.8.

:func:`convert_version` walks the schema (:data:`sodschema.format.schema.SOD`) with the model and
asks every version condition twice, once for the model's version and once for the target:

- a field both versions have is copied (records and lists are walked into);
- a field only the target has gets its default (below);
- a field only the source has is dropped. Dropping a value equal to the field's default is
  silent (a 1.8 material's missing extra byte is the same as a 1.93 extra of 0); dropping any
  other value is a *loss*.

Losses raise one :class:`~sodschema.base.errors.SodError` listing every one of them by field path,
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
texture list (:data:`TEXTURE_LISTS`). Going to 1.93 the texture becomes a one-entry list, an
untextured mesh's entry a null name with flags 0 (the list's declared default: every reader of
1.93 reads at least one entry, and every real 1.93 mesh has one or two); going back the first
entry's name becomes the texture, and the bump map (the second entry) and any non-zero texture
flags are losses. A stored list of no entries goes back as the null texture.

The oldest layouts (1.0 and 1.2, reference section 14) differ in shape, not only in fields:
their faces, mesh list, transforms and tables move between records by the rules of
:mod:`sodschema.semantics.versionshapes`; the field-by-field walk is
:mod:`sodschema.semantics.versionwalk`.

**Stored meanings.** An enumeration whose stored value means another member in some versions
(``StoredAs`` in the schema: the lighting-model byte is the model plus one in 1.4 and older) is
re-stored: 1.4 to 1.5 subtracts one, 1.5 to 1.4 adds one, the model staying the same. A byte
that means no known model in the source version is carried only where the target stores the
models the same way; elsewhere it is a loss (kept as stored, its meaning there unknown).
Defaults of such fields are stored the target's way.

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

from construct import Construct

from ..base.errors import SodError
from ..base.words import count as plural
from ..format.model import Sod
from ..format.blocks import Items, look_through
from ..format.records import Record, declared_default
from ..format.schema import SOD, TEXTURE_LISTS
from ..format import versions as version_table
from ..format.versions import MAGICS, VersionSet, version_named
from .versionwalk import MAX_VALUES, default_for, texture_list
from .versionshapes import Conversion

__all__ = ["convert_version", "summarise_losses", "texture_list", "DEFAULTS", "TEXTURE_LISTS"]


def _declared_defaults(con: Construct, out: dict[str, Any]) -> dict[str, Any]:
    con = look_through(con).inner
    while isinstance(con, Items):
        con = look_through(con.subcon).inner
    if isinstance(con, Record):
        for f in con.plan:
            guard = f.guard
            if guard is not None and isinstance(guard.condition, VersionSet) and declared_default(f.con) is not None:
                out.setdefault(f.name, default_for(f.con, f.name))
            _declared_defaults(f.con, out)
    return out


MAX_LISTED = 8
"""At most this many kinds of loss (field path pattern and reason) are spelled out in the
error, each with a count and its first few values; the rest are counted."""


# --------------------------------------------------------------------------------------------
# public API


def convert_version(sod: Sod, version: str, *, lossy: bool = False,
                    notes: list[str] | None = None) -> tuple[Sod, list[str]]:
    """``sod`` as a new :class:`Sod` of format ``version``, and the list of what was dropped.

    The input is not changed, and the result shares no arrays with it. Converting to the
    model's own version gives an equal copy. ``notes``, when given, gets what changed
    without a loss (lighting materials of 1.2 defined again alike, merged going up).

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
    walk = Conversion(sod.version, row.name)
    try:
        converted = walk.shaped(SOD, sod, None, None, "")
    except (AttributeError, KeyError, TypeError, ValueError) as exc:  # not a well-formed model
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
    if notes is not None:
        notes.extend(walk.notes)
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
        lines.append(f"and {rest} more in {plural(len(groups) - MAX_LISTED, 'other field')}")
    return lines


def _short(text: str, width: int = 48) -> str:
    return text if len(text) <= width else text[: width - 3] + "..."


DEFAULTS: dict[str, Any] = _declared_defaults(SOD, {})
"""The defaults of the fields some versions lack, by field name, as the schema declares them
beside each field (``texture_material`` ``"default"``, ``extra`` 0 ...)."""
