"""The model's parts (its game view's meshes, those drawn and moved alike welded into one)
and each part's share of a level's triangles: by area, with a floor for every part."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from ..format.model import Mesh, NodeType, Sod, VertexLightingGroup
from ..semantics.scene import game_view, mesh_groups, node_mesh, triangle_count, world_matrices
from .motion import motions
from .simplify import MESH_VERTICES, area

__all__ = ["FLOOR", "Part", "merge_meshes", "parts_of", "shares"]

FLOOR = 12
"""The fewest triangles a mesh of a level is given (or all it has, when it has fewer): a box."""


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



def shared_positions(parts: list[Part]) -> list[np.ndarray]:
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
