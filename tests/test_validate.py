"""validate(): every code triggered by a hand-built model, clean models and stock files, sod validate."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

import sodschema
from conftest import corpus_files, need
from sodschema import (
    AnimationChannel,
    AnimationReference,
    LegacyEntry,
    LightingMaterial,
    Mesh,
    Node,
    NodeType,
    Polygon,
    Sod,
    Texture,
    VertexLightingGroup,
)
from sodschema.semantics import checks as validate_module
from sodschema.cli import main
from sodschema.semantics.checks import CODES, SEVERITIES, Finding, validate

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _mesh(**changes) -> Mesh:
    mesh = Mesh(
        texture="hulltex",
        vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0]],
        texcoords=[[0, 0], [1, 0], [0, 1]],
        vertex_lighting_groups=[VertexLightingGroup(lighting_material="hull", faces=[[[0, 0], [1, 1], [2, 2]]])],
    )
    for name, value in changes.items():
        setattr(mesh, name, value)
    return mesh


def good() -> Sod:
    """A small valid 1.8 model: a root, a hardpoint group, a mesh, an animation."""
    return Sod(
        lighting_materials=[LightingMaterial(name="hull")],
        nodes=[
            Node(name="root"),
            Node(name="hardpoints", parent="root"),
            Node(name="hp01", parent="hardpoints"),
            Node(node_type=NodeType.MESH, name="m_hull", parent="root", mesh=_mesh()),
        ],
        animation_channels=[AnimationChannel(node="hp01", period=1.0, keys=np.stack([np.eye(4, 3, dtype="<f4")] * 2))],
        animation_references=[AnimationReference(node="m_hull", anim="shield")],
    )


def _node(sod: Sod, name: str) -> Node:
    return next(n for n in sod.nodes if n.name == name)


def _set(obj, **values):
    for name, value in values.items():
        setattr(obj, name, value)


def _scaled(sod: Sod) -> None:
    _node(sod, "hp01").local_transform[0] *= 2.0


def _mirrored(sod: Sod) -> None:
    _node(sod, "hp01").local_transform[0] *= -1.0


def _nan_matrix(sod: Sod) -> None:
    _node(sod, "hp01").local_transform[3, 1] = np.nan


def _faces(sod: Sod, faces) -> None:
    _node(sod, "m_hull").mesh.vertex_lighting_groups[0].faces = np.array(faces, dtype="<u2")


BREAKERS: dict[str, tuple[Callable[[Sod], None], str]] = {
    "H101": (lambda s: _set(_node(s, "hp01"), parent="nowhere"), "nodes[2].parent"),
    "H102": (lambda s: s.nodes.insert(2, Node(name="hardpoints", parent="root")), "nodes[3].parent"),
    "H103": (lambda s: _set(_node(s, "hardpoints"), parent="hp01"), "nodes[1].parent"),
    "H104": (lambda s: s.nodes.append(Node(name="second_root")), "nodes"),
    "H105": (lambda s: s.nodes.insert(1, s.nodes.pop(2)), "nodes[1].parent"),
    "H106": (lambda s: _set(s.nodes[0], parent="m_hull"), "nodes"),
    "M201": (lambda s: _faces(s, [[[0, 0], [1, 1], [2, 2]], [[0, 0], [3, 1], [2, 2]]]),
             "nodes[3].mesh.vertex_lighting_groups[0].faces[1]"),
    "M202": (lambda s: _faces(s, [[[0, 0], [1, 1], [2, 7]]]), "nodes[3].mesh.vertex_lighting_groups[0].faces[0]"),
    "M203": (lambda s: _set(_node(s, "m_hull").mesh, end_indices=np.array([0, 2, 3], "<u2")),
             "nodes[3].mesh.end_indices[2]"),
    "M204": (lambda s: _faces(s, np.zeros((0, 3, 2))), "nodes[3].mesh"),
    "M205": (lambda s: _set(_node(s, "m_hull").mesh, texture="textures\\hull.tga"), "nodes[3].mesh.texture"),
    "M206": (lambda s: _node(s, "m_hull").mesh.texcoords.__setitem__((1, 0), np.inf), "nodes[3].mesh.texcoords[1]"),
    "M210": (lambda s: _faces(s, [[[0, 0], [1, 1], [2, 2]], [[2, 0], [1, 1], [2, 2]]]),
             "nodes[3].mesh.vertex_lighting_groups[0].faces[1]"),
    "L301": (lambda s: _set(_node(s, "m_hull").mesh.vertex_lighting_groups[0], lighting_material="elsewhere"),
             "nodes[3].mesh.vertex_lighting_groups[0].lighting_material"),
    "L302": (lambda s: s.lighting_materials.append(LightingMaterial(name="hull")), "lighting_materials[1].name"),
    "T401": (_scaled, "nodes[2].local_transform"),
    "T402": (_mirrored, "nodes[2].local_transform"),
    "T403": (_nan_matrix, "nodes[2].local_transform"),
    "E501": (lambda s: _set(_node(s, "hp01"), node_type=7), "nodes[2].node_type"),
    "E502": (lambda s: _set(s.lighting_materials[0], lighting_model=3), "lighting_materials[0].lighting_model"),
    "E503": (lambda s: _set(_node(s, "m_hull").mesh, cull_type=2), "nodes[3].mesh.cull_type"),
    "E504": (lambda s: _set(_node(s, "m_hull").mesh, texture_material="glowing"), "nodes[3].mesh.texture_material"),
    "E505": (lambda s: _set(s.animation_references[0], reference_type=3), "animation_references[0].reference_type"),
    "A601": (lambda s: _set(s.animation_channels[0], node="gone"), "animation_channels[0].node"),
    "A602": (lambda s: _set(s.animation_references[0], node="gone"), "animation_references[0].node"),
}


def good_12() -> Sod:
    """A small valid 1.2 model: a polygon mesh whose tables follow it."""
    return Sod(
        magic="StarTrekDB", version="1.2",
        legacy_table=[LegacyEntry(first="hulltex", second="hulltex", data=bytes([0, 0, 0, 0, 2, 1, 2]))],
        lighting_materials=[LightingMaterial(name="hull", lighting_model=2)],
        nodes=[
            Node(name="root"),
            Node(node_type=NodeType.MESH, name="m_hull", parent="root", mesh=Mesh(
                texture="hulltex", lighting_material="hull", vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]],
                texcoords=[[0, 0], [1, 0], [0, 1], [1, 1]],
                polygons=[Polygon(corners=[[0, 0], [1, 1], [3, 3], [2, 2]])])),
        ],
    )


def good_10() -> Sod:
    """A small valid 1.0 model: a mesh list and nodes that name its meshes."""
    return Sod(
        magic="StarTrekDB", version="1.0", legacy_table=[], lighting_materials=[],
        meshes=[Mesh(name="hull", texture="hulltex", vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                     texcoords=[[0, 0], [1, 0], [0, 1]], polygons=[Polygon(corners=[[0, 0], [1, 1], [2, 2]])])],
        nodes=[Node(name="root", mesh_name="hull"), Node(name="copy", parent="root", mesh_name="hull")],
    )


def good_193() -> Sod:
    """A small valid 1.93 model: a textured mesh and an untextured one (one entry, a null name)."""
    def mesh(texture: str) -> Mesh:
        made = _mesh(textures=[Texture(name=texture, flags=0)])
        made.texture = None
        return made

    return Sod(
        version="1.93", lighting_materials=[LightingMaterial(name="hull")],
        nodes=[
            Node(name="root"),
            Node(name="hardpoints", parent="root"),
            Node(name="hp01", parent="hardpoints"),
            Node(node_type=NodeType.MESH, name="m_hull", parent="root", mesh=mesh("hulltex")),
            Node(node_type=NodeType.MESH, name="m_plain", parent="root", mesh=mesh("")),
        ],
    )


def _polygon_mesh(sod: Sod) -> Mesh:
    return _node(sod, "m_hull").mesh


OLD_BREAKERS: dict[str, tuple[Callable[[], Sod], Callable[[Sod], None], str]] = {
    "H107": (good_10, lambda s: _set(s.nodes[1], mesh_name="gone"), "nodes[1].mesh_name"),
    "T404": (good_10, lambda s: s.nodes[1].local_transform.__setitem__((0, 3), 0.5), "nodes[1].local_transform"),
    "M207": (good_12, lambda s: _polygon_mesh(s).polygons.append(Polygon(corners=[[0, 0], [1, 1]])),
             "nodes[1].mesh.polygons[1]"),
    "M208": (good_12, lambda s: _set(s.legacy_table[0], first="other"), "legacy_table[0].first"),
    "L303": (good_12, lambda s: _set(_polygon_mesh(s), lighting_material=""), "lighting_materials[0].name"),
    "M209": (good_193, lambda s: _set(_node(s, "m_plain").mesh, textures=[]), "nodes[4].mesh.textures"),
}
"""Codes of the layouts other than 1.8 (the oldest, 1.93), each broken from a good model of its version."""


def test_every_code_has_a_breaker():
    assert set(BREAKERS) | set(OLD_BREAKERS) == set(CODES) and not set(BREAKERS) & set(OLD_BREAKERS)


@pytest.mark.parametrize("make", [good, good_12, good_10, good_193])
def test_good_model_has_no_findings(make):
    sod = make()
    assert sodschema.parse(sodschema.build(sod)) == sod
    assert validate(sod) == []


@pytest.mark.parametrize("code", sorted(CODES))
def test_each_code_is_triggered_where_it_should_be(code):
    if code in OLD_BREAKERS:
        make, breaker, path = OLD_BREAKERS[code]
        sod = make()
        breaker(sod)
        sod = sodschema.parse(sodschema.build(sod))
        found = validate(sod)
        assert [(f.code, f.path) for f in found] == [(code, path)]
        assert found[0].severity == CODES[code][0]
        return
    sod = good()
    breaker, path = BREAKERS[code]
    breaker(sod)
    sod = sodschema.parse(sodschema.build(sod))  # every broken model is still a valid layout
    findings = validate(sod)
    mine = [f for f in findings if f.code == code]
    assert mine, findings
    assert mine[0].path == path
    assert mine[0].severity == CODES[code][0]
    assert mine[0].message
    # the breaker breaks one thing: other codes appear only as its direct consequences
    consequences = {"H106": {"H103"}, "H103": set(), "H105": set()}
    assert {f.code for f in findings} - {code} <= consequences.get(code, set()), findings


def test_index_findings_count_every_bad_face_and_name_the_first():
    sod = good()
    _faces(sod, [[[0, 0], [1, 1], [2, 2]], [[5, 0], [1, 1], [9, 2]], [[0, 0], [1, 1], [4, 2]]])
    (finding,) = [f for f in validate(sod) if f.code == "M201"]
    assert finding.message.startswith("2 faces of vertex lighting group 0 of mesh of node 'm_hull' index beyond") and "face 1 corner 0, index 5" in finding.message


def test_matrix_keys_are_checked_too_one_finding_per_channel():
    sod = good()
    sod.animation_channels[0].keys[1, 1] *= 3.0
    (finding,) = validate(sod)
    assert finding.code == "T401" and finding.path == "animation_channels[0].keys[1]"
    assert finding.message.startswith("1 of 2 keys")


def test_tolerance_passes_float_noise_and_small_exporter_error():
    sod = good()
    m = _node(sod, "hp01").local_transform
    m[:3] *= np.float32(1.004)  # the worst stock matrix is off by 0.0037
    assert validate(sod) == []
    m[:3] *= np.float32(1.01)
    assert [f.code for f in validate(sod)] == ["T401"]


def test_names_that_only_look_like_extensions_pass():
    sod = good()
    _node(sod, "m_hull").mesh.texture = "Mbg01.5"  # stock background names
    assert validate(sod) == []
    sod.version = "1.93"
    _set(_node(sod, "m_hull").mesh, texture=None, mesh_flags=6, assimilation_texture="borg/hull", texture_trailer=0,
         textures=[Texture(name="hull"), Texture(name="hull_bump.TGA", flags=0x200)])
    sod.lighting_materials[0].extra = 0
    paths = [f.path for f in validate(sod) if f.code == "M205"]
    assert paths == ["nodes[3].mesh.textures[1].name", "nodes[3].mesh.assimilation_texture"]


def test_null_names_mean_default_and_are_not_reported():
    sod = good()
    _node(sod, "m_hull").mesh.vertex_lighting_groups[0].lighting_material = ""
    _node(sod, "m_hull").mesh.texture_material = ""
    assert validate(sod) == []


def test_self_parent_is_a_cycle():
    sod = good()
    _node(sod, "hp01").parent = "hp01"
    assert [f.code for f in validate(sod)] == ["H103"]


def test_docstring_table_lists_every_code_with_its_severity():
    rows = re.findall(r"^([HMLTEA]\d{3})\s+(\w+)\s+\S", validate_module.__doc__, re.M)
    assert dict(rows) == {code: severity for code, (severity, _) in CODES.items()}
    assert {severity for severity, _ in CODES.values()} == set(SEVERITIES)


def test_docs_table_lists_every_code():
    readme = (Path(__file__).resolve().parent.parent / "docs" / "commands.md").read_text()
    rows = dict(re.findall(r"^\| `([HMLTEA]\d{3})` \| (\w+) \|", readme, re.M))
    assert rows == {code: severity for code, (severity, _) in CODES.items()}


def test_finding_is_json_ready():
    (finding,) = [f for f in validate(_broken("H101"))]
    assert json.loads(json.dumps(finding.to_dict())) == {
        "severity": "error", "code": "H101", "path": "nodes[2].parent", "message": finding.message}
    assert isinstance(finding, Finding)


def _broken(code: str) -> Sod:
    sod = good()
    BREAKERS[code][0](sod)
    return sod


# --------------------------------------------------------------------------------------------
# real files


@pytest.mark.parametrize("corpus_file", corpus_files())
def test_stock_files_have_no_errors(corpus_file):
    sod = sodschema.parse(need(corpus_file).read())
    findings = validate(sod)
    assert [f for f in findings if f.severity == "error"] == []
    assert all(f.code in CODES for f in findings)


# --------------------------------------------------------------------------------------------
# sod validate


def _write(tmp_path: Path, name: str, sod: Sod) -> Path:
    path = tmp_path / name
    path.write_bytes(sodschema.build(sod))
    return path


def test_cli_prints_findings_and_exit_status_follows_errors(tmp_path, capsys):
    bad = _write(tmp_path, "bad.sod", _broken("M201"))
    warn = _write(tmp_path, "warn.sod", _broken("L301"))
    assert main(["validate", str(warn)]) == 0
    assert main(["validate", "--strict", str(warn)]) == 1
    capsys.readouterr()
    assert main(["validate", str(bad), str(warn)]) == 1
    out, err = capsys.readouterr()
    assert f"{bad}: error M201 nodes[3].mesh.vertex_lighting_groups[0].faces[1]: " in out
    assert f"{warn}: warning L301 " in out
    assert "1 error, 1 warning, 0 info" in err and "1 file with errors" in err


def test_cli_json_and_unparsable_files(tmp_path, capsys):
    bad = _write(tmp_path, "bad.sod", _broken("H101"))
    broken = tmp_path / "broken.sod"
    broken.write_bytes(b"Storm3D_SW\x66\x66\xe6\x3f\x01")
    ok = EXAMPLES / "shuttle.sod"
    assert main(["validate", "--json", str(ok)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["files"][0]["findings"] == [] and doc["counts"] == {"error": 0, "warning": 0, "info": 0}
    assert main(["validate", "--json", str(bad), str(broken)]) == 1
    out, err = capsys.readouterr()
    doc = json.loads(out)
    assert [f["file"] for f in doc["files"]] == [str(bad), str(broken)]  # every input, failed ones too
    assert doc["files"][0]["findings"][0]["code"] == "H101"
    assert "file ends inside" in doc["files"][1]["error"] and "findings" not in doc["files"][1]
    assert "broken.sod" in err and "2 inputs, 1 ok, 1 failed" in err and "in 1 file" in err
    assert main(["validate", "--json", str(tmp_path / "none.sod")]) == 1
    assert json.loads(capsys.readouterr().out)["files"] == [{"file": str(tmp_path / "none.sod"), "error": "no such file"}]


def test_cli_quiet_hides_info(tmp_path, capsys):
    path = _write(tmp_path, "mirror.sod", _broken("T402"))
    assert main(["validate", str(path)]) == 0
    assert "info T402" in capsys.readouterr().out
    assert main(["validate", "-q", str(path)]) == 0
    out, err = capsys.readouterr()
    assert out == "" and "1 info" in err


# --------------------------------------------------------------------------------------------
# generated files


from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from sodschema.derived.strategies import sods  # noqa: E402


@settings(max_examples=40, deadline=None, database=None, suppress_health_check=list(HealthCheck))
@given(sods(version=None, plausible=False, max_nodes=6))
def test_any_layout_validates_without_raising(sod):
    findings = validate(sod)
    assert all(f.code in CODES and f.severity == CODES[f.code][0] for f in findings)


@settings(max_examples=25, deadline=None, database=None, suppress_health_check=list(HealthCheck))
@given(sods(version=None, plausible=True, max_nodes=6), st.data())
def test_plausible_files_have_sound_hierarchy_and_indices(sod, data):
    codes = {f.code for f in validate(sod)}
    assert not codes & {"H101", "H103", "H106", "M201", "M202", "M203"}, validate(sod)


@settings(max_examples=60, deadline=None, database=None)
@given(st.lists(st.tuples(st.floats(0.98, 1.02), st.floats(-0.02, 0.02), st.floats(-3.2, 3.2), st.booleans(),
                          st.sampled_from([0.0, 0.0, 0.0, float("nan"), float("inf")])), min_size=1, max_size=8))
def test_screening_node_matrices_at_once_finds_what_checking_each_finds(rows):
    """Node matrices near every bound (scale and shear about the tolerance, mirrored, not finite)."""
    nodes = [Node(name="root")]
    for k, (scale, shear, angle, mirror, odd) in enumerate(rows):
        c, s = np.cos(angle), np.sin(angle)
        m = np.array([[c * scale, shear, s], [0, 1, 0], [-s, 0, c], [odd, 0, 0]])
        if mirror:
            m[1] = -m[1]
        nodes.append(Node(name=f"n{k}", parent="root", local_transform=m.astype("<f4")))
    sod = Sod(nodes=nodes)
    screened = validate(sod)
    every = np.ones(len(nodes), dtype=bool)
    original = validate_module._suspect_transforms
    validate_module._suspect_transforms = lambda _sod: every
    try:
        assert screened == validate(sod)
    finally:
        validate_module._suspect_transforms = original
# --------------------------------------------------------------------------------------------
# the checks the hints state: validate and plausible generation read the same hint


def test_reference_index_enum_and_length_checks_are_the_schemas_hints():
    from sodschema.format.hints import field_hint
    from sodschema.format.schema import SOD

    codes, stack, seen = set(), [SOD], set()
    while stack:
        con = stack.pop()
        if id(con) in seen:
            continue
        seen.add(id(con))
        for sc in getattr(con, "subcons", None) or []:
            code = field_hint(sc).code
            codes.update((code,) if isinstance(code, str) else code or ())
            stack.append(sc)
        if getattr(con, "subcon", None) is not None:
            stack.append(con.subcon)
        cases = getattr(con, "cases", {})
        stack.extend(cases.values() if isinstance(cases, dict) else [alt for _, alt in cases])  # Switch, ByVersion
        if isinstance(cases, tuple):
            stack.append(con.default)
    assert codes == {"H101", "H107", "M201", "M202", "M203", "M209", "L301", "A601", "A602",
                     "E501", "E502", "E503", "E504", "E505"}
    assert codes <= set(CODES)


@dataclasses.dataclass
class Shelf:
    name: str


@dataclasses.dataclass
class Thing:
    shelf: str
    slot: np.ndarray


@dataclasses.dataclass
class Room:
    version: str
    shelves: list
    things: list


def _shelf_schema(*, hinted: bool):
    """A schema of its own: shelves, and things that name a shelf and index the shelves
    (with or without the hints that say so)."""
    from construct import Int16ul, Struct, this

    from sodschema.format.hints import Hinted
    from sodschema.format.blocks import Count, Identifier, Items, VersionField
    from sodschema.format.records import Record

    shelf_ref = dict(refers_to="shelves.name", code="X901") if hinted else {}
    slot = dict(indexes=("shelves",), code="X902") if hinted else {}
    shelf = Record(Shelf, Struct("name" / Hinted(Identifier(), text="abc", min_length=1, unique=True)))
    from sodschema.format.blocks import INDEX, BulkArray
    thing = Record(Thing, Struct(
        "shelf" / Hinted(Identifier(), text="abcd", min_length=1, **shelf_ref),
        "slot_count" / Count(Int16ul, "slot"),
        "slot" / Hinted(BulkArray(INDEX, this.slot_count), items=(1, 3), **slot),
    ))
    return Record(Room, Struct(
        "version" / VersionField(),
        "shelf_count" / Count(Int16ul, "shelves"),
        "shelves" / Hinted(Items(this.shelf_count, shelf), items=(1, 3)),
        "thing_count" / Count(Int16ul, "things"),
        "things" / Hinted(Items(this.thing_count, thing), items=(1, 4)),
    ))


def test_a_hint_added_to_a_schema_is_both_a_check_and_a_constraint_of_generation():
    from sodschema.derived.strategies import Sizes, from_schema
    from sodschema.semantics.checks import check_hints

    sizes = Sizes(items=4)
    examples = lambda schema: _collect(from_schema(schema, version="1.8", plausible=True, sizes=sizes))  # noqa: E731
    plain, hinted = _shelf_schema(hinted=False), _shelf_schema(hinted=True)
    # without the hint, generation names any shelf and validate checks nothing
    unhinted = examples(plain)
    assert all(check_hints(plain, room) == [] for room in unhinted)
    assert any(check_hints(hinted, room) for room in unhinted)  # the same rooms break the hint
    # with it, every plausible room keeps to it, and a room that does not is reported
    rooms = examples(hinted)
    assert rooms and all(check_hints(hinted, room) == [] for room in rooms)
    room = rooms[0]
    room.things[0].shelf = "nowhere"
    room.things[0].slot = np.array([len(room.shelves)], "<u2")
    findings = check_hints(hinted, room)
    assert [(f.code, f.path) for f in findings] == [("X901", "things[0].shelf"), ("X902", "things[0].slot[0]")]
    assert "names shelf 'nowhere', which no shelf has" in findings[0].message


def _collect(strategy, n: int = 30) -> list:
    out: list = []

    @settings(max_examples=n, database=None, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
    @given(strategy)
    def run(value):
        out.append(value)

    run()
    return out


def test_old_lighting_byte_means_the_model_plus_one():
    from sodschema.semantics.scene import lighting_model

    sod = good()
    sod.version, sod.legacy_table, sod.animation_references = "1.4", [], None
    sod.nodes[3].mesh.texture_material = None
    sod.lighting_materials[0].lighting_model = 3  # phong, stored as 3 in 1.4
    assert validate(sod) == []
    sod.lighting_materials[0].lighting_model = 2
    assert lighting_model(sod.lighting_materials[0], "1.4") == sodschema.LightingModel.LAMBERT
    sod.lighting_materials[0].lighting_model = 0  # means no model in 1.4
    assert [f.code for f in validate(sod)] == ["E502"]
    assert "known: 1 constant, 2 lambert, 3 phong" in validate(sod)[0].message
