"""A level's open borders kept within a distance of the source's (``sodschema/ready/borders.py``),
and its fitted vertices held near the source (``fitting.held_near_source``)."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from sodschema.format.model import VertexLightingGroup
from sodschema.ready import borders as borders_module
from sodschema.ready.borders import border_runs, kept_on_borders, reduced_polyline
from sodschema.ready.fitting import held_near_source
from sodschema.ready.quality import TriangleIndex, closest_distances
from sodschema.ready.simplify import simplify_mesh
from sodschema.semantics.scene import mesh_groups, triangle_count
from test_ready import torus_mesh


def _disc(around: int, radius: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """A flat disc: a centre and ``around`` points on its rim, a fan of triangles."""
    angle = 2 * np.pi * np.arange(around) / around
    rim = np.stack([radius * np.cos(angle), radius * np.sin(angle), np.zeros(around)], axis=1)
    positions = np.vstack([[0, 0, 0], rim])
    triangles = np.array([[0, 1 + k, 1 + (k + 1) % around] for k in range(around)])
    return positions, triangles


def _deviation(points: np.ndarray, keep: np.ndarray) -> float:
    """The largest distance of a point of the polyline from the segment between the points
    kept on either side of it."""
    kept = np.nonzero(keep)[0]
    worst = 0.0
    for i, j in zip(kept[:-1], kept[1:]):
        a, seg = points[i], points[j] - points[i]
        inner = points[i + 1:j] - a
        if len(inner):
            t = np.clip(inner @ seg / (seg @ seg), 0, 1)
            worst = max(worst, float(np.linalg.norm(inner - t[:, None] * seg, axis=1).max()))
    return worst


def test_the_rim_of_a_disc_is_one_loop_in_order() -> None:
    positions, triangles = _disc(40)
    runs, meeting = border_runs(triangles)
    assert meeting == [] and len(runs) == 1
    (loop,) = runs
    assert sorted(loop) == list(range(1, 41))
    steps = np.abs(np.diff(np.r_[loop, loop[0]]))
    assert set(steps.tolist()) <= {1, 39}  # each next vertex the rim's neighbour


def test_two_discs_touching_at_a_point_meet_there() -> None:
    _, first = _disc(12)  # centre 0, rim 1 to 12
    second = first + 13  # centre 13, rim 14 to 25 ...
    second[second == 14] = 1  # ... of which 14 is the first disc's rim vertex 1
    runs, meeting = border_runs(np.vstack([first, second]))
    assert meeting == [1]
    assert len(runs) == 2 and all(run[0] == 1 and run[-1] == 1 and len(run) == 13 for run in runs)


@pytest.mark.parametrize("tolerance", [0.001, 0.01, 0.05])
def test_a_reduced_arc_stays_within_the_tolerance_with_fewer_points_the_looser_it_is(tolerance) -> None:
    angle = np.linspace(0, np.pi, 200)
    arc = np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], axis=1)
    keep = reduced_polyline(arc, tolerance)
    assert keep[0] and keep[-1]
    assert _deviation(arc, keep) <= tolerance
    looser = reduced_polyline(arc, 2 * tolerance)
    assert looser.sum() < keep.sum()


def test_a_straight_run_keeps_its_ends_only() -> None:
    line = np.stack([np.linspace(0, 1, 9), np.zeros(9), np.zeros(9)], axis=1)
    assert reduced_polyline(line, 1e-9).tolist() == [True] + [False] * 7 + [True]


def test_the_rim_kept_stays_within_the_tolerance_of_the_circle() -> None:
    positions, triangles = _disc(64)
    keep = kept_on_borders(positions, triangles, 0.01)
    assert not keep[0]  # the centre is on no border
    rim = np.nonzero(keep[1:])[0]
    # the kept rim points, in order round the circle, leave no chord farther than 0.01 from it
    gaps = np.diff(np.r_[rim, rim[0] + 64]) * 2 * np.pi / 64
    assert (1 - np.cos(gaps.max() / 2)) <= 0.01
    assert 6 <= len(rim) < 64


def _band_mesh(tmp_path):
    """The bumpy torus of the ready tests with its outer band cut away: a tube bent round
    the ring, with two open rims along it."""
    mesh = torus_mesh(tmp_path, 40, 80)
    v = np.asarray(mesh.vertices, np.float64).reshape(-1, 3)
    cut = copy.copy(mesh)
    groups = []
    for group in mesh_groups(mesh):
        faces = np.asarray(group.faces).reshape(-1, 3, 2)
        centre = v[faces[:, :, 0].astype(np.int64)].mean(axis=1)
        theta = np.arctan2(centre[:, 1], np.hypot(centre[:, 0], centre[:, 2]) - 4)
        groups.append(VertexLightingGroup(lighting_material=group.lighting_material,
                                          faces=faces[np.abs(theta) > 0.6].astype("<u2")))
    cut.vertex_lighting_groups = groups
    return cut


def _surface(mesh) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(mesh.vertices, np.float64).reshape(-1, 3)
    return v, np.concatenate([np.asarray(g.faces, np.int64).reshape(-1, 3, 2)[:, :, 0] for g in mesh_groups(mesh)])


def _rim_distance(source, level) -> float:
    """The largest distance of a source rim vertex from the level."""
    _, point = np.unique(np.round(source[0], 6), axis=0, return_inverse=True)
    runs, _ = border_runs(point.reshape(-1)[source[1]])
    first = np.zeros(int(point.max()) + 1, np.int64)
    first[point.reshape(-1)] = np.arange(len(point))
    rim = np.unique(first[np.concatenate([np.asarray(r) for r in runs])])
    return float(closest_distances(source[0][rim], *level).max())


def test_a_level_keeps_its_open_rims_nearer_the_source_than_the_simplifier_alone(tmp_path, monkeypatch) -> None:
    mesh = _band_mesh(tmp_path)
    source = _surface(mesh)
    kept, error, _ = simplify_mesh(mesh, 300)
    share = borders_module.BORDER_SHARE
    monkeypatch.setattr(borders_module, "BORDER_SHARE", 0.0)
    loose, _, _ = simplify_mesh(mesh, 300)
    assert triangle_count(kept) <= 300 and triangle_count(loose) <= 300
    assert _rim_distance(source, _surface(kept)) < _rim_distance(source, _surface(loose))
    # the rims' vertices stay where the source has them, and none dropped lies farther from
    # the chord that replaces it than the share of the simplifier's error (the error of the
    # level made with the locks, no smaller than that of the one the tolerance was taken from)
    assert _rim_distance(source, _surface(kept)) <= share * error


def test_a_vertex_the_fit_carried_far_off_the_source_is_held_back() -> None:
    # a flat grid as the source; the level is the same grid, one vertex lifted far and the
    # rest a little
    n = 6
    x, y = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float), indexing="ij")
    flat = np.stack([x.reshape(-1), y.reshape(-1), np.zeros(n * n)], axis=1)
    at = (np.arange(n - 1)[:, None] * n + np.arange(n - 1)[None, :]).reshape(-1)
    triangles = np.concatenate([np.stack([at, at + n, at + 1], 1), np.stack([at + 1, at + n, at + n + 1], 1)])
    fitted = flat.copy()
    fitted[:, 2] = np.linspace(0.001, 0.01, n * n)
    fitted[14, 2] = 0.5
    held = held_near_source(fitted, triangles, TriangleIndex(flat, triangles), 0.9)
    most = np.quantile(fitted[:, 2], 0.9)
    assert held[14, 2] == pytest.approx(most)
    assert (held[:, 2] <= most + 1e-12).all()
    untouched = fitted[:, 2] <= most
    assert np.array_equal(held[untouched], fitted[untouched])
    assert np.array_equal(held_near_source(fitted, triangles, TriangleIndex(flat, triangles), 1.0), fitted)
