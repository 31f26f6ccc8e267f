"""The open borders of a mesh, and which of their vertices a level must keep so that its border
stays within a distance of the source's: each border (a closed loop, or a run between two
vertices where borders meet) is reduced by the Douglas-Peucker rule, which keeps the fewest of
its vertices such that no vertex dropped lies farther than the tolerance from the polyline
through those kept. The fit does not move a level's border vertices
(:func:`~sodschema.ready.fitting.fitted_to_source`), so a border the simplifier cut short stays
a chord inside the source's curve; :func:`~sodschema.ready.simplify.simplify_mesh` locks the
vertices chosen here and simplifies again."""

from __future__ import annotations

import numpy as np

__all__ = ["BORDER_SHARE", "border_runs", "kept_on_borders", "reduced_polyline"]

BORDER_SHARE = 0.8
"""The tolerance of a level's open borders, as a share of the simplifier's own error for the
level (meshoptimizer's estimate of its largest distance from the source; 0: borders left to
the simplifier)."""


def border_runs(triangles: np.ndarray) -> tuple[list[list[int]], list[int]]:
    """The open borders of ``triangles`` (edges that one triangle uses): each closed loop and
    each run between two vertices where borders meet or end (their ends included), as vertex
    lists in order; and those meeting vertices (not two border edges)."""
    t = np.asarray(triangles, np.int64).reshape(-1, 3)
    edges = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    span = int(t.max(initial=-1)) + 1
    packed, uses = np.unique(edges[:, 0] * span + edges[:, 1], return_counts=True)  # one number an edge
    once = packed[uses == 1]
    around: dict[int, list[int]] = {}
    for a, b in zip((once // span).tolist(), (once % span).tolist()):
        around.setdefault(a, []).append(b)
        around.setdefault(b, []).append(a)
    meeting = [v for v, near in around.items() if len(near) != 2]
    seen: set[int] = set()

    def walk(start: int, step: int) -> tuple[list[int], int]:
        run, before, at = [], start, step
        while at not in seen and len(around[at]) == 2:
            run.append(at)
            seen.add(at)
            first, second = around[at]
            before, at = at, (second if first == before else first)
        return run, at

    runs: list[list[int]] = []
    for v, near in around.items():
        if v in seen or len(near) != 2:
            continue
        seen.add(v)
        ahead, end = walk(v, near[0])
        if end == v:
            runs.append([v, *ahead])
            continue
        behind, start = walk(v, near[1])
        runs.append([start, *behind[::-1], v, *ahead, end])
    return runs, meeting


def reduced_polyline(points: np.ndarray, tolerance: float) -> np.ndarray:
    """Which points of the polyline ``points`` (its two ends always) the Douglas-Peucker rule
    keeps: no point dropped lies farther than ``tolerance`` from the segment between the
    points kept on either side of it."""
    points = np.asarray(points, np.float64)
    keep = np.zeros(len(points), bool)
    if not len(points):
        return keep
    keep[[0, -1]] = True
    spans = [(0, len(points) - 1)]
    while spans:
        i, j = spans.pop()
        if j <= i + 1:
            continue
        a, seg = points[i], points[j] - points[i]
        inner = points[i + 1:j] - a
        length = float(seg @ seg)
        t = np.clip(inner @ seg / length, 0, 1) if length > 0 else np.zeros(len(inner))
        far = np.linalg.norm(inner - t[:, None] * seg, axis=1)
        k = int(np.argmax(far))
        if far[k] > tolerance:
            keep[i + 1 + k] = True
            spans += [(i, i + 1 + k), (i + 1 + k, j)]
    return keep


def kept_on_borders(points: np.ndarray, triangles: np.ndarray, tolerance: float) -> np.ndarray:
    """A flag per point: the border vertices of ``triangles`` (into ``points``) a border within
    ``tolerance`` of the source's keeps (:func:`reduced_polyline` of each run; a loop from its
    first vertex and the vertex farthest from it; the meeting vertices and every run of
    fewer than three vertices whole)."""
    keep = np.zeros(len(points), bool)
    runs, meeting = border_runs(triangles)
    keep[meeting] = True
    ends = set(meeting)
    for run in runs:
        if len(run) < 3:
            keep[run] = True
            continue
        if run[0] in ends:  # a run between meeting vertices (or from one round to it)
            order = run
        else:  # a closed loop: from its farthest vertex round to it again
            at = points[run]
            far = int(np.argmax(np.linalg.norm(at - at[0], axis=1)))
            order = run[far:] + run[:far + 1]
        keep[np.asarray(order)[reduced_polyline(points[order], tolerance)]] = True
    return keep
