"""Export a SOD model to glTF 2.0 (``.gltf`` with a ``.bin`` beside it, or one ``.glb``).

The glTF JSON is made of plain dicts and lists and written with :func:`json.dumps` (and the
GLB container of :func:`~sodschema.gltf.document.glb`); :attr:`GltfExport.document` offers it as
a pygltflib document. Textures need Pillow. Both are regular dependencies (the README's
``python3 -m pip install .``).

What goes where:

* every SOD node becomes one glTF node, in file order (glTF node ``i`` is ``sod.nodes[i]``),
  linked as :meth:`Sod.tree` links them; the roots are the scene's nodes. When the game's
  view (:func:`~sodschema.semantics.scene.game_view`) leaves nodes out, that scene is scene 1 and the
  default scene 0 shows the view through copies of its nodes, after the originals in the node
  list (``extras.sod_view`` on the scene, ``extras.sod_view_of`` on each copy); ``view_only``
  exports the view's nodes alone. Each node carries
  ``extras.sod_type`` (its :class:`~sodschema.semantics.scene.Role`: ``mesh``, ``hardpoint``,
  ``damage point``, ``sprite``, ``emitter``, ``lod``, ``null``, ...) and, for emitters,
  ``extras.sod_emitter``. Hardpoints, damage points, sprites and emitters are empty nodes.
* a mesh node gets one glTF mesh with one primitive per vertex-lighting group. A SOD face
  corner has a position index and a separate texture-coordinate index, glTF one index per
  vertex, so every distinct (position, texcoord) pair used by the group becomes one vertex.
  The polygons of 1.0 and 1.2 meshes are one primitive of their fans from the first corner
  (:func:`~sodschema.semantics.scene.mesh_groups`), lit with the mesh's lighting material; their corner
  counts travel in ``extras.sod_polygons``. In 1.0, where nodes name meshes of a list of
  their own, each mesh of the list is one glTF mesh (named after it, ``extras.sod_name``),
  shared by the nodes that name it; one that no node names is a glTF mesh no node shows, and
  the root lists them all (``extras.sod_meshes``). A 1.0 transform's 16 FLOATs are taken as
  a MATRIX34 with a fourth column (:func:`~sodschema.semantics.scene.matrix34`, an assumption: the one
  real file holds identities); ``extras.sod_matrix`` keeps all 16 where that column is not
  ``0 0 0 1``.
* each (lighting material, texture, texture material, culling) combination used becomes one
  glTF material named after the lighting material: diffuse -> ``baseColorFactor``, the phong
  exponent -> ``roughnessFactor`` (``sqrt(2 / (power + 2))``), not metallic, the constant
  model -> ``KHR_materials_unlit``, blended texture materials -> ``alphaMode``, no culling ->
  ``doubleSided`` (versions without a cull type are single-sided). The model is what the
  stored byte means in the file's version (:func:`~sodschema.semantics.scene.lighting_model`: 1.2 and
  1.4 store it plus one, so their byte 2 is lambert). The SOD values themselves are kept in
  ``extras.sod_lighting_material``, the lighting model as that meaning's word (the byte itself
  where it means none), which the import turns back into the stored byte.
* textures are referenced by name (``extras.sod_texture`` of the material). With a texture
  folder, ``<name>.tga`` is looked up there (case-insensitively, in the folder and below; a
  name with a folder part or a ``.tga`` ending is also tried without them) and written as PNG: beside a ``.gltf`` under a :func:`~sodschema.base.outputs.safe_name`, inside a
  ``.glb``. A name from the file never chooses a path outside the output folder.
* animation channels become glTF animations, one per channel, named ``<node> <kind>``: the
  ``n`` keys of a channel sit at ``i * period / n`` and a closing key equal to the first at
  ``period`` makes the loop; matrix keys are decomposed into translation, rotation and scale,
  scale keys drive the node's (uniform) scale.

Coordinates (reference 9.5): SOD is Y up and left-handed (Direct3D-style; right-handed tools
mirror X), glTF is Y up and right-handed with counter-clockwise front faces. The export mirrors
X: every position ``(x, y, z)`` becomes ``(-x, y, z)`` and every transform ``M`` becomes
``S M S`` with ``S = diag(-1, 1, 1)``. A mirror reverses the turning sense of every triangle,
so the clockwise SOD fronts become counter-clockwise with the corner order unchanged. Texture
coordinates are written as stored: the SOD's V runs downwards from the top-left corner of the
image (that is why Blender importers use ``1 - v``), which is glTF's own convention. The model
still faces +Z, glTF's front. SOD units are kept as metres.

Degenerate input never stops an export: faces whose indices are out of range or that use a
non-finite vertex are left out, non-finite texture coordinates become 0, a non-finite matrix
becomes the identity, a node whose mesh has no triangles left gets no mesh, and channels with
no keys or no node are skipped. Each of these is listed in ``asset.extras.sod_notes`` (and on
the node, ``extras.sod_notes``) and returned in :attr:`GltfExport.notes`.
"""

from __future__ import annotations

import dataclasses
import functools
import io
import json
import math
import urllib.parse
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .. import __version__
from ..base.paths import PathLike
from .document import ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, FLOAT, TRIANGLES, UNSIGNED_INT, UNSIGNED_SHORT, glb
from .contract import (CONTRACT_VERSION, FALLBACK_KEY_SPACING, INDEX_ATTRIBUTE, ROLE_TYPES, UNLIT, Key,
                            alpha_mode, base_colour, compose, decompose, key_times, model_word, records, roughness)
from ..format.tree import TreeNode
from ..format.model import ChannelType, CullType, LightingMaterial, LightingModel, Mesh, Sod
from ..base.outputs import atomic_write, path_inside, safe_name
from ..semantics.scene import (LodChoice, Role, Triangles, channel_targets, diffuse_texture, game_view, lighting_model,  # noqa: F401
                    drops_nothing, matrix34, mesh_groups, node_mesh, node_role, triangles_of_groups)  # (Role: documented)
from ..game.texturefiles import TextureFolder
from ..base.words import count

__all__ = ["GltfExport", "mirror_matrix", "save_gltf", "to_gltf"]


_MIRROR = np.diag([-1.0, 1.0, 1.0, 1.0])
_MIRROR_X = np.array([-1, 1, 1], "<f4")
_UNLIT = UNLIT
_IDENTITY34 = np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 0]])
_LISTS = ("scenes", "nodes", "meshes", "materials", "textures", "images", "samplers", "animations",
          "accessors", "bufferViews", "buffers")
"""The glTF document's arrays, in the order the export writes them."""


@dataclass
class GltfExport:
    """The result of an export: the glTF JSON, the files it consists of, what was changed."""

    json: dict[str, Any]
    """The glTF JSON written, as :func:`json.loads` of the file gives it back."""
    files: dict[str, bytes]
    """File name -> bytes, the main file first (one ``.glb``; or ``.gltf``, ``.bin`` and PNGs)."""
    notes: list[str] = field(default_factory=list)
    """What was skipped, replaced or not found, one line each."""
    vertices: int = 0
    """glTF vertices written (summed over primitives)."""
    triangles: int = 0
    """Triangles written."""
    sources: list[str] = field(default_factory=list)
    """Which ``.tga`` file each texture was read from, one line each
    (:meth:`~sodschema.game.texturefiles.TextureFolder.describe`)."""

    @functools.cached_property
    def document(self) -> Any:
        """The export as a ``pygltflib.GLTF2`` document, read from the files when first asked for
        (a GLB's with its binary chunk)."""
        import pygltflib  # here, not at import: the export itself does not need it

        name, main = next(iter(self.files.items()))
        if name.endswith(".glb"):
            return pygltflib.GLTF2.load_from_bytes(main)
        return pygltflib.GLTF2.from_json(main.decode("utf-8"))


def mirror_matrix(local_transform: np.ndarray) -> np.ndarray:
    """A SOD MATRIX34 as the column-major 4x4 glTF matrix of the X-mirrored frame (16 floats).

    The rows RIGHT, UP, FRONT, POSITION are the images of the unit axes and the origin (row
    vectors), so as column vectors they are the first three columns and the translation;
    read column-major, that 4x4 is the MATRIX34 with a fourth column ``0 0 0 1``.
    """
    m = np.eye(4)
    m[:, :3] = matrix34(local_transform).astype(np.float64)
    return (_MIRROR @ m @ _MIRROR).reshape(16)


def _json_value(value: Any) -> Any:
    """A value for ``extras``: JSON has no NaN or infinity, so those become strings."""
    kind = type(value)
    if kind is str or kind is int or kind is bool or value is None:
        return value  # the plain values first, as they are (the checks below would give them back)
    if isinstance(value, dict):
        return {k: _json_value(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        if value.dtype.kind != "f" or np.isfinite(value).all():
            return value.tolist()  # Python numbers, with nothing to replace
        return [_json_value(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        if all(type(v) is str or type(v) is int or (type(v) is float and math.isfinite(v)) for v in value):
            return list(value)  # nothing to replace (lists of names and numbers, most of them)
        return [_json_value(v) for v in value]
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return f if math.isfinite(f) else repr(f)
    if isinstance(value, np.integer):
        return int(value)
    return value


_SIZED = (str, list, dict, tuple, bytes)


def _pruned(value: Any) -> Any:
    """``value`` without the members that are ``None`` or empty (``""``, ``[]``, ``{}``), in
    every object and every object of an array, as the export has always written its JSON: a
    member is judged as it is, before its own members are pruned (so ``{"a": None}`` stays as
    ``{}``), and the members of ``extensions`` are kept (``KHR_materials_unlit`` is ``{}``)."""
    if type(value) is dict:
        return {k: v if k == "extensions" else _pruned(v) for k, v in value.items()
                if v is not None and not (type(v) in _SIZED and not len(v))}
    if type(value) is list:
        return [_pruned(v) if type(v) is dict else v for v in value]
    return value


class _Blob:
    """The one binary buffer and its buffer views and accessors (glTF JSON objects)."""

    def __init__(self, doc: dict[str, Any]) -> None:
        self.views: list[dict[str, Any]] = doc["bufferViews"]
        self.accessors: list[dict[str, Any]] = doc["accessors"]
        self.data = bytearray()

    def view(self, payload: bytes, target: int | None = None) -> int:
        self.data.extend(b"\0" * (-len(self.data) % 4))
        view: dict[str, Any] = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(payload)}
        if target is not None:
            view["target"] = target
        self.views.append(view)
        self.data.extend(payload)
        return len(self.views) - 1

    def accessor(self, array: np.ndarray, kind: str, *, target: int | None = None, bounds: bool = False) -> int:
        if array.dtype.kind == "f":
            array, component = np.ascontiguousarray(array, dtype="<f4"), FLOAT
        elif array.max(initial=0) < 0xFFFF:
            array, component = np.ascontiguousarray(array, dtype="<u2"), UNSIGNED_SHORT
        else:
            array, component = np.ascontiguousarray(array, dtype="<u4"), UNSIGNED_INT
        view = self.view(array.tobytes(), target)
        flat = array.reshape(len(array), -1)
        accessor = {"bufferView": view, "byteOffset": 0, "componentType": component, "normalized": False,
                    "count": len(array), "type": kind}
        if bounds:  # tolist() gives Python numbers: ints for the integer types, floats for float32
            accessor["max"] = flat.max(axis=0).tolist()
            accessor["min"] = flat.min(axis=0).tolist()
        self.accessors.append(accessor)
        return len(self.accessors) - 1


def _matrix_hints(flat: list[np.ndarray]) -> tuple[np.ndarray | None, list[Any]]:
    """The nodes' transforms (``flat``: float32, one row each) as a stack of MATRIX34s where all
    are one (else ``None``), and each node's ``sod_matrix``, :func:`_json_value` of its row:
    for the MATRIX34s of finite FLOATs made at once (the Python floats of one ``tolist``)."""
    twelve = [i for i, f in enumerate(flat) if f.size == 12]
    block = np.stack([flat[i] for i in twelve]) if twelve else np.zeros((0, 12), "<f4")
    hints: list[Any] = [None] * len(flat)
    for i, ok, row in zip(twelve, np.isfinite(block).all(axis=1).tolist(), block.tolist()):
        if ok:
            hints[i] = row
    for i, f in enumerate(flat):
        if hints[i] is None:
            hints[i] = _json_value(f)
    return (block.reshape(-1, 4, 3) if len(twelve) == len(flat) else None), hints


def _written_parts(trs: tuple[np.ndarray, ...], written: list[np.ndarray]) -> list[tuple]:
    """Per node, its translation, rotation and scale as the node's JSON holds them (lists of
    Python floats), ``None`` for a part not written: one ``tolist`` per array, not per node."""
    lists = [v.tolist() for v in trs]
    flags = [w.tolist() for w in written]
    return [tuple(part[i] if w[i] else None for part, w in zip(lists, flags)) for i in range(len(flags[0]))]


def _always_hinted(sod: Sod, flat: list[np.ndarray]) -> np.ndarray:
    """Which nodes carry their exact matrix as a hint whatever their TRS gives back."""
    hinted = np.zeros(len(sod.nodes), bool)
    for i, node in enumerate(sod.nodes):  # 16 FLOATs: the MATRIX34 says all only with a last column 0 0 0 1
        if flat[i].size != 12 and not drops_nothing(node.local_transform, bits=True):
            hinted[i] = True
    # an animated node's TRS is what tools rewrite (Blender writes the first key there): its
    # matrix always travels as a hint, which the import also takes beside that first key;
    for channel, target in zip(sod.animation_channels or [], channel_targets(sod)):
        if len(channel.keys) and target is not None:
            hinted[target] = True
    # a mesh node's too: tools move a mesh's dequantisation into its node (glTF-Transform's
    # quantize), and the import tells that from an edit by the hint
    for i, node in enumerate(sod.nodes):
        if node_mesh(sod, node) is not None:
            hinted[i] = True
    return hinted


def _matrix_keys(sod: Sod) -> dict[int, np.ndarray]:
    """Channel index -> the keys of each matrix channel the export writes, as
    :meth:`_Exporter.transforms` decomposes them: float64 ``(n + 1, 4, 3)``, a non-finite key
    replaced by the identity, the first key again at the end (the loop's closing key)."""
    out: dict[int, np.ndarray] = {}
    for c, (channel, target) in enumerate(zip(sod.animation_channels or [], channel_targets(sod))):
        if channel.channel_type != ChannelType.MATRIX or not len(channel.keys) or target is None:
            continue
        keys = np.asarray(channel.keys, dtype=np.float64).reshape(-1, 4, 3)
        bad = ~np.all(np.isfinite(keys), axis=(1, 2))
        if bad.any():
            keys[bad] = _IDENTITY34
        out[c] = np.concatenate([keys, keys[:1]])
    return out


def _per_channel(array: np.ndarray, n: int, keys: dict[int, np.ndarray]) -> dict[int, np.ndarray]:
    """The rows of ``array`` after its first ``n``, one part per channel of ``keys``, in order."""
    out: dict[int, np.ndarray] = {}
    start = n
    for c, k in keys.items():
        out[c] = array[start:start + len(k)]
        start += len(k)
    return out


def _mesh_triangles(sod: Sod) -> dict[int, tuple[list, list[Triangles]]]:
    """id(mesh) -> every mesh's vertex-lighting groups and their triangles, for all the meshes of
    the file at once (:func:`~sodschema.semantics.scene.triangles_of_groups`)."""
    items: list[tuple[Mesh, Any]] = []
    groups_of: dict[int, tuple[list, list[Triangles]]] = {}
    meshes = [node_mesh(sod, node) for node in sod.nodes] + list(sod.meshes or [])
    for mesh in meshes:
        if mesh is not None and id(mesh) not in groups_of:
            groups = mesh_groups(mesh)
            groups_of[id(mesh)] = (groups, [])
            items.extend((mesh, group) for group in groups)
    for (mesh, _), tris in zip(items, triangles_of_groups(items)):
        groups_of[id(mesh)][1].append(tris)
    return groups_of


def _png(folder: TextureFolder, name: str) -> bytes | str:
    """A texture of the folder as PNG bytes, or why not (a string)."""
    image = folder.image(name)
    if isinstance(image, str):
        return image
    out = io.BytesIO()
    image.save(out, format="PNG")
    return out.getvalue()


class _Exporter:
    def __init__(self, sod: Sod, name: str, binary: bool, textures: TextureFolder, shown: list[int],
                 roots: list[TreeNode]) -> None:
        self.sod, self.name, self.binary, self.textures = sod, name, binary, textures
        self.shown, self.roots = shown, roots  # roots: sod.tree()
        self.doc: dict[str, Any] = {name: [] for name in _LISTS}
        self.asset: dict[str, Any] = {"generator": f"sodschema {__version__}", "version": "2.0"}
        self.blob = _Blob(self.doc)
        self.notes: list[str] = []
        self.files: dict[str, bytes] = {}
        self.materials: dict[tuple, int] = {}
        self.images: dict[str, int | None] = {}  # texture name (lowercase) -> glTF texture index
        self.lighting = {m.name: m for m in reversed(sod.lighting_materials)}  # first wins
        self.mesh_of: dict[int, int | None] = {}  # id(mesh) -> glTF mesh (the oldest files' nodes share them)
        self.name_counts: dict[str, int] = {}
        for node in sod.nodes:
            self.name_counts[node.name] = self.name_counts.get(node.name, 0) + 1
        self.vertices = self.triangles = 0

    # -- nodes and meshes ------------------------------------------------------------------

    def transforms(self) -> None:
        """Every node's TRS at once (decomposing one by one costs most of an export's time):
        which parts are written (the export leaves out one that is nearly its default), and
        whether the written TRS gives the exact MATRIX34 back (else ``sod_matrix`` holds it)."""
        flat = [np.asarray(n.local_transform, dtype="<f4").reshape(-1) for n in self.sod.nodes]
        stacked, self.matrix_hints = _matrix_hints(flat)
        stored = stacked if stacked is not None else np.array(
            [matrix34(n.local_transform) for n in self.sod.nodes], dtype="<f4").reshape(-1, 4, 3)
        m = stored.astype(np.float64)
        self.finite = np.all(np.isfinite(m), axis=(1, 2))
        self.residual: np.ndarray
        m[~self.finite] = _IDENTITY34
        # the matrix keys of the animation channels go through the same decompose and compose
        # (one numpy call each per file, not one per channel: each matrix's numbers are its own)
        self.channel_keys = _matrix_keys(self.sod)
        keys = list(self.channel_keys.values())
        n = len(m)
        t, r, s, residual = decompose(np.concatenate([m, *keys])) if n or keys else (
            np.zeros((0, 3)), np.zeros((0, 4)), np.zeros((0, 3)), np.zeros(0))
        self.trs, self.residual = (t[:n], r[:n], s[:n]), residual[:n]
        defaults = (np.zeros(3), np.array([0.0, 0, 0, 1]), np.ones(3))
        # np.isclose(v, d) of a finite d, without its checks: |v - d| <= atol + rtol * |d|
        self.written = [~np.all(np.abs(v - d) <= 1e-08 + 1e-05 * np.abs(d), axis=1) for v, d in zip(self.trs, defaults)]
        kept = [np.where(w[:, None], v, d) for w, v, d in zip(self.written, self.trs, defaults)]
        # a channel's keys as written (float32), the rotations on the shortest path
        parts = [_per_channel(v, n, self.channel_keys) for v in (t, r, s)]
        self.channel_trs = {c: (parts[0][c], _shortest_paths(parts[1][c]), parts[2][c]) for c in self.channel_keys}
        stored_keys = [[v.astype("<f4").astype(np.float64) for v in trs] for trs in self.channel_trs.values()]
        back = compose(*(np.concatenate([kept[p], *(k[p] for k in stored_keys)]) for p in range(3))) if n or keys else (
            stored.astype(np.float64))
        self.keys_back = _per_channel(back, n, self.channel_keys)
        back = back[:n].astype("<f4")
        self.exact = np.all(back.view("<u4") == stored.view("<u4"), axis=(1, 2)) & self.finite & ~_always_hinted(self.sod, flat)
        self.node_facts = list(zip(self.finite.tolist(), (self.residual > 1e-4).tolist(), self.exact.tolist(),
                                   _written_parts(self.trs, self.written)))  # what node() writes of each node

    def run(self) -> GltfExport:
        sod, doc = self.sod, self.doc
        self.transforms()
        self.groups_of = _mesh_triangles(sod)
        doc["nodes"] = [{"name": node.name} if node.name else {} for node in sod.nodes]
        roots = self.roots
        for root in roots:
            for _, tree_node in root.walk():
                self.node(tree_node)
        listed = None
        if sod.meshes is not None:  # the oldest layout: a mesh no node names is a mesh no node shows
            listed = []
            for k, mesh in enumerate(sod.meshes):
                if id(mesh) not in self.mesh_of:
                    notes: list[str] = []
                    self.mesh_of[id(mesh)] = self.mesh(mesh.name or f"mesh{k}", mesh, notes)
                    self.notes.extend(f"mesh {k} {mesh.name!r} (no node shows it): {n}" for n in notes)
                listed.append((mesh.name, self.mesh_of[id(mesh)]))
        everything = {"name": self.name, "nodes": [r.index for r in roots]}
        if len(self.shown) < len(sod.nodes):
            view = {"name": f"{self.name} (game view)", "nodes": self.view_copies(roots), "extras": {Key.VIEW: "game"}}
            everything["name"] = f"{self.name} (every node)"
            doc["scenes"] = [view, everything]
        else:
            doc["scenes"] = [everything]
        channels = self.animations()
        file_hints = {Key.CONTRACT: CONTRACT_VERSION, Key.VERSION: sod.version, Key.MAGIC: sod.magic}
        self.asset["extras"] = {
            **file_hints,
            Key.CONVERSION: "X mirrored (SOD is left-handed), corner order kept (fronts become "
                            "counter-clockwise), texture coordinates as stored",
        }
        if roots:  # Blender keeps node extras but not asset.extras: the root carries the file's
            file_hints[Key.LIGHTING_MATERIALS] = [
                _json_value({"name": m.name, **_lighting_values(m, sod.version)}) for m in sod.lighting_materials]
            if sod.legacy_table is not None:
                file_hints[Key.LEGACY_TABLE] = records(Key.LEGACY_TABLE, [
                    (e.first, e.second, bytes(e.data).hex()) for e in sod.legacy_table])
            if listed is not None:
                file_hints[Key.MESHES] = records(Key.MESHES, listed)
            file_hints[Key.ANIMATION_CHANNELS] = channels
            if sod.animation_references is not None:
                file_hints[Key.ANIMATION_REFERENCES] = records(Key.ANIMATION_REFERENCES, [
                    _json_value((r.reference_type, r.node, r.anim,
                                 None if r.playback_offset is None else float(r.playback_offset)))
                    for r in sod.animation_references])
            doc["nodes"][roots[0].index]["extras"].update(_pruned(file_hints))
        if self.notes:
            self.asset["extras"][Key.NOTES] = self.notes
        if any(_UNLIT in m.get("extensions", {}) for m in doc["materials"]):
            doc["extensionsUsed"] = [_UNLIT]
        document = self.finish()
        sources = [self.textures.describe(name) for name in self.textures.used]
        return GltfExport(document, self.files, self.notes, self.vertices, self.triangles, sources)

    def view_copies(self, roots: list) -> list[int]:
        """Copies of the shown nodes, linked as the originals, after them in the node list:
        the roots of scene 0. A copy shares its original's mesh and transform."""
        shown = set(self.shown)
        nodes = self.doc["nodes"]
        copy_of: dict[int, int] = {}
        tops: list[int] = []
        for root in roots:
            for _, tree_node in root.walk():
                index = tree_node.index
                if index not in shown:
                    continue
                original = nodes[index]
                copy = {key: original[key] for key in ("name", "mesh", "translation", "rotation", "scale")
                        if key in original}
                copy["extras"] = {Key.VIEW_OF: index}
                nodes.append(copy)
                copy_of[index] = len(nodes) - 1
                parent = tree_node.parent
                if parent is None:
                    tops.append(copy_of[index])
                else:  # parents come first in a walk, and a shown node's parent is shown
                    nodes[copy_of[parent.index]].setdefault("children", []).append(copy_of[index])
        return tops

    def node(self, tree_node) -> None:
        # made without empty members (a JSON object of the export holds none: :func:`_pruned`)
        node, out = tree_node.node, self.doc["nodes"][tree_node.index]
        if tree_node.children:
            out["children"] = [c.index for c in tree_node.children]
        role = node_role(tree_node)
        extras: dict[str, Any] = {Key.TYPE: role, Key.INDEX: tree_node.index}
        out["extras"] = extras
        if role in ROLE_TYPES and (int(ROLE_TYPES[role]) != int(node.node_type)
                                   or (role == Role.MESH and self.sod.meshes is not None)):  # 1.0: 0 or 1
            extras[Key.NODE_TYPE] = int(node.node_type)
        if node.mesh_name:
            extras[Key.MESH_NAME] = node.mesh_name
        if node.name and self.name_counts[node.name] > 1:
            extras[Key.NAME] = node.name
        if node.emitter:
            extras[Key.EMITTER] = node.emitter
        notes: list[str] = []
        if tree_node.orphan:
            notes.append(f"parent {node.parent!r} not found: made a root")
        if tree_node.cycle:
            notes.append(f"parent {node.parent!r} closes a cycle: made a root")
        if (tree_node.orphan or tree_node.cycle) and node.parent:
            extras[Key.PARENT] = node.parent
        i = tree_node.index
        finite, off, exact, (t, r, s) = self.node_facts[i]
        if not finite:
            notes.append("non-finite transform: replaced by the identity")
        else:
            if off:
                notes.append(f"transform is not rotation and scale (off by {self.residual[i]:.3g}): nearest one used")
            if t is not None:
                out["translation"] = t
            if r is not None:
                out["rotation"] = r
            if s is not None:
                out["scale"] = s
        if not exact:
            extras[Key.MATRIX] = self.matrix_hints[i]
        mesh = node_mesh(self.sod, node)
        if mesh is not None:
            if id(mesh) not in self.mesh_of:
                self.mesh_of[id(mesh)] = self.mesh(mesh.name or node.name, mesh, notes)
            mesh_index = self.mesh_of[id(mesh)]
            if mesh_index is not None:
                out["mesh"] = mesh_index
        if notes:
            extras["sod_notes"] = notes
            self.notes.extend(f"node {tree_node.index} {node.name!r}: {n}" for n in notes)

    def mesh(self, name: str, mesh: Mesh, notes: list[str]) -> int | None:
        primitives = []
        groups, triangles = self.groups_of[id(mesh)]
        for g, (group, tris) in enumerate(zip(groups, triangles)):
            notes.extend((f"vertex-lighting group {g}: {n}" if mesh.polygons is None else f"polygons: {n}")
                         for n in tris.notes())
            if not len(tris.indices):
                continue
            attributes = {"POSITION": self.blob.accessor(
                tris.positions * _MIRROR_X, "VEC3", target=ARRAY_BUFFER, bounds=True)}
            if tris.texcoords is not None:
                attributes["TEXCOORD_0"] = self.blob.accessor(tris.texcoords, "VEC2", target=ARRAY_BUFFER)
            sod_index = np.empty((len(tris.source_vertices), 2), "<u2")
            sod_index[:, 0], sod_index[:, 1] = tris.source_vertices, tris.source_texcoords
            attributes[INDEX_ATTRIBUTE] = self.blob.accessor(sod_index, "VEC2", target=ARRAY_BUFFER)
            indices = self.blob.accessor(tris.indices.reshape(-1), "SCALAR", target=ELEMENT_ARRAY_BUFFER)
            material = self.material(group.lighting_material, mesh)
            primitives.append({"attributes": attributes, "indices": indices, "mode": TRIANGLES, "material": material})
            self.vertices += len(tris.positions)
            self.triangles += len(tris.indices)
        if not primitives:
            notes.append("mesh has no triangles: exported as an empty node")
            return None
        meshes = self.doc["meshes"]
        out = {"primitives": primitives, "extras": _pruned(_json_value(_mesh_hints(mesh, groups)))}
        if name:
            out["name"] = name
        meshes.append(out)
        return len(meshes) - 1

    # -- materials and textures ------------------------------------------------------------

    def material(self, lighting_name: str, mesh: Mesh) -> int:
        texture = diffuse_texture(mesh)
        blend = (mesh.texture_material or "default").lower()
        double = mesh.cull_type is not None and mesh.cull_type == CullType.NONE  # versions without one cull
        key = (lighting_name, texture, blend, double)
        if key in self.materials:
            return self.materials[key]
        lm = self.lighting.get(lighting_name)
        pbr: dict[str, Any] = {}
        extras: dict[str, Any] = {Key.TEXTURE_MATERIAL: mesh.texture_material}
        extensions: dict[str, Any] = {}
        if lm is not None:
            model = lighting_model(lm, self.sod.version)  # what the stored byte means in this version
            pbr["baseColorFactor"] = base_colour(lm.diffuse)
            pbr["metallicFactor"] = 0.0
            pbr["roughnessFactor"] = roughness(model, lm.specular_power)
            if model == LightingModel.CONSTANT:
                extensions[_UNLIT] = {}
            extras[Key.LIGHTING_MATERIAL] = _json_value(_lighting_values(lm, self.sod.version))
        else:
            pbr["baseColorFactor"] = [1.0, 1.0, 1.0, 1.0]
            pbr["metallicFactor"] = 0.0
            pbr["roughnessFactor"] = 1.0
            if lighting_name:
                extras[Key.LIGHTING_MATERIAL_MISSING] = True  # shared by name across files
        if texture:
            extras[Key.TEXTURE] = texture
            index = self.texture(texture)
            if index is not None:
                pbr["baseColorTexture"] = {"index": index, "texCoord": 0}
        if mesh.textures is not None and len(mesh.textures) > 1:
            extras[Key.BUMP_TEXTURE] = mesh.textures[1].name
        material = {"name": lighting_name or "default", "pbrMetallicRoughness": pbr, "emissiveFactor": [0.0, 0.0, 0.0],
                    "alphaMode": alpha_mode(blend), "doubleSided": double, "extras": _pruned(extras)}
        if extensions:
            material["extensions"] = extensions
        if blend == "cutout":
            material["alphaCutoff"] = 0.5
        materials = self.doc["materials"]
        materials.append(material)
        self.materials[key] = len(materials) - 1
        return self.materials[key]

    def texture(self, name: str) -> int | None:
        key = name.lower()
        if key in self.images:
            return self.images[key]
        self.images[key] = None
        if not self.textures.given:
            return None
        png = _png(self.textures, name)
        if isinstance(png, str):
            self.notes.append(png)
            return None
        image: dict[str, Any] = {"name": name, "mimeType": "image/png"}
        if self.binary:
            image["bufferView"] = self.blob.view(png)
        else:
            file_name = self.side_file(safe_name(name) + ".png")
            self.files[file_name] = png
            image["uri"] = urllib.parse.quote(file_name)
        doc = self.doc
        if not doc["samplers"]:
            doc["samplers"].append({"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497})
        doc["images"].append(image)
        doc["textures"].append({"sampler": 0, "source": len(doc["images"]) - 1, "name": name})
        self.images[key] = len(doc["textures"]) - 1
        return self.images[key]

    def side_file(self, wanted: str) -> str:
        """A file name beside the main file, unique within this export."""
        stem, dot, ext = wanted.rpartition(".")
        taken = {n.lower() for n in self.files} | {self.name.lower() + ".gltf", self.name.lower() + ".bin"}
        candidate, n = wanted, 1
        while candidate.lower() in taken:
            n += 1
            candidate = f"{stem}_{n}{dot}{ext}"
        return candidate

    # -- animation -------------------------------------------------------------------------

    def animations(self) -> list[dict[str, Any]]:
        """The glTF animations; returns every channel's entry for the root's hints."""
        empty = 0
        entries: list[dict[str, Any]] = []
        targets_of = channel_targets(self.sod)
        for c, channel in enumerate(self.sod.animation_channels or []):
            keys = np.asarray(channel.keys, dtype=np.float64)
            exact = np.asarray(channel.keys)
            entry: dict[str, Any] = _json_value({"node": channel.node, "period": float(channel.period),
                                                 "type": _enum_word(channel.channel_type)})
            entry.update(animation=None, keys=None)
            entries.append(entry)
            where = f"animation channel {c} ({channel.node!r})"
            if len(keys) == 0:
                empty += 1
                continue
            target = targets_of[c]
            if target is None:
                self.notes.append(f"{where}: no node of that name: skipped")
                entry["keys"] = self.blob.view(exact.tobytes())
                continue
            if self.name_counts[channel.node] > 1:
                self.notes.append(f"{where}: {self.name_counts[channel.node]} nodes have that name: the first is animated")
            times = self.key_times(len(keys), float(channel.period), where)
            if channel.channel_type == ChannelType.MATRIX:  # decomposed with the nodes (transforms)
                bad = ~np.all(np.isfinite(keys.reshape(-1, 4, 3)), axis=(1, 2))
                if bad.any():
                    self.notes.append(f"{where}: {count(int(bad.sum()), 'non-finite key')} replaced by the identity")
                t, r, s = self.channel_trs[c]
                outputs = {"translation": (t, "VEC3"), "rotation": (r, "VEC4"), "scale": (s, "VEC3")}
                kind = "matrix"
                if self.keys_back[c][:-1].astype("<f4").tobytes() != exact.astype("<f4").tobytes():
                    entry["keys"] = self.blob.view(exact.tobytes())
            elif channel.channel_type == ChannelType.SCALE:
                keys = keys.reshape(-1)
                bad = ~np.isfinite(keys)
                if bad.any():
                    self.notes.append(f"{where}: {count(int(bad.sum()), 'non-finite key')} replaced by 1")
                    keys[bad] = 1.0
                    entry["keys"] = self.blob.view(exact.tobytes())
                keys = np.concatenate([keys, keys[:1]])
                outputs = {"scale": (np.repeat(keys[:, None], 3, axis=1), "VEC3")}
                kind = "scale"
            else:  # pragma: no cover - the schema cannot parse other channel types
                self.notes.append(f"{where}: channel type {int(channel.channel_type)} is not known: skipped")
                continue
            time_accessor = self.blob.accessor(times, "SCALAR", bounds=True)
            samplers: list[dict[str, Any]] = []
            targets: list[dict[str, Any]] = []
            animation: dict[str, Any] = {"name": f"{channel.node} {kind}", "channels": targets, "samplers": samplers}
            for path, (values, kind_of) in outputs.items():
                samplers.append({"input": time_accessor, "interpolation": "LINEAR",
                                 "output": self.blob.accessor(values.astype("<f4"), kind_of)})
                targets.append({"sampler": len(samplers) - 1, "target": {"node": target, "path": path}})
            if entry["keys"] is not None:
                animation["extras"] = {Key.KEYS: entry["keys"]}
            entry["animation"] = len(self.doc["animations"])
            self.doc["animations"].append(animation)
        if empty:
            self.notes.append(f"{count(empty, 'animation channel')} with no keys: skipped")
        return entries

    def key_times(self, n: int, period: float, where: str) -> np.ndarray:
        """``n + 1`` strictly increasing float32 times: the keys, then the loop's closing key."""
        times = key_times(n, period)
        if times is None:
            self.notes.append(f"{where}: period {period!r} cannot space {count(n, 'key')}: 1/30 s apart instead")
            times = (np.arange(n + 1) * FALLBACK_KEY_SPACING).astype("<f4")
        return times

    # -- output ----------------------------------------------------------------------------

    def finish(self) -> dict[str, Any]:
        """Write the main file (and the ``.bin``) into :attr:`files`; the glTF JSON written."""
        doc = self.doc
        data = bytes(self.blob.data) + b"\0" * (-len(self.blob.data) % 4)
        if not data:  # a model without geometry or keys: no buffer at all
            doc["bufferViews"], doc["accessors"] = [], []
        elif self.binary:
            doc["buffers"] = [{"byteLength": len(data)}]
        else:
            bin_name = self.name + ".bin"
            doc["buffers"] = [{"uri": urllib.parse.quote(bin_name), "byteLength": len(data)}]
            self.files[bin_name] = data
        # every object is made without empty members, the scenes' too (a model without nodes)
        doc["scenes"] = _pruned(doc["scenes"])
        document = {"asset": self.asset, "scene": 0, **{name: items for name, items in doc.items() if items}}
        if self.binary:
            text = json.dumps(document, allow_nan=False, separators=(",", ":"), check_circular=False)  # (made here: no cycle)
            self.files = {self.name + ".glb": glb(text.encode("utf-8"), data or None)}
        else:
            text = json.dumps(document, allow_nan=False, check_circular=False)
            self.files = {self.name + ".gltf": text.encode("utf-8"), **self.files}
        return document


def _shortest_paths(r: np.ndarray) -> np.ndarray:
    """Quaternion keys ``(n, 4)`` with each one's sign chosen so that it is on the shortest path
    from the one before it (a non-negative dot product), the first kept as it is.

    Key ``q`` is flipped when its dot product with key ``q - 1`` *as written* is negative, so
    the flips multiply along runs of non-zero dot products; a dot product of 0 (or NaN) keeps
    its key as it is and starts a new run."""
    r = np.array(r, dtype=np.float64)
    if len(r) < 2:
        return r
    dots = np.einsum("ij,ij->i", r[:-1], r[1:])
    if not np.all(np.isfinite(dots) & (dots != 0)):  # zeros and NaN: the runs, one key at a time
        for q in range(1, len(r)):
            if np.dot(r[q - 1], r[q]) < 0:
                r[q] = -r[q]
        return r
    signs = np.concatenate([[1.0], np.cumprod(np.sign(dots))])
    return r * signs[:, None]


def _enum_word(value: Any) -> Any:
    return value.name.lower() if hasattr(value, "name") else int(value)


def _lighting_values(lm: LightingMaterial, version: str) -> dict[str, Any]:
    """A lighting material's values for the extras; its lighting model as what the byte means
    in ``version`` (:func:`~sodschema.gltf.contract.model_word`)."""
    return {"ambient": lm.ambient, "diffuse": lm.diffuse, "specular": lm.specular,
            "specular_power": lm.specular_power, "lighting_model": model_word(lm, version), "extra": lm.extra}


def _mesh_hints(mesh: Mesh, groups: list) -> dict[str, Any]:
    """The mesh's ``extras``: the SOD fields glTF has no place for, and the vertices no triangle
    uses. ``groups`` are its faces as vertex-lighting groups (:func:`~sodschema.semantics.scene.mesh_groups`)."""
    extras: dict[str, Any] = {Key.GROUPS: [g.lighting_material for g in groups],
                              Key.VERTEX_COUNT: len(mesh.vertices), Key.TEXCOORD_COUNT: len(mesh.texcoords)}
    if mesh.texture_material is not None:
        extras[Key.TEXTURE_MATERIAL] = mesh.texture_material
    if mesh.cull_type is not None:
        extras[Key.CULL_TYPE] = _enum_word(mesh.cull_type)
    if mesh.name is not None:
        extras[Key.NAME] = mesh.name
    if mesh.polygons is not None:
        corners = [np.asarray(p.corners).reshape(-1, 2) for p in mesh.polygons]
        extras[Key.POLYGONS] = [len(c) for c in corners]
        short = [(i, c.reshape(-1).tolist()) for i, c in enumerate(corners) if len(c) < 3]
        if short:
            extras[Key.SHORT_POLYGONS] = records(Key.SHORT_POLYGONS, short)
    for key, array in ((Key.UNUSED_VERTICES, mesh.vertices), (Key.UNUSED_TEXCOORDS, mesh.texcoords)):
        axis = 0 if key == Key.UNUSED_VERTICES else 1
        used = np.zeros(len(array), bool)
        for group in groups:
            index = np.asarray(group.faces, np.int64)[:, :, axis].reshape(-1)
            used[index[index < len(array)]] = True
        if not used.all():
            extras[key] = records(key, [(int(i), np.asarray(array[i], np.float64).tolist())
                                        for i in np.flatnonzero(~used)])
    if mesh.mesh_flags is not None:
        extras[Key.MESH_FLAGS] = mesh.mesh_flags
    if mesh.textures is not None:
        extras[Key.TEXTURES] = records(Key.TEXTURES, [(t.name, t.flags) for t in mesh.textures])
    if mesh.assimilation_texture is not None:
        extras[Key.ASSIMILATION_TEXTURE] = mesh.assimilation_texture
    if mesh.texture_trailer is not None:
        extras[Key.TEXTURE_TRAILER] = mesh.texture_trailer
    if mesh.end_indices is not None and len(mesh.end_indices):
        extras[Key.END_INDICES] = np.asarray(mesh.end_indices).tolist()
    return extras


def to_gltf(sod: Sod, *, binary: bool = False, name: str = "model",
            textures: PathLike | Sequence[PathLike] | None = None,
            lod: LodChoice = "best", overlays: bool = False, view_only: bool = False) -> GltfExport:
    """Export ``sod`` in memory. ``name`` is the stem of the files (``model.gltf``, ``model.bin``).

    ``textures`` is a folder (or several, the first that has a name winning) to find
    ``<texture>.tga`` files in (:class:`~sodschema.game.texturefiles.TextureFolder`: the true-colour
    copy of a name over a palette one); found ones are written as PNG, and
    :attr:`GltfExport.sources` says which file each was.
    ``lod`` and ``overlays`` choose the view the default scene shows
    (:func:`~sodschema.semantics.scene.game_view`; by default the game's: the most detailed level, no
    overlays). Where that view leaves nodes out, scene 0 shows it through copies of its nodes
    (``extras.sod_view``) and scene 1 holds every node, so the file keeps the whole model;
    ``view_only`` writes the view alone instead (for viewers such as Blender 3.4, which show
    every scene at once), a model of only those nodes.
    Raises ``NotADirectoryError`` when ``textures`` is not a folder.
    """
    stem = safe_name(name)
    roots = sod.tree()
    shown = game_view(sod, lod=lod, overlays=overlays, tree=roots)
    if view_only and len(shown) < len(sod.nodes):
        sod = _only(sod, shown)
        shown = list(range(len(sod.nodes)))
        roots = sod.tree()
    return _Exporter(sod, stem, binary, TextureFolder(textures), shown, roots).run()


def _only(sod: Sod, kept: list[int]) -> Sod:
    """A shallow copy of ``sod`` holding only the nodes ``kept`` (and the channels of those)."""
    nodes = [sod.nodes[i] for i in kept]
    names = {node.name for node in nodes}
    shown = {id(mesh) for node in nodes if (mesh := node_mesh(sod, node)) is not None}
    return dataclasses.replace(
        sod, nodes=nodes,
        meshes=None if sod.meshes is None else [m for m in sod.meshes if id(m) in shown],
        animation_channels=None if sod.animation_channels is None else [
            c for c in sod.animation_channels if c.node in names])


def save_gltf(sod: Sod, path: PathLike, *, textures: PathLike | Sequence[PathLike] | None = None,
              binary: bool | None = None, lod: LodChoice = "best", overlays: bool = False,
              view_only: bool = False) -> GltfExport:
    """Export ``sod`` to ``path`` (``.glb`` is binary unless ``binary`` says otherwise).

    A ``.gltf`` gets its ``.bin`` and PNG textures beside it, each written atomically, under
    names checked to stay in that folder; the main file is written last, so it never points
    at files not yet written.
    """
    target = Path(path)
    if binary is None:
        binary = target.suffix.lower() == ".glb"
    result = to_gltf(sod, binary=binary, name=target.stem, textures=textures, lod=lod, overlays=overlays,
                     view_only=view_only)
    folder = target.parent
    names = list(result.files)
    for side in names[1:]:
        atomic_write(path_inside(folder, side), result.files[side])
    atomic_write(target, result.files[names[0]])
    return result
