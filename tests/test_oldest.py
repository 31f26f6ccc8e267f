"""Versions 1.0 and 1.2 (reference 14) and the old lighting byte (14.4) across the tools: the
tables and the meshes, the fans, what the commands show. The codec, JSON, explain, Kaitai and
glTF round trips of the real files run in those tools' own tests, over every corpus file."""

from __future__ import annotations

import json

import numpy as np
import pytest

import sodschema
from conftest import corpus_files, need
from old_models import oldest_model, polygon_model
from sodschema import LegacyEntry, LightingMaterial, LightingModel, Mesh, Node, NodeType, Polygon, Sod
from sodschema.cli import main
from sodschema.derived import jsonform
from sodschema.derived.hexview import explain
from sodschema.semantics.scene import lighting_model, mesh_groups, node_mesh, polygon_fans, triangle_count
from sodschema.format.meshtables import derive_tables, derived_tables, table_meshes, table_mismatches
from sodschema.semantics.checks import validate
from sodschema.semantics.versionconv import convert_version

OLDEST = [p for p in corpus_files() if p.values[0] is None or p.values[0].version in ("1.0", "1.2")]
"""The 1.0 and 1.2 corpus files as pytest params (one skipping or failing param without them)."""


def _real(suffix: str):
    """The corpus file whose name ends so: skipped without SOD_CORPUS, failed if it is missing."""
    for param in OLDEST:
        marks = [m for m in param.marks if m.name == "skip"]
        if marks:
            pytest.skip(marks[0].kwargs.get("reason", "SOD_CORPUS is not set"))
        found = need(param.values[0])
        if found.name.endswith(suffix):
            return found
    pytest.fail(f"no corpus file ends in {suffix}")


def test_the_corpus_has_the_oldest_files():
    _real(".SOD")  # skipped without the corpus
    files = [need(p.values[0]) for p in OLDEST]
    assert sorted(f.version for f in files) == ["1.0"] + ["1.2"] * 6


# --------------------------------------------------------------------------------------------
# tables and meshes (14.1)


def _tree_model() -> Sod:
    """Mesh nodes at several depths, so post-order differs from file order: a(b(c), d)."""
    def mesh(texture: str, material: str) -> Mesh:
        return Mesh(texture=texture, lighting_material=material, vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                    texcoords=[[0, 0], [1, 0], [0, 1]], polygons=[Polygon(corners=[[0, 0], [1, 1], [2, 2]])])
    nodes = [
        Node(node_type=NodeType.MESH, name="a", mesh=mesh("ta", "ma")),
        Node(node_type=NodeType.MESH, name="b", parent="a", mesh=mesh("tb", "mb")),
        Node(node_type=NodeType.MESH, name="c", parent="b", mesh=mesh("tc", "mc")),
        Node(name="hp", parent="a"),
        Node(node_type=NodeType.MESH, name="d", parent="a", mesh=mesh("td", "mb")),
    ]
    sod = Sod(magic="StarTrekDB", version="1.2", nodes=nodes, legacy_table=[],
              lighting_materials=[LightingMaterial(name="Default", specular_power=2.0)])
    derive_tables(sod)
    return sod


def test_tables_follow_the_mesh_nodes_in_post_order():
    sod = _tree_model()
    assert [sod.nodes[i].name for i, _ in table_meshes(sod)] == ["c", "b", "d", "a"]
    assert [e.first for e in sod.legacy_table] == ["tc", "tb", "td", "ta"]
    assert [e.second for e in sod.legacy_table] == ["tc", "tb", "td", "ta"]
    # one material per mesh (mb twice, alike), then the trailing extra one kept
    assert [m.name for m in sod.lighting_materials] == ["mc", "mb", "mb", "ma", "Default"]
    assert table_mismatches(sod) == [] and validate(sod) == []
    # new materials take 1.2's defaults: lambert is stored as 2 there
    assert all(lighting_model(m, "1.2") == LightingModel.LAMBERT for m in sod.lighting_materials[:4])
    assert sodschema.parse(sodschema.build(sod)) == sod


def test_an_edited_mesh_is_reported_and_derive_tables_mends_it_keeping_what_meshes_cannot_say():
    sod = _tree_model()
    sod.legacy_table[1].data = bytes([1, 2, 3, 4, 5, 6, 7])
    sod.lighting_materials[0].specular_power = np.float32(9.0)
    sod.nodes[1].mesh.texture = "tb2"  # the user changes one mesh's texture
    found = validate(sod)
    assert [(f.code, f.path) for f in found] == [("M208", "legacy_table[1].first")]
    data = sodschema.build(sod)  # still written as stored, and read back so
    assert sodschema.parse(data) == sod
    mended = derive_tables(sod)
    assert [m.path for m in mended] == ["legacy_table[1].first"]
    assert sod.legacy_table[1].first == "tb2" and sod.legacy_table[1].second == "tb2"
    assert sod.legacy_table[1].data == bytes([1, 2, 3, 4, 5, 6, 7])  # kept: the meshes cannot say it
    assert sod.lighting_materials[0].specular_power == np.float32(9.0)
    assert validate(sod) == []


def test_a_table_of_the_wrong_length_parses_builds_and_is_reported():
    sod = _tree_model()
    sod.legacy_table.pop()
    sod.lighting_materials = sod.lighting_materials[:2]
    back = sodschema.parse(sodschema.build(sod))
    assert back == sod
    codes = {(f.code, f.path) for f in validate(back)}
    assert ("M208", "legacy_table") in codes and ("L303", "lighting_materials") in codes
    meshes = len(table_meshes(sod))
    sod.legacy_table = sod.legacy_table[:1]
    sod.lighting_materials = sod.lighting_materials[:1]
    said = {m.path: m.message for m in table_mismatches(sod)}
    assert said["legacy_table"].startswith(f"the texture table has 1 entry for {meshes} mesh nodes")
    assert said["lighting_materials"].startswith(f"1 lighting material for {meshes} mesh nodes")


@pytest.mark.parametrize("corpus_file", [p for p in OLDEST if p.values[0] is None or p.values[0].version == "1.2"])
def test_real_tables_are_what_the_meshes_imply(corpus_file):
    sod = sodschema.parse(need(corpus_file).read())
    assert table_mismatches(sod) == []
    entries, materials = derived_tables(sod)
    assert entries == sod.legacy_table and materials == sod.lighting_materials


def test_the_oldest_files_keep_empty_tables_that_are_not_checked():
    sod = oldest_model()
    assert table_mismatches(sod) == []


# --------------------------------------------------------------------------------------------
# polygons as fans (14.1)


def test_polygons_become_fans_from_the_first_corner_with_their_winding():
    quad = Polygon(corners=[[6, 0], [7, 1], [3, 2], [2, 3]])
    pentagon = Polygon(corners=[[0, 0], [1, 1], [2, 2], [3, 3], [4, 4]])
    short = Polygon(corners=[[0, 0], [1, 1]])
    fans = polygon_fans([quad, short, pentagon])
    assert fans.dtype == np.dtype("<u2") and fans.shape == (5, 3, 2)
    assert fans[:2, :, 0].tolist() == [[6, 7, 3], [6, 3, 2]]  # the 1.4 file has (7,3,2)+(7,2,6): same winding
    assert fans[:2, :, 1].tolist() == [[0, 1, 2], [0, 2, 3]]
    assert fans[2:, :, 0].tolist() == [[0, 1, 2], [0, 2, 3], [0, 3, 4]]


def test_a_polygon_mesh_is_one_group_lit_with_its_lighting_material():
    sod = polygon_model()
    mesh = next(n.mesh for n in sod.nodes if n.mesh is not None)
    groups = mesh_groups(mesh)
    assert len(groups) == 1 and groups[0].lighting_material == mesh.lighting_material
    assert len(groups[0].faces) == triangle_count(mesh) == sum(max(len(p.corners) - 2, 0) for p in mesh.polygons)


def test_in_corpus_wviracod_a_1_0_node_shows_the_mesh_it_names():
    sod = sodschema.load(_real("Wviracod.SOD").path)
    assert all(n.mesh is None and n.node_type == NodeType.NULL for n in sod.nodes)
    shown = [node_mesh(sod, n) for n in sod.nodes]
    assert [m.name for m in shown] == [n.mesh_name for n in sod.nodes]
    assert all(n.local_transform.shape == (4, 4) for n in sod.nodes)


# --------------------------------------------------------------------------------------------
# the old lighting byte (14.4): one meaning, everywhere


def _default_of_14() -> tuple[Sod, int]:
    for param in corpus_files():
        if param.values[0] is None:
            pytest.skip("SOD_CORPUS is not set: the 1.4 files are real ones")
        if param.values[0].version == "1.4":
            sod = sodschema.parse(need(param.values[0]).read())
            for i, m in enumerate(sod.lighting_materials):
                if m.name == "Default" and int(m.lighting_model) == 2:
                    return sod, i
    pytest.skip("no 1.4 corpus file holds Default with byte 2")


def test_a_14_default_material_is_lambert_wherever_it_is_shown_or_converted():
    sod, i = _default_of_14()
    material = sod.lighting_materials[i]
    assert lighting_model(material, "1.4") == LightingModel.LAMBERT
    assert not [f for f in validate(sod) if f.code == "E502"]
    data = sodschema.build(sod)
    span = next(s for s in explain(data).spans if s.path == f"lighting_materials[{i}].lighting_model")
    assert int(span.value) == 2 and span.meaning == LightingModel.LAMBERT
    up, _ = convert_version(sod, "1.5", lossy=True)
    assert int(up.lighting_materials[i].lighting_model) == 1
    down, _ = convert_version(up, "1.4", lossy=True)
    assert int(down.lighting_materials[i].lighting_model) == 2


def test_an_out_of_range_old_byte_is_an_unknown_model_kept_as_stored():
    sod = _tree_model()
    sod.lighting_materials[0].lighting_model = 0  # 0 means no model in 1.2
    back = sodschema.parse(sodschema.build(sod))
    assert int(back.lighting_materials[0].lighting_model) == 0
    assert lighting_model(back.lighting_materials[0], "1.2") is None
    assert [(f.code, f.path) for f in validate(back) if f.code == "E502"] == [("E502", "lighting_materials[0].lighting_model")]
    with pytest.raises(sodschema.SodError, match="lighting_model"):
        convert_version(back, "1.8")


# --------------------------------------------------------------------------------------------
# the commands


def test_info_of_corpus_mcomet_names_the_texture_table_and_the_polygons(capsys):
    path = _real("Mcomet.SOD").path
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "texture table entries 5" in out and "animation channels -" in out
    assert "dmoom_1_1 [mesh] (30 vertices, 56 polygons, 56 triangles, mdmooncor)" in out
    assert main(["info", "--json", str(path)]) == 0
    document = json.loads(capsys.readouterr().out)
    item = document["files"][0]
    assert item["table_mismatches"] == [] and all("polygons" in t for t in item["tree"] if t["role"] == "mesh")


def test_info_of_corpus_wviracod_the_1_0_file_shows_each_node_s_mesh(capsys):
    path = _real("Wviracod.SOD").path
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "revol5 [mesh] (mesh 'revol5': 44 vertices, 74 polygons, 88 triangles, Wviralcode)" in out


def test_explain_of_corpus_wtetrion_a_1_2_file_says_what_its_lighting_byte_means(capsys):
    path = _real("Wtetrion.SOD").path
    assert main(["explain", str(path)]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.rstrip().endswith("in this version)"))
    assert "lighting_materials[0].lighting_model" in line and "1 (means CONSTANT in this version)" in line


def test_generate_writes_valid_files_of_the_oldest_versions(tmp_path):
    for version in ("1.0", "1.2"):
        out = tmp_path / version
        assert main(["generate", "--version", version, "-n", "5", str(out)]) == 0
        files = sorted(out.iterdir())
        assert len(files) == 5
        for path in files:
            sod = sodschema.load(path)
            assert sod.version == version
            assert [f for f in validate(sod) if f.severity == "error"] == []
            assert table_mismatches(sod) == []


def test_a_legacy_entry_round_trips_every_bit_of_its_seven_bytes():
    sod = _tree_model()
    for k in range(len(sod.legacy_table)):
        sod.legacy_table[k] = LegacyEntry(first=sod.legacy_table[k].first, second="x", data=bytes([0xFF, 0x7F, 0x80, 0x00, 0, 255, k]))
    back = sodschema.parse(sodschema.build(sod))
    assert [e.data for e in back.legacy_table] == [e.data for e in sod.legacy_table]


def test_build_warns_of_tables_that_do_not_follow_and_derives_them_when_asked(tmp_path, capsys):
    sod = _tree_model()
    sod.nodes[1].mesh.texture = "edited"  # as a modder edits the JSON form
    source = tmp_path / "model.json"
    source.write_text(jsonform.dumps(sod))
    assert main(["build", str(source), "-o", str(tmp_path / "as_stored.sod")]) == 0
    err = capsys.readouterr().err
    assert "warning: M208 legacy_table[1].first" in err and "--derive-tables" in err
    assert sodschema.load(tmp_path / "as_stored.sod") == sod  # written as the JSON holds it
    assert main(["build", str(source), "-o", str(tmp_path / "derived.sod"), "--derive-tables"]) == 0
    out, err = capsys.readouterr()
    assert "tables derived from the meshes (1 entry mended)" in out and "M208" not in err
    derived = sodschema.load(tmp_path / "derived.sod")
    assert derived.legacy_table[1].first == "edited" and validate(derived) == []
