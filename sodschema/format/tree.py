"""The node hierarchy as a tree, derived from the flat node list.

On disk nodes are a counted list, each naming its parent. Real files are a depth-first
pre-order walk with one root, but a file may break that: several roots, a child before its
parent, a parent name that no node has, repeated names, even cycles. The list stays the
truth (it is what build writes); this module derives a tree from it that always exists and
always terminates.

How a parent name is resolved, since names are not unique: to the nearest node *before* the
child with that name; failing that, to the first node after it. A node whose parent is null
or names no node is a root (``orphan`` tells the second case). A link that would close a
cycle is cut, and the node becomes a root with ``cycle`` set.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Generic, Iterator, Protocol, Sequence, TypeVar

__all__ = ["Linked", "TreeNode", "node_tree", "cycles"]


class Linked(Protocol):
    """What the tree reads of a node: its name and its parent's name (``""`` for none). The
    model's ``Node`` is one; the tree needs nothing else of it, so it does not import it."""

    @property
    def name(self) -> str: ...

    @property
    def parent(self) -> str: ...


N = TypeVar("N", bound=Linked)


@dataclass(eq=False)
class TreeNode(Generic[N]):
    """One node in the tree view: the node, its place in the file, its parent and children."""

    node: N
    index: int
    """Position of the node in ``Sod.nodes`` (its order in the file)."""
    parent: TreeNode[N] | None = None
    children: list[TreeNode[N]] = field(default_factory=list)
    orphan: bool = False
    """The node names a parent that no node in the file has."""
    cycle: bool = False
    """The node's parent link was cut because it closed a cycle."""

    @property
    def name(self) -> str:
        return self.node.name

    def walk(self) -> Iterator[tuple[int, TreeNode[N]]]:
        """This node and all below it, depth first in file order, as ``(depth, tree_node)``."""
        stack: list[tuple[int, TreeNode[N]]] = [(0, self)]
        while stack:
            depth, current = stack.pop()
            yield depth, current
            stack.extend((depth + 1, child) for child in reversed(current.children))

    def __repr__(self) -> str:
        return f"TreeNode({self.index}: {self.node.name!r}, {len(self.children)} children)"


def node_tree(nodes: Sequence[N]) -> list[TreeNode[N]]:
    """The roots of the hierarchy of ``nodes``, in file order; each holds its children.

    Runs in time linear in the number of nodes whatever the file holds.
    """
    items = [TreeNode(node, i) for i, node in enumerate(nodes)]
    last_seen: dict[str, int] = {}
    first_seen: dict[str, int] = {}
    for i, node in enumerate(nodes):
        first_seen.setdefault(node.name, i)
    parent_of: list[int | None] = []
    for i, node in enumerate(nodes):
        target: int | None = None
        if node.parent != "":
            target = last_seen.get(node.parent)
            if target is None:
                target = first_seen.get(node.parent)
                if target is None or target == i:
                    items[i].orphan = target is None
                    target = None
        parent_of.append(target)
        last_seen[node.name] = i

    for at in cycles(parent_of.__getitem__, len(items)):  # cut each cycle where it is met
        parent_of[at] = None
        items[at].cycle = True

    roots: list[TreeNode[N]] = []
    for i, item in enumerate(items):
        p = parent_of[i]
        if p is None:
            roots.append(item)
        else:
            item.parent = items[p]
            items[p].children.append(item)
    return roots


def cycles(parent_of: Callable[[int], int | None], count: int) -> Iterator[int]:
    """The nodes (of ``0 .. count - 1``) where the parent links close a cycle: one per cycle.

    Follows the links up from each node not yet seen, marking the walk; meeting the current
    walk again is a cycle through that node. ``parent_of`` is asked again after each yield, so
    a caller that cuts the link it is given (as :func:`node_tree` does) breaks that cycle for
    the walks after. Linear in ``count``: each node is walked once.

    >>> list(cycles({0: 1, 1: 0, 2: None}.get, 3))
    [0]
    """
    state = [0] * count  # 0 unvisited, 1 on the current walk, 2 done
    for start in range(count):
        walk = []
        at: int | None = start
        while at is not None and state[at] == 0:
            state[at] = 1
            walk.append(at)
            at = parent_of(at)
        if at is not None and state[at] == 1:
            yield at
        for j in walk:
            state[j] = 2
