"""Every failure is a SodError that names the field path, the byte offset and the version."""

from __future__ import annotations

import os
import re

import numpy as np
import pytest

import sodschema
from sodschema import Mesh, Node, NodeType, SodBuildError, SodParseError
from test_versions import full_model
from test_worked_example import REFERENCE_18, worked_example


def test_error_family():
    assert issubclass(sodschema.SodError, ValueError)
    for cls in (SodParseError, SodBuildError, sodschema.UnsupportedVersionError):
        assert issubclass(cls, sodschema.SodError)


def test_not_a_sod_file():
    with pytest.raises(SodParseError) as info:
        sodschema.parse(b"PK\x03\x04" + bytes(40))
    assert info.value.path == "magic" and info.value.offset == 0
    assert "not a SOD file" in info.value.reason


def test_unknown_version_bits():
    data = bytearray(REFERENCE_18)
    data[10:14] = bytes.fromhex("cdcc0c40")  # 2.2
    with pytest.raises(sodschema.UnsupportedVersionError) as info:
        sodschema.parse(bytes(data))
    assert "unknown SOD version 2.2" in str(info.value) and info.value.offset == 10


def test_truncated_inside_faces_names_the_nested_path():
    data = REFERENCE_18[:280]  # inside the only face
    with pytest.raises(SodParseError) as info:
        sodschema.parse(data)
    err = info.value
    assert err.path == "nodes[1].mesh.vertex_lighting_groups[0].faces"
    assert err.offset == 275
    assert err.version == "1.8"
    assert "12 bytes needed, 5 left" in err.reason
    assert "nodes[1].mesh.vertex_lighting_groups[0].faces" in str(err) and "275" in str(err)


def test_trailing_bytes_are_an_error_that_says_how_many_and_where():
    with pytest.raises(SodParseError) as info:
        sodschema.parse(REFERENCE_18 + b"\0\0\0")
    assert info.value.offset == 294 and "3 bytes after the end" in info.value.reason


def test_counts_of_one_are_singular_in_parse_errors():
    with pytest.raises(SodParseError) as info:
        sodschema.parse(REFERENCE_18 + b"\0")
    assert "1 byte after the end of the SOD data (file is 295 bytes)" in info.value.reason
    reasons = []
    for cut in range(len(REFERENCE_18)):
        with pytest.raises(SodParseError) as info:
            sodschema.parse(REFERENCE_18[:cut])
        reasons.append(info.value.reason)
    assert not [r for r in reasons if re.search(r"\b1 bytes\b", r)]
    assert any("1 byte needed, 0 left" in r for r in reasons)  # a one-byte field cut off


def test_unknown_channel_type_is_located():
    sod = worked_example()
    sod.animation_channels.append(sodschema.AnimationChannel(node="tri", period=1.0, keys=np.zeros((1, 4, 3), "<f4")))
    data = bytearray(sodschema.build(sod))
    type_at = 294 + 2 + 5 - 2  # channel: count u16 at 290 ... node id(5) keys u16 period f32 type u16
    type_at = 290 + 2 + (2 + 3) + 2 + 4
    assert data[type_at : type_at + 2] == b"\0\0"
    data[type_at] = 9
    with pytest.raises(SodParseError) as info:
        sodschema.parse(bytes(data))
    assert info.value.path == "animation_channels[0].keys"
    assert isinstance(info.value, sodschema.OutOfRangeError) and info.value.value == 9
    assert "animation channel type 9 is out of range (0 (MATRIX) or 5 (SCALE)" in info.value.reason


def test_parse_never_raises_anything_but_sod_error_on_corruption():
    rng = np.random.default_rng(7)
    base = sodschema.build(full_model("1.93"))
    for _ in range(2000):
        data = bytearray(base)
        for i in rng.integers(0, len(data), size=rng.integers(1, 4)):
            data[i] = rng.integers(0, 256)
        try:
            sod = sodschema.parse(bytes(data))
        except sodschema.SodError as exc:
            assert exc.offset is not None and 0 <= exc.offset <= len(data)
        else:
            assert sodschema.build(sod) == bytes(data)


def _build_error(sod) -> SodBuildError:
    with pytest.raises(SodBuildError) as info:
        sodschema.build(sod)
    with pytest.raises(SodBuildError) as sized:
        sodschema.sizeof(sod)
    assert sized.value.path == info.value.path
    return info.value


def test_too_many_items():
    sod = worked_example()
    sod.nodes = [Node(name=f"n{i}") for i in range(65_536)]
    err = _build_error(sod)
    assert err.path == "node_count" and "65536" in err.reason


def test_name_too_long_or_not_8_bit():
    sod = worked_example()
    sod.nodes[0].name = "x" * 65_536
    err = _build_error(sod)
    assert err.path == "nodes[0].name" and isinstance(err, sodschema.BuildOutOfRangeError)
    assert (err.what, err.value, err.allowed) == ("identifier length", 65_536, "at most 65,535 bytes")
    sod.nodes[0].name = "Ωmega"
    err = _build_error(sod)
    assert err.path == "nodes[0].name" and "cannot be stored" in err.reason


def test_wrong_dtype_and_shape():
    sod = worked_example()
    mesh = sod.nodes[1].mesh
    mesh.vertices = mesh.vertices.astype(np.float64)
    err = _build_error(sod)
    assert err.path == "nodes[1].mesh.vertices" and "<f4" in err.reason
    mesh.vertices = np.zeros((3, 4), "<f4")
    err = _build_error(sod)
    assert err.path == "nodes[1].mesh.vertices" and "(n, 3)" in err.reason
    mesh.vertices = np.zeros((3, 3), "<f4")
    mesh.vertex_lighting_groups[0].faces = np.zeros((1, 3), "<u2")
    err = _build_error(sod)
    assert err.path == "nodes[1].mesh.vertex_lighting_groups[0].faces"


def test_field_the_version_cannot_hold():
    sod = worked_example()
    sod.nodes[1].mesh.mesh_flags = 4
    err = _build_error(sod)
    assert err.path == "nodes[1].mesh.mesh_flags" and "does not exist before 1.93" in err.reason
    assert err.version == "1.8"
    sod = worked_example()
    sod.version = "1.6"
    err = _build_error(sod)
    assert err.path == "legacy_table" and "required" in err.reason, err


def test_payload_the_node_type_cannot_hold():
    sod = worked_example()
    sod.nodes[0].mesh = Mesh()
    err = _build_error(sod)
    assert err.path == "nodes[0].mesh" and "not meshes" in err.reason
    sod = worked_example()
    sod.nodes[1].node_type = NodeType.EMITTER
    err = _build_error(sod)
    assert err.path in ("nodes[1].mesh", "nodes[1].emitter")


def test_wrong_types_are_build_errors():
    sod = worked_example()
    sod.lighting_materials[0].specular_power = "shiny"
    assert _build_error(sod).path == "lighting_materials[0].specular_power"
    sod = worked_example()
    sod.lighting_materials[0].specular_power = 1e39
    assert "float32 range" in _build_error(sod).reason
    sod = worked_example()
    sod.nodes = None
    assert _build_error(sod).path == "nodes"
    sod = worked_example()
    sod.version = "1.75"
    assert _build_error(sod).path == "version"
    with pytest.raises(SodBuildError):
        sodschema.build(b"not a sod")


def test_save_is_atomic(tmp_path):
    target = tmp_path / "model.sod"
    sodschema.save(worked_example(), target)
    assert target.read_bytes() == REFERENCE_18
    broken = worked_example()
    broken.nodes[0].name = "Ω"
    with pytest.raises(SodBuildError):
        sodschema.save(broken, target)
    assert target.read_bytes() == REFERENCE_18  # untouched
    with pytest.raises(SodBuildError):
        sodschema.save(broken, tmp_path / "new.sod")
    assert sorted(os.listdir(tmp_path)) == ["model.sod"]  # no partial or temporary file


def test_load_names_the_file(tmp_path):
    path = tmp_path / "cut.sod"
    path.write_bytes(REFERENCE_18[:100])
    with pytest.raises(SodParseError) as info:
        sodschema.load(path)
    assert str(path) in str(info.value) and info.value.path.startswith("nodes[0]")


def test_errors_survive_pickling():
    import pickle

    err = SodParseError("why", path="nodes[1]", offset=3, version="1.8")
    back = pickle.loads(pickle.dumps(err))
    assert (back.reason, back.path, back.offset, back.version) == ("why", "nodes[1]", 3, "1.8")
