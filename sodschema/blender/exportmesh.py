"""The export's meshes and lighting materials.

A mesh whose fingerprint (:func:`~sodschema.blender.fingerprint.mesh_print`) still matches,
with no modifier shown and nothing to bake, is written as the file holds it, its material
slots and panel values fitted; any other is rebuilt from Blender (the evaluated mesh where
modifiers show), keeping each texture coordinate Blender still holds as the file's and the
file's vertex-lighting groups in their order. :class:`MaterialTable` writes the file's
lighting materials, each from Blender where its material changed, then the new ones.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import bpy
import numpy as np

from sodschema.base.errors import SodError
from sodschema.format.model import LightingMaterial, Mesh, Node, Polygon, Texture, VertexLightingGroup
from sodschema.semantics.scene import diffuse_texture, node_mesh
from sodschema.blender.exportchecks import fits
from sodschema.blender.exportpose import Poses, inverse
from sodschema.blender.exportstate import ExportState, key, kept
from sodschema.blender.fingerprint import TEXCOORD_ATTRIBUTE, base_colour, material_print, mesh_arrays, mesh_print
from sodschema.blender.frame import to_blender_uv, to_sod_points, to_sod_uv

__all__ = ["Meshes", "MaterialTable", "set_texture"]


class Meshes:
    """The mesh of each mesh node, from the file's or rebuilt from Blender."""

    def __init__(self, state: ExportState, poses: Poses, materials: MaterialTable) -> None:
        self.state = state
        self.poses = poses
        self.materials = materials

    def mesh(self, o: Any, node: Node) -> Mesh:
        p = o.sod
        known = key(o) in self.state.known
        stored = node_mesh(self.state.stored, node) if known and self.state.stored is not None else None
        modifiers = any(m.show_viewport for m in o.modifiers)
        bake = None
        if not self.poses.exact.get(key(o), False):
            bake = inverse(self.poses.world[key(o)]) @ self.poses.rest_world(o)
            if np.allclose(bake, np.eye(4), atol=1e-6 * max(1.0, float(np.abs(bake[:3, 3]).max()))):
                bake = None
        if node.mesh_name and stored is not None and stored.lighting_material is None:  # the oldest meshes
            for slot in o.material_slots:
                m = slot.material
                if m is not None and (m.sod.file_id != self.state.file_id or m.sod.index >= 0 or self.materials.edited_default(m)):
                    raise SodError(f"object {o.name!r}: its material {m.name!r} cannot be written: SOD {self.state.version} "
                                   "meshes name no lighting material (the game's default lights them)")
        if stored is not None and not modifiers and bake is None and mesh_print(o.data) == p.mesh_print:
            mesh = stored
            self._fit_slots(o, mesh)
        else:
            mesh = self._rebuilt(o, stored, bake, modifiers)
        self._fit_panel(o, mesh, known)
        return mesh

    def _fit_slots(self, o: Any, mesh: Mesh) -> None:
        names = [self.materials.name_of(s.material) for s in o.material_slots]
        if mesh.vertex_lighting_groups is not None:
            for g, group in enumerate(mesh.vertex_lighting_groups):
                name = names[g] if g < len(names) else None
                if name is not None and group.lighting_material != name:
                    group.lighting_material = name
        elif mesh.lighting_material is not None and names and names[0] is not None and mesh.lighting_material != names[0]:
            mesh.lighting_material = names[0]

    def _fit_panel(self, o: Any, mesh: Mesh, known: bool) -> None:
        p = o.sod
        texture = kept(p.texture, diffuse_texture(mesh)) if known or p.texture else _image_texture(o)
        if not known:
            self.state.wanted_textures[id(mesh)] = texture  # set once the Sod has fitted the mesh to its version
        elif diffuse_texture(mesh) != texture:
            set_texture(mesh, texture)
        if (known or p.texture_material) and mesh.texture_material is not None:
            texture_material = kept(p.texture_material, mesh.texture_material)
            if texture_material != mesh.texture_material:
                mesh.texture_material = texture_material
        elif p.texture_material:  # set in the panel; the file's version has none: after the conversion
            self.state.late.append((self.state.position, "texture_material", p.texture_material, o.name))
        if (known or int(p.cull_type)) and mesh.cull_type is not None and int(p.cull_type) != int(mesh.cull_type):
            mesh.cull_type = int(p.cull_type)
        elif mesh.cull_type is None and int(p.cull_type):
            self.state.late.append((self.state.position, "cull_type", int(p.cull_type), o.name))

    def _rebuilt(self, o: Any, stored: Mesh | None, bake: np.ndarray | None, modifiers: bool) -> Mesh:
        evaluated = None
        if modifiers:
            depsgraph = self.state.context.evaluated_depsgraph_get()
            evaluated = o.evaluated_get(depsgraph)
            data = evaluated.to_mesh()
        else:
            data = o.data
        try:
            a = mesh_arrays(data, TEXCOORD_ATTRIBUTE)
            triangles = _triangles(data, a) if stored is None or stored.vertex_lighting_groups is not None else None
        finally:
            if evaluated is not None:
                evaluated.to_mesh_clear()
        co = a["co"].astype(np.float64)
        mirrored = False
        if bake is not None:
            co = (np.c_[co, np.ones(len(co))] @ bake.T)[:, :3]
            mirrored = bool(np.linalg.det(bake[:3, :3]) < 0)
        vertices = to_sod_points(co.astype(np.float32))
        old = np.asarray(stored.texcoords, dtype="<f4").reshape(-1, 2) if stored is not None else np.zeros((0, 2), "<f4")
        tc = a["texcoord"].astype(np.int64)
        uv = a["uv"]
        valid = (tc >= 0) & (tc < len(old))
        expected = np.zeros_like(uv)
        expected[valid] = to_blender_uv(old)[tc[valid]]
        keep = valid & np.all(expected.view(np.uint32) == uv.view(np.uint32), axis=1)
        index = tc.copy()
        added = np.zeros((0, 2), "<f4")
        if not keep.all():
            fresh = to_sod_uv(uv[~keep])
            added, inverse = np.unique(fresh.view(np.uint64).ravel(), return_inverse=True)
            added = added.view("<f4").reshape(-1, 2)
            index[~keep] = len(old) + inverse.ravel()
        texcoords = np.concatenate([old, added]).astype("<f4")
        mesh = stored if stored is not None else Mesh()
        mesh.vertices = vertices
        mesh.texcoords = texcoords
        names = [name if name is not None else "" for name in
                 ([self.materials.name_of(s.material) for s in o.material_slots] or [None])]
        if triangles is None:  # the oldest meshes: polygons as Blender holds them
            corners = np.stack([a["vertex"], index], axis=1)
            if fits(corners):
                corners = corners.astype("<u2")
            mesh.polygons = [Polygon(corners=corners[s:s + t][::-1] if mirrored else corners[s:s + t])
                             for s, t in zip(a["start"], a["total"]) if t >= 3]
            if mesh.lighting_material is not None:
                mesh.lighting_material = names[0]
            return mesh
        loops, slots = triangles
        if mirrored:
            loops = loops[:, [0, 2, 1]]
        faces = np.stack([a["vertex"][loops], index[loops]], axis=2)
        slots = np.clip(slots, 0, len(names) - 1)
        count = len(names)
        old_groups = (stored.vertex_lighting_groups if stored is not None else None) or []
        count = max(count, len(old_groups))
        groups = []
        for g in range(count):
            chosen = faces[slots == g]
            if stored is None and not len(chosen) and count > 1:
                continue
            old_group = old_groups[g] if g < len(old_groups) else None
            name = names[g] if g < len(names) else (old_group.lighting_material if old_group is not None else "")
            group = old_group if old_group is not None else VertexLightingGroup()
            group.lighting_material = name
            group.faces = chosen.astype("<u2") if fits(chosen) else chosen
            groups.append(group)
        mesh.vertex_lighting_groups = groups
        return mesh



class MaterialTable:
    """The lighting materials: the file's, in its order (each from Blender where a Blender
    material made from it changed), then those of materials made in Blender, in order of use."""

    def __init__(self, state: ExportState, objects: list[Any]) -> None:
        self.state = state
        stored = state.stored
        self.stored = list(stored.lighting_materials) if stored is not None else []
        size = len(self.stored)
        self.by_index: dict[int, list[Any]] = {}
        for m in bpy.data.materials:
            if state.imported(m, size):
                self.by_index.setdefault(m.sod.index, []).append(m)
        self.fresh: dict[str, LightingMaterial] = {}
        self.stored_names = [m.name for m in self.stored]
        self.record_names = {self._chosen_name(i): i for i in range(size)}

    def _chosen(self, i: int) -> Any:
        found = self.by_index.get(i, [])
        return next((m for m in found if material_print(m) != m.sod.material_print), found[0] if found else None)

    def _chosen_name(self, i: int) -> str:
        m = self._chosen(i)
        return self.stored[i].name if m is None else self._export_name(m)

    def _export_name(self, m: Any) -> str:
        if m.name != m.sod.blender_name:
            return m.name
        i = m.sod.index
        return kept(m.sod.name, self.stored_names[i]) if 0 <= i < len(self.stored_names) else m.sod.name

    def name_of(self, m: Any) -> str | None:
        """The lighting material a material slot's material stands for (None: an empty slot)."""
        if m is None:
            return None
        if self.state.file_id and m.sod.file_id == self.state.file_id and not self.edited_default(m):
            return self._export_name(m)
        name = m.name
        if name not in self.record_names and name not in self.fresh:
            self.fresh[name] = self._new_record(m, name)
        return name

    @staticmethod
    def edited_default(m: Any) -> bool:
        """Whether ``m`` is the import's stand-in for the game's default lighting (a mesh that
        names no lighting material) with its values edited: then a lighting material of its own."""
        return m.sod.index < 0 and material_print(m) != m.sod.material_print

    def _new_record(self, m: Any, name: str) -> LightingMaterial:
        p = m.sod
        colour = base_colour(m)[:3]
        record = LightingMaterial(name=name, diffuse=colour, ambient=np.array(p.ambient[:], dtype="<f4"),
                                  specular=np.array(p.specular[:], dtype="<f4"), specular_power=np.float32(p.specular_power))
        if p.lighting_model >= 0:
            record.lighting_model = int(p.lighting_model)
        return record

    def records(self) -> list[LightingMaterial]:
        out = []
        for i, record in enumerate(self.stored):
            m = self._chosen(i)
            if m is not None and material_print(m) != m.sod.material_print:
                _fit_material(record, m)
                name = self._export_name(m)
                if record.name != name:
                    record.name = name
            out.append(record)
        return out + list(self.fresh.values())


def _fit_material(record: LightingMaterial, m: Any) -> None:
    p = m.sod
    for field in ("ambient", "diffuse", "specular"):
        value = np.array(getattr(p, field)[:], dtype="<f4")
        if value.tobytes() != np.asarray(getattr(record, field), dtype="<f4").tobytes():
            setattr(record, field, value)
    shown = np.clip(np.nan_to_num(np.array(p.diffuse[:], dtype=np.float32)), 0.0, 1.0)
    colour = base_colour(m)[:3]
    if not np.array_equal(colour, shown):  # the node setup's colour was edited
        record.diffuse = colour
    power = np.float32(p.specular_power)
    if power.tobytes() != np.float32(record.specular_power).tobytes():
        record.specular_power = power
    if int(p.lighting_model) >= 0 and int(p.lighting_model) != int(record.lighting_model):
        record.lighting_model = int(p.lighting_model)
    if record.extra is not None and int(p.extra) != int(record.extra):
        record.extra = int(p.extra)



def _triangles(data: Any, a: dict) -> tuple[np.ndarray, np.ndarray]:
    """Corner (loop) indices of each triangle, faces in order (a triangle as Blender holds it,
    a quad or n-gon as Blender's triangulation of it), and each one's material slot."""
    start, total, slot = a["start"], a["total"], a["slot"]
    tris = total == 3
    direct = start[tris][:, None] + np.arange(3)[None, :]
    order = [np.flatnonzero(tris)]
    pieces = [direct]
    if np.any(total > 3):
        data.calc_loop_triangles()
        n = len(data.loop_triangles)
        loops = np.zeros(n * 3, dtype=np.int32)
        polygon = np.zeros(n, dtype=np.int32)
        data.loop_triangles.foreach_get("loops", loops)
        data.loop_triangles.foreach_get("polygon_index", polygon)
        big = total[polygon] > 3
        pieces.append(loops.reshape(-1, 3)[big])
        order.append(polygon[big])
    which = np.concatenate(order)
    loops_all = np.concatenate(pieces).astype(np.int64)
    sort = np.argsort(which, kind="stable")
    return loops_all[sort], slot[which[sort]]



def _image_texture(o: Any) -> str:
    """The texture a mesh made in Blender names: the first image of its materials' node setups."""
    for slot in o.material_slots:
        m = slot.material
        if m is None or not m.use_nodes or m.node_tree is None:
            continue
        for n in m.node_tree.nodes:
            if n.type == "TEX_IMAGE" and n.image is not None:
                return Path(bpy.path.abspath(n.image.filepath) or n.image.name).stem or n.image.name
    return ""


def set_texture(mesh: Mesh, texture: str) -> None:
    """Name ``texture`` as the mesh's diffuse texture, in the field its version has. A 1.93
    mesh always gets its entry, an untextured one an entry with no name and flags 0 (as an
    untextured mesh of the older versions names none): its readers read at least one."""
    if mesh.textures is not None:
        if mesh.textures:
            if mesh.textures[0].name != texture:
                mesh.textures[0].name = texture
        else:
            mesh.textures = [Texture(name=texture, flags=0)]
            if mesh.mesh_flags is None:
                mesh.mesh_flags = 0
    elif mesh.texture is not None:
        mesh.texture = texture


