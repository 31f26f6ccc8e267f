"""What "the same model" means when a SOD file comes back through glTF tools.

A tool that rewrites a glTF (Blender, glTF-Transform) keeps the model but not its bytes: it
renumbers vertices, reorders triangles, re-splits meshes, recomputes transforms in float32.
:func:`differences` compares what a player sees and the game uses:

* the nodes: names, types and parents, one for one in order, and every parent before its
  children;
* every node's world position, within a tolerance that is a fraction of the model's size;
* the triangles of every mesh node as world-space corners (winding kept, starting corner
  free), matched within the same tolerance, so renumbered or re-ordered vertices and faces
  compare equal;
* the lighting materials the faces use (by name, with their values), each mesh's texture
  names and the version.

Everything here is computed from the two :class:`~sodschema.Sod` objects alone; nothing of
the glTF import is used.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np

from sodschema import Sod
from sodschema.semantics.scene import mesh_groups, node_mesh, world_matrices

SOD_FROM_BLENDER = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
"""Blender's axes (Z up, right-handed) to SOD's (Y up, left-handed), for column vectors:
the glTF exporter writes Blender ``(x, y, z)`` as glTF ``(x, z, -y)``, and SOD mirrors glTF's X."""


def blender_to_sod(point) -> np.ndarray:
    return SOD_FROM_BLENDER @ np.asarray(point, dtype=np.float64)


@dataclass
class Summary:
    """A model reduced to what :func:`differences` compares."""

    version: str
    nodes: list[tuple[str, int, str]]
    """(name, node type, parent name) per node, in file order."""
    parents: list[int | None]
    """Index of each node's parent in the tree view, or ``None`` for a root."""
    positions: np.ndarray
    """``(n, 3)`` world position of each node."""
    triangles: list[np.ndarray]
    """Per node, ``(m, 3, 3)`` world-space corners of its faces (empty for non-mesh nodes)."""
    textures: list[tuple[str, ...] | None]
    """Per node, the texture names of its mesh (diffuse first), ``None`` without a mesh."""
    materials: dict[str, tuple[float, ...]]
    """Lighting materials the faces use: name -> ambient, diffuse, specular, power, model."""
    size: float
    """Diagonal of the world bounds of the node positions and the used vertices (at least 1e-6)."""
    bounds: tuple[np.ndarray, np.ndarray] | None = None
    """World bounds of the used vertices."""
    face_materials: list[list[str]] = field(default_factory=list)
    """Per node, the lighting material of each face (in the order of ``triangles``)."""
    one_face_per_corner_set: list[np.ndarray] = field(default_factory=list)
    """Per node, the indices of the faces whose three corners (vertex and texture coordinate
    index, in one vertex-lighting group) are those of an earlier face, in either winding: a
    mesh with one face per vertex set (Blender's) keeps only the first of them."""


def _textures(mesh) -> tuple[str, ...]:
    if mesh.textures is not None:
        return tuple(t.name for t in mesh.textures)
    return (mesh.texture or "",)


def summarise(sod: Sod) -> Summary:
    world = world_matrices(sod)
    parents: list[int | None] = [None] * len(sod.nodes)
    for root in sod.tree():
        for _, t in root.walk():
            parents[t.index] = None if t.parent is None else t.parent.index
    positions = np.array([w[3, :3] for w in world]).reshape(-1, 3)
    triangles, textures, face_materials, repeated = [], [], [], []
    used: set[str] = set()
    for node, w in zip(sod.nodes, world):
        mesh = node_mesh(sod, node)  # its own, or the one of the 1.0 mesh list it names
        if mesh is None:
            triangles.append(np.zeros((0, 3, 3)))
            textures.append(None)
            face_materials.append([])
            repeated.append(np.zeros(0, dtype=np.int64))
            continue
        textures.append(_textures(mesh))
        vertices = np.asarray(mesh.vertices, dtype=np.float64).reshape(-1, 3)
        corners, names, seen, again = [], [], set(), []
        for g, group in enumerate(mesh_groups(mesh)):  # 1.2 and 1.0 polygons as their fans
            faces = np.asarray(group.faces, dtype=np.int64).reshape(-1, 3, 2)
            if len(mesh.texcoords) == 0:
                faces[:, :, 1] = 0
            for k, face in enumerate(faces.tolist()):
                key = (g, frozenset(map(tuple, face)))
                if key in seen:
                    again.append(len(names) + k)
                seen.add(key)
            index = faces[:, :, 0]
            if len(index):
                local = vertices[index]
                corners.append(local @ w[:3, :3] + w[3, :3])
                names.extend([group.lighting_material] * len(index))
                used.add(group.lighting_material)
        triangles.append(np.concatenate(corners) if corners else np.zeros((0, 3, 3)))
        face_materials.append(names)
        repeated.append(np.array(again, dtype=np.int64))
    materials = {}
    for lm in sod.lighting_materials:
        if lm.name in used and lm.name not in materials:
            materials[lm.name] = (*map(float, lm.ambient), *map(float, lm.diffuse), *map(float, lm.specular),
                                  float(lm.specular_power), float(int(lm.lighting_model)))  # as stored
    points = [positions] + [t.reshape(-1, 3) for t in triangles if len(t)]
    everything = np.concatenate(points) if points else np.zeros((0, 3))
    size = float(np.linalg.norm(everything.max(axis=0) - everything.min(axis=0))) if len(everything) else 0.0
    vertex_points = [t.reshape(-1, 3) for t in triangles if len(t)]
    bounds = None
    if vertex_points:
        v = np.concatenate(vertex_points)
        bounds = (v.min(axis=0), v.max(axis=0))
    nodes = [(n.name, int(n.node_type), n.parent) for n in sod.nodes]
    return Summary(sod.version, nodes, parents, positions, triangles, textures, materials,
                   max(size, 1e-6), bounds, face_materials, repeated)


def _rotations(t: np.ndarray) -> np.ndarray:
    """``(m, 3, 3, 3)``: each triangle with each of its corners first, winding kept."""
    return np.stack([t, t[:, [1, 2, 0]], t[:, [2, 0, 1]]], axis=1)


def match_triangles(a: np.ndarray, b: np.ndarray, tolerance: float) -> tuple[list[int], list[int]]:
    """Pair the triangles of ``a`` with those of ``b`` (corners within ``tolerance``, winding
    kept, any starting corner); returns the unpaired indices of ``a`` and of ``b``.

    Candidates are found through a grid of the centroids (cells of 4 x tolerance, the 27
    around each), so the cost is linear in the triangles. Each triangle takes its closest free
    candidate, the near-exact pairs first (a thin triangle may lie within the tolerance of its
    neighbour), then the rest.
    """
    cell = 4.0 * tolerance
    grid: dict[tuple[int, int, int], list[int]] = defaultdict(list)
    for j, key in enumerate(map(tuple, np.floor(b.mean(axis=1) / cell).astype(np.int64))):
        grid[key].append(j)
    rotations_b = _rotations(b)
    keys_a = list(map(tuple, np.floor(a.mean(axis=1) / cell).astype(np.int64)))
    taken = np.zeros(len(b), dtype=bool)
    paired = np.zeros(len(a), dtype=bool)
    offsets = [(x, y, z) for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1)]
    for limit in (tolerance * 1e-3, tolerance):
        for i, key in enumerate(keys_a):
            if paired[i]:
                continue
            best, best_distance = -1, limit
            for dx, dy, dz in offsets:
                for j in grid.get((key[0] + dx, key[1] + dy, key[2] + dz), ()):
                    if not taken[j]:
                        distance = np.abs(rotations_b[j] - a[i]).max(axis=(1, 2)).min()
                        if distance <= best_distance:
                            best, best_distance = j, distance
            if best >= 0:
                taken[best] = paired[i] = True
    return [int(i) for i in np.flatnonzero(~paired)], [int(j) for j in np.flatnonzero(~taken)]


def differences(expected: Sod | Summary, got: Sod | Summary, *, tolerance: float = 1e-4,
                one_face_per_vertex_set: bool = False, materials_within: float = 1e-6,
                compare_materials: bool = True, by_material: bool = True, types: bool = True) -> list[str]:
    """What differs between two models, one line each (empty: the same model).

    ``tolerance`` is a fraction of the expected model's size. ``one_face_per_vertex_set``
    leaves out of the expected triangles each face on the same three corners as an earlier
    face of its group (:attr:`Summary.one_face_per_corner_set`). ``by_material=False`` matches
    triangles whatever lighting material they have; ``types=False`` compares node names, not
    node types.
    """
    a = expected if isinstance(expected, Summary) else summarise(expected)
    b = got if isinstance(got, Summary) else summarise(got)
    tol = tolerance * a.size
    out: list[str] = []
    if a.version != b.version:
        out.append(f"version {b.version!r}, expected {a.version!r}")
    width = 2 if types else 1
    if [n[:width] for n in a.nodes] != [n[:width] for n in b.nodes]:
        at = next((i for i, (x, y) in enumerate(zip(a.nodes, b.nodes)) if x[:width] != y[:width]),
                  min(len(a.nodes), len(b.nodes)))
        out.append(f"{len(b.nodes)} nodes, expected {len(a.nodes)}; the first difference at nodes[{at}]: "
                   f"{b.nodes[at:at + 4]}, expected {a.nodes[at:at + 4]}")
        return out  # nothing below can be compared node by node
    for i, (na, nb) in enumerate(zip(a.nodes, b.nodes)):
        if na[2] != nb[2]:
            out.append(f"nodes[{i}] {na[0]!r}: parent {nb[2]!r}, expected {na[2]!r}")
    for i, p in enumerate(b.parents):
        if p is not None and p >= i:
            out.append(f"nodes[{i}] {b.nodes[i][0]!r}: its parent nodes[{p}] comes after it")
    far = np.linalg.norm(a.positions - b.positions, axis=1)
    for i in np.flatnonzero(far > tol):
        out.append(f"nodes[{i}] {a.nodes[i][0]!r}: world position {b.positions[i].tolist()} is {far[i]:.3g} "
                   f"from {a.positions[i].tolist()} (tolerance {tol:.3g})")
    for i, (ta, tb) in enumerate(zip(a.triangles, b.triangles)):
        if one_face_per_vertex_set and len(ta):
            ta = np.delete(ta, a.one_face_per_corner_set[i], axis=0)
        if len(ta) == 0 and len(tb) == 0:
            continue
        ma, mb = np.array(a.face_materials[i], dtype=object), np.array(b.face_materials[i], dtype=object)
        if not by_material:
            ma, mb = np.full(len(ma), "", dtype=object), np.full(len(mb), "", dtype=object)
        if one_face_per_vertex_set and len(a.triangles[i]):
            ma = np.delete(ma, a.one_face_per_corner_set[i])
        missing = extra = 0
        for name in sorted(set(ma.tolist()) | set(mb.tolist())):
            lost, added = match_triangles(ta[ma == name], tb[mb == name], tol)
            missing, extra = missing + len(lost), extra + len(added)
        if missing or extra:
            out.append(f"nodes[{i}] {a.nodes[i][0]!r}: {missing} of {len(ta)} triangles missing, "
                       f"{extra} of {len(tb)} not in the original (triangles compared per lighting material)")
    if a.textures != b.textures:
        for i, (xa, xb) in enumerate(zip(a.textures, b.textures)):
            if xa != xb:
                out.append(f"nodes[{i}] {a.nodes[i][0]!r}: textures {xb}, expected {xa}")
    if compare_materials:
        if sorted(a.materials) != sorted(b.materials):
            out.append(f"lighting materials used: {sorted(b.materials)}, expected {sorted(a.materials)}")
        for name in sorted(set(a.materials) & set(b.materials)):
            va, vb = a.materials[name], b.materials[name]
            if any(not (math.isclose(x, y, rel_tol=materials_within, abs_tol=materials_within)
                        or (math.isnan(x) and math.isnan(y))) for x, y in zip(va, vb)):
                out.append(f"lighting material {name!r}: {vb}, expected {va}")
    return out
