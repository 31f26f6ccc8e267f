"""One way to read a glTF 2.0 document: the container (``.gltf`` JSON or ``.glb``), its
buffers (``data:`` URIs, the GLB's binary chunk, files in the glTF's own folder), buffer views
and accessors, each checked as it is read, with the glTF numbers (component types, buffer view
targets, primitive modes) named once here.

Every malformed input is a :class:`GltfImportError` naming the JSON path of the offending
value (``accessors[3].count``, ``glb.header.length``).
"""

from __future__ import annotations

import base64
import binascii
import json
import math
import re
import struct
import urllib.parse
from pathlib import Path
from typing import Any, overload

import numpy as np

from ..base.errors import SodError
from ..base import words
from ..format.versions import MAGICS
from .contract import UNLIT

__all__ = ["Document", "GltfImportError"]

# -- the numbers of the glTF 2.0 specification (section 5)

BYTE, UNSIGNED_BYTE, SHORT, UNSIGNED_SHORT, UNSIGNED_INT, FLOAT = 5120, 5121, 5122, 5123, 5125, 5126
"""Accessor component types."""
COMPONENT_TYPES: dict[int, tuple[str, float | None]] = {
    BYTE: ("<i1", 127.0), UNSIGNED_BYTE: ("<u1", 255.0), SHORT: ("<i2", 32767.0),
    UNSIGNED_SHORT: ("<u2", 65535.0), UNSIGNED_INT: ("<u4", None), FLOAT: ("<f4", None)}
"""Component type -> numpy type and the divisor of a normalised value (none for ints above 16 bits and floats)."""
_ITEM_SIZES = {dtype: np.dtype(dtype).itemsize for dtype, _ in COMPONENT_TYPES.values()}
"""Numpy type of a component -> its size in bytes."""
INDEX_TYPES = (UNSIGNED_BYTE, UNSIGNED_SHORT, UNSIGNED_INT)
"""The component types of indices (and sparse indices)."""
TYPE_WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
"""Accessor type -> numbers per element."""
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
"""Buffer view targets: vertex attributes, indices."""
POINTS, LINES, LINE_LOOP, LINE_STRIP, TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN = range(7)
"""Primitive modes."""
MODE_NAMES = {POINTS: "points", LINES: "lines", LINE_LOOP: "line loops", LINE_STRIP: "line strips",
              TRIANGLES: "triangles", TRIANGLE_STRIP: "triangle strips", TRIANGLE_FAN: "triangle fans"}
GLB_MAGIC, GLB_VERSION, GLB_HEADER = b"glTF", 2, 12
"""The GLB header: magic, container version, its size in bytes."""
CHUNK_JSON, CHUNK_BIN, CHUNK_HEADER = b"JSON", b"BIN\0", 8
"""GLB chunk types and the size of a chunk header."""

SUPPORTED_EXTENSIONS = frozenset({"KHR_mesh_quantization", UNLIT, "KHR_materials_emissive_strength",
                                  "KHR_texture_transform", "KHR_draco_mesh_compression", "EXT_meshopt_compression",
                                  "KHR_meshopt_compression", "EXT_texture_webp", "EXT_mesh_gpu_instancing"})
"""Extensions a file may require: read, or safe to ignore for a SOD model."""

DRACO = "KHR_draco_mesh_compression"
MESHOPT = ("EXT_meshopt_compression", "KHR_meshopt_compression")
MESHOPT_MODES = ("ATTRIBUTES", "TRIANGLES", "INDICES")
MESHOPT_FILTERS: dict[str, Any] = {
    "NONE": None,
    "OCTAHEDRAL": lambda m: m.decode_filter_oct,
    "QUATERNION": lambda m: m.decode_filter_quat,
    "EXPONENTIAL": lambda m: m.decode_filter_exp,
}
"""The filters of a meshopt buffer view, each the meshoptimizer function that undoes it."""

REQUIRED = object()
"""The default of :meth:`Document.get` for a value that must be there."""
_ABSENT = object()


class GltfImportError(SodError):
    """A glTF file that cannot be imported; ``path`` is the JSON path of the offending value."""


FLOAT32_MAX = float(np.finfo(np.float32).max)


def finite(value: Any) -> bool:
    """A JSON number (not a bool) that float32 arithmetic can take: finite, and within the
    float32 range (SOD stores float32; a larger number would become infinity there)."""
    if type(value) is float:
        return math.isfinite(value) and -FLOAT32_MAX <= value <= FLOAT32_MAX
    return type(value) is int and -FLOAT32_MAX <= value <= FLOAT32_MAX


def fail(path: str, reason: str) -> GltfImportError:
    return GltfImportError(reason, path=path)


def _no_constant(name: str) -> Any:
    raise ValueError(f"non-finite number {name} is not JSON")


def parse_json(data: bytes, path: str) -> dict:
    try:
        text = data.decode("utf-8-sig")
        doc = json.loads(text, parse_constant=_no_constant)
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise fail(path, f"not glTF JSON: {exc}") from None
    if not isinstance(doc, dict):
        raise fail(path, "the glTF JSON is not an object")
    return doc


def split_glb(data: bytes) -> tuple[dict, bytes | None]:
    """The JSON and the binary chunk (if any) of a GLB (glTF 2.0, section 4.4)."""
    if len(data) < GLB_HEADER + CHUNK_HEADER:
        raise fail("glb", f"a GLB needs a {GLB_HEADER}-byte header and a chunk; the file has "
                   f"{words.count(len(data), 'byte')}")
    _, version, length = struct.unpack_from("<4sII", data)
    if version != GLB_VERSION:
        raise fail("glb.header.version", f"GLB version {version}: only {GLB_VERSION} is glTF 2.0")
    if length != len(data):
        raise fail("glb.header.length", f"the header says {words.count(length, 'byte')}, the file has {len(data)}")
    chunks: list[tuple[bytes, bytes]] = []
    at = GLB_HEADER
    while at < length:
        if at + CHUNK_HEADER > length:
            raise fail(f"glb.chunks[{len(chunks)}]", f"chunk header at byte {at} runs past the end")
        size, kind = struct.unpack_from("<I4s", data, at)
        start = at + CHUNK_HEADER
        if start + size > length:
            raise fail(f"glb.chunks[{len(chunks)}].chunkLength",
                       f"chunk of {words.count(size, 'byte')} at byte {at} runs past the end ({length})")
        chunks.append((kind, data[start:start + size]))
        at = start + size + (-size % 4 if start + size + (-size % 4) <= length else 0)
    if not chunks or chunks[0][0] != CHUNK_JSON:
        raise fail("glb.chunks[0]", "the first GLB chunk is not JSON")
    binary = chunks[1][1] if len(chunks) > 1 and chunks[1][0] == CHUNK_BIN else None
    return parse_json(chunks[0][1], "glb.chunks[0]"), binary


def glb(json_chunk: bytes, binary: bytes | None = None) -> bytes:
    """A GLB of a JSON chunk and an optional binary chunk, each padded to 4 bytes (JSON with
    spaces, the binary with zeros), as :func:`split_glb` reads it."""
    chunks = [(CHUNK_JSON, json_chunk + b" " * (-len(json_chunk) % 4))]
    if binary is not None:
        chunks.append((CHUNK_BIN, binary + b"\0" * (-len(binary) % 4)))
    total = GLB_HEADER + sum(CHUNK_HEADER + len(c) for _, c in chunks)
    parts = [struct.pack("<4sII", GLB_MAGIC, GLB_VERSION, total)]
    for kind, payload in chunks:
        parts += [struct.pack("<I4s", len(payload), kind), payload]
    return b"".join(parts)


class Document:
    """The glTF JSON with checked access to its objects, buffers and accessors."""

    def __init__(self, data: bytes, folder: Path | None) -> None:
        data = bytes(data)
        self.budget = max(1 << 20, 16 * len(data))
        """Most bytes an accessor without a buffer view (all zeros, or sparse) may expand to."""
        if data[:4] == GLB_MAGIC:
            self.json, self.binary = split_glb(data)
        elif data.startswith(MAGICS):  # the other direction: a SOD given to the import
            magic = next(m for m in MAGICS if data.startswith(m))
            raise fail("", f"a SOD file, not glTF (it starts with {magic!r}); SOD becomes glTF with "
                            "sod convert --to glb|gltf")
        else:
            self.json, self.binary = parse_json(data, ""), None
        self.folder = folder
        self.buffers: dict[int, bytes] = {}
        self.accessors: dict[int, np.ndarray] = {}
        self.decoded: dict[int, bytes] = {}
        """Buffer view -> its meshopt-decoded bytes."""
        self.tables: dict[str, list] = {}
        """Top-level array name -> the array, once checked to be one."""
        self.views: dict[int, tuple[memoryview, int, int]] = {}
        """Buffer view -> what :meth:`view` gives."""
        asset = self.get(self.json, "asset", dict, "asset")
        version = self.get(asset, "version", str, "asset.version")
        if not version.startswith("2."):
            raise fail("asset.version", f"glTF version {version!r}: only 2.x is read")
        required = self.get(self.json, "extensionsRequired", list, "extensionsRequired", [])
        for i, name in enumerate(required):
            if not isinstance(name, str):
                raise fail(f"extensionsRequired[{i}]", f"expected an extension name, found {type(name).__name__}")
            if name not in SUPPORTED_EXTENSIONS:
                raise fail(f"extensionsRequired[{i}]", f"the file requires the extension {name!r}, "
                           "which this import does not decode")

    # -- plain values

    def get(self, obj: dict, key: str, kind: Any, path: str, default: Any = REQUIRED) -> Any:
        if type(obj) is dict:  # the common case first: a value of exactly the kind asked for
            value = obj.get(key, _ABSENT)
            if type(value) is kind and kind is not float:
                return value
            if value is _ABSENT and default is not REQUIRED:
                return default
        if not isinstance(obj, dict):
            raise fail(path.rsplit(".", 1)[0], "expected an object")
        value = obj.get(key, _ABSENT)
        if value is _ABSENT:
            if default is REQUIRED:
                raise fail(path, "missing")
            return default
        if kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise fail(path, f"expected an integer, found {type(value).__name__}")
        elif kind is float:
            if not finite(value):
                raise fail(path, f"expected a finite number, found {value!r:.40}")
            value = float(value)
        elif not isinstance(value, kind):
            raise fail(path, f"expected {getattr(kind, '__name__', kind)}, found {type(value).__name__}")
        return value

    def index(self, obj: dict, key: str, table: str, path: str, default: Any = REQUIRED) -> Any:
        if type(obj) is dict:  # the common case first: an int within a table already read
            value = obj.get(key)
            items = self.tables.get(table)
            if type(value) is int and items is not None and 0 <= value < len(items):
                return value
        value = self.get(obj, key, int, path, default)
        if value is default and default is not REQUIRED:
            return value
        if not 0 <= value < len(self.items(table)):
            raise fail(path, f"{table}[{value}] does not exist ({len(self.items(table))} {table})")
        return value

    def items(self, table: str) -> list:
        """The array ``table`` of the document (``nodes``, ``accessors`` ...), empty where absent."""
        found = self.tables.get(table)
        if found is not None:
            return found
        value = self.json.get(table, [])
        if not isinstance(value, list):
            raise fail(table, "expected an array")
        self.tables[table] = value
        return value

    def item(self, table: str, i: int) -> dict:
        items = self.tables.get(table)
        if items is not None and 0 <= i < len(items):  # the common case, as below
            value = items[i]
            if type(value) is dict:
                return value
        items = self.items(table)
        if not 0 <= i < len(items):  # callers check references first; this keeps a slip an error
            raise fail(f"{table}[{i}]", f"does not exist ({table} holds {words.count(len(items), 'entry', 'entries')})")
        value = items[i]
        if not isinstance(value, dict):
            raise fail(f"{table}[{i}]", "expected an object")
        return value

    @overload
    def numbers(self, obj: dict, key: str, n: int, path: str) -> np.ndarray | None: ...

    @overload
    def numbers(self, obj: dict, key: str, n: int, path: str, default: np.ndarray) -> np.ndarray: ...

    def numbers(self, obj: dict, key: str, n: int, path: str, default: Any = None) -> np.ndarray | None:
        if type(obj) is dict and key not in obj and default is not REQUIRED:
            return default  # as below, without the look-up's checks
        value = self.get(obj, key, list, path, REQUIRED if default is REQUIRED else None)
        if value is None:
            return default
        if len(value) != n:
            raise fail(path, f"expected {n} numbers, found {len(value)}")
        if all((type(v) is float or type(v) is int) and -FLOAT32_MAX <= v <= FLOAT32_MAX for v in value):
            return np.array(value, dtype=np.float64)  # (NaN compares false: the loop below names it)
        for i, v in enumerate(value):
            if not finite(v):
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
                raise fail(where, "no uri, and no GLB binary chunk for it")
            data = self.binary
        else:
            data = self.resource(uri, where + ".uri")
        if length < 0 or length > len(data):
            raise fail(where + ".byteLength", f"{words.count(length, 'byte')}, but the data has {len(data)}")
        self.buffers[i] = data[:length]
        return self.buffers[i]

    def resource(self, uri: str, path: str) -> bytes:
        """The bytes of a ``data:`` URI or of a file in the glTF's own folder."""
        if uri.startswith("data:"):
            head, comma, payload = uri.partition(",")
            if not comma:
                raise fail(path, "data: URI without a comma")
            try:
                if head.endswith(";base64"):
                    return base64.b64decode(payload, validate=True)
                return urllib.parse.unquote_to_bytes(payload)
            except (binascii.Error, ValueError) as exc:
                raise fail(path, f"data: URI does not decode: {exc}") from None
        name = urllib.parse.unquote(uri)
        if re.match(r"^[A-Za-z][A-Za-z0-9+.-]*:", name) or name.startswith(("/", "\\")) or "\0" in name:
            raise fail(path, f"resource {uri!r}: only data: URIs and files beside the glTF are read")
        parts = re.split(r"[\\/]", name)
        if any(p in ("..", "") for p in parts):
            raise fail(path, f"resource {uri!r} leaves the glTF's folder")
        if self.folder is None:
            raise fail(path, f"resource {uri!r} is a file, and the glTF was given without its folder")
        base = self.folder.resolve()
        target = base.joinpath(*parts).resolve()
        if base not in target.parents:
            raise fail(path, f"resource {uri!r} leaves the glTF's folder")
        try:
            return target.read_bytes()
        except OSError as exc:
            raise fail(path, f"resource {uri!r} cannot be read: {exc.strerror or exc}") from None

    def view(self, i: int, path: str) -> tuple[memoryview, int, int]:
        """Buffer bytes (a view of the buffer, not a copy), byte offset and stride (0 = packed)
        of buffer view ``i`` (decoded where it is meshopt-compressed: :meth:`meshopt`); read
        once, then remembered."""
        if i in self.views:
            return self.views[i]
        self.views[i] = found = self.read_view(i)
        return found

    def read_view(self, i: int) -> tuple[memoryview, int, int]:
        bv = self.item("bufferViews", i)
        where = f"bufferViews[{i}]"
        compressed = None
        if "extensions" in bv:
            extensions = self.get(bv, "extensions", dict, where + ".extensions", {}) or {}
            compressed = next((e for e in MESHOPT if e in extensions), None)
        if compressed is not None:
            if i not in self.decoded:
                self.decoded[i] = self.meshopt(self.get(extensions, compressed, dict, f"{where}.extensions.{compressed}"),
                                               f"{where}.extensions.{compressed}")
            data = self.decoded[i]
            stride = self.get(bv, "byteStride", int, where + ".byteStride", 0)
            length = self.get(bv, "byteLength", int, where + ".byteLength")
            if len(data) < length:
                raise fail(where + ".byteLength", f"{words.count(length, 'byte')}, but the decoded data has {len(data)}")
            return memoryview(data)[:length], 0, stride
        data = self.buffer(self.index(bv, "buffer", "buffers", where + ".buffer"), where)
        offset = self.get(bv, "byteOffset", int, where + ".byteOffset", 0)
        length = self.get(bv, "byteLength", int, where + ".byteLength")
        stride = self.get(bv, "byteStride", int, where + ".byteStride", 0)
        if offset < 0 or length < 1 or offset + length > len(data):
            raise fail(where, f"bytes {offset} to {offset + length} are outside the buffer ({words.count(len(data), 'byte')})")
        if stride and not (4 <= stride <= 252 and stride % 4 == 0):
            raise fail(where + ".byteStride", f"{stride}: must be a multiple of 4 from 4 to 252")
        return memoryview(data)[offset:offset + length], offset, stride

    def meshopt(self, ext: dict, where: str) -> bytes:
        """The bytes of an ``EXT_meshopt_compression`` buffer view, decoded by meshoptimizer
        (its vertex, index and index-sequence codecs and filters)."""
        import meshoptimizer

        source = self.buffer(self.index(ext, "buffer", "buffers", where + ".buffer"), where)
        offset = self.get(ext, "byteOffset", int, where + ".byteOffset", 0)
        length = self.get(ext, "byteLength", int, where + ".byteLength")
        stride = self.get(ext, "byteStride", int, where + ".byteStride")
        count = self.get(ext, "count", int, where + ".count")
        mode = self.get(ext, "mode", str, where + ".mode")
        filter_ = self.get(ext, "filter", str, where + ".filter", "NONE")
        if offset < 0 or length < 1 or offset + length > len(source):
            raise fail(where, f"bytes {offset} to {offset + length} are outside the buffer "
                       f"({words.count(len(source), 'byte')})")
        if count < 1 or stride < 1 or count * stride > self.budget:
            raise fail(where + ".count", f"{words.count(count, 'element')} of {words.count(stride, 'byte')}: "
                       f"more than this input can stand for ({self.budget:,} bytes)")
        if mode not in MESHOPT_MODES:
            raise fail(where + ".mode", f"{mode!r} is not one of {', '.join(MESHOPT_MODES)}")
        if filter_ not in MESHOPT_FILTERS:
            raise fail(where + ".filter", f"{filter_!r} is not one of {', '.join(MESHOPT_FILTERS)}")
        if mode == "ATTRIBUTES" and stride % 4:
            raise fail(where + ".byteStride", f"{stride}: meshopt attributes have a multiple of 4")
        if mode != "ATTRIBUTES" and stride not in (2, 4):
            raise fail(where + ".byteStride", f"{stride}: meshopt indices are 2 or 4 bytes")
        payload = np.frombuffer(source, np.uint8, count=length, offset=offset)
        try:
            # each output array is allocated by meshoptimizer at count * stride bytes (its raw
            # dtype= mode allocates count elements only, too few for the decoder's writes)
            if mode == "ATTRIBUTES":
                data = np.ascontiguousarray(meshoptimizer.decode_vertex_buffer(count, stride, payload)).view(np.uint8)
                data = data.reshape(-1)
                if filter_ != "NONE":
                    data = MESHOPT_FILTERS[filter_](meshoptimizer)(data, count, stride)
            else:
                decode = meshoptimizer.decode_index_buffer if mode == "TRIANGLES" else meshoptimizer.decode_index_sequence
                written = np.ascontiguousarray(decode(count, stride, payload)).view(np.uint8).reshape(-1)
                data = written[:count * stride]  # the decoder writes stride-byte indices from the start
        except (ValueError, RuntimeError) as exc:
            raise fail(where, f"the meshopt data does not decode: {exc}") from None
        out = bytes(data)
        if len(out) != count * stride:
            raise fail(where, f"decoded to {words.count(len(out), 'byte')}, not the {count * stride} it says")
        return out

    def draco_extension(self, prim: dict, where: str) -> dict | None:
        """A primitive's ``KHR_draco_mesh_compression`` object, or ``None``."""
        extensions = self.get(prim, "extensions", dict, where + ".extensions", {}) or {}
        if DRACO not in extensions:
            return None
        return self.get(extensions, DRACO, dict, f"{where}.extensions.{DRACO}")

    def draco(self, prim: dict, where: str) -> dict[str, np.ndarray]:
        """The attributes (by glTF name) and ``indices`` of a Draco-compressed primitive,
        decoded by DracoPy, each as its accessor says (normalised integers as fractions)."""
        import DracoPy

        ext = self.draco_extension(prim, where)
        assert ext is not None  # the caller asked for a Draco primitive
        ew = f"{where}.extensions.{DRACO}"
        data, _, _ = self.view(self.index(ext, "bufferView", "bufferViews", ew + ".bufferView"), ew)
        try:
            mesh = DracoPy.decode(bytes(data))
        except Exception as exc:  # noqa: BLE001  (DracoPy raises its own kinds and RuntimeError)
            raise fail(ew + ".bufferView", f"the Draco data does not decode: {exc}") from None
        out: dict[str, np.ndarray] = {}
        attributes = self.get(prim, "attributes", dict, where + ".attributes")
        for name, uid in self.get(ext, "attributes", dict, ew + ".attributes").items():
            aw = f"{ew}.attributes.{name}"
            if isinstance(uid, bool) or not isinstance(uid, int):
                raise fail(aw, f"expected an attribute id, found {type(uid).__name__}")
            found = mesh.get_attribute_by_unique_id(uid)
            if found is None:
                raise fail(aw, f"the Draco data has no attribute {uid}")
            values = np.asarray(found["data"])
            values = values.reshape(len(values), -1)
            if name in attributes:
                acc = self.item("accessors", self.index(attributes, name, "accessors", f"{where}.attributes.{name}"))
                component = acc.get("componentType")
                if acc.get("normalized") is True and component in COMPONENT_TYPES:
                    scale = COMPONENT_TYPES[component][1]
                    if scale is not None:
                        values = np.maximum(values.astype(np.float64) / scale, -1.0)
                count = acc.get("count")
                if count != len(values):
                    raise fail(aw, f"decoded {words.count(len(values), 'element')}, the accessor says {count}")
            if values.dtype.kind == "f" and not np.isfinite(values).all():
                raise fail(aw, "decodes to non-finite numbers")
            out[name] = values
        faces = getattr(mesh, "faces", None)
        if faces is not None:
            out["indices"] = np.asarray(faces, dtype=np.int64).reshape(-1)
        return out

    def raw_view(self, i: Any, path: str) -> bytes | None:
        """A buffer view's bytes for a hint, or ``None`` when it is no valid view."""
        if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < len(self.items("bufferViews")):
            return None
        try:
            data, _, stride = self.view(i, path)
        except GltfImportError:
            return None
        return bytes(data) if not stride else None

    def accessor(self, i: int, path: str, *, normalised_ok: bool = True) -> np.ndarray:
        """Accessor ``i`` as a ``(count, width)`` array (float64 for floats and normalised values)."""
        if i in self.accessors:
            return self.accessors[i]
        acc = self.item("accessors", i)
        where = f"accessors[{i}]"
        try:
            component = self.get(acc, "componentType", int, where + ".componentType")
            if component not in COMPONENT_TYPES:
                raise fail(where + ".componentType", f"{component} is not a glTF component type")
            kind = self.get(acc, "type", str, where + ".type")
            if kind not in TYPE_WIDTHS:
                raise fail(where + ".type", f"{kind!r} is not a glTF accessor type")
            count = self.get(acc, "count", int, where + ".count")
            if count < 1:
                raise fail(where + ".count", f"{count}: an accessor holds at least one element")
            normalised = self.get(acc, "normalized", bool, where + ".normalized", False)
            dtype, scale = COMPONENT_TYPES[component]
            if normalised and scale is None:
                raise fail(where + ".normalized", "only integer components are normalised")
            width = TYPE_WIDTHS[kind]
            item = _ITEM_SIZES[dtype]
            if kind.startswith("MAT") and item < 4:
                raise fail(where + ".type", "matrices of bytes and shorts have column padding; not read")
            if "bufferView" in acc:
                data, _, stride = self.view(self.index(acc, "bufferView", "bufferViews", where + ".bufferView"), where)
                offset = self.get(acc, "byteOffset", int, where + ".byteOffset", 0)
                size = item * width
                step = stride or size
                if step < size:
                    raise fail(where, f"elements of {words.count(size, 'byte')} do not fit the byteStride {step} of its buffer view")
                if offset < 0 or offset % item:
                    raise fail(where + ".byteOffset", f"{offset}: must be a non-negative multiple of {item}")
                if offset + step * (count - 1) + size > len(data):
                    raise fail(where, f"{words.count(count, 'element')} of {words.count(size, 'byte')} (stride {step}) from "
                                f"byte {offset} would run past its buffer view ({words.count(len(data), 'byte')})")
                array = np.ndarray((count, width), dtype=dtype, buffer=data, offset=offset,
                                   strides=(step, item)).copy()
            else:
                if count * width * item > self.budget:
                    raise fail(where + ".count", f"{words.count(count, 'element')} with no buffer view: more than this "
                                f"input can stand for ({self.budget:,} bytes)")
                array = np.zeros((count, width), dtype=dtype)
            if "sparse" in acc:
                self.sparse(acc["sparse"], array, where + ".sparse", dtype)
            if array.dtype.kind == "f" and not np.isfinite(array).all():
                raise fail(where, "holds non-finite numbers")
            if normalised:
                if not normalised_ok:
                    raise fail(where + ".normalized", "not allowed here")
                array = np.maximum(array.astype(np.float64) / scale, -1.0)
        except GltfImportError as exc:
            if path and path not in exc.path:
                raise fail(exc.path, f"{exc.reason} (used at {path})") from None
            raise
        self.accessors[i] = array
        return array

    def sparse(self, sparse: Any, array: np.ndarray, where: str, dtype: str) -> None:
        count = self.get(sparse, "count", int, where + ".count")
        if not 1 <= count <= len(array):
            raise fail(where + ".count", f"{count}: must be from 1 to the accessor's count {len(array)}")
        indices = self.get(sparse, "indices", dict, where + ".indices")
        values = self.get(sparse, "values", dict, where + ".values")
        component = self.get(indices, "componentType", int, where + ".indices.componentType")
        if component not in INDEX_TYPES:
            raise fail(where + ".indices.componentType", f"{component}: sparse indices are unsigned integers")
        idx = self._packed(indices, count, COMPONENT_TYPES[component][0], 1, where + ".indices").reshape(-1)
        if (idx >= len(array)).any() or (np.diff(idx.astype(np.int64)) <= 0).any():
            raise fail(where + ".indices", "indices must increase and stay below the accessor's count")
        vals = self._packed(values, count, dtype, array.shape[1], where + ".values")
        array[idx.astype(np.int64)] = vals

    def _packed(self, obj: dict, count: int, dtype: str, width: int, where: str) -> np.ndarray:
        data, _, _ = self.view(self.index(obj, "bufferView", "bufferViews", where + ".bufferView"), where)
        offset = self.get(obj, "byteOffset", int, where + ".byteOffset", 0)
        size = np.dtype(dtype).itemsize * width * count
        if offset < 0 or offset + size > len(data):
            raise fail(where, f"{words.count(count, 'element')} from byte {offset} would run past the buffer view "
                        f"({words.count(len(data), 'byte')})")
        return np.frombuffer(data, dtype=dtype, count=count * width, offset=offset).reshape(count, width)


