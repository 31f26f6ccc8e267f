"""glTF import: our export of every corpus file comes back byte for byte; edits in the glTF win
over the hints; the game's conventions on glTF files these tests write themselves."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest
from conftest import corpus_files, corpus_root, need
from old_models import oldest_model, polygon_model

import sodschema
from sodschema.cli import main

pytest.importorskip("pygltflib")
from sodschema.gltf import GltfImportError, from_gltf, load_gltf, to_gltf
from sodschema.format.model import Node, Texture
from sodschema.semantics.checks import validate
from sodschema.semantics.versionconv import convert_version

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
    from sodschema.gltf.contract import CONTRACT_VERSION

    assert from_gltf(glb).contract == CONTRACT_VERSION == 3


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


def test_a_193_export_without_its_texture_lists_keeps_the_textures():
    """The material's texture (and bump map) is the list where the contract's list is gone,
    and an untextured mesh gets the one entry with a null name, never a count of 0."""
    sod, _ = convert_version(sodschema.load(EXAMPLES / "cruiser.sod"), "1.93", lossy=True)
    meshes = [n.mesh for n in sod.nodes if n.mesh is not None]
    meshes[0].textures = [Texture(name="hulltex", flags=0), Texture(name="hullbump", flags=0x200)]
    meshes[0].mesh_flags = 6
    meshes[1].textures = [Texture(name="", flags=0)]
    data = sodschema.build(sod)
    glb = to_gltf(sodschema.parse(data), binary=True).files["model.glb"]
    doc = _glb_json(glb)
    for item in doc["nodes"] + doc["meshes"]:
        item.get("extras", {}).pop("sod_textures", None)
    back = from_gltf(_glb_with(glb, doc)).sod
    assert sodschema.build(back) == data
    assert [len(n.mesh.textures) for n in back.nodes if n.mesh is not None] == [len(m.textures) for m in meshes]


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
    assert back.nodes[mesh_node].mesh.cull_type == sodschema.format.model.CullType.NONE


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


# --------------------------------------------------------------------------------------------
# the game's conventions, on glTF files written here with pygltflib (not by our export)

import base64  # noqa: E402
import io  # noqa: E402

import pygltflib as gl  # noqa: E402
from PIL import Image  # noqa: E402

from sodschema.format.model import ChannelType, CullType, LightingModel, NodeType  # noqa: E402

from gltf_doc import QUAD, TRIANGLE, Doc  # noqa: E402


def _nodes(sod):
    return {n.name: n for n in sod.nodes}


def test_roles_from_extras_mesh_or_empty_and_prefixes():
    d = Doc()
    m = d.mesh({"positions": TRIANGLE})
    root = d.node("ship", top=True)
    d.node("hull", parent=root, mesh=m)
    d.node("hp01", parent=root)
    d.node("s_redstrobe_03", parent=root)
    d.node("e_sparks_big", parent=root)
    d.node("glow", parent=root, extras={"sod_type": "sprite"})
    d.node("smoke", parent=root, extras={"sod_type": "emitter", "sod_emitter": "smoke_trail"})
    d.node("picker", parent=root, extras={"sod_type": "lod control"})
    sod = d.load().sod
    n = _nodes(sod)
    assert n["hull"].node_type == NodeType.MESH and n["hp01"].node_type == NodeType.NULL
    assert n["redstrobe_03"].node_type == NodeType.SPRITE
    assert n["sparks_big"].node_type == NodeType.EMITTER and n["sparks_big"].emitter == "sparks"
    assert n["glow"].node_type == NodeType.SPRITE
    assert n["smoke"].node_type == NodeType.EMITTER and n["smoke"].emitter == "smoke_trail"
    assert n["picker"].node_type == NodeType.LOD_CONTROL
    sodschema.parse(sodschema.build(sod))


def test_one_root_parents_first_sibling_order_kept():
    d = Doc()
    d.doc.nodes = [gl.Node(name="c2"), gl.Node(name="b", children=[3, 0]), gl.Node(name="a", children=[1]),
                   gl.Node(name="c1"), gl.Node(name="other")]
    d.doc.scenes[0].nodes = [2, 4]
    sod = d.load().sod
    assert [(x.name, x.parent) for x in sod.nodes] == [
        ("root", ""), ("a", "root"), ("b", "a"), ("c1", "b"), ("c2", "b"), ("other", "root")]
    d.doc.scenes[0].nodes = [2]
    d.doc.scenes.append(gl.Scene(nodes=[4, 2]))  # a second scene: its nodes too, each once
    assert [x.name for x in d.load().sod.nodes] == ["root", "a", "b", "c1", "c2", "other"]
    d.doc.scenes = [gl.Scene(nodes=[2])]
    assert [x.name for x in d.load().sod.nodes] == ["a", "b", "c1", "c2"]


def test_blender_suffix_undone_where_extras_name_the_original():
    d = Doc()
    root = d.node("ship", top=True)
    d.node("strobe", parent=root, extras={"sod_type": "sprite", "sod_name": "strobe"})
    d.node("strobe.001", parent=root, extras={"sod_type": "sprite", "sod_name": "strobe"})
    d.node("engine.002", parent=root)
    names = [n.name for n in d.load().sod.nodes]
    assert names == ["ship", "strobe", "strobe", "engine.002"]


def test_axis_change_inverts_the_export_and_scale_is_baked():
    d = Doc()
    m = d.mesh({"positions": TRIANGLE + [1, 2, 3]})
    root = d.node("ship", top=True, scale=[2.0, 3.0, 4.0], translation=[1.0, 0, 0])
    d.node("hull", parent=root, mesh=m)
    d.node("hp", parent=root, translation=[1.0, 1.0, 1.0])
    result = d.load()
    n = _nodes(result.sod)
    assert np.allclose(n["ship"].local_transform, [[1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0]])
    assert np.allclose(n["hull"].mesh.vertices, (TRIANGLE + [1, 2, 3]) * [-2, 3, 4])
    assert np.allclose(n["hp"].local_transform[3], [-2, 3, 4])
    assert any("baked" in note for note in result.notes)


def test_mirror_flips_the_winding():
    d = Doc()
    m = d.mesh({"positions": TRIANGLE, "indices": [0, 1, 2]})
    d.node("plain", top=True, mesh=m)
    d.node("mirrored", top=True, mesh=m, scale=[-1.0, 1.0, 1.0])
    n = _nodes(d.load().sod)
    plain = n["plain"].mesh.vertex_lighting_groups[0].faces[0, :, 0]
    mirrored = n["mirrored"].mesh.vertex_lighting_groups[0].faces[0, :, 0]
    pv, mv = n["plain"].mesh.vertices[plain], n["mirrored"].mesh.vertices[mirrored]
    assert np.allclose(n["mirrored"].local_transform[:3], np.eye(3))  # the mirror is in the vertices
    assert np.allclose(sorted(map(tuple, mv)), sorted(map(tuple, pv * [-1, 1, 1])))  # the corners, reflected

    def normal(v):
        return np.cross(v[1] - v[0], v[2] - v[0])
    # a reflection turns the sense of the corners; the import turns it back so fronts stay fronts
    assert np.dot(normal(pv), [0, 0, 1]) * np.dot(normal(mv), [0, 0, 1]) > 0


def test_primitives_are_groups_and_textures_split_meshes():
    d = Doc()
    a = d.material("hull", pbrMetallicRoughness=gl.PbrMetallicRoughness(baseColorTexture=gl.TextureInfo(index=d.image("fhull"))))
    b = d.material("team_stripe", pbrMetallicRoughness=gl.PbrMetallicRoughness(baseColorTexture=gl.TextureInfo(index=0)))
    c = d.material("glass", pbrMetallicRoughness=gl.PbrMetallicRoughness(baseColorTexture=gl.TextureInfo(index=d.image("C:\\art\\window.png"))))
    m = d.mesh({"positions": TRIANGLE, "uv": TRIANGLE[:, :2], "material": a},
               {"positions": TRIANGLE + 1, "uv": TRIANGLE[:, :2], "material": b},
               {"positions": TRIANGLE + 2, "uv": TRIANGLE[:, :2], "material": c})
    d.node("hull", top=True, mesh=m)
    result = d.load()
    n = _nodes(result.sod)
    assert [g.lighting_material for g in n["hull"].mesh.vertex_lighting_groups] == ["hull", "team_stripe"]
    assert n["hull"].mesh.texture == "model_fhull" and n["hull_1"].mesh.texture == "model_window"
    assert n["hull_1"].parent == n["hull"].parent
    assert {m.name for m in result.sod.lighting_materials} == {"hull", "team_stripe", "glass"}


def test_strips_fans_non_indexed_and_points():
    d = Doc()
    m = d.mesh({"positions": QUAD, "mode": 5, "indices": [0, 1, 3, 2]},
               {"positions": QUAD + 5, "mode": 6},
               {"positions": QUAD + 9},  # non-indexed triangles: 4 vertices make one triangle
               {"positions": QUAD, "mode": 0})
    d.node("m", top=True, mesh=m)
    result = d.load()
    groups = result.sod.nodes[0].mesh.vertex_lighting_groups
    assert [len(g.faces) for g in groups] == [2, 2, 1]
    assert any("points dropped" in note for note in result.notes)


def test_welding_gives_separate_index_spaces():
    d = Doc()
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0], [1, 0, 0], [0, -1, 0]], "<f4")
    uv = np.array([[0, 0], [1, 0], [0, 1], [0.5, 0.5], [1, 0], [0, 1]], "<f4")
    m = d.mesh({"positions": positions, "uv": uv, "indices": [0, 1, 2, 3, 5, 4]})
    d.node("m", top=True, mesh=m)
    mesh = d.load().sod.nodes[0].mesh
    assert len(mesh.vertices) == 4 and len(mesh.texcoords) == 4  # a seam: one vertex, two texcoords
    assert mesh.vertex_lighting_groups[0].faces.tolist() == [[[0, 0], [1, 1], [2, 2]], [[0, 3], [3, 2], [1, 1]]]


def test_materials_colour_unlit_alpha_modes_and_double_sided():
    d = Doc()
    mats = [d.material("paint", pbrMetallicRoughness=gl.PbrMetallicRoughness(baseColorFactor=[0.2, 0.4, 0.6, 1.0],
                                                                            roughnessFactor=0.5)),
            d.material("lamp", extensions={"KHR_materials_unlit": {}}),
            d.material("grille", alphaMode="MASK", alphaCutoff=0.5),
            d.material("shield", alphaMode="BLEND", doubleSided=True)]
    for i, mat in enumerate(mats):
        d.node(f"n{i}", top=True, mesh=d.mesh({"positions": TRIANGLE, "material": mat}))
    sod = d.load().sod
    lm = {m.name: m for m in sod.lighting_materials}
    assert np.allclose(lm["paint"].diffuse, [0.2, 0.4, 0.6]) and lm["paint"].lighting_model == LightingModel.PHONG
    assert np.isclose(lm["paint"].specular_power, 6.0)  # roughness sqrt(2 / (power + 2)) = 0.5
    assert lm["lamp"].lighting_model == LightingModel.CONSTANT
    meshes = [_nodes(sod)[f"n{i}"].mesh for i in range(4)]
    assert [m.texture_material for m in meshes] == ["default", "default", "alphathreshold", "alpha"]
    assert [m.cull_type for m in meshes] == [CullType.BACKFACE] * 3 + [CullType.NONE]


def test_textures_out_writes_tga_and_half_size_copies(tmp_path):
    d = Doc()
    mat = d.material("hull", pbrMetallicRoughness=gl.PbrMetallicRoughness(
        baseColorTexture=gl.TextureInfo(index=d.image("textures/Fhull.png", size=256))))
    glass = d.material("glass", pbrMetallicRoughness=gl.PbrMetallicRoughness(
        baseColorTexture=gl.TextureInfo(index=d.image("glass", size=64, alpha=True))), alphaMode="BLEND")
    d.node("m", top=True, mesh=d.mesh({"positions": TRIANGLE, "uv": TRIANGLE[:, :2], "material": mat}))
    d.node("w", top=True, mesh=d.mesh({"positions": TRIANGLE, "uv": TRIANGLE[:, :2], "material": glass}))
    source = tmp_path / "ship.gltf"
    source.write_bytes(d.gltf())
    out = tmp_path / "ship.sod"
    assert main(["convert", str(source), "--to", "sod", "--textures-out", str(tmp_path / "tex"), "-o", str(out)]) == 0
    assert _nodes(sodschema.load(out))["m"].mesh.texture == "ship_Fhull"
    sizes = []
    for name in ["ship_Fhull.tga", "ship_Fhull.1", "ship_Fhull.2", "ship_Fhull.3", "ship_Fhull.4"]:
        with Image.open(tmp_path / "tex" / name) as image:
            assert image.format == "TGA" and image.mode == "RGB"
            sizes.append(image.size[0])
        assert (tmp_path / "tex" / name).read_bytes()[2] == 2  # uncompressed true-colour
    assert sizes == [256, 128, 64, 32, 16]
    with Image.open(tmp_path / "tex" / "ship_glass.tga") as image:
        assert image.mode == "RGBA"


def test_normal_texture_gives_the_193_bump_entry():
    d = Doc()
    mat = d.material("hull", pbrMetallicRoughness=gl.PbrMetallicRoughness(baseColorTexture=gl.TextureInfo(index=d.image("hull"))),
                     normalTexture=gl.NormalMaterialTexture(index=d.image("hull_bump")))
    d.node("m", top=True, mesh=d.mesh({"positions": TRIANGLE, "uv": TRIANGLE[:, :2], "material": mat}))
    mesh = d.load(version="1.93", name="hull").sod.nodes[0].mesh
    assert [(t.name, t.flags) for t in mesh.textures] == [("hull", 0), ("hull_bump", 0x200)]
    assert mesh.mesh_flags & 2
    assert d.load(name="hull").sod.nodes[0].mesh.texture == "hull"  # 1.8 by default


def test_trs_animation_becomes_an_evenly_sampled_matrix_channel():
    d = Doc()
    d.node("turret", top=True)
    times = d.accessor(np.array([0.0, 1.0, 2.0], "<f4"), "SCALAR")
    moves = d.accessor(np.array([[0, 0, 0], [1, 0, 0], [0, 0, 0]], "<f4"), "VEC3")
    d.doc.animations = [gl.Animation(samplers=[gl.AnimationSampler(input=times, output=moves)], channels=[
        gl.AnimationChannel(sampler=0, target=gl.AnimationChannelTarget(node=0, path="translation")),
        gl.AnimationChannel(sampler=0, target=gl.AnimationChannelTarget(node=0, path="weights"))])]
    result = d.load()
    (channel,) = result.sod.animation_channels
    assert channel.node == "turret" and channel.channel_type == ChannelType.MATRIX and channel.period == 2.0
    assert np.allclose(channel.keys[:, 3], [[0, 0, 0], [-1, 0, 0]])
    assert any("weights" in note for note in result.notes)


def test_skins_are_dropped_with_a_note():
    d = Doc()
    d.node("body", top=True, skin=0)
    d.doc.skins = [gl.Skin(joints=[0])]
    assert any("skin" in note for note in d.load().notes)


def test_a_mesh_over_65535_vertices_is_split():
    d = Doc()
    n = 70000
    positions = np.zeros((n, 3), "<f4")
    positions[:, 0] = np.arange(n)
    positions[:, 1] = np.arange(n) % 3
    m = d.mesh({"positions": positions[: n - n % 3]})
    d.node("big", top=True, mesh=m)
    result = d.load()
    meshes = [x.mesh for x in result.sod.nodes if x.mesh is not None]
    assert len(meshes) >= 2 and all(len(x.vertices) <= 0xFFFF for x in meshes)
    assert sum(len(x.vertex_lighting_groups[0].faces) for x in meshes) == (n - n % 3) // 3
    assert any("split" in note for note in result.notes)
    sodschema.parse(sodschema.build(result.sod))


def test_names_latin1_cannot_hold_are_transliterated_with_a_note_and_too_many_nodes_are_an_error():
    d = Doc()
    d.node("ok", top=True)
    d.node("Schiff\u2013A", top=True)
    d.node("\u0441\u0442\u0435\u043a\u043b\u043e", top=True)  # Russian for glass
    result = d.load()
    names = [n.name for n in result.sod.nodes]
    assert "Schiff-A" in names and "steklo" in names
    assert any("nodes[1].name" in note and "'Schiff-A'" in note for note in result.notes)
    sodschema.parse(sodschema.build(result.sod))
    d = Doc()
    d.doc.nodes = [gl.Node(name=f"n{i}") for i in range(0x10000)]
    d.doc.scenes[0].nodes = list(range(0x10000))
    with pytest.raises(GltfImportError, match="65535"):
        d.load()


def test_required_extensions_it_cannot_decode_are_named():
    d = Doc()
    d.node("x", top=True)
    d.doc.extensionsRequired = ["EXT_lights_image_based"]
    d.doc.extensionsUsed = ["EXT_lights_image_based"]
    with pytest.raises(GltfImportError, match="EXT_lights_image_based") as caught:
        d.load()
    assert caught.value.path == "extensionsRequired[0]"


def test_interleaved_sparse_and_normalised_attributes():
    d = Doc()
    interleaved = np.zeros(3, dtype=[("p", "<f4", 3), ("t", "<f4", 2), ("pad", "<f4", 1)])
    interleaved["p"], interleaved["t"] = TRIANGLE, TRIANGLE[:, :2]
    view = d.view(interleaved.tobytes(), stride=24)
    d.doc.accessors += [gl.Accessor(bufferView=view, byteOffset=0, componentType=5126, count=3, type="VEC3",
                                    min=[0, 0, 0], max=[1, 1, 0]),
                        gl.Accessor(bufferView=view, byteOffset=12, componentType=5126, count=3, type="VEC2")]
    sparse_values = d.view(np.array([[0, 0, 5]], "<f4").tobytes())
    sparse_index = d.view(np.array([2], "<u2").tobytes())
    d.doc.accessors.append(gl.Accessor(bufferView=d.view(TRIANGLE.tobytes()), componentType=5126, count=3, type="VEC3",
                                       min=[0, 0, 0], max=[1, 1, 5],
                                       sparse=gl.Sparse(count=1, indices=gl.AccessorSparseIndices(bufferView=sparse_index, componentType=5123),
                                                        values=gl.AccessorSparseValues(bufferView=sparse_values))))
    quantised = d.accessor(np.array([[0, 0, 0], [32767, 0, 0], [0, 32767, 0]], "<i2"), "VEC3", normalized=True)
    d.doc.meshes = [gl.Mesh(primitives=[gl.Primitive(attributes=gl.Attributes(POSITION=0, TEXCOORD_0=1))]),
                    gl.Mesh(primitives=[gl.Primitive(attributes=gl.Attributes(POSITION=2))]),
                    gl.Mesh(primitives=[gl.Primitive(attributes=gl.Attributes(POSITION=quantised))])]
    for i in range(3):
        d.node(f"m{i}", top=True, mesh=i)
    n = _nodes(d.load().sod)
    assert np.allclose(n["m0"].mesh.vertices, TRIANGLE * [-1, 1, 1]) and np.allclose(n["m0"].mesh.texcoords, TRIANGLE[:, :2])
    assert np.allclose(n["m1"].mesh.vertices[2], [0, 0, 5])  # the sparse element replaces the third
    assert np.allclose(n["m2"].mesh.vertices, TRIANGLE * [-1, 1, 1])


def test_an_export_of_contract_0_still_reads():
    """Exports made before the contract had a version: asset.extras, node, mesh and material
    extras only, no index attribute. They come back with their version, nodes, matrices,
    triangles and materials (welded, since the index spaces are not recorded)."""
    sod = sodschema.load(EXAMPLES / "shuttle_193.sod")
    glb = to_gltf(sod, binary=True).files["model.glb"]
    doc = _glb_json(glb)
    del doc["asset"]["extras"]["sod_contract"]
    for node in doc["nodes"]:
        for key in ("sod_contract", "sod_version", "sod_magic", "sod_lighting_materials", "sod_animation_channels",
                    "sod_animation_references", "sod_index", "sod_matrix"):
            node.get("extras", {}).pop(key, None)
    for mesh in doc["meshes"]:
        for key in list(mesh["extras"]):
            if key not in ("sod_texture_material", "sod_cull_type"):
                del mesh["extras"][key]
        for prim in mesh["primitives"]:
            del prim["attributes"]["_SOD_INDEX"]
    result = from_gltf(_glb_with(glb, doc))
    assert result.contract == 0
    back = result.sod
    assert back.version == "1.93"
    assert [(n.name, n.node_type, n.parent) for n in back.nodes] == [(n.name, n.node_type, n.parent) for n in sod.nodes]
    for a, b in zip(sod.nodes, back.nodes):
        assert np.allclose(a.local_transform, b.local_transform, atol=1e-6)
        if a.mesh is not None:
            assert sum(len(g.faces) for g in a.mesh.vertex_lighting_groups) == sum(
                len(g.faces) for g in b.mesh.vertex_lighting_groups)
            assert a.mesh.texture_material == b.mesh.texture_material and a.mesh.cull_type == b.mesh.cull_type
    assert {m.name for m in back.lighting_materials} <= {m.name for m in sod.lighting_materials}


def test_what_blender_keeps_is_enough():
    """Blender 3.4 keeps node, mesh and material extras but drops asset.extras, custom vertex
    attributes and buffer views no accessor uses, and renames duplicate materials ``.001``."""
    sod = sodschema.load(EXAMPLES / "cruiser.sod")
    glb = to_gltf(sod, binary=True).files["model.glb"]
    doc = _glb_json(glb)
    del doc["asset"]["extras"]
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            del prim["attributes"]["_SOD_INDEX"]
    for animation in doc.get("animations", []):
        animation.pop("extras", None)
    names: dict[str, int] = {}
    for material in doc["materials"]:
        seen = names.get(material["name"], 0)
        names[material["name"]] = seen + 1
        if seen:
            material["name"] += f".{seen:03d}"
    doc["nodes"].reverse()  # another order in the file: sod_index restores the SOD's
    count = len(doc["nodes"])
    for node in doc["nodes"]:
        node["children"] = [count - 1 - c for c in node.get("children", [])] or None
        if node["children"] is None:
            del node["children"]
    for scene in doc["scenes"]:
        scene["nodes"] = [count - 1 - n for n in scene["nodes"]]
    for animation in doc.get("animations", []):
        for channel in animation["channels"]:
            channel["target"]["node"] = count - 1 - channel["target"]["node"]
    back = from_gltf(_glb_with(glb, doc)).sod
    assert back.version == sod.version
    assert [(n.name, n.node_type, n.parent) for n in back.nodes] == [(n.name, n.node_type, n.parent) for n in sod.nodes]
    assert [m.name for m in back.lighting_materials] == [m.name for m in sod.lighting_materials]
    for a, b in zip(sod.nodes, back.nodes):
        assert np.allclose(a.local_transform, b.local_transform, atol=1e-6)
        if a.mesh is not None:
            assert [g.lighting_material for g in a.mesh.vertex_lighting_groups] == [
                g.lighting_material for g in b.mesh.vertex_lighting_groups]
            assert a.mesh.texture == b.mesh.texture


def test_the_game_views_copies_are_skipped_after_blender_merges_the_scenes():
    """Blender 3.4 imports every scene into one: re-exported, the game view's copies (which keep
    their extras) sit beside the originals in one scene; the import leaves them out."""
    sod = sodschema.load(EXAMPLES / "cruiser.sod")
    glb = to_gltf(sod, binary=True).files["model.glb"]
    doc = _glb_json(glb)
    assert len(doc["scenes"]) == 2
    view, everything = doc["scenes"]
    doc["scenes"] = [{"name": "Scene", "nodes": everything["nodes"] + view["nodes"]}]
    doc["scene"] = 0
    back = from_gltf(_glb_with(glb, doc)).sod
    assert sodschema.build(back) == sodschema.build(sod)


@pytest.mark.parametrize("example", ["shuttle_193.sod", "cruiser.sod"])
def test_contract_1_tables_as_lists_still_read(example):
    """Contract 1 wrote tables as lists of lists; 2 writes objects (Blender keeps those)."""
    from sodschema.gltf.contract import RECORD_FIELDS

    data = (EXAMPLES / example).read_bytes()
    sod = sodschema.parse(data)
    glb = to_gltf(sod, binary=True).files["model.glb"]
    doc = _glb_json(glb)
    changed = 0
    for holder in [doc["asset"], *doc["nodes"], *doc["meshes"]]:
        extras = holder.get("extras", {})
        if "sod_contract" in extras:
            extras["sod_contract"] = 1
        for key, fields in RECORD_FIELDS.items():
            if key in extras:
                rows = [[row.get(f, "") for f in fields] for row in extras[key]]
                extras[key] = [[r[0], *r[1]] if fields[-1] == "value" else r for r in rows]
                changed += 1
    assert changed
    back = from_gltf(_glb_with(glb, doc))
    assert back.contract == 1 and sodschema.build(back.sod) == sodschema.build(sod)


def test_an_animated_node_posed_at_its_first_key_keeps_its_matrix():
    """Blender writes an animated node's TRS as the animation's first key; that TRS says
    nothing of its own, so the exact matrix hint still holds."""
    from sodschema.format.model import AnimationChannel, identity_matrix

    sod = sodschema.load(EXAMPLES / "shuttle.sod")
    node = next(i for i, n in enumerate(sod.nodes) if n.mesh is not None)
    keys = np.stack([identity_matrix() for _ in range(3)]).astype("<f4")
    keys[:, 3] = [[0, 0, 0], [0, 1, 0], [0, 2, 0]]
    sod.animation_channels = [AnimationChannel(node=sod.nodes[node].name, period=np.float32(3.0), keys=keys)]
    data = sodschema.build(sod)
    glb = to_gltf(sod, binary=True).files["model.glb"]
    doc = _glb_json(glb)
    binary = _binary(glb)
    for channel in doc["animations"][0]["channels"]:
        output = doc["accessors"][doc["animations"][0]["samplers"][channel["sampler"]]["output"]]
        view = doc["bufferViews"][output["bufferView"]]
        width = {"VEC3": 3, "VEC4": 4}[output["type"]]
        first = struct.unpack_from(f"<{width}f", binary, view.get("byteOffset", 0))
        doc["nodes"][node][channel["target"]["path"]] = list(first)
    assert sodschema.build(from_gltf(_glb_with(glb, doc)).sod) == data
    doc["nodes"][node]["translation"] = [5.0, 5.0, 5.0]  # neither the matrix nor the first key: an edit
    assert np.allclose(from_gltf(_glb_with(glb, doc)).sod.nodes[node].local_transform[3], [-5, 5, 5])


def test_convert_to_sod_takes_folders_of_gltf_and_a_version(tmp_path, capsys):
    folder = tmp_path / "in"
    folder.mkdir()
    for name in ("shuttle", "shuttle_193"):
        assert main(["convert", str(EXAMPLES / f"{name}.sod"), "--to", "glb", "-o", str(folder / f"{name}.glb")]) == 0
    (folder / "other.sod").write_bytes((EXAMPLES / "shuttle.sod").read_bytes())  # not an input of --to sod
    out = tmp_path / "out"
    assert main(["convert", str(folder), "--to", "sod", "--version", "1.93", "-o", str(out) + "/"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["shuttle.sod", "shuttle_193.sod"]
    assert {sodschema.load(p).version for p in out.iterdir()} == {"1.93"}
    assert (out / "shuttle_193.sod").read_bytes() == (EXAMPLES / "shuttle_193.sod").read_bytes()
    assert "2 inputs, 2 ok, 0 failed" in capsys.readouterr().err
    assert main(["convert", str(folder / "shuttle.glb"), "--to", "glb", "--version", "1.8"]) == 2
    assert main(["convert", str(folder / "shuttle.glb"), "--to", "gltf", "--textures-out", str(tmp_path)]) == 2
    broken = folder / "broken.glb"
    broken.write_bytes((folder / "shuttle.glb").read_bytes()[:-9])
    assert main(["convert", str(broken), "--to", "sod", "-o", str(tmp_path / "b.sod")]) == 1
    assert "glb.header.length" in capsys.readouterr().err and not (tmp_path / "b.sod").exists()


# --------------------------------------------------------------------------------------------
# versions 1.0 and 1.2: polygons, one lighting material per mesh, tables, the mesh list


def _old_model(which: str):
    """A model of an old version: made up here (polygons of 3 to 5 corners), or a real one."""
    if which == "made up":
        return polygon_model()
    root = corpus_root()
    if root is None:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    if not (root / which).is_file():
        pytest.fail(f"corpus file missing: {root / which}")
    return sodschema.load(root / which)


def _accessor(doc: dict, binary: bytearray, index: int, dtype: str, width: int) -> tuple[np.ndarray, int]:
    """An accessor's values and the byte they start at in the GLB's binary chunk (packed views)."""
    accessor = doc["accessors"][index]
    at = doc["bufferViews"][accessor["bufferView"]].get("byteOffset", 0) + accessor.get("byteOffset", 0)
    values = np.frombuffer(bytes(binary), dtype, accessor["count"] * width, at).reshape(-1, width).copy()
    return values, at


def _valid_12(sod) -> "sodschema.Sod":
    """A 1.2 model that builds, parses back to the same bytes and whose tables go with its meshes."""
    from sodschema.format.meshtables import table_mismatches

    assert sod.version == "1.2"
    data = sodschema.build(sod)
    back = sodschema.parse(data)
    assert sodschema.build(back) == data and table_mismatches(back) == []
    assert all(n.mesh.vertex_lighting_groups is None and n.mesh.polygons for n in back.nodes if n.mesh is not None)
    return back


@pytest.mark.parametrize("suffix", ["glb", "gltf"])
@pytest.mark.parametrize("make", [polygon_model, oldest_model], ids=["1.2 polygons", "1.0 mesh list"])
def test_made_up_old_files_come_back_byte_for_byte(make, suffix, tmp_path):
    """What the real files of 1.0 and 1.2 do not show comes back too: quads, a pentagon and a
    polygon of two corners; a 1.0 mesh shown by two nodes, one no node names, a name of no
    mesh, a transform whose fourth column is not 0 0 0 1."""
    from sodschema.gltf import save_gltf

    data = sodschema.build(make())
    save_gltf(sodschema.parse(data), tmp_path / f"m.{suffix}")
    result = load_gltf(tmp_path / f"m.{suffix}")
    assert sodschema.build(result.sod) == data and result.notes == []


@pytest.mark.parametrize("which", ["made up", "armada1/Mcomet.SOD"])
def test_a_moved_vertex_of_a_1_2_export_arrives_moved_in_a_valid_1_2_file(which):
    sod = _old_model(which)
    node = next(i for i, n in enumerate(sod.nodes) if n.mesh is not None)
    mesh = sod.nodes[node].mesh
    glb = to_gltf(sod, binary=True).files["model.glb"]
    doc = _glb_json(glb)
    binary = _binary(glb)
    prim = doc["meshes"][doc["nodes"][node]["mesh"]]["primitives"][0]
    index, _ = _accessor(doc, binary, prim["attributes"]["_SOD_INDEX"], "<u2", 2)
    positions, at = _accessor(doc, binary, prim["attributes"]["POSITION"], "<f4", 3)
    moved = int(mesh.polygons[0].corners[1][0])
    positions[index[:, 0] == moved] += np.float32([0.0, 0.25, 0.0])  # every glTF vertex of SOD vertex `moved`
    binary[at:at + positions.nbytes] = positions.tobytes()
    accessor = doc["accessors"][prim["attributes"]["POSITION"]]
    accessor["min"], accessor["max"] = positions.min(axis=0).tolist(), positions.max(axis=0).tolist()
    back = _valid_12(from_gltf(_glb_with(glb, doc, bytes(binary))).sod)
    got = back.nodes[node].mesh
    expected = mesh.vertices.copy()
    expected[moved, 1] += np.float32(0.25)
    assert np.array_equal(got.vertices, expected)
    assert [p.corners.tolist() for p in got.polygons] == [p.corners.tolist() for p in mesh.polygons]
    assert back.legacy_table == sod.legacy_table and back.lighting_materials == sod.lighting_materials

    # one glTF vertex moved alone: its SOD vertex has two places, so the mesh is welded by value;
    # the polygons keep their corner counts (one of two corners, in no triangle, is left out)
    positions, at = _accessor(doc, _binary(glb), prim["attributes"]["POSITION"], "<f4", 3)
    first = int(np.flatnonzero(index[:, 0] == moved)[0])
    positions[first] += np.float32([0.0, 0.5, 0.0])
    binary = _binary(glb)
    binary[at:at + positions.nbytes] = positions.tobytes()
    accessor["min"], accessor["max"] = positions.min(axis=0).tolist(), positions.max(axis=0).tolist()
    back = _valid_12(from_gltf(_glb_with(glb, doc, bytes(binary))).sod)
    got = back.nodes[node].mesh
    assert any(np.allclose(v, mesh.vertices[moved] + [0, 0.5, 0]) for v in got.vertices)
    corner_counts = [len(p.corners) for p in mesh.polygons if len(p.corners) >= 3]
    assert [len(p.corners) for p in got.polygons] == corner_counts
    assert back.legacy_table == sod.legacy_table


@pytest.mark.parametrize("which", ["made up", "armada1/Mcomet.SOD"])
def test_a_new_texture_in_a_1_2_export_arrives_with_tables_derived_from_the_meshes(which):
    """The texture table of 1.2 is one entry per mesh node in post-order (14.1): a mesh given
    another image in the glTF has that texture, and its entry follows (its 7 bytes kept)."""
    from sodschema.format.meshtables import table_meshes

    sod = _old_model(which)
    ordered = [index for index, _ in table_meshes(sod)]
    node = ordered[-1]  # the last in post-order: the root of the made-up file, a child of Mcomet's
    glb = to_gltf(sod, binary=True).files["model.glb"]
    doc = _glb_json(glb)
    out = io.BytesIO()
    Image.new("RGB", (4, 4), (200, 30, 30)).save(out, "PNG")
    doc.setdefault("images", []).append({"name": "newtex", "mimeType": "image/png",
                                         "uri": "data:image/png;base64," + base64.b64encode(out.getvalue()).decode()})
    doc.setdefault("textures", []).append({"source": len(doc["images"]) - 1})
    material = doc["materials"][doc["meshes"][doc["nodes"][node]["mesh"]]["primitives"][0]["material"]]
    material["pbrMetallicRoughness"]["baseColorTexture"] = {"index": len(doc["textures"]) - 1}
    result = from_gltf(_glb_with(glb, doc))
    back = _valid_12(result.sod)
    assert back.nodes[node].mesh.texture == "newtex"
    at = ordered.index(node)
    entry, stored = back.legacy_table[at], sod.legacy_table[at]
    assert (entry.first, entry.second, entry.data) == ("newtex", "newtex", stored.data)
    assert [e for i, e in enumerate(back.legacy_table) if i != at] == [
        e for i, e in enumerate(sod.legacy_table) if i != at]
    assert back.lighting_materials == sod.lighting_materials
    assert any("tables derived" in n for n in result.notes) and "newtex" in result.images


def test_triangles_that_are_no_longer_a_polygons_fan_become_triangles():
    sod = polygon_model()
    glb = to_gltf(sod, binary=True).files["model.glb"]
    doc = _glb_json(glb)
    binary = _binary(glb)
    prim = doc["meshes"][doc["nodes"][0]["mesh"]]["primitives"][0]
    indices, at = _accessor(doc, binary, prim["indices"], "<u2", 1)
    triangles = indices.reshape(-1, 3)
    triangles[1] = triangles[1][[1, 2, 0]]  # the first quad's second triangle, from another corner
    binary[at:at + indices.nbytes] = indices.tobytes()
    result = from_gltf(_glb_with(glb, doc, bytes(binary)))
    got = _valid_12(result.sod).nodes[0].mesh.polygons
    stored = sod.nodes[0].mesh.polygons
    quad = stored[0].corners.tolist()
    assert [p.corners.tolist() for p in got[:2]] == [quad[:3], [quad[2], quad[3], quad[0]]]
    assert [p.corners.tolist() for p in got[2:]] == [p.corners.tolist() for p in stored[1:]]
    assert any("no longer their fan" in n for n in result.notes)
    for p in doc["meshes"][0]["extras"]["sod_polygons"][:1]:  # one more triangle than the polygons' fans
        doc["meshes"][0]["extras"]["sod_polygons"][0] = p + 1
    got = _valid_12(from_gltf(_glb_with(glb, doc, bytes(binary))).sod).nodes[0].mesh.polygons
    assert all(len(p.corners) == 3 for p in got)


def test_a_1_2_mesh_given_two_materials_becomes_sibling_mesh_nodes():
    """1.2 lights a whole mesh with one material: primitives of two lighting materials are two
    mesh nodes, and the tables follow the meshes."""
    sod = polygon_model()
    glb = to_gltf(sod, binary=True).files["model.glb"]
    doc = _glb_json(glb)
    hull = doc["meshes"][doc["nodes"][0]["mesh"]]
    tower = doc["meshes"][doc["nodes"][1]["mesh"]]
    hull["primitives"].append(dict(tower["primitives"][0]))  # the tower's faces, lit with glow_white, in the hull
    result = from_gltf(_glb_with(glb, doc))
    back = _valid_12(result.sod)
    n = _nodes(back)
    assert n["hull"].mesh.lighting_material == "hull_mat" and n["hull_1"].mesh.lighting_material == "glow_white"
    assert [e.first for e in back.legacy_table] == ["tower", "hull", "tower"]


def test_the_1_0_mesh_list_follows_the_gltf():
    """A node whose mesh is taken away in the glTF names none (the mesh stays in the list); a
    node given a mesh names it; a new mesh is a new entry of the list."""
    sod = oldest_model()
    glb = to_gltf(sod, binary=True).files["model.glb"]
    doc = _glb_json(glb)
    del doc["nodes"][1]["mesh"]  # "again" no longer shows "shared"
    doc["nodes"][3]["mesh"] = 1  # "plain" shows "spare"
    doc["nodes"][3]["extras"]["sod_type"] = "mesh"
    back = from_gltf(_glb_with(glb, doc)).sod
    assert [m.name for m in back.meshes] == ["shared", "spare"]
    assert [(n.name, n.mesh_name, n.node_type) for n in back.nodes] == [
        ("top", "shared", 0), ("again", "", 0), ("ghost", "nothing", 0), ("plain", "spare", 0)]
    assert sodschema.build(sodschema.parse(sodschema.build(back))) == sodschema.build(back)
    doc["meshes"][1]["extras"]["sod_name"] = "renamed"  # no longer the entry's mesh: a mesh of its node
    back = from_gltf(_glb_with(glb, doc)).sod
    assert [m.name for m in back.meshes] == ["shared", "plain"] and back.nodes[3].mesh_name == "plain"
    assert np.array_equal(back.nodes[2].local_transform, sod.nodes[2].local_transform)  # the 16 FLOATs
    doc["nodes"][2]["translation"] = [1.0, 0.0, 0.0]  # an edit: the MATRIX34 of the TRS, 0 0 0 1 beside it
    moved = from_gltf(_glb_with(glb, doc)).sod.nodes[2].local_transform
    assert moved[:, 3].tolist() == [0, 0, 0, 1] and moved[3, :3].tolist() == [-1, 0, 0]


def test_contract_2_lighting_words_are_the_bytes_own():
    """Contract 2 wrote the word of the byte's own number (a 1.2 or 1.4 byte 2 as phong); 3
    writes what the byte means in the file's version (lambert). Both come back as stored."""
    from sodschema.format.model import LightingModel as Model

    sod = polygon_model()
    data = sodschema.build(sod)
    glb = to_gltf(sod, binary=True).files["model.glb"]
    doc = _glb_json(glb)
    words = {e["name"]: e["lighting_model"] for e in doc["nodes"][0]["extras"]["sod_lighting_materials"]}
    assert words == {"glow_white": "constant", "hull_mat": "phong", "Default": "lambert"}
    bytes_of = {m.name: int(m.lighting_model) for m in sod.lighting_materials}

    def old_word(name: str):
        return Model(bytes_of[name]).name.lower() if bytes_of[name] in set(Model) else bytes_of[name]

    for holder in [doc["asset"], doc["nodes"][0]]:
        holder["extras"]["sod_contract"] = 2
    for entry in doc["nodes"][0]["extras"]["sod_lighting_materials"]:
        entry["lighting_model"] = old_word(entry["name"])
    for material in doc["materials"]:
        material["extras"]["sod_lighting_material"]["lighting_model"] = old_word(material["name"])
    result = from_gltf(_glb_with(glb, doc))
    assert result.contract == 2 and sodschema.build(result.sod) == data


# --------------------------------------------------------------------------------------------
# what every reader expects of a file from another tool: unique names, one animation, faces
# that draw, textures named after their model


def test_repeated_names_are_made_unique_parents_and_channels_follow_with_one_note():
    d = Doc()
    m = d.mesh({"positions": TRIANGLE})
    root = d.node("Sphere16-FACES", top=True)
    inner = d.node("Sphere16-FACES", parent=root, mesh=m)
    d.node("Sphere16-FACES", parent=inner)
    d.node("s_redstrobe", parent=root)
    d.node("s_redstrobe", parent=root)
    times = d.accessor(np.array([0.0, 1.0], "<f4"), "SCALAR")
    moves = d.accessor(np.array([[0, 0, 0], [1, 0, 0]], "<f4"), "VEC3")
    d.doc.animations = [gl.Animation(samplers=[gl.AnimationSampler(input=times, output=moves)], channels=[
        gl.AnimationChannel(sampler=0, target=gl.AnimationChannelTarget(node=2, path="translation"))])]
    result = d.load()
    sod = sodschema.parse(sodschema.build(result.sod))  # from the bytes
    assert [(n.name, n.parent) for n in sod.nodes] == [
        ("Sphere16-FACES", ""), ("Sphere16-FACES.1", "Sphere16-FACES"), ("Sphere16-FACES.2", "Sphere16-FACES.1"),
        ("redstrobe", "Sphere16-FACES"), ("redstrobe_1", "Sphere16-FACES")]  # a sprite keeps its key before "_"
    assert [c.node for c in sod.animation_channels] == ["Sphere16-FACES.2"]
    renamed = [note for note in result.notes if "renamed" in note]
    assert len(renamed) == 1 and renamed[0].startswith("3 nodes renamed")
    assert not [f for f in validate(sod) if f.code == "H102"]


def test_real_files_that_repeat_names_keep_them_through_our_export():
    sod = sodschema.load(EXAMPLES / "shuttle.sod")
    sod.nodes.append(Node(node_type=NodeType.SPRITE, name="strobe", parent=sod.nodes[0].name))
    sod.nodes.append(Node(node_type=NodeType.SPRITE, name="strobe", parent=sod.nodes[0].name))
    data = sodschema.build(sod)
    back = from_gltf(to_gltf(sodschema.parse(data), binary=True).files["model.glb"])
    assert sodschema.build(back.sod) == data and not [n for n in back.notes if "renamed" in n]


def test_a_face_repeating_a_vertex_is_dropped_with_one_note():
    d = Doc()
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0]], "<f4")  # vertex 3 welds onto 1
    d.node("hull", top=True, mesh=d.mesh({"positions": positions, "indices": [0, 1, 2, 0, 1, 3, 2, 2, 0]}))
    result = d.load()
    sod = sodschema.parse(sodschema.build(result.sod))
    (group,) = sod.nodes[0].mesh.vertex_lighting_groups
    assert group.faces[:, :, 0].tolist() == [[0, 1, 2]]
    notes = [n for n in result.notes if "repeat a vertex" in n]
    assert notes == ["2 faces that repeat a vertex (they draw nothing) dropped, in 1 mesh (first: meshes[0])"]
    assert not [f for f in validate(sod) if f.code == "M210"]


def _two_animations(d: Doc) -> None:
    d.node("turret", top=True)
    times = d.accessor(np.array([0.0, 1.0, 2.0], "<f4"), "SCALAR")
    out = [d.accessor(np.array([[0, 0, 0], [x, 0, 0], [0, 0, 0]], "<f4"), "VEC3") for x in (1.0, 2.0, 3.0)]
    d.doc.animations = [
        gl.Animation(name=name, samplers=[gl.AnimationSampler(input=times, output=o)], channels=[
            gl.AnimationChannel(sampler=0, target=gl.AnimationChannelTarget(node=0, path="translation"))])
        for name, o in zip(("Walk", "Run", "Idle"), out)]


def test_of_several_animations_the_first_is_taken_and_the_others_named():
    d = Doc()
    _two_animations(d)
    result = d.load()
    (channel,) = result.sod.animation_channels
    assert np.isclose(channel.keys[1, 3, 0], -1.0)  # Walk: x 1, mirrored back
    (note,) = [n for n in result.notes if "animations" in n]
    assert "'Walk' imported" in note and "'Run', 'Idle'" in note and "--animation" in note


def test_an_animation_asked_for_by_name_or_index_is_taken(tmp_path, capsys):
    d = Doc()
    _two_animations(d)
    (channel,) = d.load(animation="Run").sod.animation_channels
    assert np.isclose(channel.keys[1, 3, 0], -2.0)
    (channel,) = d.load(animation="2").sod.animation_channels
    assert np.isclose(channel.keys[1, 3, 0], -3.0)
    with pytest.raises(GltfImportError, match=r"no animation 'Fly' in the file \(its animations: 'Walk', 'Run', 'Idle'\)"):
        d.load(animation="Fly")
    source = tmp_path / "walker.gltf"
    source.write_bytes(d.gltf())
    out = tmp_path / "walker.sod"
    assert main(["convert", str(source), "--to", "sod", "--animation", "Idle", "-o", str(out)]) == 0
    assert np.isclose(sodschema.load(out).animation_channels[0].keys[1, 3, 0], -3.0)
    assert main(["convert", str(EXAMPLES / "shuttle.sod"), "--to", "glb", "--animation", "Idle"]) == 2
    assert "--animation only goes with --to sod" in capsys.readouterr().err


def test_a_scene_file_takes_its_folders_name_and_every_texture_the_models_name(tmp_path):
    d = Doc()
    named = d.material("hull", pbrMetallicRoughness=gl.PbrMetallicRoughness(
        baseColorTexture=gl.TextureInfo(index=d.image("Material_baseColor"))))
    generic = d.material("Material", pbrMetallicRoughness=gl.PbrMetallicRoughness(
        baseColorTexture=gl.TextureInfo(index=d.image("Image_0"))))
    d.node("a", top=True, mesh=d.mesh({"positions": TRIANGLE, "uv": TRIANGLE[:, :2], "material": named}))
    d.node("b", top=True, mesh=d.mesh({"positions": TRIANGLE, "uv": TRIANGLE[:, :2], "material": generic}))
    textures = set()
    for model in ("ncc-1701", "akira"):
        folder = tmp_path / model
        folder.mkdir()
        (folder / "scene.gltf").write_bytes(d.gltf())
        result = load_gltf(folder / "scene.gltf")
        names = {n.mesh.texture for n in result.sod.nodes if n.mesh is not None}
        assert names == {f"{model}_Material_baseColor", f"{model}_Image_0"}, names
        assert f"{model}_Material" in {m.name for m in result.sod.lighting_materials}
        assert set(result.images) == names
        textures |= names
    assert len(textures) == 4  # two downloads never collide in one texture folder
    assert from_gltf(d.gltf(), name="Duck").sod.nodes[1].mesh.texture == "Duck_Material_baseColor"
