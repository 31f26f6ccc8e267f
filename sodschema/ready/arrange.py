"""The levels put into the model: below ``geometry/lod0 .. lodN`` under the root, as stock
files nest them, the parts' nodes left as null nodes where something hangs below them (or,
one level of a model without levels, each part's mesh replaced where it is); the animation
channels carried to the level copies (``ready/motion.py``)."""

from __future__ import annotations

import copy
from typing import Protocol, Sequence

import numpy as np

from ..base.errors import SodError
from ..base.words import count
from ..format.model import Mesh, Node, NodeType, Sod
from ..format.tree import TreeNode
from ..semantics.nodenames import unique_names
from ..semantics.scene import lod_levels, world_matrices
from .budgets import Part
from .motion import copied_channels

__all__: list[str] = []


class Level(Protocol):
    """What this module takes of a level made (``ready.levels.Level``): its number and its
    meshes, one per part."""

    number: int
    meshes: list[Mesh]


def _lod_subtrees(sod: Sod) -> set[int]:
    """Nodes of the model's own levels of detail: each ``lodN`` level node and what is below it."""
    tree = sod.tree()
    numbers = set(lod_levels(sod))
    out: set[int] = set()
    if not numbers:
        return out
    for root in tree:
        for _, t in root.walk():
            if t.index in out:
                continue
            if t.node.node_type == NodeType.NULL and any(t.node.name.lower() == f"lod{n}" for n in numbers):
                out.update(x.index for _, x in t.walk())
    return out


def _in_place(sod: Sod, parts: list[Part], level: Level) -> Sod:
    """The model with each part's mesh replaced by its simplified mesh, where it is (one level:
    as Armada II files, which mostly hold no levels of detail)."""
    out = copy.copy(sod)
    out.nodes = list(sod.nodes)
    tree = {t.index: t for r in sod.tree() for _, t in r.walk()}
    gone: set[int] = set()
    for part, mesh in zip(parts, level.meshes):
        node = copy.copy(sod.nodes[part.index])
        node.mesh = mesh
        out.nodes[part.index] = node
        for i in part.merged[1:]:  # its mesh is in the first node's now
            if tree[i].children:
                emptied = copy.copy(sod.nodes[i])
                emptied.node_type, emptied.mesh = NodeType.NULL, None
                out.nodes[i] = emptied
            else:
                gone.add(i)
    out.nodes = [n for i, n in enumerate(out.nodes) if i not in gone]
    names = {n.name for n in out.nodes}
    if sod.animation_channels is not None:
        out.animation_channels = [c for c in sod.animation_channels if c.node in names]
    return out


def arranged(sod: Sod, parts: list[Part], made: Sequence[Level], notes: list[str]) -> Sod:
    """The model with the parts' nodes replaced by the levels below ``geometry`` (one level
    where the model has none of its own: in place)."""
    if len(made) == 1 and not lod_levels(sod):
        return _in_place(sod, parts, made[0])
    tree = sod.tree()
    if not tree:
        raise SodError("the model has no root node to hang its levels of detail below", path="nodes")
    root = tree[0]
    dropped = _lod_subtrees(sod)
    shown = {i for p in parts for i in (p.merged or [p.index])}
    by_index: dict[int, TreeNode] = {t.index: t for r in tree for _, t in r.walk()}
    kept: list[Node] = []
    for i, node in enumerate(sod.nodes):
        if i in dropped:
            continue
        if i in shown:
            children = [c for c in by_index[i].children if c.index not in dropped]
            if not children and i != root.index:
                continue  # the level's copy replaces it
            node = copy.copy(node)
            node.node_type, node.mesh = NodeType.NULL, None  # the node stays for what hangs below it
        kept.append(node)
    lost = [sod.nodes[i].name for i in sorted(dropped) if sod.nodes[i].node_type not in (NodeType.NULL, NodeType.MESH)]
    if lost:
        notes.append(f"the model's own levels of detail replaced, with {count(len(lost), 'node')} below them: "
                     + ", ".join(lost[:6]))
    kept_names = [n.name for n in kept]
    wanted = ["geometry", *[f"lod{level.number}" for level in sorted(made, key=lambda lv: lv.number)]]
    copies = [f"{p.name}_lod{level.number}" for level in sorted(made, key=lambda lv: lv.number) for p in parts]
    names = unique_names([*kept_names, *wanted, *copies])[len(kept_names):]
    geometry, lod_names, copy_names = names[0], names[1:1 + len(made)], names[1 + len(made):]
    root_name = root.node.name
    world_root = world_matrices(sod)[root.index]
    inverse = np.linalg.inv(world_root)
    added: list[Node] = [Node(node_type=NodeType.NULL, name=geometry, parent=root_name,
                              local_transform=np.eye(4, 3, dtype=np.float32))]
    at = 0
    for level, lod_name in zip(sorted(made, key=lambda lv: lv.number), lod_names):
        added.append(Node(node_type=NodeType.NULL, name=lod_name, parent=geometry,
                          local_transform=np.eye(4, 3, dtype=np.float32)))
        for part, mesh in zip(parts, level.meshes):
            local = part.world @ inverse
            added.append(Node(node_type=NodeType.MESH, name=copy_names[at], parent=lod_name,
                              local_transform=local[:, :3].astype(np.float32), mesh=mesh))
            at += 1
    root_at = next(k for k, n in enumerate(kept) if n is sod.nodes[root.index] or n.name == root_name)
    nodes = kept[:root_at + 1] + added + kept[root_at + 1:]
    out = copy.copy(sod)
    out.nodes = nodes
    names_left = {n.name for n in nodes}
    if sod.animation_channels is not None:
        levels_of = sorted(made, key=lambda lv: lv.number)
        per_part = [[copy_names[k * len(parts) + j] for k in range(len(levels_of))] for j in range(len(parts))]
        out.animation_channels = [c for c in sod.animation_channels if c.node in names_left] + copied_channels(
            sod, [p.index for p in parts], per_part, root.index, notes)
    return out
