"""The geometric error of a level of detail against its source: distances sampled on the
surfaces, both ways.

:func:`surface_error` samples points evenly by area on each surface (a fixed seed, so a run
is reproducible) and measures each point's distance to the nearest point of the other
surface (exactly, point to triangle: :class:`TriangleIndex` finds the triangles near the
point by a k-d tree of their centroids, and measures exactly only those whose bounding
sphere about the centroid may hold the nearest point). The mean of both directions and the largest distance of either (the
Hausdorff distance, as far as the samples see it) are the figures ``bench/ready.py`` reports.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import chain

import numpy as np

from ..format.model import Sod
from ..semantics.scene import LodChoice, game_view, mesh_groups, node_mesh, world_matrices

__all__ = ["SurfaceError", "TriangleIndex", "closest_distances", "nearest_on_surface", "nearest_triangles", "closest_on_triangles", "nearest_vertices", "surface_error", "surface_samples",
           "world_triangles"]


@dataclass(frozen=True)
class SurfaceError:
    """Two-sided distances between two surfaces, in their units."""

    mean: float
    """The mean distance of the samples of both surfaces to the other surface."""
    hausdorff: float
    """The largest distance of a sample of either surface to the other."""


def world_triangles(sod: Sod, *, lod: LodChoice = "best") -> tuple[np.ndarray, np.ndarray]:
    """The triangles of a model's view (:func:`~sodschema.semantics.scene.game_view`) in the
    world: corner positions ``(n, 3)`` and triangles ``(m, 3)`` into them."""
    world = world_matrices(sod)
    positions, triangles, at = [], [], 0
    for i in game_view(sod, lod=lod):
        mesh = node_mesh(sod, sod.nodes[i])
        if mesh is None:
            continue
        v = np.asarray(mesh.vertices, np.float64).reshape(-1, 3)
        w = v @ world[i][:3, :3] + world[i][3, :3]
        for group in mesh_groups(mesh):
            f = np.asarray(group.faces, np.int64).reshape(-1, 3, 2)[:, :, 0]
            if len(f) and f.max() < len(v):
                triangles.append(f + at)
        positions.append(w)
        at += len(w)
    if not positions or not triangles:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    return np.concatenate(positions), np.concatenate(triangles)


def surface_samples(positions: np.ndarray, triangles: np.ndarray, count: int, seed: int = 0) -> np.ndarray:
    """``count`` points spread over the triangles by area (uniform within each)."""
    if not len(triangles):
        return np.zeros((0, 3))
    a, b, c = (positions[triangles[:, k]] for k in range(3))
    areas = np.linalg.norm(np.cross(b - a, c - a), axis=1) / 2
    rng = np.random.default_rng(seed)
    total = areas.sum()
    chosen = rng.choice(len(triangles), size=count, p=areas / total) if total > 0 else rng.integers(0, len(triangles), count)
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    return a[chosen] + u[:, None] * (b[chosen] - a[chosen]) + v[:, None] * (c[chosen] - a[chosen])


def _point_triangle(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distance from each point ``p`` to its triangle ``(a, b, c)`` (rows paired)."""
    return np.linalg.norm(p - _closest_on_triangle(p, a, b, c), axis=1)


def _closest_on_triangle(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The point of each triangle ``(a, b, c)`` nearest its point ``p`` (rows paired), by the
    regions of the triangle's plane (Ericson, *Real-Time Collision Detection*, 5.1.5)."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = np.einsum("ij,ij->i", ab, ap), np.einsum("ij,ij->i", ac, ap)
    bp = p - b
    d3, d4 = np.einsum("ij,ij->i", ab, bp), np.einsum("ij,ij->i", ac, bp)
    cp = p - c
    d5, d6 = np.einsum("ij,ij->i", ab, cp), np.einsum("ij,ij->i", ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v = np.where(denom != 0, vb / denom, 0.0)
        w = np.where(denom != 0, vc / denom, 0.0)
        closest = a + ab * v[:, None] + ac * w[:, None]  # inside the face
        t_ab = np.clip(np.where(d1 - d3 != 0, d1 / (d1 - d3), 0.0), 0, 1)
        t_ac = np.clip(np.where(d2 - d6 != 0, d2 / (d2 - d6), 0.0), 0, 1)
        t_bc = np.clip(np.where((d4 - d3) + (d5 - d6) != 0, (d4 - d3) / ((d4 - d3) + (d5 - d6)), 0.0), 0, 1)
    on_ab = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
    on_ac = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
    on_bc = (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0)
    closest = np.where(on_bc[:, None], b + (c - b) * t_bc[:, None], closest)
    closest = np.where(on_ac[:, None], a + ac * t_ac[:, None], closest)
    closest = np.where(on_ab[:, None], a + ab * t_ab[:, None], closest)
    closest = np.where(((d6 >= 0) & (d5 <= d6))[:, None], c, closest)
    closest = np.where(((d3 >= 0) & (d4 <= d3))[:, None], b, closest)
    closest = np.where(((d1 <= 0) & (d2 <= 0))[:, None], a, closest)
    return closest


def closest_distances(points: np.ndarray, positions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Each point's distance to the nearest point of the triangles (:class:`TriangleIndex`)."""
    return _nearest(points, positions, triangles)[0]


def nearest_on_surface(points: np.ndarray, positions: np.ndarray,
                       triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each point's nearest point on the triangles, and the unit normal of the triangle it is
    on (by the triangle's winding; zero for a degenerate one)."""
    if not len(triangles):
        raise ValueError("no surface to find the nearest point of")
    _, nearest = _nearest(points, positions, triangles)
    a, b, c = (positions[triangles[nearest, k]] for k in range(3))
    on = _closest_on_triangle(np.asarray(points, np.float64), a, b, c)
    n = np.cross(b - a, c - a)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return on, np.where(length > 0, n / np.maximum(length, 1e-300), 0.0)


def nearest_triangles(points: np.ndarray, positions: np.ndarray,
                      triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each point's nearest triangle (its index) and the point of it nearest the point."""
    if not len(triangles):
        raise ValueError("no surface to find the nearest point of")
    _, nearest = _nearest(points, positions, triangles)
    a, b, c = (positions[triangles[nearest, k]] for k in range(3))
    return nearest, _closest_on_triangle(np.asarray(points, np.float64), a, b, c)


def closest_on_triangles(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The point of each triangle ``(a, b, c)`` nearest its point ``p`` (rows paired)."""
    return _closest_on_triangle(np.asarray(p, np.float64), a, b, c)


def nearest_vertices(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """The index of each point's nearest vertex (a k-d tree of the vertices,
    ``scipy.spatial.cKDTree``)."""
    from scipy.spatial import cKDTree

    points, vertices = np.asarray(points, np.float64), np.asarray(vertices, np.float64)
    if not len(vertices) or not len(points):
        return np.zeros(len(points), np.int64)
    return np.asarray(cKDTree(vertices).query(points)[1], np.int64)


def _nearest(points: np.ndarray, positions: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each point's distance to the triangles and the index of the nearest triangle."""
    if not len(triangles) or not len(points):
        return np.full(len(points), np.inf), np.zeros(len(points), np.int64)
    return TriangleIndex(positions, triangles).nearest(points)


class TriangleIndex:
    """Triangles kept for the nearest triangle of many points asked in several calls: a k-d
    tree of their centroids (``scipy.spatial.cKDTree``) finds the few nearest each point,
    whose exact distance bounds the search; then every triangle whose bounding sphere about
    its centroid may hold a nearer point is measured exactly, so the answer is exact. The
    triangles are kept in trees by size (radii within a factor of four of each other), so that
    a few large triangles do not widen every point's search."""

    NEAREST = 8
    """How many triangles by centroid each point measures first, for its first bound."""

    def __init__(self, positions: np.ndarray, triangles: np.ndarray) -> None:
        from scipy.spatial import cKDTree

        if not len(triangles):
            raise ValueError("no surface to find the nearest point of")
        corners = np.asarray(positions, np.float64)[triangles]
        self._corners = tuple(np.ascontiguousarray(corners[:, k]) for k in range(3))
        a, b, c = self._corners
        self._centre = (a + b + c) / 3
        self._radius = np.sqrt(np.max([np.einsum("ij,ij->i", x - self._centre, x - self._centre) for x in (a, b, c)], axis=0))
        self._tree = cKDTree(self._centre)
        smallest = max(float(self._radius.min()), 1e-12 * max(float(self._radius.max()), 1e-300))
        size = np.clip(np.floor(np.log2(np.maximum(self._radius, smallest) / smallest) / 2), 0, 20).astype(np.int64)
        self._sizes = []
        for s in np.unique(size):
            members = np.nonzero(size == s)[0]
            self._sizes.append((members, cKDTree(self._centre[members]), float(self._radius[members].max())))

    def _distances(self, points: np.ndarray, tri: np.ndarray) -> np.ndarray:
        a, b, c = (x[tri] for x in self._corners)
        return _point_triangle(points, a, b, c)

    def closest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each point's nearest point on the triangles, and its distance from it."""
        points = np.asarray(points, np.float64).reshape(-1, 3)
        distance, which = self.nearest(points)
        a, b, c = (x[which] for x in self._corners)
        return _closest_on_triangle(points, a, b, c), distance

    def nearest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each point's distance to the nearest triangle, and that triangle's index."""
        points = np.asarray(points, np.float64).reshape(-1, 3)
        if not len(points):
            return np.zeros(0), np.zeros(0, np.int64)
        k = min(self.NEAREST, len(self._centre))
        _, first = self._tree.query(points, k=k)
        first = np.asarray(first).reshape(len(points), k)
        rows = np.repeat(np.arange(len(points)), k)
        d = self._distances(points[rows], first.reshape(-1)).reshape(len(points), k)
        at = d.argmin(axis=1)
        best, which = d[np.arange(len(points)), at], first[np.arange(len(points)), at]
        # any triangle nearer than the bound has its centroid within the bound plus its radius
        rows_all, tri_all = [], []
        for members, tree, reach in self._sizes:
            found = tree.query_ball_point(points, best + reach)
            lengths = np.fromiter(map(len, found), np.int64, len(found))
            rows_all.append(np.repeat(np.arange(len(points)), lengths))
            tri_all.append(members[np.fromiter(chain.from_iterable(found), np.int64, int(lengths.sum()))])
        rows, tri = np.concatenate(rows_all), np.concatenate(tri_all)
        maybe = np.linalg.norm(points[rows] - self._centre[tri], axis=1) - self._radius[tri] <= best[rows]
        rows, tri = rows[maybe], tri[maybe]
        d = self._distances(points[rows], tri)
        order = np.lexsort((d, rows))
        rows, tri, d = rows[order], tri[order], d[order]
        head = np.ones(len(rows), bool)
        head[1:] = rows[1:] != rows[:-1]
        better = d[head] < best[rows[head]]
        best[rows[head][better]] = d[head][better]
        which[rows[head][better]] = tri[head][better]
        return best, which


def surface_error(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray], samples: int = 2000,
                  seed: int = 0) -> SurfaceError:
    """The two-sided distances between surfaces ``a`` and ``b`` (each ``(positions,
    triangles)``, as :func:`world_triangles` gives): ``samples`` points on each."""
    there = closest_distances(surface_samples(*a, samples, seed), *b)
    back = closest_distances(surface_samples(*b, samples, seed + 1), *a)
    both = np.concatenate([there, back])
    return SurfaceError(float(both.mean()), float(both.max()))
