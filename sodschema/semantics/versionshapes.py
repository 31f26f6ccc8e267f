"""The records whose shape changes between the layouts of a version conversion: the file (its
mesh list, its nodes, its 1.2 tables), the meshes (polygons or vertex-lighting groups) and the
oldest transforms.

:class:`Conversion` is the walk of :mod:`sodschema.semantics.versionwalk` with these hooks; the
walk copies, defaults or drops each field, and a hook decides the fields whose values move
between records.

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
"""

from __future__ import annotations

import copy
import re
from typing import Any

import numpy as np

from ..base.words import count as plural
from ..format.model import Mesh, NodeType, Polygon, Sod, VertexLightingGroup
from ..format.blocks import Count
from ..format.records import Record, same_value
from .scene import drops_nothing, matrix34, mesh_groups
from ..format.schema import LEGACY_ENTRY, LIGHTING_MATERIAL, MESH, NODE, VERTEX_LIGHTING_GROUP
from ..format.meshtables import derived_tables, has_mesh_tables
from ..format.walk import unwrap
from .versionwalk import MAX_VALUES, ConversionWalk, default_for, exists, inner, show

__all__ = ["Conversion"]


class Conversion(ConversionWalk):
    """A version conversion: the walk, with the hooks of the records whose shape changes."""

    # a field whose type changes: the 16 FLOATs of the oldest transforms ---------------------

    def to_matrix34(self, obj: Any, path: str) -> np.ndarray:
        """A 16-FLOAT transform as a MATRIX34 under the assumption of :func:`scene.matrix34`
        (rows right, up, front, position, then a 4th column). Kept without a loss only where
        that assumption cannot matter: the 4th column is (0, 0, 0, 1) and the matrix equals
        its transpose (the identity, a pure scale), so either element order reads the same."""
        m = np.asarray(obj, dtype="<f4").reshape(4, 4)
        if not drops_nothing(m):
            self.lost(path, show(m), f"version {self.target} stores 12 FLOATs: the 4th column "
                      f"{tuple(float(v) for v in m[:, 3])} is not (0, 0, 0, 1) and is dropped, the rest read "
                      "as the rows right, up, front, position (scene.matrix34: an assumption)")
        elif not np.array_equal(m, m.T):
            self.lost(path, show(m), f"the element order of version {self.source}'s 16 FLOATs is unknown: "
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
        src_list, dst_list = exists(con, "meshes", self.source), exists(con, "meshes", target)
        given: dict[str, Any] = {}
        consumed: set[str] = set()
        nodes, meshes = self.nodes(obj, inner(None, obj.__dict__, self.source),
                                   inner(None, obj.__dict__, target), src_list, dst_list)
        given["nodes"] = nodes
        if src_list and not dst_list:
            consumed.add("meshes")  # into the nodes that show them (nodes())
        if dst_list and not src_list:
            given["meshes"] = meshes
        tables = has_mesh_tables(obj)
        if tables and not exists(con, "legacy_table", target):
            consumed.add("legacy_table")
            self.implied_table(obj)
        out = self.record(con, obj, src, dst, path, given, frozenset(consumed))
        out.version = target
        if not tables and has_mesh_tables(out):
            self.mesh_tables(out, had_table=exists(con, "legacy_table", self.source))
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
        split = (not dst_list and exists(MESH, "polygons", target) and exists(MESH, "lighting_material", target)
                 and not exists(MESH, "vertex_lighting_groups", target))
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
                        self.lost(f"{here}.mesh_name", show(node.mesh_name), f"version {target} has no mesh list: "
                                  "the node holds its mesh, whose name is not kept")
                    if node.node_type not in (NodeType.NULL, NodeType.MESH):
                        self.lost(f"{here}.node_type", show(node.node_type), f"version {target} has no mesh "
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
            if node.mesh is None and "mesh" not in given and exists(NODE, "mesh", target, {**node.__dict__, **given}):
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
                    self.lost(f"{here}.mesh.vertex_lighting_groups[{j}]", show(group), f"version {target} lights "
                              f"a mesh with one material: the group becomes the sibling mesh node {sibling.name!r}")
                    after.setdefault(ends[i], []).append((i, sibling))
        if src_list and not dst_list:
            for k, mesh in enumerate(sod.meshes or []):
                if k not in shown:
                    first = _listed_mesh(sod, mesh) if mesh.name else None
                    why = "no node shows this mesh" if first is None else f"nodes show meshes[{first}] by this name"
                    self.lost(f"meshes[{k}]", show(mesh), f"version {target} has no mesh list: {why}")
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
                self.lost(here, show(entry), f"version {target} has no texture table, which its meshes imply: {why}")
                continue
            for name in LEGACY_ENTRY.fields:
                value = entry.__dict__[name]
                if not same_value(value, implied[i].__dict__[name]):
                    self.lost(f"{here}.{name}", show(value), f"version {target} has no texture table: the meshes "
                              f"imply each entry's texture, not its {name} (implied: {show(implied[i].__dict__[name])})")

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
                    self.lost(here, show(entry), f"version {target}'s texture table has one entry per mesh node in "
                              f"post-order, {len(entries)}")
                    continue
                for name in LEGACY_ENTRY.fields:
                    value, kept = entry.__dict__[name], entries[i].__dict__[name]
                    if not same_value(value, kept):
                        self.lost(f"{here}.{name}", show(value), f"version {target}'s texture table is the textures "
                                  f"of the mesh nodes in post-order: entry {i} holds {show(kept)}")
        stored = out.lighting_materials
        for j, material in enumerate(stored):
            if all(material is not m for m in materials):
                self.lost(f"lighting_materials[{j}]", show(material), f"version {target} holds one lighting "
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
        if (fields.get("polygons") is not None and exists(con, "vertex_lighting_groups", target)
                and not exists(con, "polygons", target)):
            given["vertex_lighting_groups"] = self.fans(obj, path)
            consumed.update(("polygons", "lighting_material"))
        elif (fields.get("vertex_lighting_groups") is not None and exists(con, "polygons", target)
                and not exists(con, "vertex_lighting_groups", target)):
            groups = fields["vertex_lighting_groups"]
            consumed.add("vertex_lighting_groups")
            if exists(con, "lighting_material", target):
                groups = groups[:1]  # the others become sibling mesh nodes (nodes())
                given["lighting_material"] = (groups[0].lighting_material if groups else
                                              default_for(con.field_of["lighting_material"].con, "lighting_material", target))
            else:  # no lighting material at all: the groups' faces are the mesh's polygons
                for j, group in enumerate(groups):
                    if group.lighting_material:
                        self.lost(f"{path}.vertex_lighting_groups[{j}].lighting_material", show(group.lighting_material),
                                  f"version {target} names no lighting material in a mesh")
            given["polygons"] = _polygons(groups)
        if name is not None:
            given["name"] = name
        if exists(con, "name", source) and not exists(con, "name", target):
            consumed.add("name")  # the node that shows the mesh holds it (nodes())
        return self.record(con, obj, src, dst, path, given, frozenset(consumed))

    def fans(self, mesh: Any, path: str) -> list:
        """A mesh's polygons as one vertex-lighting group of their fans, lit with its lighting
        material (:func:`sodschema.semantics.scene.mesh_groups`); split where a group cannot count them."""
        for j, polygon in enumerate(mesh.polygons):
            if len(polygon.corners) < 3:
                self.lost(f"{path}.polygons[{j}]", show(polygon), f"version {self.target} holds triangles: a "
                          "polygon of fewer than 3 corners has none")
        [group] = mesh_groups(mesh)
        faces = group.faces
        if len(faces) <= _GROUP_FACES:
            return [group]
        return [VertexLightingGroup(lighting_material=group.lighting_material, faces=faces[i:i + _GROUP_FACES].copy())
                for i in range(0, len(faces), _GROUP_FACES)]


Conversion.shapes = {Sod: Conversion.sod, Mesh: Conversion.mesh}
"""The records whose shape changes between layouts, each with its hook (nodes are reshaped by
the file's hook, which knows the mesh list and the tree)."""

Conversion.reshapes = {
    ("MATRIX44", "MATRIX34"): Conversion.to_matrix34,
    ("MATRIX34", "MATRIX44"): Conversion.to_matrix44,
}
"""How a value of one alternative of a ``ByVersion`` field becomes another's, by array type."""


# --------------------------------------------------------------------------------------------
# helpers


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


def _most(record: Record, counted: str) -> int:
    """The largest count the count field of ``counted`` holds."""
    for sc in record.subcon.subcons:
        con = unwrap(sc)[0]
        if isinstance(con, Count) and con.of == counted:
            return con.largest
    raise TypeError(f"no count of {counted}")


_GROUP_FACES = _most(VERTEX_LIGHTING_GROUP, "faces")
"""The most triangles one vertex-lighting group counts."""
