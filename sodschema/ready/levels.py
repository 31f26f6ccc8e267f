"""Levels of detail by simplification: a detailed model brought within the game's triangle
budget, with levels of about half the triangles each, nested as stock files nest them.

Stock *Armada* ships hold their levels as null nodes ``lod0`` ... ``lodN`` below a null node
``geometry`` below the root, the highest number the most detailed (``Fbattle.sod``: ``lod0``
136, ``lod1`` 240, ``lod2`` 1,250 triangles), each level's meshes below it. :func:`make_levels`
writes that layout, so :func:`~sodschema.semantics.scene.lod_levels` and
:func:`~sodschema.semantics.scene.game_view` (``sod render --lod N``) see the levels.

The simplifier is meshoptimizer's ``simplify_with_attributes`` (an edge-collapse simplifier
with quadric error metrics, already a dependency of the glTF import, kept up to date with
the C++ library): texture coordinates are an attribute of the metric, so a collapse that
would smear a texture costs more; a vertex at a UV seam (two vertices at one position, as
(position, texcoord) pairs make them) collapses only along the seam, so textures stay on
their faces; meshoptimizer refuses a collapse that turns a triangle over. Each lighting
material's group of a mesh is simplified on its own, with the vertices it shares with another
group (a material border) or with another mesh of the model (where one mesh was split in
several, as the glTF import splits by texture) locked, so borders and the seams between
meshes stay closed. Afterwards every triangle's normal is compared with the source surface
at its corners; a group whose result turns a face over is simplified again to more
triangles, and kept as it was where no count is free of turned faces.

Budgets: each mesh of the level gets a share of the level's triangles by its surface area,
with a floor (:data:`FLOOR`, or all its triangles where it has fewer), so small parts do not
vanish; a share above a mesh's own triangles is given to the others. A model within the
budget is left alone.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from ..base.errors import SodError
from ..base.words import count
from ..format.model import Mesh, Node, NodeType, Sod, VertexLightingGroup
from ..format.tree import TreeNode
from ..semantics.nodenames import unique_names
from ..semantics.scene import game_view, lod_levels, mesh_groups, node_mesh, triangle_count, world_matrices
from .motion import copied_channels, motions

__all__ = [
    "FLOOR",
    "UV_WEIGHT",
    "Level",
    "Levels",
    "Part",
    "level_targets",
    "make_levels",
    "parts_of",
    "shares",
    "simplify_mesh",
    "unified_vertices",
]

FLOOR = 12
"""The fewest triangles a mesh of a level is given (or all it has, when it has fewer): a box."""
UV_WEIGHT = 0.5
"""The weight of the texture coordinates in the simplifier's error metric, against positions
scaled to the mesh's extent (meshoptimizer suggests weights below 1 for UVs)."""
MESH_VERTICES = 65_535
"""The most vertices a SOD mesh holds (its face corners are 16-bit indices)."""


@dataclass
class Part:
    """One mesh node of the game's view, as the levels copy it."""

    index: int
    """The node's index in the source model (the first of :attr:`merged`)."""
    name: str
    mesh: Mesh
    world: np.ndarray
    """The node's transform to the world, 4x4 for row vectors."""
    area: float
    """Surface area in the world."""
    triangles: int
    merged: list[int] = field(default_factory=list)
    """Every node whose mesh this part holds: meshes drawn alike (texture, texture material,
    cull type, world transform) are one part, welded where they meet (:func:`merge_meshes`)."""


@dataclass
class Level:
    """One level of detail made."""

    number: int
    """Its number: ``lodN`` (the highest number the most detailed)."""
    target: int
    triangles: int
    error: float
    """The simplifier's geometric error of the level against the source, in world units: the
    largest over its meshes (0 for a level left as the source). Each level is made from the
    source, not from the level above."""
    meshes: list[Mesh] = field(default_factory=list)
    """One mesh per part, in the order of the parts."""


@dataclass
class Levels:
    """What :func:`make_levels` made: the model with its levels, each level, the notes."""

    sod: Sod
    levels: list[Level]
    """Most detailed first."""
    notes: list[str] = field(default_factory=list)
    """What was done beside the levels (a mesh simplified by position alone, nodes replaced)."""
    summary: list[str] = field(default_factory=list)
    """One line per level: its triangles and geometric error (or why the model is left alone)."""


# --------------------------------------------------------------------------------------------
# geometry of one mesh


def unified_vertices(mesh: Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[np.ndarray]]:
    """A mesh's corners as one vertex list over its distinct (position, texcoord, group)
    triples: positions ``(n, 3)``, texcoords ``(n, 2)``, the (position, texcoord) pairs
    ``(n, 2)``, each vertex's group, and each group's triangles ``(k, 3)`` into them. A vertex
    on a border between two groups is one vertex per group, at one position: the simplifier
    takes it for a seam, as it takes a texture's seam."""
    groups = mesh_groups(mesh)
    faces = [np.asarray(g.faces, np.int64).reshape(-1, 3, 2) for g in groups]
    corners = (np.concatenate([np.concatenate([f.reshape(-1, 2), np.full((3 * len(f), 1), k)], axis=1)
                               for k, f in enumerate(faces)]) if faces else np.zeros((0, 3), np.int64))
    span = corners.max(axis=0) + 1 if len(corners) else np.ones(3, np.int64)
    packed = (corners[:, 0] * span[1] + corners[:, 1]) * span[2] + corners[:, 2]  # one number per triple
    _, first, inverse = np.unique(packed, return_index=True, return_inverse=True)
    triples = corners[first]
    inverse = inverse.reshape(-1)
    pairs = triples[:, :2]
    vertices = np.asarray(mesh.vertices, np.float32).reshape(-1, 3)
    texcoords = np.asarray(mesh.texcoords, np.float32).reshape(-1, 2)
    positions = vertices[pairs[:, 0]] if len(pairs) else np.zeros((0, 3), np.float32)
    uv = texcoords[pairs[:, 1]] if len(texcoords) and len(pairs) else np.zeros((len(pairs), 2), np.float32)
    uv = np.where(np.isfinite(uv), uv, 0).astype(np.float32)
    out, at = [], 0
    for f in faces:
        out.append(inverse[at:at + 3 * len(f)].reshape(-1, 3).astype(np.uint32))
        at += 3 * len(f)
    return np.ascontiguousarray(positions), np.ascontiguousarray(uv), pairs, triples[:, 2], out


def _normals(positions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    p = positions.astype(np.float64)
    return np.cross(p[triangles[:, 1]] - p[triangles[:, 0]], p[triangles[:, 2]] - p[triangles[:, 0]])


def _corner_normals(positions: np.ndarray, triangles: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """The source surface's normal at each position key (a SOD vertex), area-weighted, unit
    length; zero where the faces around the vertex disagree (their normals' sum is less than
    half the sum of their lengths: a fold, or the two sides of a thin sheet), which says
    nothing about which way a face there should look."""
    n = _normals(positions, triangles)
    size = int(keys.max(initial=-1)) + 1
    total, lengths = np.zeros((size, 3)), np.zeros(size)
    length = np.linalg.norm(n, axis=1)
    for c in range(3):
        np.add.at(total, keys[triangles[:, c]], n)
        np.add.at(lengths, keys[triangles[:, c]], length)
    magnitude = np.linalg.norm(total, axis=1)
    coherent = magnitude >= 0.5 * lengths
    return np.where((coherent & (magnitude > 0))[:, None], total / np.maximum(magnitude, 1e-300)[:, None], 0.0)


def _facing(positions: np.ndarray, result: np.ndarray, surface: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Each triangle's normal against the source surface's normals at its three corners,
    summed (positive: it faces as the surface there)."""
    n = _normals(positions, result)
    around = surface[keys[result[:, 0]]] + surface[keys[result[:, 1]]] + surface[keys[result[:, 2]]]
    return np.einsum("ij,ij->i", n, around)


def turned_faces(positions: np.ndarray, result: np.ndarray, surface: np.ndarray, keys: np.ndarray) -> int:
    """How many triangles of ``result`` face away from the source surface at their corners
    (``surface``: :func:`_corner_normals` by position key; their normals summed, a corner
    where the source says nothing counting for nothing): faces turned over."""
    if not len(result):
        return 0
    return int(np.count_nonzero(_facing(positions, result, surface, keys) < 0))


def area(mesh: Mesh, world: np.ndarray | None = None) -> float:
    """The surface area of a mesh's triangles, in the frame ``world`` takes it to."""
    vertices = np.asarray(mesh.vertices, np.float64).reshape(-1, 3)
    if world is not None:
        vertices = vertices @ world[:3, :3] + world[3, :3]
    total = 0.0
    for group in mesh_groups(mesh):
        f = np.asarray(group.faces, np.int64).reshape(-1, 3, 2)[:, :, 0]
        if len(f) and f.max() < len(vertices):
            total += float(np.linalg.norm(_normals(vertices, f), axis=1).sum() / 2)
    return total


def _simplifier():
    """meshoptimizer's ``meshopt_simplifyWithAttributes``, with the C signature declared:
    the Python package's wrapper leaves it undeclared (0.2.30a0), so ctypes would pass the
    float error limit and the ``size_t`` counts wrongly."""
    import ctypes

    from meshoptimizer._loader import lib

    function = lib.meshopt_simplifyWithAttributes
    if function.argtypes is None:
        size, floats = ctypes.c_size_t, ctypes.POINTER(ctypes.c_float)
        uints = ctypes.POINTER(ctypes.c_uint)
        function.argtypes = [uints, uints, size, floats, size, size, floats, size, floats, size,
                             ctypes.POINTER(ctypes.c_ubyte), size, ctypes.c_float, ctypes.c_uint, floats]
        function.restype = size
    return function


def _simplify_group(positions: np.ndarray, uv: np.ndarray, triangles: np.ndarray, target: int,
                    lock: np.ndarray, limit: float = 1.0, options: int = 0) -> tuple[np.ndarray, float]:
    """One group's triangles simplified towards ``target``, stopping where the next collapse
    would exceed the error ``limit`` (relative to the mesh's extent; in its units with
    :data:`ERROR_ABSOLUTE` in ``options``); the simplifier's error."""
    import ctypes

    if target >= len(triangles):
        return triangles, 0.0
    indices = np.ascontiguousarray(triangles.reshape(-1), dtype=np.uint32)
    destination = np.zeros(len(indices), dtype=np.uint32)
    positions = np.ascontiguousarray(positions, dtype=np.float32)
    uv = np.ascontiguousarray(uv, dtype=np.float32)
    weights = np.array([UV_WEIGHT, UV_WEIGHT], np.float32)
    lock = np.ascontiguousarray(lock, dtype=np.uint8)
    error = ctypes.c_float(0.0)
    floats = ctypes.POINTER(ctypes.c_float)
    n = _simplifier()(
        destination.ctypes.data_as(ctypes.POINTER(ctypes.c_uint)), indices.ctypes.data_as(ctypes.POINTER(ctypes.c_uint)),
        len(indices), positions.ctypes.data_as(floats), len(positions), 12, uv.ctypes.data_as(floats), 8,
        weights.ctypes.data_as(floats), 2, lock.ctypes.data_as(ctypes.POINTER(ctypes.c_ubyte)),
        3 * max(1, int(target)), float(limit), int(options), ctypes.byref(error))
    return destination[:n].reshape(-1, 3).copy(), float(error.value)


def simplify_mesh(mesh: Mesh, target: int, *, locked: np.ndarray | None = None) -> tuple[Mesh, float, bool]:
    """``mesh`` simplified to about ``target`` triangles; its geometric error in the mesh's
    units; whether it had to be simplified without keeping its seams (:data:`SLACK`).
    ``locked``: a flag per SOD vertex that must stay (shared with another mesh). A mesh at or
    under ``target`` comes back as it is.

    The mesh is simplified as one, its material borders kept as seams (:func:`unified_vertices`), so
    every triangle stays in its lighting material's group. A mesh whose seams and borders stop
    the simplifier above its share (one where nearly every vertex is on a seam or a border) is
    simplified again by position alone (meshoptimizer's ``simplify_sloppy``, which merges
    vertices on a grid): its triangles keep the texture coordinates of their corners, which
    may stretch a texture across a seam. The kept vertices are then placed at the quadric
    optimum of the source faces they stand for (:func:`_placed`) and fitted to the source
    surface by least squares (:func:`_fitted`), which brings the result closer to the source
    than meshoptimizer's collapses onto kept vertices leave it. A face of the result that faces away from the
    source surface at its corners (:func:`turned_faces`) is wound back (:func:`_turned_back`)."""
    import meshoptimizer

    total = triangle_count(mesh)
    if target >= total or mesh.vertex_lighting_groups is None:
        return mesh, 0.0, False
    positions, uv, pairs, owner, groups = unified_vertices(mesh)
    keys = pairs[:, 0]
    lock = np.zeros(len(pairs), np.uint8) if locked is None else locked[keys].astype(np.uint8)
    triangles = np.concatenate(groups) if groups else np.zeros((0, 3), np.uint32)
    surface = _corner_normals(positions, triangles, keys)
    scale = float(meshoptimizer.simplify_scale(positions)) if len(positions) else 0.0
    result, error = _simplify_group(positions, uv, triangles, target, lock)
    sloppy = False
    if len(result) > SLACK * target:
        loose, loose_error = _sloppy_group(positions, triangles, target)
        if 0 < len(loose) < len(result):
            result, error, sloppy = loose, loose_error, True
    vertices = np.asarray(mesh.vertices, np.float64).reshape(-1, 3)
    frozen = np.zeros(len(vertices), bool) if locked is None else locked.copy()
    placed = _placed(vertices, keys[triangles], keys[result], frozen)
    if FIT_ROUNDS:
        placed = _fitted(placed, vertices, keys[triangles], keys[result], frozen)
    moved = placed[keys].astype(np.float32)
    result = _turned_back(moved, result, surface, keys)
    split = [result[owner[result[:, 0]] == k] for k in range(len(groups))]
    return _compacted(mesh, pairs, split, placed.astype(np.float32)), error * scale, sloppy


PLACEMENT_REACH = 0.25
"""How far a kept vertex may move: this share of the distance to the farthest source vertex it
stands for."""
PLACEMENT_ALIKE = 0.9
"""The least cosine between the normals of a source vertex and the kept vertex it stands with."""
PLACEMENT_DAMPING = 1e-3
"""How strongly a kept vertex is held at its place against the quadric's optimum (a share of
the quadric's mean eigenvalue): enough to keep a flat region's vertices where they are."""


def _placed(vertices: np.ndarray, source: np.ndarray, result: np.ndarray, frozen: np.ndarray) -> np.ndarray:
    """The SOD vertices with each kept vertex of ``result`` moved to where the planes of the
    source faces it stands for meet best (the quadric error metric's optimum, as Garland and
    Heckbert place a collapsed vertex). The faces it stands for are those around the source
    vertices nearest to it. The simplifier keeps vertices where they were; this moves them
    back onto the surface they replace. Vertices ``frozen`` (shared with another mesh), on an
    open border of the result, or of a seam (keyed by position, so every copy moves alike)
    where the system is singular stay."""
    from .quality import nearest_vertices

    kept = np.unique(result)
    if not len(kept) or not len(source):
        return vertices
    a, b, c = (vertices[source[:, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    area = np.linalg.norm(n, axis=1)
    good = area > 0
    unit = np.zeros_like(n)
    unit[good] = n[good] / area[good, None]
    d = -np.einsum("ij,ij->i", unit, a)
    # the plane quadric of each face, weighted by area, summed at its corners
    q_a = np.einsum("i,ij,ik->ijk", area, unit, unit)
    q_b = (area * d)[:, None] * unit
    per_a = np.zeros((len(vertices), 3, 3))
    per_b = np.zeros((len(vertices), 3))
    for k in range(3):
        np.add.at(per_a, source[:, k], q_a)
        np.add.at(per_b, source[:, k], q_b)
    used = np.unique(source)
    # each source vertex stands with its nearest kept vertex (points as degenerate triangles)
    owner = kept[nearest_vertices(vertices[used], vertices[kept])]
    # ... and of its side of the surface: a source vertex whose normal turns from the kept
    # vertex's (the other side of a thin part, nearer than its own side) stands for nothing
    normal = np.zeros((len(vertices), 3))
    for k in range(3):
        np.add.at(normal, source[:, k], n)
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    alike = np.einsum("ij,ij->i", normal[used], normal[owner]) > PLACEMENT_ALIKE
    used, owner = used[alike], owner[alike]
    total_a = np.zeros((len(vertices), 3, 3))
    total_b = np.zeros((len(vertices), 3))
    np.add.at(total_a, owner, per_a[used])
    np.add.at(total_b, owner, per_b[used])
    edges = np.sort(np.concatenate([result[:, [0, 1]], result[:, [1, 2]], result[:, [2, 0]]]), axis=1)
    pairs, uses = np.unique(edges, axis=0, return_counts=True)
    border = np.zeros(len(vertices), bool)
    border[pairs[uses == 1].reshape(-1)] = True
    movable = kept[~frozen[kept] & ~border[kept]]
    out = vertices.copy()
    if not len(movable):
        return out
    A, B, x0 = total_a[movable], total_b[movable], vertices[movable]
    damping = PLACEMENT_DAMPING * np.trace(A, axis1=1, axis2=2) / 3
    system = A + damping[:, None, None] * np.eye(3)
    ok = np.abs(np.linalg.det(system)) > 1e-18
    solved = np.linalg.solve(system[ok], (-B[ok] + damping[ok, None] * x0[ok])[:, :, None])[:, :, 0]
    # never further than the farthest source vertex it stands for: the optimum of a quadric
    # of nearly parallel planes lies anywhere along them
    reach = np.zeros(len(vertices))
    np.maximum.at(reach, owner, np.linalg.norm(vertices[used] - vertices[owner], axis=1))
    step = solved - x0[ok]
    length = np.linalg.norm(step, axis=1)
    limit = PLACEMENT_REACH * reach[movable[ok]]
    step *= np.minimum(1.0, limit / np.maximum(length, 1e-300))[:, None]
    out[movable[ok]] = x0[ok] + step
    return out


FIT_ROUNDS = 8
"""How many rounds :func:`_fitted` moves the kept vertices towards the source surface (0: not
at all)."""
FIT_STEP = 0.7
"""The share of its least-squares move a vertex makes in one round (all of it overshoots, as
its neighbours move too)."""
FIT_MATCH = 8
"""Every how many rounds the nearest triangle of each point is found again (between, the
point stays paired with the same triangle, its nearest point on it followed)."""
FIT_SAMPLES = 16
"""Points sampled on the source surface per triangle of the result (at least
:data:`FIT_FEWEST`, at most :data:`FIT_MOST`), which the kept vertices are fitted to: the
denser the source is sampled, the closer the fit (CesiumMan's 1,000-triangle level: mean
distance 1.27 times Decimate's with 8 a triangle, 1.05 with 16, 1.00 with 32)."""
FIT_FEWEST = 8000
FIT_MOST = 40_000


def _barycentric(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The barycentric weights ``(n, 3)`` of points ``p`` on their triangles (rows paired)."""
    v0, v1, v2 = b - a, c - a, p - a
    d00, d01, d11 = (np.einsum("ij,ij->i", x, y) for x, y in ((v0, v0), (v0, v1), (v1, v1)))
    d20, d21 = np.einsum("ij,ij->i", v2, v0), np.einsum("ij,ij->i", v2, v1)
    det = d00 * d11 - d01 * d01
    ok = np.abs(det) > 1e-300
    v = np.where(ok, (d11 * d20 - d01 * d21) / np.where(ok, det, 1), 1 / 3)
    w = np.where(ok, (d00 * d21 - d01 * d20) / np.where(ok, det, 1), 1 / 3)
    return np.clip(np.stack([1 - v - w, v, w], axis=1), 0, 1)


def _fitted(placed: np.ndarray, vertices: np.ndarray, source: np.ndarray, result: np.ndarray,
            frozen: np.ndarray) -> np.ndarray:
    """The kept vertices of ``result`` (SOD vertices, ``placed`` where they stand) moved to
    fit the source surface (``vertices``, triangles ``source``) by least squares, both ways:
    each point sampled on the source pulls the result's triangle nearest it towards it (a
    part of the source the result cuts off), and each point sampled on the result is pulled
    onto the plane of the source sample nearest it (a part of the result that stands off the
    source). A vertex moves by :data:`FIT_STEP` of the weighted mean of what pulls it (the
    least-squares move of it alone), in :data:`FIT_ROUNDS` rounds; only a source point and a
    result triangle that face alike (normals within 60 degrees) pull each other; a vertex
    whose move turns one of its faces against its facing before the round stays where it was. Vertices ``frozen`` (shared with another mesh) and those on an open
    border of the result stay; the copies of a vertex at a seam are one SOD vertex and move
    together."""
    from .quality import closest_on_triangles as _closest_on_triangles
    from .quality import nearest_triangles, nearest_vertices

    if not len(result) or not len(source):
        return placed
    edges = np.sort(np.concatenate([result[:, [0, 1]], result[:, [1, 2]], result[:, [2, 0]]]), axis=1)
    pairs, uses = np.unique(edges, axis=0, return_counts=True)
    still = frozen.copy()
    still[pairs[uses == 1].reshape(-1)] = True
    count_ = int(np.clip(FIT_SAMPLES * len(result), FIT_FEWEST, FIT_MOST))
    normals = _normals(vertices, source)
    areas = np.linalg.norm(normals, axis=1)
    rng = np.random.default_rng(1)
    s_tri = rng.choice(len(source), size=count_, p=areas / areas.sum()) if areas.sum() > 0 else rng.integers(0, len(source), count_)
    u, v = rng.random(count_), rng.random(count_)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    a, b, c = (vertices[source[s_tri, k]] for k in range(3))
    cloud = a + u[:, None] * (b - a) + v[:, None] * (c - a)
    sn = normals[s_tri]
    sn /= np.maximum(np.linalg.norm(sn, axis=1, keepdims=True), 1e-300)
    # points on each result triangle: its centroid and towards its corners and edges
    weights = np.array([[1, 1, 1], [4, 1, 1], [1, 4, 1], [1, 1, 4], [1, 1, 0], [0, 1, 1], [1, 0, 1]], np.float64)
    weights /= weights.sum(axis=1, keepdims=True)
    out = placed.astype(np.float64).copy()
    size = len(out)
    for round_ in range(FIT_ROUNDS):
        before = _normals(out, result)
        live = np.linalg.norm(before, axis=1) > 0  # a face with no area has no facing to keep
        num, den = np.zeros((size, 3)), np.zeros(size)
        # the source's points pull the nearest triangle of the result, on its side only
        if round_ % FIT_MATCH == 0:  # who pulls whom, found again every few rounds
            tri, _ = nearest_triangles(cloud, out, result)
        on = _closest_on_triangles(cloud, *(out[result[tri, k]] for k in range(3)))
        face_n = before[tri] / np.maximum(np.linalg.norm(before[tri], axis=1, keepdims=True), 1e-300)
        alike = np.einsum("ij,ij->i", face_n, sn) > 0.5
        bary = _barycentric(on, *(out[result[tri, k]] for k in range(3)))
        pull = cloud - on
        corners = out[result]
        points = np.einsum("sk,tkj->tsj", weights, corners).reshape(-1, 3)
        owner = np.repeat(np.arange(len(result)), len(weights))
        if round_ % FIT_MATCH == 0:
            near = nearest_vertices(points, cloud)
        offset = np.einsum("ij,ij->i", cloud[near] - points, sn[near])[:, None] * sn[near]
        for k in range(3):
            w = bary[alike, k]
            np.add.at(num, result[tri[alike], k], w[:, None] * pull[alike])
            np.add.at(den, result[tri[alike], k], w * w)
        # the result's points are pulled onto the plane of the nearest source point
        face_n = np.repeat(before / np.maximum(np.linalg.norm(before, axis=1, keepdims=True), 1e-300), len(weights), axis=0)
        alike = np.einsum("ij,ij->i", face_n, sn[near]) > 0.5
        w_all = np.tile(weights, (len(result), 1))
        for k in range(3):
            w = w_all[alike, k]
            np.add.at(num, result[owner[alike], k], w[:, None] * offset[alike])
            np.add.at(den, result[owner[alike], k], w * w)
        moving = (den > 0) & ~still
        step = np.zeros_like(out)
        step[moving] = FIT_STEP * num[moving] / den[moving, None]
        start = out.copy()
        out = start + step
        for _ in range(8):  # undo the moves that turn a face
            bad = (np.einsum("ij,ij->i", _normals(out, result), before) <= 0) & live
            if not bad.any():
                break
            back = np.unique(result[bad].reshape(-1))
            out[back] = start[back]
        else:
            if ((np.einsum("ij,ij->i", _normals(out, result), before) <= 0) & live).any():
                return start  # no move left that turns nothing: the round is undone, and the rest
    return out


SLACK = 1.1
"""How far above its share a mesh simplified with its seams kept may stay before it is
simplified by position alone."""


def _sloppy_group(positions: np.ndarray, triangles: np.ndarray, target: int) -> tuple[np.ndarray, float]:
    import meshoptimizer

    indices = np.ascontiguousarray(triangles.reshape(-1), dtype=np.uint32)
    destination = np.zeros(len(indices), dtype=np.uint32)
    error = np.zeros(1, np.float32)
    n = meshoptimizer.simplify_sloppy(destination, indices, np.ascontiguousarray(positions, np.float32),
                                      target_index_count=int(3 * max(1, target)), target_error=1.0,
                                      result_error=error)
    return destination[:n].reshape(-1, 3).copy(), float(error[0])


def _turned_back(positions: np.ndarray, result: np.ndarray, surface: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """``result`` with every face that faces away from the source surface at its corners
    (:func:`turned_faces`) wound the other way, so it faces as the surface it replaces."""
    if not len(result):
        return result
    turned = _facing(positions, result, surface, keys) < 0
    out = result.copy()
    out[turned] = out[turned][:, [0, 2, 1]]
    return out


def _compacted(mesh: Mesh, pairs: np.ndarray, groups: list[np.ndarray], vertices: np.ndarray | None = None) -> Mesh:
    """A copy of ``mesh`` holding only the vertices and texcoords ``groups`` use (the
    positions of ``vertices`` where given, by SOD vertex)."""
    used = np.unique(np.concatenate([g.reshape(-1) for g in groups])) if groups else np.zeros(0, np.int64)
    positions, pos_back = np.unique(pairs[used, 0], return_inverse=True)
    texcoords, uv_back = np.unique(pairs[used, 1], return_inverse=True)
    remap = np.zeros(len(pairs), np.int64)
    remap[used] = np.arange(len(used))
    out = copy.copy(mesh)
    source = np.asarray(mesh.vertices if vertices is None else vertices, np.float32).reshape(-1, 3)
    out.vertices = source[positions].copy()
    texcoords_in = np.asarray(mesh.texcoords, np.float32).reshape(-1, 2)
    out.texcoords = texcoords_in[texcoords].copy() if len(texcoords_in) else np.zeros((0, 2), np.float32)
    new_groups = []
    for old, g in zip(mesh_groups(mesh), groups):
        slot = remap[g.reshape(-1)]
        faces = np.stack([pos_back.reshape(-1)[slot], uv_back.reshape(-1)[slot]], axis=1).reshape(-1, 3, 2)
        new_groups.append(VertexLightingGroup(lighting_material=old.lighting_material, faces=faces.astype("<u2")))
    out.vertex_lighting_groups = new_groups
    if mesh.end_indices is not None:
        out.end_indices = np.zeros(0, "<u2")
    return out


# --------------------------------------------------------------------------------------------
# the model's parts and their budgets


def _drawn_alike(mesh: Mesh, world: np.ndarray) -> tuple:
    """What meshes must share to be simplified as one: everything but their geometry."""
    return (mesh.texture, mesh.texture_material, mesh.lighting_material, mesh.mesh_flags,
            tuple((t.name, t.flags) for t in mesh.textures or ()), mesh.assimilation_texture,
            mesh.texture_trailer,
            None if mesh.cull_type is None else int(mesh.cull_type), np.round(world, 6).tobytes())


def merge_meshes(meshes: list[Mesh]) -> Mesh:
    """Meshes drawn alike as one: their vertices welded by exact position, their texture
    coordinates by exact value, their groups of one lighting material joined (the glTF import
    splits a mesh of more than 65,535 vertices in several, which the simplifier would
    otherwise see as parts with open borders). The vertex count may exceed what a SOD mesh
    holds: the merged mesh is the simplifier's input, not a mesh written."""
    if len(meshes) == 1:
        return meshes[0]
    vertices = np.concatenate([np.asarray(m.vertices, np.float32).reshape(-1, 3) for m in meshes])
    texcoords = np.concatenate([np.asarray(m.texcoords, np.float32).reshape(-1, 2) for m in meshes])
    welded_v, back_v = np.unique(vertices, axis=0, return_inverse=True)
    welded_t, back_t = np.unique(texcoords, axis=0, return_inverse=True) if len(texcoords) else (texcoords, np.zeros(0, np.int64))
    back_v, back_t = back_v.reshape(-1), back_t.reshape(-1)
    groups: dict[str, list[np.ndarray]] = {}
    v_at = t_at = 0
    for m in meshes:
        for g in mesh_groups(m):
            f = np.asarray(g.faces, np.int64).reshape(-1, 3, 2)
            faces = np.stack([back_v[f[:, :, 0] + v_at], back_t[f[:, :, 1] + t_at] if len(back_t) else f[:, :, 1]], axis=-1)
            groups.setdefault(g.lighting_material, []).append(faces)
        v_at += len(np.asarray(m.vertices).reshape(-1, 3))
        t_at += len(np.asarray(m.texcoords).reshape(-1, 2))
    out = copy.copy(meshes[0])
    out.vertices = welded_v
    out.texcoords = welded_t
    kind = "<u2" if max(len(welded_v), len(welded_t)) <= MESH_VERTICES else np.int64
    out.vertex_lighting_groups = [VertexLightingGroup(lighting_material=name, faces=np.concatenate(f).astype(kind))
                                  for name, f in groups.items()]
    return out


def parts_of(sod: Sod) -> list[Part]:
    """The mesh nodes of the game's normal view (the most detailed level, no overlays), with
    their world transforms and areas, in file order; meshes drawn alike and moved alike (by
    the same animation channels) are one part."""
    world = world_matrices(sod)
    tree = sod.tree()
    shown = [i for i in game_view(sod) if sod.nodes[i].node_type == NodeType.MESH]
    moved = dict(zip(shown, motions(sod, shown, tree[0].index if tree else 0)))
    alike: dict[tuple, list[int]] = {}
    for i in shown:
        mesh = node_mesh(sod, sod.nodes[i])
        if mesh is None or mesh.vertex_lighting_groups is None:
            continue
        if triangle_count(mesh):  # meshes that move apart are not one part
            alike.setdefault((*_drawn_alike(mesh, world[i]), moved[i]), []).append(i)
    out = []
    for indices in alike.values():
        first = indices[0]
        mesh = merge_meshes([node_mesh(sod, sod.nodes[i]) for i in indices])  # type: ignore[misc]
        out.append(Part(first, sod.nodes[first].name, mesh, world[first], area(mesh, world[first]),
                        triangle_count(mesh), list(indices)))
    return sorted(out, key=lambda p: p.index)


def shares(areas: list[float], triangles: list[int], budget: int, floor: int = FLOOR) -> list[int]:
    """Each mesh's share of ``budget`` triangles: in proportion to its area, but at least
    ``floor`` (or all a mesh has) and never more than a mesh has, the proportion chosen so that
    the shares fill the budget. Where the floors alone exceed the budget, the floors are what
    is given. Meshes without area share by their triangles.

    >>> shares([1.0, 1.0, 8.0], [100, 100, 100], 120)
    [12, 12, 96]
    >>> shares([1.0, 1.0], [10, 500], 100)
    [10, 90]
    """
    low_ = np.array([min(floor, t) for t in triangles], np.float64)
    high = np.array(triangles, np.float64)
    weight = np.array(areas, np.float64)
    if not np.isfinite(weight).all() or weight.sum() <= 0:
        weight = high.copy()
    weight = np.where(weight > 0, weight, weight[weight > 0].min() * 1e-6)  # no area: served last
    if low_.sum() >= budget or high.sum() <= budget:
        return [int(x) for x in (low_ if low_.sum() >= budget else high)]

    def filled(scale: float) -> np.ndarray:
        return np.clip(scale * weight, low_, high)

    lo, hi = 0.0, 1.0
    while filled(hi).sum() < budget:
        hi *= 2
    for _ in range(100):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if filled(mid).sum() < budget else (lo, mid)
    exact = filled(hi)
    give = np.floor(exact).astype(np.int64)
    spare = budget - int(give.sum())
    for i in np.argsort(-(exact - give), kind="stable"):
        if spare <= 0:
            break
        if give[i] < high[i]:
            give[i] += 1
            spare -= 1
    return [int(x) for x in give]


ERROR_ABSOLUTE = 4
"""meshoptimizer's ``meshopt_SimplifyErrorAbsolute``: the error limit in the mesh's units."""
BY_ERROR = True
"""Whether the parts of a level share its triangles by error (:func:`error_shares`) rather
than by area (:func:`shares`)."""


def error_shares(parts: list[Part], locked: list[np.ndarray], budget: int, floor: int = FLOOR) -> list[int] | None:
    """Each part's share of ``budget`` triangles by error: one error limit in world units for
    every part, the least at which the parts simplified until they reach it (each to no fewer
    than its floor: ``floor`` triangles, or all it has) hold ``budget`` triangles together, found
    by bisection on meshoptimizer's error limit. The worst point of a level is the worst of its
    parts, so the same error for each lowers it; a part that is simple for its size gives
    triangles to one that is not. Where the floors alone exceed the budget, the floors are what
    is given; a share never exceeds what a part has. None where no limit brings the parts
    within the budget (their seams stop the simplifier above it)."""
    inputs = []
    for part, lock in zip(parts, locked):
        positions, uv, pairs, _, groups = unified_vertices(part.mesh)
        triangles = np.concatenate(groups) if groups else np.zeros((0, 3), np.uint32)
        scale = float(np.abs(np.linalg.det(part.world[:3, :3])) ** (1 / 3)) or 1.0
        inputs.append((positions, uv, triangles, lock[pairs[:, 0]].astype(np.uint8), scale))
    low_ = [min(floor, len(t)) for _, _, t, _, _ in inputs]
    if sum(low_) >= budget or sum(len(t) for _, _, t, _, _ in inputs) <= budget:
        return low_ if sum(low_) >= budget else [len(t) for _, _, t, _, _ in inputs]

    def sizes(limit: float) -> list[int]:
        return [len(t) if limit <= 0 else
                len(_simplify_group(p, uv, t, want, lock, limit / scale, ERROR_ABSOLUTE)[0])
                for (p, uv, t, lock, scale), want in zip(inputs, low_)]

    extent = max(float(np.ptp(p @ part.world[:3, :3], axis=0).max()) for (p, *_), part in zip(inputs, parts))
    hi = max(extent, 1e-12)
    lo = hi * 1e-9
    while sum(sizes(hi)) > budget:
        if hi > 1e3 * max(extent, 1e-12):  # seams stop the simplifier above the budget
            return None
        hi *= 4
    for _ in range(ERROR_STEPS):  # on the logarithm of the limit
        mid = float(np.sqrt(lo * hi))
        lo, hi = (mid, hi) if sum(sizes(mid)) > budget else (lo, mid)
    return [max(a, min(b, budget)) for a, b in zip(low_, sizes(hi))]


ERROR_STEPS = 14
"""Bisection steps of :func:`error_shares`: the limit found within a factor of about 1.001."""


def level_targets(budget: int, levels: int) -> list[int]:
    """The triangles of each level, most detailed first: ``budget``, then about half each.

    >>> level_targets(1000, 3)
    [1000, 500, 250]
    """
    return [max(1, round(budget / 2 ** k)) for k in range(levels)]


def _shared_positions(parts: list[Part]) -> list[np.ndarray]:
    """Per part, a flag per SOD vertex: its world position is a vertex of another part too
    (the border of a mesh split in several, which must stay closed)."""
    keyed = []
    for part in parts:
        v = np.asarray(part.mesh.vertices, np.float64).reshape(-1, 3)
        w = v @ part.world[:3, :3] + part.world[3, :3]
        keyed.append([tuple(r) for r in np.round(w, 5)])
    owners: dict[tuple, set[int]] = {}
    for i, keys in enumerate(keyed):
        for k in keys:
            owners.setdefault(k, set()).add(i)
    return [np.array([len(owners[k]) > 1 for k in keys], bool) for keys in keyed]


# --------------------------------------------------------------------------------------------
# the whole model


def make_levels(sod: Sod, *, budget: int, levels: int, floor: int = FLOOR) -> Levels:
    """``sod`` with its game view's meshes brought within ``budget`` triangles and ``levels``
    levels of detail of about half each, as ``geometry/lod0`` ... ``lodN`` below the root (the
    model's own levels, if any, replaced: the most detailed one is the source); one level of
    a model without levels is its meshes simplified where they are. The source
    model is not changed. A model within the budget comes back as it is (one level, no
    ``lodN`` nodes added), with a note.

    Raises:
        SodError: a budget or level count below 1, or a model with no root.
    """
    if budget < 1 or levels < 1:
        raise SodError(f"a budget of {budget} triangles in {levels} levels: both must be at least 1")
    parts = parts_of(sod)
    total = sum(p.triangles for p in parts)
    if total <= budget:
        top = Level(0, budget, total, 0.0, [p.mesh for p in parts])
        note = (f"{count(total, 'triangle')} in the game's view, within the budget of {budget}: "
                "the geometry is left alone")
        return Levels(sod, [top], summary=[note])
    notes: list[str] = []
    locked = _shared_positions(parts)
    made: list[Level] = []
    sources = [p.mesh for p in parts]
    for k, target in enumerate(level_targets(budget, levels)):
        given = shares([p.area for p in parts], [triangle_count(m) for m in sources], target, floor)
        if BY_ERROR and len(parts) > 1:
            given = error_shares(parts, locked, target, floor) or given
        meshes, worst = [], 0.0
        for part, mesh, want, lock in zip(parts, sources, given, locked):
            simplified, error, sloppy = simplify_mesh(mesh, want, locked=lock)
            if len(simplified.vertices) > MESH_VERTICES:
                raise SodError(f"lod{levels - 1 - k}: {part.name!r} keeps {len(simplified.vertices)} vertices, more "
                               f"than a SOD mesh holds ({MESH_VERTICES}); a smaller budget makes it fit",
                               path=f"nodes[{part.index}].mesh.vertices")
            if sloppy:
                notes.append(f"lod{levels - 1 - k}: {part.name!r} simplified by position alone (its seams and "
                             "borders stopped the simplifier above its share): textures may stretch at its seams")
            scale = float(np.abs(np.linalg.det(part.world[:3, :3])) ** (1 / 3)) or 1.0
            worst = max(worst, error * scale)
            meshes.append(simplified)
        made.append(Level(levels - 1 - k, target, sum(triangle_count(m) for m in meshes), worst, meshes))
    summary = []
    for level in made:
        over = f" (over the target of {level.target}: the floors of its meshes)" if level.triangles > level.target else ""
        summary.append(f"lod{level.number}: {count(level.triangles, 'triangle')}{over}, geometric error "
                     f"{level.error:.4g}")
    return Levels(_arranged(sod, parts, made, notes), made, notes, summary)


def _lod_subtrees(sod: Sod) -> set[int]:
    """Nodes of the model's own levels of detail: each ``lodN`` level node and what is below it."""
    tree = sod.tree()
    numbers = set(lod_levels(sod))
    out: set[int] = set()
    if not numbers:
        return out
    for root in tree:
        for _, t in root.walk():
            if t.index in out:
                continue
            if t.node.node_type == NodeType.NULL and any(t.node.name.lower() == f"lod{n}" for n in numbers):
                out.update(x.index for _, x in t.walk())
    return out


def _in_place(sod: Sod, parts: list[Part], level: Level) -> Sod:
    """The model with each part's mesh replaced by its simplified mesh, where it is (one level:
    as Armada II files, which mostly hold no levels of detail)."""
    out = copy.copy(sod)
    out.nodes = list(sod.nodes)
    tree = {t.index: t for r in sod.tree() for _, t in r.walk()}
    gone: set[int] = set()
    for part, mesh in zip(parts, level.meshes):
        node = copy.copy(sod.nodes[part.index])
        node.mesh = mesh
        out.nodes[part.index] = node
        for i in part.merged[1:]:  # its mesh is in the first node's now
            if tree[i].children:
                emptied = copy.copy(sod.nodes[i])
                emptied.node_type, emptied.mesh = NodeType.NULL, None
                out.nodes[i] = emptied
            else:
                gone.add(i)
    out.nodes = [n for i, n in enumerate(out.nodes) if i not in gone]
    names = {n.name for n in out.nodes}
    if sod.animation_channels is not None:
        out.animation_channels = [c for c in sod.animation_channels if c.node in names]
    return out


def _arranged(sod: Sod, parts: list[Part], made: list[Level], notes: list[str]) -> Sod:
    """The model with the parts' nodes replaced by the levels below ``geometry`` (one level
    where the model has none of its own: in place)."""
    if len(made) == 1 and not lod_levels(sod):
        return _in_place(sod, parts, made[0])
    tree = sod.tree()
    if not tree:
        raise SodError("the model has no root node to hang its levels of detail below", path="nodes")
    root = tree[0]
    dropped = _lod_subtrees(sod)
    shown = {i for p in parts for i in (p.merged or [p.index])}
    by_index: dict[int, TreeNode] = {t.index: t for r in tree for _, t in r.walk()}
    kept: list[Node] = []
    for i, node in enumerate(sod.nodes):
        if i in dropped:
            continue
        if i in shown:
            children = [c for c in by_index[i].children if c.index not in dropped]
            if not children and i != root.index:
                continue  # the level's copy replaces it
            node = copy.copy(node)
            node.node_type, node.mesh = NodeType.NULL, None  # the node stays for what hangs below it
        kept.append(node)
    lost = [sod.nodes[i].name for i in sorted(dropped) if sod.nodes[i].node_type not in (NodeType.NULL, NodeType.MESH)]
    if lost:
        notes.append(f"the model's own levels of detail replaced, with {count(len(lost), 'node')} below them: "
                     + ", ".join(lost[:6]))
    kept_names = [n.name for n in kept]
    wanted = ["geometry", *[f"lod{level.number}" for level in sorted(made, key=lambda lv: lv.number)]]
    copies = [f"{p.name}_lod{level.number}" for level in sorted(made, key=lambda lv: lv.number) for p in parts]
    names = unique_names([*kept_names, *wanted, *copies])[len(kept_names):]
    geometry, lod_names, copy_names = names[0], names[1:1 + len(made)], names[1 + len(made):]
    root_name = root.node.name
    world_root = world_matrices(sod)[root.index]
    inverse = np.linalg.inv(world_root)
    added: list[Node] = [Node(node_type=NodeType.NULL, name=geometry, parent=root_name,
                              local_transform=np.eye(4, 3, dtype=np.float32))]
    at = 0
    for level, lod_name in zip(sorted(made, key=lambda lv: lv.number), lod_names):
        added.append(Node(node_type=NodeType.NULL, name=lod_name, parent=geometry,
                          local_transform=np.eye(4, 3, dtype=np.float32)))
        for part, mesh in zip(parts, level.meshes):
            local = part.world @ inverse
            added.append(Node(node_type=NodeType.MESH, name=copy_names[at], parent=lod_name,
                              local_transform=local[:, :3].astype(np.float32), mesh=mesh))
            at += 1
    root_at = next(k for k, n in enumerate(kept) if n is sod.nodes[root.index] or n.name == root_name)
    nodes = kept[:root_at + 1] + added + kept[root_at + 1:]
    out = copy.copy(sod)
    out.nodes = nodes
    names_left = {n.name for n in nodes}
    if sod.animation_channels is not None:
        levels_of = sorted(made, key=lambda lv: lv.number)
        per_part = [[copy_names[k * len(parts) + j] for k in range(len(levels_of))] for j in range(len(parts))]
        out.animation_channels = [c for c in sod.animation_channels if c.node in names_left] + copied_channels(
            sod, [p.index for p in parts], per_part, root.index, notes)
    return out
