"""`sodschema.derived.hexview` (field ranges from the schema) and the `sod explain` command."""

from __future__ import annotations

import enum
import struct

import numpy as np
import pytest

import sodschema
from conftest import corpus_files, need
from sodschema import LightingModel, NodeType, SodParseError, UnsupportedVersionError
from sodschema.cli import main
from sodschema.derived.hexview import Span, explain
from test_cli import EXAMPLES
from test_worked_example import REFERENCE_18, worked_example


def assert_tiles(spans: list[Span], start: int, end: int) -> None:
    """Sorted, each non-empty, no gap and no overlap, from ``start`` to ``end``."""
    assert spans, "no fields"
    assert spans[0].start == start
    for before, after in zip(spans, spans[1:]):
        assert before.start < before.end, before
        assert before.end == after.start, (before, after)
    assert spans[-1].start < spans[-1].end
    assert spans[-1].end == end


# --------------------------------------------------------------------------------------------
# every real file


@pytest.mark.slow
@pytest.mark.parametrize("corpus_file", corpus_files())
def test_fields_tile_every_corpus_file_and_parse_as_the_codec_does(corpus_file):
    data = need(corpus_file).read()
    result = explain(data)
    assert result.error is None
    assert_tiles(result.spans, 0, len(data))
    assert result.sod == sodschema.parse(data)


# --------------------------------------------------------------------------------------------
# the worked example of the reference (section 11): its field map, offsets inclusive there


def span_at(spans: list[Span], path: str) -> Span:
    found = [s for s in spans if s.path == path]
    assert len(found) == 1, f"{path}: {found}"
    return found[0]


@pytest.mark.parametrize(
    "first, last, path, value",
    [
        (0, 9, "magic", "Storm3D_SW"),
        (10, 13, "version", "1.8"),
        (14, 15, "lighting_material_count", 1),
        (16, 21, "lighting_materials[0].name", "hull"),
        (58, 61, "lighting_materials[0].specular_power", 4.0),
        (62, 62, "lighting_materials[0].lighting_model", LightingModel.LAMBERT),
        (63, 64, "node_count", 2),
        (65, 66, "nodes[0].node_type", NodeType.NULL),
        (67, 72, "nodes[0].name", "root"),
        (73, 74, "nodes[0].parent", ""),
        (123, 124, "nodes[1].node_type", NodeType.MESH),
        (125, 129, "nodes[1].name", "tri"),
        (130, 135, "nodes[1].parent", "root"),
        (184, 192, "nodes[1].mesh.texture_material", "default"),
        (193, 200, "nodes[1].mesh.texture", "tritex"),
        (201, 202, "nodes[1].mesh.vertex_count", 3),
        (203, 204, "nodes[1].mesh.texcoord_count", 3),
        (205, 206, "nodes[1].mesh.group_count", 1),
        (267, 268, "nodes[1].mesh.vertex_lighting_groups[0].face_count", 1),
        (269, 274, "nodes[1].mesh.vertex_lighting_groups[0].lighting_material", "hull"),
        (287, 287, "nodes[1].mesh.cull_type", 0),
        (288, 289, "nodes[1].mesh.end_count", 0),
        (290, 291, "animation_channel_count", 0),
        (292, 293, "animation_reference_count", 0),
    ],
)
def test_worked_example_field_map(first, last, path, value):
    span = span_at(explain(REFERENCE_18).spans, path)
    assert (span.start, span.end - 1) == (first, last)
    assert span.value == value
    if isinstance(value, enum.Enum):
        assert span.value is value


def test_worked_example_bulk_arrays_have_a_field_per_item():
    result = explain(REFERENCE_18)
    assert result.error is None and result.sod == worked_example()
    assert_tiles(result.spans, 0, 294)
    mesh = "nodes[1].mesh"
    for i, xyz in enumerate([[0, 0, 0], [10, 0, 0], [0, 10, 0]]):
        span = span_at(result.spans, f"{mesh}.vertices[{i}]")
        assert (span.start, span.end) == (207 + 12 * i, 219 + 12 * i)
        np.testing.assert_array_equal(span.value, xyz)
    texcoords = [s for s in result.spans if s.path.startswith(f"{mesh}.texcoords[")]
    assert [(s.start, s.end) for s in texcoords] == [(243, 251), (251, 259), (259, 267)]
    face = span_at(result.spans, f"{mesh}.vertex_lighting_groups[0].faces[0]")
    assert (face.start, face.end) == (275, 287)
    np.testing.assert_array_equal(face.value, [[0, 0], [1, 1], [2, 2]])
    matrix = span_at(result.spans, "nodes[0].local_transform")  # one fixed item, one field
    assert (matrix.start, matrix.end) == (75, 123) and matrix.value.shape == (4, 3)


def test_193_worked_example_mesh_prefix_offsets():
    data = sodschema.build(worked_example("1.93"))
    result = explain(data)
    assert_tiles(result.spans, 0, 311)
    expect = {
        "lighting_materials[0].extra": (63, 64, 0),
        "node_count": (64, 66, 2),
        "nodes[1].mesh.texture_material": (185, 194, "default"),
        "nodes[1].mesh.mesh_flags": (194, 198, 4),
        "nodes[1].mesh.texture_count": (198, 202, 1),
        "nodes[1].mesh.textures[0].name": (202, 210, "tritex"),
        "nodes[1].mesh.textures[0].flags": (210, 214, 0),
        "nodes[1].mesh.assimilation_texture": (214, 216, ""),
        "nodes[1].mesh.texture_trailer": (216, 218, 0),
        "nodes[1].mesh.vertex_count": (218, 220, 3),
    }
    for path, (start, end, value) in expect.items():
        span = span_at(result.spans, path)
        assert (span.start, span.end, span.value) == (start, end, value), path
    assert not [s for s in result.spans if s.path.endswith(".texture")]  # no 1.8 texture field


# --------------------------------------------------------------------------------------------
# broken files: every field up to the failure, then the codec's error


def test_every_truncation_shows_the_fields_before_it_and_the_codecs_error():
    whole = explain(REFERENCE_18).spans
    for size in range(len(REFERENCE_18)):
        data = REFERENCE_18[:size]
        result = explain(data)
        with pytest.raises(SodParseError) as caught:
            sodschema.parse(data)
        assert str(result.error) == str(caught.value), size
        assert result.sod is None
        # the fields shown are exactly the whole file's fields that end inside the truncated
        # file: the whole items of a cut-off array too
        assert [s[:3] for s in result.spans] == [s[:3] for s in whole if s.end <= size], size
        assert result.error.offset <= size


def test_trailing_bytes_are_the_error_after_complete_fields():
    result = explain(REFERENCE_18 + b"\x00\x01")
    assert_tiles(result.spans, 0, 294)
    assert isinstance(result.error, SodParseError) and result.error.offset == 294
    assert "2 bytes after the end" in result.error.reason


def test_unknown_version_and_unknown_channel_type_stop_at_their_field():
    bits = struct.pack("<f", 1.3)  # no such version
    result = explain(REFERENCE_18[:10] + bits + REFERENCE_18[14:])
    assert isinstance(result.error, UnsupportedVersionError)
    assert [s.path for s in result.spans] == ["magic"]
    # one animation channel of type 7, whose key size the format does not define
    channel = b"\x03\x00tri" + b"\x01\x00" + struct.pack("<f", 1.0) + b"\x07\x00"
    data = REFERENCE_18[:290] + b"\x01\x00" + channel + REFERENCE_18[292:]
    result = explain(data)
    assert result.error is not None and result.error.path == "animation_channels[0].keys"
    assert [s.path for s in result.spans[-4:]] == [
        "animation_channels[0].node", "animation_channels[0].key_count",
        "animation_channels[0].period", "animation_channels[0].channel_type",
    ]
    assert result.spans[-1].value == 7 and result.parsed_end == len(data) - 2


def test_not_a_sod_file():
    result = explain(b"hello")
    assert result.spans == [] and result.error is not None and result.error.path == "magic"


# --------------------------------------------------------------------------------------------
# the command


@pytest.fixture
def worked_file(tmp_path):
    path = tmp_path / "tri.sod"
    path.write_bytes(REFERENCE_18)
    return str(path)


def field_rows(out: str) -> list[str]:
    """Printed rows that start a field (not the title, the header or a wrapped hex line)."""
    return [line for line in out.splitlines()[2:] if len(line) > 59 and not line.startswith("...")]


def test_explain_prints_offset_bytes_path_and_value(worked_file, capsys):
    assert main(["explain", worked_file]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0].endswith("tri.sod: SOD 1.8, 294 bytes, 36 fields")
    assert lines[2].split() == ["00000000", *"53 74 6f 72 6d 33 44 5f 53 57".split(), "magic", "'Storm3D_SW'"]
    assert "0000003f  02 00" in out and "node_count" in out
    row = next(line for line in lines if "nodes[1].mesh.vertices[1]" in line)
    assert row.split() == ["000000db", *"00 00 20 41 00 00 00 00 00 00 00 00".split(),
                           "nodes[1].mesh.vertices[1]", "10.0", "0.0", "0.0"]
    assert "1 (LAMBERT)" in out and "'' (null)" in out
    # a matrix wraps one row (12 bytes) a line: four lines for the 48 bytes
    at = next(i for i, line in enumerate(lines) if "nodes[0].local_transform" in line)
    assert [line.split()[0] for line in lines[at : at + 4]] == ["0000004b", "00000057", "00000063", "0000006f"]
    assert lines[at + 4].split()[:3] + lines[at + 4].split()[-3:] == [
        "0000007b", "01", "00", "nodes[1].node_type", "1", "(MESH)"]
    assert len(field_rows(out)) == 36


@pytest.mark.parametrize("offset", ["63", "0x3f", "0X3F", "64"])
def test_offset_starts_at_the_field_holding_it(worked_file, capsys, offset):
    assert main(["explain", worked_file, "--offset", offset, "--limit", "2"]) == 0
    rows = field_rows(capsys.readouterr().out)
    assert [r.split()[0] for r in rows] == ["0000003f", "00000041"]
    assert "node_count" in rows[0] and "nodes[0].node_type" in rows[1]


def test_path_starts_at_a_path_prefix_and_limit_stops(worked_file, capsys):
    assert main(["explain", worked_file, "--path", "nodes[1].mesh", "--limit", "3"]) == 0
    out = capsys.readouterr().out
    rows = field_rows(out)
    assert [r.split()[-2] for r in rows] == [
        "nodes[1].mesh.texture_material", "nodes[1].mesh.texture", "nodes[1].mesh.vertex_count"]
    assert out.splitlines()[-1].startswith("... 15 more fields")
    assert main(["explain", worked_file, "--path", "nodes[1].mesh.vertices[2]", "--limit", "1"]) == 0
    assert field_rows(capsys.readouterr().out)[0].startswith("000000e7")
    assert main(["explain", worked_file, "--limit", "0"]) == 0
    assert field_rows(capsys.readouterr().out) == []


def test_bad_start_options(worked_file, capsys):
    assert main(["explain", worked_file, "--path", "nodes[2]"]) == 2
    assert "no field at nodes[2]" in capsys.readouterr().err
    assert main(["explain", worked_file, "--path", "nodes[1].mesh.vert"]) == 2  # whole names only
    assert main(["explain", worked_file, "--offset", "294"]) == 2
    assert "past the end of the file (294 bytes)" in capsys.readouterr().err
    with pytest.raises(SystemExit) as usage:
        main(["explain", worked_file, "--offset", "twelve"])
    assert usage.value.code == 2
    assert main(["explain", worked_file + ".missing"]) == 1


def test_broken_file_shows_fields_then_the_error(tmp_path, capsys):
    path = tmp_path / "broken.sod"
    path.write_bytes(REFERENCE_18[:255])  # ends inside the second of three texcoords
    assert main(["explain", str(path)]) == 1
    captured = capsys.readouterr()
    rows = field_rows(captured.out)
    assert "nodes[1].mesh.vertices[2]" in rows[-3]
    assert "nodes[1].mesh.texcoords[0]" in rows[-2]  # the one whole texcoord before the end
    assert rows[-1].startswith("000000fb  00 00 80 3f  ")
    assert "nodes[1].mesh.texcoords " in rows[-1] and "<- not parsed: 4 bytes" in rows[-1]
    assert "does not parse" in captured.out.splitlines()[0]
    assert "Traceback" not in captured.err
    assert captured.err.strip().endswith(
        "file ends inside VECTOR2 data: 24 bytes needed, 12 left "
        "[at nodes[1].mesh.texcoords, byte offset 243 (0xf3), version 1.8]")


def test_explain_the_shipped_examples(capsys):
    for name, version in (("shuttle.sod", "1.8"), ("shuttle_193.sod", "1.93")):
        assert main(["explain", str(EXAMPLES / name), "--path", "nodes[13].mesh.vertices[0]", "--limit", "1"]) == 0
        out = capsys.readouterr().out
        assert f"SOD {version}" in out.splitlines()[0] and "nodes[13].mesh.vertices[0]" in out
