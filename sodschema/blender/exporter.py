"""The Blender scene as a SOD model, fitted over the file it was imported from.

The scene keeps the JSON form of the file it came from (:mod:`sodschema.blender.importer`);
each object keeps its place in the node list and fingerprints of what the import put into
Blender. A piece whose fingerprint still matches is written with the file's exact values; a
piece that changed is written from Blender (an edit wins). Objects without a place (made in
Blender) become new nodes after the file's own, parents first; objects deleted in Blender
leave the file with their animation. The result is checked for what a SOD file cannot hold
(:class:`~sodschema.base.errors.SodError` naming the object) before anything is written.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import bpy
import numpy as np
from mathutils import Euler, Matrix, Quaternion, Vector

from sodschema.base.errors import SodError
from sodschema.derived.jsonform import from_json
from sodschema.format.model import (
    DEFAULT,
    AnimationChannel,
    ChannelType,
    LightingMaterial,
    Mesh,
    Node,
    NodeType,
    Polygon,
    Sod,
    Texture,
    VertexLightingGroup,
)
from sodschema.format import versions
from sodschema.format.schema import MAX_COUNT
from sodschema.format.versions import version_named
from sodschema.semantics.nodenames import NAME_LIMIT, unique_names
from sodschema.semantics.scene import diffuse_texture, game_view, node_mesh
from sodschema.semantics.versionconv import convert_version
from sodschema.blender.fingerprint import (
    POSE,
    TEXCOORD_ATTRIBUTE,
    action_print,
    base_colour,
    basis_print,
    keyed_curves,
    material_print,
    mesh_arrays,
    mesh_print,
    pose_record,
)
from sodschema.blender.frame import blender_matrix, key_values, to_blender_uv, to_sod_matrix, to_sod_points, to_sod_uv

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


class _Export:
    def __init__(self, context: Any) -> None:
        self.context = context
        self.scene = context.scene
        self.notes: list[str] = []
        state = self.scene.sod
        self.stored: Sod | None = None
        if state.file_json:
            self.stored = from_json(json.loads(state.file_json))
        self.file_id = state.file_id if self.stored is not None else ""
        self._transforms: dict[int, np.ndarray | None] = {}
        self._rests: dict[int, np.ndarray] = {}
        self.wanted_textures: dict[int, str] = {}
        self.stored_names = [n.name for n in self.stored.nodes] if self.stored is not None else []
        """The file's node names (the export renames its nodes in place)."""

    # ---------------------------------------------------------------- objects and their order

    def _known(self, thing: Any, size: int) -> bool:
        p = thing.sod
        return bool(self.file_id) and p.file_id == self.file_id and 0 <= p.index < size

    def _objects(self) -> list[Any]:
        objs = [o for o in self.scene.objects if o.type in ("MESH", "EMPTY")]
        size = len(self.stored.nodes) if self.stored is not None else 0
        claimed: dict[int, Any] = {}
        for o in sorted(objs, key=lambda o: (o.name != o.sod.blender_name, o.name)):
            if self._known(o, size) and o.sod.index not in claimed:
                claimed[o.sod.index] = o
        self.known = {_key(o): i for i, o in claimed.items()}
        known = [claimed[i] for i in sorted(claimed)]
        fresh = [o for o in objs if _key(o) not in self.known]
        if self.stored is not None:  # what a user adds to the ship, not what else the scene holds
            fresh, left = [o for o in fresh if self._belongs(o)], [o for o in fresh if not self._belongs(o)]
            if left:
                self.notes.append(f"{_listed([o.name for o in left])} left out: neither in the collection "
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
            if _key(above) in self.known:
                return True
            above = above.parent
        return any(c.name in inside for c in o.users_collection)

    def _name(self, o: Any) -> str:
        if _key(o) in self.known and o.name == o.sod.blender_name:
            return _kept(o.sod.name, self.stored_names[self.known[_key(o)]])
        if _key(o) not in self.known and o.sod.name and o.sod.blender_name == o.name:
            return o.sod.name
        return o.name

    # ---------------------------------------------------------------- the run

    def run(self, version: str | None) -> tuple[Sod, list[str]]:
        stored = self.stored
        target = version or (stored.version if stored is not None else DEFAULT_VERSION)
        version_named(target)  # an unknown version is a SodError here
        base = stored.version if stored is not None else (target if _at_least(target, "1.4") else DEFAULT_VERSION)
        self.version = base
        self.context.view_layer.update()
        objects = self._objects()
        self.exported = {_key(o) for o in objects}
        self.names = {_key(o): self._name(o) for o in objects}
        self._unique_names(objects)
        self.late: list[tuple[int, str, Any, str]] = []
        self.world: dict[int, np.ndarray] = {}
        self.exact: dict[int, bool] = {}
        self.materials = _MaterialTable(self, objects)
        self.scales_dropped: list[str] = []
        stored_meshes = list(stored.meshes) if stored is not None and stored.meshes is not None else None
        self.mesh_list = stored_meshes
        nodes: list[Node] = []
        for o in objects:
            self.position = len(nodes)
            nodes.append(self._node(o))
        if self.scales_dropped:
            self.notes.append(f"{_listed(self.scales_dropped)}: a scale (the object's own or its parent's) not written: a "
                              "SOD node's matrix is a rotation and a position (the format's 3x3 part is orthogonal), a "
                              "scale goes into the vertices of the meshes at and below the node, and a node without a "
                              "mesh has none to take it; the positions of the nodes below it are written scaled")
        channels, references = self._animation(objects)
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
                _set_texture(mesh, self.wanted_textures[id(mesh)])
        _check(sod, objects)
        if target != base:
            sod, losses = convert_version(sod, target)
            self.notes += losses
        self._late(sod, objects)
        for node in sod.nodes:  # a 1.93 mesh has 1 or 2 texture entries; untextured is one with no name
            mesh = node_mesh(sod, node)
            if mesh is not None and mesh.textures is not None and not mesh.textures:
                _set_texture(mesh, "")
        return sod, self.notes

    def _visibility(self, objects: list[Any]) -> None:
        """A note on objects of the file shown or hidden in Blender otherwise than the import
        showed them (the game's view): a SOD file holds no visibility."""
        if self.stored is None:
            return
        shown = set(game_view(self.stored))
        differ = [o.name for o in objects if _key(o) in self.known and (self.known[_key(o)] in shown) == _hidden(o)]
        if differ:
            self.notes.append(f"{_listed(differ)} shown or hidden otherwise than the game shows them: a SOD file holds "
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
            _latin1(self.names[_key(o)], f"object {o.name!r}: its name")
        fixed = [self.names[_key(o)] for o in objects if not self._user_named(o)]
        unique = unique_names(fixed + [self.names[_key(o)] for o in made])[len(fixed):]
        changed = [(self.names[_key(o)], name) for o, name in zip(made, unique) if name != self.names[_key(o)]]
        for o, name in zip(made, unique):
            self.names[_key(o)] = name
        if changed:
            shown = ", ".join(f"{a!r} as {b!r}" for a, b in changed[:5]) + (f" and {len(changed) - 5} more" if len(changed) > 5 else "")
            self.notes.append(f"{len(changed)} node name{'s' if len(changed) > 1 else ''} made unique (a name no other "
                              f"node has, at most {NAME_LIMIT} bytes): {shown}")

    def _user_named(self, o: Any) -> bool:
        """Whether the object's node name is the user's: a node made in Blender, or one of the
        file's renamed in Blender (its object or its panel's SOD name)."""
        i = self.known.get(_key(o))
        return i is None or self.names[_key(o)] != self.stored_names[i]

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
        if self.new_channels:
            if sod.animation_channels is None:
                keyed = [o.name for o in objects if keyed_curves(o)]
                raise SodError(f"{_listed(keyed)}: keyframes cannot be written: SOD {sod.version} has no animation "
                               "channels (1.4 and later have); export as 1.4 or later, or delete the keyframes")
            sod.animation_channels = [*sod.animation_channels, *self.new_channels]

    # ---------------------------------------------------------------- one node

    def _node(self, o: Any) -> Node:
        p = o.sod
        known = _key(o) in self.known
        stored_node = self.stored.nodes[p.index] if known and self.stored is not None else None
        kind = self._kind(o)
        node = stored_node if stored_node is not None else Node(name=self.names[_key(o)])
        name = self.names[_key(o)]
        if node.name != name:
            node.name = name
        if int(node.node_type) != kind:
            node.node_type = _node_type(kind)
        parent = self._parent(o, stored_node)
        if node.parent != parent:
            node.parent = parent
        transform = self._transform(o, stored_node)
        if transform is not None:
            node.local_transform = transform
        is_mesh = kind == int(NodeType.MESH) or bool(node.mesh_name)
        if o.type == "MESH" and is_mesh:
            mesh = self._mesh(o, node)
            if node.mesh_name and self.mesh_list is not None:
                where = next((k for k, m in enumerate(self.mesh_list) if m.name == node.mesh_name), None)
                if where is not None:
                    self.mesh_list[where] = mesh
            else:
                node.mesh = mesh
        else:
            self._unscaled(o)
            if o.type == "MESH" and len(o.data.polygons):
                self.notes.append(f"object {o.name!r}: its mesh is not written, its node type is {kind}, not a mesh")
            if node.mesh is not None and kind != int(NodeType.MESH):
                node.mesh = None
            if kind == int(NodeType.MESH) and node.mesh is None and not node.mesh_name:
                node.mesh = Mesh()
        if kind == int(NodeType.EMITTER):
            emitter = _kept(p.emitter, node.emitter or "")
            if node.emitter != emitter:
                node.emitter = emitter
        elif node.emitter is not None:
            node.emitter = None
        return node

    def _kind(self, o: Any) -> int:
        """The node type: the panel's, else a mesh for a mesh object and a null for others."""
        p = o.sod
        if _key(o) in self.known or p.node_type >= 0:
            return int(p.node_type)
        return int(NodeType.MESH) if o.type == "MESH" else int(NodeType.NULL)

    def _carries_mesh(self, o: Any, stored_node: Node | None) -> bool:
        """Whether the node is written with a mesh from the object (whose vertices then take
        what its transform cannot hold)."""
        return o.type == "MESH" and (self._kind(o) == int(NodeType.MESH) or bool(stored_node is not None and stored_node.mesh_name))

    def _unscaled(self, o: Any) -> None:
        """Record an object without a mesh whose world in Blender holds a scale or shear its
        node's matrix does not: the format's matrix is a rotation and a position, and a writer
        puts a scale into vertices, of which this node has none."""
        if self.exact.get(_key(o), False):
            return
        residual = _inverse(self.world[_key(o)]) @ self._rest_world(o)
        if not np.allclose(residual[:3, :3], np.eye(3), atol=1e-5):
            self.scales_dropped.append(o.name)

    def _parent(self, o: Any, stored_node: Node | None) -> str:
        parent = o.parent if o.parent is not None and _key(o.parent) in self.exported else None
        p = o.sod
        if stored_node is not None:
            if parent is None and p.parent_was == -1 and o.parent is None:
                return stored_node.parent
            if parent is not None and self.known.get(_key(parent)) == p.parent_was >= 0:
                assert self.stored is not None
                if self.names[_key(parent)] == self.stored_names[p.parent_was]:
                    return stored_node.parent
        return self.names[_key(parent)] if parent is not None else ""

    def _parent_world(self, o: Any) -> np.ndarray:
        parent = o.parent if o.parent is not None and _key(o.parent) in self.exported else None
        if parent is None:
            return np.eye(4)
        if _key(parent) not in self.world:
            self._transform(parent, self.stored.nodes[parent.sod.index] if _key(parent) in self.known and self.stored else None)
        return self.world[_key(parent)]

    def _transform(self, o: Any, stored_node: Node | None) -> np.ndarray | None:
        """The node's local transform where Blender's differs from the file's (else ``None``);
        records the node's world in Blender's frame."""
        if _key(o) in self.world:
            return self._transforms.get(_key(o))
        parent_world = self._parent_world(o)
        parent = o.parent if o.parent is not None and _key(o.parent) in self.exported else None
        parent_exact = parent is None or self.exact.get(_key(parent), False)
        p = o.sod
        same_parent = stored_node is not None and (
            (parent is None and p.parent_was == -1) or (parent is not None and self.known.get(_key(parent)) == p.parent_was))
        untouched = stored_node is not None and same_parent and self._pose_kept(o)
        if untouched and not parent_exact and not self._carries_mesh(o, stored_node):
            # the parent changed: a node without a mesh (no vertices to take what a scale of the
            # parent does to it) keeps the file's matrix only while Blender's world is the file's
            assert stored_node is not None
            world = parent_world @ blender_matrix(stored_node.local_transform)
            rest = self._rest_world(o)
            untouched = bool(np.allclose(world, rest, atol=1e-6 * max(1.0, float(np.abs(rest[:3, 3]).max()))))
        result = None
        if untouched:
            assert stored_node is not None
            local = blender_matrix(stored_node.local_transform)
            self.exact[_key(o)] = parent_exact
        else:
            blender = self._rest_world(o)
            local = np.linalg.inv(parent_world) @ _rigid(blender)
            if stored_node is not None:
                # a scale, shear or mirror of the file's matrix stays in it (it is the file's); a
                # change of it goes into the vertices, as a scale made in Blender does
                file_local = blender_matrix(stored_node.local_transform)
                kept = _inverse(_rigid(file_local)) @ file_local
                if not np.allclose(kept, np.eye(4), atol=1e-6):
                    full = _inverse(parent_world) @ blender
                    rigid = _rigid(full)
                    local = full if np.allclose(_inverse(rigid) @ full, kept, atol=1e-5) else rigid @ kept
            rows = to_sod_matrix(local).astype("<f4")
            if stored_node is not None:
                # a row the edit left as it was (a move leaves the rotation) keeps the file's bits
                old = np.asarray(stored_node.local_transform, dtype="<f4")
                for r in range(4):
                    near = np.abs(rows[r].astype(np.float64) - old[r, :3]) <= 1e-6 * max(1.0, float(np.abs(old[r, :3]).max()))
                    if np.all(near):
                        rows[r] = old[r, :3]
                if old.size == 16:
                    full = old.copy()
                    full[:, :3] = rows
                    rows = full
            result = rows
            self.exact[_key(o)] = False
        self.world[_key(o)] = parent_world @ local
        self._transforms[_key(o)] = result
        return result

    def _pose_kept(self, o: Any) -> bool:
        """Whether the object's transform is as the import made it: every property it is made of
        (:data:`~sodschema.blender.fingerprint.POSE`) holds the import's value, or is driven by
        keyframes (then the animation channel holds it). An empty action drives nothing, so it
        proves nothing; a keyed property that holds neither the import's value nor its keyframes'
        was changed without a key, which the file cannot hold (its channel would undo it)."""
        p = o.sod
        if not p.pose:  # kept by an older add-on: the whole basis as the import made it
            return basis_print(o) == p.basis_print or bool(keyed_curves(o)) and action_print(o) == p.action_print
        was = json.loads(p.pose)
        now = pose_record(o)
        if any(now[k] != was[k] for k in ("rotation_mode", "parent_type", "parent_inverse")):
            return False
        keyed = keyed_curves(o)
        frame = float(self.scene.frame_current)
        kept = True
        for path, size in POSE:
            for axis in range(size):
                value, old = now["values"][path][axis], was["values"][path][axis]
                if value == old:
                    continue
                fc = keyed.get((path, axis))
                if fc is None:
                    kept = False
                    continue
                given = float(fc.evaluate(frame))
                if abs(given - value) > 1e-5 * max(1.0, abs(given)) and action_print(o) == p.action_print:
                    raise SodError(f"object {o.name!r}: its {path}[{axis}] is {value:g} at frame {frame:g}, not "
                                   f"{given:g} as its keyframes give: a change to an animated property without a "
                                   "keyframe cannot be written (the node's animation channel sets it); insert a "
                                   "keyframe or undo the change")
        return kept

    def _rest_world(self, o: Any) -> np.ndarray:
        """The object's world matrix with its keyframed properties (and its parents') at the
        values the import gave them: the node's transform is its rest, the animation channel
        holds the animation. Without keyframes, Blender's world matrix."""
        if _key(o) not in self._rests:
            keyed = keyed_curves(o)
            values = None
            if keyed and o.sod.pose:
                was = json.loads(o.sod.pose)["values"]
                now = pose_record(o)["values"]
                values = {path: [was[path][a] if (path, a) in keyed else now[path][a] for a in range(size)]
                          for path, size in POSE}
            self._rests[_key(o)] = self._world_with(o, values)
        return self._rests[_key(o)]

    def _world_with(self, o: Any, values: dict[str, list[float]] | None) -> np.ndarray:
        """The object's world matrix were its :data:`~sodschema.blender.fingerprint.POSE`
        properties ``values`` (``None``: as they are), its parents at rest. Made from the
        parent chain's bases, which Blender keeps up to date even where it does not evaluate
        the object (in a hidden collection, as the import puts the other levels of detail);
        an object with constraints, or parented to a bone or vertices, as Blender evaluated it."""
        now = pose_record(o)["values"] if values is not None else None
        changed = values is not None and values != now
        if o.constraints or o.parent_type != "OBJECT":
            world = np.array(o.matrix_world, dtype=np.float64)
            parent = o.parent
            if parent is not None:
                above = self._rest_world(parent)
                blender = np.array(parent.matrix_world, dtype=np.float64)
                if not np.array_equal(above, blender):
                    world = above @ _inverse(blender) @ world
            if changed:
                assert values is not None and now is not None
                world = world @ _inverse(_basis(now, o.rotation_mode)) @ _basis(values, o.rotation_mode)
            return world
        above = self._rest_world(o.parent) if o.parent is not None else np.eye(4)
        if changed:
            assert values is not None
            basis = _basis(values, o.rotation_mode)
        else:
            basis = np.array(o.matrix_basis, dtype=np.float64)
        return above @ np.array(o.matrix_parent_inverse, dtype=np.float64) @ basis

    # ---------------------------------------------------------------- meshes

    def _mesh(self, o: Any, node: Node) -> Mesh:
        p = o.sod
        known = _key(o) in self.known
        stored = node_mesh(self.stored, node) if known and self.stored is not None else None
        modifiers = any(m.show_viewport for m in o.modifiers)
        bake = None
        if not self.exact.get(_key(o), False):
            bake = _inverse(self.world[_key(o)]) @ self._rest_world(o)
            if np.allclose(bake, np.eye(4), atol=1e-6 * max(1.0, float(np.abs(bake[:3, 3]).max()))):
                bake = None
        if node.mesh_name and stored is not None and stored.lighting_material is None:  # the oldest meshes
            for slot in o.material_slots:
                m = slot.material
                if m is not None and (m.sod.file_id != self.file_id or m.sod.index >= 0 or self.materials.edited_default(m)):
                    raise SodError(f"object {o.name!r}: its material {m.name!r} cannot be written: SOD {self.version} "
                                   "meshes name no lighting material (the game's default lights them)")
        if stored is not None and not modifiers and bake is None and mesh_print(o.data) == p.mesh_print:
            mesh = stored
            self._fit_slots(o, mesh)
        else:
            mesh = self._rebuilt(o, stored, bake, modifiers)
        self._fit_panel(o, mesh, known)
        return mesh

    def _fit_slots(self, o: Any, mesh: Mesh) -> None:
        names = [self.materials.name_of(s.material) for s in o.material_slots]
        if mesh.vertex_lighting_groups is not None:
            for g, group in enumerate(mesh.vertex_lighting_groups):
                name = names[g] if g < len(names) else None
                if name is not None and group.lighting_material != name:
                    group.lighting_material = name
        elif mesh.lighting_material is not None and names and names[0] is not None and mesh.lighting_material != names[0]:
            mesh.lighting_material = names[0]

    def _fit_panel(self, o: Any, mesh: Mesh, known: bool) -> None:
        p = o.sod
        texture = _kept(p.texture, diffuse_texture(mesh)) if known or p.texture else _image_texture(o)
        if not known:
            self.wanted_textures[id(mesh)] = texture  # set once the Sod has fitted the mesh to its version
        elif diffuse_texture(mesh) != texture:
            _set_texture(mesh, texture)
        if (known or p.texture_material) and mesh.texture_material is not None:
            texture_material = _kept(p.texture_material, mesh.texture_material)
            if texture_material != mesh.texture_material:
                mesh.texture_material = texture_material
        elif p.texture_material:  # set in the panel; the file's version has none: after the conversion
            self.late.append((self.position, "texture_material", p.texture_material, o.name))
        if (known or int(p.cull_type)) and mesh.cull_type is not None and int(p.cull_type) != int(mesh.cull_type):
            mesh.cull_type = int(p.cull_type)
        elif mesh.cull_type is None and int(p.cull_type):
            self.late.append((self.position, "cull_type", int(p.cull_type), o.name))

    def _rebuilt(self, o: Any, stored: Mesh | None, bake: np.ndarray | None, modifiers: bool) -> Mesh:
        evaluated = None
        if modifiers:
            depsgraph = self.context.evaluated_depsgraph_get()
            evaluated = o.evaluated_get(depsgraph)
            data = evaluated.to_mesh()
        else:
            data = o.data
        try:
            a = mesh_arrays(data, TEXCOORD_ATTRIBUTE)
            triangles = _triangles(data, a) if stored is None or stored.vertex_lighting_groups is not None else None
        finally:
            if evaluated is not None:
                evaluated.to_mesh_clear()
        co = a["co"].astype(np.float64)
        mirrored = False
        if bake is not None:
            co = (np.c_[co, np.ones(len(co))] @ bake.T)[:, :3]
            mirrored = bool(np.linalg.det(bake[:3, :3]) < 0)
        vertices = to_sod_points(co.astype(np.float32))
        old = np.asarray(stored.texcoords, dtype="<f4").reshape(-1, 2) if stored is not None else np.zeros((0, 2), "<f4")
        tc = a["texcoord"].astype(np.int64)
        uv = a["uv"]
        valid = (tc >= 0) & (tc < len(old))
        expected = np.zeros_like(uv)
        expected[valid] = to_blender_uv(old)[tc[valid]]
        keep = valid & np.all(expected.view(np.uint32) == uv.view(np.uint32), axis=1)
        index = tc.copy()
        added = np.zeros((0, 2), "<f4")
        if not keep.all():
            fresh = to_sod_uv(uv[~keep])
            added, inverse = np.unique(fresh.view(np.uint64).ravel(), return_inverse=True)
            added = added.view("<f4").reshape(-1, 2)
            index[~keep] = len(old) + inverse.ravel()
        texcoords = np.concatenate([old, added]).astype("<f4")
        mesh = stored if stored is not None else Mesh()
        mesh.vertices = vertices
        mesh.texcoords = texcoords
        names = [name if name is not None else "" for name in
                 ([self.materials.name_of(s.material) for s in o.material_slots] or [None])]
        if triangles is None:  # the oldest meshes: polygons as Blender holds them
            corners = np.stack([a["vertex"], index], axis=1)
            if _fits(corners):
                corners = corners.astype("<u2")
            mesh.polygons = [Polygon(corners=corners[s:s + t][::-1] if mirrored else corners[s:s + t])
                             for s, t in zip(a["start"], a["total"]) if t >= 3]
            if mesh.lighting_material is not None:
                mesh.lighting_material = names[0]
            return mesh
        loops, slots = triangles
        if mirrored:
            loops = loops[:, [0, 2, 1]]
        faces = np.stack([a["vertex"][loops], index[loops]], axis=2)
        slots = np.clip(slots, 0, len(names) - 1)
        count = len(names)
        old_groups = (stored.vertex_lighting_groups if stored is not None else None) or []
        count = max(count, len(old_groups))
        groups = []
        for g in range(count):
            chosen = faces[slots == g]
            if stored is None and not len(chosen) and count > 1:
                continue
            old_group = old_groups[g] if g < len(old_groups) else None
            name = names[g] if g < len(names) else (old_group.lighting_material if old_group is not None else "")
            group = old_group if old_group is not None else VertexLightingGroup()
            group.lighting_material = name
            group.faces = chosen.astype("<u2") if _fits(chosen) else chosen
            groups.append(group)
        mesh.vertex_lighting_groups = groups
        return mesh

    # ---------------------------------------------------------------- animation

    def _animation(self, objects: list[Any]) -> tuple[list | None, list | None]:
        """The file's animation channels (each resampled from Blender where its keyframes
        changed), then a matrix channel for every object keyed in Blender that has none (kept
        in :attr:`new_channels` where the version has no channels)."""
        stored = self.stored
        owned: dict[int, list[int]] = {}
        if stored is not None:
            for o in objects:
                if _key(o) in self.known and o.sod.channels:
                    owned[_key(o)] = [int(c) for c in o.sod.channels.split(",")]
        self.new_channels: list[AnimationChannel] = []
        for o in objects:
            keyed = keyed_curves(o)
            if not keyed:
                continue
            kinds = {int(stored.animation_channels[c].channel_type) for c in owned.get(_key(o), [])
                     if stored is not None and stored.animation_channels is not None and c < len(stored.animation_channels)}
            moving = {path for path, _ in keyed} - {"scale"}
            if ChannelType.MATRIX in kinds or (not moving and ChannelType.SCALE in kinds):
                continue
            channel = AnimationChannel(node=self.names[_key(o)], channel_type=ChannelType.MATRIX, period=np.float32(0),
                                       keys=np.zeros((0, 4, 3), "<f4"))
            self._resample(o, channel)
            self.new_channels.append(channel)
        if stored is None:
            channels = self.new_channels if self.new_channels and _at_least(self.version, "1.4") else DEFAULT
            if channels is not DEFAULT:
                self.new_channels = []
            return channels, DEFAULT
        owner: dict[int, Any] = {}
        for o in objects:
            for c in owned.get(_key(o), []):
                owner.setdefault(c, o)
        kept_names = {self.names[_key(o)] for o in objects}
        renamed: dict[str, str] = {}
        gone = set()
        gone.update(self.stored_names)
        for o in objects:
            if _key(o) in self.known:
                old = self.stored_names[self.known[_key(o)]]
                gone.discard(old)
                if self.names[_key(o)] != old:
                    renamed.setdefault(old, self.names[_key(o)])
        gone -= kept_names
        channels = None
        if stored.animation_channels is not None:
            channels = []
            for c, channel in enumerate(stored.animation_channels):
                o = owner.get(c)
                if o is None:
                    if channel.node in gone:
                        continue
                    channels.append(channel)
                    continue
                if channel.node != self.names[_key(o)]:
                    channel.node = self.names[_key(o)]
                if action_print(o) != o.sod.action_print:
                    self._resample(o, channel)
                channels.append(channel)
            channels += self.new_channels
            self.new_channels = []
        references = None
        if stored.animation_references is not None:
            references = []
            for ref in stored.animation_references:
                if ref.node in gone:
                    continue
                if ref.node in renamed and ref.node not in kept_names:
                    ref.node = renamed[ref.node]
                references.append(ref)
        return channels, references

    def _frames(self, o: Any, channel: AnimationChannel) -> list[float]:
        """The frames to sample ``o``'s keyframes at, as the import spaces a channel's keys (the
        first at the first key, evenly over ``period``); sets ``period``. Keys on the channel's
        own frames keep its period; evenly spaced keys give their spacing; others are sampled at
        every frame from the first key to the last."""
        keyed = keyed_curves(o)
        frames = sorted({float(k.co[0]) for fc in keyed.values() for k in fc.keyframe_points})
        if not frames:
            return []
        fps = self.scene.render.fps / self.scene.render.fps_base
        period = float(channel.period)
        old = len(channel.keys)
        if old and np.isfinite(period) and period > 0:
            own = 1.0 + np.arange(old) * period / old * fps
            if len(frames) == old and np.allclose(frames, own, atol=1e-3):
                return frames
        if len(frames) == 1:
            if not (np.isfinite(period) and period > 0):
                channel.period = np.float32(1.0 / fps)
            return frames
        steps = np.diff(frames)
        if not np.allclose(steps, steps[0], rtol=1e-4, atol=1e-4):
            frames = list(np.arange(frames[0], frames[-1] + 0.5))
            steps = np.ones(1)
        channel.period = np.float32(len(frames) * float(steps[0]) / fps)
        return frames

    def _resample(self, o: Any, channel: AnimationChannel) -> None:
        frames = self._frames(o, channel)
        scale = int(channel.channel_type) == ChannelType.SCALE
        if not frames:  # the keyframes deleted: a channel with no keys, as files have them
            channel.keys = np.zeros(0, "<f4") if scale else np.zeros((0, 4, 3), "<f4")
            return
        action = o.animation_data.action if o.animation_data is not None else None
        curves = {(fc.data_path, fc.array_index): fc for fc in (action.fcurves if action is not None else [])}
        now = pose_record(o)["values"]

        def values_at(frame: float) -> dict[str, list[float]]:
            return {path: [float(curves[(path, a)].evaluate(frame)) if (path, a) in curves else now[path][a]
                           for a in range(size)] for path, size in POSE}

        # a key whose values Blender still holds as the import made them is kept exactly
        stored = np.asarray(channel.keys)
        hinted = len(stored) == len(frames)
        if scale:
            scales = np.array([values_at(f)["scale"][0] for f in frames], dtype="<f4")
            if hinted:
                same = scales.view(np.uint32) == stored.astype("<f4").view(np.uint32)
                scales[same] = stored[same]
            channel.keys = scales
            return
        parent = o.parent if o.parent is not None and _key(o.parent) in self.exported else None
        above = self.world[_key(parent)] if parent is not None else np.eye(4)
        # a key is the node's local transform at that frame; what the node's rest leaves out
        # (a scale baked into its mesh) is left out of the key as well
        after = _inverse(self._rest_world(o)) @ self.world[_key(o)]
        keys = []
        for k, f in enumerate(frames):
            v = values_at(f)
            held = np.array(v["location"] + v["rotation_quaternion"] + v["scale"], dtype=np.float32)
            if hinted and o.rotation_mode == "QUATERNION" and (
                    np.array_equal(held, key_values(stored[k])) or np.array_equal(held, _earlier_key_values(stored[k]))):
                keys.append(np.asarray(stored[k], dtype="<f4"))
                continue
            local = _inverse(above) @ self._world_with(o, v) @ after
            keys.append(to_sod_matrix(local).astype("<f4"))
        channel.keys = np.array(keys, dtype="<f4").reshape(-1, 4, 3)


class _MaterialTable:
    """The lighting materials: the file's, in its order (each from Blender where a Blender
    material made from it changed), then those of materials made in Blender, in order of use."""

    def __init__(self, export: _Export, objects: list[Any]) -> None:
        self.export = export
        stored = export.stored
        self.stored = list(stored.lighting_materials) if stored is not None else []
        size = len(self.stored)
        self.by_index: dict[int, list[Any]] = {}
        for m in bpy.data.materials:
            if export._known(m, size):
                self.by_index.setdefault(m.sod.index, []).append(m)
        self.fresh: dict[str, LightingMaterial] = {}
        self.stored_names = [m.name for m in self.stored]
        self.record_names = {self._chosen_name(i): i for i in range(size)}

    def _chosen(self, i: int) -> Any:
        found = self.by_index.get(i, [])
        return next((m for m in found if material_print(m) != m.sod.material_print), found[0] if found else None)

    def _chosen_name(self, i: int) -> str:
        m = self._chosen(i)
        return self.stored[i].name if m is None else self._export_name(m)

    def _export_name(self, m: Any) -> str:
        if m.name != m.sod.blender_name:
            return m.name
        i = m.sod.index
        return _kept(m.sod.name, self.stored_names[i]) if 0 <= i < len(self.stored_names) else m.sod.name

    def name_of(self, m: Any) -> str | None:
        """The lighting material a material slot's material stands for (None: an empty slot)."""
        if m is None:
            return None
        if self.export.file_id and m.sod.file_id == self.export.file_id and not self.edited_default(m):
            return self._export_name(m)
        name = m.name
        if name not in self.record_names and name not in self.fresh:
            self.fresh[name] = self._new_record(m, name)
        return name

    @staticmethod
    def edited_default(m: Any) -> bool:
        """Whether ``m`` is the import's stand-in for the game's default lighting (a mesh that
        names no lighting material) with its values edited: then a lighting material of its own."""
        return m.sod.index < 0 and material_print(m) != m.sod.material_print

    def _new_record(self, m: Any, name: str) -> LightingMaterial:
        p = m.sod
        colour = base_colour(m)[:3]
        record = LightingMaterial(name=name, diffuse=colour, ambient=np.array(p.ambient[:], dtype="<f4"),
                                  specular=np.array(p.specular[:], dtype="<f4"), specular_power=np.float32(p.specular_power))
        if p.lighting_model >= 0:
            record.lighting_model = int(p.lighting_model)
        return record

    def records(self) -> list[LightingMaterial]:
        out = []
        for i, record in enumerate(self.stored):
            m = self._chosen(i)
            if m is not None and material_print(m) != m.sod.material_print:
                _fit_material(record, m)
                name = self._export_name(m)
                if record.name != name:
                    record.name = name
            out.append(record)
        return out + list(self.fresh.values())


def _fit_material(record: LightingMaterial, m: Any) -> None:
    p = m.sod
    for field in ("ambient", "diffuse", "specular"):
        value = np.array(getattr(p, field)[:], dtype="<f4")
        if value.tobytes() != np.asarray(getattr(record, field), dtype="<f4").tobytes():
            setattr(record, field, value)
    shown = np.clip(np.nan_to_num(np.array(p.diffuse[:], dtype=np.float32)), 0.0, 1.0)
    colour = base_colour(m)[:3]
    if not np.array_equal(colour, shown):  # the node setup's colour was edited
        record.diffuse = colour
    power = np.float32(p.specular_power)
    if power.tobytes() != np.float32(record.specular_power).tobytes():
        record.specular_power = power
    if int(p.lighting_model) >= 0 and int(p.lighting_model) != int(record.lighting_model):
        record.lighting_model = int(p.lighting_model)
    if record.extra is not None and int(p.extra) != int(record.extra):
        record.extra = int(p.extra)


# -------------------------------------------------------------------- helpers


def _listed(names: list[str]) -> str:
    shown = ", ".join(repr(n) for n in names[:5])
    more = len(names) - 5
    return f"objects {shown}" + (f" and {more} more" if more > 0 else "") if len(names) > 1 else f"object {shown}"


def _kept(shown: str, stored: str) -> str:
    """The file's text where a Blender text property still shows it (Blender's strings end at
    a NUL, which SOD names may hold), else the property's: an edit."""
    return stored if shown == stored.split("\x00", 1)[0] else shown


def _key(o: Any) -> int:
    """A Blender object's identity for the export's tables (its Python wrappers are made
    anew on each access, so ``id`` would not do)."""
    return int(o.as_pointer())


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


def _at_least(version: str, other: str) -> bool:
    return versions.TABLE.order(version) >= versions.TABLE.order(other)


def _node_type(kind: int) -> Any:
    try:
        return NodeType(kind)
    except ValueError:
        return kind


def _basis(values: dict[str, list[float]], mode: str) -> np.ndarray:
    """The ``matrix_basis`` Blender makes of these :data:`~sodschema.blender.fingerprint.POSE`
    values in rotation ``mode``."""
    v = values
    loc = Vector(v["location"]) + Vector(v["delta_location"])
    if mode == "QUATERNION":
        rot = (Quaternion(v["rotation_quaternion"]).normalized() @ Quaternion(v["delta_rotation_quaternion"]).normalized()).to_matrix()
    elif mode == "AXIS_ANGLE":
        angle, *axis = v["rotation_axis_angle"]
        rot = Matrix.Rotation(angle, 3, Vector(axis)) if any(axis) else Matrix.Identity(3)
    else:
        rot = Euler(v["rotation_euler"], mode).to_matrix() @ Euler(v["delta_rotation_euler"], mode).to_matrix()
    scale = [a * b for a, b in zip(v["scale"], v["delta_scale"])]
    return np.array(Matrix.LocRotScale(loc, rot, scale), dtype=np.float64)


def _earlier_key_values(key: np.ndarray) -> np.ndarray:
    """A matrix key as the add-on's earlier imports keyed it (Blender's own split of the
    matrix, in float32; :func:`~sodschema.blender.frame.key_values` splits it in float64, which
    differs in the last bits for two keys of three of the real files): a scene imported then and
    saved still keeps its keys exactly."""
    position, rotation, size = Matrix(blender_matrix(key).tolist()).decompose()
    return np.array([*position, *rotation, *size], dtype=np.float32)


def _inverse(m: np.ndarray) -> np.ndarray:
    """``m``'s inverse; the pseudo-inverse where a zero scale makes it singular."""
    try:
        return np.linalg.inv(m)
    except np.linalg.LinAlgError:
        return np.linalg.pinv(m)


def _rigid(world: np.ndarray) -> np.ndarray:
    """``world`` without scale or shear: its rotation (the nearest, by the polar decomposition)
    and translation. What it leaves out is baked into the mesh."""
    u, _, vt = np.linalg.svd(world[:3, :3])
    r = u @ vt
    if np.linalg.det(r) < 0:
        u[:, -1] = -u[:, -1]
        r = u @ vt
    out = np.eye(4)
    out[:3, :3] = r
    out[:3, 3] = world[:3, 3]
    return out


def _triangles(data: Any, a: dict) -> tuple[np.ndarray, np.ndarray]:
    """Corner (loop) indices of each triangle, faces in order (a triangle as Blender holds it,
    a quad or n-gon as Blender's triangulation of it), and each one's material slot."""
    start, total, slot = a["start"], a["total"], a["slot"]
    tris = total == 3
    direct = start[tris][:, None] + np.arange(3)[None, :]
    order = [np.flatnonzero(tris)]
    pieces = [direct]
    if np.any(total > 3):
        data.calc_loop_triangles()
        n = len(data.loop_triangles)
        loops = np.zeros(n * 3, dtype=np.int32)
        polygon = np.zeros(n, dtype=np.int32)
        data.loop_triangles.foreach_get("loops", loops)
        data.loop_triangles.foreach_get("polygon_index", polygon)
        big = total[polygon] > 3
        pieces.append(loops.reshape(-1, 3)[big])
        order.append(polygon[big])
    which = np.concatenate(order)
    loops_all = np.concatenate(pieces).astype(np.int64)
    sort = np.argsort(which, kind="stable")
    return loops_all[sort], slot[which[sort]]


def _fits(faces: np.ndarray) -> bool:
    return not len(faces) or (faces.min() >= 0 and faces.max() <= MAX_COUNT)


def _image_texture(o: Any) -> str:
    """The texture a mesh made in Blender names: the first image of its materials' node setups."""
    for slot in o.material_slots:
        m = slot.material
        if m is None or not m.use_nodes or m.node_tree is None:
            continue
        for n in m.node_tree.nodes:
            if n.type == "TEX_IMAGE" and n.image is not None:
                return Path(bpy.path.abspath(n.image.filepath) or n.image.name).stem or n.image.name
    return ""


def _set_texture(mesh: Mesh, texture: str) -> None:
    """Name ``texture`` as the mesh's diffuse texture, in the field its version has. A 1.93
    mesh always gets its entry, an untextured one an entry with no name and flags 0 (as an
    untextured mesh of the older versions names none): its readers read at least one."""
    if mesh.textures is not None:
        if mesh.textures:
            if mesh.textures[0].name != texture:
                mesh.textures[0].name = texture
        else:
            mesh.textures = [Texture(name=texture, flags=0)]
            if mesh.mesh_flags is None:
                mesh.mesh_flags = 0
    elif mesh.texture is not None:
        mesh.texture = texture


def _check(sod: Sod, objects: list[Any]) -> None:
    """What a SOD file cannot hold, named by the object: a name latin-1 cannot write, a count
    or index over 65,535."""
    by_node = {id(n): o for n, o in zip(sod.nodes, objects)}
    if len(sod.nodes) > MAX_COUNT:
        raise SodError(f"the scene has {len(sod.nodes):,} objects to write; a SOD file holds at most {MAX_COUNT:,} nodes")
    for node in sod.nodes:
        o = by_node.get(id(node))
        label = f"object {o.name!r}" if o is not None else f"node {node.name!r}"
        for what, text in (("name", node.name), ("parent name", node.parent), ("emitter name", node.emitter or "")):
            _latin1(text, f"{label}: its {what}")
        if not node.name:
            raise SodError(f"{label}: a node needs a name")
        mesh = node.mesh
        if mesh is None:
            continue
        for what, text in (("texture", diffuse_texture(mesh)), ("texture material", mesh.texture_material or "")):
            _latin1(text, f"{label}: its {what}")
        for what, arr in (("vertices", mesh.vertices), ("texture coordinates", mesh.texcoords)):
            if len(arr) > MAX_COUNT:
                raise SodError(f"{label}: {len(arr):,} {what}; a SOD mesh holds at most {MAX_COUNT:,}")
        for g in mesh.vertex_lighting_groups or []:
            _latin1(g.lighting_material, f"{label}: its material name")
            if len(g.faces) > MAX_COUNT:
                raise SodError(f"{label}: {len(g.faces):,} triangles of material {g.lighting_material!r}; "
                               f"a SOD group holds at most {MAX_COUNT:,}")
            if not _fits(np.asarray(g.faces)):
                raise SodError(f"{label}: a face indexes past {MAX_COUNT:,}")
        if mesh.vertex_lighting_groups is not None and len(mesh.vertex_lighting_groups) > MAX_COUNT:
            raise SodError(f"{label}: {len(mesh.vertex_lighting_groups):,} materials; a SOD mesh holds at most {MAX_COUNT:,}")
    for m in sod.lighting_materials:
        _latin1(m.name, f"material {m.name!r}: its name")
    if len(sod.lighting_materials) > MAX_COUNT:
        raise SodError(f"{len(sod.lighting_materials):,} materials; a SOD file holds at most {MAX_COUNT:,}")


def _latin1(text: str, where: str) -> None:
    try:
        text.encode("latin-1")
    except UnicodeEncodeError as exc:
        bad = text[exc.start]
        raise SodError(f"{where} {text!r} has {bad!r} (U+{ord(bad):04X}), which a SOD name (one byte a character, "
                       "latin-1) cannot hold") from None
