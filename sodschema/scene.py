"""What a SOD file shows: world transforms, node roles, the most detailed LOD, clean triangles.

The exporters (:mod:`sodschema.gltf`) and the preview renderer (:mod:`sodschema.render`) both
need these views of a :class:`~sodschema.model.Sod`; they are derived here once, from the node
list and :meth:`Sod.tree` (names are not unique, so nothing here is keyed by name).

Coordinates stay in the SOD frame (reference 9.5: Y up, left-handed, X mirrored against
right-handed tools). A MATRIX34 holds the rows RIGHT, UP, FRONT, POSITION and maps a point of
the node to its parent as a row vector: ``p_parent = p @ [right; up; front] + position``.
"""

from __future__ import annotations

import re
import weakref
from dataclasses import dataclass, field

import numpy as np

from .hints import hinted_fields
from .model import LightingMaterial, LightingModel, Mesh, NodeType, Sod, VertexLightingGroup
from .primitives import Record
from .schema import LIGHTING_MATERIAL, MESH, TEXTURE_LISTS, TEXTURE_MATERIALS
from .tree import TreeNode

__all__ = [
    "Role",
    "node_role",
    "matrix4",
    "world_matrices",
    "most_detailed",
    "Triangles",
    "group_triangles",
    "texture_names",
    "diffuse_texture",
    "blending",
    "triangle_count",
    "counts",
    "meshes",
    "mesh_counts",
    "lighting_model",
]

_LOD = re.compile(r"lod[ _]?(-?\d+)", re.I)


class Role:
    """What a node is for, in the words of the game's naming conventions (reference 5.4)."""

    MESH = "mesh"
    SPRITE = "sprite"
    EMITTER = "emitter"
    LOD_CONTROL = "lod control"
    LOD = "lod"
    """A null node named ``Lod<N>``: one level of detail."""
    HARDPOINT = "hardpoint"
    """A null node named ``hp...`` or below a node named ``hardpoints``."""
    DAMAGE_POINT = "damage point"
    """A null node below a node named ``damage``."""
    NULL = "null"


def node_role(tree_node: TreeNode) -> str:
    """The :class:`Role` of one node; an unknown node type gives ``"type N"``."""
    node = tree_node.node
    kind = node.node_type
    if kind == NodeType.MESH:
        return Role.MESH
    if kind == NodeType.SPRITE:
        return Role.SPRITE
    if kind == NodeType.EMITTER:
        return Role.EMITTER
    if kind == NodeType.LOD_CONTROL:
        return Role.LOD_CONTROL
    if kind != NodeType.NULL:
        return f"type {int(kind)}"
    if _LOD.fullmatch(node.name):
        return Role.LOD
    if node.name.lower().startswith("hp"):
        return Role.HARDPOINT
    return _marked_by_ancestor(tree_node.parent)


_ANCESTOR_MARK: "weakref.WeakKeyDictionary[TreeNode, str]" = weakref.WeakKeyDictionary()
"""What the nearest ``hardpoints``/``damage`` node at or above a tree node makes a null node
below it, remembered so that roles of a whole (maybe 65,535-deep) chain cost linear time."""


def _marked_by_ancestor(above: TreeNode | None) -> str:
    walked: list[TreeNode] = []
    mark = Role.NULL
    while above is not None:
        known = _ANCESTOR_MARK.get(above)
        if known is not None:
            mark = known
            break
        walked.append(above)
        name = above.node.name.lower()
        if name == "hardpoints":
            mark = Role.HARDPOINT
            break
        if name == "damage":
            mark = Role.DAMAGE_POINT
            break
        above = above.parent
    for tree_node in walked:
        _ANCESTOR_MARK[tree_node] = mark
    return mark


def matrix4(local_transform: np.ndarray) -> np.ndarray:
    """A MATRIX34 as a 4x4 float64 matrix for row vectors (``[x y z 1] @ M``).

    Non-finite entries make the identity: a transform with a NaN places nothing anywhere.
    """
    m = np.asarray(local_transform, dtype=np.float64).reshape(4, 3)
    out = np.eye(4)
    if np.all(np.isfinite(m)):
        out[:, :3] = m
    return out


def world_matrices(sod: Sod) -> list[np.ndarray]:
    """Each node's transform to the world (the frame of the roots), in ``sod.nodes`` order."""
    world: list[np.ndarray] = [np.eye(4)] * len(sod.nodes)
    for root in sod.tree():
        for _, tree_node in root.walk():
            local = matrix4(tree_node.node.local_transform)
            parent = tree_node.parent
            world[tree_node.index] = local if parent is None else local @ world[parent.index]
    return world


def most_detailed(sod: Sod) -> list[int]:
    """Indexes of the nodes drawn at the highest level of detail, in file order.

    Where sibling nodes are levels of detail (null nodes ``Lod0``, ``lod1``, ...), only the
    lowest-numbered one that holds a mesh is kept, with everything below it; a LOD-control
    node keeps its first child that holds a mesh. All other nodes are kept.
    """
    roots = sod.tree()
    has_mesh: dict[int, bool] = {}

    def holds_mesh(t: TreeNode) -> bool:
        if t.index not in has_mesh:
            has_mesh[t.index] = any(n.node.node_type == NodeType.MESH for _, n in t.walk())
        return has_mesh[t.index]

    kept: list[int] = []
    stack = list(reversed(roots))
    while stack:
        current = stack.pop()
        kept.append(current.index)
        children = current.children
        levels = {c.index: (int(m.group(1)), c) for c in children
                  if c.node.node_type == NodeType.NULL and (m := _LOD.fullmatch(c.node.name))}
        drop: set[int] = set()
        if levels:
            filled = [lvl for lvl, c in levels.values() if holds_mesh(c)]
            if filled:
                best = min(filled)
                drop = {i for i, (lvl, _) in levels.items() if lvl != best}
        elif current.node.node_type == NodeType.LOD_CONTROL:
            first = next((c for c in children if holds_mesh(c)), None)
            if first is not None:
                drop = {c.index for c in children if c is not first}
        stack.extend(c for c in reversed(children) if c.index not in drop)
    return sorted(kept)


@dataclass
class Triangles:
    """One vertex-lighting group as indexed triangles over unique (position, texcoord) pairs.

    A SOD face corner holds a position index and a separate texcoord index; formats with one
    index per corner need a vertex for every distinct pair, which these are.
    """

    positions: np.ndarray
    """``(n, 3)`` float32, the SOD frame."""
    texcoords: np.ndarray | None
    """``(n, 2)`` float32, or ``None`` when the mesh has no texture coordinates."""
    indices: np.ndarray
    """``(m, 3)`` uint32 into ``positions``, in the file's corner order."""
    source_vertices: np.ndarray
    """``(n,)`` the SOD vertex index each output vertex came from."""
    skipped: dict[str, int] = field(default_factory=dict)
    """Faces left out, by reason (``"index out of range"``, ``"non-finite vertex"``)."""
    sanitised: dict[str, int] = field(default_factory=dict)
    """Values replaced, by kind (``"non-finite texcoord"``: set to 0)."""

    def notes(self) -> list[str]:
        """Human-readable lines for what was skipped or replaced."""
        return ([f"skipped {n} face(s): {why}" for why, n in self.skipped.items()]
                + [f"replaced {n} {what}(s) by 0" for what, n in self.sanitised.items()])


def group_triangles(mesh: Mesh, group: VertexLightingGroup) -> Triangles:
    """The triangles of ``group`` with their own vertex list; bad faces are skipped and counted."""
    faces = np.asarray(group.faces, dtype=np.int64).reshape(-1, 3, 2)
    vertices = np.asarray(mesh.vertices, dtype="<f4").reshape(-1, 3)
    texcoords = np.asarray(mesh.texcoords, dtype="<f4").reshape(-1, 2)
    use_uv = len(texcoords) > 0
    skipped: dict[str, int] = {}

    ok = np.all(faces[:, :, 0] < len(vertices), axis=1)
    if use_uv:
        ok &= np.all(faces[:, :, 1] < len(texcoords), axis=1)
    if (bad := int(np.count_nonzero(~ok))):
        skipped["index out of range"] = bad
    faces = faces[ok]
    finite = np.all(np.isfinite(vertices), axis=1)
    ok = np.all(finite[faces[:, :, 0]], axis=1) if len(faces) else np.ones(0, bool)
    if (bad := int(np.count_nonzero(~ok))):
        skipped["non-finite vertex"] = bad
    faces = faces[ok]

    corners = faces.reshape(-1, 2)
    keys = corners[:, 0] * 65536 + corners[:, 1] if use_uv else corners[:, 0]
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    pairs = corners[first]
    sanitised: dict[str, int] = {}
    uv = None
    if use_uv:
        uv = texcoords[pairs[:, 1]].copy()
        bad_uv = ~np.isfinite(uv)
        if bad_uv.any():
            sanitised["non-finite texcoord"] = int(np.count_nonzero(np.any(bad_uv, axis=1)))
            uv[bad_uv] = 0.0
    return Triangles(
        positions=vertices[pairs[:, 0]] if len(pairs) else np.zeros((0, 3), "<f4"),
        texcoords=uv,
        indices=inverse.reshape(-1, 3).astype(np.uint32),
        source_vertices=pairs[:, 0].astype(np.int64),
        skipped=skipped,
        sanitised=sanitised,
    )


# --------------------------------------------------------------------------------------------
# textures and what a mesh holds


def _record(con) -> Record:
    while not isinstance(con, Record):
        con = con.subcon
    return con


_MESH = _record(MESH)


def texture_names(mesh: Mesh, path: str = "") -> list[tuple[str, str]]:
    """``(field path, name)`` of every texture a mesh names, in the order of the bytes, null
    names left out: the fields the schema marks as naming a texture (its texture or texture
    list, its assimilation texture). ``path`` is the mesh's own path, put before each."""
    return [(place.field_path(name), value) for place, name, value, hint in hinted_fields(_MESH, mesh, path)
            if hint.texture and isinstance(value, str) and value]


def diffuse_texture(mesh: Mesh) -> str:
    """The name of a mesh's diffuse texture: its single texture, or the first entry of the
    texture list that replaces it in 1.93; ``""`` for an untextured mesh."""
    for single, listed in TEXTURE_LISTS.items():
        value = mesh.__dict__.get(single)
        if value is not None:
            return value
        entries = mesh.__dict__.get(listed)
        if entries:
            return entries[0].name
    return ""


def blending(mesh: Mesh) -> str:
    """How a mesh is drawn, from its texture material (:data:`~sodschema.schema.TEXTURE_MATERIALS`,
    by name in any case; a null or unknown name draws as ``default``): ``opaque``, ``blended``,
    ``additive`` or ``cutout``."""
    name = (mesh.texture_material or "default").lower()
    return TEXTURE_MATERIALS.get(name, TEXTURE_MATERIALS["default"])


def triangle_count(mesh: Mesh) -> int:
    """The triangles of a mesh, over all its vertex-lighting groups."""
    return sum(len(g.faces) for g in mesh.vertex_lighting_groups)


def meshes(sod: Sod) -> list[Mesh]:
    """The meshes of a model, in node order."""
    return [node.mesh for node in sod.nodes if node.mesh is not None]


def mesh_counts(mesh: Mesh) -> dict[str, int]:
    """How many vertices and triangles a mesh has."""
    return {"vertices": len(mesh.vertices), "triangles": triangle_count(mesh)}


def counts(sod: Sod) -> dict[str, int | None]:
    """How many nodes, meshes, vertices, triangles, lighting materials, animation channels,
    animation references and legacy entries a model holds (``None``: the version has none)."""
    meshes_ = meshes(sod)
    return {
        "nodes": len(sod.nodes),
        "meshes": len(meshes_),
        "vertices": sum(len(m.vertices) for m in meshes_),
        "triangles": sum(triangle_count(m) for m in meshes_),
        "lighting_materials": len(sod.lighting_materials),
        "animation_channels": len(sod.animation_channels),
        "animation_references": None if sod.animation_references is None else len(sod.animation_references),
        "legacy_entries": None if sod.legacy_table is None else len(sod.legacy_table),
    }


_LIGHTING_MODEL = _record(LIGHTING_MATERIAL).field_of["lighting_model"].con
while not hasattr(_LIGHTING_MODEL, "meaning"):
    _LIGHTING_MODEL = _LIGHTING_MODEL.subcon


def lighting_model(material: LightingMaterial, version: str) -> LightingModel | None:
    """What a lighting material's stored lighting-model byte means in a file of ``version``
    (the schema says where it is shifted); ``None`` for a byte that means no known model."""
    meaning = _LIGHTING_MODEL.meaning(material.lighting_model, version)
    return None if meaning is None else LightingModel(meaning)
