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

The oldest layouts (1.0 and 1.2, reference section 14) differ in shape, not only in fields; the
schema still says where each field exists, and these rules say how a value moves:

- **Faces.** Polygons (1.0, 1.2) become one vertex-lighting group of their fans from the first
  corner, winding kept (:func:`sodschema.semantics.scene.mesh_groups`), lit with the mesh's lighting
  material (null for 1.0 meshes, which name none); a polygon of fewer than 3 corners is a loss.
  Going back, each triangle becomes a 3-corner polygon, corners in their order, so quads come
  back as their two fans. Where the target lights a mesh with one material (1.2), each group
  after the first becomes a sibling mesh node named after the node (``hull_1`` ...), placed
  after the node's subtree: a loss. Where the target names no lighting material at all (1.0),
  the groups' faces become the one mesh's polygons and every non-null group material is a loss.
- **Mesh list.** In 1.0 meshes are listed apart and nodes name them. Going up, each node that
  names a mesh becomes a mesh node holding its own copy; a mesh no node shows is a loss, and so
  is a mesh name other than the node's (nothing keeps it) and a node type other than null or
  mesh. Going to 1.0, each node mesh goes into the list under its node's name, the node (null
  type, as in the only 1.0 file) naming it.
- **Transforms.** 1.0 stores 16 FLOATs whose element order is unknown. Going up they are read
  as :func:`sodschema.semantics.scene.matrix34` assumes (the rows right, up, front, position with a 4th
  column); that is a loss unless the order cannot matter (the 4th column is (0, 0, 0, 1) and the
  matrix equals its transpose: the identity, a pure scale). Going to 1.0 the rows get the column
  (0, 0, 0, 1).
- **Tables.** In 1.2 the texture table (the schema's ``legacy_table``) and the lighting materials
  go with the meshes in post-order (:mod:`sodschema.format.meshtables`). Going to 1.4 to 1.6 (and 1.0),
  which hold a table of the same record, it is kept; going to 1.7 and later, which have none,
  every entry the meshes do not imply (a 7-byte block other than zeros, a second name other
  than the first, an entry that is not its mesh's texture) is a loss. Going to 1.2 from any
  other layout the tables become the ones the meshes imply
  (:func:`sodschema.format.meshtables.derived_tables`, new materials with the schema's defaults), and a
  stored entry or material they do not keep is a loss. Going up from 1.2, a lighting material
  defined again with the same values (1.2 holds one per mesh node, so meshes sharing one hold
  it twice) is kept once, at its first place, with a note (``notes``); materials of one name
  and different values are kept as they are (validate reports them, L302).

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

import copy
import re

from typing import Any

import numpy as np
from construct import Construct, evaluate

from ..base.errors import SodError
from ..base.words import count as plural
from ..format.model import Mesh, NodeType, Polygon, Sod, VertexLightingGroup
from ..format.blocks import BulkArray, ByVersion, Count, Guard, IntEnumField, Items, look_through
from ..format.records import Record, declared_default, make_default, same_value
from .scene import drops_nothing, matrix34, mesh_groups
from ..format.schema import LEGACY_ENTRY, LIGHTING_MATERIAL, MESH, NODE, SOD, TEXTURE_LISTS, VERTEX_LIGHTING_GROUP
from ..format.meshtables import derived_tables, has_mesh_tables
from ..format import versions as version_table
from ..format.versions import MAGICS, REFERENCE_VERSION, VersionSet, version_named
from ..format.walk import Block, Walker, record_context, root_context, unwrap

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
MAX_VALUES = 3
"""Values shown for one kind of loss."""


class _Conversion(Walker):
    """One conversion: the two versions, the lossy switch and the losses found so far.

    A rule per block, ``rule(walk, con, obj, src, dst, path)``: ``obj`` (a value of ``con`` in
    the source version) as the target version holds it. The records whose shape changes
    between layouts (the file, its nodes' meshes) have a hook of their own (:data:`_SHAPES`)
    that says which target fields it decides (``given``) and which source fields it has
    accounted for (``consumed``); the generic :meth:`record` does the rest."""

    name = "version conversion"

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
        hook = _SHAPES.get(con.cls)
        if hook is not None:
            return hook(self, con, obj, src, dst, path)
        return self.record(con, obj, src, dst, path)

    def record(self, con: Record, obj: Any, src: dict | None, dst: dict | None, path: str,
               given: dict[str, Any] | None = None, consumed: frozenset[str] = frozenset()) -> Any:
        """A record field by field. ``given``: target fields already decided (their guards are
        evaluated with them); ``consumed``: source fields whose values went elsewhere."""
        fields = obj.__dict__
        given = given or {}
        src_inner = _inner(src, fields, self.source)
        dst_inner = _inner(dst, {**fields, **given}, self.target)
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
                out[f.name] = default_for(f.con, f.name, self.target) if _exists(con, f.name, self.target, out) else None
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
        self.lost(path, _show(obj), f"no known {kind} in version {self.source}, which stores them as "
                  f"{_listed(con.stored_values(self.source))}; version {self.target} stores them as "
                  f"{_listed(con.stored_values(self.target))}, so its meaning there is unknown (kept as stored)")
        return obj

    # a field whose type changes: the 16 FLOATs of the oldest transforms ---------------------

    def by_version(self, con: ByVersion, obj: Any, src: dict, dst: dict, path: str) -> Any:
        mine, theirs = con.choice(self.source), con.choice(self.target)
        if mine is theirs or obj is None:
            return self.value(theirs, obj, src, dst, path)
        pair = (_spec_of(mine), _spec_of(theirs))
        reshape = _RESHAPES.get(pair)
        if reshape is None:
            raise TypeError(f"no conversion of {pair[0]} to {pair[1]} (at {path})")
        return reshape(self, obj, path)

    def to_matrix34(self, obj: Any, path: str) -> np.ndarray:
        """A 16-FLOAT transform as a MATRIX34 under the assumption of :func:`scene.matrix34`
        (rows right, up, front, position, then a 4th column). Kept without a loss only where
        that assumption cannot matter: the 4th column is (0, 0, 0, 1) and the matrix equals
        its transpose (the identity, a pure scale), so either element order reads the same."""
        m = np.asarray(obj, dtype="<f4").reshape(4, 4)
        if not drops_nothing(m):
            self.lost(path, _show(m), f"version {self.target} stores 12 FLOATs: the 4th column "
                      f"{tuple(float(v) for v in m[:, 3])} is not (0, 0, 0, 1) and is dropped, the rest read "
                      "as the rows right, up, front, position (scene.matrix34: an assumption)")
        elif not np.array_equal(m, m.T):
            self.lost(path, _show(m), f"the element order of version {self.source}'s 16 FLOATs is unknown: "
                      "read as the rows right, up, front, position with a 4th column (scene.matrix34), which the "
                      "other order would read as another transform")
        return matrix34(m)

    def to_matrix44(self, obj: Any, path: str) -> np.ndarray:
        """A MATRIX34 as the 16 FLOATs of the oldest files: its rows with the 4th column
        (0, 0, 0, 1), the assumption :func:`scene.matrix34` reads them back with."""
        out = np.zeros((4, 4), dtype="<f4")
        out[:, :3] = np.asarray(obj, dtype="<f4").reshape(4, 3)
        out[3, 3] = 1.0
        return out

    # the file: meshes listed apart or held by nodes, the 1.2 tables ------------------------

    def sod(self, con: Record, obj: Sod, src: Any, dst: Any, path: str) -> Sod:
        target = self.target
        src_list, dst_list = _exists(con, "meshes", self.source), _exists(con, "meshes", target)
        given: dict[str, Any] = {}
        consumed: set[str] = set()
        nodes, meshes = self.nodes(obj, _inner(None, obj.__dict__, self.source),
                                   _inner(None, obj.__dict__, target), src_list, dst_list)
        given["nodes"] = nodes
        if src_list and not dst_list:
            consumed.add("meshes")  # into the nodes that show them (nodes())
        if dst_list and not src_list:
            given["meshes"] = meshes
        tables = has_mesh_tables(obj)
        if tables and not _exists(con, "legacy_table", target):
            consumed.add("legacy_table")
            self.implied_table(obj)
        out = self.record(con, obj, src, dst, path, given, frozenset(consumed))
        out.version = target
        if not tables and has_mesh_tables(out):
            self.mesh_tables(out, had_table=_exists(con, "legacy_table", self.source))
        if tables and not has_mesh_tables(out):
            self.merge_alike(out)
        self.in_field_order(con)
        return out

    def in_field_order(self, con: Record) -> None:
        """The losses in the order of the fields of the file they are in (the nodes, the
        tables and the rest are converted in the order each needs)."""
        order = {name: i for i, name in enumerate(con.fields)}
        keys = [order.get(re.match(r"\w*", path).group(), len(order)) for path, _, _ in self.kinds]  # type: ignore[union-attr]
        ranked = sorted(range(len(keys)), key=keys.__getitem__)
        self.losses = [self.losses[i] for i in ranked]
        self.kinds = [self.kinds[i] for i in ranked]

    def nodes(self, sod: Sod, src: Any, dst: Any, src_list: bool, dst_list: bool) -> tuple[list, list]:
        """The target's nodes, and its mesh list where only the target lists meshes apart.

        Listed meshes go into each node that names one (a copy each); node meshes go into the
        list, named after their node, the node naming them. Where the target lights a mesh
        with one material and has no vertex-lighting groups, each group after the first
        becomes a sibling mesh node (after the node's subtree)."""
        target = self.target
        split = (not dst_list and _exists(MESH, "polygons", target) and _exists(MESH, "lighting_material", target)
                 and not _exists(MESH, "vertex_lighting_groups", target))
        taken = {n.name for n in sod.nodes}
        converted: dict[int, Any] = {}  # listed mesh index -> its conversion
        shown: set[int] = set()
        mesh_names: set[str] = set()
        out_nodes: list = []
        out_meshes: list = []
        after: dict[int, list[tuple[int, Any]]] = {}
        ends: list[int] | None = None
        for i, node in enumerate(sod.nodes):
            here = f"nodes[{i}]"
            given: dict[str, Any] = {}
            consumed: set[str] = set()
            if src_list and not dst_list:
                k = _listed_mesh(sod, node)
                if k is not None:
                    shown.add(k)
                    consumed.add("mesh_name")
                    if node.mesh_name != node.name:
                        self.lost(f"{here}.mesh_name", _show(node.mesh_name), f"version {target} has no mesh list: "
                                  "the node holds its mesh, whose name is not kept")
                    if node.node_type not in (NodeType.NULL, NodeType.MESH):
                        self.lost(f"{here}.node_type", _show(node.node_type), f"version {target} has no mesh "
                                  "list: a node that shows a mesh becomes a mesh node")
                    given["node_type"] = NodeType.MESH
                    if k in converted:
                        given["mesh"] = copy.deepcopy(converted[k])
                    else:
                        given["mesh"] = converted[k] = self.value(MESH, (sod.meshes or [])[k], src, dst, f"meshes[{k}]")
            elif dst_list and not src_list and node.mesh is not None:
                name = _unique(node.name, mesh_names)
                mesh_names.add(name)
                consumed.add("mesh")
                given["node_type"] = NodeType.NULL  # as in the only 1.0 file, whose nodes name their meshes
                given["mesh_name"] = name
                out_meshes.append(self.mesh(MESH, node.mesh, src, dst, f"{here}.mesh", name=name))
            if node.mesh is None and "mesh" not in given and _exists(NODE, "mesh", target, {**node.__dict__, **given}):
                given["mesh"] = self.empty(MESH)  # a mesh node that names no mesh
            out = self.record(NODE, node, src, dst, here, given, frozenset(consumed))
            out_nodes.append(out)
            groups = node.mesh.vertex_lighting_groups if node.mesh is not None else None
            if split and groups is not None and len(groups) > 1:
                ends = ends if ends is not None else _subtree_ends(sod)
                for j, group in enumerate(groups[1:], 1):
                    sibling = copy.deepcopy(out)
                    sibling.name = _unique(f"{node.name}_{j}", taken)
                    taken.add(sibling.name)
                    sibling.mesh.polygons = _polygons([group])
                    sibling.mesh.lighting_material = group.lighting_material
                    self.lost(f"{here}.mesh.vertex_lighting_groups[{j}]", _show(group), f"version {target} lights "
                              f"a mesh with one material: the group becomes the sibling mesh node {sibling.name!r}")
                    after.setdefault(ends[i], []).append((i, sibling))
        if src_list and not dst_list:
            for k, mesh in enumerate(sod.meshes or []):
                if k not in shown:
                    first = _listed_mesh(sod, mesh) if mesh.name else None
                    why = "no node shows this mesh" if first is None else f"nodes show meshes[{first}] by this name"
                    self.lost(f"meshes[{k}]", _show(mesh), f"version {target} has no mesh list: {why}")
        if not after:
            return out_nodes, out_meshes
        ordered = []
        for i, out in enumerate(out_nodes):
            ordered.append(out)
            # deeper nodes' siblings first, so that the nodes stay in depth-first order
            ordered.extend(sibling for _, sibling in sorted(after.get(i, []), key=lambda s: -s[0]))
        return ordered, out_meshes

    def implied_table(self, sod: Sod) -> None:
        """Going to a version without the texture table: what the meshes cannot imply is lost."""
        bare = copy.copy(sod)
        bare.legacy_table = []
        implied, _ = derived_tables(bare)
        target = self.target
        for i, entry in enumerate(sod.legacy_table or []):
            here = f"legacy_table[{i}]"
            if i >= len(implied) or entry.first != implied[i].first:
                why = (f"no mesh node implies it (the file has {plural(len(implied), 'mesh node')})" if i >= len(implied)
                       else f"it is not the texture of mesh node {i} in post-order, {implied[i].first!r}")
                self.lost(here, _show(entry), f"version {target} has no texture table, which its meshes imply: {why}")
                continue
            for name in LEGACY_ENTRY.fields:
                value = entry.__dict__[name]
                if not same_value(value, implied[i].__dict__[name]):
                    self.lost(f"{here}.{name}", _show(value), f"version {target} has no texture table: the meshes "
                              f"imply each entry's texture, not its {name} (implied: {_show(implied[i].__dict__[name])})")

    def mesh_tables(self, out: Sod, *, had_table: bool) -> None:
        """Going to a version whose tables go with the meshes: the tables the meshes imply
        (:func:`sodschema.format.meshtables.derived_tables`); stored entries and materials they do not
        keep are lost."""
        target = self.target
        entries, materials = derived_tables(out)
        if had_table:
            for i, entry in enumerate(out.legacy_table or []):
                here = f"legacy_table[{i}]"
                if i >= len(entries):
                    self.lost(here, _show(entry), f"version {target}'s texture table has one entry per mesh node in "
                              f"post-order, {len(entries)}")
                    continue
                for name in LEGACY_ENTRY.fields:
                    value, kept = entry.__dict__[name], entries[i].__dict__[name]
                    if not same_value(value, kept):
                        self.lost(f"{here}.{name}", _show(value), f"version {target}'s texture table is the textures "
                                  f"of the mesh nodes in post-order: entry {i} holds {_show(kept)}")
        stored = out.lighting_materials
        for j, material in enumerate(stored):
            if all(material is not m for m in materials):
                self.lost(f"lighting_materials[{j}]", _show(material), f"version {target} holds one lighting "
                          f"material per mesh node in post-order: its meshes use another one named {material.name!r}")
        seen: set[int] = set()
        for j, material in enumerate(materials):
            if all(material is not m for m in stored):
                materials[j] = self.empty(LIGHTING_MATERIAL, name=material.name)  # the target's defaults
            elif id(material) in seen:
                materials[j] = copy.deepcopy(material)  # one record per entry
            seen.add(id(materials[j]))
        out.legacy_table, out.lighting_materials = entries, materials

    def merge_alike(self, out: Sod) -> None:
        """Going up from tables that go with the meshes (1.2: one lighting material per mesh
        node, so a material two meshes share is there twice): a material defined again with the
        same values is kept once, at its first place, since the later versions name each
        material once and validate's L302 reports a second definition. Materials of one name
        and different values stay (nothing says which one a mesh meant); a note says what was
        merged."""
        kept: list = []
        first: dict[str, Any] = {}
        merged: dict[str, int] = {}
        for material in out.lighting_materials:
            earlier = first.setdefault(material.name, material)
            if earlier is not material and earlier == material:
                merged[material.name] = merged.get(material.name, 0) + 1
                continue
            kept.append(material)
        if merged:
            out.lighting_materials = kept
            shown = ", ".join(f"{name!r} {n + 1} times" for name, n in list(merged.items())[:MAX_VALUES])
            more = f", ... {len(merged) - MAX_VALUES} more" if len(merged) > MAX_VALUES else ""
            self.notes.append(f"lighting_materials: kept once each {plural(len(merged), 'material')} defined again "
                              f"alike ({shown}{more}; version {self.source} holds one per mesh node, version "
                              f"{self.target} names each once)")

    # meshes: polygons or vertex-lighting groups --------------------------------------------

    def mesh(self, con: Record, obj: Any, src: Any, dst: Any, path: str, name: str | None = None) -> Any:
        """A mesh; ``name`` where the target names meshes and the source does not."""
        source, target = self.source, self.target
        fields = obj.__dict__
        given: dict[str, Any] = {}
        consumed: set[str] = set()
        if (fields.get("polygons") is not None and _exists(con, "vertex_lighting_groups", target)
                and not _exists(con, "polygons", target)):
            given["vertex_lighting_groups"] = self.fans(obj, path)
            consumed.update(("polygons", "lighting_material"))
        elif (fields.get("vertex_lighting_groups") is not None and _exists(con, "polygons", target)
                and not _exists(con, "vertex_lighting_groups", target)):
            groups = fields["vertex_lighting_groups"]
            consumed.add("vertex_lighting_groups")
            if _exists(con, "lighting_material", target):
                groups = groups[:1]  # the others become sibling mesh nodes (nodes())
                given["lighting_material"] = (groups[0].lighting_material if groups else
                                              default_for(con.field_of["lighting_material"].con, "lighting_material", target))
            else:  # no lighting material at all: the groups' faces are the mesh's polygons
                for j, group in enumerate(groups):
                    if group.lighting_material:
                        self.lost(f"{path}.vertex_lighting_groups[{j}].lighting_material", _show(group.lighting_material),
                                  f"version {target} names no lighting material in a mesh")
            given["polygons"] = _polygons(groups)
        if name is not None:
            given["name"] = name
        if _exists(con, "name", source) and not _exists(con, "name", target):
            consumed.add("name")  # the node that shows the mesh holds it (nodes())
        return self.record(con, obj, src, dst, path, given, frozenset(consumed))

    def fans(self, mesh: Any, path: str) -> list:
        """A mesh's polygons as one vertex-lighting group of their fans, lit with its lighting
        material (:func:`sodschema.semantics.scene.mesh_groups`); split where a group cannot count them."""
        for j, polygon in enumerate(mesh.polygons):
            if len(polygon.corners) < 3:
                self.lost(f"{path}.polygons[{j}]", _show(polygon), f"version {self.target} holds triangles: a "
                          "polygon of fewer than 3 corners has none")
        [group] = mesh_groups(mesh)
        faces = group.faces
        if len(faces) <= _GROUP_FACES:
            return [group]
        return [VertexLightingGroup(lighting_material=group.lighting_material, faces=faces[i:i + _GROUP_FACES].copy())
                for i in range(0, len(faces), _GROUP_FACES)]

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
                self.lost(f"{here}[{i}]", _show(item), f"version {self.target} holds one texture per mesh")
                continue
            for f in entry.plan:
                n = f.name
                if n != first and not _is_default(f.con, n, item.__dict__[n]):
                    self.lost(f"{here}[0].{n}", _show(item.__dict__[n]), f"version {self.target} has no texture flags")
        return textures[0].__dict__[first]

    def lose(self, here: str, value: Any, guard: Guard) -> None:
        where = guard.condition.describe() if isinstance(guard.condition, VersionSet) else guard.absent
        if isinstance(value, list):
            for i, item in enumerate(value):
                self.lost(f"{here}[{i}]", _show(item), f"version {self.target} has no {_last(here)}; it exists in {where}")
        else:
            self.lost(here, _show(value), f"version {self.target} has no such field; it exists in {where}")


_Conversion.rules.update({
    Record: _Conversion.shaped,
    Guard: lambda walk, con, obj, src, dst, path: None if obj is None else walk.value(con.subcon, obj, src, dst, path),
    ByVersion: _Conversion.by_version,
    IntEnumField: _Conversion.enum,
    Items: _Conversion.items,
})

_SHAPES: dict[type, Any] = {Sod: _Conversion.sod, Mesh: _Conversion.mesh}
"""The records whose shape changes between layouts, each with its hook (nodes are reshaped by
the file's hook, which knows the mesh list and the tree)."""

_RESHAPES: dict[tuple[str, str], Any] = {
    ("MATRIX44", "MATRIX34"): _Conversion.to_matrix34,
    ("MATRIX34", "MATRIX44"): _Conversion.to_matrix44,
}
"""How a value of one alternative of a ``ByVersion`` field becomes another's, by array type."""


# --------------------------------------------------------------------------------------------
# schema helpers


def _inner(context: Any, fields: dict, version: str) -> Any:
    """A record's context for evaluating conditions: its fields and the root's version."""
    if context is None:
        return record_context(root_context(), {**fields, "version": version})
    return record_context(context, fields)


def _exists(con: Record, name: str, version: str, fields: dict | None = None) -> bool:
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


def _listed_mesh(sod: Sod, named: Any) -> int | None:
    """The index of the listed mesh a node shows (``mesh_name``), or that nodes show by a
    mesh's name: the first of that name (``scene.node_mesh``); ``None`` for a null name."""
    name = named.mesh_name if hasattr(named, "mesh_name") else named.name
    if not name:
        return None
    return next((k for k, mesh in enumerate(sod.meshes or []) if mesh.name == name), None)


def _unique(name: str, taken: set[str]) -> str:
    """``name``, or ``name_1``, ``name_2`` ... where it is taken (or null)."""
    if name and name not in taken:
        return name
    k = 1
    while f"{name}_{k}" in taken:
        k += 1
    return f"{name}_{k}"


def _subtree_ends(sod: Sod) -> list[int]:
    """For each node, the last index in file order of its subtree (itself and all below)."""
    ends = list(range(len(sod.nodes)))
    for root in sod.tree():
        for _, t in reversed(list(root.walk())):  # children before their parent
            if t.parent is not None:
                ends[t.parent.index] = max(ends[t.parent.index], ends[t.index])
    return ends


def _polygons(groups: list) -> list:
    """The triangles of vertex-lighting groups as 3-corner polygons, corners in their order."""
    out = []
    for group in groups:
        for face in np.asarray(group.faces, dtype="<u2").reshape(-1, 3, 2):
            polygon: Any = object.__new__(Polygon)
            polygon.__dict__["corners"] = face.copy()
            out.append(polygon)
    return out


def _listed(values: tuple[int, ...]) -> str:
    return ", ".join(str(v) for v in values)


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
    walk = _Conversion(sod.version, row.name)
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




def _most(record: Record, counted: str) -> int:
    """The largest count the count field of ``counted`` holds."""
    for sc in record.subcon.subcons:
        con = unwrap(sc)[0]
        if isinstance(con, Count) and con.of == counted:
            return con.largest
    raise TypeError(f"no count of {counted}")


_GROUP_FACES = _most(VERTEX_LIGHTING_GROUP, "faces")
"""The most triangles one vertex-lighting group counts."""

DEFAULTS: dict[str, Any] = _declared_defaults(SOD, {})
"""The defaults of the fields some versions lack, by field name, as the schema declares them
beside each field (``texture_material`` ``"default"``, ``extra`` 0 ...)."""
