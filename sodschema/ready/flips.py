"""The edges of a simplified mesh turned to fit the source: an edge two triangles share is
the diagonal of the four corners they span, and the other diagonal may follow the surface
better (a simplifier's collapse keeps whichever edge was there, so a level's edge may cut
across a crease of the source that the other diagonal runs along). :func:`flipped_to_source`
turns each edge whose other diagonal brings the pair of triangles nearer the source, both
ways; no vertex moves."""

from __future__ import annotations

from typing import Callable

import numpy as np

from .fitting import face_normals

__all__ = ["FLIP_FAR", "FLIP_GAIN", "FLIP_ROUNDS", "flipped_to_source"]

FLIP_ROUNDS = 6
"""How many rounds of turns :func:`flipped_to_source` makes at most (in a round, each
triangle takes part in one turn at most)."""
FLIP_GAIN = 0.01
"""The least share of a pair's squared distance to the source that a turn must save."""
FLIP_FAR = 2.0
"""Which edges are looked at: those whose middle is farther from the source than this many
times the median of all edges' (``bench/README.md``: 1.0 measured no better on the shared
models, at more CPU)."""
_POINTS = np.array([[1, 1, 1], [4, 1, 1], [1, 4, 1], [1, 1, 4], [1, 1, 0], [0, 1, 1], [1, 0, 1]], np.float64)
_POINTS /= _POINTS.sum(axis=1, keepdims=True)
"""Where each triangle of the result is measured against the source: its centroid and
towards its corners and the middles of its edges (barycentric weights)."""


def _interior_edges(result: np.ndarray, size: int) -> np.ndarray:
    """Each edge two triangles share, once, wound as the first of them: rows ``(t1, k1, t2)``
    for the edge from corner ``k1`` of triangle ``t1`` to the next corner, which ``t2`` holds
    the other way. Edges on more than two triangles, or on two wound alike, are not turned."""
    m = len(result)
    heads = result.reshape(-1).astype(np.int64)
    tails = result[:, [1, 2, 0]].reshape(-1).astype(np.int64)
    forward = heads * size + tails
    backward = tails * size + heads
    order = np.argsort(forward, kind="stable")
    ranked = forward[order]
    repeated = np.zeros(len(ranked), bool)
    repeated[1:] |= ranked[1:] == ranked[:-1]
    repeated[:-1] |= ranked[1:] == ranked[:-1]
    single = np.ones(len(forward), bool)
    single[order[repeated]] = False  # a directed edge twice: not a surface two triangles share
    at = np.clip(np.searchsorted(ranked, backward), 0, len(ranked) - 1)
    found = (ranked[at] == backward) & single
    other = order[at]
    found &= single[other]
    found &= heads < tails  # each shared edge once
    first = np.nonzero(found)[0]
    second = other[first]
    return np.stack([first // 3, first % 3, second // 3], axis=1) if m else np.zeros((0, 3), np.int64)


class _Memo:
    """Values measured once by key (an int64 per row): :meth:`get` measures only the rows
    whose key it has not seen."""

    def __init__(self) -> None:
        self._keys = np.zeros(0, np.int64)
        self._values = np.zeros(0)

    def get(self, keys: np.ndarray, rows: np.ndarray, measure: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        at = np.clip(np.searchsorted(self._keys, keys), 0, max(len(self._keys) - 1, 0))
        known = (self._keys[at] == keys) if len(self._keys) else np.zeros(len(keys), bool)
        out = np.empty(len(keys))
        out[known] = self._values[at[known]]
        new = np.nonzero(~known)[0]
        if len(new):
            fresh_keys, first = np.unique(keys[new], return_index=True)
            fresh = measure(rows[new[first]])
            out[new] = fresh[np.searchsorted(fresh_keys, keys[new])]
            keys_all = np.concatenate([self._keys, fresh_keys])
            order = np.argsort(keys_all, kind="stable")
            self._keys, self._values = keys_all[order], np.concatenate([self._values, fresh])[order]
        return out


def flipped_to_source(positions: np.ndarray, result: np.ndarray, vertices: np.ndarray,
                      source: np.ndarray) -> np.ndarray:
    """``result`` (triangles into ``positions``) with edges turned where the other diagonal of
    the two triangles lies nearer the source surface (``vertices``, triangles ``source``).

    The edges looked at are those whose middle stands off the source farther than
    :data:`FLIP_FAR` times the median of all the level's edges' (its open borders' too): the
    few a level's largest distances come from. A pair's distance is the sum of the squared distances to the source of points on
    its two triangles (:data:`_POINTS`, each weighted by its triangle's area), measured
    exactly. A turn is made when it saves at least :data:`FLIP_GAIN` of that, neither new
    triangle is turned against the pair it replaces or has no area, and the new edge is not an
    edge already; the best turns first, each triangle in one turn a round, :data:`FLIP_ROUNDS`
    rounds at most. Texture seams and material borders stay: an edge on one has different
    vertices on its two sides, and is no shared edge here."""
    from .quality import TriangleIndex

    if len(result) < 2 or not len(source):
        return result
    out = np.array(result, np.int64)
    p = np.asarray(positions, np.float64)
    index = TriangleIndex(np.asarray(vertices, np.float64), source)
    size = len(p)

    # what a triangle and an edge measured, by their corners: most stay from round to round
    triangles_seen, edges_seen = _Memo(), _Memo()

    def distance(tris: np.ndarray) -> np.ndarray:
        """Each triangle's area-weighted sum of squared distances of its points to the source."""
        def measure(some: np.ndarray) -> np.ndarray:
            points = np.einsum("sk,tkj->tsj", _POINTS, p[some]).reshape(-1, 3)
            far = index.nearest(points)[0].reshape(len(some), -1)
            area = np.linalg.norm(face_normals(p, some), axis=1) / 2
            return (far ** 2).mean(axis=1) * area

        ordered = np.sort(tris, axis=1)
        return triangles_seen.get((ordered[:, 0] * size + ordered[:, 1]) * size + ordered[:, 2], tris, measure)

    def middle_distance(ends: np.ndarray) -> np.ndarray:
        """Each edge's middle's distance to the source (``ends`` sorted in each row)."""
        return edges_seen.get(ends[:, 0] * size + ends[:, 1], ends,
                        lambda some: index.nearest((p[some[:, 0]] + p[some[:, 1]]) / 2)[0])

    for _ in range(FLIP_ROUNDS):
        edges = _interior_edges(out, size)
        if not len(edges):
            break
        t1, k1, t2 = edges.T
        a, b, c = out[t1, k1], out[t1, (k1 + 1) % 3], out[t1, (k1 + 2) % 3]
        present = np.sort(np.concatenate([out[:, [0, 1]], out[:, [1, 2]], out[:, [2, 0]]]), axis=1)
        present_keys, first = np.unique(present[:, 0] * size + present[:, 1], return_index=True)
        middles = middle_distance(present[first])
        middle = middles[np.searchsorted(present_keys, np.minimum(a, b) * size + np.maximum(a, b))]
        far = middle > FLIP_FAR * np.median(middles)
        t1, t2, a, b, c = t1[far], t2[far], a[far], b[far], c[far]
        row = out[t2]  # d: the corner of t2 on neither end of the edge
        d = np.where((row[:, 0] != a) & (row[:, 0] != b), row[:, 0],
                     np.where((row[:, 1] != a) & (row[:, 1] != b), row[:, 1], row[:, 2]))
        new1, new2 = np.stack([a, d, c], axis=1), np.stack([d, b, c], axis=1)
        old1, old2 = face_normals(p, out[t1]), face_normals(p, out[t2])
        n1, n2 = face_normals(p, new1), face_normals(p, new2)
        old_n = old1 + old2
        least = 1e-6 * (np.linalg.norm(old1, axis=1) + np.linalg.norm(old2, axis=1))
        fine = ((c != d) & (np.einsum("ij,ij->i", n1, old_n) > 0) & (np.einsum("ij,ij->i", n2, old_n) > 0)
                & (np.linalg.norm(n1, axis=1) > least) & (np.linalg.norm(n2, axis=1) > least))
        wanted = np.minimum(c, d) * size + np.maximum(c, d)
        at = np.clip(np.searchsorted(present_keys, wanted), 0, len(present_keys) - 1)
        fine &= present_keys[at] != wanted  # the new edge must not be an edge already
        k = np.nonzero(fine)[0]
        if not len(k):
            break
        old_cost = distance(out[t1[k]]) + distance(out[t2[k]])
        gain = old_cost - (distance(new1[k]) + distance(new2[k]))
        good = np.nonzero(gain > FLIP_GAIN * old_cost)[0]
        used = np.zeros(len(out), bool)
        made: set[int] = set()
        for j in good[np.argsort(-gain[good], kind="stable")].tolist():
            x, y, edge = int(t1[k[j]]), int(t2[k[j]]), int(wanted[k[j]])
            if used[x] or used[y] or edge in made:
                continue
            used[x] = used[y] = True
            made.add(edge)
            out[x], out[y] = new1[k[j]], new2[k[j]]
        if not made:
            break
    return out.astype(np.asarray(result).dtype)
