"""What a SOD file shows: world transforms, node roles, the game's view (most detailed LOD, no
overlays), clean triangles.

The exporters (:mod:`sodschema.gltf`) and the preview renderer (:mod:`sodschema.preview.picture`) both
need these views of a :class:`~sodschema.format.model.Sod`; they are derived here once, from the node
list and :meth:`Sod.tree` (names are not unique, so nothing here is keyed by name).

Coordinates stay in the SOD frame (reference 9.5: Y up, left-handed, X mirrored against
right-handed tools). A MATRIX34 holds the rows RIGHT, UP, FRONT, POSITION and maps a point of
the node to its parent as a row vector: ``p_parent = p @ [right; up; front] + position``.
"""

from __future__ import annotations

import re
import weakref
from dataclasses import dataclass, field
from typing import Sequence, Union

import numpy as np

from ..format.hints import hinted_fields
from ..format.model import LightingMaterial, LightingModel, Mesh, Node, NodeType, Polygon, Sod, VertexLightingGroup
from ..format.records import Record
from ..format.schema import LIGHTING_MODEL, MESH, TEXTURE_LISTS, TEXTURE_MATERIALS
from ..format.tree import TreeNode
from ..base.words import count

__all__ = [
    "Role",
    "node_role",
    "matrix4",
    "matrix34",
    "drops_nothing",
    "world_matrices",
    "model_extent",
    "node_mesh",
    "polygon_fans",
    "mesh_groups",
    "most_detailed",
    "game_view",
    "overlay_meshes",
    "channel_targets",
    "DAMAGE",
    "lod_levels",
    "is_overlay",
    "LodChoice",
    "Triangles",
    "group_triangles",
    "triangles_of_groups",
    "texture_names",
    "diffuse_texture",
    "diffuse_colour",
    "blending",
    "triangle_count",
    "counts",
    "meshes",
    "mesh_counts",
    "lighting_model",
    "lighting_byte",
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
    if kind == NodeType.MESH or node.mesh_name:  # the oldest nodes name their mesh whatever their type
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
        if name == DAMAGE:
            mark = Role.DAMAGE_POINT
            break
        above = above.parent
    for tree_node in walked:
        _ANCESTOR_MARK[tree_node] = mark
    return mark


def matrix34(local_transform: np.ndarray) -> np.ndarray:
    """A node's transform as a MATRIX34 (rows right, up, front, position), float32.

    The 16 FLOATs of the oldest files (14.2) are taken as the same four rows with a fourth
    column: an assumption (the only real file holds identities, so the element order is not
    known), under which the fourth column is dropped here. Version conversion keeps a
    transform other than the identity only when asked to be lossy.
    """
    m = np.asarray(local_transform, dtype="<f4")
    if m.size == 16:
        return np.ascontiguousarray(m.reshape(4, 4)[:, :3])
    return m.reshape(4, 3)


_UNIT_COLUMN = np.array([0.0, 0.0, 0.0, 1.0], dtype="<f4")


def drops_nothing(local_transform: np.ndarray, *, bits: bool = False) -> bool:
    """Whether :func:`matrix34` keeps all a node's transform says: always for a MATRIX34; for
    16 FLOATs, where the fourth column is ``(0, 0, 0, 1)``, by value (``-0.0`` is ``0.0``), or
    with ``bits=True`` bit for bit, as an exact round trip needs."""
    m = np.asarray(local_transform, dtype="<f4")
    if m.size != 16:
        return True
    column = m.reshape(4, 4)[:, 3]
    if bits:
        return column.tobytes() == _UNIT_COLUMN.tobytes()
    return bool(np.array_equal(column, _UNIT_COLUMN))


def matrix4(local_transform: np.ndarray) -> np.ndarray:
    """A node's transform as a 4x4 float64 matrix for row vectors (``[x y z 1] @ M``): a
    MATRIX34 (or the rows of a 16-FLOAT transform, see :func:`matrix34`) with the column
    ``(0, 0, 0, 1)``.

    Non-finite entries make the identity: a transform with a NaN places nothing anywhere.
    """
    m = matrix34(local_transform).astype(np.float64)
    out = np.eye(4)
    if np.all(np.isfinite(m)):
        out[:, :3] = m
    return out


def node_mesh(sod: Sod, node: Node) -> Mesh | None:
    """The mesh a node shows: its own, or in the oldest files the first record of the mesh
    list whose name the node's ``mesh_name`` gives (``None`` for a null or unknown name)."""
    if node.mesh is not None:
        return node.mesh
    if node.mesh_name and sod.meshes:
        for mesh in sod.meshes:
            if mesh.name == node.mesh_name:
                return mesh
    return None


def polygon_fans(polygons: list[Polygon]) -> np.ndarray:
    """The triangles of polygons as FACEs ``(n, 3, 2)``: a fan from each polygon's first
    corner, ``(c0, c1, c2), (c0, c2, c3), ...``, so the winding is the polygon's (14.1; that the
    engine fans from the first corner is probable). A polygon of fewer than three corners gives
    no triangle."""
    fans = []
    for polygon in polygons:
        c = np.asarray(polygon.corners, dtype="<u2").reshape(-1, 2)
        if len(c) < 3:
            continue
        rest = np.arange(1, len(c) - 1)
        fans.append(np.stack([np.repeat(c[:1], len(rest), axis=0), c[rest], c[rest + 1]], axis=1))
    if not fans:
        return np.zeros((0, 3, 2), "<u2")
    return np.concatenate(fans).astype("<u2")


def mesh_groups(mesh: Mesh) -> list[VertexLightingGroup]:
    """A mesh's faces as vertex-lighting groups: its own, or where it stores polygons one group
    of their fans (:func:`polygon_fans`) lit with the mesh's lighting material (null for the
    oldest meshes, which name none)."""
    if mesh.vertex_lighting_groups is not None:
        return mesh.vertex_lighting_groups
    return [VertexLightingGroup(lighting_material=mesh.lighting_material or "",
                                faces=polygon_fans(mesh.polygons or []))]


def world_matrices(sod: Sod) -> list[np.ndarray]:
    """Each node's transform to the world (the frame of the roots), in ``sod.nodes`` order."""
    world: list[np.ndarray] = [np.eye(4)] * len(sod.nodes)
    for root in sod.tree():
        for _, tree_node in root.walk():
            local = matrix4(tree_node.node.local_transform)
            parent = tree_node.parent
            world[tree_node.index] = local if parent is None else local @ world[parent.index]
    return world


def model_extent(sod: Sod) -> float:
    """The largest side of the box around the model's vertices in the world: every mesh of
    every node (all levels of detail and overlays), finite vertices only; 0.0 without any.

    >>> from sodschema.format.model import Mesh, Node, NodeType, Sod
    >>> mesh = Mesh(vertices=np.array([[0, 0, 0], [2, 1, 0]], dtype="<f4"))
    >>> model_extent(Sod(version="1.8", nodes=[Node(name="m", node_type=NodeType.MESH, mesh=mesh)]))
    2.0
    """
    lows, highs = [], []
    for node, world in zip(sod.nodes, world_matrices(sod)):
        mesh = node_mesh(sod, node)
        if mesh is None or not len(mesh.vertices):
            continue
        v = np.asarray(mesh.vertices, dtype=np.float64).reshape(-1, 3)
        v = v[np.all(np.isfinite(v), axis=1)]
        if not len(v):
            continue
        w = np.c_[v, np.ones(len(v))] @ world
        lows.append(w[:, :3].min(axis=0))
        highs.append(w[:, :3].max(axis=0))
    if not lows:
        return 0.0
    extent = float(np.max(np.max(highs, axis=0) - np.min(lows, axis=0)))
    return extent if np.isfinite(extent) else 0.0


LodChoice = Union[str, int]
"""Which level of detail a view shows: ``"best"`` (the one with the most triangles), ``"all"``,
or a level number ``N`` (the level named ``lodN``)."""


def _triangle_count(sod: Sod, t: TreeNode, memo: dict[int, int]) -> int:
    """Triangles of the meshes at and below ``t``."""
    if t.index not in memo:
        memo[t.index] = sum(triangle_count(mesh) for _, n in t.walk() if (mesh := node_mesh(sod, n.node)) is not None)
    return memo[t.index]


def _levels(current: TreeNode) -> list[tuple[int, TreeNode]]:
    """The children of ``current`` that are levels of detail, with their numbers: null nodes
    named ``lodN``, or every child of a LOD-control node (numbered in order) that has none."""
    children = current.children
    levels = [(int(m.group(1)), c) for c in children
              if c.node.node_type == NodeType.NULL and (m := _LOD.fullmatch(c.node.name))]
    if not levels and current.node.node_type == NodeType.LOD_CONTROL:
        levels = list(enumerate(children))
    return levels


def lod_levels(sod: Sod) -> list[int]:
    """The level numbers a ``lod=N`` view can choose (:func:`game_view`), sorted; empty for a
    model without levels of detail."""
    return sorted({number for root in sod.tree() for _, t in root.walk() for number, _ in _levels(t)})


def _chosen_level(sod: Sod, current: TreeNode, lod: LodChoice, memo: dict[int, int]) -> TreeNode | None:
    """The child of ``current`` kept where its children are levels of detail, or ``None``
    when they are not (or ``lod`` is ``"all"``)."""
    if lod == "all":
        return None
    levels = _levels(current)
    if not levels:
        return None
    if not isinstance(lod, str):
        named = [c for number, c in levels if number == lod]
        if named:
            return named[0]
    filled = [(_triangle_count(sod, c, memo), -number, c) for number, c in levels]
    most = max(filled, key=lambda item: item[:2])
    return most[2] if most[0] > 0 else None


DAMAGE = "damage"
"""The name (without case) of the node whose meshes are overlays and whose nulls are damage points."""


def _is_damage(node: Node) -> bool:
    return node.name.lower() == DAMAGE


def is_overlay(tree_node: TreeNode) -> bool:
    """A mesh below a node named ``damage``: Borg-assimilation plating and damage meshes, which
    the game shows only when a ship is assimilated or hit, not in its normal view."""
    if tree_node.node.node_type != NodeType.MESH:
        return False
    above = tree_node.parent
    while above is not None:
        if _is_damage(above.node):
            return True
        above = above.parent
    return False


def overlay_meshes(sod: Sod, tree: list[TreeNode] | None = None) -> list[int]:
    """Indexes of the overlay meshes of ``sod`` (:func:`is_overlay`: every mesh below a node
    named ``damage``), in file order, from one walk down the tree (``sod.tree()`` where
    ``tree`` is not given).

    >>> from sodschema.format.model import Node, NodeType, Sod
    >>> sod = Sod(version="1.8", nodes=[Node(name="ship"), Node(name="damage", parent="ship"),
    ...       Node(name="plating", parent="damage", node_type=NodeType.MESH)])
    >>> overlay_meshes(sod)
    [2]
    """
    found: list[int] = []
    stack = [(root, False) for root in reversed(sod.tree() if tree is None else tree)]
    while stack:  # top-down, carrying "below a damage node" (a chain may be 65,535 deep)
        current, below_damage = stack.pop()
        if below_damage and current.node.node_type == NodeType.MESH:
            found.append(current.index)
        below_damage = below_damage or _is_damage(current.node)
        stack.extend((c, below_damage) for c in reversed(current.children))
    return sorted(found)


def channel_targets(sod: Sod) -> list[int | None]:
    """The node each animation channel of ``sod`` animates, by index in ``sod.nodes``: the
    first node of the channel's node name, or None where no node has that name.

    >>> from sodschema.format.model import AnimationChannel, ChannelType, Node, Sod
    >>> sod = Sod(version="1.8", nodes=[Node(name="a"), Node(name="b"), Node(name="b")],
    ...           animation_channels=[AnimationChannel(node="b", channel_type=ChannelType.MATRIX),
    ...                               AnimationChannel(node="c", channel_type=ChannelType.MATRIX)])
    >>> channel_targets(sod)
    [1, None]
    """
    first_of: dict[str, int] = {}
    for i, node in enumerate(sod.nodes):
        first_of.setdefault(node.name, i)
    return [first_of.get(channel.node) for channel in sod.animation_channels or []]


def game_view(sod: Sod, *, lod: LodChoice = "best", overlays: bool = False,
              tree: list[TreeNode] | None = None) -> list[int]:
    """Indexes of the nodes the game shows in a ship's normal view, in file order.

    Where sibling null nodes are levels of detail (``Lod0``, ``lod1``, ...) or a LOD-control
    node holds them, one level is kept with everything below it: with ``lod="best"`` the one
    whose meshes hold the most triangles (the game's numbering does not say: in the stock
    files the highest number is the most detailed, but ``lod0`` and ``lod1`` may be either),
    ties to the lowest number; with a number ``N`` the level numbered ``N`` (the group's best
    where it has none); with ``"all"`` every level. Meshes below a ``damage`` node
    (:func:`is_overlay`) and what hangs below them are left out unless ``overlays``. All other
    nodes are kept. ``tree`` is ``sod.tree()`` where the caller has made it already.
    """
    memo: dict[int, int] = {}
    kept: list[int] = []
    roots = sod.tree() if tree is None else tree
    hidden = set() if overlays else set(overlay_meshes(sod, roots))
    stack = list(reversed(roots))
    while stack:
        current = stack.pop()
        if current.index in hidden:
            continue  # with all that hangs below it
        kept.append(current.index)
        chosen = _chosen_level(sod, current, lod, memo)
        children = current.children
        if chosen is not None:
            control = current.node.node_type == NodeType.LOD_CONTROL
            children = [c for c in children if c is chosen
                        or not (control or c.node.node_type == NodeType.NULL and _LOD.fullmatch(c.node.name))]
        stack.extend(reversed(children))
    return sorted(kept)


def most_detailed(sod: Sod) -> list[int]:
    """Indexes of the nodes of the game's normal view: :func:`game_view` with its defaults
    (the level of detail with the most triangles, no overlays)."""
    return game_view(sod)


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
    source_texcoords: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    """``(n,)`` the SOD texture-coordinate index of each output vertex (of its first corner
    when the mesh has no texture coordinates)."""
    skipped: dict[str, int] = field(default_factory=dict)
    """Faces left out, by reason (``"index out of range"``, ``"non-finite vertex"``)."""
    sanitised: dict[str, int] = field(default_factory=dict)
    """Values replaced, by kind (``"non-finite texcoord"``: set to 0)."""

    def notes(self) -> list[str]:
        """Human-readable lines for what was skipped or replaced."""
        return ([f"skipped {count(n, 'face')}: {why}" for why, n in self.skipped.items()]
                + [f"replaced {count(n, what)} by 0" for what, n in self.sanitised.items()])


def _first_and_inverse(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(keys, return_index=True, return_inverse=True)[1:]`` of a 1-D integer array,
    as ``np.unique`` makes them (a stable sort, the first of each run), without its wrapping."""
    order = keys.argsort(kind="stable")
    ordered = keys[order]
    starts = np.empty(len(keys), bool)
    starts[:1] = True
    np.not_equal(ordered[1:], ordered[:-1], out=starts[1:])
    inverse = np.empty(len(keys), np.intp)
    inverse[order] = np.cumsum(starts) - 1
    return order[starts], inverse


def group_triangles(mesh: Mesh, group: VertexLightingGroup) -> Triangles:
    """The triangles of ``group`` with their own vertex list; bad faces are skipped and counted."""
    faces = np.asarray(group.faces, dtype=np.int64).reshape(-1, 3, 2)
    vertices = np.asarray(mesh.vertices, dtype="<f4").reshape(-1, 3)
    texcoords = np.asarray(mesh.texcoords, dtype="<f4").reshape(-1, 2)
    use_uv = len(texcoords) > 0
    skipped: dict[str, int] = {}

    # each check first over the whole group at once: a well-formed group (nearly every one)
    # costs no mask of its faces
    positions, uvs = faces[:, :, 0], faces[:, :, 1]
    if len(faces) and (positions.max() >= len(vertices) or (use_uv and uvs.max() >= len(texcoords))):
        ok = (positions < len(vertices)).all(axis=1)
        if use_uv:
            ok &= (uvs < len(texcoords)).all(axis=1)
        skipped["index out of range"] = int(np.count_nonzero(~ok))
        faces = faces[ok]
    if len(faces) and not np.isfinite(vertices).all():
        ok = np.isfinite(vertices).all(axis=1)[faces[:, :, 0]].all(axis=1)
        if (bad := int(np.count_nonzero(~ok))):
            skipped["non-finite vertex"] = bad
        faces = faces[ok]

    corners = faces.reshape(-1, 2)
    keys = corners[:, 0] * 65536 + corners[:, 1] if use_uv else corners[:, 0]
    first, inverse = _first_and_inverse(keys)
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
        source_texcoords=pairs[:, 1].astype(np.int64),
        skipped=skipped,
        sanitised=sanitised,
    )


def triangles_of_groups(items: Sequence[tuple[Mesh, VertexLightingGroup]]) -> list[Triangles]:
    """``[group_triangles(mesh, group) for mesh, group in items]``, the same arrays, made for all
    the groups at once (the groups of every mesh of a file: one sort instead of one per group).

    The corners of every well-formed group (indices in range, finite vertices and texture
    coordinates, below 65,536) are keyed by group, then pair, and sorted once; each group's
    arrays are its part of the results. Any other group, and an empty one, takes
    :func:`group_triangles` itself (with its counts of what was skipped or replaced)."""
    out: list[Triangles | None] = [None] * len(items)
    arrays: dict[int, tuple[np.ndarray, np.ndarray, int, int]] = {}  # id(mesh) -> vertices, texcoords, offsets
    vertex_parts: list[np.ndarray] = []
    texcoord_parts: list[np.ndarray] = []
    sizes = [0, 0]
    batch: list[tuple[int, np.ndarray, int, int, int, int, bool]] = []
    for k, (mesh, group) in enumerate(items):
        found = arrays.get(id(mesh))
        if found is None:
            vertices = np.asarray(mesh.vertices, dtype="<f4").reshape(-1, 3)
            texcoords = np.asarray(mesh.texcoords, dtype="<f4").reshape(-1, 2)
            found = arrays[id(mesh)] = (vertices, texcoords, sizes[0], sizes[1])
            vertex_parts.append(vertices)
            texcoord_parts.append(texcoords)
            sizes[0] += len(vertices)
            sizes[1] += len(texcoords)
        vertices, texcoords, vertex_offset, texcoord_offset = found
        faces = np.asarray(group.faces, dtype=np.int64).reshape(-1, 3, 2)
        if not len(faces) or not len(vertices):
            continue  # the single group's own path (an empty group, or faces without vertices)
        batch.append((k, faces, len(vertices), len(texcoords), vertex_offset, texcoord_offset, len(texcoords) > 0))
    if batch:
        corners = np.concatenate([b[1] for b in batch]).reshape(-1, 2)
        counts = np.array([3 * len(b[1]) for b in batch])
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        limits = np.array([(b[2], b[3] if b[6] else 65536, b[4], b[5], b[6]) for b in batch], np.int64)
        highest = np.maximum.reduceat(corners, starts, axis=0)
        ok = (highest[:, 0] < np.minimum(limits[:, 0], 65536)) & (highest[:, 1] < np.minimum(limits[:, 1], 65536))
        ok &= (np.minimum.reduceat(corners, starts, axis=0) >= 0).all(axis=1)
        all_vertices = np.concatenate(vertex_parts)
        finite = np.isfinite(all_vertices).all(axis=1)
        if not finite.all():  # a group of a mesh with a non-finite vertex takes the single path
            bad_before = np.concatenate([[0], np.cumsum(~finite)])
            ok &= bad_before[limits[:, 2] + limits[:, 0]] == bad_before[limits[:, 2]]
        group_of = np.repeat(np.arange(len(batch)), counts)
        uv_of = limits[group_of, 4] == 1
        keys = (group_of << 32) + corners[:, 0] * 65536 + np.where(uv_of, corners[:, 1], 0)
        first, inverse = _first_and_inverse(keys)
        pairs = corners[first]
        unique_group = group_of[first]
        positions = all_vertices[np.where(ok[unique_group], pairs[:, 0] + limits[unique_group, 2], 0)]
        uv = None
        if sizes[1]:
            uv_unique = uv_of[first]
            uv = np.concatenate(texcoord_parts)[np.where(uv_unique & ok[unique_group],
                                                         pairs[:, 1] + limits[unique_group, 3], 0)]
            bad_uv = ~np.isfinite(uv).all(axis=1) & uv_unique
            if bad_uv.any():  # replaced by 0 and counted by the single path
                ok[unique_group[bad_uv]] = False
        unique_starts = np.searchsorted(unique_group, np.arange(len(batch) + 1))
        local = (inverse - unique_starts[group_of]).astype(np.uint32)
        sources = pairs.T.copy()
        for g, (k, *_, use_uv) in enumerate(batch):
            if not ok[g]:
                continue
            at = slice(unique_starts[g], unique_starts[g + 1])
            out[k] = Triangles(
                positions=positions[at],
                texcoords=uv[at] if use_uv and uv is not None else None,
                indices=local[starts[g]:starts[g] + counts[g]].reshape(-1, 3),
                source_vertices=sources[0, at],
                source_texcoords=sources[1, at],
            )
    return [t if t is not None else group_triangles(*items[k]) for k, t in enumerate(out)]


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


def diffuse_colour(sod: Sod, mesh: Mesh) -> tuple[float, float, float]:
    """The diffuse colour (r, g, b) of the first lighting material a mesh's groups name that the
    file holds; white where they name none."""
    materials = {m.name: m for m in sod.lighting_materials}
    for group in mesh_groups(mesh):
        material = materials.get(group.lighting_material)
        if material is not None:
            r, g, b = (float(c) for c in list(material.diffuse)[:3])
            return r, g, b
    return 1.0, 1.0, 1.0


def blending(mesh: Mesh) -> str:
    """How a mesh is drawn, from its texture material (:data:`~sodschema.format.schema.TEXTURE_MATERIALS`,
    by name in any case; a null or unknown name draws as ``default``): ``opaque``, ``blended``,
    ``additive`` or ``cutout``."""
    name = (mesh.texture_material or "default").lower()
    return TEXTURE_MATERIALS.get(name, TEXTURE_MATERIALS["default"])


def triangle_count(mesh: Mesh) -> int:
    """The triangles of a mesh, over all its vertex-lighting groups (or its polygons' fans)."""
    if mesh.vertex_lighting_groups is None:
        return sum(max(len(p.corners) - 2, 0) for p in mesh.polygons or [])
    return sum(len(g.faces) for g in mesh.vertex_lighting_groups)


def meshes(sod: Sod) -> list[Mesh]:
    """The meshes of a model: in node order, or the mesh list of the oldest files."""
    if sod.meshes is not None:
        return list(sod.meshes)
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
        "animation_channels": None if sod.animation_channels is None else len(sod.animation_channels),
        "animation_references": None if sod.animation_references is None else len(sod.animation_references),
        "legacy_entries": None if sod.legacy_table is None else len(sod.legacy_table),
    }


_LIGHTING_MODEL = LIGHTING_MODEL  # the schema's field: where its byte is shifted, per version


def lighting_model(material: LightingMaterial, version: str) -> LightingModel | None:
    """What a lighting material's stored lighting-model byte means in a file of ``version``
    (the schema says where it is shifted); ``None`` for a byte that means no known model."""
    meaning = _LIGHTING_MODEL.meaning(material.lighting_model, version)
    return None if meaning is None else LightingModel(meaning)


def lighting_byte(model: LightingModel, version: str) -> int:
    """The lighting-model byte that means ``model`` in a file of ``version``: the inverse of
    :func:`lighting_model` (the schema says where the byte is shifted)."""
    return int(_LIGHTING_MODEL.stored_value(model, version))
