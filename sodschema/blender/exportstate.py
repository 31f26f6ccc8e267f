"""What every part of the export shares: the file the scene was imported from, and which of
the scene's objects stand for which of its nodes.

:class:`ExportState` reads the file's JSON form and its id from the scene (kept there by
:mod:`sodschema.blender.importer`) and holds what the run of :mod:`sodschema.blender.exporter`
decides once for all its parts: the objects matched to the file's nodes (:attr:`~ExportState.known`),
those written (:attr:`~ExportState.exported`), each one's node name, the version being written.
The parts (the transforms, the meshes and materials, the keyframes) read it; the meshes add
to it what is set once the model is whole (:attr:`~ExportState.late`, :attr:`~ExportState.wanted_textures`).
"""

from __future__ import annotations

import json
from typing import Any

from sodschema.derived.jsonform import from_json
from sodschema.format import versions
from sodschema.format.model import Mesh, Node, NodeType, Sod

__all__ = ["ExportState", "key", "kept", "listed", "at_least"]


class ExportState:
    """The scene's SOD state and the matching of its objects to the file's nodes."""

    def __init__(self, context: Any) -> None:
        self.context = context
        self.scene = context.scene
        self.notes: list[str] = []
        state = self.scene.sod
        self.stored: Sod | None = None
        if state.file_json:
            self.stored = from_json(json.loads(state.file_json))
        self.file_id = state.file_id if self.stored is not None else ""
        self.wanted_textures: dict[int, str] = {}
        """A new mesh (``id``) -> the texture it names, set once the model has fitted it to its version."""
        self.stored_names = [n.name for n in self.stored.nodes] if self.stored is not None else []
        """The file's node names (the export renames its nodes in place)."""
        self.known: dict[int, int] = {}
        """Object (:func:`key`) -> the index of the file's node it stands for."""
        self.exported: set[int] = set()
        """The objects written (:func:`key`)."""
        self.names: dict[int, str] = {}
        """Object (:func:`key`) -> its node's name."""
        self.version = ""
        """The version the nodes are made in (the file's, else the one written)."""
        self.late: list[tuple[int, str, Any, str]] = []
        """Mesh values the version made in lacks: (node index, field, value, object name), set
        after the conversion."""
        self.position = 0
        """The index of the node being made."""
        self.mesh_list: list[Mesh] | None = None
        """The file's mesh list (1.0), where nodes name their meshes."""

    def imported(self, thing: Any, size: int) -> bool:
        """Whether ``thing`` (an object or a material) was made by the import of this file, for
        a place in it below ``size``."""
        p = thing.sod
        return bool(self.file_id) and p.file_id == self.file_id and 0 <= p.index < size

    def kind(self, o: Any) -> int:
        """The node type: the panel's, else a mesh for a mesh object and a null for others."""
        p = o.sod
        if key(o) in self.known or p.node_type >= 0:
            return int(p.node_type)
        return int(NodeType.MESH) if o.type == "MESH" else int(NodeType.NULL)

    def carries_mesh(self, o: Any, stored_node: Node | None) -> bool:
        """Whether the node is written with a mesh from the object (whose vertices then take
        what its transform cannot hold)."""
        return o.type == "MESH" and (self.kind(o) == int(NodeType.MESH) or bool(stored_node is not None and stored_node.mesh_name))


# -------------------------------------------------------------------- helpers


def listed(names: list[str]) -> str:
    """Objects named in a message: ``object 'A'``, ``objects 'A', 'B'`` (five at most, and a count of the rest)."""
    shown = ", ".join(repr(n) for n in names[:5])
    more = len(names) - 5
    return f"objects {shown}" + (f" and {more} more" if more > 0 else "") if len(names) > 1 else f"object {shown}"


def kept(shown: str, stored: str) -> str:
    """The file's text where a Blender text property still shows it (Blender's strings end at
    a NUL, which SOD names may hold), else the property's: an edit."""
    return stored if shown == stored.split("\x00", 1)[0] else shown


def key(o: Any) -> int:
    """A Blender object's identity for the export's tables (its Python wrappers are made
    anew on each access, so ``id`` would not do)."""
    return int(o.as_pointer())


def at_least(version: str, other: str) -> bool:
    """Whether ``version`` is ``other`` or later."""
    return versions.TABLE.order(version) >= versions.TABLE.order(other)

