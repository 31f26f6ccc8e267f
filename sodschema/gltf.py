"""Export a SOD model to glTF 2.0 (``.gltf`` with a ``.bin`` beside it, or one ``.glb``).

Needs the ``gltf`` extra (``pip install sodschema[gltf]``: pygltflib, and Pillow for textures).

What goes where:

* every SOD node becomes one glTF node, in file order (glTF node ``i`` is ``sod.nodes[i]``),
  linked as :meth:`Sod.tree` links them; the roots are the scene's nodes. Each node carries
  ``extras.sod_type`` (its :class:`~sodschema.scene.Role`: ``mesh``, ``hardpoint``,
  ``damage point``, ``sprite``, ``emitter``, ``lod``, ``null``, ...) and, for emitters,
  ``extras.sod_emitter``. Hardpoints, damage points, sprites and emitters are empty nodes.
* a mesh node gets one glTF mesh with one primitive per vertex-lighting group. A SOD face
  corner has a position index and a separate texture-coordinate index, glTF one index per
  vertex, so every distinct (position, texcoord) pair used by the group becomes one vertex.
* each (lighting material, texture, texture material, culling) combination used becomes one
  glTF material named after the lighting material: diffuse -> ``baseColorFactor``, the phong
  exponent -> ``roughnessFactor`` (``sqrt(2 / (power + 2))``), not metallic, the constant
  model -> ``KHR_materials_unlit``, blended texture materials -> ``alphaMode``, no culling ->
  ``doubleSided``. The SOD values themselves are kept in ``extras.sod_lighting_material``,
  the lighting material as the JSON form writes it (:func:`sodschema.jsonform.record_to_json`).
* textures are referenced by name (``extras.sod_texture`` of the material). With a texture
  folder, ``<name>.tga`` is looked up there (case-insensitively, in the folder and below; a
  name with a folder part or a ``.tga`` ending is also tried without them) and written as PNG: beside a ``.gltf`` under a :func:`~sodschema.outputs.safe_name`, inside a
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

import io
import math
import os
import re
import struct
import urllib.parse
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

import numpy as np

from . import __version__
from .model import ChannelType, CullType, LightingMaterial, LightingModel, Mesh, Sod
from .outputs import atomic_write, path_inside, safe_name
from .jsonform import record_to_json
from .scene import blending, diffuse_texture, group_triangles, lighting_model, node_role

try:
    import pygltflib as gl
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError("sodschema.gltf needs pygltflib: pip install 'sodschema[gltf]'") from exc

__all__ = ["GltfExport", "to_gltf", "save_gltf", "mirror_matrix", "decompose"]

PathLike = Union[str, "os.PathLike[str]"]

_MIRROR = np.diag([-1.0, 1.0, 1.0, 1.0])
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963
_FLOAT, _UNSIGNED_SHORT, _UNSIGNED_INT = 5126, 5123, 5125
_UNLIT = "KHR_materials_unlit"
_ALPHA_MODES = {"opaque": "OPAQUE", "blended": "BLEND", "additive": "BLEND", "cutout": "MASK"}
"""glTF's alpha mode for each way a texture material is drawn (:func:`sodschema.scene.blending`)."""


@dataclass
class GltfExport:
    """The result of an export: the glTF document, the files it consists of, what was changed."""

    document: Any
    """The ``pygltflib.GLTF2`` document."""
    files: dict[str, bytes]
    """File name -> bytes, the main file first (one ``.glb``; or ``.gltf``, ``.bin`` and PNGs)."""
    notes: list[str] = field(default_factory=list)
    """What was skipped, replaced or not found, one line each."""
    vertices: int = 0
    """glTF vertices written (summed over primitives)."""
    triangles: int = 0
    """Triangles written."""


def mirror_matrix(local_transform: np.ndarray) -> np.ndarray:
    """A SOD MATRIX34 as the column-major 4x4 glTF matrix of the X-mirrored frame (16 floats).

    The rows RIGHT, UP, FRONT, POSITION are the images of the unit axes and the origin (row
    vectors), so as column vectors they are the first three columns and the translation;
    read column-major, that 4x4 is the MATRIX34 with a fourth column ``0 0 0 1``.
    """
    m = np.eye(4)
    m[:, :3] = np.asarray(local_transform, dtype=np.float64).reshape(4, 3)
    return (_MIRROR @ m @ _MIRROR).reshape(16)


def decompose(local_transforms: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Translation, rotation (unit quaternions x y z w), scale of MATRIX34s, in the glTF frame.

    Works on a stack ``(n, 4, 3)``. The rotation is the nearest one to the 3x3 part (polar
    decomposition); the last array holds, per matrix, how far ``T R S`` is from the input
    (0 for every orthogonal matrix, also mirrored ones: a reflection is a negative scale).
    """
    m = np.asarray(local_transforms, dtype=np.float64).reshape(-1, 4, 3)
    linear = np.swapaxes(m[:, :3, :], 1, 2)  # column vectors: columns right, up, front
    flip = np.diag([-1.0, 1.0, 1.0])
    linear = flip @ linear @ flip
    translation = m[:, 3, :] * np.array([-1.0, 1.0, 1.0])
    u, _, vt = np.linalg.svd(linear)
    rotation = u @ vt
    improper = np.linalg.det(rotation) < 0
    u[improper, :, 2] *= -1  # make a proper rotation; the reflection goes into the scale
    rotation = u @ vt
    scale = np.einsum("nji,nji->ni", rotation, linear)  # diag(R^T L)
    residual = np.abs(rotation * scale[:, None, :] - linear).max(axis=(1, 2))
    return translation, _quaternions(rotation), scale, residual


def _quaternions(r: np.ndarray) -> np.ndarray:
    """Unit quaternions (x, y, z, w) of proper rotation matrices ``(n, 3, 3)``."""
    q = np.empty((len(r), 4))
    for i, m in enumerate(r):
        trace = m[0, 0] + m[1, 1] + m[2, 2]
        if trace > 0:
            s = 2.0 * math.sqrt(1.0 + trace)
            q[i] = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
        elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
            s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
            q[i] = [s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
        elif m[1, 1] > m[2, 2]:
            s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
            q[i] = [(m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
        else:
            s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
            q[i] = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 3] < 0] *= -1
    return q


def _json_value(value: Any) -> Any:
    """A value for ``extras``: JSON has no NaN or infinity, so those become strings."""
    if isinstance(value, dict):
        return {k: _json_value(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return [_json_value(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [_json_value(v) for v in value]
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return f if math.isfinite(f) else repr(f)
    if isinstance(value, np.integer):
        return int(value)
    return value


class _Blob:
    """The one binary buffer and its buffer views and accessors."""

    def __init__(self, doc: Any) -> None:
        self.doc = doc
        self.data = bytearray()

    def view(self, payload: bytes, target: int | None = None) -> int:
        self.data.extend(b"\0" * (-len(self.data) % 4))
        self.doc.bufferViews.append(gl.BufferView(buffer=0, byteOffset=len(self.data),
                                                  byteLength=len(payload), target=target))
        self.data.extend(payload)
        return len(self.doc.bufferViews) - 1

    def accessor(self, array: np.ndarray, kind: str, *, target: int | None = None, bounds: bool = False) -> int:
        if array.dtype.kind == "f":
            array, component = np.ascontiguousarray(array, dtype="<f4"), _FLOAT
        elif array.max(initial=0) < 0xFFFF:
            array, component = np.ascontiguousarray(array, dtype="<u2"), _UNSIGNED_SHORT
        else:
            array, component = np.ascontiguousarray(array, dtype="<u4"), _UNSIGNED_INT
        view = self.view(array.tobytes(), target)
        flat = array.reshape(len(array), -1)
        accessor = gl.Accessor(bufferView=view, componentType=component, count=len(array), type=kind)
        if bounds:
            accessor.min = [_number(v) for v in flat.min(axis=0)]
            accessor.max = [_number(v) for v in flat.max(axis=0)]
        self.doc.accessors.append(accessor)
        return len(self.doc.accessors) - 1


def _number(value: Any) -> float | int:
    return int(value) if isinstance(value, np.integer) else float(value)


def _texture_keys(name: str) -> list[str]:
    """Lower-case stems to look a texture name up by: the name, then its last path component,
    each also without a ``.tga`` ending (names such as ``ships\\hull.tga`` occur; validate
    warns about them). Only files found under the texture folder are ever read."""
    keys: list[str] = []
    for candidate in (name, re.split(r"[\\/]", name)[-1]):
        low = candidate.lower()
        for key in (low, low[:-4] if low.endswith(".tga") else low):
            if key and key not in keys:
                keys.append(key)
    return keys


class _TextureFolder:
    """``<name>.tga`` files under a folder, found by name case-insensitively."""

    def __init__(self, folder: PathLike | None) -> None:
        self.files: dict[str, Path] = {}
        self.given = folder is not None
        if folder is not None:
            root = Path(folder)
            if not root.is_dir():
                raise NotADirectoryError(f"texture folder {root} is not a folder")
            for path in sorted(root.rglob("*")):
                if path.suffix.lower() == ".tga" and path.is_file():
                    self.files.setdefault(path.stem.lower(), path)

    def png(self, name: str) -> bytes | str:
        """The texture as PNG bytes, or why not (a string)."""
        path = next((self.files[c] for c in _texture_keys(name) if c in self.files), None)
        if path is None:
            return f"texture {name!r}: no {name}.tga in the texture folder"
        try:
            from PIL import Image
        except ImportError:  # pragma: no cover - Pillow is part of the extra
            return f"texture {name!r}: writing PNG needs Pillow (pip install 'sodschema[gltf]')"
        try:
            with Image.open(path) as image:
                image.load()
                converted = image.convert("RGBA" if "A" in image.getbands() else "RGB")
            out = io.BytesIO()
            converted.save(out, format="PNG")
            return out.getvalue()
        except Exception as exc:  # noqa: BLE001  (Pillow raises many kinds for a broken file)
            return f"texture {name!r}: {path.name} could not be read ({type(exc).__name__}: {exc})"


class _Exporter:
    def __init__(self, sod: Sod, name: str, binary: bool, textures: _TextureFolder) -> None:
        self.sod, self.name, self.binary, self.textures = sod, name, binary, textures
        self.doc = gl.GLTF2(scene=0)
        self.doc.asset = gl.Asset(generator=f"sodschema {__version__} (pygltflib)", version="2.0")
        self.blob = _Blob(self.doc)
        self.notes: list[str] = []
        self.files: dict[str, bytes] = {}
        self.materials: dict[tuple, int] = {}
        self.images: dict[str, int | None] = {}  # texture name (lowercase) -> glTF texture index
        self.lighting = {m.name: m for m in reversed(sod.lighting_materials)}  # first wins
        self.vertices = self.triangles = 0

    # -- nodes and meshes ------------------------------------------------------------------

    def run(self) -> GltfExport:
        sod, doc = self.sod, self.doc
        doc.nodes = [gl.Node(name=node.name) for node in sod.nodes]
        roots = sod.tree()
        for root in roots:
            for _, tree_node in root.walk():
                self.node(tree_node)
        doc.scenes = [gl.Scene(name=self.name, nodes=[r.index for r in roots])]
        self.animations()
        doc.asset.extras = {
            "sod_version": sod.version,
            "sod_magic": sod.magic,
            "sod_conversion": "X mirrored (SOD is left-handed), corner order kept (fronts become "
                              "counter-clockwise), texture coordinates as stored",
        }
        if self.notes:
            doc.asset.extras["sod_notes"] = self.notes
        if any(_UNLIT in (m.extensions or {}) for m in doc.materials):
            doc.extensionsUsed = [_UNLIT]
        self.finish()
        return GltfExport(doc, self.files, self.notes, self.vertices, self.triangles)

    def node(self, tree_node) -> None:
        node, out = tree_node.node, self.doc.nodes[tree_node.index]
        out.children = [c.index for c in tree_node.children]
        role = node_role(tree_node)
        out.extras = {"sod_type": role}
        if node.emitter is not None:
            out.extras["sod_emitter"] = node.emitter
        notes: list[str] = []
        if tree_node.orphan:
            notes.append(f"parent {node.parent!r} not found: made a root")
        if tree_node.cycle:
            notes.append(f"parent {node.parent!r} closes a cycle: made a root")
        transform = np.asarray(node.local_transform, dtype=np.float64)
        if not np.all(np.isfinite(transform)):
            notes.append("non-finite transform: replaced by the identity")
        else:
            t, r, s, residual = decompose(transform)
            if residual[0] > 1e-4:
                notes.append(f"transform is not rotation and scale (off by {residual[0]:.3g}): nearest one used")
            if not np.allclose(t[0], 0):
                out.translation = t[0].tolist()
            if not np.allclose(r[0], [0, 0, 0, 1]):
                out.rotation = r[0].tolist()
            if not np.allclose(s[0], 1):
                out.scale = s[0].tolist()
        if node.mesh is not None:
            mesh_index = self.mesh(node.name, node.mesh, notes)
            if mesh_index is not None:
                out.mesh = mesh_index
        if notes:
            out.extras["sod_notes"] = notes
            self.notes.extend(f"node {tree_node.index} {node.name!r}: {n}" for n in notes)

    def mesh(self, name: str, mesh: Mesh, notes: list[str]) -> int | None:
        primitives = []
        for g, group in enumerate(mesh.vertex_lighting_groups):
            tris = group_triangles(mesh, group)
            notes.extend(f"vertex-lighting group {g}: {n}" for n in tris.notes())
            if not len(tris.indices):
                continue
            attributes = gl.Attributes(POSITION=self.blob.accessor(
                tris.positions * np.array([-1, 1, 1], "<f4"), "VEC3", target=_ARRAY_BUFFER, bounds=True))
            if tris.texcoords is not None:
                attributes.TEXCOORD_0 = self.blob.accessor(tris.texcoords, "VEC2", target=_ARRAY_BUFFER)
            indices = self.blob.accessor(tris.indices.reshape(-1), "SCALAR", target=_ELEMENT_ARRAY_BUFFER)
            material = self.material(group.lighting_material, mesh)
            primitives.append(gl.Primitive(attributes=attributes, indices=indices, material=material))
            self.vertices += len(tris.positions)
            self.triangles += len(tris.indices)
        if not primitives:
            notes.append("mesh has no triangles: exported as an empty node")
            return None
        extras = {"sod_texture_material": mesh.texture_material, "sod_cull_type": _enum_word(mesh.cull_type)}
        self.doc.meshes.append(gl.Mesh(name=name, primitives=primitives, extras=_json_value(extras)))
        return len(self.doc.meshes) - 1

    # -- materials and textures ------------------------------------------------------------

    def material(self, lighting_name: str, mesh: Mesh) -> int:
        texture = diffuse_texture(mesh)
        blend = blending(mesh)
        double = mesh.cull_type == CullType.NONE
        key = (lighting_name, texture, blend, double)
        if key in self.materials:
            return self.materials[key]
        lm = self.lighting.get(lighting_name)
        pbr = gl.PbrMetallicRoughness(metallicFactor=0.0)
        extras: dict[str, Any] = {"sod_texture_material": mesh.texture_material}
        extensions: dict[str, Any] = {}
        if lm is not None:
            pbr.baseColorFactor = [_unit(c, 1.0) for c in lm.diffuse] + [1.0]
            model = lighting_model(lm, self.sod.version)  # what the stored byte means in this version
            pbr.roughnessFactor = _roughness(lm, model)
            if model == LightingModel.CONSTANT:
                extensions[_UNLIT] = {}
            extras["sod_lighting_material"] = record_to_json(lm, self.sod.version)
        else:
            pbr.baseColorFactor = [1.0, 1.0, 1.0, 1.0]
            pbr.roughnessFactor = 1.0
            if lighting_name:
                extras["sod_lighting_material_missing"] = True  # shared by name across files
        if texture:
            extras["sod_texture"] = texture
            index = self.texture(texture)
            if index is not None:
                pbr.baseColorTexture = gl.TextureInfo(index=index)
        if mesh.textures is not None and len(mesh.textures) > 1:
            extras["sod_bump_texture"] = mesh.textures[1].name
        material = gl.Material(
            name=lighting_name or "default",
            pbrMetallicRoughness=pbr,
            alphaMode=_ALPHA_MODES[blend],
            doubleSided=double,
            extras=extras,
            extensions=extensions,
        )
        if blend == "cutout":
            material.alphaCutoff = 0.5
        self.doc.materials.append(material)
        self.materials[key] = len(self.doc.materials) - 1
        return self.materials[key]

    def texture(self, name: str) -> int | None:
        key = name.lower()
        if key in self.images:
            return self.images[key]
        self.images[key] = None
        if not self.textures.given:
            return None
        png = self.textures.png(name)
        if isinstance(png, str):
            self.notes.append(png)
            return None
        image = gl.Image(name=name, mimeType="image/png")
        if self.binary:
            image.bufferView = self.blob.view(png)
        else:
            file_name = self.side_file(safe_name(name) + ".png")
            self.files[file_name] = png
            image.uri = urllib.parse.quote(file_name)
        if not self.doc.samplers:
            self.doc.samplers.append(gl.Sampler(magFilter=9729, minFilter=9987, wrapS=10497, wrapT=10497))
        self.doc.images.append(image)
        self.doc.textures.append(gl.Texture(sampler=0, source=len(self.doc.images) - 1, name=name))
        self.images[key] = len(self.doc.textures) - 1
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

    def animations(self) -> None:
        first_of: dict[str, int] = {}
        counts: dict[str, int] = {}
        for i, node in enumerate(self.sod.nodes):
            first_of.setdefault(node.name, i)
            counts[node.name] = counts.get(node.name, 0) + 1
        empty = 0
        for c, channel in enumerate(self.sod.animation_channels):
            keys = np.asarray(channel.keys, dtype=np.float64)
            where = f"animation channel {c} ({channel.node!r})"
            if len(keys) == 0:
                empty += 1
                continue
            target = first_of.get(channel.node)
            if target is None:
                self.notes.append(f"{where}: no node of that name: skipped")
                continue
            if counts[channel.node] > 1:
                self.notes.append(f"{where}: {counts[channel.node]} nodes have that name: the first is animated")
            times = self.key_times(len(keys), float(channel.period), where)
            if channel.channel_type == ChannelType.MATRIX:
                keys = keys.reshape(-1, 4, 3)
                bad = ~np.all(np.isfinite(keys), axis=(1, 2))
                if bad.any():
                    self.notes.append(f"{where}: {int(bad.sum())} non-finite key(s) replaced by the identity")
                    keys[bad] = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 0]])
                keys = np.concatenate([keys, keys[:1]])
                t, r, s, _ = decompose(keys)
                for q in range(1, len(r)):  # shortest path between neighbouring keys
                    if np.dot(r[q - 1], r[q]) < 0:
                        r[q] = -r[q]
                outputs = {"translation": (t, "VEC3"), "rotation": (r, "VEC4"), "scale": (s, "VEC3")}
                kind = "matrix"
            elif channel.channel_type == ChannelType.SCALE:
                keys = keys.reshape(-1)
                bad = ~np.isfinite(keys)
                if bad.any():
                    self.notes.append(f"{where}: {int(bad.sum())} non-finite key(s) replaced by 1")
                    keys[bad] = 1.0
                keys = np.concatenate([keys, keys[:1]])
                outputs = {"scale": (np.repeat(keys[:, None], 3, axis=1), "VEC3")}
                kind = "scale"
            else:  # pragma: no cover - the schema cannot parse other channel types
                self.notes.append(f"{where}: channel type {int(channel.channel_type)} is not known: skipped")
                continue
            time_accessor = self.blob.accessor(times, "SCALAR", bounds=True)
            animation = gl.Animation(name=f"{channel.node} {kind}")
            for path, (values, kind_of) in outputs.items():
                animation.samplers.append(gl.AnimationSampler(
                    input=time_accessor, output=self.blob.accessor(values.astype("<f4"), kind_of),
                    interpolation="LINEAR"))
                animation.channels.append(gl.AnimationChannel(
                    sampler=len(animation.samplers) - 1, target=gl.AnimationChannelTarget(node=target, path=path)))
            self.doc.animations.append(animation)
        if empty:
            self.notes.append(f"{empty} animation channel(s) with no keys: skipped")

    def key_times(self, n: int, period: float, where: str) -> np.ndarray:
        """``n + 1`` strictly increasing float32 times: the keys, then the loop's closing key."""
        times = (np.arange(n + 1) * (period / n)).astype("<f4") if math.isfinite(period) and period > 0 else None
        if times is None or not np.all(np.diff(times) > 0):
            self.notes.append(f"{where}: period {period!r} cannot space {n} key(s): 1/30 s apart instead")
            times = (np.arange(n + 1) / 30.0).astype("<f4")
        return times

    # -- output ----------------------------------------------------------------------------

    def finish(self) -> None:
        doc = self.doc
        data = bytes(self.blob.data) + b"\0" * (-len(self.blob.data) % 4)
        if not data:  # a model without geometry or keys: no buffer at all
            doc.bufferViews, doc.accessors = [], []
        if self.binary:
            if data:
                doc.buffers = [gl.Buffer(byteLength=len(data))]
                doc.set_binary_blob(data)
                main = b"".join(doc.save_to_bytes())
            else:  # pygltflib always adds a BIN chunk, and an empty one is invalid
                main = _glb_without_buffer(doc.to_json(allow_nan=False, separators=(",", ":")))
            self.files = {self.name + ".glb": main}
            return
        if data:
            bin_name = self.name + ".bin"
            doc.buffers = [gl.Buffer(uri=urllib.parse.quote(bin_name), byteLength=len(data))]
            self.files[bin_name] = data
        main = doc.to_json(allow_nan=False).encode("utf-8")
        self.files = {self.name + ".gltf": main, **self.files}


def _glb_without_buffer(json_text: str) -> bytes:
    """A GLB of a JSON chunk alone (glTF 2.0, section 4.4: the BIN chunk is optional)."""
    chunk = json_text.encode("utf-8")
    chunk += b" " * (-len(chunk) % 4)
    return b"".join([b"glTF", struct.pack("<II", 2, 12 + 8 + len(chunk)),
                     struct.pack("<I", len(chunk)), b"JSON", chunk])


def _unit(value: Any, default: float) -> float:
    f = float(value)
    return min(1.0, max(0.0, f)) if math.isfinite(f) else default


def _roughness(lm: LightingMaterial, model: LightingModel | None) -> float:
    if model != LightingModel.PHONG:
        return 1.0
    power = float(lm.specular_power)
    if not math.isfinite(power) or power < 0:
        return 1.0
    return _unit(math.sqrt(2.0 / (power + 2.0)), 1.0)


def _enum_word(value: Any) -> Any:
    return value.name.lower() if hasattr(value, "name") else int(value)


def to_gltf(sod: Sod, *, binary: bool = False, name: str = "model", textures: PathLike | None = None) -> GltfExport:
    """Export ``sod`` in memory. ``name`` is the stem of the files (``model.gltf``, ``model.bin``).

    ``textures`` is a folder to find ``<texture>.tga`` files in; found ones are written as PNG.
    Raises ``NotADirectoryError`` when ``textures`` is not a folder.
    """
    stem = safe_name(name)
    return _Exporter(sod, stem, binary, _TextureFolder(textures)).run()


def save_gltf(sod: Sod, path: PathLike, *, textures: PathLike | None = None,
              binary: bool | None = None) -> GltfExport:
    """Export ``sod`` to ``path`` (``.glb`` is binary unless ``binary`` says otherwise).

    A ``.gltf`` gets its ``.bin`` and PNG textures beside it, each written atomically, under
    names checked to stay in that folder; the main file is written last, so it never points
    at files not yet written.
    """
    target = Path(path)
    if binary is None:
        binary = target.suffix.lower() == ".glb"
    result = to_gltf(sod, binary=binary, name=target.stem, textures=textures)
    folder = target.parent
    names = list(result.files)
    for side in names[1:]:
        atomic_write(path_inside(folder, side), result.files[side])
    atomic_write(target, result.files[names[0]])
    return result

