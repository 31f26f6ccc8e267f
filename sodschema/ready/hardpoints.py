"""Hardpoints from a stock ship (``sod ready --like STOCK.sod``): its hardpoints, damage points
and emitters on the new hull, and an ODF that includes the stock ship's.

Each node the stock ship has in those roles (:func:`~sodschema.semantics.scene.node_role`), and
each node its ODF names as a hardpoint (:data:`~sodschema.game.modcheck.HARDPOINT_KEYS`), is
copied with its name, role and the null nodes above it (``Hardpoints``, ``damage``): placed at
the same relative position in the new hull's bounds as it has in the stock hull's, then moved
to the nearest point of the new hull's surface, and turned by the rotation that takes the
stock surface's normal at the stock node to the new surface's normal there, so it faces the
surface as the stock one does. The hulls are the models' game views (most detailed level, no
overlays); containers that are no hardpoint themselves keep their bounds-mapped position.

The mod's ODF includes the stock one and sets only what differs: ``unitName`` (the mod's
name) and, where the stock chain sets ``baseName``, the model. :func:`builders` names the stock
ODFs whose ``buildItemN`` builds the stock ship, where a modder adds the new one.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from ..base.errors import SodError
from ..base.paths import PathLike
from ..base.words import count
from ..codec import load
from ..format.model import NodeType, Sod
from ..game.modcheck import HARDPOINT_KEYS, key_pattern
from ..game.odf import Odf, Places, odf_name, resolve
from ..semantics.nodenames import unique_names
from ..semantics.scene import Role, node_role, world_matrices
from .quality import nearest_on_surface, world_triangles

__all__ = ["Placed", "builders", "like_stock", "mod_odf", "stock_odf", "taken_nodes"]

TAKEN_ROLES = (Role.HARDPOINT, Role.DAMAGE_POINT, Role.EMITTER)
_HARDPOINT_PATTERNS = {k.lower() for k in HARDPOINT_KEYS}


@dataclass
class Placed:
    """What :func:`like_stock` made."""

    sod: Sod
    odf: str | None
    """The mod's ODF text, or ``None`` where no ODF of the stock ship was found."""
    builders: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    taken: list[str] = field(default_factory=list)
    """The names of the nodes taken from the stock ship, in its order."""


def stock_odf(places: Places, stock: str) -> Odf | None:
    """The ODF of the stock ship whose model is ``stock`` (a SOD file's stem): ``STOCK.odf``,
    else the first ODF whose ``baseName`` names it."""
    found = resolve(places, stock)
    if found is not None:
        return found
    for name in places.names():
        odf = resolve(places, name)
        base = odf.get("baseName") if odf is not None else None
        if base is not None and base.value.first.strip().lower().removesuffix(".sod") == stock.lower():
            return odf
    return None


def builders(places: Places, odf: str) -> list[str]:
    """The ODFs whose own ``buildItemN`` lines name ``odf`` (``fyard.odf`` builds ``fbattle``)."""
    target = odf_name(odf)
    out = []
    for name in places.names():
        file = places.read(name)
        if file is None:
            continue
        for setting in file.settings:
            if key_pattern(setting.key)[0] == "builditem#" and any(odf_name(w) == target
                                                                    for w in setting.value.words if w.strip()):
                out.append(file.source.name)
                break
    return out


def _named_hardpoints(odf: Odf | None) -> set[str]:
    if odf is None:
        return set()
    return {w.strip() for low, s in odf.values.items() if key_pattern(low)[0] in _HARDPOINT_PATTERNS
            for w in s.value.words if w.strip()}


def taken_nodes(stock: Sod, named: set[str] = frozenset()) -> list[int]:  # type: ignore[assignment]
    """Indexes of the stock nodes to copy: hardpoints, damage points, emitters and the nodes
    ``named`` (an ODF's hardpoints), with the nodes above them up to (not including) the
    root, in file order; meshes and sprites are never taken."""
    chosen: set[int] = set()
    for root in stock.tree():
        for _, t in root.walk():
            if t.node.node_type in (NodeType.MESH, NodeType.SPRITE):
                continue
            if node_role(t) in TAKEN_ROLES or t.node.name in named:
                above = t
                while above is not None and above.parent is not None:
                    chosen.add(above.index)
                    above = above.parent
    return sorted(chosen)


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation (3x3, for column vectors) taking unit vector ``a`` to ``b`` by the
    shortest turn; the identity where either is zero."""
    if not np.any(a) or not np.any(b):
        return np.eye(3)
    v, c = np.cross(a, b), float(np.dot(a, b))
    if c < -1 + 1e-9:  # opposite: half a turn about any axis square to a
        axis = np.cross(a, [1.0, 0, 0]) if abs(a[0]) < 0.9 else np.cross(a, [0, 1.0, 0])
        axis /= np.linalg.norm(axis)
        return 2 * np.outer(axis, axis) - np.eye(3)
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1 + c)


def _bounds(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = positions.min(axis=0), positions.max(axis=0)
    return lo, np.where(hi - lo > 0, hi - lo, 1.0)


def like_stock(sod: Sod, stock_path: PathLike, odf_places: Sequence[PathLike], name: str) -> Placed:
    """``sod`` with the stock ship's hardpoints, damage points and emitters (see the module
    docstring), and the mod's ODF ``name.odf`` including the stock ship's ODF when the
    ``odf_places`` have it.

    Raises:
        SodError: a stock file that does not read, or a hull (new or stock) without triangles.
    """
    stock = load(stock_path)
    stem = Path(stock_path).stem
    notes: list[str] = []
    places = Places(list(map(str, odf_places))) if odf_places else None
    odf = stock_odf(places, stem) if places is not None else None
    if places is not None and odf is None:
        notes.append(f"no ODF of {stem} in the --odf places: no ODF written")
    taken = taken_nodes(stock, _named_hardpoints(odf))
    new_hull, stock_hull = world_triangles(sod), world_triangles(stock)
    if not len(new_hull[1]) or not len(stock_hull[1]):
        raise SodError(f"{'the model' if not len(new_hull[1]) else stock_path} has no triangles to place hardpoints on")
    stock_world, new_world = world_matrices(stock), world_matrices(sod)
    lo_s, span_s = _bounds(stock_hull[0][np.unique(stock_hull[1])])
    lo_n, span_n = _bounds(new_hull[0][np.unique(new_hull[1])])
    points = np.array([stock_world[i][3, :3] for i in taken]) if taken else np.zeros((0, 3))
    mapped = lo_n + (points - lo_s) / span_s * span_n
    placed = {}
    if taken:
        _, stock_normals = nearest_on_surface(points, *stock_hull)
        on, new_normals = nearest_on_surface(mapped, *new_hull)
        tree = {t.index: t for r in stock.tree() for _, t in r.walk()}
        for k, i in enumerate(taken):
            rotation = stock_world[i][:3, :3]
            world = np.eye(4)
            if node_role(tree[i]) in TAKEN_ROLES or stock.nodes[i].name in _named_hardpoints(odf):
                turn = _rotation_between(stock_normals[k], new_normals[k])
                world[:3, :3] = rotation @ turn.T
                world[3, :3] = on[k]
            else:  # a container: its rotation, at its place in the bounds
                world[:3, :3] = rotation
                world[3, :3] = mapped[k]
            placed[i] = world
    out = _with_nodes(sod, stock, taken, placed, new_world, notes)
    text = mod_odf(odf, name) if odf is not None else None
    builds = builders(places, odf.source.name) if odf is not None and places is not None else []
    if odf is not None:
        notes.append(f"{name}.odf includes {odf.source.name}"
                     + (f"; built by {', '.join(builds)} (buildItemN): add {name} there" if builds else
                        "; no stock ODF builds it (buildItemN)"))
    notes.append(f"{count(len(taken), 'node')} taken from {stem}: "
                 f"{count(sum(1 for i in taken if node_role_of(stock, i) == Role.HARDPOINT), 'hardpoint')}, "
                 f"{count(sum(1 for i in taken if node_role_of(stock, i) == Role.DAMAGE_POINT), 'damage point')}, "
                 f"{count(sum(1 for i in taken if node_role_of(stock, i) == Role.EMITTER), 'emitter')}")
    return Placed(out, text, builds, notes, [stock.nodes[i].name for i in taken])


def node_role_of(sod: Sod, index: int) -> str:
    """The role of node ``index`` of ``sod``."""
    for root in sod.tree():
        for _, t in root.walk():
            if t.index == index:
                return node_role(t)
    return Role.NULL


def _with_nodes(sod: Sod, stock: Sod, taken: list[int], placed: dict[int, np.ndarray],
                new_world: list[np.ndarray], notes: list[str]) -> Sod:
    """``sod`` with the stock nodes ``taken`` below its root, at their ``placed`` world
    transforms; the model's own nodes of a taken name renamed (the stock names must stay)."""
    tree = sod.tree()
    if not tree:
        raise SodError("the model has no root node to hang the stock ship's hardpoints below", path="nodes")
    root = tree[0].node
    stock_names = [stock.nodes[i].name for i in taken]
    own = [n.name for n in sod.nodes]
    renamed = unique_names([*stock_names, *own])[len(stock_names):]
    changes = {old: new for old, new in zip(own, renamed) if old != new}
    nodes = []
    for node, new_name in zip(sod.nodes, renamed):
        node = copy.copy(node)
        node.name = new_name
        if node.parent in changes:
            node.parent = changes[node.parent]
        nodes.append(node)
    if changes:
        notes.append(f"{count(len(changes), 'node')} of the model renamed for the stock ship's names: "
                     + ", ".join(f"{a} -> {b}" for a, b in list(changes.items())[:6]))
    root_world = new_world[tree[0].index]
    worlds: dict[int, np.ndarray] = {}
    stock_tree = {t.index: t for r in stock.tree() for _, t in r.walk()}
    for i in taken:
        parent = stock_tree[i].parent
        parent_world = worlds.get(parent.index, root_world) if parent is not None else root_world
        world = placed[i]
        worlds[i] = world
        local = world @ np.linalg.inv(parent_world)
        node = copy.copy(stock.nodes[i])
        node.mesh = None
        node.parent = stock.nodes[parent.index].name if parent is not None and parent.index in placed else root.name
        node.local_transform = local[:, :3].astype(np.float32)
        nodes.append(node)
    out = copy.copy(sod)
    out.nodes = nodes
    if sod.animation_channels is not None:
        out.animation_channels = [copy.copy(c) for c in sod.animation_channels]
        for channel in out.animation_channels:
            channel.node = changes.get(channel.node, channel.node)
    return out


def mod_odf(stock: Odf, name: str) -> str:
    """The mod's ODF: the stock ship's included, ``unitName`` set to ``name``, and
    ``baseName`` where the stock chain sets one (so the model is ``name.sod``)."""
    lines = [f"// {name}.odf: {stock.source.name} with the model {name}.sod",
             f'#include "{stock.source.name}"', "", f'unitName = "{name}"']
    if stock.get("baseName") is not None:
        lines.append(f'baseName = "{name}"')
    return "\n".join(lines) + "\n"
