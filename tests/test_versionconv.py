"""Version conversion: every real file to every version, losses listed, defaults documented."""

from __future__ import annotations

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
from sodschema.primitives import Guard, Record
from sodschema.walk import unwrap
from sodschema.schema import SOD
from sodschema.versionconv import DEFAULTS, TEXTURE_LISTS, _default, convert_version
from sodschema.versions import SUPPORTED, VersionSet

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
    assert untextured.nodes[1].mesh.textures == []
    back, _ = convert_version(untextured, "1.8")
    assert back.nodes[1].mesh.texture == ""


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
                    _default(sc, sc.name)  # raises TypeError when no default is known
            walk(sc)

    walk(SOD)
    # a mesh's name (1.0) is its node's, a node's mesh the one it names (else an empty one)
    assert {"texture_material", "extra", "playback_offset", "legacy_table", "textures", "mesh_flags",
            "polygons", "lighting_material", "meshes", "mesh_name", "name", "mesh"} <= set(seen)


# --------------------------------------------------------------------------------------------
# generated files


from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from sodschema.strategies import sods  # noqa: E402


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
