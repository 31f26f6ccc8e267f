"""The edges of a level turned to follow the source (``sodschema/ready/flips.py``), and the
exact nearest-triangle search they measure with (``quality.TriangleIndex``)."""

from __future__ import annotations

import numpy as np
import pytest

from sodschema.ready.fitting import face_normals
from sodschema.ready.flips import flipped_to_source
from sodschema.ready.quality import TriangleIndex, surface_error

# four corners of a square, the two on one diagonal lifted: the surface folds along (1, 3)
CORNERS = np.array([[0, 0, 0], [1, 0, 0.5], [1, 1, 0], [0, 1, 0.5]], np.float64)
FOLDED = np.array([[0, 1, 3], [1, 2, 3]])  # the source: its edge runs along the fold
ACROSS = np.array([[0, 1, 2], [0, 2, 3]])  # a level whose edge cuts across the fold


def _edges(triangles: np.ndarray) -> set[tuple[int, int]]:
    return {tuple(sorted((int(t[k]), int(t[(k + 1) % 3])))) for t in triangles for k in range(3)}


def _ring(around: int) -> tuple[np.ndarray, np.ndarray]:
    """A source of many triangles: a folded strip of ``around`` squares, each folded as
    :data:`CORNERS`, side by side along x."""
    positions, triangles = [], []
    for i in range(around):
        at = len(positions)
        positions.extend(CORNERS + [i, 0, 0])
        triangles.extend((FOLDED + at).tolist())
    return np.array(positions), np.array(triangles)


def test_an_edge_across_a_fold_is_turned_to_run_along_it() -> None:
    before = surface_error((CORNERS, FOLDED), (CORNERS, ACROSS), 2000)
    turned = flipped_to_source(CORNERS, ACROSS, CORNERS, FOLDED)
    after = surface_error((CORNERS, FOLDED), (CORNERS, turned), 2000)
    assert (1, 3) in _edges(turned) and (0, 2) not in _edges(turned)
    assert before.hausdorff > 0.1 and after.hausdorff < 1e-9
    # the turned faces face as the pair they replace
    assert (face_normals(CORNERS, turned) @ face_normals(CORNERS, ACROSS).sum(axis=0) > 0).all()
    assert turned.dtype == ACROSS.dtype


def test_an_edge_already_along_the_surface_stays() -> None:
    assert np.array_equal(flipped_to_source(CORNERS, FOLDED, CORNERS, FOLDED), FOLDED)


def test_an_edge_on_a_seam_is_not_turned() -> None:
    # the same level, its two triangles on different copies of the edge's ends (a texture
    # seam): the edge is no edge the two triangles share
    seamed = np.vstack([CORNERS, CORNERS[[0, 2]]])
    level = np.array([[0, 1, 2], [4, 5, 3]])
    assert np.array_equal(flipped_to_source(seamed, level, CORNERS, FOLDED), level)


def test_a_turn_that_would_fold_the_pair_over_is_not_made() -> None:
    # a dart: its inner corner (2) inside the triangle of the other three, a little above it.
    # The source is the other diagonal's pair, so the turn would bring the level onto it, but
    # its triangle (1, 2, 3) would lie folded back over (0, 1, 3)
    level = np.array([[0, 1, 2], [0, 2, 3]])
    turned = np.array([[0, 1, 3], [1, 2, 3]])
    dart = np.array([[0, 0, 0], [2, 0, 0], [0.2, 0.2, 0.3], [0, 2, 0]], np.float64)
    assert np.array_equal(flipped_to_source(dart, level, dart, turned), level)
    # raised higher, the same four corners make a tent and the same turn is made
    tent = dart + [0, 0, 0.7] * np.array([[0], [0], [1], [0]])
    assert (1, 3) in _edges(flipped_to_source(tent, level, tent, turned))


def test_each_fold_of_a_strip_is_turned() -> None:
    positions, source = _ring(6)
    level = np.concatenate([ACROSS + 4 * i for i in range(6)])
    turned = flipped_to_source(positions, level, positions, source)
    assert surface_error((positions, source), (positions, turned), 3000).hausdorff < 1e-9


def test_an_index_of_no_triangles_is_refused() -> None:
    with pytest.raises(ValueError, match="no surface"):
        TriangleIndex(np.zeros((3, 3)), np.zeros((0, 3), np.int64))
