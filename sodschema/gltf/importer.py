"""Import glTF 2.0 (``.gltf`` with its resources, or ``.glb``) as a SOD model.

Reached as :func:`sodschema.gltf.from_gltf` / :func:`sodschema.gltf.load_gltf`. Needs numpy
only (Pillow for ``--textures-out``). The glTF is read by this module itself, checked as it is
read: every malformed input is a :class:`GltfImportError` naming the JSON path
(``meshes[3].primitives[0].attributes.POSITION``). Resources come only from ``data:`` URIs,
the GLB's binary chunk and files in the glTF's own folder (no ``..``, no absolute path, no URL
scheme). Read: interleaved buffer views (``byteStride``), sparse accessors, normalised integer
attributes (``KHR_mesh_quantization``), ``matrix`` or TRS nodes, every node of every scene (a
node in several scenes once), except the scenes marked ``extras.sod_view`` (the export's game
view: copies of nodes another scene holds) when the file has another, and the copies
themselves (``extras.sod_view_of``) wherever a tool that merges scenes (Blender) put them. A file whose ``extensionsRequired`` names an extension this
module does not decode (Draco, meshopt) is refused with its name.

Our own export comes back exactly. Geometry is read from the accessors and nodes; the
extras contract of :mod:`sodschema.gltf.contract` adds what glTF cannot hold, each value a
*checked hint* used only while it agrees with the glTF (so an edit made in another tool wins):
the SOD index behind each glTF vertex (attribute ``_SOD_INDEX``, checked against the
positions and texture coordinates), unused vertices, exact matrices and keys (checked against
the TRS), lighting-material values (checked against the base colour, roughness and unlit),
texture material (against ``alphaMode``), cull type (against ``doubleSided``), node order,
names, empty groups and channels, end indices, the legacy table and texture flags; for 1.0 and
1.2 polygons (against the triangles), the mesh list (against the glTF meshes' names), 16-FLOAT
transforms (against the TRS) and the tables (against the meshes).

The game's conventions, for files from any tool (no extras needed):

* Roles: ``extras.sod_type`` (``null``, ``mesh``, ``sprite``, ``emitter``, ``lod control``;
  the export's ``hardpoint``, ``damage point`` and ``lod`` are null nodes) comes first, and
  ``extras.sod_emitter`` names an emitter's ``@emitter`` block. Otherwise a node with a mesh is
  a mesh node and an empty a null node, except that ``s_NAME`` is a sprite node ``NAME`` and
  ``e_NAME`` an emitter node ``NAME`` whose block is ``NAME`` up to its first ``_``.
* Hierarchy: one root; several top nodes go under a new null node ``root``. Nodes come
  parents first (depth-first pre-order), siblings in glTF order. Names are kept; a Blender
  ``.NNN`` suffix is undone where ``extras.sod_name`` says the original had that name.
* Transforms: a SOD node matrix is a rotation and a position. In a file without the contract,
  scale, shear and mirroring are baked into the node's vertices and its children's positions,
  with the winding flipped under a mirror. The frame change is the inverse of the export's
  (X mirrored back). A file with the contract keeps its matrices (SOD files scale nodes).
* Meshes: each primitive is a vertex-lighting group of its material; primitives that need a
  different texture, texture material or cull type become sibling mesh nodes (``NAME_1`` ...).
  Strips and fans become triangles, non-indexed primitives indexed; points and lines are
  dropped with a note. Vertices are welded by exact position and texture coordinates by exact
  value, in two index spaces as real files have them.
* Materials: the material name is the lighting material's name (``.NNN`` undone where the
  contract lists the name); diffuse comes from the base colour, a roughness below 1 makes a
  phong exponent, ``KHR_materials_unlit`` the constant model. ``alphaMode`` OPAQUE, MASK,
  BLEND give the texture material ``default``, ``alphathreshold``, ``alpha``; ``doubleSided``
  means no culling. The base-colour image's name (sanitised: no folder, no extension) is the
  texture name; for 1.93 a normal texture, or ``extras.sod_bump_texture``, is the bump entry.
* Animation: TRS animations of a node become a matrix channel sampled evenly over their
  duration (a closing key equal to the first is the loop's end); skins, morph targets and
  weight animations are dropped with a note.
* Versions 1.0 and 1.2 (the contract's version): a mesh's triangles become its polygons again
  where they are still the fans of the polygons the contract records (``sod_polygons``), else
  3-corner polygons; a mesh lights all its faces with one material, so primitives of several
  lighting materials are sibling mesh nodes. The texture table and lighting materials of 1.2
  are the contract's while they go with the meshes in post-order, else derived from them
  (:func:`~sodschema.format.tables.derived_tables`). In 1.0 the meshes form a list that nodes name
  (``sod_meshes``, ``sod_mesh_name``): nodes showing one glTF mesh name one mesh of it, a
  glTF mesh no node shows is a mesh no node names, a new mesh a new entry named after its
  node; a transform is its MATRIX34 with a fourth column ``0 0 0 1`` unless the contract's
  16 FLOATs still agree with the node.
* Limits: a group over 65,535 vertices, texture coordinates or faces is split into sibling
  mesh nodes with a note; more than 65,535 nodes, or a name latin-1 cannot hold, is an error.

What other tools do to our exports, undone where the contract shows it: Blender writes an
animated node's first key as its transform (the exact matrix is still taken beside it) and
renames duplicate names ``.NNN``; glTF-Transform's ``quantize`` puts a mesh's dequantisation
into its node, or moves the mesh into an unnamed child (the node keeps its exact matrix and the
vertices take the difference). :func:`save_textures` writes the images as the game's ``.tga``
files with their half-size copies.

Version: ``version`` if given, else the one the contract records (on the root node, which
Blender keeps, or in ``asset.extras``), else 1.8.
"""

from __future__ import annotations

import base64
import binascii
import copy
import json
import math
import re
import struct
import urllib.parse
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast, overload

import numpy as np

from ..base.paths import PathLike
from ..base.errors import SodError
from .contract import (CONTRACT_VERSION, FALLBACK_KEY_SPACING, INDEX_ATTRIBUTE, ROLE_TYPES, UNLIT, Key, agrees,
                            alpha_mode, base_colour, compose, decompose, from_gltf_matrix, key_times, model_byte,
                            roughness, rows_of, texture_material_of)
from ..format.model import (AnimationChannel, AnimationReference, ChannelType, CullType, LegacyEntry, LightingMaterial,
                    LightingModel, Mesh, Node, NodeType, Polygon, Sod, Texture, VertexLightingGroup)
from ..base.outputs import atomic_write, path_inside, safe_name
from ..semantics.scene import lighting_byte, lighting_model, matrix34
from ..format.tables import derived_tables, table_meshes, table_mismatches
from ..format.versions import MAGICS, REFERENCE_VERSION, supported
from ..base import words

__all__ = ["GltfImport", "GltfImportError", "from_gltf", "load_gltf", "save_textures"]


LIMIT = 0xFFFF
"""Most vertices, texture coordinates, faces per group and nodes a SOD file can count."""

SUPPORTED_EXTENSIONS = frozenset({"KHR_mesh_quantization", UNLIT, "KHR_materials_emissive_strength",
                                  "KHR_texture_transform"})
"""Extensions a file may require: read, or safe to ignore for a SOD model."""

_COMPONENTS = {5120: ("<i1", 127.0), 5121: ("<u1", 255.0), 5122: ("<i2", 32767.0), 5123: ("<u2", 65535.0),
               5125: ("<u4", None), 5126: ("<f4", None)}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_SUFFIX = re.compile(r"^(.*)\.\d{3,}$")
_MODE_NAMES = {0: "points", 1: "lines", 2: "line loops", 3: "line strips"}
_REQUIRED = object()


class GltfImportError(SodError):
    """A glTF file that cannot be imported; ``path`` is the JSON path of the offending value."""


@dataclass
class GltfImport:
    """The result of an import: the model, what was changed or dropped, the images found."""

    sod: Sod
    notes: list[str] = field(default_factory=list)
    """What was changed, dropped or derived, one line each."""
    images: dict[str, bytes] = field(default_factory=dict)
    """Texture name -> the encoded image (PNG, JPEG...) of each base-colour texture found."""
    contract: int | None = None
    """The extras contract version the file carries, or ``None`` for a file of another tool."""


# --------------------------------------------------------------------------------------------
# reading the container


_FLOAT32_MAX = float(np.finfo(np.float32).max)
_POSED = 1e-5
"""How near a node's TRS must be to its animation's first key to count as Blender's posed copy
of it: Blender evaluates its curves in float32 and changes axes, which moves a value by up to
about 2e-6 (Zjemyard's ``cube2``: 1.7e-6 in a translation of 0.007)."""


def _finite(value: Any) -> bool:
    """A JSON number (not a bool) that float32 arithmetic can take: finite, and within the
    float32 range (SOD stores float32; a larger number would become infinity there)."""
    if type(value) is float:
        return math.isfinite(value) and -_FLOAT32_MAX <= value <= _FLOAT32_MAX
    return type(value) is int and -_FLOAT32_MAX <= value <= _FLOAT32_MAX


def _fail(path: str, reason: str) -> GltfImportError:
    return GltfImportError(reason, path=path)


def _no_constant(name: str) -> Any:
    raise ValueError(f"non-finite number {name} is not JSON")


def _parse_json(data: bytes, path: str) -> dict:
    try:
        text = data.decode("utf-8-sig")
        doc = json.loads(text, parse_constant=_no_constant)
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise _fail(path, f"not glTF JSON: {exc}") from None
    if not isinstance(doc, dict):
        raise _fail(path, "the glTF JSON is not an object")
    return doc


def _split_glb(data: bytes) -> tuple[dict, bytes | None]:
    if len(data) < 20:
        raise _fail("glb", f"a GLB needs a 12-byte header and a chunk; the file has {words.count(len(data), 'byte')}")
    _, version, length = struct.unpack_from("<4sII", data)
    if version != 2:
        raise _fail("glb.header.version", f"GLB version {version}: only 2 is glTF 2.0")
    if length != len(data):
        raise _fail("glb.header.length", f"the header says {words.count(length, 'byte')}, the file has {len(data)}")
    chunks: list[tuple[bytes, bytes]] = []
    at = 12
    while at < length:
        if at + 8 > length:
            raise _fail(f"glb.chunks[{len(chunks)}]", f"chunk header at byte {at} runs past the end")
        size, kind = struct.unpack_from("<I4s", data, at)
        if at + 8 + size > length:
            raise _fail(f"glb.chunks[{len(chunks)}].chunkLength",
                        f"chunk of {words.count(size, 'byte')} at byte {at} runs past the end ({length})")
        chunks.append((kind, data[at + 8:at + 8 + size]))
        at += 8 + size + (-size % 4 if at + 8 + size + (-size % 4) <= length else 0)
    if not chunks or chunks[0][0] != b"JSON":
        raise _fail("glb.chunks[0]", "the first GLB chunk is not JSON")
    binary = chunks[1][1] if len(chunks) > 1 and chunks[1][0] == b"BIN\0" else None
    return _parse_json(chunks[0][1], "glb.chunks[0]"), binary


class _Reader:
    """The glTF JSON with checked access to its objects, buffers and accessors."""

    def __init__(self, data: bytes, folder: Path | None) -> None:
        data = bytes(data)
        self.budget = max(1 << 20, 16 * len(data))
        """Most bytes an accessor without a buffer view (all zeros, or sparse) may expand to."""
        if data[:4] == b"glTF":
            self.json, self.binary = _split_glb(data)
        elif data.startswith(MAGICS):  # the other direction: a SOD given to the import
            magic = next(m for m in MAGICS if data.startswith(m))
            raise _fail("", f"a SOD file, not glTF (it starts with {magic!r}); SOD becomes glTF with "
                            "sod convert --to glb|gltf")
        else:
            self.json, self.binary = _parse_json(data, ""), None
        self.folder = folder
        self.buffers: dict[int, bytes] = {}
        self.accessors: dict[int, np.ndarray] = {}
        asset = self.get(self.json, "asset", dict, "asset")
        version = self.get(asset, "version", str, "asset.version")
        if not version.startswith("2."):
            raise _fail("asset.version", f"glTF version {version!r}: only 2.x is read")
        required = self.get(self.json, "extensionsRequired", list, "extensionsRequired", [])
        for i, name in enumerate(required):
            if not isinstance(name, str):
                raise _fail(f"extensionsRequired[{i}]", f"expected an extension name, found {type(name).__name__}")
            if name not in SUPPORTED_EXTENSIONS:
                raise _fail(f"extensionsRequired[{i}]", f"the file requires the extension {name!r}, "
                            "which this import does not decode" + (" (compressed geometry)" if name in (
                                "KHR_draco_mesh_compression", "EXT_meshopt_compression",
                                "KHR_meshopt_compression") else ""))

    # -- plain values

    def get(self, obj: dict, key: str, kind: Any, path: str, default: Any = _REQUIRED) -> Any:
        if not isinstance(obj, dict):
            raise _fail(path.rsplit(".", 1)[0], "expected an object")
        if key not in obj:
            if default is _REQUIRED:
                raise _fail(path, "missing")
            return default
        value = obj[key]
        if kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise _fail(path, f"expected an integer, found {type(value).__name__}")
        elif kind is float:
            if not _finite(value):
                raise _fail(path, f"expected a finite number, found {value!r:.40}")
            value = float(value)
        elif not isinstance(value, kind):
            raise _fail(path, f"expected {getattr(kind, '__name__', kind)}, found {type(value).__name__}")
        return value

    def index(self, obj: dict, key: str, table: str, path: str, default: Any = _REQUIRED) -> Any:
        value = self.get(obj, key, int, path, default)
        if value is default and default is not _REQUIRED:
            return value
        if not 0 <= value < len(self.items(table)):
            raise _fail(path, f"{table}[{value}] does not exist ({len(self.items(table))} {table})")
        return value

    def items(self, table: str) -> list:
        value = self.json.get(table, [])
        if not isinstance(value, list):
            raise _fail(table, "expected an array")
        return value

    def item(self, table: str, i: int) -> dict:
        items = self.items(table)
        if not 0 <= i < len(items):  # callers check references first; this keeps a slip an error
            raise _fail(f"{table}[{i}]", f"does not exist ({len(items)} {table})")
        value = items[i]
        if not isinstance(value, dict):
            raise _fail(f"{table}[{i}]", "expected an object")
        return value

    @overload
    def numbers(self, obj: dict, key: str, n: int, path: str) -> np.ndarray | None: ...

    @overload
    def numbers(self, obj: dict, key: str, n: int, path: str, default: np.ndarray) -> np.ndarray: ...

    def numbers(self, obj: dict, key: str, n: int, path: str, default: Any = None) -> np.ndarray | None:
        value = self.get(obj, key, list, path, _REQUIRED if default is _REQUIRED else None)
        if value is None:
            return default
        if len(value) != n:
            raise _fail(path, f"expected {n} numbers, found {len(value)}")
        for i, v in enumerate(value):
            if not _finite(v):
                self.get({"v": v}, "v", float, f"{path}[{i}]")  # raises, naming the element
        return np.array(value, dtype=np.float64)

    # -- binary data

    def buffer(self, i: int, path: str) -> bytes:
        if i in self.buffers:
            return self.buffers[i]
        buf = self.item("buffers", i)
        where = f"buffers[{i}]"
        length = self.get(buf, "byteLength", int, where + ".byteLength")
        uri = self.get(buf, "uri", str, where + ".uri", None)
        if uri is None:
            if self.binary is None or i != 0:
                raise _fail(where, "no uri, and no GLB binary chunk for it")
            data = self.binary
        else:
            data = self.resource(uri, where + ".uri")
        if length < 0 or length > len(data):
            raise _fail(where + ".byteLength", f"{words.count(length, 'byte')}, but the data has {len(data)}")
        self.buffers[i] = data[:length]
        return self.buffers[i]

    def resource(self, uri: str, path: str) -> bytes:
        """The bytes of a ``data:`` URI or of a file in the glTF's own folder."""
        if uri.startswith("data:"):
            head, comma, payload = uri.partition(",")
            if not comma:
                raise _fail(path, "data: URI without a comma")
            try:
                if head.endswith(";base64"):
                    return base64.b64decode(payload, validate=True)
                return urllib.parse.unquote_to_bytes(payload)
            except (binascii.Error, ValueError) as exc:
                raise _fail(path, f"data: URI does not decode: {exc}") from None
        name = urllib.parse.unquote(uri)
        if re.match(r"^[A-Za-z][A-Za-z0-9+.-]*:", name) or name.startswith(("/", "\\")) or "\0" in name:
            raise _fail(path, f"resource {uri!r}: only data: URIs and files beside the glTF are read")
        parts = re.split(r"[\\/]", name)
        if any(p in ("..", "") for p in parts):
            raise _fail(path, f"resource {uri!r} leaves the glTF's folder")
        if self.folder is None:
            raise _fail(path, f"resource {uri!r} is a file, and the glTF was given without its folder")
        base = self.folder.resolve()
        target = base.joinpath(*parts).resolve()
        if base not in target.parents:
            raise _fail(path, f"resource {uri!r} leaves the glTF's folder")
        try:
            return target.read_bytes()
        except OSError as exc:
            raise _fail(path, f"resource {uri!r} cannot be read: {exc.strerror or exc}") from None

    def view(self, i: int, path: str) -> tuple[bytes, int, int]:
        """Buffer bytes, byte offset and stride (0 = packed) of buffer view ``i``."""
        bv = self.item("bufferViews", i)
        where = f"bufferViews[{i}]"
        data = self.buffer(self.index(bv, "buffer", "buffers", where + ".buffer"), where)
        offset = self.get(bv, "byteOffset", int, where + ".byteOffset", 0)
        length = self.get(bv, "byteLength", int, where + ".byteLength")
        stride = self.get(bv, "byteStride", int, where + ".byteStride", 0)
        if offset < 0 or length < 1 or offset + length > len(data):
            raise _fail(where, f"bytes {offset} to {offset + length} are outside the buffer ({words.count(len(data), 'byte')})")
        if stride and not (4 <= stride <= 252 and stride % 4 == 0):
            raise _fail(where + ".byteStride", f"{stride}: must be a multiple of 4 from 4 to 252")
        return data[offset:offset + length], offset, stride

    def raw_view(self, i: Any, path: str) -> bytes | None:
        """A buffer view's bytes for a hint, or ``None`` when it is no valid view."""
        if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < len(self.items("bufferViews")):
            return None
        try:
            data, _, stride = self.view(i, path)
        except GltfImportError:
            return None
        return data if not stride else None

    def accessor(self, i: int, path: str, *, normalised_ok: bool = True) -> np.ndarray:
        """Accessor ``i`` as a ``(count, width)`` array (float64 for floats and normalised values)."""
        if i in self.accessors:
            return self.accessors[i]
        acc = self.item("accessors", i)
        where = f"accessors[{i}]"
        try:
            component = self.get(acc, "componentType", int, where + ".componentType")
            if component not in _COMPONENTS:
                raise _fail(where + ".componentType", f"{component} is not a glTF component type")
            kind = self.get(acc, "type", str, where + ".type")
            if kind not in _WIDTH:
                raise _fail(where + ".type", f"{kind!r} is not a glTF accessor type")
            count = self.get(acc, "count", int, where + ".count")
            if count < 1:
                raise _fail(where + ".count", f"{count}: an accessor holds at least one element")
            normalised = self.get(acc, "normalized", bool, where + ".normalized", False)
            dtype, scale = _COMPONENTS[component]
            if normalised and scale is None:
                raise _fail(where + ".normalized", "only integer components are normalised")
            width = _WIDTH[kind]
            item = np.dtype(dtype).itemsize
            if kind.startswith("MAT") and item < 4:
                raise _fail(where + ".type", "matrices of bytes and shorts have column padding; not read")
            if "bufferView" in acc:
                data, _, stride = self.view(self.index(acc, "bufferView", "bufferViews", where + ".bufferView"), where)
                offset = self.get(acc, "byteOffset", int, where + ".byteOffset", 0)
                size = item * width
                step = stride or size
                if step < size:
                    raise _fail(where, f"elements of {words.count(size, 'byte')} do not fit the byteStride {step} of its buffer view")
                if offset < 0 or offset % item:
                    raise _fail(where + ".byteOffset", f"{offset}: must be a non-negative multiple of {item}")
                if offset + step * (count - 1) + size > len(data):
                    raise _fail(where, f"{words.count(count, 'element')} of {words.count(size, 'byte')} (stride {step}) from "
                                f"byte {offset} would run past its buffer view ({words.count(len(data), 'byte')})")
                array = np.ndarray((count, width), dtype=dtype, buffer=data, offset=offset,
                                   strides=(step, item)).copy()
            else:
                if count * width * item > self.budget:
                    raise _fail(where + ".count", f"{words.count(count, 'element')} with no buffer view: more than this "
                                f"input can stand for ({self.budget:,} bytes)")
                array = np.zeros((count, width), dtype=dtype)
            if "sparse" in acc:
                self.sparse(acc["sparse"], array, where + ".sparse", dtype)
            if array.dtype.kind == "f" and not np.all(np.isfinite(array)):
                raise _fail(where, "holds non-finite numbers")
            if normalised:
                if not normalised_ok:
                    raise _fail(where + ".normalized", "not allowed here")
                array = np.maximum(array.astype(np.float64) / scale, -1.0)
        except GltfImportError as exc:
            if path and path not in exc.path:
                raise _fail(exc.path, f"{exc.reason} (used at {path})") from None
            raise
        self.accessors[i] = array
        return array

    def sparse(self, sparse: Any, array: np.ndarray, where: str, dtype: str) -> None:
        count = self.get(sparse, "count", int, where + ".count")
        if not 1 <= count <= len(array):
            raise _fail(where + ".count", f"{count}: must be from 1 to the accessor's count {len(array)}")
        indices = self.get(sparse, "indices", dict, where + ".indices")
        values = self.get(sparse, "values", dict, where + ".values")
        component = self.get(indices, "componentType", int, where + ".indices.componentType")
        if component not in (5121, 5123, 5125):
            raise _fail(where + ".indices.componentType", f"{component}: sparse indices are unsigned integers")
        idx = self._packed(indices, count, _COMPONENTS[component][0], 1, where + ".indices").reshape(-1)
        if np.any(idx >= len(array)) or np.any(np.diff(idx.astype(np.int64)) <= 0):
            raise _fail(where + ".indices", "indices must increase and stay below the accessor's count")
        vals = self._packed(values, count, dtype, array.shape[1], where + ".values")
        array[idx.astype(np.int64)] = vals

    def _packed(self, obj: dict, count: int, dtype: str, width: int, where: str) -> np.ndarray:
        data, _, _ = self.view(self.index(obj, "bufferView", "bufferViews", where + ".bufferView"), where)
        offset = self.get(obj, "byteOffset", int, where + ".byteOffset", 0)
        size = np.dtype(dtype).itemsize * width * count
        if offset < 0 or offset + size > len(data):
            raise _fail(where, f"{words.count(count, 'element')} from byte {offset} would run past the buffer view "
                        f"({words.count(len(data), 'byte')})")
        return np.frombuffer(data, dtype=dtype, count=count * width, offset=offset).reshape(count, width)


# --------------------------------------------------------------------------------------------
# hints


def _number(value: Any) -> float | None:
    """A number of the extras (non-finite ones are the strings ``nan``, ``inf``), or ``None``."""
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return float(value) if _finite(value) else None
    if isinstance(value, str) and value in ("nan", "inf", "-inf"):
        return float(value)
    return None


def _f32s(values: Any, n: int | None = None) -> np.ndarray | None:
    if not isinstance(values, list) or (n is not None and len(values) != n):
        return None
    out = [_number(v) for v in values]
    if any(v is None for v in out):
        return None
    return np.asarray(out, dtype=np.float64).astype("<f4")


def _whole(value: Any, top: int) -> int | None:
    """An integer of the extras from 0 to ``top`` (a float with a whole value too: Blender
    writes the ints of a number list as floats when one of them is a float)."""
    if type(value) is float and value.is_integer():
        value = int(value)
    return value if type(value) is int and 0 <= value <= top else None


def _u16(value: Any) -> int | None:
    return _whole(value, LIMIT)


def _u8(value: Any) -> int | None:
    return _whole(value, 0xFF)


def _u32(value: Any) -> int | None:
    return _whole(value, 0xFFFFFFFF)


def _text(value: Any) -> str | None:
    """A hint naming something: a str that a SOD identifier can hold."""
    if isinstance(value, str) and len(value) <= LIMIT and all(ord(c) < 256 for c in value) and "\0" not in value:
        return value
    return None


def _enum_value(word: Any, enum: Any) -> Any:
    if isinstance(word, str):
        for member in enum:
            if member.name.lower() == word:
                return member
        return None
    value = _u16(word)
    if value is None:
        return None
    return enum(value) if value in enum._value2member_map_ else value


def _extras(obj: dict) -> dict:
    extras = obj.get("extras") if isinstance(obj, dict) else None
    return extras if isinstance(extras, dict) else {}


def _undo_suffix(name: str, wanted: Any) -> str:
    """``name`` without a tool's ``.NNN`` suffix when the hint says that is the original name."""
    if isinstance(wanted, str) and name != wanted:
        m = _SUFFIX.match(name)
        if m and m.group(1) == wanted:
            return wanted
    return name


def _sod_name(name: str, path: str, what: str = "name") -> str:
    try:
        encoded = name.encode("latin-1")
    except UnicodeEncodeError:
        bad = next(c for c in name if ord(c) > 255)
        raise _fail(path, f"{what} {name!r}: {bad!r} is not a latin-1 character, which a SOD name must be") from None
    if len(encoded) > LIMIT:
        raise _fail(path, f"{what} of {len(encoded)} bytes: a SOD name holds at most {LIMIT}")
    if "\0" in name:
        raise _fail(path, f"{what} {name!r} holds a NUL character")
    return name


# --------------------------------------------------------------------------------------------
# the import


@dataclass
class _NodeOut:
    """One SOD node being made, with what its children need."""

    gltf: int | None
    node: Node
    carried: np.ndarray = field(default_factory=lambda: _IDENTITY)
    """The part of the glTF transform not kept in the SOD matrix (scale, shear, mirror), in the
    SOD frame as a 3x3 for row vectors: baked into this node's vertices and children."""
    children: list[int] = field(default_factory=list)
    """Indexes into the output list."""
    order: Any = None
    gltf_mesh: int | None = None
    """The glTF mesh this node's mesh came from (not for the sibling nodes of a split mesh)."""
    role: Any = None
    """The node's ``sod_type`` word, as the glTF holds it."""
    type_hint: int | None = None
    """The stored node type of the contract (:data:`Key.NODE_TYPE`), where it holds one."""
    mesh_name_hint: str | None = None
    """The mesh name the node stored (:data:`Key.MESH_NAME`, the oldest layout)."""


class _Importer:
    def __init__(self, reader: _Reader, version: str | None) -> None:
        self.r = reader
        self.asked_version = version
        self.notes: list[str] = []
        self.images: dict[str, bytes] = {}
        self.image_names: dict[int, str] = {}
        self.bumps: dict[int, str] = {}
        self.affine: dict[int, np.ndarray] = {}
        """glTF node -> a 4x3 SOD-frame affine map its mesh's vertices take (a folded child's
        transform, or a moved mesh origin)."""
        self.folded: set[int] = set()
        """glTF nodes whose mesh their parent took (see :meth:`fold_mesh_child`)."""
        """id(mesh) -> the bump texture of a file without the contract, added once the mesh is 1.93."""

    # -- structure

    def run(self) -> GltfImport:
        r = self.r
        nodes = r.items("nodes")
        if len(nodes) > 16 * LIMIT:
            raise _fail("nodes", f"{len(nodes)} nodes: a SOD file holds at most {LIMIT}")
        self.parent_of: dict[int, int] = {}
        self.children_of: dict[int, list[int]] = {}
        for i in range(len(nodes)):
            node = r.item("nodes", i)
            kids = r.get(node, "children", list, f"nodes[{i}].children", [])
            out = []
            for k, c in enumerate(kids):
                if isinstance(c, bool) or not isinstance(c, int) or not 0 <= c < len(nodes):
                    raise _fail(f"nodes[{i}].children[{k}]", f"{c!r} is not a node index")
                if c in self.parent_of or c == i:
                    raise _fail(f"nodes[{i}].children[{k}]", f"node {c} already has a parent (or is its own)")
                self.parent_of[c] = i
                out.append(c)
            self.children_of[i] = out
        state = [0] * len(nodes)  # each node has one parent at most: walk up, 1 = on this walk, 2 = done
        for i in range(len(nodes)):
            walk = []
            at: int | None = i
            while at is not None and state[at] == 0:
                state[at] = 1
                walk.append(at)
                at = self.parent_of.get(at)
            if at is not None and state[at] == 1:
                raise _fail(f"nodes[{at}]", "the node hierarchy has a cycle through this node")
            for j in walk:
                state[j] = 2
        tops = self.scene_tops()
        self.contract_node = next((t for t in tops if Key.CONTRACT in _extras(r.item("nodes", t))), None)
        file_hints = _extras(r.item("nodes", self.contract_node)) if self.contract_node is not None else {}
        asset_hints = _extras(r.get(r.json, "asset", dict, "asset"))
        hints = file_hints or (asset_hints if Key.CONTRACT in asset_hints or Key.VERSION in asset_hints else {})
        contract = hints.get(Key.CONTRACT, 0 if hints else None)  # 0: the export's keys before the contract
        self.contract = contract if isinstance(contract, int) and not isinstance(contract, bool) else None
        if self.contract is not None and self.contract > CONTRACT_VERSION:
            self.notes.append(f"the file's extras contract {self.contract} is newer than {CONTRACT_VERSION}: "
                              "read as far as known")
        self.hints = hints
        source_version = hints.get(Key.VERSION)
        if source_version not in supported():
            source_version = None
        self.source_version = source_version or REFERENCE_VERSION
        self.oldest = _version_has("name", self.source_version)
        """Meshes in a list of their own that nodes name (1.0)."""
        self.polygon_layout = _version_has("polygons", self.source_version)
        """Faces stored as polygons, one lighting material per mesh (1.0, 1.2)."""
        self.matrix16: dict[int, np.ndarray] = {}
        """glTF node -> the 16 FLOATs of its transform, where the contract's hint agreed."""

        walk = self.preorder(tops)
        self.first_keys = self.animation_first_keys()
        if len(walk) > LIMIT:
            raise _fail("nodes", f"{len(walk)} nodes in the scenes: a SOD file holds at most {LIMIT}")
        self.lighting_plan()
        outs: list[_NodeOut] = []
        index_of: dict[int, int] = {}
        for g in walk:
            if g not in self.folded:
                self.make_node(g, outs, index_of)
        roots = [i for i, o in enumerate(outs) if o.node.parent == "" and (o.gltf is None or o.gltf not in self.parent_of)]
        order = self.node_order(outs)
        if order is None:
            order = self.pre_order_of(outs)
            if len(roots) > 1:
                self.notes.append(f"{len(roots)} top nodes: put under a new root node 'root'")
                root = _NodeOut(None, Node(name="root"))
                for i in roots:
                    outs[i].node.parent = "root"
                outs.append(root)
                order = [len(outs) - 1] + order
        if len(order) > LIMIT:
            raise _fail("nodes", f"{len(order)} nodes after splitting meshes: a SOD file holds at most {LIMIT}")
        sod_nodes = [outs[i].node for i in order]
        listed = self.mesh_list([outs[i] for i in order]) if self.oldest else None
        sod = Sod(version=self.source_version, nodes=sod_nodes, meshes=listed)
        magic = hints.get(Key.MAGIC)
        if isinstance(magic, str) and magic in ("Storm3D_SW", "StarTrekDB"):
            sod.magic = magic
        self.gltf_to_name = {o.gltf: o.node.name for o in outs if o.gltf is not None}
        sod.lighting_materials = self.lighting_materials()
        sod.animation_channels = self.animations()
        self.file_tables(sod)
        return self.finish(sod)

    def animation_first_keys(self) -> dict[int, dict[str, np.ndarray]]:
        """Node -> path -> the value of its animation at the first key (the TRS parts only)."""
        r = self.r
        out: dict[int, dict[str, np.ndarray]] = {}
        if self.contract is None:
            return out
        for a in range(len(r.items("animations"))):
            anim = r.item("animations", a)
            samplers: list = anim["samplers"] if isinstance(anim.get("samplers"), list) else []
            channels: list = anim["channels"] if isinstance(anim.get("channels"), list) else []
            for ch in channels:
                target = ch.get("target") if isinstance(ch, dict) else None
                s = ch.get("sampler") if isinstance(ch, dict) else None
                if not isinstance(target, dict) or type(s) is not int or not 0 <= s < len(samplers):
                    continue  # animations() names what is wrong
                node, path, sampler = target.get("node"), target.get("path"), samplers[s]
                if type(node) is not int or path not in ("translation", "rotation", "scale") \
                        or not isinstance(sampler, dict) or type(sampler.get("output")) is not int:
                    continue
                try:
                    values = r.accessor(sampler["output"], f"animations[{a}].samplers[{s}].output")
                except GltfImportError:
                    continue
                at = 1 if sampler.get("interpolation") == "CUBICSPLINE" and len(values) > 1 else 0
                out.setdefault(node, {})[path] = values[at].astype(np.float64)
        return out

    def scene_tops(self) -> list[int]:
        r = self.r
        scenes = r.items("scenes")
        r.index(r.json, "scene", "scenes", "scene", None)  # the default scene, if named, exists
        tops: list[int] = []
        seen: set[int] = set()
        views = {s for s in range(len(scenes)) if Key.VIEW in _extras(r.item("scenes", s))}
        for s in range(len(scenes)):
            if s in views and len(views) < len(scenes):  # copies of nodes another scene holds
                continue
            scene = r.item("scenes", s)
            listed = r.get(scene, "nodes", list, f"scenes[{s}].nodes", [])
            for k, n in enumerate(listed):
                if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n < len(r.items("nodes")):
                    raise _fail(f"scenes[{s}].nodes[{k}]", f"{n!r} is not a node index")
                if n in self.parent_of:
                    raise _fail(f"scenes[{s}].nodes[{k}]", f"node {n} is a child, not a scene's top node")
                if n not in seen:
                    seen.add(n)
                    tops.append(n)
        if not scenes:
            tops = [i for i in range(len(r.items("nodes"))) if i not in self.parent_of]
        return tops

    def preorder(self, tops: list[int]) -> list[int]:
        walk: list[int] = []
        stack = list(reversed(tops))
        while stack:
            g = stack.pop()
            if Key.VIEW_OF in _extras(self.r.item("nodes", g)):  # a view's copy, in one scene after Blender
                continue
            walk.append(g)
            stack.extend(reversed(self.children_of.get(g, [])))
        return walk

    def node_order(self, outs: list[_NodeOut]) -> list[int] | None:
        """The contract's node order, when every node has a distinct ``sod_index``."""
        if self.contract is None:
            return None
        keys = [o.order for o in outs]
        if any(k is None for k in keys) or sorted(keys) != list(range(len(outs))):
            return None
        order = [0] * len(outs)
        for i, k in enumerate(keys):
            order[k] = i
        return order

    @staticmethod
    def pre_order_of(outs: list[_NodeOut]) -> list[int]:
        has_parent = {c for o in outs for c in o.children}
        order: list[int] = []
        stack = [i for i in reversed(range(len(outs))) if i not in has_parent]
        while stack:
            i = stack.pop()
            order.append(i)
            stack.extend(reversed(outs[i].children))
        return order

    # -- one node

    def make_node(self, g: int, outs: list[_NodeOut], index_of: dict[int, int]) -> None:
        r = self.r
        gn = r.item("nodes", g)
        where = f"nodes[{g}]"
        extras = _extras(gn)
        raw_name = r.get(gn, "name", str, where + ".name", f"node{g}")
        name = _undo_suffix(raw_name, extras.get(Key.NAME))
        role = extras.get(Key.TYPE)
        emitter = _text(extras.get(Key.EMITTER))
        has_mesh = "mesh" in gn
        if isinstance(role, str) and role in ROLE_TYPES:
            kind: Any = ROLE_TYPES[role]
        elif isinstance(role, str) and role.startswith("type ") and role[5:].isdigit() and int(role[5:]) <= LIMIT:
            kind = int(role[5:])
        elif raw_name.startswith("s_") and len(raw_name) > 2 and not has_mesh:
            kind, name = NodeType.SPRITE, name[2:]
        elif raw_name.startswith("e_") and len(raw_name) > 2 and not has_mesh:
            kind, name = NodeType.EMITTER, name[2:]
            emitter = emitter or name.split("_")[0] or name
        else:
            kind = NodeType.MESH if has_mesh else NodeType.NULL
        mesh_at = g
        if kind == NodeType.MESH and not has_mesh and self.contract is not None:
            mesh_at = self.fold_mesh_child(g)
            has_mesh = mesh_at != g
        if kind == NodeType.MESH and not has_mesh:
            if not (self.oldest and _text(extras.get(Key.MESH_NAME))):  # there, a name of no mesh
                self.notes.append(f"{where} {raw_name!r}: a mesh node without a mesh: made a null node")
            kind = NodeType.NULL
        _sod_name(name, where + ".name")
        if kind == NodeType.EMITTER and not emitter:
            emitter = name.split("_")[0] or name
        for key in ("skin", "weights"):
            if key in gn:
                self.notes.append(f"{where} {raw_name!r}: {key} dropped (SOD has no skinning or morph targets)")
        parent_g = self.parent_of.get(g)
        parent_out = outs[index_of[parent_g]] if parent_g is not None else None
        parent_name = parent_out.node.name if parent_out is not None else ""
        if parent_out is None and self.contract is not None:
            stored = _text(extras.get(Key.PARENT))
            if stored:
                parent_name = stored
        matrix, carried = self.transform(g, gn, where, extras, parent_out)
        out = _NodeOut(g, Node(node_type=kind, name=name, parent=parent_name, local_transform=matrix,
                               emitter=emitter if kind == NodeType.EMITTER else None), carried)
        order = extras.get(Key.INDEX)
        out.order = _u16(order)
        if self.contract is not None:
            out.role, out.type_hint, out.mesh_name_hint = role, _u16(extras.get(Key.NODE_TYPE)), _text(
                extras.get(Key.MESH_NAME))
        index_of[g] = len(outs)
        outs.append(out)
        if parent_out is not None:
            parent_out.children.append(len(outs) - 1)
        if has_mesh and kind == NodeType.MESH:
            m = r.index(r.item("nodes", mesh_at), "mesh", "meshes", f"nodes[{mesh_at}].mesh")
            meshes = self.meshes(m, raw_name, carried, self.affine.get(g))
            out.gltf_mesh = m
            if not meshes:
                out.node.node_type = NodeType.NULL
                self.notes.append(f"{where} {raw_name!r}: its mesh has no triangles: made a null node")
            else:
                out.node.mesh = meshes[0]
                for k, extra in enumerate(meshes[1:], 1):
                    sibling = _NodeOut(None, Node(node_type=NodeType.MESH, name=_sod_name(f"{name}_{k}", where + ".name"),
                                                  parent=parent_name, local_transform=matrix.copy(), mesh=extra))
                    outs.append(sibling)
                    if parent_out is not None:
                        parent_out.children.append(len(outs) - 1)
        elif has_mesh:
            self.notes.append(f"{where} {raw_name!r}: a {role} node's mesh is not imported")

    def transform(self, g: int, gn: dict, where: str, extras: dict,
                  parent: _NodeOut | None) -> tuple[np.ndarray, np.ndarray]:
        """The SOD MATRIX34 (float32) of a node and what it carries down (see :class:`_NodeOut`)."""
        sod, trs, linear, translation = self.local(gn, where)
        carried_above = parent.carried if parent is not None else _IDENTITY
        if self.contract is not None:
            exact = _f32s(extras.get(Key.MATRIX), 12)
            exact16 = _f32s(extras.get(Key.MATRIX), 16) if exact is None else None
            if exact16 is not None:  # the 16 FLOATs of the oldest files: their MATRIX34 is checked
                exact = matrix34(exact16).reshape(12)
                self.matrix16[g] = exact16.reshape(4, 4)
            if exact is not None and self.matrix_agrees(exact.reshape(4, 3), trs, linear, translation,
                                                        self.first_keys.get(g, {})):
                return exact.reshape(4, 3), _IDENTITY
            self.matrix16.pop(g, None)
            if (exact is not None and "mesh" in gn and not self.children_of.get(g) and g not in self.first_keys
                    and np.all(np.isfinite(exact))):
                # a tool rescaled the mesh into its node (quantize: a uniform scale and a
                # translation, the mesh's origin moved): keep the matrix, the vertices take the
                # difference. A move alone is an edit of the node, and an animated node's keys
                # would not follow vertices.
                base = _affine4(exact.reshape(4, 3))
                singular = abs(np.linalg.det(base[:3, :3])) < 1e-12  # a hint no edit could leave (flat axes)
                difference = _affine4(sod) @ np.linalg.inv(base) if not singular else np.full((4, 4), np.nan)
                part = difference[:3, :3]
                c = part[0, 0]
                if (not singular and abs(c - 1) > 1e-6
                        and np.allclose(part, c * np.eye(3), atol=1e-6 * max(1.0, abs(c)))):
                    self.affine[g] = difference[:, :3]
                    if exact16 is not None:
                        self.matrix16[g] = exact16.reshape(4, 4)
                    return exact.reshape(4, 3), _IDENTITY
            if carried_above is _IDENTITY or np.array_equal(carried_above, _IDENTITY):
                if not np.all(np.abs(sod) <= _FLOAT32_MAX):
                    raise _fail(where, "the transform is not finite (in float32)")
                return sod.astype("<f4"), _IDENTITY
        return self.baked(sod, trs, carried_above, where)

    def local(self, gn: dict, where: str) -> tuple[np.ndarray, Any, np.ndarray, np.ndarray]:
        """A node's own transform: the SOD-frame MATRIX34 (float64), its TRS (or None for a
        ``matrix``), and the glTF-frame 3x3 and translation."""
        r = self.r
        if "matrix" in gn:
            matrix = r.numbers(gn, "matrix", 16, where + ".matrix")
            assert matrix is not None  # "matrix" is in the node
            m = matrix.reshape(4, 4).T  # column-major
            if not np.allclose(m[3], [0, 0, 0, 1]):
                raise _fail(where + ".matrix", "not an affine transform (last row is not 0 0 0 1)")
            linear, translation = m[:3, :3], m[:3, 3]
            trs = None
        else:
            t = r.numbers(gn, "translation", 3, where + ".translation", _ZERO3)
            q = r.numbers(gn, "rotation", 4, where + ".rotation", _UNIT_Q)
            s = r.numbers(gn, "scale", 3, where + ".scale", _ONE3)
            linear = (_IDENTITY if q is _UNIT_Q else _rotation(q)) * s
            translation = t
            trs = (t, q, s)
        sod = np.empty((4, 3))  # rows: right, up, front, position, in the SOD frame (X mirrored)
        sod[:3] = (_FLIP3 @ linear @ _FLIP3).T
        sod[3] = translation * _FLIP_X
        return sod, trs, linear, translation

    def baked(self, sod: np.ndarray, trs: Any, carried_above: np.ndarray, where: str) -> tuple[np.ndarray, np.ndarray]:
        """The rotation and position of ``sod`` after what is carried from above, and what this
        node carries down (scale, shear, mirror)."""
        if carried_above is _IDENTITY and trs is not None and (trs[2] is _ONE3 or bool(np.all(trs[2] == 1))):
            return sod.astype("<f4"), _IDENTITY  # no scale here or above: nothing to bake
        # bake: for row vectors a point maps to its parent as p @ L + t, and the parent's carried
        # part K follows, (p @ L + t) @ K; keep the rotation of L @ K, carry the rest down
        lin = sod[:3] @ carried_above
        pos = sod[3] @ carried_above
        u, _, vt = np.linalg.svd(lin)
        rotation = u @ vt  # the polar decomposition: lin = carried @ rotation, carried symmetric
        if np.linalg.det(rotation) < 0:  # a mirror: carry a reflection too, the one leaving least rotation
            options = [(np.eye(3) - 2 * np.outer(u[:, k], u[:, k])) @ rotation for k in range(3)]
            rotation = max(options, key=np.trace)
        carried = lin @ rotation.T
        if not (np.all(np.isfinite(rotation)) and np.all(np.abs(pos) <= _FLOAT32_MAX)):
            raise _fail(where, "the transform is not finite (in float32)")
        if not np.allclose(carried, np.eye(3), atol=1e-6):
            self.notes.append(f"{where}: scale, shear or mirror of the transform baked into the vertices")
        else:
            carried = _IDENTITY
        return np.vstack([rotation, pos]).astype("<f4"), carried

    @staticmethod
    def matrix_agrees(exact: np.ndarray, trs: Any, linear: np.ndarray, translation: np.ndarray,
                      first: dict[str, np.ndarray]) -> bool:
        """Whether the exact matrix hint agrees with the node's TRS or matrix; a TRS part that an
        animation drives may instead equal the animation's first key (Blender writes that)."""
        if not np.all(np.isfinite(exact)):
            return trs is not None and agrees(trs[0], 0) and agrees(trs[1], [0, 0, 0, 1]) and agrees(trs[2], 1)
        gl = from_gltf_matrix(linear, translation)[0]
        if agrees(gl, exact):
            return True
        if trs is None:
            return False
        t, q, s, _ = decompose(exact)
        if np.dot(q[0], trs[1]) < 0:
            q = -q
        # the export leaves out a part that is close to its default: the glTF then holds the default
        defaults = (np.zeros(3), np.array([0.0, 0, 0, 1]), np.ones(3))
        return all(agrees(given, wanted[0]) or (np.allclose(wanted[0], default) and agrees(given, default))
                   or (path in first and (agrees(given, first[path], _POSED) or agrees(-given, first[path], _POSED)))
                   for given, wanted, default, path in zip(trs, (t, q, s), defaults, ("translation", "rotation", "scale")))

    # -- meshes

    def fold_mesh_child(self, g: int) -> int:
        """The child holding a mesh node's mesh, where a tool moved it there (glTF-Transform's
        quantize gives such a node an unnamed child with the mesh and the dequantisation);
        its transform goes into the vertices. ``g`` itself when there is none."""
        r = self.r
        found = [c for c in self.children_of.get(g, [])
                 if not r.item("nodes", c).get("name") and not _extras(r.item("nodes", c))
                 and "mesh" in r.item("nodes", c) and not self.children_of.get(c)]
        if len(found) != 1:
            return g
        c = found[0]
        self.folded.add(c)
        self.affine[g] = self.local(r.item("nodes", c), f"nodes[{c}]")[0]
        self.notes.append(f"nodes[{g}]: the mesh of its unnamed child nodes[{c}] taken, with the child's transform")
        return c

    def meshes(self, m: int, node_name: str, carried: np.ndarray, affine: np.ndarray | None = None) -> list[Mesh]:
        r = self.r
        gm = r.item("meshes", m)
        where = f"meshes[{m}]"
        extras = _extras(gm)
        prims = r.get(gm, "primitives", list, where + ".primitives")
        parts: list[dict] = []
        for p in range(len(prims)):
            part = self.primitive(r.item("meshes", m)["primitives"][p], f"{where}.primitives[{p}]", carried, affine)
            if part is not None:
                parts.append(part)
        if not parts:
            return []
        if self.polygon_layout:  # one lighting material per mesh: a mesh holds one
            for part in parts:
                part["key"] = (*part["key"], part["material"]["lighting"])
        if self.contract is not None:
            exact = self.contract_mesh(parts, extras, where)
            if exact is not None:
                return [self.as_polygons(exact, extras, where, True)] if self.polygon_layout else [exact]
        # group primitives by what one SOD mesh holds once
        by_key: dict[tuple, list[dict]] = {}
        for part in parts:
            by_key.setdefault(part["key"], []).append(part)
        if len(by_key) > 1:
            what = "lighting materials / textures" if self.polygon_layout else "textures / texture materials / cull types"
            self.notes.append(f"{where} ({node_name!r}): {len(by_key)} {what}: "
                              f"split into {len(by_key)} sibling mesh nodes")
        meshes: list[Mesh] = []
        for key, group in by_key.items():
            meshes.extend(self.welded(group, key, extras, where))
        if self.polygon_layout:
            meshes = [self.as_polygons(mesh, extras, where, False) for mesh in meshes]
        return meshes

    def as_polygons(self, mesh: Mesh, extras: dict, where: str, exact: bool) -> Mesh:
        """A mesh of vertex-lighting groups (of one lighting material) as the polygons of the
        oldest versions: the contract's polygons where the triangles are still their fans.
        ``exact``: the mesh has the exported index spaces (else it was welded anew)."""
        groups = mesh.vertex_lighting_groups or []
        faces = [np.asarray(g.faces, np.int64).reshape(-1, 3, 2) for g in groups]
        triangles = np.concatenate(faces) if faces else np.zeros((0, 3, 2), np.int64)
        mesh.lighting_material = groups[0].lighting_material if groups else ""
        mesh.polygons = self.polygons_of(triangles, extras, len(mesh.vertices) if exact else 0, len(mesh.texcoords),
                                         where)
        mesh.vertex_lighting_groups = mesh.cull_type = mesh.end_indices = None
        return mesh

    def polygons_of(self, triangles: np.ndarray, extras: dict, vertices: int, texcoords: int,
                    where: str) -> list[Polygon]:
        """Polygons of triangles ``(n, 3, 2)``: the contract's corner counts (:data:`Key.POLYGONS`)
        taken where their fans from the first corner are still these triangles, in order (a
        polygon whose triangles no longer are a fan becomes 3-corner polygons); else, or without
        the hint, one 3-corner polygon per triangle. A polygon of fewer than three corners
        (:data:`Key.SHORT_POLYGONS`) comes back where its corners are below ``vertices`` and
        ``texcoords`` (``vertices`` 0: the index spaces are new, and it is left out)."""
        counts = extras.get(Key.POLYGONS) if self.contract is not None else None
        listed = [_u16(c) for c in counts] if isinstance(counts, list) else None
        if listed is None or any(c is None for c in listed):
            return [Polygon(corners=t) for t in triangles.astype("<u2")]
        sizes = cast(list[int], listed)
        short: dict[int, np.ndarray] = {}
        rows = rows_of(Key.SHORT_POLYGONS, extras.get(Key.SHORT_POLYGONS, []))
        for index, corners in rows or []:
            at, flat = _u16(index), [_u16(c) for c in corners] if isinstance(corners, list) else [None]
            if at is None or at >= len(sizes) or any(c is None for c in flat) or len(flat) != 2 * sizes[at]:
                continue
            pairs = np.asarray(flat, np.int64).reshape(-1, 2)
            if np.all(pairs[:, 0] < vertices) and np.all(pairs[:, 1] < max(texcoords, 1)):
                short[at] = pairs
        if sum(max(n - 2, 0) for n in sizes) != len(triangles):
            self.notes.append(f"{where}: the triangles are no longer the stored polygons' fans: "
                              "each triangle made a polygon")
            return [Polygon(corners=t) for t in triangles.astype("<u2")]
        out: list[Polygon] = []
        at = broken = lost = 0
        for i, n in enumerate(sizes):
            if n < 3:
                if i in short:
                    out.append(Polygon(corners=short[i].astype("<u2")))
                else:
                    lost += 1
                continue
            fan = triangles[at:at + n - 2]
            at += n - 2
            if n == 3 or (np.all(fan[:, 0] == fan[0, 0]) and np.all(fan[1:, 1] == fan[:-1, 2])):
                out.append(Polygon(corners=np.concatenate([fan[0], fan[1:, 2]]).astype("<u2")))
            else:
                broken += 1
                out.extend(Polygon(corners=t) for t in fan.astype("<u2"))
        if broken:
            self.notes.append(f"{where}: {broken} stored polygons whose triangles are no longer their fan: "
                              "each of their triangles made a polygon")
        if lost:
            self.notes.append(f"{where}: {lost} stored polygons of fewer than three corners (in no triangle) "
                              "left out")
        return out

    def primitive(self, prim: dict, where: str, carried: np.ndarray, affine: np.ndarray | None) -> dict | None:
        r = self.r
        if not isinstance(prim, dict):
            raise _fail(where, "expected an object")
        mode = r.get(prim, "mode", int, where + ".mode", 4)
        if mode in _MODE_NAMES:
            self.notes.append(f"{where}: {_MODE_NAMES[mode]} dropped (SOD meshes are triangles)")
            return None
        if mode not in (4, 5, 6):
            raise _fail(where + ".mode", f"{mode} is not a glTF primitive mode")
        if "targets" in prim:
            self.notes.append(f"{where}: morph targets dropped")
        for ext in r.get(prim, "extensions", dict, where + ".extensions", {}):
            if ext in ("KHR_draco_mesh_compression",):
                raise _fail(f"{where}.extensions.{ext}", f"compressed geometry ({ext}) is not decoded")
        attributes = r.get(prim, "attributes", dict, where + ".attributes")
        a_path = where + ".attributes.POSITION"
        position = r.accessor(r.index(attributes, "POSITION", "accessors", a_path), a_path)
        if position.shape[1] != 3:
            raise _fail(a_path, "POSITION must be VEC3")
        if position.dtype == np.dtype("<u4"):
            raise _fail(a_path, "POSITION cannot be unsigned ints (floats, or bytes and shorts with KHR_mesh_quantization)")
        n = len(position)
        if n > 16 * 1024 * 1024:
            raise _fail(a_path, f"{n} vertices in one primitive is beyond what this import reads")
        uv = None
        if "TEXCOORD_0" in attributes:
            t_path = where + ".attributes.TEXCOORD_0"
            uv = r.accessor(r.index(attributes, "TEXCOORD_0", "accessors", t_path), t_path)
            if uv.shape != (n, 2):
                raise _fail(t_path, f"TEXCOORD_0 must be VEC2 with the {words.count(n, 'element')} of POSITION")
            if uv.dtype == np.dtype("<u4"):
                raise _fail(t_path, "TEXCOORD_0 cannot be unsigned ints")
        sod_index = None
        if INDEX_ATTRIBUTE in attributes:
            i_path = f"{where}.attributes.{INDEX_ATTRIBUTE}"
            raw = r.accessor(r.index(attributes, INDEX_ATTRIBUTE, "accessors", i_path), i_path)
            if raw.shape == (n, 2) and raw.dtype == np.dtype("<u2"):
                sod_index = raw.astype(np.int64)
        if "indices" in prim:
            x_path = where + ".indices"
            acc = r.index(prim, "indices", "accessors", x_path)
            idx = r.accessor(acc, x_path, normalised_ok=False)
            if idx.shape[1] != 1 or idx.dtype.kind != "u" or r.item("accessors", acc).get("normalized"):
                raise _fail(x_path, "indices must be SCALAR unsigned bytes, shorts or ints")
            idx = idx.reshape(-1).astype(np.int64)
            if len(idx) and int(idx.max()) >= n:
                raise _fail(x_path, f"index {int(idx.max())} is beyond the {words.count(n, 'vertex', 'vertices')}")
        else:
            idx = np.arange(n, dtype=np.int64)
        if mode == 4:
            tris = idx[: len(idx) - len(idx) % 3].reshape(-1, 3)
        elif mode == 5:
            k = np.arange(max(0, len(idx) - 2))
            tris = np.stack([idx[k], idx[k + 1], idx[k + 2]], axis=1)
            odd = (k % 2) == 1
            tris[odd] = tris[odd][:, [1, 0, 2]]
        else:
            k = np.arange(1, max(1, len(idx) - 1))
            tris = np.stack([np.full(len(k), idx[0] if len(idx) else 0), idx[k], idx[k + 1]], axis=1)
        if mode != 4:
            keep = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
            tris = tris[keep]
            self.notes.append(f"{where}: triangle {'strip' if mode == 5 else 'fan'} made triangles")
        if not len(tris):
            return None
        sod_pos = position * np.array([-1.0, 1.0, 1.0])  # the export's mirror, undone
        if affine is not None:
            sod_pos = sod_pos @ affine[:3] + affine[3]
            if not np.all(np.abs(sod_pos) <= _FLOAT32_MAX):
                raise _fail(a_path, "the node's transform takes these positions beyond float32")
            if np.linalg.det(affine[:3]) < 0:
                tris = tris[:, [0, 2, 1]]
        if carried is not _IDENTITY:
            sod_pos = sod_pos @ carried
            if not np.all(np.abs(sod_pos) <= _FLOAT32_MAX):
                raise _fail(a_path, "the node's scale takes these positions beyond float32")
            if np.linalg.det(carried) < 0:
                tris = tris[:, [0, 2, 1]]
        material = self.material_of(prim, where)
        return {"where": where, "positions": sod_pos.astype("<f4"), "texcoords": None if uv is None else uv.astype("<f4"),
                "triangles": tris, "sod_index": sod_index, "material": material,
                "key": (material["texture"], material["texture_material"], material["double"])}

    def contract_mesh(self, parts: list[dict], extras: dict, where: str) -> Mesh | None:
        """The mesh exactly as exported, when every hint agrees with the glTF; else ``None``."""
        counts = (_u16(extras.get(Key.VERTEX_COUNT)), _u16(extras.get(Key.TEXCOORD_COUNT)))
        if counts[0] is None or counts[1] is None or any(p["sod_index"] is None for p in parts):
            return None
        if len({p["key"] for p in parts}) != 1:
            return None
        nv, nt = counts[0], counts[1]
        vertices = np.zeros((nv, 3), "<f4")
        texcoords = np.zeros((nt, 2), "<f4")
        have_v = np.zeros(nv, bool)
        have_t = np.zeros(nt, bool)
        for part in parts:
            index = part["sod_index"]
            if index[:, 0].max() >= nv or (nt and index[:, 1].max() >= nt):
                return None
            if not _scatter(vertices, have_v, index[:, 0], part["positions"]):
                return None
            if nt and (part["texcoords"] is None or not _scatter(texcoords, have_t, index[:, 1], part["texcoords"])):
                return None
        for key, array, have, width in ((Key.UNUSED_VERTICES, vertices, have_v, 3),
                                        (Key.UNUSED_TEXCOORDS, texcoords, have_t, 2)):
            rows = rows_of(key, extras[key]) if key in extras else []
            if rows is None:
                return None
            for index, listed in rows:
                at = _u16(index)
                value = _f32s(listed, width)
                if at is None or at >= len(array) or value is None or have[at]:
                    return None
                array[at] = value
                have[at] = True
            if not have.all():
                return None
        names = extras.get(Key.GROUPS)
        if not isinstance(names, list) or any(_text(n) is None for n in names):
            return None
        groups: list[VertexLightingGroup] = []
        used = 0
        for name in names:  # the primitives are the groups with faces, in order
            group_part: dict | None = None
            if used < len(parts) and parts[used]["material"]["lighting"] == name:
                group_part = parts[used]
                used += 1
            faces = (np.zeros((0, 3, 2), "<u2") if group_part is None
                     else group_part["sod_index"][group_part["triangles"]].astype("<u2"))
            groups.append(VertexLightingGroup(lighting_material=name, faces=faces))
        if used != len(parts):
            return None
        mesh = self.mesh_fields(parts[0]["material"], extras, where)
        mesh.vertices, mesh.texcoords, mesh.vertex_lighting_groups = vertices, texcoords, groups
        return mesh

    def welded(self, parts: list[dict], key: tuple, extras: dict, where: str) -> list[Mesh]:
        """Meshes of primitives that share one texture: vertices and texcoords welded by value."""
        positions = np.concatenate([p["positions"] for p in parts])
        has_uv = all(p["texcoords"] is not None for p in parts)
        if not has_uv and any(p["texcoords"] is not None for p in parts):
            self.notes.append(f"{where}: some primitives have no TEXCOORD_0: texture coordinates dropped")
        vertices, vertex_of = _weld(positions)
        if has_uv:
            texcoords, texcoord_of = _weld(np.concatenate([p["texcoords"] for p in parts]))
        else:
            texcoord_of = np.zeros(len(positions), np.int64)
            texcoords = np.zeros((0, 2), "<f4")
        faces_per_part = []
        base = 0
        for p in parts:
            tri = p["triangles"] + base
            faces_per_part.append((p, np.stack([vertex_of[tri], texcoord_of[tri]], axis=-1)))
            base += len(p["positions"])
        fields = self.mesh_fields(parts[0]["material"], extras, where)
        if len(vertices) <= LIMIT and len(texcoords) <= LIMIT and all(len(f) <= LIMIT for _, f in faces_per_part):
            mesh = fields
            mesh.vertices, mesh.texcoords = vertices, texcoords
            mesh.vertex_lighting_groups = [VertexLightingGroup(lighting_material=p["material"]["lighting"],
                                                               faces=f.astype("<u2")) for p, f in faces_per_part]
            return [mesh]
        # too big for one SOD mesh: blocks of faces that cannot exceed the limits
        block = LIMIT // 3
        meshes = []
        for p, f in faces_per_part:
            for start in range(0, len(f), block):
                chunk = f[start:start + block]
                vs, vi = np.unique(chunk[:, :, 0], return_inverse=True)
                ts, ti = np.unique(chunk[:, :, 1], return_inverse=True)
                mesh = self.mesh_fields(parts[0]["material"], extras, where)
                mesh.vertices = vertices[vs]
                mesh.texcoords = texcoords[ts] if has_uv else np.zeros((0, 2), "<f4")
                faces = np.stack([vi.reshape(-1, 3), ti.reshape(-1, 3) if has_uv else np.zeros((len(chunk), 3), int)], -1)
                mesh.vertex_lighting_groups = [VertexLightingGroup(lighting_material=p["material"]["lighting"],
                                                                   faces=faces.astype("<u2"))]
                meshes.append(mesh)
        self.notes.append(f"{where}: {len(vertices)} vertices, {len(texcoords)} texture coordinates: more than a SOD "
                          f"mesh holds ({LIMIT}); split into {len(meshes)} mesh nodes")
        return meshes

    def mesh_fields(self, material: dict, extras: dict, where: str) -> Mesh:
        """A mesh with its texture, texture material, cull type and the contract's other fields."""
        mesh = Mesh()
        hinted = extras.get(Key.TEXTURE_MATERIAL, "") if self.contract is not None else ""
        if (hinted is None or _text(hinted) is not None) and alpha_mode(hinted) == material["alpha_mode"]:
            mesh.texture_material = hinted if Key.TEXTURE_MATERIAL in extras else material["texture_material"]
        else:
            mesh.texture_material = material["texture_material"]
        cull = _enum_value(extras.get(Key.CULL_TYPE), CullType) if self.contract is not None else None
        if cull is not None and (cull == CullType.NONE) == material["double"]:
            mesh.cull_type = cull
        else:
            mesh.cull_type = CullType.NONE if material["double"] else CullType.BACKFACE
        mesh.texture = material["texture"]
        if self.contract is None:
            if material["bump"]:
                self.bumps[id(mesh)] = material["bump"]
            return mesh
        textures = rows_of(Key.TEXTURES, extras.get(Key.TEXTURES))
        if textures is not None and all(_text(name or "") is not None and _u32(flags or 0) is not None
                                        for name, flags in textures):
            listed = [Texture(name=name or "", flags=cast(int, _u32(flags or 0))) for name, flags in textures]
            if (listed[0].name if listed else "") == material["texture"]:
                mesh.texture, mesh.textures = None, listed
                if material["bump"] and (len(listed) < 2 or listed[1].name != material["bump"]):
                    mesh.textures = listed[:1] + [Texture(name=material["bump"], flags=0x200)]
        for key, attr, check in ((Key.MESH_FLAGS, "mesh_flags", _u32),
                                 (Key.ASSIMILATION_TEXTURE, "assimilation_texture", _text),
                                 (Key.TEXTURE_TRAILER, "texture_trailer", _u16)):
            if key in extras and check(extras[key]) is not None:
                setattr(mesh, attr, check(extras[key]))
        ends = extras.get(Key.END_INDICES)
        if isinstance(ends, list) and all(_u16(e) is not None for e in ends):
            mesh.end_indices = np.asarray(ends, "<u2")
        if "sod_texture" in material["hinted"] and material["texture"] == "" and mesh.textures is None:
            mesh.texture = material["hinted"]["sod_texture"]
        return mesh

    # -- materials

    def material_of(self, prim: dict, where: str) -> dict:
        """What one primitive's material gives a SOD mesh and group (memoised per material)."""
        r = self.r
        if "material" not in prim:
            return {"lighting": "", "texture": "", "texture_material": "default", "alpha_mode": "OPAQUE",
                    "double": False, "bump": "", "hinted": {}, "gltf": None, "unlit": False,
                    "colour": None, "roughness": 1.0}
        i = r.index(prim, "material", "materials", where + ".material")
        cache = self.__dict__.setdefault("_materials", {})
        if i in cache:
            return cache[i]
        mat = r.item("materials", i)
        mw = f"materials[{i}]"
        extras = _extras(mat)
        name = r.get(mat, "name", str, mw + ".name", f"material{i}")
        pbr = r.get(mat, "pbrMetallicRoughness", dict, mw + ".pbrMetallicRoughness", {})
        colour = r.numbers(pbr, "baseColorFactor", 4, mw + ".pbrMetallicRoughness.baseColorFactor",
                           np.ones(4))
        rough = r.get(pbr, "roughnessFactor", float, mw + ".pbrMetallicRoughness.roughnessFactor", 1.0)
        mode = r.get(mat, "alphaMode", str, mw + ".alphaMode", "OPAQUE")
        if mode not in ("OPAQUE", "MASK", "BLEND"):
            raise _fail(mw + ".alphaMode", f"{mode!r} is not OPAQUE, MASK or BLEND")
        double = r.get(mat, "doubleSided", bool, mw + ".doubleSided", False)
        unlit = UNLIT in (r.get(mat, "extensions", dict, mw + ".extensions", {}) or {})
        texture = self.texture_name(pbr.get("baseColorTexture"), mw + ".pbrMetallicRoughness.baseColorTexture")
        bump = self.texture_name(mat.get("normalTexture"), mw + ".normalTexture")
        hinted_texture = _text(extras.get(Key.TEXTURE))
        if hinted_texture is not None and (not texture or safe_name(_stem(hinted_texture)).lower() == texture.lower()):
            texture = hinted_texture
        hinted_bump = _text(extras.get(Key.BUMP_TEXTURE))
        if hinted_bump and (not bump or safe_name(_stem(hinted_bump)).lower() == bump.lower()):
            bump = hinted_bump
        lighting = self.lighting_name(name, extras)
        _sod_name(lighting, mw + ".name", "lighting material name")
        _sod_name(texture, mw + ".pbrMetallicRoughness.baseColorTexture", "texture name")
        out = {"lighting": lighting, "texture": texture, "texture_material": texture_material_of(mode),
               "alpha_mode": mode, "double": double, "bump": bump or "", "hinted": {}, "gltf": i,
               "unlit": unlit, "colour": colour, "roughness": rough, "extras": extras}
        cache[i] = out
        self.used_lighting.setdefault(lighting, out)
        return out

    def lighting_name(self, name: str, extras: dict) -> str:
        if self.contract is not None and name == "default" and Key.LIGHTING_MATERIAL not in extras \
                and not extras.get(Key.LIGHTING_MATERIAL_MISSING):
            return ""  # the export names a group without a lighting material "default"
        m = _SUFFIX.match(name)
        ours = self.contract is not None and (Key.LIGHTING_MATERIAL in extras or Key.TEXTURE_MATERIAL in extras
                                              or extras.get(Key.LIGHTING_MATERIAL_MISSING))
        if m and (m.group(1) in self.listed_lighting or ours):  # a tool's .NNN on a name several materials share
            return m.group(1)
        return name

    def texture_name(self, info: Any, where: str) -> str:
        """The sanitised name of the image a texture info points at ('' for none)."""
        if info is None:
            return ""
        r = self.r
        if not isinstance(info, dict):
            raise _fail(where, "expected an object")
        t = r.index(info, "index", "textures", where + ".index")
        tex = r.item("textures", t)
        source = r.index(tex, "source", "images", f"textures[{t}].source", None)
        if source is None:
            return ""
        if source in self.image_names:
            return self.image_names[source]
        img = r.item("images", source)
        iw = f"images[{source}]"
        raw = r.get(img, "name", str, iw + ".name", None) or r.get(tex, "name", str, f"textures[{t}].name", None)
        uri = r.get(img, "uri", str, iw + ".uri", None)
        if raw is None and uri is not None and not uri.startswith("data:"):
            raw = urllib.parse.unquote(uri)
        name = safe_name(_stem(raw or f"texture{source}"))
        self.image_names[source] = name
        try:
            if uri is not None:
                data = r.resource(uri, iw + ".uri")
            elif "bufferView" in img:
                data, _, _ = r.view(r.index(img, "bufferView", "bufferViews", iw + ".bufferView"), iw)
            else:
                data = b""
        except GltfImportError as exc:
            self.notes.append(f"{iw}: image not read ({exc.reason})")
            data = b""
        if data:
            self.images.setdefault(name, bytes(data))
        return name

    def lighting_plan(self) -> None:
        self.used_lighting: dict[str, dict] = {}
        listed = self.hints.get(Key.LIGHTING_MATERIALS)
        self.listed_lighting = {e["name"] for e in listed if isinstance(e, dict) and isinstance(e.get("name"), str)} \
            if isinstance(listed, list) else set()

    def lighting_materials(self) -> list[LightingMaterial]:
        out: list[LightingMaterial] = []
        listed = self.hints.get(Key.LIGHTING_MATERIALS)
        done: dict[str, tuple[LightingMaterial, LightingMaterial]] = {}  # name -> (as listed, as taken)
        version, contract = self.source_version, self.contract or 0
        if isinstance(listed, list):
            for k, entry in enumerate(listed):
                lm = _lighting_from(entry, entry.get("name") if isinstance(entry, dict) else None, version, contract)
                if lm is None:
                    self.notes.append(f"lighting material {k} of the extras is not readable: skipped")
                    continue
                used = self.used_lighting.get(lm.name)
                first = done.get(lm.name)
                if first is not None and first[0] is not first[1] and lm == first[0]:
                    taken = first[1]  # a copy of an edited material (1.2 lists one per mesh): edited alike
                    lm = copy.deepcopy(taken)  # a record of its own, every field as the schema has it
                elif used is not None and first is None and not _lighting_agrees(lm, used, version):
                    edited = _lighting_edited(lm, used, version)
                    self.notes.append(f"lighting material {lm.name!r}: edited in the glTF; taken from its material")
                    done[lm.name] = (lm, edited)
                    lm = edited
                done.setdefault(lm.name, (lm, lm))
                out.append(lm)
        for name, used in self.used_lighting.items():
            if name in done or name == "":
                continue
            hinted = _lighting_from(used["extras"].get(Key.LIGHTING_MATERIAL), name, version, contract)
            lm = hinted if hinted is not None and _lighting_agrees(hinted, used, version) else _lighting_edited(
                LightingMaterial(name=name), used, version, fresh=True)
            out.append(lm)
            done[name] = (lm, lm)
        return out

    # -- animation

    def animations(self) -> list[AnimationChannel]:
        r = self.r
        animations = r.items("animations")
        claimed: set[int] = set()
        channels: list[AnimationChannel] = []
        listed = self.hints.get(Key.ANIMATION_CHANNELS)
        if isinstance(listed, list):
            for k, entry in enumerate(listed):
                channel = self.listed_channel(entry, animations, claimed)
                if channel is None:
                    self.notes.append(f"animation channel {k} of the extras is not readable: skipped")
                else:
                    channels.append(channel)
        for a in range(len(animations)):
            if a in claimed:
                continue
            channels.extend(self.sampled(a))
        return channels

    def listed_channel(self, entry: Any, animations: list, claimed: set[int]) -> AnimationChannel | None:
        if not isinstance(entry, dict):
            return None
        node = _text(entry.get("node"))
        period = _number(entry.get("period"))
        kind = _enum_value(entry.get("type"), ChannelType)
        if node is None or period is None or kind is None:
            return None
        exact = self.r.raw_view(entry.get("keys"), "keys")
        a = entry.get("animation")
        width = 12 if kind == ChannelType.MATRIX else 1
        if a is None:  # not in the glTF at all: empty, or for a node of no such name
            if exact is None:
                return AnimationChannel(node=node, period=np.float32(period), channel_type=kind,
                                        keys=np.zeros((0, 4, 3) if width == 12 else 0, "<f4"))
            if len(exact) % (4 * width):
                return None
            keys = np.frombuffer(exact, "<f4").copy()
            return AnimationChannel(node=node, period=np.float32(period), channel_type=kind,
                                    keys=keys.reshape(-1, 4, 3) if width == 12 else keys)
        if isinstance(a, bool) or not isinstance(a, int) or not 0 <= a < len(animations) or a in claimed:
            return None
        sampled = self.sampled(a, exact_hint=(node, period, kind, exact))
        if len(sampled) != 1:
            return None
        claimed.add(a)
        return sampled[0]

    def sampled(self, a: int, exact_hint: tuple | None = None) -> list[AnimationChannel]:
        """One matrix (or scale) channel per node an animation drives, sampled evenly."""
        r = self.r
        anim = r.item("animations", a)
        aw = f"animations[{a}]"
        samplers = r.get(anim, "samplers", list, aw + ".samplers")
        by_node: dict[int, dict[str, tuple[np.ndarray, np.ndarray, str]]] = {}
        for c, ch in enumerate(r.get(anim, "channels", list, aw + ".channels")):
            cw = f"{aw}.channels[{c}]"
            if not isinstance(ch, dict):
                raise _fail(cw, "expected an object")
            target = r.get(ch, "target", dict, cw + ".target")
            path = r.get(target, "path", str, cw + ".target.path")
            if "node" not in target:
                continue
            node = r.index(target, "node", "nodes", cw + ".target.node")
            s = self.r.get(ch, "sampler", int, cw + ".sampler")
            if not 0 <= s < len(samplers) or not isinstance(samplers[s], dict):
                raise _fail(cw + ".sampler", f"samplers[{s}] does not exist")
            if path not in ("translation", "rotation", "scale"):
                self.notes.append(f"{cw}: {path} animation dropped (SOD animates transforms only)")
                continue
            sw = f"{aw}.samplers[{s}]"
            sampler = samplers[s]
            times = r.accessor(r.index(sampler, "input", "accessors", sw + ".input"), sw + ".input").reshape(-1)
            values = r.accessor(r.index(sampler, "output", "accessors", sw + ".output"), sw + ".output")
            interpolation = r.get(sampler, "interpolation", str, sw + ".interpolation", "LINEAR")
            width = 4 if path == "rotation" else 3
            if values.shape[1] != width:
                raise _fail(sw + ".output", f"a {path} output must have {width} components")
            per = 3 if interpolation == "CUBICSPLINE" else 1
            if len(values) != per * len(times):
                raise _fail(sw + ".output", f"{words.count(len(values), 'value')} for {words.count(len(times), 'key time')}")
            if per == 3:
                values = values[1::3]
            if np.any(np.diff(times) <= 0):
                raise _fail(sw + ".input", "key times must increase")
            by_node.setdefault(node, {})[path] = (times.astype(np.float64), values.astype(np.float64), interpolation)
        out: list[AnimationChannel] = []
        for node, paths in by_node.items():
            name = self.gltf_to_name.get(node)
            if name is None:
                self.notes.append(f"{aw}: drives node {node}, which is in no scene: dropped")
                continue
            channel = self.channel_of(node, name, paths, exact_hint, aw)
            if channel is not None:
                out.append(channel)
        return out

    def channel_of(self, node: int, name: str, paths: dict, exact_hint: tuple | None, aw: str) -> AnimationChannel | None:
        gn = self.r.item("nodes", node)
        times_all = [p[0] for p in paths.values()]
        longest = max(times_all, key=len)
        period_glTF = float(max(t[-1] for t in times_all))
        n = max(1, len(longest) - 1)
        scale_only = set(paths) == {"scale"} and all(np.allclose(v[1], v[1][:, :1]) for v in paths.values())
        if exact_hint is not None:
            hint_node, period, kind, exact = exact_hint
            if hint_node != name:
                return None
            hinted_times = key_times(n, period)
            if hinted_times is None:
                hinted_times = (np.arange(n + 1) * FALLBACK_KEY_SPACING).astype("<f4")
            same_times = all(len(t) == n + 1 for t in times_all) and agrees(longest, hinted_times)
            if not same_times:
                period = period_glTF
            if kind == ChannelType.SCALE and scale_only:
                keys = paths["scale"][1][:n, 0].astype("<f4")
                if exact is not None and len(exact) == 4 * n:
                    hinted = np.frombuffer(exact, "<f4")
                    fixed = np.where(np.isfinite(hinted), hinted, 1.0)
                    if agrees(fixed, keys):
                        keys = hinted.copy()
                return AnimationChannel(node=name, period=np.float32(period), channel_type=kind, keys=keys)
            if kind == ChannelType.MATRIX and same_times and set(paths) == {"translation", "rotation", "scale"}:
                t, q, s = (paths[p][1] for p in ("translation", "rotation", "scale"))
                keys = compose(t, q, s)[:n].astype("<f4")
                if exact is not None and len(exact) == 48 * n:
                    hinted = np.frombuffer(exact, "<f4").reshape(n, 4, 3)
                    if _keys_agree(hinted, t, q, s):
                        keys = hinted.copy()
                return AnimationChannel(node=name, period=np.float32(period), keys=keys)
        # sample evenly: n keys over the duration, the closing key (equal to the first) dropped
        period = period_glTF if period_glTF > 0 else n * FALLBACK_KEY_SPACING
        at = np.arange(n) * (period / n)
        base_t = self.r.numbers(gn, "translation", 3, f"nodes[{node}].translation", _ZERO3)
        base_q = self.r.numbers(gn, "rotation", 4, f"nodes[{node}].rotation", _UNIT_Q)
        base_s = self.r.numbers(gn, "scale", 3, f"nodes[{node}].scale", _ONE3)
        def sampled(path: str, rotation: bool = False) -> np.ndarray:
            times, values, interpolation = paths[path]
            return _sample(times, values, interpolation, at, rotation)

        if scale_only:
            keys = sampled("scale")[:, 0].astype("<f4")
            return AnimationChannel(node=name, period=np.float32(period), channel_type=ChannelType.SCALE, keys=keys)
        t = sampled("translation") if "translation" in paths else np.tile(base_t, (n, 1))
        q = sampled("rotation", rotation=True) if "rotation" in paths else np.tile(base_q, (n, 1))
        s = sampled("scale") if "scale" in paths else np.tile(base_s, (n, 1))
        return AnimationChannel(node=name, period=np.float32(period), keys=compose(t, q, s).astype("<f4"))

    # -- the mesh list of the oldest layout

    def mesh_list(self, outs: list[_NodeOut]) -> list[Mesh]:
        """The oldest layout (1.0): the meshes in a list of their own, and every node naming the
        one it shows; ``outs`` are the nodes in file order, which this changes to that layout.

        The list is the contract's (:data:`Key.MESHES`), an entry taken while its glTF mesh
        still carries the entry's name (a mesh no node shows comes from a glTF mesh no node
        shows); then the meshes of nodes that no entry holds, named after their node. Nodes
        showing one glTF mesh name one mesh. A node showing no mesh keeps a stored name that
        names no mesh of the list. A node that shows a mesh takes the stored type the contract
        gives (:data:`Key.NODE_TYPE`), else 0, as the nodes of the one real file do.
        """
        r = self.r
        shown: dict[int, Mesh] = {}  # glTF mesh -> its mesh as the first node showing it made it
        for o in outs:
            if o.gltf_mesh is not None and o.node.mesh is not None:
                shown.setdefault(o.gltf_mesh, o.node.mesh)
        listed: list[Mesh] = []
        held: set[int] = set()
        gltf_meshes = r.items("meshes")
        rows = rows_of(Key.MESHES, self.hints.get(Key.MESHES)) if self.contract is not None else None
        for k, (hinted_name, index) in enumerate(rows or []):
            name = _text(hinted_name or "")
            at = index if type(index) is int and 0 <= index < len(gltf_meshes) else None
            if name is None or at is None or (_extras(gltf_meshes[at]).get(Key.NAME) or "") != name:
                self.notes.append(f"mesh list entry {k} of the extras ({hinted_name!r}): no glTF mesh holds it "
                                  "(it had no triangles, or was edited away): dropped")
                continue
            mesh: Mesh | None = shown.get(at)
            if mesh is None:  # a mesh no node shows
                made = self.meshes(at, name, _IDENTITY)
                mesh = made[0] if made else None
            if mesh is None or id(mesh) in held:
                self.notes.append(f"mesh list entry {k} of the extras ({name!r}): its glTF mesh has no triangles, "
                                  "or another entry holds it: dropped")
                continue
            mesh.name = name
            listed.append(mesh)
            held.add(id(mesh))
        names = {m.name for m in listed}
        for o in outs:
            node, mesh = o.node, o.node.mesh
            if mesh is not None:
                first = shown.get(o.gltf_mesh) if o.gltf_mesh is not None else None
                if first is not None and first is not mesh and id(first) in held:
                    mesh.name = first.name
                    if mesh == first:  # the same glTF mesh, made the same way: one mesh of the list
                        mesh = first
                if id(mesh) not in held:
                    mesh.name = _fresh(node.name, names)
                    names.add(mesh.name)
                    listed.append(mesh)
                    held.add(id(mesh))
                node.mesh_name = mesh.name
            else:
                hinted = o.mesh_name_hint
                node.mesh_name = hinted if hinted and hinted not in names else ""
            if mesh is not None or o.role == "mesh":
                hinted_type = o.type_hint if o.type_hint not in (None, NodeType.EMITTER) else None
                node.node_type = hinted_type if hinted_type is not None else NodeType.NULL
            node.mesh = None
            exact = self.matrix16.get(o.gltf) if o.gltf is not None else None
            if exact is None:  # the MATRIX34 with a fourth column 0 0 0 1 (the assumed element order)
                exact = np.zeros((4, 4), "<f4")
                exact[:, :3], exact[3, 3] = np.asarray(node.local_transform, "<f4").reshape(4, 3), 1.0
            node.local_transform = exact
        return listed

    # -- file tables and the end

    def file_tables(self, sod: Sod) -> None:
        hints = self.hints if self.contract is not None else {}
        legacy = rows_of(Key.LEGACY_TABLE, hints.get(Key.LEGACY_TABLE))
        if legacy is not None:
            entries = []
            for first, second, hexed in legacy:
                first, second = first or "", second or ""
                if _text(first) is not None and _text(second) is not None:
                    try:
                        data = bytes.fromhex(hexed) if isinstance(hexed, str) else b""
                    except ValueError:
                        data = b""
                    if len(data) == 7:
                        entries.append(LegacyEntry(first=first, second=second, data=data))
            sod.legacy_table = entries
        refs = rows_of(Key.ANIMATION_REFERENCES, hints.get(Key.ANIMATION_REFERENCES))
        if refs is not None:
            out = []
            for kind, node, anim, offset in refs:
                node, anim = node or "", anim or ""
                if (_u8(kind) is not None and _text(node) is not None and _text(anim) is not None
                        and (offset is None or _number(offset) is not None)):
                    out.append(AnimationReference(reference_type=cast(int, _u8(kind)), node=node, anim=anim,
                                                  playback_offset=None if offset is None else np.float32(_number(offset))))
            sod.animation_references = out
        elif Key.ANIMATION_REFERENCES not in hints and self.contract is not None and Key.LIGHTING_MATERIALS in hints:
            sod.animation_references = None

    def mesh_tables(self, sod: Sod) -> None:
        """Where the tables go with the meshes (1.2): the contract's, while they still do; else
        the ones the meshes imply (:func:`~sodschema.format.tables.derived_tables`), with at most one
        material after the meshes' (a stored trailing one such as ``Default`` first): a
        material no mesh names any longer (a tool merged two) is dropped."""
        found = table_mismatches(sod)
        if not found:
            return
        sod.legacy_table, materials = derived_tables(sod)
        meshes = len(table_meshes(sod))
        dropped = [m.name for m in materials[meshes + 1:]]
        sod.lighting_materials = materials[:meshes + 1]
        self.notes.append(f"texture and lighting-material tables derived from the meshes ({len(found)} "
                          f"{'entry' if len(found) == 1 else 'entries'} no longer went with them)"
                          + (f"; lighting materials no mesh names dropped: {', '.join(map(repr, dropped))}"
                             if dropped else ""))

    def finish(self, sod: Sod) -> GltfImport:
        from ..semantics.versionconv import convert_version

        bumps = [self.bumps.get(id(n.mesh)) if n.mesh is not None else None for n in sod.nodes]
        _fill_by_version(sod)
        self.mesh_tables(sod)
        target = self.asked_version or self.source_version
        if target not in supported():
            raise GltfImportError(f"version {target!r} cannot be written ({', '.join(supported())})")
        if target != sod.version:
            sod, dropped = convert_version(sod, target, lossy=True)
            self.notes.extend(f"version {target}: dropped {d}" for d in dropped)
        for node, bump in zip(sod.nodes, bumps):
            if bump and node.mesh is not None and node.mesh.textures is not None and len(node.mesh.textures) == 1:
                node.mesh.textures.append(Texture(name=bump, flags=0x200))
                node.mesh.mesh_flags = (node.mesh.mesh_flags or 0) | 2
        return GltfImport(sod, self.notes, self.images, self.contract)


# --------------------------------------------------------------------------------------------
# helpers of the import


_IDENTITY: np.ndarray = np.eye(3)
_IDENTITY.flags.writeable = False
_ZERO3, _ONE3, _UNIT_Q = np.zeros(3), np.ones(3), np.array([0.0, 0.0, 0.0, 1.0])
_FLIP3 = np.diag([-1.0, 1.0, 1.0])
_FLIP_X = np.array([-1.0, 1.0, 1.0])


def _affine4(m: np.ndarray) -> np.ndarray:
    """A MATRIX34 as a 4x4 for row vectors."""
    out = np.eye(4)
    out[:, :3] = m
    return out


def _rotation(q: np.ndarray) -> np.ndarray:
    """The 3x3 rotation of one quaternion (x y z w), normalised; plain floats, for speed."""
    x, y, z, w = (float(v) for v in q)
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm == 0:
        return np.eye(3)
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _fill_by_version(sod: Sod) -> None:
    """Give every field the model's version has and the extras left out its default, and
    clear the fields the version does not have (the schema's version conditions decide)."""
    from ..format.schema import ANIMATION_REFERENCE, LIGHTING_MATERIAL, MESH, SOD
    from ..semantics.versionconv import default_for
    from ..format.versions import VersionSet

    def fill(record: Any, obj: Any) -> None:
        for name in record.fields:
            guard = record.field_of[name].guard
            if guard is None or not isinstance(guard.condition, VersionSet):
                continue
            if sod.version in guard.condition.names:
                if getattr(obj, name) is None:
                    setattr(obj, name, default_for(guard, name))
            else:
                setattr(obj, name, None)

    fill(SOD, sod)
    for lm in sod.lighting_materials:
        fill(LIGHTING_MATERIAL, lm)
    for mesh in [n.mesh for n in sod.nodes if n.mesh is not None] + list(sod.meshes or []):
        fill(MESH, mesh)
    for ref in sod.animation_references or []:
        fill(ANIMATION_REFERENCE, ref)


def _version_has(name: str, version: str) -> bool:
    """Whether the meshes of files of ``version`` hold the field ``name`` (the schema's guard)."""
    from ..format.schema import MESH
    from ..format.versions import VersionSet

    guard = MESH.field_of[name].guard
    return guard is None or not isinstance(guard.condition, VersionSet) or version in guard.condition.names


def _fresh(name: str, taken: set) -> str:
    """``name``, or ``name_2``, ``name_3`` ... where it is taken."""
    candidate, n = name, 1
    while candidate in taken:
        n += 1
        candidate = f"{name}_{n}"
    return candidate


def _weld(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of a float32 array in first-seen order, and each row's index among them
    (rows are equal when their numbers are: -0.0 is 0.0)."""
    values = values + np.float32(0.0)  # -0.0 + 0.0 is 0.0, so the bits compare as the numbers do
    keys = np.ascontiguousarray(values).view("<u4").reshape(len(values), -1)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty(len(order), np.int64)
    rank[order] = np.arange(len(order))
    return values[first[order]], rank[inverse.reshape(-1)]


def _stem(name: str) -> str:
    """A texture name without folder and extension."""
    base = re.split(r"[\\/]", name)[-1]
    stem, dot, ext = base.rpartition(".")
    return stem if dot and stem and len(ext) <= 4 else base


def _scatter(target: np.ndarray, have: np.ndarray, index: np.ndarray, values: np.ndarray) -> bool:
    """Put ``values`` at ``index`` of ``target``; False where two values for one index differ."""
    bits_t = target.view("<u4")
    bits_v = np.ascontiguousarray(values).view("<u4")
    seen = have[index]
    if np.any(bits_t[index[seen]] != bits_v[seen]):
        return False
    target[index] = values
    if np.any(target.view("<u4")[index] != bits_v):  # one index given two values within this part
        return False
    have[index] = True
    return True


def _lighting_from(entry: Any, name: Any, version: str, contract: int) -> LightingMaterial | None:
    """A lighting material of the extras (its ``lighting_model`` as the contract writes it:
    :func:`~sodschema.gltf.contract.model_byte`), or ``None`` where a value is not readable."""
    if not isinstance(entry, dict) or _text(name) is None:
        return None
    colours = [_f32s(entry.get(k), 3) for k in ("ambient", "diffuse", "specular")]
    power = _number(entry.get("specular_power"))
    model = model_byte(entry.get("lighting_model"), version, contract)
    extra = entry.get("extra")
    if any(c is None for c in colours) or power is None or model is None:
        return None
    if extra is not None and _u8(extra) is None:
        return None
    ambient, diffuse, specular = (cast(np.ndarray, c) for c in colours)  # none is None (checked above)
    return LightingMaterial(name=name, ambient=ambient, diffuse=diffuse, specular=specular,
                            specular_power=np.float32(power), lighting_model=model,
                            extra=None if extra is None else _u8(extra))


def _lighting_agrees(lm: LightingMaterial, used: dict, version: str) -> bool:
    """Whether exporting ``lm`` (of a file of ``version``) gives the glTF material ``used`` stands for."""
    model = lighting_model(lm, version)
    return (agrees(base_colour(lm.diffuse)[:3], used["colour"][:3])
            and agrees(roughness(model, lm.specular_power), used["roughness"])
            and (model == LightingModel.CONSTANT) == used["unlit"])


def _lighting_edited(lm: LightingMaterial, used: dict, version: str, fresh: bool = False) -> LightingMaterial:
    """``lm`` with what the glTF material says: diffuse from the base colour, the model from
    unlit / roughness (a roughness below 1 is phong with the exponent that gives it); a model
    that changes is stored as ``version`` stores it (:func:`~sodschema.semantics.scene.lighting_byte`)."""
    diffuse = np.asarray(used["colour"][:3], "<f4")
    was = lighting_model(lm, version)
    model = was
    power = lm.specular_power
    if used["unlit"]:
        model = LightingModel.CONSTANT
    elif fresh or not agrees(roughness(was, lm.specular_power), used["roughness"]):
        rough = float(used["roughness"])
        if 0 < rough < 1:
            model, power = LightingModel.PHONG, np.float32(2.0 / (rough * rough) - 2.0)
        elif model in (LightingModel.CONSTANT, LightingModel.PHONG) or fresh:
            model = LightingModel.LAMBERT
    elif model == LightingModel.CONSTANT:
        model = LightingModel.LAMBERT
    stored: Any = lm.lighting_model if model is None or (model == was and not fresh) else lighting_byte(model, version)
    return LightingMaterial(name=lm.name, ambient=lm.ambient if not fresh else diffuse.copy(), diffuse=diffuse,
                            specular=lm.specular, specular_power=power, lighting_model=stored, extra=lm.extra)


def _keys_agree(hinted: np.ndarray, t: np.ndarray, q: np.ndarray, s: np.ndarray) -> bool:
    """Whether the export of the exact keys ``hinted`` gives the sampled outputs (closing key included)."""
    if not np.all(np.isfinite(hinted)):
        return False
    keys = np.concatenate([hinted, hinted[:1]]).astype(np.float64)
    ht, hq, hs, _ = decompose(keys)
    for k in range(1, len(hq)):
        if np.dot(hq[k - 1], hq[k]) < 0:
            hq[k] = -hq[k]
    return agrees(ht.astype("<f4"), t) and agrees(hq.astype("<f4"), q) and agrees(hs.astype("<f4"), s)


def _sample(times: np.ndarray, values: np.ndarray, interpolation: str, at: np.ndarray,
            rotation: bool = False) -> np.ndarray:
    """Values of one sampler at the times ``at`` (clamped at both ends)."""
    if len(times) == 1:
        return np.repeat(values[:1], len(at), axis=0)
    k = np.clip(np.searchsorted(times, at, side="right") - 1, 0, len(times) - 2)
    if interpolation == "STEP":
        k = np.searchsorted(times, at, side="right") - 1
        return values[np.clip(k, 0, len(values) - 1)]
    w = np.clip((at - times[k]) / (times[k + 1] - times[k]), 0.0, 1.0)[:, None]
    a, b = values[k], values[k + 1]
    if rotation:
        b = np.where(np.sum(a * b, axis=1, keepdims=True) < 0, -b, b)
        out = a * (1 - w) + b * w
        return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-12)
    return a * (1 - w) + b * w


def from_gltf(data: bytes, *, folder: PathLike | None = None, version: str | None = None) -> GltfImport:
    """Import glTF JSON or GLB bytes. ``folder`` is where a ``.gltf``'s files are (none are read
    without it); ``version`` the SOD version to make (default: the file's own, else 1.8).

    Raises :class:`GltfImportError` (a :class:`~sodschema.base.errors.SodError`) for any malformed
    input, naming the JSON path.
    """
    if version is not None and version not in supported():
        raise GltfImportError(f"version {version!r} cannot be written ({', '.join(supported())})")
    reader = _Reader(data, Path(folder) if folder is not None else None)
    try:
        return _Importer(reader, version).run()
    except RecursionError:  # pragma: no cover - every walk here is iterative
        raise GltfImportError("the glTF nests too deeply") from None


def load_gltf(path: PathLike, version: str | None = None) -> GltfImport:
    """Import the ``.gltf`` or ``.glb`` at ``path`` (its resources from its own folder)."""
    p = Path(path)
    return from_gltf(p.read_bytes(), folder=p.parent, version=version)


MIP_LEVELS = 4
"""Half-size copies written beside each texture (``NAME.1`` to ``NAME.4``), as stock files have."""


def save_textures(result: GltfImport, folder: PathLike) -> list[str]:
    """Write each image of ``result`` as ``NAME.tga`` (24-bit, or 32-bit with alpha) in
    ``folder``, with the half-size copies ``NAME.1`` to ``NAME.4`` (uncompressed TGA). Returns
    the notes (an image Pillow cannot read is skipped with a note)."""
    import io

    from PIL import Image

    notes: list[str] = []
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    for name, data in result.images.items():
        try:
            with Image.open(io.BytesIO(data)) as image:
                image.load()
                alpha = "A" in image.getbands() or "transparency" in image.info
                picture = image.convert("RGBA" if alpha else "RGB")
        except Exception as exc:  # noqa: BLE001  (Pillow raises many kinds for a broken image)
            notes.append(f"texture {name!r}: the image could not be read ({type(exc).__name__}: {exc})")
            continue
        for level in range(MIP_LEVELS + 1):
            buffer = io.BytesIO()
            picture.save(buffer, format="TGA", compression=None)
            atomic_write(path_inside(out, f"{name}.tga" if level == 0 else f"{name}.{level}"), buffer.getvalue())
            picture = picture.resize((max(1, picture.width // 2), max(1, picture.height // 2)), Image.Resampling.LANCZOS)
    return notes


