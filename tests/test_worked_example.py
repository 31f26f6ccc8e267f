"""The worked example of the format reference (section 11), built from objects."""

from __future__ import annotations

import numpy as np

import sodschema
from sodschema import LightingMaterial, LightingModel, Mesh, Node, NodeType, Sod, Texture, VertexLightingGroup

# The reference's hex dump of section 11 (offset and hex columns; the text column left out).
REFERENCE_DUMP = """
    00000000: 53 74 6f 72 6d 33 44 5f 53 57 66 66 e6 3f 01 00
    00000010: 04 00 68 75 6c 6c cd cc 4c 3e cd cc 4c 3e cd cc
    00000020: 4c 3e cd cc 4c 3f cd cc 4c 3f cd cc 4c 3f 00 00
    00000030: 00 00 00 00 00 00 00 00 00 00 00 00 80 40 01 02
    00000040: 00 00 00 04 00 72 6f 6f 74 00 00 00 00 80 3f 00
    00000050: 00 00 00 00 00 00 00 00 00 00 00 00 00 80 3f 00
    00000060: 00 00 00 00 00 00 00 00 00 00 00 00 00 80 3f 00
    00000070: 00 00 00 00 00 00 00 00 00 00 00 01 00 03 00 74
    00000080: 72 69 04 00 72 6f 6f 74 00 00 80 3f 00 00 00 00
    00000090: 00 00 00 00 00 00 00 00 00 00 80 3f 00 00 00 00
    000000a0: 00 00 00 00 00 00 00 00 00 00 80 3f 00 00 00 00
    000000b0: 00 00 00 00 00 00 00 00 07 00 64 65 66 61 75 6c
    000000c0: 74 06 00 74 72 69 74 65 78 03 00 03 00 01 00 00
    000000d0: 00 00 00 00 00 00 00 00 00 00 00 00 00 20 41 00
    000000e0: 00 00 00 00 00 00 00 00 00 00 00 00 00 20 41 00
    000000f0: 00 00 00 00 00 00 00 00 00 00 00 00 00 80 3f 00
    00000100: 00 00 00 00 00 00 00 00 00 80 3f 01 00 04 00 68
    00000110: 75 6c 6c 00 00 00 00 01 00 01 00 02 00 02 00 00
    00000120: 00 00 00 00 00 00                              
"""


def from_dump(dump: str) -> bytes:
    return bytes.fromhex("".join(line.split(":", 1)[1] for line in dump.strip().splitlines()))


REFERENCE_18 = from_dump(REFERENCE_DUMP)


def worked_example(version: str = "1.8") -> Sod:
    mesh = Mesh(
        texture_material="default",
        texture="tritex",
        vertices=[[0, 0, 0], [10, 0, 0], [0, 10, 0]],
        texcoords=[[0, 0], [1, 0], [0, 1]],
        vertex_lighting_groups=[VertexLightingGroup(lighting_material="hull", faces=[[[0, 0], [1, 1], [2, 2]]])],
    )
    material = LightingMaterial(
        name="hull", ambient=[0.2] * 3, diffuse=[0.8] * 3, specular=[0, 0, 0],
        specular_power=4.0, lighting_model=LightingModel.LAMBERT,
    )
    if version == "1.93":
        material.extra = 0
        mesh.texture = None
        mesh.mesh_flags = 4
        mesh.textures = [Texture(name="tritex", flags=0)]
        mesh.assimilation_texture = ""
        mesh.texture_trailer = 0
    return Sod(
        version=version,
        lighting_materials=[material],
        nodes=[Node(name="root"), Node(node_type=NodeType.MESH, name="tri", parent="root", mesh=mesh)],
    )


def test_reference_dump_is_294_bytes():
    assert len(REFERENCE_18) == 294


def test_worked_example_builds_the_reference_bytes():
    sod = worked_example()
    assert sodschema.build(sod) == REFERENCE_18
    assert sodschema.sizeof(sod) == 294


def test_worked_example_parses_to_the_objects():
    sod = sodschema.parse(REFERENCE_18)
    assert sod == worked_example()
    tri = sod.nodes[1]
    assert tri.node_type is NodeType.MESH and tri.parent == "root"
    assert tri.mesh.vertices.dtype == np.dtype("<f4")
    np.testing.assert_array_equal(tri.mesh.vertex_lighting_groups[0].faces[0], [[0, 0], [1, 1], [2, 2]])


def test_worked_example_as_193_is_311_bytes_with_the_reference_mesh_prefix():
    data = sodschema.build(worked_example("1.93"))
    assert len(data) == 311
    assert data[10:14] == bytes.fromhex("3d0af73f")
    assert data[63] == 0  # the material's extra byte
    assert data[64:66] == b"\x02\x00"  # node count moved to offset 64
    prefix = bytes.fromhex(
        "07 00 64 65 66 61 75 6c 74 04 00 00 00 01 00 00 00 06 00 74 72 69 74 65 78"
        "00 00 00 00 00 00 00 00 03 00 03 00 01 00"
    )
    assert data[185 : 185 + len(prefix)] == prefix
    # from the counts on, the 1.93 file is the 1.8 file
    assert data[185 + len(prefix) - 6 :] == REFERENCE_18[201:]
