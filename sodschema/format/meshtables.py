"""The texture table and lighting-material table of files whose faces are polygons (1.2).

In these files entry *i* of the texture table (the record the schema calls ``legacy_table``)
and lighting material *i* belong to the *i*-th mesh node in a **post-order** walk of the node
tree (children in file order, then their parent): the entry's first name is the mesh's texture,
the material is the one its mesh names (reference 14.1, true in every real file). The tables
are one entry per mesh, not per distinct texture: a name can repeat, and a material can be
defined twice with identical bytes. A last material with no mesh (``Default``) may follow.

The codec keeps both tables as stored, so a file parses and builds back exactly whatever its
tables hold. This module says how they relate to the meshes: :func:`table_mismatches` lists
where a file's tables do not correspond to its meshes (validate reports them), and
:func:`derived_tables` gives the tables the meshes imply, keeping from the stored ones what the
meshes cannot say (an entry's second name and 7 bytes, a material's values, trailing extra
materials): version conversion writes these, and :func:`derive_tables` sets them on a model
after its meshes were edited.

Files of the oldest layout (1.0: meshes in a list of their own) store empty tables; they are
not checked against their meshes.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..base.words import count
from .model import LegacyEntry, LightingMaterial, Mesh, Sod
from .schema import MESH
from .tree import TreeNode
from .versions import VersionSet

__all__ = ["has_mesh_tables", "holds_texture_table", "table_meshes", "TableMismatch", "table_mismatches", "derived_tables",
           "derive_tables"]


def has_mesh_tables(sod: Sod) -> bool:
    """Whether ``sod``'s tables go with its meshes: a file whose mesh nodes hold polygons and
    name one lighting material each (the table of later versions is of unknown purpose, and the
    oldest layout stores empty tables)."""
    if sod.meshes is not None or sod.legacy_table is None:
        return False
    return any(n.mesh is not None and n.mesh.polygons is not None for n in sod.nodes) or (
        not any(n.mesh is not None for n in sod.nodes) and holds_texture_table(sod.version))


def holds_texture_table(version: str) -> bool:
    """Whether the table of ``version`` is the texture table: where meshes keep their faces as
    polygons (the schema's guard says); later versions' table has the same bytes but no known
    meaning."""
    return all(version in g.condition.names for g in MESH.field_of["polygons"].guards
               if isinstance(g.condition, VersionSet))


def table_meshes(sod: Sod) -> list[tuple[int, Mesh]]:
    """``(node index, mesh)`` of every mesh node in post-order: children in file order, then
    their parent; roots in file order."""
    out: list[tuple[int, Mesh]] = []

    def post(t: TreeNode) -> None:
        stack: list[tuple[TreeNode, bool]] = [(t, False)]
        while stack:  # iterative: a chain of nodes may be 65,535 deep
            current, expanded = stack.pop()
            if expanded:
                if current.node.mesh is not None:
                    out.append((current.index, current.node.mesh))
                continue
            stack.append((current, True))
            stack.extend((c, False) for c in reversed(current.children))

    for root in sod.tree():
        post(root)
    return out


@dataclass(frozen=True)
class TableMismatch:
    """One place where a table does not correspond to the meshes."""

    path: str
    """The field path of the table entry (or of the table, for a count)."""
    message: str


def table_mismatches(sod: Sod) -> list[TableMismatch]:
    """Where the texture table or the lighting-material table differs from what the meshes in
    post-order say (empty for a file whose tables do not go with its meshes)."""
    if not has_mesh_tables(sod):
        return []
    found: list[TableMismatch] = []
    ordered = table_meshes(sod)
    table = sod.legacy_table or []
    materials = sod.lighting_materials
    if len(table) != len(ordered):
        found.append(TableMismatch("legacy_table", f"the texture table has {count(len(table), 'entry', 'entries')} for "
                                   f"{count(len(ordered), 'mesh node')} (one per mesh node, in post-order)"))
    if not len(ordered) <= len(materials) <= len(ordered) + 1:
        found.append(TableMismatch("lighting_materials", f"{count(len(materials), 'lighting material')} for "
                                   f"{count(len(ordered), 'mesh node')} (one per mesh node in post-order, maybe one more)"))
    for i, (index, mesh) in enumerate(ordered):
        where = f"nodes[{index}]"
        if i < len(table) and table[i].first != (mesh.texture or ""):
            found.append(TableMismatch(f"legacy_table[{i}].first", f"texture entry {i} is {table[i].first!r}, but "
                                       f"mesh node {i} in post-order ({where}) has texture {mesh.texture!r}"))
        if i < len(materials) and materials[i].name != (mesh.lighting_material or ""):
            found.append(TableMismatch(f"lighting_materials[{i}].name", f"lighting material {i} is "
                                       f"{materials[i].name!r}, but mesh node {i} in post-order ({where}) names "
                                       f"{mesh.lighting_material!r}"))
    return found


def derived_tables(sod: Sod) -> tuple[list[LegacyEntry], list[LightingMaterial]]:
    """The texture table and lighting materials ``sod``'s meshes imply, in post-order.

    An entry keeps its second name and 7 bytes from the stored entry at its position where that
    names the same texture, else from the first stored entry of that texture (a second name
    equal to the first follows the new texture); a material is the stored one at its position
    where that has the mesh's name, else the first stored one of that name, else a new material
    of that name with the schema's defaults. The last stored material that no mesh took is
    kept after them (as the trailing ``Default`` of real files); other materials no mesh takes
    are not (the table has one per mesh, and at most one more).
    """
    ordered = [mesh for _, mesh in table_meshes(sod)]
    stored = list(sod.legacy_table or [])
    entries: list[LegacyEntry] = []
    for i, mesh in enumerate(ordered):
        texture = mesh.texture or ""
        like = stored[i] if i < len(stored) and stored[i].first == texture else next(
            (e for e in stored if e.first == texture), None)
        if like is None and i < len(stored):
            like = stored[i]
        if like is None:
            made_entry = LegacyEntry(first=texture, second=texture)
            LegacyEntry.__schema__.fit(made_entry, sod.version)
            entries.append(made_entry)
        else:
            second = texture if like.second == like.first else like.second
            entries.append(LegacyEntry(first=texture, second=second, data=like.data))
    materials = list(sod.lighting_materials)
    chosen: list[LightingMaterial] = []
    used: set[int] = set()
    for i, mesh in enumerate(ordered):
        name = mesh.lighting_material or ""
        at = i if i < len(materials) and materials[i].name == name else next(
            (j for j, m in enumerate(materials) if m.name == name), None)
        if at is None:
            made = LightingMaterial(name=name)
            LightingMaterial.__schema__.fit(made, sod.version)  # the version's defaults (its lighting byte)
            chosen.append(made)
        else:
            used.add(at)
            chosen.append(materials[at])
    unused = [m for j, m in enumerate(materials) if j not in used]
    return entries, chosen + unused[-1:]


def derive_tables(sod: Sod) -> list[TableMismatch]:
    """Set ``sod``'s tables to what its meshes imply (:func:`derived_tables`), for a model
    whose meshes were edited; returns the mismatches that were mended. Does nothing where the
    tables do not go with the meshes."""
    found = table_mismatches(sod)
    if found:
        sod.legacy_table, sod.lighting_materials = derived_tables(sod)
    return found
