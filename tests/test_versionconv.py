"""Version conversion: every real file to every version, losses listed, defaults documented."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import sodschema
from conftest import corpus_files, need
from sodschema import (
    AnimationReference,
    LegacyEntry,
    LightingMaterial,
    Mesh,
    Node,
    NodeType,
    Sod,
    SodError,
    Texture,
    VertexLightingGroup,
)
from sodschema.format.blocks import Guard
from sodschema.format.records import Record
from sodschema.format.walk import unwrap
from sodschema.format.schema import SOD
from sodschema.semantics.versionconv import DEFAULTS, TEXTURE_LISTS, default_for, convert_version
from sodschema.format.versions import SUPPORTED, VersionSet

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _mesh_node(version: str, **mesh) -> Node:
    base = dict(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0]], texcoords=[[0, 0], [1, 0], [0, 1]],
                vertex_lighting_groups=[VertexLightingGroup(lighting_material="hull",
                                                            faces=[[[0, 0], [1, 1], [2, 2]]])])
    if version == "1.93":
        base.update(texture=None, mesh_flags=0, textures=[Texture(name="hulltex")],
                    assimilation_texture="", texture_trailer=0)
    elif version in ("1.4", "1.5", "1.6"):
        base.update(texture_material=None, texture="hulltex")
    else:
        base.update(texture="hulltex")
    base.update(mesh)
    return Node(node_type=NodeType.MESH, name="m_hull", parent="root", mesh=Mesh(**base))


def _model(version: str, *, mesh: dict | None = None, extra: int | None = None, **fields) -> Sod:
    old = version in ("1.4", "1.5", "1.6")
    if extra is None and version in ("1.9", "1.91", "1.92", "1.93"):
        extra = 0
    sod = Sod(
        magic="StarTrekDB" if version in ("1.4", "1.5") else "Storm3D_SW",
        version=version,
        legacy_table=[] if old else None,
        lighting_materials=[LightingMaterial(name="hull", extra=extra)],
        nodes=[Node(name="root"), _mesh_node(version, **(mesh or {}))],
        animation_references=None if version in ("1.4", "1.5") else [],
    )
    for name, value in fields.items():
        setattr(sod, name, value)
    sodschema.build(sod)  # a valid model of its version
    return sod


def _round(sod: Sod) -> Sod:
    data = sodschema.build(sod)
    back = sodschema.parse(data)
    assert back == sod
    return back


# --------------------------------------------------------------------------------------------
# real files


@pytest.mark.parametrize("corpus_file", corpus_files())
def test_every_corpus_file_converts_to_every_version(corpus_file):
    f = need(corpus_file)
    sod = sodschema.parse(f.read())
    before = sodschema.build(sod)
    for version in SUPPORTED:
        try:
            out, losses = convert_version(sod, version)
            assert losses == []
        except SodError as exc:
            out, losses = convert_version(sod, version, lossy=True)
            assert losses, exc
            assert f"cannot hold {len(losses)} value{'' if len(losses) == 1 else 's'}" in str(exc)
            assert exc.path == losses[0].split(":", 1)[0]
        assert out.version == version
        _round(out)
    assert sodschema.build(sod) == before  # the input is untouched
    same, losses = convert_version(sod, sod.version)
    assert same == sod and losses == []


@pytest.mark.parametrize("corpus_file", [p for p in corpus_files() if p.values[0] is None or p.values[0].version == "1.8"])
def test_1_8_to_1_93_and_back_is_the_same_file(corpus_file):
    f = need(corpus_file)
    data = f.read()
    sod = sodschema.parse(data)
    up, lost_up = convert_version(sod, "1.93")
    down, lost_down = convert_version(_round(up), "1.8")
    assert lost_up == [] and lost_down == []
    assert down == sod
    assert sodschema.build(down) == data


# --------------------------------------------------------------------------------------------
# what is lost, what is filled in


def test_bump_map_flags_and_material_extra_are_losses_going_to_1_8():
    sod = _model("1.93", extra=1, mesh=dict(mesh_flags=6, textures=[Texture(name="hulltex"),
                                                                      Texture(name="hull_bump", flags=0x200)]))
    with pytest.raises(SodError) as info:
        convert_version(sod, "1.8")
    message = str(info.value)
    for path in ("lighting_materials[0].extra", "nodes[1].mesh.mesh_flags", "nodes[1].mesh.textures[1]"):
        assert path in message
    assert "hull_bump" in message and "cannot hold 3 values" in message
    out, losses = convert_version(sod, "1.8", lossy=True)
    assert [loss.split(":")[0] for loss in losses] == [
        "lighting_materials[0].extra", "nodes[1].mesh.mesh_flags", "nodes[1].mesh.textures[1]"]
    mesh = out.nodes[1].mesh
    assert mesh.texture == "hulltex" and mesh.textures is None and mesh.mesh_flags is None
    assert out.lighting_materials[0].extra is None
    _round(out)


def test_texture_flags_of_the_diffuse_texture_are_a_loss():
    sod = _model("1.93", mesh=dict(textures=[Texture(name="hulltex", flags=3)]))
    _, losses = convert_version(sod, "1.7", lossy=True)
    assert len(losses) == 1 and losses[0].startswith("nodes[1].mesh.textures[0].flags: 3")


def test_upgrading_to_1_93_makes_a_one_texture_list_and_defaults():
    out, losses = convert_version(_model("1.8"), "1.93")
    assert losses == []
    mesh = out.nodes[1].mesh
    assert mesh.texture is None and mesh.textures == [Texture(name="hulltex", flags=0)]
    assert mesh.mesh_flags == 0 and mesh.assimilation_texture == "" and mesh.texture_trailer == 0
    assert out.lighting_materials[0].extra == 0
    _round(out)
    untextured, _ = convert_version(_model("1.8", mesh=dict(texture="")), "1.93")
    # every 1.93 reader reads at least one entry: an untextured mesh has one, with a null name
    assert untextured.nodes[1].mesh.textures == [Texture(name="", flags=0)]
    assert sodschema.parse(sodschema.build(untextured)).nodes[1].mesh.textures == [Texture(name="", flags=0)]
    back, _ = convert_version(untextured, "1.8")
    assert back.nodes[1].mesh.texture == ""


def test_a_stored_list_of_no_textures_is_kept_as_stored_and_goes_back_untextured():
    sod = sodschema.parse(sodschema.build(_model("1.93", mesh=dict(textures=[]))))
    assert sod.nodes[1].mesh.textures == []  # what the bytes hold (count 0) builds back as it is
    data = sodschema.build(sod)
    assert sodschema.build(sodschema.parse(data)) == data
    same, losses = convert_version(sod, "1.93")
    assert losses == [] and sodschema.build(same) == data  # a same-version conversion copies it
    back, losses = convert_version(sod, "1.8")
    assert losses == [] and back.nodes[1].mesh.texture == ""


def test_old_files_get_texture_material_default_and_playback_offset():
    sod = _model("1.6", animation_references=[AnimationReference(node="m_hull", anim="shield",
                                                                 playback_offset=None)])
    out, losses = convert_version(sod, "1.8")
    assert losses == []
    assert out.nodes[1].mesh.texture_material == DEFAULTS["texture_material"] == "default"
    ref = out.animation_references[0]
    assert isinstance(ref.playback_offset, np.float32) and ref.playback_offset == 0.0
    assert out.legacy_table is None
    _round(out)


def test_texture_material_other_than_default_is_lost_going_to_1_6():
    kept, losses = convert_version(_model("1.8"), "1.6")
    assert losses == [] and kept.nodes[1].mesh.texture_material is None and kept.legacy_table == []
    with pytest.raises(SodError, match=r"nodes\[\*\]\.mesh\.texture_material: 1 \(.*1\.7 and later; nodes\[1\]\.mesh\.texture_material = 'alpha'\)"):
        convert_version(_model("1.8", mesh=dict(texture_material="alpha")), "1.6")


def test_animation_references_are_lost_going_to_1_5_and_playback_offsets_to_1_7():
    refs = [AnimationReference(node="m_hull", anim="shield", playback_offset=0.5),
            AnimationReference(node="m_hull", anim="glow")]
    sod = _model("1.8", animation_references=refs)
    _, losses = convert_version(sod, "1.5", lossy=True)
    assert [loss.split(":")[0] for loss in losses] == ["animation_references[0]", "animation_references[1]"]
    _, losses = convert_version(sod, "1.7", lossy=True)
    assert [loss.split(":")[0] for loss in losses] == ["animation_references[0].playback_offset"]
    empty, losses = convert_version(_model("1.8"), "1.4")
    assert losses == [] and empty.animation_references is None


def test_legacy_table_is_lost_going_past_1_6():
    sod = _model("1.6", legacy_table=[LegacyEntry(first="a"), LegacyEntry(first="b")])
    with pytest.raises(SodError, match=r"legacy_table\[0\].*legacy_table\[1\]"):
        convert_version(sod, "1.7")


def test_magic_follows_the_versions_it_is_seen_with():
    old = _model("1.4")
    assert convert_version(old, "1.5")[0].magic == "StarTrekDB"
    assert convert_version(old, "1.8")[0].magic == "Storm3D_SW"
    assert convert_version(_model("1.8"), "1.4")[0].magic == "StarTrekDB"
    odd = _model("1.5", magic="Storm3D_SW")
    assert convert_version(odd, "1.5")[0] == odd  # same version: a copy, magic and all


def test_bad_requests_are_sod_errors():
    with pytest.raises(SodError, match="unknown version '2.0'"):
        convert_version(_model("1.8"), "2.0")
    with pytest.raises(SodError, match="takes a Sod"):
        convert_version(b"Storm3D_SW", "1.8")  # type: ignore[arg-type]


def test_result_shares_no_arrays_with_the_input():
    sod = sodschema.load(EXAMPLES / "shuttle.sod")
    out, _ = convert_version(sod, "1.93")
    mesh = next(n.mesh for n in out.nodes if n.mesh is not None)
    mesh.vertices[:] = 99
    assert sodschema.load(EXAMPLES / "shuttle.sod") == sod


def test_every_version_conditioned_field_has_a_default():
    """Walk the schema: every field a version can lack gets a value when the target needs it."""
    seen = []

    def walk(con):
        con = unwrap(con)[0]
        while hasattr(con, "subcon") and not isinstance(con, Record):
            con = unwrap(con.subcon)[0]
        if not isinstance(con, Record):
            return
        for sc in con.subcon.subcons:
            if sc.name not in con.fields:
                continue
            inner = sc
            while not isinstance(inner, Guard) and hasattr(inner, "subcon") and not isinstance(inner, Record):
                inner = inner.subcon
            if isinstance(inner, Guard) and isinstance(inner.condition, VersionSet):
                seen.append(sc.name)
                if sc.name not in TEXTURE_LISTS.values() and sc.name not in ("name", "mesh"):
                    default_for(sc, sc.name)  # raises TypeError when no default is known
            walk(sc)

    walk(SOD)
    # a mesh's name (1.0) is its node's, a node's mesh the one it names (else an empty one)
    assert {"texture_material", "extra", "playback_offset", "legacy_table", "textures", "mesh_flags",
            "polygons", "lighting_material", "meshes", "mesh_name", "name", "mesh"} <= set(seen)


# --------------------------------------------------------------------------------------------
# generated files


from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from sodschema.derived.strategies import sods  # noqa: E402


@settings(max_examples=40, deadline=None, database=None, suppress_health_check=list(HealthCheck))
@given(sods(version=None, plausible=False, max_nodes=5), st.sampled_from(SUPPORTED))
def test_any_layout_converts_to_any_version_and_builds(sod, version):
    try:
        out, losses = convert_version(sod, version)
        assert losses == []
    except SodError as exc:
        out, losses = convert_version(sod, version, lossy=True)
        assert losses and losses[0].split(":", 1)[0] == exc.path
    assert sodschema.parse(sodschema.build(out)) == out
    back, _ = convert_version(out, sod.version, lossy=True)
    sodschema.build(back)


# --------------------------------------------------------------------------------------------
# the oldest layouts: 1.2 polygons and tables, 1.0's mesh list and 4x4 transforms


from sodschema.format.model import IDENTITY44, LightingModel, Polygon  # noqa: E402
from sodschema.semantics.scene import diffuse_texture, lighting_model, polygon_fans  # noqa: E402
from sodschema.format.records import same_value  # noqa: E402
from sodschema.format.meshtables import table_mismatches  # noqa: E402
from sodschema.format.versions import since  # noqa: E402

NEWER = [v for v in SUPPORTED if v in since("1.4").names]
SHIFTED = since("1.5").names
"""Where the lighting-model byte is the model itself (reference 14.4); older files store it plus one."""

_SQUARE = dict(vertices=[[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], texcoords=[[0, 0], [1, 0], [1, 1], [0, 1]])


def _polygons() -> list[Polygon]:
    return [Polygon(corners=[[0, 0], [1, 1], [2, 2], [3, 3]]), Polygon(corners=[[0, 0], [2, 2], [3, 3]])]


def _model_12(**fields) -> Sod:
    """A 1.2 file as the real ones are: a mesh root, one texture entry and material per mesh,
    a trailing Default material (byte 2: lambert, stored plus one)."""
    mesh = Mesh(texture="hulltex", lighting_material="hull", polygons=_polygons(), **_SQUARE)
    sod = Sod(magic="StarTrekDB", version="1.2",
              legacy_table=[LegacyEntry(first="hulltex", second="hulltex", data=b"\x00\x00\x80?\x02\x02\x01")],
              lighting_materials=[LightingMaterial(name="hull", lighting_model=3),
                                  LightingMaterial(name="Default", lighting_model=2)],
              nodes=[Node(node_type=NodeType.MESH, name="m_hull", mesh=mesh)])
    for name, value in fields.items():
        setattr(sod, name, value)
    sodschema.build(sod)
    return sod


def _model_10(transform=IDENTITY44, **fields) -> Sod:
    """A 1.0 file as the only real one is: empty tables, meshes listed apart, nodes of type 0
    naming them."""
    sod = Sod(magic="StarTrekDB", version="1.0", legacy_table=[], lighting_materials=[],
              meshes=[Mesh(name="hull", texture="hulltex", polygons=_polygons(), **_SQUARE)],
              nodes=[Node(name="hull", mesh_name="hull", local_transform=transform)])
    for name, value in fields.items():
        setattr(sod, name, value)
    sodschema.build(sod)
    return sod


def _two_groups(version: str = "1.8") -> Sod:
    """A mesh lit with two materials, a child below it and a sibling after it."""
    sod = _model(version, mesh=dict(vertex_lighting_groups=[
        VertexLightingGroup(lighting_material="hull", faces=[[[0, 0], [1, 1], [2, 2]]]),
        VertexLightingGroup(lighting_material="glow", faces=[[[2, 2], [1, 1], [0, 0]], [[0, 1], [1, 2], [2, 0]]])]))
    sod.nodes += [Node(name="hp01", parent="m_hull"), Node(name="hp02", parent="root")]
    sodschema.build(sod)
    return sod


def _old_files(version: str) -> list:
    return [p for p in corpus_files() if p.values[0] is None or p.values[0].version == version]


@pytest.mark.parametrize("corpus_file", _old_files("1.2"))
def test_an_upgraded_1_2_file_holds_the_fans_textures_materials_and_lighting_bytes_one_lower(corpus_file):
    _check_upgraded_1_2(sodschema.parse(need(corpus_file).read()))


def _with_a_null_node() -> bytes:
    """A 1.2 file with a null node (a hardpoint) beside its mesh nodes, which no corpus file
    has and any real one may."""
    sod = _model_12()
    sod.nodes = [sod.nodes[0], Node(name="hp01", parent="m_hull"),
                 Node(node_type=NodeType.MESH, name="m_fin", parent="m_hull",
                      mesh=Mesh(texture="hulltex", lighting_material="hull", polygons=_polygons(), **_SQUARE))]
    sod.legacy_table = sod.legacy_table * 2
    sod.lighting_materials = [sod.lighting_materials[0], LightingMaterial(name="hull", lighting_model=3),
                              sod.lighting_materials[1]]
    sod = Sod(**{name: getattr(sod, name) for name in sod.__schema__.fields})  # fitted to 1.2 again
    assert not table_mismatches(sod)
    return sodschema.build(sod)


def test_a_1_2_file_with_a_null_node_upgrades_and_comes_back():
    data = _with_a_null_node()
    _check_upgraded_1_2(sodschema.parse(data))
    _check_1_2_round(data)


def _check_upgraded_1_2(sod: Sod) -> None:
    for version in NEWER:
        out, losses = convert_version(sod, version, lossy=True)
        assert [n.name for n in out.nodes] == [n.name for n in sod.nodes]
        assert [n.node_type for n in out.nodes] == [n.node_type for n in sod.nodes]
        for node, mesh in zip(out.nodes, (n.mesh for n in sod.nodes)):
            if mesh is None:  # a null node (a locator beside the meshes) stays one
                assert node.mesh is None
                continue
            assert same_value(node.mesh.vertices, mesh.vertices) and same_value(node.mesh.texcoords, mesh.texcoords)
            [group] = node.mesh.vertex_lighting_groups
            assert same_value(group.faces, polygon_fans(mesh.polygons))
            assert group.lighting_material == mesh.lighting_material
            assert diffuse_texture(node.mesh) == mesh.texture
            assert node.mesh.cull_type == 0 and len(node.mesh.end_indices) == 0
        shift = 1 if version in SHIFTED else 0
        # 1.2 holds a material once per mesh node; a repeat with the same values is kept once
        once = [m for i, m in enumerate(sod.lighting_materials) if m not in sod.lighting_materials[:i]]
        assert [m.name for m in out.lighting_materials] == [m.name for m in once]
        assert [int(m.lighting_model) for m in out.lighting_materials] == [int(m.lighting_model) - shift for m in once]
        assert ([lighting_model(m, version) for m in out.lighting_materials]
                == [lighting_model(m, "1.2") for m in once])
        if out.legacy_table is not None:  # 1.4 to 1.6: the same table, nothing lost
            assert out.legacy_table == sod.legacy_table and losses == []
        else:  # the meshes imply the texture names, not the 7 bytes of each entry
            assert losses and all(re.match(r"legacy_table\[\d+\]\.data: ", loss) for loss in losses)
            assert len(losses) == sum(e.data != bytes(7) for e in sod.legacy_table)
        _round(out)


@pytest.mark.parametrize("corpus_file", _old_files("1.2"))
def test_1_2_to_1_8_and_back_differs_only_in_what_1_8_cannot_hold(corpus_file):
    _check_1_2_round(need(corpus_file).read())


def _check_1_2_round(data: bytes) -> None:
    sod = sodschema.parse(data)
    up, lost_up = convert_version(sod, "1.8", lossy=True)
    down, lost_down = convert_version(_round(up), "1.2")
    assert lost_down == []
    expected = sodschema.parse(data)
    if not table_mismatches(sod):
        # what is not exact: quads come back as their two fans, and each texture entry's 7 bytes as zeros
        for node in expected.nodes:
            if node.mesh is not None:  # a 1.2 file may hold null nodes beside its mesh nodes
                node.mesh.polygons = [Polygon(corners=face) for face in polygon_fans(node.mesh.polygons)]
        for entry in expected.legacy_table:
            entry.data = bytes(7)
        assert down == expected
        assert [loss.split(":")[0] for loss in lost_up] == [
            f"legacy_table[{i}].data" for i, e in enumerate(sod.legacy_table) if e.data != bytes(7)]
    else:  # the entries that are not their mesh's texture are reported going up
        lost = [loss.split(":")[0] for loss in lost_up]
        for mismatch in table_mismatches(sod):
            entry = re.match(r"legacy_table\[\d+\]", mismatch.path)
            assert entry is None or any(path.startswith(entry.group()) for path in lost)


def test_polygons_become_fans_in_one_group_lit_with_the_mesh_material():
    sod = _model_12()
    out, losses = convert_version(sod, "1.6")
    assert losses == []
    mesh = out.nodes[0].mesh
    [group] = mesh.vertex_lighting_groups
    assert group.lighting_material == "hull"
    assert group.faces.tolist() == [[[0, 0], [1, 1], [2, 2]], [[0, 0], [2, 2], [3, 3]], [[0, 0], [2, 2], [3, 3]]]
    assert mesh.texture == "hulltex" and mesh.texture_material is None and mesh.polygons is None
    assert mesh.lighting_material is None and mesh.cull_type == 0 and mesh.end_indices.shape == (0,)
    assert out.legacy_table == sod.legacy_table and out.magic == "Storm3D_SW"
    _round(out)
    back, losses = convert_version(out, "1.2")
    assert losses == [] and back.nodes[0].mesh.lighting_material == "hull"
    assert [p.corners.tolist() for p in back.nodes[0].mesh.polygons] == group.faces.tolist()
    assert back.legacy_table == sod.legacy_table and back.lighting_materials == sod.lighting_materials


def test_a_polygon_of_fewer_than_three_corners_is_a_loss():
    sod = _model_12()
    sod.nodes[0].mesh.polygons.append(Polygon(corners=[[0, 0], [1, 1]]))
    _, losses = convert_version(sod, "1.4", lossy=True)
    assert [loss.split(":")[0] for loss in losses] == ["nodes[0].mesh.polygons[2]"]


def test_a_1_4_default_material_is_lambert_in_every_version():
    sod = _model("1.4")
    sod.lighting_materials.append(LightingMaterial(name="Default", diffuse=[1, 1, 1], specular=[0, 1, 0],
                                                   specular_power=2.0, lighting_model=2))
    assert lighting_model(sod.lighting_materials[1], "1.4") == LightingModel.LAMBERT
    for version in SUPPORTED:
        out, _ = convert_version(sod, version, lossy=True)
        default = out.lighting_materials[-1]
        assert default.name == "Default" and lighting_model(default, version) == LightingModel.LAMBERT
        assert int(default.lighting_model) == (1 if version in SHIFTED else 2), version


@pytest.mark.parametrize("corpus_file", _old_files("1.4"))
def test_the_default_material_of_a_1_4_corpus_file_stays_lambert(corpus_file):
    sod = sodschema.parse(need(corpus_file).read())
    for version in SUPPORTED:
        out, _ = convert_version(sod, version, lossy=True)
        before = [lighting_model(m, "1.4") for m in sod.lighting_materials]
        kept = {m.name: lighting_model(m, version) for m in out.lighting_materials}
        for material, meaning in zip(sod.lighting_materials, before):
            if material.name in kept and meaning is not None:
                assert kept[material.name] == meaning, (version, material.name)


def test_a_byte_of_no_known_model_crosses_a_shift_only_as_a_loss():
    old = _model("1.4")
    old.lighting_materials[0].lighting_model = 0  # no model in 1.4, where 1 is constant
    kept, losses = convert_version(old, "1.2")  # stored the same way: carried
    assert losses == [] and kept.lighting_materials[0].lighting_model == 0
    with pytest.raises(SodError, match=r"lighting_materials\[\*\]\.lighting_model: 1 \(no known LightingModel "
                                       r"in version 1\.4, which stores them as 1, 2, 3; version 1\.5 stores them as "
                                       r"0, 1, 2, so its meaning there is unknown \(kept as stored\); "
                                       r"lighting_materials\[0\]\.lighting_model = 0\)"):
        convert_version(old, "1.5")
    out, losses = convert_version(old, "1.5", lossy=True)
    assert out.lighting_materials[0].lighting_model == 0 and len(losses) == 1  # kept as stored
    new = _model("1.8")
    new.lighting_materials[0].lighting_model = 255
    assert convert_version(new, "1.93")[0].lighting_materials[0].lighting_model == 255
    _, losses = convert_version(new, "1.4", lossy=True)
    assert [loss.split(":")[0] for loss in losses] == ["lighting_materials[0].lighting_model"]
    phong = _model("1.8")
    phong.lighting_materials[0].lighting_model = LightingModel.PHONG
    assert convert_version(phong, "1.4")[0].lighting_materials[0].lighting_model == 3
    assert convert_version(convert_version(phong, "1.2")[0], "1.8")[0] == phong


def test_a_mesh_of_several_groups_becomes_sibling_mesh_nodes_in_1_2():
    sod = _two_groups()
    with pytest.raises(SodError, match=r"nodes\[\*\]\.mesh\.vertex_lighting_groups\[\*\]: 1 \(.*sibling mesh node 'm_hull_1'"):
        convert_version(sod, "1.2")
    out, losses = convert_version(sod, "1.2", lossy=True)
    assert [loss.split(":")[0] for loss in losses] == ["nodes[1].mesh.vertex_lighting_groups[1]"]
    assert [(n.name, n.parent, int(n.node_type)) for n in out.nodes] == [
        ("root", "", 0), ("m_hull", "root", 1), ("hp01", "m_hull", 0), ("m_hull_1", "root", 1), ("hp02", "root", 0)]
    first, second = out.nodes[1].mesh, out.nodes[3].mesh
    assert first.lighting_material == "hull" and second.lighting_material == "glow"
    assert [p.corners.tolist() for p in first.polygons] == [[[0, 0], [1, 1], [2, 2]]]
    assert [p.corners.tolist() for p in second.polygons] == [[[2, 2], [1, 1], [0, 0]], [[0, 1], [1, 2], [2, 0]]]
    assert same_value(second.vertices, first.vertices) and same_value(out.nodes[3].local_transform, out.nodes[1].local_transform)
    # the tables the meshes imply, in post-order; "glow" is new, with the defaults stored the 1.2 way
    assert [(e.first, e.second) for e in out.legacy_table] == [("hulltex", "hulltex"), ("hulltex", "hulltex")]
    assert [m.name for m in out.lighting_materials] == ["hull", "glow"]
    assert lighting_model(out.lighting_materials[1], "1.2") == LightingModel.LAMBERT
    assert table_mismatches(out) == []
    _round(out)
    up, losses = convert_version(out, "1.8")
    assert losses == [] and [n.name for n in up.nodes] == ["root", "m_hull", "hp01", "m_hull_1", "hp02"]


def test_a_mesh_of_several_groups_becomes_one_1_0_mesh_without_materials():
    sod = _two_groups()
    with pytest.raises(SodError) as info:
        convert_version(sod, "1.0")
    assert info.value.path == "nodes[1].mesh.vertex_lighting_groups[0].lighting_material"
    out, losses = convert_version(sod, "1.0", lossy=True)
    assert [loss.split(":")[0] for loss in losses] == [
        "nodes[1].mesh.vertex_lighting_groups[0].lighting_material", "nodes[1].mesh.vertex_lighting_groups[1].lighting_material"]
    [mesh] = out.meshes
    assert mesh.name == "m_hull" and len(mesh.polygons) == 3 and mesh.lighting_material is None
    assert [(n.name, n.mesh_name, int(n.node_type), n.mesh) for n in out.nodes][:2] == [
        ("root", "", 0, None), ("m_hull", "m_hull", 0, None)]
    assert out.nodes[1].local_transform.tolist() == [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    _round(out)


def test_what_1_2_cannot_hold_is_a_loss():
    sod = _model("1.8", mesh=dict(texture_material="additive", cull_type=1, end_indices=[0, 1]),
                 animation_references=[AnimationReference(node="m_hull", anim="glow")])
    _, losses = convert_version(sod, "1.2", lossy=True)
    assert [loss.split(":")[0] for loss in losses] == [
        "nodes[1].mesh.texture_material", "nodes[1].mesh.cull_type", "nodes[1].mesh.end_indices",
        "animation_references[0]"]
    two = _model("1.93", mesh=dict(textures=[Texture(name="hulltex"), Texture(name="hull_bump", flags=0x200)]))
    out, losses = convert_version(two, "1.2", lossy=True)
    assert out.nodes[1].mesh.texture == "hulltex" and [loss.split(":")[0] for loss in losses] == ["nodes[1].mesh.textures[1]"]


def test_going_to_1_2_the_tables_are_the_ones_the_meshes_imply():
    kept = _model("1.6", legacy_table=[LegacyEntry(first="hulltex", second="x", data=b"\x01" * 7)])
    out, losses = convert_version(kept, "1.2")
    assert losses == [] and out.legacy_table == kept.legacy_table  # the entry is its mesh's texture
    other = _model("1.6", legacy_table=[LegacyEntry(first="a"), LegacyEntry(first="b")],
                   lighting_materials=[LightingMaterial(name="hull"), LightingMaterial(name="hull", diffuse=[0, 0, 1])])
    with pytest.raises(SodError, match=r"legacy_table\[0\]\.first"):
        convert_version(other, "1.2")
    out, losses = convert_version(other, "1.2", lossy=True)
    assert [loss.split(":")[0] for loss in losses] == ["legacy_table[0].first", "legacy_table[1]"]
    assert [e.first for e in out.legacy_table] == ["hulltex"]
    # the mesh's material, then the one no mesh uses, each with its model stored the 1.2 way
    assert [(m.name, m.diffuse.tolist(), int(m.lighting_model)) for m in out.lighting_materials] == [
        ("hull", [1, 1, 1], 2), ("hull", [0, 0, 1], 2)]


def test_going_past_1_6_the_1_2_table_is_reported_where_the_meshes_do_not_imply_it():
    sod = _model_12(legacy_table=[LegacyEntry(first="hulltex", second="other"), LegacyEntry(first="extra")])
    _, losses = convert_version(sod, "1.7", lossy=True)
    assert [loss.split(":")[0] for loss in losses] == ["legacy_table[0].second", "legacy_table[1]"]
    implied = _model_12(legacy_table=[LegacyEntry(first="hulltex", second="hulltex")])
    out, losses = convert_version(implied, "1.7")
    assert losses == [] and out.legacy_table is None
    back, losses = convert_version(out, "1.2")
    implied.nodes[0].mesh.polygons = [Polygon(corners=f) for f in polygon_fans(implied.nodes[0].mesh.polygons)]
    assert losses == [] and back == implied  # the quad comes back as its two fans


@pytest.mark.parametrize("corpus_file", _old_files("1.0"))
def test_the_1_0_corpus_file_converts_to_1_8_and_back(corpus_file):
    data = need(corpus_file).read()
    sod = sodschema.parse(data)
    up, losses = convert_version(sod, "1.8")  # identity transforms: nothing to assume
    assert losses == []
    for node, out in zip(sod.nodes, up.nodes):
        mesh = next(m for m in sod.meshes if m.name == node.mesh_name)
        assert out.node_type == NodeType.MESH and out.mesh.name is None
        assert same_value(out.mesh.vertices, mesh.vertices) and out.mesh.texture == mesh.texture
        [group] = out.mesh.vertex_lighting_groups
        assert group.lighting_material == "" and same_value(group.faces, polygon_fans(mesh.polygons))
        assert out.local_transform.tolist() == [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 0]]
    _round(up)
    down, losses = convert_version(up, "1.0")
    assert losses == []
    expected = sodschema.parse(data)
    for mesh in expected.meshes:  # quads come back as their fans
        mesh.polygons = [Polygon(corners=face) for face in polygon_fans(mesh.polygons)]
    assert down == expected


def test_1_0_meshes_go_into_the_nodes_that_name_them():
    sod = _model_10()
    sod.nodes.append(Node(name="copy", parent="hull", mesh_name="hull", local_transform=IDENTITY44))
    out, losses = convert_version(sod, "1.8", lossy=True)
    assert [loss.split(":")[0] for loss in losses] == ["nodes[1].mesh_name"]  # "hull" is not kept
    assert out.meshes is None and out.nodes[0].mesh == out.nodes[1].mesh and out.nodes[0].mesh is not out.nodes[1].mesh
    twelve, losses = convert_version(sod, "1.2", lossy=True)
    assert [n.mesh.lighting_material for n in twelve.nodes] == ["", ""]
    assert [e.first for e in twelve.legacy_table] == ["hulltex", "hulltex"] and table_mismatches(twelve) == []
    assert [lighting_model(m, "1.2") for m in twelve.lighting_materials] == [LightingModel.LAMBERT] * 2
    _round(twelve)
    unshown = _model_10()
    unshown.meshes.append(Mesh(name="spare", texture="t", polygons=[], **_SQUARE))
    unshown.nodes.append(Node(name="nothing", parent="hull", mesh_name="missing", local_transform=IDENTITY44))
    _, losses = convert_version(unshown, "1.4", lossy=True)
    assert [loss.split(":")[0] for loss in losses] == ["meshes[1]", "nodes[1].mesh_name"]


def test_a_1_0_transform_converts_without_loss_only_where_its_element_order_cannot_matter():
    scale = np.diag([2.0, 2.0, 2.0, 1.0])
    out, losses = convert_version(_model_10(transform=scale), "1.8")
    assert losses == [] and out.nodes[0].local_transform.tolist() == [[2, 0, 0], [0, 2, 0], [0, 0, 2], [0, 0, 0]]
    moved = np.eye(4)
    moved[3, :3] = (5.0, 6.0, 7.0)  # a position row, under the assumption of scene.matrix34
    with pytest.raises(SodError, match=r"nodes\[\*\]\.local_transform: 1 \(the element order of version 1\.0's 16 FLOATs is unknown"):
        convert_version(_model_10(transform=moved), "1.8")
    out, losses = convert_version(_model_10(transform=moved), "1.8", lossy=True)
    assert len(losses) == 1 and out.nodes[0].local_transform[3].tolist() == [5, 6, 7]
    back, losses = convert_version(out, "1.0")
    assert losses == [] and back.nodes[0].local_transform.tolist() == moved.tolist()
    projective = np.eye(4)
    projective[:3, 3] = (5.0, 6.0, 7.0)
    out, losses = convert_version(_model_10(transform=projective), "1.8", lossy=True)
    assert "the 4th column (5.0, 6.0, 7.0, 1.0) is not (0, 0, 0, 1) and is dropped" in losses[0]
    assert out.nodes[0].local_transform.tolist() == [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 0]]


# --------------------------------------------------------------------------------------------
# lighting materials a 1.2 file holds again alike (one per mesh node) are kept once going up

from sodschema.semantics.checks import validate  # noqa: E402


def _l302(sod: Sod) -> list[str]:
    """validate's L302 findings on the file ``sod`` builds (read back from its bytes)."""
    return [f.message for f in validate(sodschema.parse(sodschema.build(sod))) if f.code == "L302"]


def _shared_12(second: LightingMaterial) -> Sod:
    """A 1.2 file of two mesh nodes, the second lit with ``second`` (named as the first's)."""
    sod = _model_12()
    fin = Node(node_type=NodeType.MESH, name="m_fin", parent="m_hull",
               mesh=Mesh(texture="hulltex", lighting_material="hull", polygons=_polygons(), **_SQUARE))
    sod.nodes = [sod.nodes[0], fin]
    sod.legacy_table = sod.legacy_table * 2
    # post-order: the child's material first, then its parent's
    sod.lighting_materials = [second, sod.lighting_materials[0], sod.lighting_materials[1]]
    sod = Sod(**{name: getattr(sod, name) for name in sod.__schema__.fields})
    assert not table_mismatches(sod)
    return sod


@pytest.mark.parametrize("version", NEWER)
def test_a_material_two_1_2_meshes_share_is_kept_once_going_up_with_a_note(version):
    sod = _shared_12(LightingMaterial(name="hull", lighting_model=3))
    notes: list[str] = []
    out, losses = convert_version(sod, version, lossy=True, notes=notes)
    assert [m.name for m in out.lighting_materials] == ["hull", "Default"]
    assert out.lighting_materials[0] == convert_version(sod, version, lossy=True)[0].lighting_materials[0]
    assert _l302(out) == []
    [note] = notes
    assert note.startswith("lighting_materials: kept once each 1 material defined again alike ('hull' 2 times")
    assert not any(loss.startswith("lighting_materials") for loss in losses)


def test_materials_of_one_name_and_different_values_stay_without_a_note():
    sod = _shared_12(LightingMaterial(name="hull", lighting_model=3, specular_power=np.float32(8.0)))
    notes: list[str] = []
    out, _ = convert_version(sod, "1.8", lossy=True, notes=notes)
    assert [m.name for m in out.lighting_materials] == ["hull", "hull", "Default"]
    assert notes == [] and len(_l302(out)) == 1  # which one a mesh meant is not known: reported, not chosen


@pytest.mark.parametrize("corpus_file", _old_files("1.2"))
def test_a_real_1_2_file_upgraded_to_every_version_has_no_l302(corpus_file):
    sod = sodschema.parse(need(corpus_file).read())
    for version in NEWER:
        assert _l302(convert_version(sod, version, lossy=True)[0]) == [], version


@pytest.mark.parametrize("corpus_file", [p for p in corpus_files() if p.values[0] is None
                                         or p.values[0].version not in ("1.0", "1.2")])
def test_a_real_file_taken_to_1_2_and_back_has_no_l302_of_its_own_making(corpus_file):
    """1.2 holds a material once per mesh node that uses it; coming back each is named once."""
    sod = sodschema.parse(need(corpus_file).read())
    down, _ = convert_version(sod, "1.2", lossy=True)
    notes: list[str] = []
    back, _ = convert_version(down, sod.version, lossy=True, notes=notes)
    assert len(_l302(back)) <= len(_l302(sod))
    names = [m.name for m in down.lighting_materials]
    if len(set(names)) < len(names):
        assert notes and "defined again alike" in notes[0]
