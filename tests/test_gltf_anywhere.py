"""glTF from anywhere: real third-party models (``$SOD_CORPUS/gltf``) and files these tests
write themselves become SOD files that ``sod validate`` accepts and that show what a glTF viewer
shows: skins posed by their joints, morph targets at their default weights, instanced meshes
baked per node, texture transforms and UV sets applied, materials mapped to the game's
lighting, names that never collide, textures the game can use.

For skinned and transformed models Blender's glTF importer is the reference for the posed size
and the triangle count (its evaluated meshes: ``tests/blender/measure.py``); without Blender
those tests skip, under CI they fail.
"""

from __future__ import annotations

import base64
import io
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from conftest import corpus_root
from gltf_doc import QUAD, TRIANGLE, Doc
from same_model import blender_to_sod, summarise

import sodschema
from sodschema.cli import main
from sodschema.format.model import LightingModel
from sodschema.gltf import GltfImportError, from_gltf, load_gltf, save_textures
from sodschema.gltf.importer.textures import LARGEST_STOCK_TEXTURE
from sodschema.semantics.scene import lighting_model
from sodschema.semantics.checks import validate

gl = pytest.importorskip("pygltflib")
from PIL import Image  # noqa: E402

MODELS = ("BoxEmbedded.gltf", "BoxVertexColors.gltf", "Duck.glb", "CesiumMan.glb", "FoxClassic.glb",
          "tinygltf/Cube/Cube.gltf", "tinygltf/Cube/Cube_multiuv.gltf",
          "tinygltf/Cube-texture-ext/Cube-textransform.gltf")
"""The third-party models of ``$SOD_CORPUS/gltf`` (its README says what each holds)."""


def _model(name: str) -> Path:
    root = corpus_root()
    if root is None:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    path = root / "gltf" / name
    if not path.is_file():
        pytest.fail(f"SOD_CORPUS={root} has no gltf/{name}")
    return path


def _errors(sod) -> list[str]:
    return [f"{f.code} {f.path}: {f.message}" for f in validate(sod) if f.severity == "error"]


def _accepted(result) -> sodschema.Sod:
    """The import's model, checked: no validation error, and the codec writes and reads it."""
    assert _errors(result.sod) == []
    back = sodschema.parse(sodschema.build(result.sod))
    assert back == result.sod
    return back


def _world_vertices(sod) -> np.ndarray:
    s = summarise(sod)
    return np.concatenate([t.reshape(-1, 3) for t in s.triangles if len(t)])


# --------------------------------------------------------------------------------------------
# real third-party models


@pytest.mark.parametrize("name", MODELS)
def test_a_third_party_model_becomes_a_file_sod_validate_accepts(name, tmp_path):
    path = _model(name)
    out = tmp_path / "model.sod"
    assert main(["convert", str(path), "--to", "sod", "-o", str(out)]) == 0
    assert main(["validate", str(out)]) == 0
    _accepted(load_gltf(path))


def test_the_untextured_box_gets_one_texture_coordinate_every_corner_indexes():
    sod = _accepted(load_gltf(_model("BoxEmbedded.gltf")))
    mesh = next(n.mesh for n in sod.nodes if n.mesh is not None)
    assert len(mesh.texcoords) == 1
    faces = np.concatenate([g.faces for g in mesh.vertex_lighting_groups])
    assert len(faces) == 12 and set(faces[:, :, 1].reshape(-1).tolist()) == {0}


def test_vertex_colours_become_the_diffuse_colour_with_a_note():
    path = _model("BoxVertexColors.gltf")
    result = load_gltf(path)
    assert "COLOR_0" in json.loads(path.read_text())["meshes"][0]["primitives"][0]["attributes"]
    notes = [n for n in result.notes if "COLOR_0" in n]
    assert len(notes) == 1 and "SOD has no vertex colours" in notes[0]
    name = notes[0].split("lighting material '")[1].split("'")[0]
    lm = next(m for m in result.sod.lighting_materials if m.name == name)
    used = {g.lighting_material for n in result.sod.nodes if n.mesh is not None for g in n.mesh.vertex_lighting_groups}
    assert name in used and not np.allclose(lm.diffuse, 1.0)


def test_texcoord_1_of_the_base_colour_selects_texcoord_1():
    plain = load_gltf(_model("tinygltf/Cube/Cube.gltf")).sod
    multi_path = _model("tinygltf/Cube/Cube_multiuv.gltf")
    multi = load_gltf(multi_path).sod
    doc = json.loads(multi_path.read_text())
    prim = doc["meshes"][0]["primitives"][0]
    assert doc["materials"][prim["material"]]["pbrMetallicRoughness"]["baseColorTexture"]["texCoord"] == 1
    second = _accessor(multi_path, doc, prim["attributes"]["TEXCOORD_1"])
    mesh = next(n.mesh for n in multi.nodes if n.mesh is not None)
    assert {tuple(t) for t in mesh.texcoords} == {tuple(t) for t in second.astype("<f4")}
    plain_mesh = next(n.mesh for n in plain.nodes if n.mesh is not None)
    assert {tuple(t) for t in plain_mesh.texcoords} != {tuple(t) for t in mesh.texcoords}


def _accessor(path: Path, doc: dict, i: int) -> np.ndarray:
    """A float accessor of a ``.gltf`` read here, independently of the import."""
    acc = doc["accessors"][i]
    view = doc["bufferViews"][acc["bufferView"]]
    uri = doc["buffers"][view["buffer"]]["uri"]
    data = base64.b64decode(uri.split(",", 1)[1]) if uri.startswith("data:") else (path.parent / uri).read_bytes()
    width = {"VEC2": 2, "VEC3": 3}[acc["type"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    stride = view.get("byteStride", 4 * width)
    rows = [np.frombuffer(data, "<f4", width, start + k * stride) for k in range(acc["count"])]
    return np.array(rows)


def test_a_texture_transform_on_other_textures_leaves_the_base_colour_alone():
    path = _model("tinygltf/Cube-texture-ext/Cube-textransform.gltf")
    result = load_gltf(path)
    assert not any("KHR_texture_transform" in n for n in result.notes)
    doc = json.loads(path.read_text())
    raw = _accessor(path, doc, doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"])
    mesh = next(n.mesh for n in result.sod.nodes if n.mesh is not None)
    assert {tuple(t) for t in mesh.texcoords} == {tuple(t) for t in raw.astype("<f4")}


def test_an_unnamed_image_is_named_after_the_model():
    result = load_gltf(_model("CesiumMan.glb"))
    assert list(result.images) == ["CesiumMan_texture0"]
    textures = {n.mesh.texture for n in result.sod.nodes if n.mesh is not None}
    assert textures == {"CesiumMan_texture0"}


def test_a_picture_larger_than_the_stock_textures_gets_a_note():
    result = load_gltf(_model("tinygltf/Cube/Cube.gltf"))
    assert any("512 x 512, larger than the game's stock textures" in n for n in result.notes)


def test_the_largest_stock_texture_is_what_the_corpus_measures():
    root = corpus_root()
    if root is None:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    sides = []
    for f in sorted((root / "textures").rglob("*")):
        if f.is_file():
            with Image.open(f) as image:
                sides.append(max(image.size))
    assert len(sides) > 100 and max(sides) == LARGEST_STOCK_TEXTURE


# --------------------------------------------------------------------------------------------
# Blender as the reference for posed size and triangle count


def _skinned_doc() -> Doc:
    """A strip of two quads on two joints: the upper joint turned 90 degrees about Z, the upper
    row of vertices on it, the middle row shared half and half."""
    d = Doc()
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 2, 0], [1, 2, 0]], "<f4")
    joints = np.zeros((6, 4), np.uint8)
    joints[:, 1] = 1
    weights = np.array([[1, 0, 0, 0], [1, 0, 0, 0], [0.5, 0.5, 0, 0], [0.5, 0.5, 0, 0], [0, 1, 0, 0], [0, 1, 0, 0]],
                       "<f4")
    m = d.mesh({"positions": positions, "indices": [0, 1, 3, 0, 3, 2, 2, 3, 5, 2, 5, 4],
                "attributes": {"JOINTS_0": joints, "WEIGHTS_0": weights}})
    root = d.node("rig", top=True)
    lower = d.node("lower", parent=root)
    turn = [0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)]
    d.node("upper", parent=lower, translation=[0.0, 1.0, 0.0], rotation=turn)
    ibm = np.stack([np.eye(4), np.linalg.inv(_translate(0, 1, 0))]).transpose(0, 2, 1).reshape(2, 16)
    d.doc.skins = [gl.Skin(joints=[1, 2], inverseBindMatrices=d.accessor(ibm.astype("<f4"), "MAT4"))]
    d.node("skinned", top=True, mesh=m, skin=0)
    return d


def _translate(x: float, y: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = x, y, z
    return m


def _transformed_doc() -> Doc:
    """A mesh shown by two nodes (instancing) under a scaled, mirrored, turned parent, and a
    morph target at weight 0.5."""
    d = Doc()
    m = d.mesh({"positions": QUAD, "indices": [0, 1, 2, 0, 2, 3]})
    top = d.node("top", top=True, scale=[2.0, -1.0, 0.5], rotation=[0.0, 0.38268343, 0.0, 0.92387953])
    d.node("first", parent=top, mesh=m, translation=[3.0, 0.0, 0.0])
    d.node("second", parent=top, mesh=m, translation=[-3.0, 1.0, 0.0], scale=[1.5, 1.5, 1.5])
    morph = d.mesh({"positions": TRIANGLE, "targets": [{"POSITION": [[0, 0, 2], [0, 0, 2], [0, 0, 2]]}]}, name="morph")
    d.doc.meshes[morph].weights = [0.5]
    d.node("morphed", top=True, mesh=morph)
    return d


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    """Blender's triangles and world bounds (in the SOD frame) per file, from one Blender run."""
    from test_gltf_blender import run_blender

    root = tmp_path_factory.mktemp("measure")
    files = {}
    for name, doc in (("skinned", _skinned_doc()), ("transformed", _transformed_doc())):
        files[name] = root / f"{name}.glb"
        files[name].write_bytes(doc.glb())
    if corpus_root() is not None:
        for name in ("FoxClassic.glb", "CesiumMan.glb", "BoxEmbedded.gltf", "Duck.glb"):
            files[name] = _model(name)
    listed = root / "files.json"
    listed.write_text(json.dumps([str(p) for p in files.values()]))
    log = run_blender("measure.py", str(listed))
    found = {}
    for line in log.splitlines():
        if line.startswith("MEASURE "):
            entry = json.loads(line[len("MEASURE "):])
            found[entry["path"]] = entry
    out = {}
    for name, path in files.items():
        entry = found[str(path)]
        assert "error" not in entry, entry
        corners = np.array([blender_to_sod(entry["min"]), blender_to_sod(entry["max"])])
        out[name] = (path, entry["triangles"], corners.min(axis=0), corners.max(axis=0))
    return out


@pytest.mark.parametrize("name", ["skinned", "transformed", "FoxClassic.glb", "CesiumMan.glb", "BoxEmbedded.gltf",
                                  "Duck.glb"])
def test_the_posed_size_and_triangles_are_blenders(measured, name):
    if name not in measured:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    path, triangles, low, high = measured[name]
    result = load_gltf(path)
    sod = _accepted(result)
    points = _world_vertices(sod)
    # the faces that repeat a vertex (1056 of FoxClassic's, as stored) draw nothing: dropped, with a note
    dropped = [int(n.split()[0]) for n in result.notes if "that repeat a vertex (they draw nothing) dropped" in n]
    assert len(points) // 3 == triangles - sum(dropped)
    size = float(np.linalg.norm(high - low))
    assert np.abs(points.min(axis=0) - low).max() <= 1e-4 * size
    assert np.abs(points.max(axis=0) - high).max() <= 1e-4 * size


# --------------------------------------------------------------------------------------------
# files written here: geometry


def test_a_skin_is_posed_by_its_joints_then_dropped_with_a_note():
    result = _skinned_doc().load()
    sod = _accepted(result)
    assert any("posed by its skin's 2 joints" in n and "skin dropped" in n for n in result.notes)
    # the upper joint turns its row 90 degrees about its origin (0, 1, 0): glTF (x, 2) -> (1 - 2, 1 + x)
    # = (-1, 1 + x); the middle row is half on each joint; the SOD frame mirrors X
    expected = {(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.5, 1.5), (-1.0, 1.0), (-1.0, 2.0)}
    got = {(round(-float(p[0]), 5), round(float(p[1]), 5)) for p in _world_vertices(sod)}
    assert got == expected


def test_morph_targets_take_their_default_weights():
    result = _transformed_doc().load()
    sod = _accepted(result)
    node = next(n for n in sod.nodes if n.name == "morphed")
    assert np.allclose(node.mesh.vertices[:, 2], 1.0)  # half of the target's 2
    assert any("morph target applied at the default weights (0.5)" in n for n in result.notes)


def test_a_mesh_two_nodes_show_is_baked_per_node():
    sod = _accepted(_transformed_doc().load())
    first, second = (next(n for n in sod.nodes if n.name == k) for k in ("first", "second"))
    a, b = (np.ptp(n.mesh.vertices, axis=0) for n in (first, second))
    assert np.allclose(b, 1.5 * a, atol=1e-5)  # the second node's own scale baked into its copy


def test_gpu_instances_are_baked_into_the_mesh():
    d = Doc()
    d.mesh({"positions": TRIANGLE})
    moves = d.accessor(np.array([[0, 0, 0], [5, 0, 0]], "<f4"), "VEC3")
    sizes = d.accessor(np.array([[1, 1, 1], [2, 2, 2]], "<f4"), "VEC3")
    d.doc.extensionsUsed = d.doc.extensionsRequired = ["EXT_mesh_gpu_instancing"]
    d.node("swarm", top=True, mesh=0,
           extensions={"EXT_mesh_gpu_instancing": {"attributes": {"TRANSLATION": moves, "SCALE": sizes}}})
    result = d.load()
    sod = _accepted(result)
    got = {tuple(np.round(v, 5)) for v in _world_vertices(sod)}
    # the SOD frame mirrors X
    want = {(0.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (-5.0, 0.0, 0.0), (-7.0, 0.0, 0.0), (-5.0, 2.0, 0.0)}
    assert got == want and len(_world_vertices(sod)) == 6
    assert any("2 instances of EXT_mesh_gpu_instancing baked" in n for n in result.notes)


def test_a_group_over_the_face_limit_is_split_naming_the_faces():
    d = Doc()
    n = 70000  # triangles on the same four vertices: few vertices, many faces
    d.mesh({"positions": QUAD, "indices": np.tile([0, 1, 2], n).astype("<u2")})
    d.node("many", top=True, mesh=0)
    result = d.load()
    _accepted(result)
    note = next(x for x in result.notes if "split into" in x)
    assert "70000 faces in one group" in note and "vertices" not in note.split(":")[1]


# --------------------------------------------------------------------------------------------
# materials


def _textured(d: Doc, **info) -> int:
    texture = d.image("hull_paint")
    pbr = gl.PbrMetallicRoughness(baseColorTexture=gl.TextureInfo(index=texture, **info))
    return d.material("hull", pbrMetallicRoughness=pbr)


def test_a_texture_transform_on_the_base_colour_moves_the_texture_coordinates():
    d = Doc()
    uv = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], "<f4")
    mat = _textured(d, extensions={"KHR_texture_transform": {"offset": [0.5, 0.25], "rotation": math.pi / 2,
                                                             "scale": [2.0, 3.0]}})
    d.mesh({"positions": TRIANGLE, "uv": uv, "material": mat})
    d.node("panel", top=True, mesh=0)
    result = d.load()
    mesh = _accepted(result).nodes[0].mesh
    # the extension's own formula: uv' = offset + R(rotation) (scale * uv), R = [[cos, sin], [-sin, cos]]
    c, s = math.cos(math.pi / 2), math.sin(math.pi / 2)
    want = [[0.5 + c * 2 * u + s * 3 * v, 0.25 - s * 2 * u + c * 3 * v] for u, v in uv]
    assert np.allclose(sorted(map(tuple, mesh.texcoords)), sorted(map(tuple, want)), atol=1e-6)
    assert any("KHR_texture_transform applied" in n for n in result.notes)


def test_texcoord_n_selects_that_set_and_a_missing_set_is_noted():
    d = Doc()
    first = np.array([[0, 0], [1, 0], [0, 1]], "<f4")
    second = np.array([[0.25, 0.25], [0.75, 0.25], [0.25, 0.75]], "<f4")
    mat = _textured(d, texCoord=1)
    d.mesh({"positions": TRIANGLE, "uv": first, "material": mat, "attributes": {"TEXCOORD_1": second}})
    d.node("a", top=True, mesh=0)
    assert {tuple(t) for t in _accepted(d.load()).nodes[0].mesh.texcoords} == {tuple(t) for t in second}
    d = Doc()
    mat = _textured(d, texCoord=2)
    d.mesh({"positions": TRIANGLE, "uv": first, "material": mat})
    d.node("a", top=True, mesh=0)
    result = d.load()
    _accepted(result)
    assert any("TEXCOORD_2, which the primitive does not have" in n for n in result.notes)


def test_a_primitive_without_a_material_gets_a_named_default_lighting_material():
    d = Doc()
    d.mesh({"positions": TRIANGLE})
    d.node("plain", top=True, mesh=0)
    sod = _accepted(d.load())
    group = sod.nodes[0].mesh.vertex_lighting_groups[0]
    assert group.lighting_material == "default"
    assert [m.name for m in sod.lighting_materials] == ["default"]


@pytest.mark.parametrize("emissive, strength, model", [([1.0, 0.5, 0.0], 1.0, LightingModel.CONSTANT),
                                                       ([0.1, 0.1, 0.1], 1.0, LightingModel.LAMBERT),
                                                       ([0.2, 0.2, 0.2], 5.0, LightingModel.CONSTANT)])
def test_emissive_materials_glow_where_the_emission_outshines_the_base_colour(emissive, strength, model):
    d = Doc()
    extensions = {"KHR_materials_emissive_strength": {"emissiveStrength": strength}} if strength != 1.0 else None
    d.material("lamp", emissiveFactor=emissive, extensions=extensions,
               pbrMetallicRoughness=gl.PbrMetallicRoughness(baseColorFactor=[0.8, 0.8, 0.8, 1.0]))
    d.mesh({"positions": TRIANGLE, "material": 0})
    d.node("lamp", top=True, mesh=0)
    result = d.load()
    sod = _accepted(result)
    lm = sod.lighting_materials[0]
    assert lighting_model(lm, sod.version) == model
    assert any("emissive" in n and "'lamp'" in n for n in result.notes)
    if model == LightingModel.CONSTANT:
        assert np.all(lm.diffuse >= np.minimum(np.asarray(emissive) * strength, 1.0) - 1e-6)


def test_an_unlit_material_is_the_constant_model():
    d = Doc()
    d.material("sign", extensions={"KHR_materials_unlit": {}})
    d.mesh({"positions": TRIANGLE, "material": 0})
    d.node("sign", top=True, mesh=0)
    sod = _accepted(d.load())
    assert lighting_model(sod.lighting_materials[0], sod.version) == LightingModel.CONSTANT


@pytest.mark.parametrize("version, bump", [("1.8", False), ("1.93", True)])
def test_a_normal_map_only_where_the_version_has_a_bump_entry(version, bump):
    d = Doc()
    colour, normal = d.image("plating"), d.image("plating_normal")
    d.material("hull", pbrMetallicRoughness=gl.PbrMetallicRoughness(baseColorTexture=gl.TextureInfo(index=colour)),
               normalTexture=gl.NormalMaterialTexture(index=normal))
    d.mesh({"positions": TRIANGLE, "uv": TRIANGLE[:, :2], "material": 0})
    d.node("hull", top=True, mesh=0)
    result = d.load(version=version, name="plating")
    mesh = _accepted(result).nodes[0].mesh
    assert ("plating_normal" in result.images) == bump
    names = [t.name for t in mesh.textures] if mesh.textures is not None else [mesh.texture]
    assert names == (["plating", "plating_normal"] if bump else ["plating"])


# --------------------------------------------------------------------------------------------
# names


def test_a_name_latin1_cannot_hold_is_transliterated_with_a_note():
    d = Doc()
    d.material("\u0441\u0442\u0435\u043a\u043b\u043e")  # Russian for glass
    d.mesh({"positions": TRIANGLE, "material": 0})
    d.node("\u7a93", top=True, mesh=0)  # Chinese for window
    result = d.load()
    sod = _accepted(result)
    assert [m.name for m in sod.lighting_materials] == ["steklo"]
    assert sod.nodes[0].name == "Chuang"
    assert sum("(a SOD name is latin-1)" in n for n in result.notes) == 2


def test_generic_and_missing_names_are_made_specific_to_the_model():
    d = Doc()
    texture = d.image("Image_0")
    d.material("Material.001", pbrMetallicRoughness=gl.PbrMetallicRoughness(baseColorTexture=gl.TextureInfo(index=texture)))
    d.mesh({"positions": TRIANGLE, "uv": TRIANGLE[:, :2], "material": 0})
    d.node("", top=True, mesh=0)
    result = d.load(name="shuttle")
    sod = _accepted(result)
    assert sod.nodes[0].name == "shuttle_node0"
    assert [m.name for m in sod.lighting_materials] == ["shuttle_Material.001"]
    assert sod.nodes[0].mesh.texture == "shuttle_Image_0" and list(result.images) == ["shuttle_Image_0"]


def test_two_models_share_a_texture_folder_without_replacing_each_others_textures(tmp_path):
    folder = tmp_path / "textures"
    for model, colour in (("alpha", (255, 0, 0)), ("beta", (0, 0, 255))):
        d = Doc()
        out = io.BytesIO()
        Image.new("RGB", (8, 8), colour).save(out, "PNG")
        d.doc.images.append(gl.Image(mimeType="image/png", bufferView=d.view(out.getvalue())))
        d.doc.textures.append(gl.Texture(source=0))
        d.material("", pbrMetallicRoughness=gl.PbrMetallicRoughness(baseColorTexture=gl.TextureInfo(index=0)))
        d.mesh({"positions": TRIANGLE, "uv": TRIANGLE[:, :2], "material": 0})
        d.node("hull", top=True, mesh=0)
        path = tmp_path / f"{model}.gltf"
        path.write_bytes(d.gltf())
        assert main(["convert", str(path), "--to", "sod", "--textures-out", str(folder), "-o",
                     str(tmp_path / f"{model}.sod")]) == 0
    for model, colour in (("alpha", (255, 0, 0)), ("beta", (0, 0, 255))):
        with Image.open(folder / f"{model}_texture0.tga") as image:
            assert image.getpixel((0, 0))[:3] == colour


# --------------------------------------------------------------------------------------------
# textures


def _one_image(data: bytes, *, webp: bool = False) -> Doc:
    d = Doc()
    d.doc.images.append(gl.Image(name="pic", mimeType="image/webp" if webp else "image/png", bufferView=d.view(data)))
    texture = gl.Texture(extensions={"EXT_texture_webp": {"source": 0}}) if webp else gl.Texture(source=0)
    d.doc.textures.append(texture)
    if webp:
        d.doc.extensionsUsed = d.doc.extensionsRequired = ["EXT_texture_webp"]
    d.material("m", pbrMetallicRoughness=gl.PbrMetallicRoughness(baseColorTexture=gl.TextureInfo(index=0)))
    d.mesh({"positions": TRIANGLE, "uv": TRIANGLE[:, :2], "material": 0})
    d.node("n", top=True, mesh=0)
    return d


def _encoded(image, fmt: str, **kw) -> bytes:
    out = io.BytesIO()
    image.save(out, fmt, **kw)
    return out.getvalue()


def _grey16() -> bytes:
    return _encoded(Image.fromarray(np.full((4, 4), 40000, np.uint16)), "PNG")


def _palette() -> bytes:
    image = Image.new("P", (4, 4), 0)
    image.putpalette([0, 128, 255, 255, 0, 0])
    return _encoded(image, "PNG")


def _palette_transparent() -> bytes:
    image = Image.new("P", (4, 4), 0)
    image.putpalette([0, 128, 255, 255, 0, 0])
    image.putpixel((0, 0), 1)
    return _encoded(image, "PNG", transparency=1)


def _rgba(opaque: bool) -> bytes:
    image = Image.new("RGBA", (4, 4), (10, 20, 30, 255))
    if not opaque:
        image.putpixel((1, 1), (10, 20, 30, 0))
    return _encoded(image, "PNG")


@pytest.mark.parametrize("make, webp, bands, pixel", [
    (_grey16, False, "RGB", (156, 156, 156)),  # 40000 of 65535
    (_palette, False, "RGB", (0, 128, 255)),
    (_palette_transparent, False, "RGBA", (0, 128, 255, 255)),
    (lambda: _rgba(True), False, "RGB", (10, 20, 30)),
    (lambda: _rgba(False), False, "RGBA", (10, 20, 30, 255)),
    (lambda: _encoded(Image.new("RGB", (4, 4), (200, 100, 50)), "JPEG", quality=100), False, "RGB", None),
    (lambda: _encoded(Image.new("RGB", (4, 4), (200, 100, 50)), "WEBP", lossless=True), True, "RGB", (200, 100, 50)),
], ids=["png16", "palette", "palette-transparent", "rgba-opaque", "rgba-transparent", "jpeg", "webp"])
def test_every_image_format_becomes_a_tga_with_alpha_only_where_a_pixel_is_not_opaque(make, webp, bands, pixel, tmp_path):
    result = _one_image(make(), webp=webp).load(name="pic")
    _accepted(result)
    save_textures(result, tmp_path)
    with Image.open(tmp_path / "pic.tga") as image:
        assert image.mode == bands
        if pixel is not None:
            assert image.getpixel((3, 3)) == pixel
        else:
            assert np.abs(np.asarray(image, np.int64) - (200, 100, 50)).max() <= 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pic.1", "pic.2", "pic.3", "pic.4", "pic.tga"]


def test_texture_size_halves_the_picture_until_its_longest_side_fits(tmp_path):
    result = _one_image(_encoded(Image.new("RGB", (1024, 512), (1, 2, 3)), "PNG")).load(name="pic")
    assert any("1024 x 512, larger than the game's stock textures" in n for n in result.notes)
    notes = save_textures(result, tmp_path, size=256)
    with Image.open(tmp_path / "pic.tga") as image:
        assert image.size == (256, 128)
    with Image.open(tmp_path / "pic.1") as image:
        assert image.size == (128, 64)
    assert notes == ["texture 'pic': 1024 x 512 halved to 256 x 128"]


def test_textures_out_never_replaces_a_different_picture_without_force(tmp_path):
    folder = tmp_path / "textures"
    first = _one_image(_encoded(Image.new("RGB", (4, 4), (1, 2, 3)), "PNG")).load(name="pic")
    save_textures(first, folder)
    save_textures(first, folder)  # the same picture again: nothing to refuse
    other = _one_image(_encoded(Image.new("RGB", (4, 4), (9, 9, 9)), "PNG")).load(name="pic")
    with pytest.raises(GltfImportError, match="different picture"):
        save_textures(other, folder)
    with Image.open(folder / "pic.tga") as image:
        assert image.getpixel((0, 0)) == (1, 2, 3)
    source = tmp_path / "pic.gltf"  # the model's name begins its texture's: the same name, "pic"
    source.write_bytes(_one_image(_encoded(Image.new("RGB", (4, 4), (9, 9, 9)), "PNG")).gltf())
    out = tmp_path / "other.sod"
    assert main(["convert", str(source), "--to", "sod", "--textures-out", str(folder), "-o", str(out)]) == 1
    assert main(["convert", str(source), "--to", "sod", "--textures-out", str(folder), "-o", str(out), "--force"]) == 0
    with Image.open(folder / "pic.tga") as image:
        assert image.getpixel((0, 0)) == (9, 9, 9)


def test_texture_size_goes_with_textures_out(tmp_path, capsys):
    source = tmp_path / "a.gltf"
    source.write_bytes(_one_image(_encoded(Image.new("RGB", (4, 4), (1, 2, 3)), "PNG")).gltf())
    assert main(["convert", str(source), "--to", "sod", "--texture-size", "64"]) == 2
    assert "--texture-size" in capsys.readouterr().err


# --------------------------------------------------------------------------------------------
# compressed geometry, written by glTF-Transform from a file of another tool


@pytest.mark.parametrize("command, extension", [("draco", "KHR_draco_mesh_compression"),
                                                ("meshopt", "EXT_meshopt_compression")])
def test_compressed_geometry_of_a_third_party_model_decodes(command, extension, tmp_path):
    import subprocess

    from conftest import missing_tool, node_tools

    given = os.environ.get("GLTF_VALIDATOR_NODE_MODULES")
    gltf_transform = (Path(given) if given else node_tools()) / ".bin" / "gltf-transform"
    if not gltf_transform.exists():
        missing_tool(f"{gltf_transform} is missing")
    source = _model("Duck.glb")
    target = tmp_path / f"duck.{command}.glb"
    proc = subprocess.run([str(gltf_transform), command, str(source), str(target)], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert extension in json.loads(target.read_bytes()[20:20 + int.from_bytes(target.read_bytes()[12:16], "little")])[
        "extensionsRequired"]
    plain, packed = load_gltf(source), load_gltf(target)
    _accepted(packed)
    a, b = _world_vertices(plain.sod), _world_vertices(packed.sod)
    assert len(a) == len(b)
    size = float(np.linalg.norm(np.ptp(a, axis=0)))
    assert np.abs(a.min(axis=0) - b.min(axis=0)).max() <= 1e-3 * size  # quantised to 14 bits by default
    assert np.abs(a.max(axis=0) - b.max(axis=0)).max() <= 1e-3 * size


def test_the_readme_command_installs_the_decoders():
    import tomllib

    project = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]
    needed = {d.split(">")[0].split("<")[0].split("=")[0].lower() for d in project["dependencies"]}
    assert {"dracopy", "meshoptimizer", "anyascii"} <= needed
    assert os.path.isdir(Path(__import__("DracoPy").__file__).parent)
    assert from_gltf is not None


# --------------------------------------------------------------------------------------------
# hostile values in what this import newly reads


def _everything_doc() -> Doc:
    """One file of every new reading: a skin, morph targets, instances, a texture transform on
    a second UV set, an emissive strength, vertex colours, a WebP texture, a normal map."""
    d = _skinned_doc()
    colour, normal = d.image("paint"), d.image("paint_normal")
    d.doc.images.append(gl.Image(mimeType="image/webp", bufferView=d.view(
        _encoded(Image.new("RGB", (4, 4), (1, 2, 3)), "WEBP", lossless=True))))
    d.doc.textures[colour].extensions = {"EXT_texture_webp": {"source": len(d.doc.images) - 1}}
    info = gl.TextureInfo(index=colour, texCoord=1, extensions={"KHR_texture_transform": {
        "offset": [0.5, 0.0], "rotation": 0.3, "scale": [2.0, 2.0], "texCoord": 1}})
    d.material("glow", emissiveFactor=[1.0, 1.0, 0.0], pbrMetallicRoughness=gl.PbrMetallicRoughness(
        baseColorTexture=info), normalTexture=gl.NormalMaterialTexture(index=normal),
        extensions={"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}})
    uv = TRIANGLE[:, :2]
    m = d.mesh({"positions": TRIANGLE, "uv": uv, "material": 0,
                "attributes": {"TEXCOORD_1": uv * 0.5, "COLOR_0": np.array([[255, 0, 0, 255]] * 3, np.uint8)},
                "targets": [{"POSITION": [[0, 0, 1]] * 3}]}, name="all")
    d.doc.meshes[m].weights = [0.25]
    moves = d.accessor(np.array([[0, 0, 0], [3, 0, 0]], "<f4"), "VEC3")
    turns = d.accessor(np.array([[0, 0, 0, 1], [0, 0.7071068, 0, 0.7071068]], "<f4"), "VEC4")
    d.node("all", top=True, mesh=m, extensions={"EXT_mesh_gpu_instancing": {"attributes": {
        "TRANSLATION": moves, "ROTATION": turns}}})
    return d


def test_the_file_of_every_new_reading_imports_and_validates():
    result = _everything_doc().load(version="1.93")
    sod = _accepted(result)
    assert len(sod.nodes) >= 5
    for word in ("posed by its skin", "morph target applied", "instances of EXT_mesh_gpu_instancing",
                 "KHR_texture_transform applied", "emissive", "COLOR_0"):
        assert any(word in n for n in result.notes), word


def test_every_value_of_the_new_readings_replaced_by_the_wrong_kind_is_imported_or_a_sod_error():
    """As the hostile sweep of ``tests/test_gltf_hostile.py``, over a file that has a skin,
    morph targets, instances, texture transforms, emissive strength, vertex colours and WebP."""
    from test_gltf_hostile import WRONG_VALUES, _finite, _leaves, _walk

    from sodschema.base.errors import SodError

    base = json.loads(_everything_doc().gltf())
    cases = 0
    for k, (path, _) in enumerate(_leaves(base)):
        if not path or path.startswith(("asset", "buffers[0].uri")):
            continue
        for wrong in (WRONG_VALUES[k % len(WRONG_VALUES)], WRONG_VALUES[(k + 5) % len(WRONG_VALUES)]):
            doc = json.loads(json.dumps(base))
            target, last = _walk(doc, path)
            target[last] = json.loads(json.dumps(wrong))
            try:
                result = from_gltf(json.dumps(doc).encode())
            except SodError as exc:
                assert exc.reason, (path, wrong)
            else:
                assert _finite(result.sod), (path, wrong)
            cases += 1
    assert cases > 300
