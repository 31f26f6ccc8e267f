"""The objects: made from scratch in a few lines, compared by value and bits, readable repr."""

from __future__ import annotations

import numpy as np

import sodschema
from sodschema import LightingMaterial, Mesh, Node, NodeType, Polygon, Sod, Texture, VertexLightingGroup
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


# --------------------------------------------------------------------------------------------
# the model read from the schema: coercion, field order, defaults per version


def test_a_file_of_every_version_is_made_from_scratch_without_version_fields():
    from sodschema.format.versions import SUPPORTED

    for version in SUPPORTED:
        bare = Sod(version=version, lighting_materials=[LightingMaterial(name="m")], nodes=[Node(name="root")])
        assert sodschema.parse(sodschema.build(bare)) == bare, version
        polygons = version in ("1.0", "1.2")  # the oldest meshes hold polygons
        mesh = Mesh(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0]], texcoords=[[0, 0], [1, 0], [0, 1]])
        if polygons:
            mesh.polygons = [Polygon(corners=[[0, 0], [1, 1], [2, 2]])]
        else:
            mesh.vertex_lighting_groups = [VertexLightingGroup(lighting_material="m", faces=[[[0, 0], [1, 1], [2, 2]]])]
        if version == "1.0":  # a list of meshes that nodes name
            mesh.name = "hull"
            sod = Sod(version=version, lighting_materials=[LightingMaterial(name="m")], meshes=[mesh], nodes=[
                Node(name="root"), Node(name="hull", parent="root", mesh_name="hull")])
        else:
            sod = Sod(version=version, lighting_materials=[LightingMaterial(name="m")], nodes=[
                Node(name="root"), Node(node_type=NodeType.MESH, name="hull", parent="root", mesh=mesh)])
        data = sodschema.build(sod)
        assert sodschema.parse(data) == sod, version
        assert sodschema.sizeof(sod) == len(data)
        assert sod.magic == (sodschema.format.versions.version_named(version).magic or b"Storm3D_SW").decode()


def test_defaults_are_the_schemas_and_fit_the_version():
    old, new = Sod(version="1.4"), Sod(version="1.93", lighting_materials=[LightingMaterial(name="m")],
                                        nodes=[Node(node_type=NodeType.MESH, name="x", mesh=Mesh())])
    assert old.legacy_table == [] and old.animation_references is None and old.magic == "StarTrekDB"
    mesh = new.nodes[0].mesh
    assert (mesh.texture, mesh.textures, mesh.mesh_flags, mesh.assimilation_texture, mesh.texture_trailer) == (
        None, [Texture(name="", flags=0)], 0, "", 0)  # untextured at 1.93: one entry, a null name
    other = Sod(version="1.93", nodes=[Node(node_type=NodeType.MESH, name="y", mesh=Mesh())]).nodes[0].mesh
    assert other.textures == mesh.textures and other.textures[0] is not mesh.textures[0]  # fresh records
    assert new.lighting_materials[0].extra == 0
    alone = Mesh()  # a record on its own has the reference version's defaults
    assert alone.texture_material == "default" and alone.texture == "" and alone.mesh_flags is None
    assert Mesh().vertices is not Mesh().vertices  # fresh arrays each time


def test_assignment_coerces_as_the_constructor_does():
    material = LightingMaterial(name="m")
    material.diffuse = [0.5, 0.5, 0.5]
    assert material.diffuse.dtype == np.dtype("<f4")
    material.ambient = np.array([0.25, 0.5, 1.0])  # float64: one COLOUR is a value, like a float
    assert material.ambient.dtype == np.dtype("<f4")
    material.specular_power = 2
    assert isinstance(material.specular_power, np.float32)
    node = Node(name="n")
    node.local_transform = np.eye(4, 3)
    mesh = Mesh()
    mesh.vertices = [[1, 2, 3]]
    mesh.end_indices = [0]
    channel = sodschema.AnimationChannel(node="n", channel_type=sodschema.ChannelType.SCALE, keys=[1, 2])
    assert channel.keys.dtype == np.dtype("<f4") and channel.keys.shape == (2,)
    channel.keys = [3, 4, 5]
    assert channel.keys.shape == (3,)
    sod = Sod(lighting_materials=[material], nodes=[node], animation_channels=[channel])
    assert sodschema.parse(sodschema.build(sod)) == sod
    mesh.vertices = mesh.vertices.astype(np.float64)  # bulk data is the caller's: checked at build
    assert mesh.vertices.dtype == np.float64
    material.diffuse = "not a colour"  # kept, and refused by build with its path
    try:
        sodschema.build(sod)
    except sodschema.SodBuildError as exc:
        assert exc.path == "lighting_materials[0].diffuse"
    else:
        raise AssertionError("built a colour of text")


def test_model_fields_are_the_schemas_in_order():
    import dataclasses

    from construct import Struct

    from sodschema.format.records import Record
    from sodschema.format.schema import SOD

    records, stack = [], [SOD]
    while stack:
        con = stack.pop()
        if isinstance(con, Record):
            records.append(con)
        stack.extend(getattr(con, "subcons", []) or [])
        if getattr(con, "subcon", None) is not None:
            stack.append(con.subcon)
        cases = getattr(con, "cases", {})
        stack.extend(cases.values() if isinstance(cases, dict) else (alt for _, alt in cases))  # a Switch, a ByVersion
        stack.extend([con.default] if isinstance(cases, tuple) else [])
    assert len({r.cls for r in records}) == 10
    for record in records:
        assert [f.name for f in dataclasses.fields(record.cls)] == record.fields

    @dataclasses.dataclass
    class Swapped:
        second: int
        first: int

    from construct import Int8ul
    try:
        Record(Swapped, Struct("first" / Int8ul, "second" / Int8ul))
    except TypeError as exc:
        assert "order" in str(exc)
    else:
        raise AssertionError("a record whose fields are out of order was accepted")
