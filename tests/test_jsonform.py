"""The JSON form: lossless both ways (floats by their bits), shaped by the schema, strict on input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import sodschema
from conftest import corpus_files, need
from sodschema import SodError
from sodschema.derived.jsonform import dumps, from_json, loads, to_json
from sodschema.format.records import public_fields
from sodschema.format.schema import SOD

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _shuttle(name="shuttle.sod"):
    return sodschema.load(EXAMPLES / name)


@pytest.mark.parametrize("corpus_file", corpus_files())
def test_corpus_sod_to_json_to_sod_is_byte_identical(corpus_file):
    data = need(corpus_file).read()
    text = dumps(sodschema.parse(data))
    json.loads(text, parse_constant=lambda name: pytest.fail(f"{name} in strict JSON"))
    assert sodschema.build(loads(text)) == data


@pytest.mark.parametrize("name", ["shuttle.sod", "shuttle_193.sod"])
def test_examples_round_trip(name):
    data = (EXAMPLES / name).read_bytes()
    assert sodschema.build(loads(dumps(sodschema.parse(data)))) == data


def test_shape_comes_from_the_schema_counts_left_out_absent_fields_null():
    obj = to_json(_shuttle())
    assert list(obj) == public_fields(SOD.subcon)
    assert list(obj)[:6] == ["magic", "version", "legacy_table", "lighting_materials", "meshes", "nodes"]
    assert obj["meshes"] is None  # the mesh list of the oldest layout
    assert "node_count" not in obj and "lighting_material_count" not in obj
    assert obj["version"] == "1.8" and obj["legacy_table"] is None
    mesh_node = next(n for n in obj["nodes"] if n["mesh"] is not None)
    assert mesh_node["emitter"] is None
    mesh = mesh_node["mesh"]
    assert "vertex_count" not in mesh and "face_count" not in mesh["vertex_lighting_groups"][0]
    assert mesh["textures"] is None and mesh["mesh_flags"] is None
    assert len(mesh["vertices"][0]) == 3 and len(mesh["vertex_lighting_groups"][0]["faces"][0]) == 3
    assert obj["nodes"][0]["local_transform"] == [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]]
    new = to_json(_shuttle("shuttle_193.sod"))
    mesh = next(n for n in new["nodes"] if n["mesh"] is not None)["mesh"]
    assert mesh["texture"] is None and isinstance(mesh["textures"], list) and "flags" in mesh["textures"][0]


def test_plain_floats_are_their_shortest_form():
    sod = _shuttle()
    sod.nodes[0].local_transform[3] = [0.1, 1e-7, 3.4028235e38]
    row = to_json(sod)["nodes"][0]["local_transform"][3]
    assert row == [0.1, 1e-7, 3.4028235e38]
    assert "0.1, 1e-07, 3.4028235e+38" in dumps(sod)


SPECIAL_BITS = {
    "quiet NaN": 0x7FC00000,
    "NaN with payload": 0x7FC00001,
    "signalling NaN": 0x7F800001,
    "negative NaN": 0xFFC12345,
    "+inf": 0x7F800000,
    "-inf": 0xFF800000,
    "-0.0": 0x80000000,
    "smallest subnormal": 0x00000001,
    "largest float32": 0x7F7FFFFF,
}


@pytest.mark.parametrize("bits", SPECIAL_BITS.values(), ids=SPECIAL_BITS.keys())
def test_special_floats_are_exact_in_arrays_and_scalars(bits):
    value = np.uint32(bits).view(np.float32)
    sod = _shuttle()
    sod.nodes[0].local_transform[1, 2] = value
    sod.lighting_materials[0].specular_power = value
    sod.animation_references = [sodschema.AnimationReference(node="m_hull", anim="a", playback_offset=value)]
    text = dumps(sod)
    back = loads(text)
    assert back.nodes[0].local_transform.view(np.uint32)[1, 2] == bits
    assert back.lighting_materials[0].specular_power.view(np.uint32) == bits
    assert back.animation_references[0].playback_offset.view(np.uint32) == bits
    assert sodschema.build(back) == sodschema.build(sod)
    if not np.isfinite(value) or bits == 0x80000000:
        assert f'{{"f32": "{bits:08x}"}}' in text


def test_tagged_floats_are_accepted_anywhere_a_number_is():
    obj = to_json(_shuttle())
    obj["nodes"][0]["local_transform"][0][0] = {"f32": "3f800000"}
    assert from_json(obj).nodes[0].local_transform[0, 0] == np.float32(1.0)


def test_numbers_round_to_float32_and_ints_are_accepted():
    obj = to_json(_shuttle())
    obj["nodes"][0]["local_transform"][3] = [1, 0.1, -2]
    assert from_json(obj).nodes[0].local_transform[3].tolist() == [1.0, np.float32(0.1), -2.0]


def _error(obj) -> SodError:
    with pytest.raises(SodError) as info:
        from_json(obj)
    return info.value


BAD = [
    # (change, JSON path, words in the reason)
    (lambda o: o["nodes"][13]["mesh"]["vertices"][2].__setitem__(1, "x"),
     "$.nodes[13].mesh.vertices[2][1]", "expected a number, got a string"),
    (lambda o: o["nodes"][13]["mesh"]["vertices"][2].pop(),
     "$.nodes[13].mesh.vertices[2]", "expected 3 items"),
    (lambda o: o["nodes"][13]["mesh"].__setitem__("vertices", {}),
     "$.nodes[13].mesh.vertices", "expected an array of VECTOR3"),
    (lambda o: o["nodes"][13]["mesh"]["vertex_lighting_groups"][0]["faces"][0][1].__setitem__(0, 70000),
     "$.nodes[13].mesh.vertex_lighting_groups[0].faces[0][1][0]", "out of range"),
    (lambda o: o["nodes"][13]["mesh"]["vertex_lighting_groups"][0]["faces"][0][1].__setitem__(0, True),
     "$.nodes[13].mesh.vertex_lighting_groups[0].faces[0][1][0]", "expected an integer"),
    (lambda o: o["nodes"][3].pop("parent"), "$.nodes[3]", "missing key 'parent'"),
    (lambda o: o["nodes"][3].__setitem__("node_count", 3), "$.nodes[3]", "unknown key 'node_count'"),
    (lambda o: o["nodes"][3].__setitem__("name", 5), "$.nodes[3].name", "expected a string"),
    (lambda o: o["nodes"][3].__setitem__("name", "\u20ac"), "$.nodes[3].name", "U+0000 to U+00FF"),
    (lambda o: o["nodes"][3].__setitem__("node_type", 70000), "$.nodes[3].node_type", "0 to 65535"),
    (lambda o: o["nodes"][3].__setitem__("mesh", {}), "$.nodes[3].mesh", "does not exist in nodes that are not meshes"),
    (lambda o: o["nodes"][13].__setitem__("mesh", None), "$.nodes[13].mesh", "a value is required here"),
    (lambda o: o.__setitem__("legacy_table", []), "$.legacy_table", "does not exist after 1.6"),
    (lambda o: o.__setitem__("version", "1.3"), "$.version", "expected a version name"),
    (lambda o: o.__setitem__("magic", "Storm3D"), "$.magic", "expected one of"),
    (lambda o: o.__setitem__("nodes", "none"), "$.nodes", "expected an array"),
    (lambda o: o["lighting_materials"][0].__setitem__("specular_power", {"f32": "zz"}),
     "$.lighting_materials[0].specular_power", "hex digits"),
    (lambda o: o["lighting_materials"][0].__setitem__("specular_power", 1e39),
     "$.lighting_materials[0].specular_power", "outside the float32 range"),
    (lambda o: o["lighting_materials"][0]["diffuse"].__setitem__(0, 1e39),
     "$.lighting_materials[0].diffuse[0]", "outside the float32 range"),
    (lambda o: o["lighting_materials"][0]["diffuse"].__setitem__(0, float("nan")),
     "$.lighting_materials[0].diffuse[0]", "not a JSON number"),
]


@pytest.mark.parametrize("change, path, words", BAD, ids=[b[1] + " " + b[2] for b in BAD])
def test_bad_json_names_the_json_path_and_what_was_expected(change, path, words):
    obj = to_json(_shuttle())
    assert obj["nodes"][13]["mesh"] is not None and obj["nodes"][3]["mesh"] is None  # what the cases assume
    change(obj)
    error = _error(obj)
    assert error.path == path
    assert words in error.reason
    assert path in str(error)


def test_not_an_object_and_bad_text():
    assert "expected an object (Sod), got an array" in str(_error([]))
    with pytest.raises(SodError, match=r"not valid JSON: .*line 1, column 2"):
        loads("{,}")
    with pytest.raises(SodError, match="NaN is not JSON"):
        loads('{"magic": NaN}')


def test_channel_keys_follow_the_channel_type():
    sod = _shuttle()
    sod.animation_channels = [
        sodschema.AnimationChannel(node="m_hull", period=1.0, channel_type=sodschema.ChannelType.SCALE,
                                   keys=[1.0, 2.0]),
    ]
    obj = to_json(sod)
    assert obj["animation_channels"][0]["keys"] == [1.0, 2.0]
    assert sodschema.build(from_json(obj)) == sodschema.build(sod)
    obj["animation_channels"][0]["channel_type"] = 0
    error = _error(obj)
    assert error.path == "$.animation_channels[0].keys[0]" and "MATRIX34 has shape (2, 4, 3)" in error.reason
    obj["animation_channels"][0]["channel_type"] = 9
    assert "unknown animation channel type" in _error(obj).reason
