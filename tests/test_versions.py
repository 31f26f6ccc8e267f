"""The version table, and files of every supported version built from objects."""

from __future__ import annotations


import numpy as np
import pytest

import sodschema
from sodschema import (
    AnimationChannel, AnimationReference, ChannelType, LegacyEntry, LightingMaterial, Mesh, Node,
    NodeType, Polygon, Sod, Texture, VertexLightingGroup,
)
from sodschema.format.versions import SUPPORTED, VERSIONS, only, since, until, version_named, version_of_bits


def test_versions_are_decided_by_exact_bits():
    assert version_named("1.8").raw == bytes.fromhex("6666e63f")
    assert version_named("1.93").raw == bytes.fromhex("3d0af73f")
    assert version_named("1.6").raw == bytes.fromhex("cdcccc3f")
    assert version_of_bits(0x3FE66666).name == "1.8"
    assert version_of_bits(0x3FE66667) is None  # the next float up is not 1.8
    # widened float32(1.8) is below 1.8: comparing widened floats would misjudge it
    assert version_named("1.8").value < 1.8 and version_named("1.6").value > 1.6


def test_table_is_in_float_order_and_marks_unverified_versions():
    values = [v.value for v in VERSIONS]
    assert values == sorted(values)
    unverified = {v.name for v in VERSIONS if v.supported and not v.verified}
    assert unverified == {"1.9", "1.91", "1.92"}
    assert SUPPORTED == ("1.0", "1.2", "1.4", "1.5", "1.6", "1.7", "1.8", "1.9", "1.91", "1.92", "1.93")
    # 1.2 is read from real files; 1.0 from one real file, and the table says so
    assert version_named("1.2").verified and version_named("1.0").verified
    assert "single" in version_named("1.0").note and "unknown" in version_named("1.0").note


def test_version_sets_describe_themselves():
    assert since("1.9").describe() == "1.9 and later"
    assert until("1.6").describe() == "1.0 to 1.6"
    assert since("1.4").describe() == "1.4 and later" and until("1.2").describe() == "1.0 to 1.2"
    assert only("1.0", "1.4").describe() == "1.0, 1.4"
    assert since("1.93").describe() == "1.93"
    assert "1.7" in since("1.7").names and "1.6" not in since("1.7").names


def full_model(version: str) -> Sod:
    """A model using every field that ``version`` has, with distinctive values."""
    has = lambda name: version in since(name).names  # noqa: E731
    polygons = not has("1.4")  # 1.0 and 1.2 store polygons, one lighting material per mesh
    mesh = Mesh(
        name="body" if version == "1.0" else None,
        texture_material="alpha" if has("1.7") else None,
        texture=None if has("1.93") else "skin",
        lighting_material="mat" if version == "1.2" else None,
        mesh_flags=6 if has("1.93") else None,
        textures=[Texture(name="skin"), Texture(name="skin_bump", flags=0x200)] if has("1.93") else None,
        assimilation_texture="skin_B" if has("1.92") else None,
        texture_trailer=7 if has("1.91") else None,
        vertices=np.arange(12, dtype="<f4").reshape(4, 3),
        texcoords=np.arange(8, dtype="<f4").reshape(4, 2) / 8,
        polygons=[Polygon(corners=[[0, 0], [1, 1], [2, 2], [3, 3]]), Polygon(corners=[[0, 0], [2, 2], [3, 3]])]
        if polygons else None,
        vertex_lighting_groups=None if polygons else [
            VertexLightingGroup(lighting_material="mat", faces=[[[0, 0], [1, 1], [2, 2]], [[0, 0], [2, 2], [3, 3]]]),
            VertexLightingGroup(lighting_material="", faces=[]),
        ],
        cull_type=None if polygons else 1,
        end_indices=None if polygons else [3, 1],
    )
    oldest = version == "1.0"
    return Sod(
        magic="StarTrekDB" if version in until("1.5").names else "Storm3D_SW",
        version=version,
        legacy_table=[LegacyEntry(first="tex", second="", data=bytes(range(7)))] if version in until("1.6").names else None,
        lighting_materials=[LightingMaterial(name="mat", specular_power=3.5, extra=1 if has("1.9") else None)],
        meshes=[mesh] if oldest else None,
        nodes=[
            Node(name="root", mesh_name="" if oldest else None),
            Node(node_type=NodeType.NULL if oldest else NodeType.MESH, name="m_body", parent="root",
                 mesh=None if oldest else mesh, mesh_name="body" if oldest else None),
            Node(node_type=NodeType.SPRITE, name="light", parent="root"),
            Node(node_type=NodeType.EMITTER, name="e_smoke", parent="root", emitter="smoke"),
            Node(node_type=NodeType.LOD_CONTROL, name="lods", parent="root"),
        ],
        animation_channels=None if polygons else [
            AnimationChannel(node="m_body", period=2.0, keys=np.zeros((3, 4, 3), "<f4")),
            AnimationChannel(node="m_body", period=2.0, channel_type=ChannelType.SCALE, keys=[1.0, 2.0]),
        ],
        animation_references=(
            [AnimationReference(node="m_body", anim="shield", playback_offset=0.5 if has("1.8") else None)]
            if has("1.6") else None
        ),
    )


@pytest.mark.parametrize("version", SUPPORTED)
def test_every_version_round_trips_from_objects(version):
    sod = full_model(version)
    data = sodschema.build(sod)
    assert data[10:14] == version_named(version).raw
    assert sodschema.sizeof(sod) == len(data)
    back = sodschema.parse(data)
    assert back == sod
    assert sodschema.build(back) == data


def test_versions_differ_exactly_where_the_reference_says():
    size = {v: len(sodschema.build(full_model(v))) for v in SUPPORTED}
    legacy = 2 + (2 + 3) + 2 + 7
    assert size["1.6"] - size["1.7"] == legacy - (2 + len("alpha"))  # 1.7: no legacy table, texture_material
    assert size["1.8"] - size["1.7"] == 4  # playback offset
    assert size["1.9"] - size["1.8"] == 1  # material extra byte
    assert size["1.91"] - size["1.9"] == 2  # UINT16 after the texture
    assert size["1.92"] - size["1.91"] == 2 + len("skin_B")  # assimilation texture
    # 1.93: flags + count + two (name, flags) entries instead of one texture identifier
    assert size["1.93"] - size["1.92"] == 4 + 4 + (2 + 4 + 4) + (2 + 9 + 4) - (2 + 4)
    # 1.4/1.5 have no animation references at all
    assert size["1.6"] - size["1.5"] == 2 + 1 + (2 + 6) + (2 + 6)
