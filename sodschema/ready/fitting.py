"""The kept vertices of a simplified mesh moved back onto the surface they stand for: all
fitted to the source surface by least squares, both ways (:func:`fitted_to_source`), or, with
:data:`FIT_ROUNDS` 0, each moved to the quadric optimum of the source faces it replaces
(:func:`quadric_placed`). :func:`~sodschema.ready.simplify.simplify_mesh` runs one of them after
meshoptimizer's collapses: the fit from where the simplifier kept the vertices, as placing them
first raised the levels' Hausdorff distance (``bench/README.md``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .quality import TriangleIndex

__all__ = ["FIT_ROUNDS", "FIT_SAMPLES", "HOLD", "PLACEMENT_REACH", "held_near_source"]


def face_normals(positions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    p = positions.astype(np.float64)
    return np.cross(p[triangles[:, 1]] - p[triangles[:, 0]], p[triangles[:, 2]] - p[triangles[:, 0]])


PLACEMENT_REACH = 0.25
"""How far a kept vertex may move: this share of the distance to the farthest source vertex it
stands for."""
PLACEMENT_ALIKE = 0.9
"""The least cosine between the normals of a source vertex and the kept vertex it stands with."""
PLACEMENT_DAMPING = 1e-3
"""How strongly a kept vertex is held at its place against the quadric's optimum (a share of
the quadric's mean eigenvalue): enough to keep a flat region's vertices where they are."""


def quadric_placed(vertices: np.ndarray, source: np.ndarray, result: np.ndarray, frozen: np.ndarray) -> np.ndarray:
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
"""How many rounds :func:`fitted_to_source` moves the kept vertices towards the source surface (0: not
at all)."""
FIT_STEP = 0.7
"""The share of its least-squares move a vertex makes in one round (all of it overshoots, as
its neighbours move too)."""
FIT_MATCH = 8
"""Every how many rounds the nearest triangle of each point is found again (between, the
point stays paired with the same triangle, its nearest point on it followed)."""
FIT_SAMPLES = 32
"""Points sampled on the source surface per triangle of the result (at least
:data:`FIT_FEWEST`, at most :data:`FIT_MOST`), which the kept vertices are fitted to: the
denser the source is sampled, the closer the fit (CesiumMan's 1,000-triangle level: mean
distance 1.27 times Decimate's with 8 a triangle, 1.05 with 16, 1.00 with 32; 32 taken once
the nearest-point searches became k-d trees and it cost about a second a model)."""
FIT_FEWEST = 8000
FIT_MOST = 80_000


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


def fitted_to_source(placed: np.ndarray, vertices: np.ndarray, source: np.ndarray, result: np.ndarray,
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
    border of the result stay; the copies of a vertex at a seam are one point (``vertices``) and move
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
    normals = face_normals(vertices, source)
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
        before = face_normals(out, result)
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
            bad = (np.einsum("ij,ij->i", face_normals(out, result), before) <= 0) & live
            if not bad.any():
                break
            back = np.unique(result[bad].reshape(-1))
            out[back] = start[back]
        else:
            if ((np.einsum("ij,ij->i", face_normals(out, result), before) <= 0) & live).any():
                return start  # no move left that turns nothing: the round is undone, and the rest
    return out


HOLD = 0.9
"""Which share of a fitted level's vertices may stand as far off the source surface as the fit
put them: the rest are brought back to the distance of the farthest of those
(:func:`held_near_source`; 1: none brought back)."""


def held_near_source(fitted: np.ndarray, result: np.ndarray, index: TriangleIndex, hold: float = HOLD) -> np.ndarray:
    """``fitted`` with each vertex of ``result`` that stands farther off the source surface
    (``index``, the source's triangles) than the ``hold`` quantile of their distances moved
    back towards its nearest source point, to that distance. The fit minimises the squared
    distances summed, so at a sharp corner of the source it may carry a vertex past the
    corner, where it alone is the level's largest distance. A vertex whose move would turn
    one of its faces stays where the fit put it."""
    used = np.unique(result)
    if not len(used) or hold >= 1:
        return fitted
    at = fitted[used].astype(np.float64)
    on, distance = index.closest(at)
    most = float(np.quantile(distance, hold))
    over = distance > most
    if not over.any():
        return fitted
    out = fitted.astype(np.float64).copy()
    moved = used[over]
    out[moved] = on[over] + (at[over] - on[over]) * (most / distance[over])[:, None]
    before = face_normals(fitted, result)
    live = np.linalg.norm(before, axis=1) > 0
    for _ in range(8):  # a vertex whose move turns one of its faces goes back
        bad = (np.einsum("ij,ij->i", face_normals(out, result), before) <= 0) & live
        if not bad.any():
            break
        back = np.unique(result[bad].reshape(-1))
        out[back] = fitted[back]
    return out.astype(fitted.dtype, copy=False)
