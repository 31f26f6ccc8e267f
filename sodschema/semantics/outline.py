"""A model's outline: its node tree walked depth first, each node with its role and what its
mesh holds (vertices, polygons, triangles, textures), and the textures of the whole model.

What ``sod info`` shows, worked out here, below the command, so that the command only words it::

    for entry in outline(sod):
        entry.depth, entry.tree_node.node.name, entry.role, entry.mesh_counts
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from ..format.model import Mesh, Sod
from ..format.tree import TreeNode
from .scene import mesh_counts, meshes, node_mesh, node_role, texture_names

__all__ = ["NodeOutline", "outline", "role_counts", "model_textures", "mesh_textures"]


@dataclass(frozen=True)
class NodeOutline:
    """One node of the outline."""

    depth: int
    """How far below its root (0 for a root)."""
    tree_node: TreeNode
    role: str
    """What the game's naming conventions make of it (:func:`~sodschema.semantics.scene.node_role`)."""
    mesh: Mesh | None
    """The mesh it shows, ``None`` for a node without one (or whose mesh the list lacks)."""
    mesh_counts: dict[str, int] | None = None
    """The mesh's vertices and triangles (:func:`~sodschema.semantics.scene.mesh_counts`)."""
    polygons: int | None = None
    """How many polygons the mesh has, where its version stores polygons; else ``None``."""
    textures: list[str] = field(default_factory=list)
    """The textures the mesh names, in the order of the bytes."""

    @property
    def mesh_missing(self) -> bool:
        """The node names a mesh the mesh list does not hold."""
        return self.mesh is None and bool(self.tree_node.node.mesh_name)


def mesh_textures(mesh: Mesh) -> list[str]:
    """The texture names a mesh names, in the order of the bytes (null names left out)."""
    return [name for _, name in texture_names(mesh)]


def outline(sod: Sod) -> list[NodeOutline]:
    """Every node of the tree, depth first from each root, with its role and mesh facts."""
    entries = []
    for root in sod.tree():
        for depth, tree_node in root.walk():
            mesh = node_mesh(sod, tree_node.node)
            if mesh is None:
                entries.append(NodeOutline(depth, tree_node, node_role(tree_node), None))
                continue
            entries.append(NodeOutline(
                depth, tree_node, node_role(tree_node), mesh, mesh_counts(mesh),
                len(mesh.polygons) if mesh.polygons is not None else None, mesh_textures(mesh)))
    return entries


def role_counts(entries: list[NodeOutline]) -> Counter[str]:
    """How many nodes of the outline have each role."""
    return Counter(entry.role for entry in entries)


def model_textures(sod: Sod) -> list[str]:
    """Every texture name the model's meshes name, once each, sorted."""
    return sorted({name for mesh in meshes(sod) for name in mesh_textures(mesh)})
