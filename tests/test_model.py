"""The objects: made from scratch in a few lines, compared by value and bits, readable repr."""

from __future__ import annotations

import numpy as np

import sodschema
from sodschema import LightingMaterial, Mesh, Node, NodeType, Sod, VertexLightingGroup
from test_worked_example import worked_example


def test_from_scratch_in_a_few_lines():
    sod = Sod(nodes=[Node(name="root"), Node(node_type=NodeType.SPRITE, name="light", parent="root")])
    data = sodschema.build(sod)
    assert sodschema.parse(data) == sod
    assert data[:14] == b"Storm3D_SW" + bytes.fromhex("6666e63f")


def test_lists_become_arrays_of_the_format_types():
    mesh = Mesh(vertices=[[0, 0, 0]], texcoords=[], vertex_lighting_groups=[VertexLightingGroup(faces=[])])
    assert mesh.vertices.dtype == np.dtype("<f4") and mesh.vertices.shape == (1, 3)
    assert mesh.texcoords.shape == (0, 2)
    assert mesh.vertex_lighting_groups[0].faces.shape == (0, 3, 2)
    assert mesh.vertex_lighting_groups[0].faces.dtype == np.dtype("<u2")
    assert isinstance(LightingMaterial(name="m", specular_power=2).specular_power, np.float32)


def test_equality_is_by_value_and_bits():
    a, b = worked_example(), worked_example()
    assert a == b
    b.nodes[1].mesh.vertices[0, 0] = -0.0
    assert a != b  # -0.0 has other bits than 0.0
    a.nodes[1].mesh.vertices[0, 0] = np.nan
    b.nodes[1].mesh.vertices[0, 0] = np.nan
    assert a == b  # same NaN bits are equal
    assert a != "something else"


def test_nan_payloads_and_signalling_nans_survive():
    sod = worked_example()
    snan = np.frombuffer(bytes.fromhex("0100807f"), "<f4")[0]
    odd_nan = np.frombuffer(bytes.fromhex("efbeadff"), "<f4")[0]
    mesh = sod.nodes[1].mesh
    mesh.vertices.view("<u4")[1, 2] = 0x7F800001
    mesh.texcoords.view("<u4")[2, 0] = 0xFFADBEEF
    sod.lighting_materials[0].specular_power = snan
    sod.nodes[0].local_transform.view("<u4")[3, 1] = 0x7FC12345
    data = sodschema.build(sod)
    assert bytes.fromhex("0100807f") in data and bytes.fromhex("efbeadff") in data
    back = sodschema.parse(data)
    assert back.lighting_materials[0].specular_power.tobytes() == snan.tobytes()
    assert back.nodes[1].mesh.texcoords[2, 0].tobytes() == odd_nan.tobytes()
    assert sodschema.build(back) == data and back == sod


def test_names_with_any_byte_values_survive():
    sod = worked_example()
    sod.nodes[0].name = "r\x00o\xffot\x80"
    sod.nodes[1].parent = sod.nodes[0].name
    data = sodschema.build(sod)
    assert b"r\x00o\xffot\x80" in data
    assert sodschema.parse(data).nodes[0].name == "r\x00o\xffot\x80"


def test_unknown_enum_values_are_kept():
    sod = worked_example()
    sod.lighting_materials[0].lighting_model = 3  # seen in stock files, meaning unknown
    sod.nodes.append(Node(node_type=7, name="odd", parent="root"))
    back = sodschema.parse(sodschema.build(sod))
    assert back.lighting_materials[0].lighting_model == 3
    assert back.nodes[2].node_type == 7 and not isinstance(back.nodes[2].node_type, NodeType)


def test_repr_is_short_and_readable():
    sod = worked_example()
    sod.nodes.extend(Node(name=f"hp{i:02}", parent="root") for i in range(10))
    text = repr(sod)
    assert text.startswith("Sod(magic='Storm3D_SW', version='1.8'")
    assert "[<12 Node>]" in text and len(text) < 400
    assert "vertices=<float32 array 3x3>" in repr(worked_example().nodes[1].mesh)
    assert "legacy_table" not in text  # absent fields are left out
