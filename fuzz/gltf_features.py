"""Small glTF files that reach what our own exports never write, as seeds for the glTF target.

Our export of a SOD file has no skin, no morph target, no vertex colour, no texture transform
and no compressed geometry, so seeds made from it leave those readings of the import unreached.
:func:`feature_files` writes one small document for each (and one of them all), the way other
tools lay them out: a skin with joints, weights and inverse bind matrices and an animation;
morph targets with default weights; ``COLOR_0`` as normalised bytes and as floats;
``KHR_texture_transform`` on a second UV set with ``EXT_texture_webp``; quantised positions
(``KHR_mesh_quantization``); ``EXT_mesh_gpu_instancing``; ``KHR_draco_mesh_compression``
(encoded by DracoPy); ``EXT_meshopt_compression`` (encoded by meshoptimizer); names latin-1
cannot hold; an unlit and an emissive material. Each comes as a GLB and as glTF JSON with a
``data:`` URI, so the fuzzer mutates both containers.
"""

from __future__ import annotations

import base64
import io
import json
import math
import struct
from collections.abc import Callable, Iterator

import numpy as np

__all__ = ["feature_files"]

_COMPONENTS = {np.dtype("<f4"): 5126, np.dtype("<u4"): 5125, np.dtype("<u2"): 5123, np.dtype("<i2"): 5122,
               np.dtype("u1"): 5121, np.dtype("i1"): 5120}
_KINDS = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 16: "MAT4"}
_QUAD = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], "<f4")
_QUAD_FACES = np.array([0, 1, 2, 0, 2, 3], "<u2")


class _Doc:
    """A glTF document under construction: one buffer, appended to view by view."""

    def __init__(self) -> None:
        self.doc: dict = {"asset": {"version": "2.0", "generator": "sodschema fuzz seeds"}, "scene": 0,
                          "scenes": [{"nodes": []}], "nodes": [], "meshes": [], "accessors": [], "bufferViews": []}
        self.blob = bytearray()
        self.fallback: int | None = None
        """The byte length of a meshopt fallback buffer (buffer 1, which holds no data)."""

    def buffers(self, first: dict) -> list[dict]:
        if self.fallback is None:
            return [first]
        return [first, {"byteLength": self.fallback, "extensions": {"EXT_meshopt_compression": {"fallback": True}}}]

    def uses(self, extension: str, required: bool = False) -> None:
        for key in ("extensionsUsed", *(("extensionsRequired",) if required else ())):
            names = self.doc.setdefault(key, [])
            if extension not in names:
                names.append(extension)

    def view(self, payload: bytes, **extra) -> int:
        self.blob.extend(b"\0" * (-len(self.blob) % 4))
        self.doc["bufferViews"].append({"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(payload), **extra})
        self.blob.extend(payload)
        return len(self.doc["bufferViews"]) - 1

    def accessor(self, array, *, normalized: bool = False, view: int | None = None, bounds: bool = False) -> int:
        array = np.ascontiguousarray(array)
        flat = array.reshape(len(array), -1)
        acc: dict = {"bufferView": self.view(array.tobytes()) if view is None else view,
                     "componentType": _COMPONENTS[array.dtype], "count": len(array), "type": _KINDS[flat.shape[1]]}
        if normalized:
            acc["normalized"] = True
        if bounds:
            acc["min"], acc["max"] = flat.min(axis=0).tolist(), flat.max(axis=0).tolist()
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def add(self, table: str, item: dict) -> int:
        self.doc.setdefault(table, []).append(item)
        return len(self.doc[table]) - 1

    def mesh(self, positions, faces=_QUAD_FACES, *, name: str = "mesh", material: int | None = None,
             attributes: dict | None = None, targets: list | None = None, weights: list | None = None) -> int:
        prim: dict = {"attributes": {"POSITION": self.accessor(np.asarray(positions, "<f4"), bounds=True)}}
        for key, values in (attributes or {}).items():
            values = np.asarray(values)
            prim["attributes"][key] = self.accessor(values, normalized=values.dtype.kind in "ui" and key.startswith(
                ("COLOR", "WEIGHTS", "TEXCOORD")))
        if faces is not None:
            prim["indices"] = self.accessor(np.asarray(faces, "<u2"))
        if material is not None:
            prim["material"] = material
        if targets:
            prim["targets"] = [{k: self.accessor(np.asarray(v, "<f4"), bounds=True) for k, v in t.items()}
                               for t in targets]
        mesh: dict = {"name": name, "primitives": [prim]}
        if weights is not None:
            mesh["weights"] = weights
        return self.add("meshes", mesh)

    def node(self, name: str, *, parent: int | None = None, **kw) -> int:
        i = self.add("nodes", {"name": name, **kw})
        if parent is None:
            self.doc["scenes"][0]["nodes"].append(i)
        else:
            self.doc["nodes"][parent].setdefault("children", []).append(i)
        return i

    def image(self, size: int = 4, fmt: str = "PNG") -> int:
        from PIL import Image

        out = io.BytesIO()
        Image.new("RGBA", (size, size), (200, 40, 10, 128)).save(out, fmt, **({"lossless": True} if fmt == "WEBP" else {}))
        return self.add("images", {"mimeType": f"image/{fmt.lower()}", "bufferView": self.view(out.getvalue())})

    def texture(self, source: int) -> int:
        return self.add("textures", {"source": source})

    def gltf(self) -> bytes:
        doc = dict(self.doc, buffers=self.buffers({"byteLength": len(self.blob), "uri": "data:application/octet-stream;base64,"
                                                   + base64.b64encode(bytes(self.blob)).decode()}))
        return json.dumps(doc, separators=(",", ":")).encode()

    def glb(self) -> bytes:
        doc = dict(self.doc, buffers=self.buffers({"byteLength": len(self.blob)}))
        text = json.dumps(doc, separators=(",", ":")).encode()
        text += b" " * (-len(text) % 4)
        binary = bytes(self.blob) + b"\0" * (-len(self.blob) % 4)
        body = struct.pack("<I4s", len(text), b"JSON") + text + struct.pack("<I4s", len(binary), b"BIN\0") + binary
        return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def _skin(d: _Doc) -> None:
    """A strip of two quads on two joints, the upper turned by an animation."""
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 2, 0], [1, 2, 0]], "<f4")
    joints = np.zeros((6, 4), "u1")
    joints[:, 1] = 1
    weights = np.array([[1, 0, 0, 0]] * 2 + [[0.5, 0.5, 0, 0]] * 2 + [[0, 1, 0, 0]] * 2, "<f4")
    m = d.mesh(positions, [0, 1, 3, 0, 3, 2, 2, 3, 5, 2, 5, 4], name="strip",
               attributes={"JOINTS_0": joints, "WEIGHTS_0": weights})
    rig = d.node("rig")
    lower = d.node("lower", parent=rig)
    turn = [0.0, 0.0, math.sin(math.pi / 8), math.cos(math.pi / 8)]
    upper = d.node("upper", parent=lower, translation=[0.0, 1.0, 0.0], rotation=turn)
    bind = np.stack([np.eye(4), np.eye(4)])
    bind[1, 3, 1] = -1.0  # column-major: the inverse of a move up by one
    d.add("skins", {"joints": [lower, upper], "skeleton": rig,
                    "inverseBindMatrices": d.accessor(bind.reshape(2, 16).astype("<f4"))})
    d.node("skinned", mesh=m, skin=0)
    times = d.accessor(np.array([[0.0], [1.0]], "<f4"), bounds=True)
    turns = d.accessor(np.array([[0, 0, 0, 1], turn], "<f4"))
    d.add("animations", {"name": "bend", "samplers": [{"input": times, "output": turns, "interpolation": "LINEAR"}],
                         "channels": [{"sampler": 0, "target": {"node": upper, "path": "rotation"}}]})


def _morph(d: _Doc) -> None:
    m = d.mesh(_QUAD, name="morph", targets=[{"POSITION": [[0, 0, 1]] * 4}, {"POSITION": [[0.5, 0, 0]] * 4}],
               weights=[0.25, 0.5])
    d.node("morphed", mesh=m)


def _colours(d: _Doc) -> None:
    bytes_ = np.array([[255, 0, 0, 255], [0, 255, 0, 255], [0, 0, 255, 128], [255, 255, 255, 255]], "u1")
    d.node("bytes", mesh=d.mesh(_QUAD, name="coloured", attributes={"COLOR_0": bytes_}))
    floats = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], "<f4")
    d.node("floats", mesh=d.mesh(_QUAD + 2, name="tinted", attributes={"COLOR_0": floats}), translation=[2.0, 0, 0])


def _textured(d: _Doc) -> None:
    png, webp = d.image(), d.image(fmt="WEBP")
    colour = d.texture(png)
    d.doc["textures"][colour]["extensions"] = {"EXT_texture_webp": {"source": webp}}
    d.uses("EXT_texture_webp")
    normal = d.texture(png)
    d.uses("KHR_texture_transform")
    d.uses("KHR_materials_emissive_strength")
    transform = {"offset": [0.5, 0.0], "rotation": 0.3, "scale": [2.0, 2.0], "texCoord": 1}
    d.add("samplers", {"magFilter": 9729, "wrapS": 33648})
    d.doc["textures"][colour]["sampler"] = 0
    glow = d.add("materials", {"name": "glow", "emissiveFactor": [1.0, 1.0, 0.0], "normalTexture": {"index": normal},
                               "pbrMetallicRoughness": {"baseColorTexture": {
                                   "index": colour, "texCoord": 1, "extensions": {"KHR_texture_transform": transform}},
                                   "baseColorFactor": [1, 1, 1, 0.5]},
                               "alphaMode": "BLEND", "doubleSided": True,
                               "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}}})
    uv = _QUAD[:, :2]
    d.node("painted", mesh=d.mesh(_QUAD, name="painted", material=glow,
                                  attributes={"TEXCOORD_0": uv, "TEXCOORD_1": uv * 0.5}))
    d.uses("KHR_materials_unlit")
    flat = d.add("materials", {"name": "flat", "extensions": {"KHR_materials_unlit": {}},
                               "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.4, 0.6, 1.0]}})
    d.node("unlit", mesh=d.mesh(_QUAD, name="flat", material=flat), translation=[0, 2.0, 0])


def _quantised(d: _Doc) -> None:
    d.uses("KHR_mesh_quantization", required=True)
    positions = np.array([[0, 0, 0], [32767, 0, 0], [32767, 32767, 0], [0, 32767, 0]], "<i2")
    prim = {"attributes": {"POSITION": d.accessor(positions, normalized=True, bounds=True),
                           "TEXCOORD_0": d.accessor(np.array([[0, 0], [255, 0], [255, 255], [0, 255]], "u1"),
                                                    normalized=True)},
            "indices": d.accessor(_QUAD_FACES)}
    m = d.add("meshes", {"name": "quantised", "primitives": [prim]})
    d.node("quantised", mesh=m, scale=[2.0, 2.0, 2.0], translation=[0.0, 0.0, -1.0])


def _instanced(d: _Doc) -> None:
    d.uses("EXT_mesh_gpu_instancing")
    moves = d.accessor(np.array([[0, 0, 0], [3, 0, 0], [0, 3, 0]], "<f4"))
    turns = d.accessor(np.array([[0, 0, 0, 1], [0, 0.7071068, 0, 0.7071068], [0, 0, 0, 1]], "<f4"))
    sizes = d.accessor(np.array([[1, 1, 1], [1, 1, 1], [2, 2, 2]], "<f4"))
    d.node("instanced", mesh=d.mesh(_QUAD, name="tile"), extensions={"EXT_mesh_gpu_instancing": {"attributes": {
        "TRANSLATION": moves, "ROTATION": turns, "SCALE": sizes}}})


def _names(d: _Doc) -> None:
    m = d.mesh(_QUAD, name="Крыло")
    d.add("materials", {"name": "船体"})
    d.doc["meshes"][m]["primitives"][0]["material"] = len(d.doc["materials"]) - 1
    top = d.node("Ωmega")
    d.node("Ωmega", parent=top, mesh=m)
    d.node("", parent=top, mesh=m, matrix=[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 2, 3, 1])


def _draco(d: _Doc) -> None:
    import DracoPy

    d.uses("KHR_draco_mesh_compression", required=True)
    uv = np.ascontiguousarray(_QUAD[:, :2], dtype=np.float64)
    payload = DracoPy.encode(_QUAD, _QUAD_FACES.reshape(-1, 3).astype("<u4"), tex_coord=uv, preserve_order=True)
    decoded = DracoPy.decode(payload)
    ids = {}
    for uid in range(8):  # DracoPy numbers the attributes itself: find which is which
        found = decoded.get_attribute_by_unique_id(uid)
        if found is not None:
            ids["POSITION" if np.asarray(found["data"]).reshape(4, -1).shape[1] == 3 else "TEXCOORD_0"] = uid
    view = d.view(payload)
    prim = {"attributes": {"POSITION": d.add("accessors", {"componentType": 5126, "count": 4, "type": "VEC3",
                                                           "min": [0, 0, 0], "max": [1, 1, 0]}),
                           "TEXCOORD_0": d.add("accessors", {"componentType": 5126, "count": 4, "type": "VEC2"})},
            "indices": d.add("accessors", {"componentType": 5123, "count": 6, "type": "SCALAR"}),
            "extensions": {"KHR_draco_mesh_compression": {"bufferView": view, "attributes": ids}}}
    d.node("draco", mesh=d.add("meshes", {"name": "draco", "primitives": [prim]}))


def _meshopt(d: _Doc) -> None:
    import meshoptimizer

    d.uses("EXT_meshopt_compression", required=True)
    vertices = np.ascontiguousarray(_QUAD)
    faces = np.ascontiguousarray(_QUAD_FACES.astype("<u4"))
    packed_vertices = meshoptimizer.encode_vertex_buffer(vertices, len(vertices), 12)
    packed_faces = meshoptimizer.encode_index_buffer(faces, len(faces), len(vertices))
    # the compressed bytes live in buffer 0; buffer 1 is the fallback glTF asks for, without data
    views = []
    for payload, count, stride, mode, target in ((packed_vertices, 4, 12, "ATTRIBUTES", 34962),
                                                 (packed_faces, 6, 4, "TRIANGLES", 34963)):
        at = len(d.blob) + (-len(d.blob) % 4)
        d.view(payload)
        d.doc["bufferViews"][-1] = {"buffer": 1, "byteLength": count * stride, "target": target,
                                    **({"byteStride": stride} if mode == "ATTRIBUTES" else {}),
                                    "extensions": {"EXT_meshopt_compression": {
                                        "buffer": 0, "byteOffset": at, "byteLength": len(payload), "byteStride": stride,
                                        "count": count, "mode": mode}}}
        views.append(len(d.doc["bufferViews"]) - 1)
    prim = {"attributes": {"POSITION": d.add("accessors", {"bufferView": views[0], "componentType": 5126, "count": 4,
                                                           "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]})},
            "indices": d.add("accessors", {"bufferView": views[1], "componentType": 5125, "count": 6,
                                           "type": "SCALAR"})}
    d.node("meshopt", mesh=d.add("meshes", {"name": "meshopt", "primitives": [prim]}))
    d.fallback = 12 * 4 + 6 * 4


_FEATURES: dict[str, Callable[[_Doc], None]] = {
    "skin": _skin, "morph": _morph, "colours": _colours, "textured": _textured, "quantised": _quantised,
    "instanced": _instanced, "names": _names, "draco": _draco, "meshopt": _meshopt}


def feature_files() -> Iterator[tuple[str, bytes]]:
    """``(name, bytes)`` of each feature's document, and of one holding them all, as GLB
    (``name.glb``) and as glTF JSON with a ``data:`` URI (``name.gltf``)."""
    for name, build in [*_FEATURES.items(), ("all", None)]:
        d = _Doc()
        for each in ([build] if build is not None else _FEATURES.values()):
            each(d)
        glb, gltf = d.glb(), d.gltf()
        yield f"{name}.glb", glb
        yield f"{name}.gltf", gltf
