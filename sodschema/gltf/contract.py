"""What the glTF export writes and the import reads back: the frame change and the extras contract.

Both directions read every name and mapping from here, so a key is spelt once.

The frame (reference 9.5): SOD is Y up and left-handed, glTF Y up and right-handed. The export
mirrors X (``S = diag(-1, 1, 1)``): a position ``(x, y, z)`` becomes ``(-x, y, z)`` and a
transform ``M`` becomes ``S M S``; corner order is kept, so clockwise SOD fronts become
counter-clockwise glTF fronts. :func:`decompose` and :func:`compose` are the two directions of
one node or key transform.

The contract (:data:`CONTRACT_VERSION`): ``extras`` keys beginning ``sod_`` and the vertex
attribute :data:`INDEX_ATTRIBUTE`. Each value that glTF holds too (a transform, a colour, the
alpha mode) is a *checked hint*: the import takes it only while exporting it again gives what
the glTF holds (within float32 rounding), so a value edited in another tool wins. Values glTF
has no place for (end indices, the legacy table, texture flags) are taken as they are once they
have the right type. An import reads every contract version up to its own
(:data:`CONTRACT_VERSION` says what changed).

What the oldest versions store that glTF cannot say is carried the same way: the polygons of
1.0 and 1.2 meshes (:data:`Key.POLYGONS`, checked against the triangles, which must still be
the polygons' fans), the 1.0 mesh list that nodes name (:data:`Key.MESHES`,
:data:`Key.MESH_NAME`), the 16 numbers of a 1.0 transform (:data:`Key.MATRIX`) and the
texture and lighting-material tables of 1.2 (kept while they still go with the imported
meshes, else derived from them: :func:`sodschema.format.meshtables.derived_tables`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..format.model import LightingMaterial, LightingModel, NodeType
from ..semantics.scene import Role, lighting_byte, lighting_model
from ..format.schema import TEXTURE_MATERIALS

__all__ = [
    "CONTRACT_VERSION",
    "INDEX_ATTRIBUTE",
    "UNLIT",
    "Key",
    "ROLE_TYPES",
    "agrees",
    "alpha_mode",
    "compose",
    "decompose",
    "model_word",
    "model_byte",
    "roughness",
    "texture_material_of",
]

CONTRACT_VERSION = 3
"""The version of the extras contract an export writes (``sod_contract``).

1: tables as lists of lists (``[[name, flags], ...]``). 2: tables as lists of objects with the
field names of :data:`RECORD_FIELDS`, since Blender keeps a list of objects but turns a list
mixing strings and numbers into one string. 3: a lighting material's ``lighting_model`` word
is what the byte means in the file's version (:func:`model_word`: 1.2 and 1.4 store the model
plus one), where contracts 1 and 2 wrote the word of the byte's own number; and the keys of
versions 1.0 and 1.2: :data:`Key.POLYGONS`, :data:`Key.SHORT_POLYGONS`, :data:`Key.MESHES`,
:data:`Key.MESH_NAME`, :data:`Key.NODE_TYPE`, a mesh's :data:`Key.NAME` and a 16-number
:data:`Key.MATRIX`. Contract 0 is an export of before the contract (``asset.extras.sod_version``,
node, mesh and material keys only)."""

INDEX_ATTRIBUTE = "_SOD_INDEX"
"""Vertex attribute, VEC2 UNSIGNED_SHORT: the SOD vertex index and texture-coordinate index
behind each glTF vertex (SOD indices are UINT16, so every one fits; two shorts keep each
element on the 4-byte boundary glTF asks of vertex attributes)."""

UNLIT = "KHR_materials_unlit"


class Key:
    """The ``extras`` keys, by the glTF object that carries them."""

    # asset and the SOD root node (Blender keeps node extras, not asset.extras)
    CONTRACT = "sod_contract"
    VERSION = "sod_version"
    MAGIC = "sod_magic"
    CONVERSION = "sod_conversion"
    NOTES = "sod_notes"
    LEGACY_TABLE = "sod_legacy_table"
    """``[{first, second, data (as hex)}, ...]`` (1.0 to 1.6; the texture table of 1.2)."""
    MESHES = "sod_meshes"
    """The mesh list of the oldest layout (1.0), in file order: ``[{name, mesh}, ...]``,
    ``mesh`` the glTF mesh that holds it (or null: a mesh with no triangles, not exported).
    An entry is taken while that glTF mesh still carries the name (its :data:`NAME`); a mesh
    no node names is a glTF mesh no node shows."""
    LIGHTING_MATERIALS = "sod_lighting_materials"
    """Every lighting material in file order, each as :data:`LIGHTING_MATERIAL` holds one."""
    ANIMATION_CHANNELS = "sod_animation_channels"
    """Every animation channel in file order: ``{node, period, type, animation, keys}``
    (``animation`` the glTF animation index or null, ``keys`` a buffer view of the exact keys)."""
    ANIMATION_REFERENCES = "sod_animation_references"
    """``[{reference_type, node, anim, playback_offset}, ...]``."""
    # scenes
    VIEW = "sod_view"
    """On a scene that shows a view of the model (``"game"``: the game's normal view) through
    copies of its nodes; the import reads the scene that holds the nodes themselves."""
    VIEW_OF = "sod_view_of"
    """On a node of a view scene: the index of the node it copies."""
    # nodes
    TYPE = "sod_type"
    EMITTER = "sod_emitter"
    INDEX = "sod_index"
    """The node's place in the SOD node list."""
    NAME = "sod_name"
    """On a node, the SOD name, written only where several nodes share it (tools rename
    duplicates); on a mesh of the oldest layout's mesh list, that mesh's name."""
    NODE_TYPE = "sod_node_type"
    """The stored node type, written where the role (:data:`TYPE`) does not give it, and on
    every mesh node of 1.0 (whose type does not say that it names a mesh: 0 in the real file,
    and what the import gives a 1.0 node showing a mesh without this hint)."""
    MESH_NAME = "sod_mesh_name"
    """On a node of the oldest layout: the mesh name it stores. Which mesh a node shows is
    what its glTF mesh says; the stored name is kept where it names no mesh of the list (a
    name of no mesh, or of one with no triangles)."""
    PARENT = "sod_parent"
    """The stored parent name, written only where it names no node or closed a cycle."""
    MATRIX = "sod_matrix"
    """The exact MATRIX34 (12 numbers), or the 16 FLOATs of a 1.0 transform, written only where
    the TRS does not give its bits; taken while its MATRIX34 part (for 16 numbers: the rows'
    first three, :func:`sodschema.semantics.scene.matrix34`) agrees with the TRS."""
    # meshes
    TEXTURE_MATERIAL = "sod_texture_material"
    CULL_TYPE = "sod_cull_type"
    GROUPS = "sod_groups"
    """The lighting-material name of every vertex-lighting group, empty ones included."""
    VERTEX_COUNT = "sod_vertex_count"
    TEXCOORD_COUNT = "sod_texcoord_count"
    UNUSED_VERTICES = "sod_unused_vertices"
    """``[{index, value: [x, y, z]}, ...]`` (SOD frame): the vertices no face uses."""
    UNUSED_TEXCOORDS = "sod_unused_texcoords"
    MESH_FLAGS = "sod_mesh_flags"
    TEXTURES = "sod_textures"
    """``[{name, flags}, ...]``: a 1.93 texture list."""
    ASSIMILATION_TEXTURE = "sod_assimilation_texture"
    TEXTURE_TRAILER = "sod_texture_trailer"
    END_INDICES = "sod_end_indices"
    POLYGONS = "sod_polygons"
    """The corner count of every polygon of a 1.0 or 1.2 mesh, in order. The triangles are
    their fans from the first corner, in order; they become these polygons again while they
    still are such fans (each polygon on its own), else 3-corner polygons."""
    SHORT_POLYGONS = "sod_short_polygons"
    """``[{index, corners: [v0, t0, v1, t1, ...]}, ...]``: the polygons of fewer than three
    corners (no triangle holds them), by their place in :data:`POLYGONS`."""
    # materials
    LIGHTING_MATERIAL = "sod_lighting_material"
    """``{ambient, diffuse, specular, specular_power, lighting_model, extra}`` (and ``name`` in
    the root's list)."""
    LIGHTING_MATERIAL_MISSING = "sod_lighting_material_missing"
    TEXTURE = "sod_texture"
    BUMP_TEXTURE = "sod_bump_texture"
    # animations
    KEYS = "sod_keys"


RECORD_FIELDS = {
    Key.LEGACY_TABLE: ("first", "second", "data"),
    Key.ANIMATION_REFERENCES: ("reference_type", "node", "anim", "playback_offset"),
    Key.TEXTURES: ("name", "flags"),
    Key.UNUSED_VERTICES: ("index", "value"),
    Key.UNUSED_TEXCOORDS: ("index", "value"),
    Key.MESHES: ("name", "mesh"),
    Key.SHORT_POLYGONS: ("index", "corners"),
}
"""The fields of each table the extras hold, in order."""


def records(key: str, rows: list[tuple]) -> list[dict[str, Any]]:
    """A table for the extras: one object per row."""
    fields = RECORD_FIELDS[key]
    return [dict(zip(fields, row)) for row in rows]


def rows_of(key: str, value: Any) -> list[tuple] | None:
    """The rows of a table in the extras, contract 2 (objects) or 1 (lists); ``None`` if neither.
    A field an object leaves out is ``None`` (pygltflib and Blender drop empty strings and nulls)."""
    fields = RECORD_FIELDS[key]
    if not isinstance(value, list):
        return None
    out: list[tuple] = []
    for row in value:
        if isinstance(row, dict):  # a field left out is null or empty (writers drop those)
            out.append(tuple(row.get(f) for f in fields))
        elif isinstance(row, list) and fields[-1] == "value" and len(row) > 1:
            out.append((row[0], row[1:]))  # contract 1: [index, x, y, z]
        elif isinstance(row, list) and len(row) == len(fields):
            out.append(tuple(row))
        else:
            return None
    return out


ROLE_TYPES: dict[str, NodeType] = {
    Role.NULL: NodeType.NULL, Role.MESH: NodeType.MESH, Role.SPRITE: NodeType.SPRITE, Role.EMITTER: NodeType.EMITTER,
    Role.LOD_CONTROL: NodeType.LOD_CONTROL, Role.LOD: NodeType.NULL, Role.HARDPOINT: NodeType.NULL,
    Role.DAMAGE_POINT: NodeType.NULL,
}
"""The node type each role word of ``sod_type`` (:class:`~sodschema.semantics.scene.Role`) gives on import."""


def model_word(material: LightingMaterial, version: str) -> str | int:
    """The contract's ``lighting_model`` of a material of a file of ``version``: the word of
    what its byte means there, or the byte itself where it means no known model."""
    meaning = lighting_model(material, version)
    return int(material.lighting_model) if meaning is None else meaning.name.lower()


def model_byte(word: Any, version: str, contract: int) -> int | None:
    """The lighting-model byte a contract's ``lighting_model`` stands for in a file of
    ``version`` (:func:`model_word`; contracts before 3 wrote the word of the byte's own
    number), or ``None`` when it is neither a model's word nor a byte."""
    if isinstance(word, str):
        member = next((m for m in LightingModel if m.name.lower() == word), None)
        if member is None:
            return None
        return int(member) if contract < 3 else lighting_byte(member, version)
    if type(word) is float and word.is_integer():
        word = int(word)
    return word if type(word) is int and 0 <= word <= 0xFF else None


_ALPHA_MODES = {"opaque": "OPAQUE", "blended": "BLEND", "additive": "BLEND", "cutout": "MASK"}
"""glTF's ``alphaMode`` for each way the schema says a texture material is drawn."""


def alpha_mode(texture_material: str | None) -> str:
    """The glTF ``alphaMode`` of a SOD texture material."""
    drawn = TEXTURE_MATERIALS.get((texture_material or "default").lower(), TEXTURE_MATERIALS["default"])
    return _ALPHA_MODES[drawn]


def texture_material_of(mode: str) -> str:
    """The SOD texture material for a glTF ``alphaMode``."""
    return {"BLEND": "alpha", "MASK": "alphathreshold"}.get(mode, "default")


def _unit(value: Any, default: float) -> float:
    f = float(value)
    return min(1.0, max(0.0, f)) if math.isfinite(f) else default


def base_colour(diffuse: Any) -> list[float]:
    """``baseColorFactor`` of a lighting material's diffuse colour."""
    return [_unit(c, 1.0) for c in diffuse] + [1.0]


def roughness(model: LightingModel | None, specular_power: Any) -> float:
    """``roughnessFactor`` of a phong exponent (``sqrt(2 / (power + 2))``); 1 for other models
    (``model`` is what the lighting-model byte means: :func:`sodschema.semantics.scene.lighting_model`)."""
    if model != LightingModel.PHONG:
        return 1.0
    power = float(specular_power)
    if not math.isfinite(power) or power < 0:
        return 1.0
    return _unit(math.sqrt(2.0 / (power + 2.0)), 1.0)


def agrees(a: Any, b: Any, tolerance: float = 1e-6) -> bool:
    """Whether two numbers or arrays are equal within float32 rounding (relative to 1 or the value)."""
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    if x.shape != y.shape:
        return False
    return bool((np.abs(x - y) <= tolerance * np.maximum(1.0, np.abs(y))).all())


_FLIP3 = np.diag([-1.0, 1.0, 1.0])


def decompose(local_transforms: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Translation, rotation (unit quaternions x y z w), scale of MATRIX34s, in the glTF frame.

    Works on a stack ``(n, 4, 3)``. The rotation is the nearest one to the 3x3 part (polar
    decomposition); the last array holds, per matrix, how far ``T R S`` is from the input
    (0 for every orthogonal matrix, also mirrored ones: a reflection is a negative scale).
    """
    m = np.asarray(local_transforms, dtype=np.float64).reshape(-1, 4, 3)
    linear = np.swapaxes(m[:, :3, :], 1, 2)  # column vectors: columns right, up, front
    linear = _FLIP3 @ linear @ _FLIP3
    translation = m[:, 3, :] * np.array([-1.0, 1.0, 1.0])
    u, _, vt = np.linalg.svd(linear)
    rotation = u @ vt
    improper = np.linalg.det(rotation) < 0
    if improper.any():
        u[improper, :, 2] *= -1  # make a proper rotation; the reflection goes into the scale
        rotation = u @ vt
    scale = np.einsum("nji,nji->ni", rotation, linear)  # diag(R^T L)
    residual = np.abs(rotation * scale[:, None, :] - linear).max(axis=(1, 2))
    return translation, quaternions(rotation), scale, residual


# quaternions(): per formula (by trace, by m00, m11, m22), the flat 3x3 entries a, b of each
# component as a + sign * b (for the component that is s / 4: any, overwritten), and the entries
# whose sum with 1 is s's radicand: 1 + trace, or 1 + mii - mjj - mkk
_Q_A = np.array([[7, 2, 3, 0], [0, 1, 2, 7], [1, 0, 5, 2], [2, 5, 0, 3]])
_Q_B = np.array([[5, 6, 1, 0], [0, 3, 6, 5], [3, 0, 7, 6], [6, 7, 0, 1]])
_Q_SIGN = np.array([[-1.0, -1, -1, 1], [1, 1, 1, -1], [1, 1, 1, -1], [1, 1, 1, -1]])
_Q_QUARTER = np.array([3, 0, 1, 2])  # which component is s / 4
_Q_DIAGONAL = np.array([[0, 4, 8], [0, 4, 8], [4, 0, 8], [8, 0, 4]])


def quaternions(r: np.ndarray) -> np.ndarray:
    """Unit quaternions (x, y, z, w) of proper rotation matrices ``(n, 3, 3)``.

    Each matrix takes the formula of its largest of trace, ``m00``, ``m11`` and ``m22`` (in that
    order of preference), the one whose divisor is far from 0. The formulas are gathered per
    matrix from tables (:data:`_Q_A` and the rest), so the whole stack takes the same dozen
    numpy calls; every number is the same sum, difference and quotient as the formula's written
    out (``a - b`` is ``a + (-b)`` to the bit)."""
    r = np.asarray(r, dtype=np.float64).reshape(-1, 3, 3)
    flat = r.reshape(-1, 9)
    m00, m11, m22 = flat[:, 0], flat[:, 4], flat[:, 8]
    trace = m00 + m11 + m22
    by_trace = trace > 0
    by_x = ~by_trace & (m00 > m11) & (m00 > m22)
    by_y = ~by_trace & ~by_x & (m11 > m22)
    formula = np.where(by_trace, 0, np.where(by_x, 1, np.where(by_y, 2, 3)))
    rows = np.arange(len(r))
    diagonal = flat[rows[:, None], _Q_DIAGONAL[formula]]
    radicand = np.where(by_trace, 1.0 + trace, 1.0 + diagonal[:, 0] - diagonal[:, 1] - diagonal[:, 2])
    with np.errstate(invalid="ignore", divide="ignore"):  # a matrix that is no rotation
        s = 2.0 * np.sqrt(radicand)
        q = (flat[rows[:, None], _Q_A[formula]] + _Q_SIGN[formula] * flat[rows[:, None], _Q_B[formula]]) / s[:, None]
    q[rows, _Q_QUARTER[formula]] = s / 4
    q /= np.sqrt(np.add.reduce(q * q, axis=1, keepdims=True))  # np.linalg.norm's own sum, without its checks
    q[q[:, 3] < 0] *= -1
    return q


# rotation_matrices(): the ten products of two components (xx xy xz xw yy yz yw zz zw ww),
# and each of the nine entries as 2 (a + sign * b), from which the diagonal's is 1 minus it
_R_I = np.array([0, 0, 0, 0, 1, 1, 1, 2, 2, 3])
_R_J = np.array([0, 1, 2, 3, 1, 2, 3, 2, 3, 3])
_R_A = np.array([4, 1, 2, 1, 0, 5, 2, 5, 0])
_R_B = np.array([7, 8, 6, 8, 7, 3, 6, 3, 4])
_R_SIGN = np.array([1.0, -1, 1, 1, 1, -1, -1, 1, 1])
_R_DIAGONAL = np.array([0, 4, 8])


def rotation_matrices(q: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(n, 3, 3)`` of quaternions ``(n, 4)`` (x y z w; normalised here).

    Entry by entry the written-out formula (``1 - 2 (y y + z z)``, ``2 (x y - z w)``, ...), its
    products and sums made for all nine at once from tables (:data:`_R_A` and the rest; ``a -
    b`` is ``a + (-b)`` to the bit)."""
    q = np.asarray(q, dtype=np.float64).reshape(-1, 4)
    norm = np.sqrt(np.add.reduce(q * q, axis=1, keepdims=True))  # np.linalg.norm's own sum
    q = np.divide(q, norm, out=np.tile([0.0, 0, 0, 1], (len(q), 1)), where=norm > 0)
    products = q[:, _R_I] * q[:, _R_J]
    out = 2.0 * (products[:, _R_A] + _R_SIGN * products[:, _R_B])
    out[:, _R_DIAGONAL] = 1.0 - out[:, _R_DIAGONAL]
    return out.reshape(-1, 3, 3)


def compose(translation: np.ndarray, rotation: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """The inverse of :func:`decompose`: MATRIX34s ``(n, 4, 3)`` float64 in the SOD frame."""
    linear = rotation_matrices(rotation) * np.asarray(scale, np.float64).reshape(-1, 1, 3)
    return from_gltf_matrix(linear, translation)


def from_gltf_matrix(linear: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """MATRIX34s ``(n, 4, 3)`` of glTF-frame 3x3 parts (column vectors) and translations."""
    linear = _FLIP3 @ np.asarray(linear, np.float64).reshape(-1, 3, 3) @ _FLIP3
    out = np.empty((len(linear), 4, 3))
    out[:, :3, :] = np.swapaxes(linear, 1, 2)
    out[:, 3, :] = np.asarray(translation, np.float64).reshape(-1, 3) * np.array([-1.0, 1.0, 1.0])
    return out


def key_times(n: int, period: float) -> np.ndarray | None:
    """The ``n + 1`` float32 key times of a looping channel: ``i * period / n``, the last one
    closing the loop; ``None`` where ``period`` cannot space them strictly increasing."""
    if n <= 0 or not math.isfinite(period) or period <= 0:
        return None
    times = (np.arange(n + 1) * (period / n)).astype("<f4")
    return times if (np.diff(times) > 0).all() else None


FALLBACK_KEY_SPACING = 1.0 / 30.0
"""Seconds between keys where the period cannot space them."""
