"""The Blender scene as a SOD model, fitted over the file it was imported from.

The scene keeps the JSON form of the file it came from (:mod:`sodschema.blender.importer`);
each object keeps its place in the node list and fingerprints of what the import put into
Blender. A piece whose fingerprint still matches is written with the file's exact values; a
piece that changed is written from Blender (an edit wins). Objects without a place (made in
Blender) become new nodes after the file's own, parents first; objects deleted in Blender
leave the file with their animation. The result is checked for what a SOD file cannot hold
(:class:`~sodschema.base.errors.SodError` naming the object) before anything is written.

This module is the run: the objects in their order, their names, each node, and what is set
after a version conversion. Its parts, each a module: :mod:`~sodschema.blender.exportstate`
(the file imported and the objects matched to its nodes, which every part reads),
:mod:`~sodschema.blender.exportpose` (the transforms, checked against what the import recorded),
:mod:`~sodschema.blender.exportmesh` (the meshes and lighting materials),
:mod:`~sodschema.blender.exportkeys` (the animation channels and keyframes) and
:mod:`~sodschema.blender.exportchecks` (what a SOD file cannot hold).
"""

from __future__ import annotations

from typing import Any

import bpy

from sodschema.base.errors import SodError
from sodschema.format.model import Mesh, Node, NodeType, Sod
from sodschema.format.versions import version_named
from sodschema.semantics.nodenames import NAME_LIMIT, unique_names
from sodschema.semantics.scene import game_view, node_mesh
from sodschema.semantics.versionconv import convert_version
from sodschema.blender.exportchecks import check, latin1
from sodschema.blender.exportkeys import Keyframes
from sodschema.blender.exportmesh import MaterialTable, Meshes, set_texture
from sodschema.blender.exportpose import Poses
from sodschema.blender.exportstate import ExportState, at_least, kept, key, listed
from sodschema.blender.fingerprint import keyed_curves

__all__ = ["scene_to_sod", "DEFAULT_VERSION"]

DEFAULT_VERSION = "1.8"
"""The version a scene that was not imported is written as, unless another is asked for."""


def scene_to_sod(context: Any, version: str | None = None) -> tuple[Sod, list[str]]:
    """The scene of ``context`` as a :class:`Sod` of ``version`` (default: the version it was
    imported from, else :data:`DEFAULT_VERSION`), and notes on what changed on the way (what a
    version conversion dropped, meshes not written).

    Raises:
        SodError: the scene cannot be a SOD file; the message names the object.
    """
    return _Export(context).run(version)


class _Export(ExportState):
    """One export: the run over the scene's objects, node by node, each part in its own class."""

    # ---------------------------------------------------------------- objects and their order

    def _objects(self) -> list[Any]:
        objs = [o for o in self.scene.objects if o.type in ("MESH", "EMPTY")]
        size = len(self.stored.nodes) if self.stored is not None else 0
        claimed: dict[int, Any] = {}
        for o in sorted(objs, key=lambda o: (o.name != o.sod.blender_name, o.name)):
            if self.imported(o, size) and o.sod.index not in claimed:
                claimed[o.sod.index] = o
        self.known = {key(o): i for i, o in claimed.items()}
        known = [claimed[i] for i in sorted(claimed)]
        fresh = [o for o in objs if key(o) not in self.known]
        if self.stored is not None:  # what a user adds to the ship, not what else the scene holds
            fresh, left = [o for o in fresh if self._belongs(o)], [o for o in fresh if not self._belongs(o)]
            if left:
                self.notes.append(f"{listed([o.name for o in left])} left out: neither in the collection "
                                  f"{self.scene.sod.collection!r} nor below an object of the file")
        fresh.sort(key=lambda o: (_depth(o), o.name))
        return known + fresh

    def _belongs(self, o: Any) -> bool:
        """Whether an object made in Blender is part of the imported ship: below one of its
        objects, or in its collection (or one inside it)."""
        top = bpy.data.collections.get(self.scene.sod.collection) if self.scene.sod.collection else None
        inside = {c.name for c in ([top, *top.children_recursive] if top is not None else [])}
        above = o.parent
        while above is not None:
            if key(above) in self.known:
                return True
            above = above.parent
        return any(c.name in inside for c in o.users_collection)

    def _name(self, o: Any) -> str:
        if key(o) in self.known and o.name == o.sod.blender_name:
            return kept(o.sod.name, self.stored_names[self.known[key(o)]])
        if key(o) not in self.known and o.sod.name and o.sod.blender_name == o.name:
            return o.sod.name
        return o.name

    # ---------------------------------------------------------------- the run

    def run(self, version: str | None) -> tuple[Sod, list[str]]:
        stored = self.stored
        target = version or (stored.version if stored is not None else DEFAULT_VERSION)
        version_named(target)  # an unknown version is a SodError here
        base = stored.version if stored is not None else (target if at_least(target, "1.4") else DEFAULT_VERSION)
        self.version = base
        self.context.view_layer.update()
        objects = self._objects()
        self.exported = {key(o) for o in objects}
        self.names = {key(o): self._name(o) for o in objects}
        self._unique_names(objects)
        self.poses = Poses(self)
        self.materials = MaterialTable(self, objects)
        self.meshes = Meshes(self, self.poses, self.materials)
        self.keys = Keyframes(self, self.poses)
        stored_meshes = list(stored.meshes) if stored is not None and stored.meshes is not None else None
        self.mesh_list = stored_meshes
        nodes: list[Node] = []
        for o in objects:
            self.position = len(nodes)
            nodes.append(self._node(o))
        if self.poses.scales_dropped:
            self.notes.append(f"{listed(self.poses.scales_dropped)}: a scale (the object's own or its parent's) not written: a "
                              "SOD node's matrix is a rotation and a position (the format's 3x3 part is orthogonal), a "
                              "scale goes into the vertices of the meshes at and below the node, and a node without a "
                              "mesh has none to take it; the positions of the nodes below it are written scaled")
        channels, references = self.keys.channels(objects)
        self._visibility(objects)
        fields: dict[str, Any] = {"version": base, "nodes": nodes,
                                  "lighting_materials": self.materials.records(),
                                  "animation_channels": channels, "animation_references": references}
        if stored is not None:
            fields.update(magic=stored.magic, legacy_table=stored.legacy_table, meshes=self.mesh_list)
        sod = Sod(**fields)
        for node in sod.nodes:  # a new mesh names its texture in the field its version has
            mesh = node.mesh
            if mesh is not None and id(mesh) in self.wanted_textures:
                set_texture(mesh, self.wanted_textures[id(mesh)])
        check(sod, objects)
        if target != base:
            sod, losses = convert_version(sod, target)
            self.notes += losses
        self._late(sod, objects)
        for node in sod.nodes:  # a 1.93 mesh has 1 or 2 texture entries; untextured is one with no name
            mesh = node_mesh(sod, node)
            if mesh is not None and mesh.textures is not None and not mesh.textures:
                set_texture(mesh, "")
        return sod, self.notes

    def _visibility(self, objects: list[Any]) -> None:
        """A note on objects of the file shown or hidden in Blender otherwise than the import
        showed them (the game's view): a SOD file holds no visibility."""
        if self.stored is None:
            return
        shown = set(game_view(self.stored))
        differ = [o.name for o in objects if key(o) in self.known and (self.known[key(o)] in shown) == _hidden(o)]
        if differ:
            self.notes.append(f"{listed(differ)} shown or hidden otherwise than the game shows them: a SOD file holds "
                              "no visibility (the game shows what its level-of-detail nodes choose); written as they are")

    def _unique_names(self, objects: list[Any]) -> None:
        """Names the user made unique among all (:func:`~sodschema.semantics.nodenames.unique_names`:
        Blender tells ``Hull`` from ``hull``, the game does not; the game's tools hold 29 bytes):
        of nodes made in Blender, and of the file's nodes renamed in Blender. The file's own
        names are kept as they are, repeated or not, and come first."""
        made = [o for o in objects if self._user_named(o)]
        if not made:
            return
        for o in made:
            latin1(self.names[key(o)], f"object {o.name!r}: its name")
        fixed = [self.names[key(o)] for o in objects if not self._user_named(o)]
        unique = unique_names(fixed + [self.names[key(o)] for o in made])[len(fixed):]
        changed = [(self.names[key(o)], name) for o, name in zip(made, unique) if name != self.names[key(o)]]
        for o, name in zip(made, unique):
            self.names[key(o)] = name
        if changed:
            shown = ", ".join(f"{a!r} as {b!r}" for a, b in changed[:5]) + (f" and {len(changed) - 5} more" if len(changed) > 5 else "")
            self.notes.append(f"{len(changed)} node name{'s' if len(changed) > 1 else ''} made unique (a name no other "
                              f"node has, at most {NAME_LIMIT} bytes): {shown}")

    def _user_named(self, o: Any) -> bool:
        """Whether the object's node name is the user's: a node made in Blender, or one of the
        file's renamed in Blender (its object or its panel's SOD name)."""
        i = self.known.get(key(o))
        return i is None or self.names[key(o)] != self.stored_names[i]

    def _late(self, sod: Sod, objects: list[Any]) -> None:
        """What the version of the file lacks but the written one may hold: keyframes and the
        panel's values of a file too old to hold them, set after the conversion, or a SodError."""
        for i, field, value, label in self.late:
            mesh = node_mesh(sod, sod.nodes[i])
            if mesh is None or getattr(mesh, field) is None:
                since = {"texture_material": "1.7", "cull_type": "1.4"}[field]
                raise SodError(f"object {label!r}: its {field.replace('_', ' ')} {value!r} cannot be written: SOD "
                               f"{sod.version} meshes have none ({since} and later have); export as {since} or "
                               "later, or clear it in the Storm3D SOD node panel")
            setattr(mesh, field, value)
        if self.keys.new_channels:
            if sod.animation_channels is None:
                keyed = [o.name for o in objects if keyed_curves(o)]
                raise SodError(f"{listed(keyed)}: keyframes cannot be written: SOD {sod.version} has no animation "
                               "channels (1.4 and later have); export as 1.4 or later, or delete the keyframes")
            sod.animation_channels = [*sod.animation_channels, *self.keys.new_channels]

    # ---------------------------------------------------------------- one node

    def _node(self, o: Any) -> Node:
        p = o.sod
        known = key(o) in self.known
        stored_node = self.stored.nodes[p.index] if known and self.stored is not None else None
        kind = self.kind(o)
        node = stored_node if stored_node is not None else Node(name=self.names[key(o)])
        name = self.names[key(o)]
        if node.name != name:
            node.name = name
        if int(node.node_type) != kind:
            node.node_type = _node_type(kind)
        parent = self._parent(o, stored_node)
        if node.parent != parent:
            node.parent = parent
        transform = self.poses.transform(o, stored_node)
        if transform is not None:
            node.local_transform = transform
        is_mesh = kind == int(NodeType.MESH) or bool(node.mesh_name)
        if o.type == "MESH" and is_mesh:
            mesh = self.meshes.mesh(o, node)
            if node.mesh_name and self.mesh_list is not None:
                where = next((k for k, m in enumerate(self.mesh_list) if m.name == node.mesh_name), None)
                if where is not None:
                    self.mesh_list[where] = mesh
            else:
                node.mesh = mesh
        else:
            self.poses.unscaled(o)
            if o.type == "MESH" and len(o.data.polygons):
                self.notes.append(f"object {o.name!r}: its mesh is not written, its node type is {kind}, not a mesh")
            if node.mesh is not None and kind != int(NodeType.MESH):
                node.mesh = None
            if kind == int(NodeType.MESH) and node.mesh is None and not node.mesh_name:
                node.mesh = Mesh()
        if kind == int(NodeType.EMITTER):
            emitter = kept(p.emitter, node.emitter or "")
            if node.emitter != emitter:
                node.emitter = emitter
        elif node.emitter is not None:
            node.emitter = None
        return node

    def _parent(self, o: Any, stored_node: Node | None) -> str:
        parent = o.parent if o.parent is not None and key(o.parent) in self.exported else None
        p = o.sod
        if stored_node is not None:
            if parent is None and p.parent_was == -1 and o.parent is None:
                return stored_node.parent
            if parent is not None and self.known.get(key(parent)) == p.parent_was >= 0:
                assert self.stored is not None
                if self.names[key(parent)] == self.stored_names[p.parent_was]:
                    return stored_node.parent
        return self.names[key(parent)] if parent is not None else ""


def _hidden(o: Any) -> bool:
    """Whether Blender hides the object: itself, or every collection it is in."""
    if o.hide_viewport or o.hide_get():
        return True
    return bool(o.users_collection) and all(c.hide_viewport for c in o.users_collection)


def _depth(o: Any) -> int:
    d = 0
    while o.parent is not None:
        o = o.parent
        d += 1
    return d


def _node_type(kind: int) -> Any:
    try:
        return NodeType(kind)
    except ValueError:
        return kind
