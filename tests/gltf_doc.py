"""A glTF document built here the way other tools write one (for the import's tests): a
data: URI buffer (or a ``.glb``), accessors of any attribute, meshes, nodes, materials, images."""

from __future__ import annotations

import base64
import io

import numpy as np
import pygltflib as gl
from PIL import Image

from sodschema.gltf import from_gltf

TRIANGLE = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], "<f4")
QUAD = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], "<f4")


class Doc:
    """A glTF document written the way other tools write one: data in one data: URI buffer."""

    def __init__(self) -> None:
        self.doc = gl.GLTF2(scene=0, scenes=[gl.Scene(nodes=[])])
        self.doc.asset = gl.Asset(version="2.0", generator="a test")
        self.blob = bytearray()

    def view(self, payload: bytes, stride: int | None = None) -> int:
        self.blob.extend(b"\0" * (-len(self.blob) % 4))
        self.doc.bufferViews.append(gl.BufferView(buffer=0, byteOffset=len(self.blob), byteLength=len(payload),
                                                  byteStride=stride))
        self.blob.extend(payload)
        return len(self.doc.bufferViews) - 1

    def accessor(self, array, kind: str, component: int | None = None, normalized: bool = False) -> int:
        array = np.asarray(array)
        if component is None:
            component = {np.dtype("<f4"): 5126, np.dtype("<u2"): 5123, np.dtype("<u4"): 5125,
                         np.dtype("u1"): 5121, np.dtype("<i2"): 5122, np.dtype("i1"): 5120}[array.dtype]
        flat = array.reshape(len(array), -1)
        acc = gl.Accessor(bufferView=self.view(array.tobytes()), componentType=component, count=len(array), type=kind,
                          normalized=normalized or None)
        if kind == "VEC3" and array.dtype.kind == "f":
            acc.min, acc.max = flat.min(axis=0).tolist(), flat.max(axis=0).tolist()
        self.doc.accessors.append(acc)
        return len(self.doc.accessors) - 1

    def mesh(self, *primitives: dict, name: str = "m") -> int:
        prims = []
        for p in primitives:
            attributes = gl.Attributes(POSITION=self.accessor(np.asarray(p["positions"], "<f4"), "VEC3"))
            if "uv" in p:
                attributes.TEXCOORD_0 = self.accessor(np.asarray(p["uv"], "<f4"), "VEC2")
            for name, values in p.get("attributes", {}).items():  # any other: its dtype decides the type
                values = np.asarray(values)
                kind = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4"}[values.shape[1]]
                setattr(attributes, name, self.accessor(values, kind, normalized=values.dtype.kind == "u"
                                                        and name.startswith(("COLOR", "WEIGHTS"))))
            prim = gl.Primitive(attributes=attributes, material=p.get("material"), mode=p.get("mode", 4))
            if "targets" in p:
                prim.targets = [{k: self.accessor(np.asarray(v, "<f4"), "VEC3") for k, v in t.items()}
                                for t in p["targets"]]
            if "indices" in p:
                prim.indices = self.accessor(np.asarray(p["indices"], "<u2"), "SCALAR")
            prims.append(prim)
        self.doc.meshes.append(gl.Mesh(name=name, primitives=prims))
        return len(self.doc.meshes) - 1

    def node(self, name: str, *, parent: int | None = None, top: bool = False, **kw) -> int:
        self.doc.nodes.append(gl.Node(name=name, **kw))
        i = len(self.doc.nodes) - 1
        if parent is not None:
            self.doc.nodes[parent].children.append(i)
        elif top:
            self.doc.scenes[0].nodes.append(i)
        return i

    def material(self, name: str, **kw) -> int:
        self.doc.materials.append(gl.Material(name=name, **kw))
        return len(self.doc.materials) - 1

    def image(self, name: str, size: int = 32, alpha: bool = False) -> int:
        out = io.BytesIO()
        Image.new("RGBA" if alpha else "RGB", (size, size), (10, 200, 30, 128) if alpha else (10, 200, 30)).save(out, "PNG")
        self.doc.images.append(gl.Image(name=name, mimeType="image/png", bufferView=self.view(out.getvalue())))
        self.doc.textures.append(gl.Texture(source=len(self.doc.images) - 1))
        return len(self.doc.textures) - 1

    def gltf(self) -> bytes:
        self.doc.buffers = [gl.Buffer(byteLength=len(self.blob),
                                      uri="data:application/octet-stream;base64," + base64.b64encode(bytes(self.blob)).decode())]
        return self.doc.to_json().encode()

    def glb(self) -> bytes:
        """The document as one ``.glb`` (its buffer the binary chunk)."""
        self.doc.buffers = [gl.Buffer(byteLength=len(self.blob))]
        self.doc.set_binary_blob(bytes(self.blob))
        return b"".join(self.doc.save_to_bytes())

    def load(self, **kw):
        return from_gltf(self.gltf(), **kw)


