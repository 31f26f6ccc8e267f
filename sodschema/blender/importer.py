"""A SOD model as Blender data: the import's plan (:mod:`sodschema.blender.plan`) made into
objects, meshes, materials, collections and keyframes.

Every piece a Blender value stands for is kept exactly as well (the whole file's JSON form on
the scene, per object its place in the node list and what Blender held when it was made), so
that :mod:`sodschema.blender.exporter` writes an untouched scene back byte for byte and takes
Blender's value wherever it changed: the checked hints of the glTF path, applied to Blender.
What to make is decided by the plan, without Blender; this module only makes it.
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
from sodschema.format.model import Sod
from sodschema.blender.fingerprint import (
    TEXCOORD_ATTRIBUTE,
    action_print,
    basis_print,
    material_print,
    mesh_print,
    pose_record,
)
from sodschema.blender.plan import SHOWN, ImportPlan, MaterialPlan, MeshPlan, ObjectPlan, plan_import

__all__ = ["import_sod", "build_plan", "TEXCOORD_ATTRIBUTE", "UV_NAME"]

UV_NAME = "UVMap"


def import_sod(sod: Sod, context: Any, *, name: str, textures: str | Path | None = None,
               source: str = "") -> list[Any]:
    """Build ``sod`` into the scene of ``context``; the objects made, in node order.

    ``textures`` is a folder of the game's ``.tga`` files, found by name without case.
    """
    scene = context.scene
    plan = plan_import(sod, name=name, textures=textures, fps=scene.render.fps / scene.render.fps_base)
    return build_plan(plan, sod, context, source=source)


def build_plan(plan: ImportPlan, sod: Sod, context: Any, *, source: str = "") -> list[Any]:
    """Make the Blender data of ``plan`` (of ``sod``) in the scene of ``context``; the objects
    made, in node order."""
    scene = context.scene
    file_id = uuid.uuid4().hex
    scene.sod.file_json = json.dumps(to_json(sod), separators=(",", ":"))
    scene.sod.file_id = file_id
    scene.sod.version = sod.version
    scene.sod.source = source
    top = bpy.data.collections.new(plan.name)
    scene.collection.children.link(top)
    scene.sod.collection = top.name
    collections = _Collections(top)
    images = {texture: bpy.data.images.load(str(path), check_existing=True) for texture, path in plan.images.items()}
    materials = [_material(m, file_id, images) for m in plan.materials]
    meshes = [_mesh(m, materials) for m in plan.meshes]
    objects: list[Any] = []
    for o in plan.objects:
        objects.append(_object(o, file_id, meshes, objects, collections))
    # a parent later in the list than its child (files may do that): link it now
    for o in plan.objects:
        if o.parent is not None and o.parent > o.index:
            objects[o.index].parent = objects[o.parent]
    for o, obj in zip(plan.objects, objects):
        if o.channels:
            _animation(o, obj)
    for obj in objects:  # what each transform is made of, for the export to tell an edit by
        obj.sod.pose = json.dumps(pose_record(obj))
    layer = context.view_layer.layer_collection.children.get(top.name)
    if layer is not None:  # what the user adds next goes into the ship's collection
        context.view_layer.active_layer_collection = layer
    return objects


class _Collections:
    """The model's collection, and hidden ones inside it made on first use."""

    def __init__(self, top: Any) -> None:
        self.top = top
        self.hidden: dict[str, Any] = {}

    def get(self, kind: str) -> Any:
        if kind == SHOWN:
            return self.top
        if kind not in self.hidden:
            c = bpy.data.collections.new(f"{self.top.name} {kind}")
            self.top.children.link(c)
            c.hide_viewport = True
            c.hide_render = True
            self.hidden[kind] = c
        return self.hidden[kind]


def _object(o: ObjectPlan, file_id: str, meshes: list[Any], made: list[Any], collections: _Collections) -> Any:
    data = meshes[o.mesh] if o.mesh is not None else None
    obj = bpy.data.objects.new(o.name or "node", data)
    p = obj.sod
    p.index = o.index
    p.file_id = file_id
    p.name = o.name
    p.blender_name = obj.name
    p.node_type = o.node_type
    p.emitter = o.emitter
    if data is not None:
        p.texture = o.texture
        p.texture_material = o.texture_material
        p.cull_type = o.cull_type
        p.mesh_print = mesh_print(data)
    else:
        obj.empty_display_type = o.empty_display
        obj.empty_display_size = o.empty_size
        obj.show_name = o.show_name
    if o.parent is not None:
        obj.parent = made[o.parent] if o.parent < o.index else None
        p.parent_was = o.parent
    obj.matrix_basis = Matrix(o.matrix.tolist())
    p.basis_print = basis_print(obj)
    collections.get(o.collection).objects.link(obj)
    return obj


def _material(m: MaterialPlan, file_id: str, images: dict[str, Any]) -> Any:
    mat = bpy.data.materials.new(m.label)
    p = mat.sod
    p.name = m.lighting_material
    p.index = m.index
    p.file_id = file_id
    p.blender_name = mat.name
    for key, value in m.values.items():
        setattr(p, key, value)
    mat.diffuse_color = m.colour
    mat.use_nodes = True
    bsdf = next((n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED"), None)
    if bsdf is not None:
        bsdf.inputs["Base Color"].default_value = m.colour
        image = images.get(m.texture)
        if image is not None:
            node = mat.node_tree.nodes.new("ShaderNodeTexImage")
            node.image = image
            node.location = (bsdf.location.x - 300, bsdf.location.y)
            mat.node_tree.links.new(node.outputs["Color"], bsdf.inputs["Base Color"])
    p.material_print = material_print(mat)
    return mat


def _mesh(m: MeshPlan, materials: list[Any]) -> Any:
    """A Blender mesh of the plan's arrays: the vertices, the faces, a UV map, the texcoord
    index per corner (:data:`TEXCOORD_ATTRIBUTE`), a slot per group."""
    mesh = bpy.data.meshes.new(m.name)
    for k in m.materials:
        mesh.materials.append(materials[k])
    flat = m.corners
    mesh.vertices.add(len(m.vertices))
    mesh.vertices.foreach_set("co", m.vertices.ravel())
    mesh.loops.add(len(flat))
    mesh.loops.foreach_set("vertex_index", flat[:, 0].astype(np.int32))
    mesh.polygons.add(len(m.totals))
    starts = np.concatenate([[0], np.cumsum(m.totals)[:-1]]).astype(np.int32) if len(m.totals) else np.zeros(0, np.int32)
    mesh.polygons.foreach_set("loop_start", starts)
    if bpy.app.version < (4, 0, 0):
        mesh.polygons.foreach_set("loop_total", m.totals.astype(np.int32))
    mesh.polygons.foreach_set("material_index", m.slots.astype(np.int32))
    uv = mesh.uv_layers.new(name=UV_NAME)
    uv.data.foreach_set("uv", m.uv.ravel())
    attribute = mesh.attributes.new(TEXCOORD_ATTRIBUTE, "INT", "CORNER")
    attribute.data.foreach_set("value", flat[:, 1].astype(np.int32))
    mesh.update(calc_edges=True)
    return mesh


def _animation(o: ObjectPlan, obj: Any) -> None:
    """The plan's keyframes of one animated object, in an action of its own."""
    obj.rotation_mode = "QUATERNION"
    obj.matrix_basis = Matrix(o.matrix.tolist())
    obj.sod.basis_print = basis_print(obj)
    action = bpy.data.actions.new(f"{obj.name} SOD")
    obj.animation_data_create()
    obj.animation_data.action = action
    for curve in o.curves:
        n = len(curve.frames)
        for axis in range(curve.values.shape[1]):
            fc = action.fcurves.find(curve.data_path, index=axis) or action.fcurves.new(curve.data_path, index=axis)
            points = fc.keyframe_points
            start = len(points)
            points.add(n)
            co = np.zeros((start + n, 2), dtype=np.float32)
            points.foreach_get("co", co.ravel())
            co[start:, 0] = curve.frames
            co[start:, 1] = curve.values[:, axis]
            points.foreach_set("co", co.ravel())
            fc.update()
    obj.sod.channels = ",".join(map(str, o.channels))
    obj.sod.action_print = action_print(obj)
