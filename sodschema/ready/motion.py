"""Animation channels carried to the level copies: a mesh node the levels replace by copies
``NAME_lodN`` below ``geometry/lodN`` gives each copy a channel that moves it as the node
moved, its own keys composed with the motion of the nodes between it and the root.

A channel's matrix keys are the node's local transform, key by key (the SOD format's
animation channels, section 7); a copy hangs below null nodes of no transform below the root,
so its local transform is the node's transform to the root's frame: at each key, the node's
key (or its rest transform) times each ancestor's key (or rest transform) up to the root.
Where that cannot be done exactly (ancestors animated with another key count or period, a
scale channel on an ancestor), the copy is not animated and :func:`copied_channels` says so.
"""

from __future__ import annotations

import numpy as np

from ..base.words import count
from ..format.model import AnimationChannel, ChannelType, Sod
from ..format.tree import TreeNode
from ..semantics.scene import channel_targets, matrix4, world_matrices

__all__ = ["copied_channels", "motions"]


def _channels_by_node(sod: Sod) -> dict[int, list[AnimationChannel]]:
    out: dict[int, list[AnimationChannel]] = {}
    for channel, target in zip(sod.animation_channels or [], channel_targets(sod)):
        if target is not None and len(channel.keys):
            out.setdefault(target, []).append(channel)
    return out


def _chain(index: int, tree: dict[int, TreeNode], root: int) -> list[int]:
    """``index`` and its ancestors below ``root`` (all of them when ``root`` is not above it)."""
    out: list[int] = []
    at: TreeNode | None = tree[index]
    while at is not None and at.index != root:
        out.append(at.index)
        at = at.parent
    return out


def motions(sod: Sod, indices: list[int], root: int) -> list[tuple]:
    """What moves each node of ``indices`` relative to node ``root``: the nodes of its chain
    below the root that have channels, with their keys. Nodes of equal motion move together;
    the parts of the levels merge only those (``parts_of``)."""
    channels = _channels_by_node(sod)
    if not channels:
        return [()] * len(indices)
    tree = {t.index: t for r in sod.tree() for _, t in r.walk()}
    return [tuple((i, tuple((int(c.channel_type), float(c.period), np.asarray(c.keys).tobytes())
                            for c in channels[i]))
                  for i in _chain(index, tree, root) if i in channels) for index in indices]


def copied_channels(sod: Sod, sources: list[int], copies: list[list[str]], root: int,
                    notes: list[str]) -> list[AnimationChannel]:
    """The channels of the copies: ``copies[k]`` are the names of the copies of node
    ``sources[k]`` (one per level), hung below nodes of no transform below node ``root``.
    Each copy moves relative to the root as its source did; a source whose motion cannot be
    carried is named in ``notes``."""
    channels = _channels_by_node(sod)
    if not channels:
        return []
    tree = {t.index: t for r in sod.tree() for _, t in r.walk()}
    world = world_matrices(sod)
    out: list[AnimationChannel] = []
    lost: list[str] = []
    for index, names in zip(sources, copies):
        chain = _chain(index, tree, root)
        moving = [i for i in chain if i in channels]
        if not moving:
            continue
        top = chain[-1] if chain else index
        after = np.eye(4) if tree[top].parent is not None else np.linalg.inv(world[root])
        carried = _composed(sod, chain, channels, after)
        if carried is None:
            lost.append(sod.nodes[index].name)
            continue
        for name in names:
            out.extend(AnimationChannel(node=name, period=c.period, channel_type=c.channel_type, keys=c.keys.copy())
                       for c in carried)
    if lost:
        notes.append(f"{count(len(lost), 'mesh node')} moved by channels the level copies cannot carry (its "
                     "ancestors animated with other keys, or by scale): the copies stand still: " + ", ".join(lost[:8])
                     + (" ..." if len(lost) > 8 else ""))
    return out


def _composed(sod: Sod, chain: list[int], channels: dict[int, list[AnimationChannel]],
              after: np.ndarray) -> list[AnimationChannel] | None:
    """The channels of a copy of ``chain[0]``: its matrix keys (or rest transform) times its
    ancestors' up the chain, key by key, times ``after`` (the way into the root's frame of a
    chain that does not end below the root), plus its own scale channels as they are; None when
    the chain's matrix channels differ in key count or period, or an ancestor scales."""
    own = channels.get(chain[0], [])
    matrices = {i: [c for c in channels.get(i, []) if int(c.channel_type) == ChannelType.MATRIX] for i in chain}
    if any(int(c.channel_type) != ChannelType.MATRIX for i in chain[1:] for c in channels.get(i, [])):
        return None
    if any(len(m) > 1 for m in matrices.values()):
        return None
    timed = [m[0] for m in matrices.values() if m]
    scales = [c for c in own if int(c.channel_type) != ChannelType.MATRIX]
    if not timed:
        return scales
    shape = {(len(c.keys), float(c.period)) for c in timed}
    if len(shape) > 1:
        return None
    (keys, period), = shape
    total = np.repeat(np.eye(4)[None], keys, axis=0)
    for i in chain:  # local of the node first, then each parent's: row vectors
        if matrices[i]:
            k = np.asarray(matrices[i][0].keys, np.float64).reshape(-1, 4, 3)
            step = np.repeat(np.eye(4)[None], keys, axis=0)
            step[:, :, :3] = k
        else:
            step = np.repeat(matrix4(sod.nodes[i].local_transform)[None], keys, axis=0)
        total = total @ step
    total = total @ after
    moved = AnimationChannel(node=sod.nodes[chain[0]].name, period=np.float32(period),
                             channel_type=ChannelType.MATRIX, keys=total[:, :, :3].astype("<f4"))
    return [moved, *scales]
