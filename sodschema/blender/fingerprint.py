"""Fingerprints of what an import put into Blender: the checked hints' check.

Each piece of the scene that stands for SOD values (a mesh's geometry, an object's transform,
a material's values, an object's keyframes) is hashed when the import has made it and again
when the export reads it: the same fingerprint means the piece is as the file had it, so the
export writes the file's exact values; any other means an edit, and Blender's values win.
"""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np

__all__ = ["mesh_print", "basis_print", "material_print", "action_print", "mesh_arrays", "base_colour",
           "TEXCOORD_ATTRIBUTE", "POSE", "TRANSFORM_PATHS", "pose_record", "keyed_curves"]

TEXCOORD_ATTRIBUTE = "sod_texcoord"
"""Integer face-corner attribute: the SOD texture-coordinate index of each corner."""


def _digest(*parts: Any) -> str:
    h = hashlib.sha1()
    for part in parts:
        if isinstance(part, np.ndarray):
            h.update(str(part.dtype).encode())
            h.update(str(part.shape).encode())
            h.update(np.ascontiguousarray(part).tobytes())
        else:
            h.update(repr(part).encode("utf-8", "backslashreplace"))
        h.update(b"|")
    return h.hexdigest()


def mesh_arrays(mesh: Any, texcoord_attribute: str) -> dict[str, np.ndarray]:
    """A Blender mesh's geometry as arrays: ``co`` (n, 3), per corner ``vertex`` and ``texcoord``
    (the attribute, or -1), ``uv`` (the active UV map, or zeros), per face ``start``, ``total``,
    ``slot``."""
    n, nl, nf = len(mesh.vertices), len(mesh.loops), len(mesh.polygons)
    co = np.zeros(n * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", co)
    vertex = np.zeros(nl, dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", vertex)
    start = np.zeros(nf, dtype=np.int32)
    total = np.zeros(nf, dtype=np.int32)
    slot = np.zeros(nf, dtype=np.int32)
    mesh.polygons.foreach_get("loop_start", start)
    mesh.polygons.foreach_get("loop_total", total)
    mesh.polygons.foreach_get("material_index", slot)
    uv = np.zeros(nl * 2, dtype=np.float32)
    layer = mesh.uv_layers.active
    if layer is not None and nl:
        layer.data.foreach_get("uv", uv)
    texcoord = np.full(nl, -1, dtype=np.int32)
    attribute = mesh.attributes.get(texcoord_attribute)
    if attribute is not None and attribute.domain == "CORNER" and attribute.data_type == "INT" and nl:
        attribute.data.foreach_get("value", texcoord)
    return {"co": co.reshape(-1, 3), "vertex": vertex, "texcoord": texcoord, "uv": uv.reshape(-1, 2),
            "start": start, "total": total, "slot": slot,
            "uv_name": np.frombuffer((layer.name if layer is not None else "").encode(), dtype=np.uint8)}


def mesh_print(mesh: Any) -> str:
    a = mesh_arrays(mesh, TEXCOORD_ATTRIBUTE)
    return _digest(*(a[k] for k in sorted(a)), len(mesh.materials))


def basis_print(obj: Any) -> str:
    basis = np.array([list(r) for r in obj.matrix_basis], dtype=np.float32)
    inverse = np.array([list(r) for r in obj.matrix_parent_inverse], dtype=np.float32)
    return _digest(basis, inverse, obj.parent_type)


def material_print(mat: Any) -> str:
    p = mat.sod
    values = np.array([*p.ambient, *p.diffuse, *p.specular, p.specular_power], dtype=np.float32)
    return _digest(values, int(p.lighting_model), int(p.extra), p.name, base_colour(mat))


def base_colour(mat: Any) -> np.ndarray:
    """The Principled BSDF's base colour (or the viewport colour), float32 RGBA."""
    if mat.use_nodes and mat.node_tree is not None:
        for node in mat.node_tree.nodes:
            if node.type == "BSDF_PRINCIPLED":
                return np.array(node.inputs["Base Color"].default_value[:], dtype=np.float32)
    return np.array(mat.diffuse_color[:], dtype=np.float32)


def action_print(obj: Any) -> str:
    ad = obj.animation_data
    action = ad.action if ad is not None else None
    if action is None:
        return ""
    parts: list[Any] = [action.name]
    for fc in _fcurves(action):
        co = np.zeros(len(fc.keyframe_points) * 2, dtype=np.float32)
        fc.keyframe_points.foreach_get("co", co)
        parts += [fc.data_path, fc.array_index, co, fc.mute]
    return _digest(*parts)


def _fcurves(action: Any) -> list[Any]:
    return sorted(action.fcurves, key=lambda fc: (fc.data_path, fc.array_index))


POSE = (("location", 3), ("rotation_quaternion", 4), ("rotation_euler", 3), ("rotation_axis_angle", 4), ("scale", 3),
        ("delta_location", 3), ("delta_rotation_quaternion", 4), ("delta_rotation_euler", 3), ("delta_scale", 3))
"""The properties an object's transform (``matrix_basis``) is made of, each with its size."""
TRANSFORM_PATHS = frozenset(path for path, _ in POSE)


def pose_record(obj: Any) -> dict[str, Any]:
    """What an object's transform is made of: the :data:`POSE` properties (float32 as Blender
    holds them, as Python floats, so that JSON keeps them exactly), the rotation mode, the parent
    inverse and the parent type. The import keeps it; the export compares it, property by
    property, to tell an edit from what animation drives."""
    values = {path: [float(x) for x in np.array(getattr(obj, path)[:], dtype=np.float32)] for path, _ in POSE}
    inverse = np.array([list(r) for r in obj.matrix_parent_inverse], dtype=np.float32).ravel()
    return {"values": values, "rotation_mode": obj.rotation_mode, "parent_type": obj.parent_type,
            "parent_inverse": [float(x) for x in inverse]}


def keyed_curves(obj: Any) -> dict[tuple[str, int], Any]:
    """The F-curves of the object's action that drive its transform: of a :data:`POSE`
    property, with at least one key, not muted. An action with no keys drives nothing."""
    ad = obj.animation_data
    action = ad.action if ad is not None else None
    if action is None:
        return {}
    return {(fc.data_path, fc.array_index): fc for fc in action.fcurves
            if fc.data_path in TRANSFORM_PATHS and len(fc.keyframe_points) and not fc.mute}
