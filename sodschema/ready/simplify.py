"""One mesh simplified to a triangle count: meshoptimizer's ``simplify_with_attributes`` over
the mesh's distinct (position, texcoord, group) corners, so UV seams and material borders are
seams it keeps, made again with the vertices locked that keep its open borders within the
simplifier's error (``ready/borders.py``), then its kept vertices placed and fitted to the
source and held near it (``ready/fitting.py``), its edges turned where the other diagonal lies
nearer the source and the vertices fitted again (``ready/flips.py``), and any face turned over
wound back."""

from __future__ import annotations

import copy

import numpy as np

from ..format.model import Mesh, VertexLightingGroup
from ..semantics.scene import mesh_groups, triangle_count
from . import borders, fitting
from .borders import kept_on_borders
from .fitting import face_normals, fitted_to_source, held_near_source, quadric_placed
from .quality import TriangleIndex
from .flips import flipped_to_source

FLIPS = True
"""Whether edges of a level are turned where the other diagonal lies nearer the source
(:func:`~sodschema.ready.flips.flipped_to_source`)."""
REFIT = True
"""Whether the kept vertices are fitted again after the turns, from where the first fit left
them (the pairs of source points and triangles found anew for the new edges)."""

__all__ = ["FLIPS", "MESH_VERTICES", "REFIT", "SLACK", "UV_WEIGHT", "WELD", "area", "simplify_mesh", "source_index",
           "turned_faces", "unified_vertices"]

UV_WEIGHT = 0.5
"""The weight of the texture coordinates in the simplifier's error metric, against positions
scaled to the mesh's extent (meshoptimizer suggests weights below 1 for UVs)."""
MESH_VERTICES = 65_535
"""The most vertices a SOD mesh holds (its face corners are 16-bit indices)."""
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



def _corner_normals(positions: np.ndarray, triangles: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """The source surface's normal at each position key (a SOD vertex), area-weighted, unit
    length; zero where the faces around the vertex disagree (their normals' sum is less than
    half the sum of their lengths: a fold, or the two sides of a thin sheet), which says
    nothing about which way a face there should look."""
    n = face_normals(positions, triangles)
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
    n = face_normals(positions, result)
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
            total += float(np.linalg.norm(face_normals(vertices, f), axis=1).sum() / 2)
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


def simplify_group(positions: np.ndarray, uv: np.ndarray, triangles: np.ndarray, target: int,
                    lock: np.ndarray) -> tuple[np.ndarray, float]:
    """One group's triangles simplified towards ``target``; the simplifier's relative error."""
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
        3 * max(1, int(target)), 1.0, 0, ctypes.byref(error))
    return destination[:n].reshape(-1, 3).copy(), float(error.value)


def source_index(mesh: Mesh) -> TriangleIndex:
    """The triangles of ``mesh`` (its SOD vertices, every group) as a :class:`TriangleIndex`,
    which :func:`simplify_mesh` holds the fitted vertices near."""
    vertices = np.asarray(mesh.vertices, np.float64).reshape(-1, 3)
    faces = [np.asarray(g.faces, np.int64).reshape(-1, 3, 2)[:, :, 0] for g in mesh_groups(mesh)]
    return TriangleIndex(vertices, np.concatenate(faces) if faces else np.zeros((0, 3), np.int64))


def simplify_mesh(mesh: Mesh, target: int, *, locked: np.ndarray | None = None,
                  indexed: TriangleIndex | None = None) -> tuple[Mesh, float, bool]:
    """``mesh`` simplified to about ``target`` triangles; its geometric error in the mesh's
    units; whether it had to be simplified without keeping its seams (:data:`SLACK`).
    ``locked``: a flag per SOD vertex that must stay (shared with another mesh). ``indexed``:
    :func:`source_index` of ``mesh``, made here when not given (a caller that simplifies one
    mesh to several levels makes it once). A mesh at or
    under ``target`` comes back as it is.

    The mesh is simplified as one, its material borders kept as seams (:func:`unified_vertices`), so
    every triangle stays in its lighting material's group. A mesh whose seams and borders stop
    the simplifier above its share (one where nearly every vertex is on a seam or a border) is
    simplified again by position alone (meshoptimizer's ``simplify_sloppy``, which merges
    vertices on a grid): its triangles keep the texture coordinates of their corners, which
    may stretch a texture across a seam. The kept vertices are then fitted to the source
    surface by least squares (:func:`fitted_to_source`), from where the simplifier kept them,
    which brings the result closer to the source than meshoptimizer's collapses onto kept
    vertices leave it, and the farthest tenth of them brought back towards the source
    (:func:`~sodschema.ready.fitting.held_near_source`). Before that, the mesh is simplified
    again with the vertices locked that keep each open border within
    :data:`~sodschema.ready.borders.BORDER_SHARE` of the simplifier's error
    (:func:`_borders_kept`), since the fit does not move border vertices. Placing them first at the quadric optimum of the source faces they
    stand for (:func:`quadric_placed`) left the mean distance about where it is (its ratios to Decimate's within 0.04) and
    raised its Hausdorff distance (CesiumMan's three levels 1.57 to 1.76, 1.91, 1.22 times
    Decimate's against 1.06, 0.94, 0.65 without: ``bench/README.md``); that placement is what stands
    in for the fit when :data:`~sodschema.ready.fitting.FIT_ROUNDS` is 0. A face of the result that faces away from the
    source surface at its corners (:func:`turned_faces`) is wound back (:func:`_turned_back`)."""
    import meshoptimizer

    total = triangle_count(mesh)
    if target >= total or mesh.vertex_lighting_groups is None:
        return mesh, 0.0, False
    positions, uv, pairs, owner, groups = unified_vertices(mesh)
    keys = pairs[:, 0]
    vertices = np.asarray(mesh.vertices, np.float64).reshape(-1, 3)
    # SOD vertices at one position (a seam's two sides, as a glTF file holds them, to within
    # WELD of the mesh's size) are one point of the surface: the simplifier is given them at
    # one position, so it takes them for a seam (collapsed alike on both sides, so the seam
    # stays closed) and not for two open borders, and the fit moves them as one
    point = _welded(vertices)
    points = np.zeros((int(point.max(initial=-1)) + 1, 3))
    points[point] = vertices
    at = point[keys]
    positions = np.ascontiguousarray(points[at], np.float32)
    lock = np.zeros(len(pairs), np.uint8) if locked is None else locked[keys].astype(np.uint8)
    triangles = np.concatenate(groups) if groups else np.zeros((0, 3), np.uint32)
    surface = _corner_normals(positions, triangles, keys)
    scale = float(meshoptimizer.simplify_scale(positions)) if len(positions) else 0.0
    result, error = simplify_group(positions, uv, triangles, target, lock)
    if borders.BORDER_SHARE > 0 and len(result):
        result, error = _borders_kept(points, at, uv, triangles, target, lock, result, error,
                                      borders.BORDER_SHARE * error * scale)
    sloppy = False
    if len(result) > SLACK * target:
        loose, loose_error = _sloppy_group(positions, triangles, target)
        if 0 < len(loose) < len(result):
            result, error, sloppy = loose, loose_error, True
    frozen = np.zeros(len(points), bool)
    if locked is not None:
        np.logical_or.at(frozen, point, locked)
    index = (indexed or source_index(mesh)) if fitting.HOLD < 1 else None
    if fitting.FIT_ROUNDS:  # fitted from where the simplifier kept them (see the docstring)
        fitted = fitted_to_source(points, points, at[triangles], at[result], frozen)
    else:
        fitted = quadric_placed(points, at[triangles], at[result], frozen)
    if index is not None:
        fitted = held_near_source(fitted, at[result], index)
    moved = fitted[at].astype(np.float32)
    if FLIPS:
        result = flipped_to_source(moved, result, vertices, keys[triangles])
        if REFIT and fitting.FIT_ROUNDS:
            fitted = fitted_to_source(fitted, points, at[triangles], at[result], frozen)
            if index is not None:
                fitted = held_near_source(fitted, at[result], index)
            moved = fitted[at].astype(np.float32)
    placed = fitted[point]
    if locked is not None:  # a vertex shared with another mesh stays exactly where it was
        placed[locked] = vertices[locked]
    result = _turned_back(moved, result, surface, keys)
    split = [result[owner[result[:, 0]] == k] for k in range(len(groups))]
    return _compacted(mesh, pairs, split, placed.astype(np.float32)), error * scale, sloppy



def _borders_kept(points: np.ndarray, at: np.ndarray, uv: np.ndarray, triangles: np.ndarray, target: int,
                  lock: np.ndarray, result: np.ndarray, error: float, tolerance: float) -> tuple[np.ndarray, float]:
    """The simplifier's ``result`` (its relative ``error``) made again with the open borders'
    vertices locked that keep each border within ``tolerance`` of the source's
    (:func:`~sodschema.ready.borders.kept_on_borders`), and its error; the first result where
    the locks leave more triangles than it and the target."""
    keep = kept_on_borders(points, at[triangles], tolerance)
    if not keep[at].any():
        return result, error
    positions = np.ascontiguousarray(points[at], np.float32)
    again, again_error = simplify_group(positions, uv, triangles, target, lock | keep[at].astype(np.uint8))
    if not len(again) or len(again) > max(len(result), target):
        return result, error
    return again, again_error


WELD = 1e-6
"""How near two SOD vertices must be, as a share of the mesh's bounding-box diagonal, to be
fitted as one point (the two sides of a seam, whose positions a file may hold a rounding
apart)."""


def _welded(vertices: np.ndarray) -> np.ndarray:
    """The point each vertex is, vertices within :data:`WELD` of the mesh's size one point
    (by their positions rounded to a grid of that size)."""
    if not len(vertices):
        return np.zeros(0, np.int64)
    span = float(np.linalg.norm(np.ptp(vertices, axis=0))) * WELD
    grid = np.round((vertices - vertices.min(axis=0)) / span) if span > 0 else np.zeros_like(vertices)
    return np.unique(grid, axis=0, return_inverse=True)[1].reshape(-1)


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
