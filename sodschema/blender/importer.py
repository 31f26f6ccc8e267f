"""A SOD model as Blender data: objects, meshes, materials, collections and keyframes.

Every piece a Blender value stands for is kept exactly as well (the whole file's JSON form on
the scene, per object its place in the node list and what Blender held when it was made), so
that :mod:`sodschema.blender.exporter` writes an untouched scene back byte for byte and takes
Blender's value wherever it changed: the checked hints of the glTF path, applied to Blender.
"""

from __future__ import annotations

import json
import uuid
from pathlib import Path
from typing import Any

import bpy
import numpy as np
from mathutils import Matrix

from sodschema.derived.jsonform import to_json
from sodschema.format.model import ChannelType, Sod
from sodschema.format.tree import TreeNode
from sodschema.game.texturefiles import TextureFolder
from sodschema.semantics.scene import (
    Role,
    diffuse_texture,
    game_view,
    matrix4,
    mesh_groups,
    node_mesh,
    node_role,
    world_matrices,
)
from sodschema.blender.fingerprint import TEXCOORD_ATTRIBUTE, action_print, basis_print, material_print, mesh_print
from sodschema.blender.frame import to_blender_matrix, to_blender_points, to_blender_uv

__all__ = ["import_sod", "key_values", "TEXCOORD_ATTRIBUTE", "UV_NAME"]

UV_NAME = "UVMap"

_EMPTY_SHAPES = {Role.HARDPOINT: "SINGLE_ARROW", Role.SPRITE: "SPHERE", Role.EMITTER: "CONE",
                 Role.DAMAGE_POINT: "CUBE"}


def _blender_matrix(local_transform: np.ndarray) -> Matrix:
    return Matrix(to_blender_matrix(matrix4(local_transform)).tolist())


def key_values(key: np.ndarray) -> np.ndarray:
    """A matrix key as Blender's keyframe values: location, quaternion rotation, scale (float32,
    as keyframes hold them)."""
    position, rotation, size = _blender_matrix(key).decompose()
    return np.array([*position, *rotation, *size], dtype=np.float32)


def import_sod(sod: Sod, context: Any, *, name: str, textures: str | Path | None = None,
               source: str = "") -> list[Any]:
    """Build ``sod`` into the scene of ``context``; the objects made, in node order.

    ``textures`` is a folder of the game's ``.tga`` files, found by name without case.
    """
    scene = context.scene
    file_id = uuid.uuid4().hex
    scene.sod.file_json = json.dumps(to_json(sod), separators=(",", ":"))
    scene.sod.file_id = file_id
    scene.sod.version = sod.version
    scene.sod.source = source
    folder = TextureFolder(textures) if textures else None

    top = bpy.data.collections.new(name)
    scene.collection.children.link(top)
    scene.sod.collection = top.name
    hidden: dict[str, Any] = {}

    def side_collection(kind: str) -> Any:
        if kind not in hidden:
            c = bpy.data.collections.new(f"{name} {kind}")
            top.children.link(c)
            c.hide_viewport = True
            c.hide_render = True
            hidden[kind] = c
        return hidden[kind]

    roots = sod.tree()
    tree_nodes: list[TreeNode] = [None] * len(sod.nodes)  # type: ignore[list-item]
    for root in roots:
        for _, t in root.walk():
            tree_nodes[t.index] = t
    shown = set(game_view(sod))
    size = _model_size(sod)

    materials = _Materials(sod, file_id, folder)
    meshes: dict[int, Any] = {}
    objects: list[Any] = []
    for i, node in enumerate(sod.nodes):
        t = tree_nodes[i]
        role = node_role(t)
        mesh_record = node_mesh(sod, node)
        data = None
        if mesh_record is not None:
            data = meshes.get(id(mesh_record))
            if data is None:
                data = meshes[id(mesh_record)] = _mesh(mesh_record, node.name or "mesh", materials)
        obj = bpy.data.objects.new(node.name or "node", data)
        p = obj.sod
        p.index = i
        p.file_id = file_id
        p.name = node.name
        p.blender_name = obj.name
        p.node_type = int(node.node_type)
        p.emitter = node.emitter or ""
        if mesh_record is not None:
            p.texture = diffuse_texture(mesh_record)
            p.texture_material = mesh_record.texture_material or ""
            p.cull_type = int(mesh_record.cull_type or 0)
            p.mesh_print = mesh_print(data)
        if data is None:
            obj.empty_display_type = _EMPTY_SHAPES.get(role, "PLAIN_AXES")
            obj.empty_display_size = max(size * (0.03 if role == Role.HARDPOINT else 0.015), 1e-4)
            obj.show_name = role == Role.HARDPOINT
        if t.parent is not None:
            obj.parent = objects[t.parent.index] if t.parent.index < i else None
            p.parent_was = t.parent.index
        obj.matrix_basis = _blender_matrix(node.local_transform)
        p.basis_print = basis_print(obj)
        if i in shown:
            top.objects.link(obj)
        else:
            below_damage = any(a.node.name.lower() == "damage" for a in _ancestors(t))
            side_collection("damage" if below_damage else "other LODs").objects.link(obj)
        objects.append(obj)
    # a parent later in the list than its child (files may do that): link it now
    for i, t in enumerate(tree_nodes):
        if t.parent is not None and t.parent.index > i:
            objects[i].parent = objects[t.parent.index]
    _animation(sod, scene, objects)
    layer = context.view_layer.layer_collection.children.get(top.name)
    if layer is not None:  # what the user adds next goes into the ship's collection
        context.view_layer.active_layer_collection = layer
    return objects


def _ancestors(t: TreeNode):
    above = t.parent
    while above is not None:
        yield above
        above = above.parent


def _model_size(sod: Sod) -> float:
    """The extent of the model's vertices in the world, for the size of empties."""
    worlds = world_matrices(sod)
    lows, highs = [], []
    for node, world in zip(sod.nodes, worlds):
        mesh = node_mesh(sod, node)
        if mesh is None or not len(mesh.vertices):
            continue
        v = np.asarray(mesh.vertices, dtype=np.float64)
        v = v[np.all(np.isfinite(v), axis=1)]
        if not len(v):
            continue
        w = np.c_[v, np.ones(len(v))] @ world
        lows.append(w[:, :3].min(axis=0))
        highs.append(w[:, :3].max(axis=0))
    if not lows:
        return 1.0
    extent = float(np.max(np.max(highs, axis=0) - np.min(lows, axis=0)))
    return extent if np.isfinite(extent) and extent > 0 else 1.0


class _Materials:
    """One Blender material per lighting material and diffuse texture used together."""

    def __init__(self, sod: Sod, file_id: str, folder: TextureFolder | None) -> None:
        self.index = {m.name: i for i, m in reversed(list(enumerate(sod.lighting_materials)))}
        self.sod = sod
        self.file_id = file_id
        self.folder = folder
        self.made: dict[tuple[str, str], Any] = {}
        self.images: dict[str, Any] = {}

    def get(self, lighting_material: str, texture: str) -> Any:
        key = (lighting_material, texture.lower())
        found = self.made.get(key)
        if found is not None:
            return found
        i = self.index.get(lighting_material, -1)
        first = not any(k[0] == lighting_material for k in self.made)
        label = lighting_material or "SOD default"
        mat = bpy.data.materials.new(label if first or not texture else f"{label} {texture}")
        p = mat.sod
        p.name = lighting_material
        p.index = i
        p.file_id = self.file_id
        p.blender_name = mat.name
        if i >= 0:
            record = self.sod.lighting_materials[i]
            p.ambient = [float(x) for x in record.ambient]
            p.diffuse = [float(x) for x in record.diffuse]
            p.specular = [float(x) for x in record.specular]
            p.specular_power = float(record.specular_power)
            p.lighting_model = int(record.lighting_model)
            p.extra = int(record.extra or 0)
        colour = [float(np.clip(np.nan_to_num(c), 0.0, 1.0)) for c in p.diffuse] + [1.0]
        mat.diffuse_color = colour
        mat.use_nodes = True
        bsdf = next((n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED"), None)
        if bsdf is not None:
            bsdf.inputs["Base Color"].default_value = colour
            image = self._image(texture)
            if image is not None:
                node = mat.node_tree.nodes.new("ShaderNodeTexImage")
                node.image = image
                node.location = (bsdf.location.x - 300, bsdf.location.y)
                mat.node_tree.links.new(node.outputs["Color"], bsdf.inputs["Base Color"])
        p.material_print = material_print(mat)
        self.made[key] = mat
        return mat

    def _image(self, texture: str) -> Any:
        if not texture or self.folder is None:
            return None
        if texture not in self.images:
            path = self.folder.find(texture)
            self.images[texture] = bpy.data.images.load(str(path), check_existing=True) if path else None
        return self.images[texture]


def _mesh(record: Any, name: str, materials: _Materials) -> Any:
    """A Blender mesh of a SOD mesh: its vertices, its faces in file order (the polygons of the
    oldest meshes as they are), a UV map, the texcoord index per corner, a slot per group."""
    mesh = bpy.data.meshes.new(name)
    vertices = to_blender_points(record.vertices)
    texture = diffuse_texture(record)
    if record.polygons is not None and record.vertex_lighting_groups is None:
        corners = [np.asarray(p.corners, dtype=np.int64).reshape(-1, 2) for p in record.polygons]
        corners = [c for c in corners if len(c) >= 3 and c[:, 0].max() < len(vertices)]
        totals = np.array([len(c) for c in corners], dtype=np.int64)
        flat = np.concatenate(corners) if corners else np.zeros((0, 2), np.int64)
        slots = np.zeros(len(corners), dtype=np.int64)
        mesh.materials.append(materials.get(record.lighting_material or "", texture))
    else:
        groups = mesh_groups(record)
        # a face that indexes past the vertices cannot be a Blender face: left out of Blender's
        # mesh (sod validate reports it; the export writes the file's faces while the mesh is untouched)
        faces = [f[f[:, :, 0].max(axis=1) < len(vertices)] if len(f) else f
                 for f in (np.asarray(g.faces, dtype=np.int64).reshape(-1, 3, 2) for g in groups)]
        flat = np.concatenate(faces).reshape(-1, 2) if faces else np.zeros((0, 2), np.int64)
        totals = np.full(len(flat) // 3, 3, dtype=np.int64)
        slots = np.concatenate([np.full(len(f), k) for k, f in enumerate(faces)]) if faces else np.zeros(0, np.int64)
        for g in groups:
            mesh.materials.append(materials.get(g.lighting_material, texture))
    mesh.vertices.add(len(vertices))
    mesh.vertices.foreach_set("co", vertices.ravel())
    mesh.loops.add(len(flat))
    mesh.loops.foreach_set("vertex_index", flat[:, 0].astype(np.int32))
    mesh.polygons.add(len(totals))
    starts = np.concatenate([[0], np.cumsum(totals)[:-1]]).astype(np.int32) if len(totals) else np.zeros(0, np.int32)
    mesh.polygons.foreach_set("loop_start", starts)
    if bpy.app.version < (4, 0, 0):
        mesh.polygons.foreach_set("loop_total", totals.astype(np.int32))
    mesh.polygons.foreach_set("material_index", slots.astype(np.int32))
    uv = mesh.uv_layers.new(name=UV_NAME)
    texcoords = to_blender_uv(record.texcoords)
    index = flat[:, 1]
    inside = index < len(texcoords)
    per_corner = np.zeros((len(flat), 2), dtype=np.float32)
    per_corner[inside] = texcoords[index[inside]]
    uv.data.foreach_set("uv", per_corner.ravel())
    attribute = mesh.attributes.new(TEXCOORD_ATTRIBUTE, "INT", "CORNER")
    attribute.data.foreach_set("value", index.astype(np.int32))
    mesh.update(calc_edges=True)
    return mesh


def _animation(sod: Sod, scene: Any, objects: list[Any]) -> None:
    """Animation channels as keyframes: a matrix channel as location, rotation (quaternion)
    and scale keys, a scale channel as scale keys; ``period`` seconds over the scene's frame rate."""
    channels = sod.animation_channels or []
    if not channels:
        return
    first: dict[str, int] = {}
    for i, node in enumerate(sod.nodes):
        first.setdefault(node.name, i)
    fps = scene.render.fps / scene.render.fps_base
    by_object: dict[int, list[int]] = {}
    for c, channel in enumerate(channels):
        target = first.get(channel.node)
        if target is not None:
            by_object.setdefault(target, []).append(c)
    for i, found in by_object.items():
        obj = objects[i]
        obj.rotation_mode = "QUATERNION"
        obj.matrix_basis = _blender_matrix(sod.nodes[i].local_transform)
        obj.sod.basis_print = basis_print(obj)
        action = bpy.data.actions.new(f"{obj.name} SOD")
        obj.animation_data_create()
        obj.animation_data.action = action
        taken: set[str] = set()
        for c in found:
            channel = channels[c]
            keys = np.asarray(channel.keys)
            n = len(keys)
            if n == 0:
                continue
            step = float(channel.period) / n if np.isfinite(channel.period) and channel.period > 0 else 1.0 / fps
            frames = 1.0 + np.arange(n) * step * fps
            if int(channel.channel_type) == ChannelType.MATRIX and "matrix" not in taken:
                taken.add("matrix")
                values = np.array([key_values(k) for k in keys])
                curves: tuple[tuple[str, np.ndarray], ...] = (
                    ("location", values[:, :3]), ("rotation_quaternion", values[:, 3:7]), ("scale", values[:, 7:]))
            elif int(channel.channel_type) == ChannelType.SCALE and "scale" not in taken:
                taken.add("scale")
                values = keys.astype(np.float64).reshape(-1, 1).repeat(3, axis=1)
                curves = (("scale", values),)
            else:
                continue
            for path, values in curves:
                for axis in range(values.shape[1]):
                    fc = action.fcurves.find(path, index=axis) or action.fcurves.new(path, index=axis)
                    points = fc.keyframe_points
                    start = len(points)
                    points.add(n)
                    co = np.zeros((start + n, 2), dtype=np.float32)
                    points.foreach_get("co", co.ravel())
                    co[start:, 0] = frames
                    co[start:, 1] = values[:, axis]
                    points.foreach_set("co", co.ravel())
                    fc.update()
        obj.sod.channels = ",".join(map(str, found))
        obj.sod.action_print = action_print(obj)
