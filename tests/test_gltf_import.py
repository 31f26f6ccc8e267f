"""glTF import: our export of every corpus file comes back byte for byte; edits in the glTF win
over the hints; the game's conventions on glTF files these tests write themselves."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest
from conftest import corpus_files, need

import sodschema
from sodschema.cli import main

pytest.importorskip("pygltflib")
from sodschema.gltf import GltfImportError, from_gltf, load_gltf, to_gltf

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


# --------------------------------------------------------------------------------------------
# every corpus file, through the command line, as .glb and as .gltf with its .bin


@pytest.mark.parametrize("suffix", ["glb", "gltf"])
@pytest.mark.parametrize("corpus_file", corpus_files())
def test_corpus_file_comes_back_byte_for_byte(corpus_file, suffix, tmp_path):
    f = need(corpus_file)
    exported = tmp_path / f"ship.{suffix}"
    back = tmp_path / "back.sod"
    assert main(["convert", str(f.path), "--to", suffix, "-o", str(exported)]) == 0
    assert main(["convert", str(exported), "--to", "sod", "-o", str(back)]) == 0
    assert back.read_bytes() == f.read(), f.name


def test_the_exports_hold_no_copy_of_the_file():
    """The bytes come from accessors and checked hints: no extras value is the file or its JSON."""
    data = (EXAMPLES / "shuttle.sod").read_bytes()
    glb = to_gltf(sodschema.parse(data), binary=True).files["model.glb"]
    doc = _glb_json(glb)
    text = json.dumps(doc)
    assert data.hex()[:64] not in text and "vertices" not in text
    assert from_gltf(glb).contract == 1


# --------------------------------------------------------------------------------------------
# edits win over hints


def _glb_json(glb: bytes) -> dict:
    size = struct.unpack_from("<I", glb, 12)[0]
    return json.loads(glb[20:20 + size])


def _glb_with(glb: bytes, doc: dict, binary: bytes | None = None) -> bytes:
    size = struct.unpack_from("<I", glb, 12)[0]
    old_bin = glb[20 + size:]
    chunk = json.dumps(doc).encode()
    chunk += b" " * (-len(chunk) % 4)
    if binary is not None:
        old_bin = struct.pack("<I4s", len(binary), b"BIN\0") + binary
    body = struct.pack("<I4s", len(chunk), b"JSON") + chunk + old_bin
    return b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body


def _binary(glb: bytes) -> bytearray:
    size = struct.unpack_from("<I", glb, 12)[0]
    return bytearray(glb[20 + size + 8:])


def test_a_moved_vertex_arrives_moved():
    sod = sodschema.load(EXAMPLES / "shuttle.sod")
    glb = to_gltf(sod, binary=True).files["model.glb"]
    doc = _glb_json(glb)
    node = next(i for i, n in enumerate(sod.nodes) if n.mesh is not None)
    accessor = doc["accessors"][doc["meshes"][doc["nodes"][node]["mesh"]]["primitives"][0]["attributes"]["POSITION"]]
    view = doc["bufferViews"][accessor["bufferView"]]
    binary = _binary(glb)
    at = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
    x, y, z = struct.unpack_from("<3f", binary, at)
    struct.pack_into("<3f", binary, at, x + 0.5, y, z)
    accessor["max"][0] = max(accessor["max"][0], x + 0.5)
    back = from_gltf(_glb_with(glb, doc, bytes(binary))).sod
    moved = back.nodes[node].mesh.vertices
    assert np.any(np.all(np.isclose(moved, [-(x + 0.5), y, z]), axis=1))  # the SOD frame mirrors X back
    assert not np.any(np.all(moved == np.float32([-x, y, z]), axis=1)) or len(moved) > len(sod.nodes[node].mesh.vertices)


def test_a_changed_base_colour_arrives_changed():
    sod = sodschema.load(EXAMPLES / "shuttle.sod")
    glb = to_gltf(sod, binary=True).files["model.glb"]
    doc = _glb_json(glb)
    material = doc["materials"][0]
    material["pbrMetallicRoughness"]["baseColorFactor"] = [0.25, 0.5, 0.75, 1.0]
    back = from_gltf(_glb_with(glb, doc)).sod
    lm = next(m for m in back.lighting_materials if m.name == material["name"])
    assert np.allclose(lm.diffuse, [0.25, 0.5, 0.75])
    original = next(m for m in sod.lighting_materials if m.name == material["name"])
    assert np.array_equal(lm.ambient, original.ambient)  # what the glTF does not show stays


def test_a_moved_node_and_an_edited_alpha_mode_win():
    sod = sodschema.load(EXAMPLES / "shuttle.sod")
    glb = to_gltf(sod, binary=True).files["model.glb"]
    doc = _glb_json(glb)
    doc["nodes"][1]["translation"] = [1.0, 2.0, 3.0]
    mesh_node = next(i for i, n in enumerate(sod.nodes) if n.mesh is not None)
    prim = doc["meshes"][doc["nodes"][mesh_node]["mesh"]]["primitives"][0]
    doc["materials"][prim["material"]]["alphaMode"] = "BLEND"
    doc["materials"][prim["material"]]["doubleSided"] = True
    back = from_gltf(_glb_with(glb, doc)).sod
    assert np.allclose(back.nodes[1].local_transform[3], [-1.0, 2.0, 3.0])
    assert back.nodes[mesh_node].mesh.texture_material == "alpha"
    assert back.nodes[mesh_node].mesh.cull_type == sodschema.model.CullType.NONE


def test_version_from_the_root_node_and_asked_for():
    glb = to_gltf(sodschema.load(EXAMPLES / "shuttle_193.sod"), binary=True).files["model.glb"]
    doc = _glb_json(glb)
    del doc["asset"]["extras"]  # Blender drops it: the root node still says
    assert from_gltf(_glb_with(glb, doc)).sod.version == "1.93"
    assert from_gltf(glb, version="1.8").sod.version == "1.8"


def test_load_gltf_reads_a_gltf_beside_its_bin(tmp_path):
    from sodschema.gltf import save_gltf

    sod = sodschema.load(EXAMPLES / "cruiser.sod")
    save_gltf(sod, tmp_path / "c.gltf")
    assert sodschema.build(load_gltf(tmp_path / "c.gltf").sod) == sodschema.build(sod)
    with pytest.raises(GltfImportError):
        from_gltf((tmp_path / "c.gltf").read_bytes())  # the .bin is a file, and no folder was given
