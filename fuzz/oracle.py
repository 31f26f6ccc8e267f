"""What must hold for any input bytes: the one check the fuzzer and the regression tests share.

``check(data)`` runs the whole reading pipeline on ``data`` and raises ``AssertionError``
(or lets through the unexpected exception) when the input exposes a defect:

* ``parse`` either succeeds or raises ``SodError`` whose offset lies within the input and,
  unless the whole file is at fault (trailing bytes), whose path names a field;
* a parsed file builds back to exactly ``data``, ``sizeof`` is its length, and parsing the
  built bytes gives an equal object;
* trailing bytes refused by default are kept by ``parse(data, trailing="keep")`` and built
  back;
* the tree view terminates and reaches every node once;
* where those modules exist: the JSON form round-trips, ``validate`` answers, and the glTF
  export either succeeds or raises ``SodError``.

``check_json(data)`` does the same for JSON text (``sodschema.derived.jsonform.loads``): it gives a
``Sod`` or raises ``SodError``; a ``Sod`` it gives builds (or ``build`` refuses it with a
``SodError`` naming a field), and what builds parses back to an equal object.

``check_gltf(data)`` does it for the glTF import (``sodschema.gltf.from_gltf`` on GLB or glTF
JSON bytes): a result or a ``SodError`` with a reason, and a result is a model that builds,
parses back equal and validates, with finite numbers only unless it came through the extras
contract (which carries a SOD's exact values, NaN included). A mutated GLB whose lengths no longer
fit is also tried with its header and chunk lengths made to fit (:func:`glb_repaired`), so
that mutations reach the JSON and the accessors instead of stopping at the header check.

``check_zfs(data)`` does it for the game's archives (``sodschema.game.zfsarchives``): an archive or a
located ``SodError``; an archive builds, sizes and parses back equal, one in the stock layout
builds back to exactly its bytes, and every entry's name is one plain file name.

Nothing here knows the layout: field names come from walking the schema.
"""

from __future__ import annotations

import re

from construct import Renamed

import sodschema
from sodschema import SodError
from sodschema.derived.hexview import explain
from sodschema.derived.jsonform import dumps, from_json, loads, to_json
from sodschema.format.archiveblocks import Directory
from sodschema.format.schema import SOD
from sodschema.format.walk import block_of
from sodschema.format.archive import ARCHIVE
from sodschema.game import zfsarchives
from sodschema.gltf import from_gltf, to_gltf
from sodschema.semantics.checks import validate

__all__ = ["check", "check_error", "check_gltf", "check_json", "check_zfs", "field_names", "glb_repaired"]


def field_names(con=SOD) -> frozenset[str]:
    """Every field name in the schema, found by walking it."""
    names: set[str] = set()
    seen: set[int] = set()
    stack = [con]
    while stack:
        current = stack.pop()
        if id(current) in seen:
            continue
        seen.add(id(current))
        if isinstance(current, Renamed) and current.name:
            names.add(current.name)
        for attr in ("subcon", "subcons", "cases", "default"):
            child = getattr(current, attr, None)
            if child is None:
                continue
            if isinstance(child, dict):
                stack.extend(child.values())
            elif isinstance(child, (list, tuple)):
                stack.extend(child)
            elif hasattr(child, "_parse"):
                stack.append(child)
    return frozenset(names)


_FIELDS = field_names()
_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(\[\d+\])*$")


def check_error(exc: SodError, size: int) -> None:
    """A parse error must say where: an offset inside the input and a path of real fields."""
    assert isinstance(exc.offset, int) and 0 <= exc.offset <= size, f"offset {exc.offset} outside 0..{size}: {exc}"
    assert exc.reason, exc
    if not exc.path:
        assert "after the end of the SOD data" in exc.reason, f"no field path: {exc}"
        return
    for part in exc.path.split("."):
        match = _PART.match(part)
        assert match and match.group(1) in _FIELDS, f"path part {part!r} is not a schema field: {exc}"


"""The conversions checked when present (other parts of the project, landing over time)."""


def check(data: bytes) -> None:
    """Raise when ``data`` exposes a defect anywhere in the reading pipeline."""
    try:
        sod = sodschema.parse(data)
    except SodError as exc:
        check_error(exc, len(data))
        if "after the end of the SOD data" in exc.reason:
            _check_trailing(data, exc)
        return
    _check_parsed(sod, data)


def _check_trailing(data: bytes, exc: SodError) -> None:
    kept = sodschema.parse(data, trailing="keep")
    assert kept.trailing == data[exc.offset:], "trailing bytes not kept exactly"
    assert sodschema.build(kept) == data


def _check_parsed(sod, data: bytes) -> None:
    built = sodschema.build(sod)
    assert built == data, "build(parse(data)) differs from data"
    assert sodschema.sizeof(sod) == len(data), "sizeof differs from the length"
    assert sodschema.parse(built) == sod, "parse(build(sod)) differs from sod"

    reached = [item.index for root in sod.tree() for _, item in root.walk()]
    assert sorted(reached) == list(range(len(sod.nodes))), "tree view does not reach every node once"

    assert from_json(to_json(sod)) == sod, "JSON form does not round-trip"
    assert loads(dumps(sod)) == sod, "JSON text does not round-trip"
    validate(sod)
    try:
        export = to_gltf(sod, binary=True)
    except SodError as exc:  # a file the export cannot show may say so, and where
        assert exc.reason, exc
    else:
        assert export.files and all(isinstance(b, bytes) and b for b in export.files.values()), \
            "glTF export gave no file"


def check_json(data: bytes) -> None:
    """Raise when JSON text ``data`` exposes a defect of ``loads`` or of building what it gives."""
    try:
        sod = loads(data)
    except SodError as exc:
        assert exc.reason, exc
        return
    try:
        built = sodschema.build(sod)
    except SodError as exc:
        assert exc.path, f"build refused a loaded object without naming a field: {exc}"
        return
    assert sodschema.sizeof(sod) == len(built), "sizeof differs from the built length"
    assert sodschema.parse(built) == sod, "a loaded object does not survive build and parse"


def glb_repaired(data: bytes) -> bytes | None:
    """``data`` as a GLB whose header length and chunk lengths fit the bytes there are (each
    chunk cut to what is left, the total recomputed), or ``None`` if it is no GLB or fits."""
    if len(data) < 20 or data[:4] != b"glTF":
        return None
    chunks = []
    at = 12
    while at + 8 <= len(data) and len(chunks) < 2:
        size = int.from_bytes(data[at:at + 4], "little")
        body = data[at + 8:at + 8 + size]
        chunks.append(len(body).to_bytes(4, "little") + data[at + 4:at + 8] + body)
        at += 8 + len(body)
    body = b"".join(chunks)
    repaired = data[:8] + (12 + len(body)).to_bytes(4, "little") + body
    return None if repaired == data else repaired


def _finite(sod) -> bool:
    """Every number of the model is finite."""
    import numpy as np

    arrays = [n.local_transform for n in sod.nodes]
    arrays += [a for n in sod.nodes if n.mesh is not None for a in (n.mesh.vertices, n.mesh.texcoords)]
    arrays += [[*m.ambient, *m.diffuse, *m.specular, m.specular_power] for m in sod.lighting_materials]
    arrays += [c.keys for c in sod.animation_channels] + [[c.period] for c in sod.animation_channels]
    return all(np.all(np.isfinite(np.asarray(a, dtype=np.float64))) for a in arrays)


def check_gltf(data: bytes) -> None:
    """Raise when glTF bytes expose a defect of the import (see the module's description)."""
    for candidate in (data, glb_repaired(data)):
        if candidate is None:
            continue
        try:
            result = from_gltf(candidate)
        except SodError as exc:
            assert exc.reason and isinstance(exc.path, str), f"an import error without a reason: {exc!r}"
            continue
        sod = result.sod
        # glTF holds no non-finite number; only the extras contract, which carries a SOD's exact
        # values (NaN included, in extras or in buffer views they name), may bring one back
        assert result.contract is not None or _finite(sod), "the import made a non-finite number"
        built = sodschema.build(sod)  # the import gives what the codec writes, or it is a defect
        assert sodschema.parse(built) == sod, "an imported model does not survive build and parse"
        validate(sod)


# --------------------------------------------------------------------------------------------
# the game's archives (sodschema.game.zfsarchives)


def _archive_fields() -> frozenset[str]:
    """Every field name of the archive schema, found through the blocks' own children, and
    the names a directory gives its blocks' links and empty slots in paths."""
    names = {Directory.LINK, Directory.EMPTY}
    stack, seen = [ARCHIVE], set()
    while stack:
        con = stack.pop()
        if id(con) in seen:
            continue
        seen.add(id(con))
        if isinstance(con, Renamed) and con.name:
            names.add(con.name)
        stack.extend(block_of(con).children(con))
    return frozenset(names)


_ARCHIVE_FIELDS = _archive_fields()


def _span_paths(data: bytes) -> list[str] | None:
    """The field paths of ``data``'s spans in file order, when they tile it exactly."""
    found = explain(data, schema=ARCHIVE)
    assert found.error is None, f"explain refuses what parse reads: {found.error}"
    at = 0
    for span in found.spans:
        if span.start != at:
            return None
        at = span.end
    return [span.path for span in found.spans] if at == len(data) else None


def check_zfs(data: bytes) -> None:
    """Raise when archive bytes ``data`` expose a defect of the archive reader or writer:

    * ``parse`` gives an archive or a ``SodError`` whose offset lies within the input and
      whose path is made of the archive schema's fields;
    * an archive builds, ``sizeof`` is the built length, the built bytes parse back equal and
      build again to themselves; ``data`` laid out as build lays archives out (the same spans
      in the same order, tiling it) builds back to exactly ``data``;
    * every entry's name is one plain file name (what extraction relies on), and the JSON form
      round-trips.
    """
    try:
        archive = zfsarchives.parse(data)
    except SodError as exc:
        assert isinstance(exc.offset, int) and 0 <= exc.offset <= len(data), f"offset outside the input: {exc}"
        assert exc.reason and exc.path, f"no reason or no field path: {exc}"
        for part in exc.path.split("."):
            match = _PART.match(part)
            assert match and match.group(1) in _ARCHIVE_FIELDS, f"path part {part!r} is not a schema field: {exc}"
        return
    built = zfsarchives.build(archive)
    assert zfsarchives.sizeof(archive) == len(built), "sizeof differs from the built length"
    again = zfsarchives.parse(built)
    assert again == archive, "parse(build(archive)) differs from the archive"
    assert zfsarchives.build(again) == built, "a built archive does not build back to itself"
    tiled = _span_paths(data)
    if tiled is not None and tiled == _span_paths(built):
        assert built == data, "an archive in the stock layout does not build back to its bytes"
    for entry in archive.entries:
        assert entry.name not in ("", ".", "..") and not set(entry.name) & set("/\\:\0"), \
            f"the name {entry.name!r} is not one plain file name"
    assert from_json(to_json(archive, schema=ARCHIVE), schema=ARCHIVE) == archive, "JSON form does not round-trip"
