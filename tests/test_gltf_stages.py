"""The glTF import's stages, each on its own: read the document, hierarchy, transforms,
meshes, materials, textures, animation, tables, finish, over one :class:`ImportState` whose
fields are all declared in one place (slots: no stage can add one of its own)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from gltf_doc import QUAD, TRIANGLE, Doc

import sodschema

gl = pytest.importorskip("pygltflib")

from sodschema.gltf import to_gltf  # noqa: E402
from sodschema.gltf.document import (ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, FLOAT, TRIANGLES,  # noqa: E402
                                     UNSIGNED_SHORT, Document, GltfImportError, glb, split_glb)
from sodschema.gltf.importer import (STAGES, animation, finish, hierarchy, materials, meshes,  # noqa: E402
                                     tables, textures, transforms)
from sodschema.gltf.importer.state import IDENTITY, ImportState  # noqa: E402

CRUISER = Path(__file__).resolve().parent.parent / "examples" / "cruiser.sod"


def _state(doc: Doc, **kw) -> ImportState:
    return ImportState(doc=Document(doc.gltf(), None), **kw)


def _through(st: ImportState, last) -> ImportState:
    """Run the stages up to and including ``last``."""
    for stage in STAGES:
        stage(st)
        if stage is last:
            break
    return st


def _scene() -> Doc:
    """A ship with a turned, scaled hull under a root, a mesh it shares with a second node,
    one material with an image, and an animation of the hull."""
    d = Doc()
    texture = d.image("plating")
    d.material("hull", pbrMetallicRoughness=gl.PbrMetallicRoughness(baseColorTexture=gl.TextureInfo(index=texture)))
    m = d.mesh({"positions": QUAD, "uv": QUAD[:, :2], "indices": [0, 1, 2, 0, 2, 3], "material": 0})
    root = d.node("ship", top=True)
    d.node("hull", parent=root, mesh=m, scale=[2.0, 2.0, 2.0], rotation=[0.0, 0.0, math.sin(0.25), math.cos(0.25)])
    d.node("copy", parent=root, mesh=m, translation=[5.0, 0.0, 0.0])
    d.node("hp01", parent=root)
    times = d.accessor(np.array([[0.0], [1.0]], "<f4"), "SCALAR")
    moves = d.accessor(np.array([[0, 0, 0], [0, 1, 0]], "<f4"), "VEC3")
    d.doc.animations = [gl.Animation(samplers=[gl.AnimationSampler(input=times, output=moves)],
                                     channels=[gl.AnimationChannel(sampler=0, target=gl.AnimationChannelTarget(
                                         node=1, path="translation"))])]
    return d


def test_the_state_declares_every_field_and_no_stage_adds_one():
    st = _through(_state(_scene()), STAGES[-1])
    assert not hasattr(st, "__dict__")  # slots: an attribute no field declares cannot be set
    with pytest.raises(AttributeError):
        st.made_up = 1  # type: ignore[attr-defined]
    filled = {f.name for f in dataclasses.fields(ImportState)
              if getattr(st, f.name) not in (None, [], {}, set(), "", False)}
    assert {"outs", "walk", "materials", "lighting_materials", "images", "channels", "sod"} <= filled


def test_reading_the_document_names_the_glTF_numbers_and_checks_as_it_reads():
    assert (ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, FLOAT, UNSIGNED_SHORT, TRIANGLES) == (34962, 34963, 5126, 5123, 4)
    d = _scene()
    doc = Document(d.glb(), None)
    positions = doc.accessor(0, "meshes[0].primitives[0].attributes.POSITION")
    assert positions.dtype == np.dtype("<f4") and np.array_equal(positions, QUAD)
    split = split_glb(glb(b'{"asset":{"version":"2.0"}}'))
    assert split == ({"asset": {"version": "2.0"}}, None)
    with pytest.raises(GltfImportError) as caught:
        Document(glb(b'{"asset":{"version":"1.0"}}'), None)
    assert caught.value.path == "asset.version"


def test_hierarchy_makes_one_node_per_glTF_node_with_name_role_and_parent():
    st = _state(_scene())
    hierarchy.read(st)
    assert st.walk == [0, 1, 2, 3] and st.contract is None
    assert [(o.node.name, o.node.parent) for o in st.outs] == [("ship", ""), ("hull", "ship"), ("copy", "ship"),
                                                               ("hp01", "ship")]
    assert [o.mesh_at for o in st.outs] == [None, 1, 2, None]
    assert st.outs[0].children == [1, 2, 3]
    assert all(o.node.mesh is None for o in st.outs)  # meshes are a later stage


def test_hierarchy_refuses_a_cycle():
    d = Doc()
    a = d.node("a", top=True)
    b = d.node("b", parent=a)
    d.doc.nodes[b].children = [a]
    with pytest.raises(GltfImportError, match="already has a parent|cycle"):
        hierarchy.read(_state(d))


def test_transforms_keep_the_rotation_and_carry_the_scale_down():
    st = _state(_scene())
    hierarchy.read(st)
    transforms.read(st)
    hull = st.outs[1]
    m = np.asarray(hull.node.local_transform, np.float64)
    assert np.allclose(m[:3] @ m[:3].T, np.eye(3), atol=1e-6)  # a rotation: the scale is not in it
    assert np.allclose(hull.carried, 2 * np.eye(3))
    assert st.outs[2].carried is IDENTITY and np.allclose(st.outs[2].node.local_transform[3], [-5, 0, 0])
    assert any("baked into the vertices" in n for n in st.notes)


def test_a_scale_carried_down_a_chain_is_noted_once_where_it_starts():
    d = Doc()
    m = d.mesh({"positions": QUAD, "uv": QUAD[:, :2], "indices": [0, 1, 2, 0, 2, 3]})
    top = d.node("rig", top=True, scale=[0.01, 0.01, 0.01])
    parent = top
    for k in range(5):  # joints below it, each turned a little but none scaled itself
        parent = d.node(f"joint{k}", parent=parent, rotation=[0.0, math.sin(0.1), 0.0, math.cos(0.1)])
    d.node("body", parent=parent, mesh=m)
    st = _state(d)
    hierarchy.read(st)
    transforms.read(st)
    assert all(np.allclose(o.carried, 0.01 * np.eye(3)) for o in st.outs[1:])  # carried to every node below
    baked = [n for n in st.notes if "baked into the vertices" in n]
    assert len(baked) == 1 and baked[0].startswith("nodes[0]"), st.notes


def test_meshes_bake_the_carried_scale_and_each_node_gets_its_own_copy():
    st = _through(_state(_scene()), meshes.read)
    hull, copy = st.outs[1].node.mesh, st.outs[2].node.mesh
    assert hull is not copy
    assert np.allclose(np.ptp(hull.vertices, axis=0)[:2].max(), 2 * np.ptp(copy.vertices, axis=0)[:2].max(), atol=1e-5)
    assert [len(g.faces) for g in hull.vertex_lighting_groups] == [2]
    assert hull.texture == "model_plating" and hull.vertex_lighting_groups[0].lighting_material == "hull"


def test_meshes_put_a_split_mesh_beside_its_node():
    d = Doc()
    d.material("a")
    d.material("b", alphaMode="BLEND")
    m = d.mesh({"positions": TRIANGLE, "material": 0}, {"positions": QUAD, "indices": [0, 1, 2], "material": 1})
    root = d.node("root", top=True)
    d.node("wing", parent=root, mesh=m)
    d.node("tail", parent=root)
    st = _through(_state(d), meshes.read)
    assert [o.node.name for o in st.outs] == ["root", "wing", "wing_1", "tail"]
    assert st.outs[0].children == [1, 2, 3]


def test_materials_make_the_lighting_materials_the_meshes_name():
    st = _through(_state(_scene()), materials.read)
    assert [m.name for m in st.lighting_materials] == ["hull"]
    # a texture of a file from another tool begins with the model's name ("model" where none is given)
    assert st.materials[0].texture == "model_plating" and st.materials[0].key == ("model_plating", "default", False)


def test_textures_read_the_bytes_of_the_images_named():
    st = _through(_state(_scene()), meshes.read)
    assert st.images == {}  # named by the meshes, read by the textures stage
    materials.read(st)
    textures.read(st)
    assert list(st.images) == ["model_plating"] and st.images["model_plating"].startswith(b"\x89PNG")


def test_animation_samples_a_node_animation_as_a_matrix_channel():
    st = _through(_state(_scene()), animation.read)
    assert [c.node for c in st.channels] == ["hull"]
    keys = st.channels[0].keys
    assert keys.shape == (1, 4, 3) and np.allclose(st.channels[0].period, 1.0)


def test_tables_order_the_nodes_and_put_several_top_nodes_under_a_root():
    d = Doc()
    d.node("a", top=True)
    d.node("b", top=True)
    st = _through(_state(d), tables.read)
    assert st.sod is not None and [n.name for n in st.sod.nodes] == ["root", "a", "b"]
    assert any("2 top nodes" in n for n in st.notes)


def test_finish_converts_to_the_version_asked_for():
    st = _through(_state(_scene(), asked_version="1.93"), STAGES[-1])
    result = finish.read(st)
    assert result.sod.version == "1.93" and result.contract is None
    assert sodschema.parse(sodschema.build(result.sod)) == result.sod


def test_our_export_comes_back_through_the_stages_exactly():
    sod = sodschema.load(CRUISER)
    data = to_gltf(sod, binary=True).files["model.glb"]
    st = ImportState(doc=Document(data, None))
    for stage in STAGES:
        stage(st)
    assert st.contract is not None
    assert sodschema.build(finish.read(st).sod) == CRUISER.read_bytes()
    assert st.notes == []


@pytest.mark.parametrize("name, generic", [("Material.001", True), ("Image_0", True), ("texture0", True),
                                           ("Material", True), ("12", True), ("defaultMaterial", True),
                                           ("hull_paint", False), ("Duck", False), ("Cube_BaseColor", False),
                                           ("team_hull", False)])
def test_names_tells_a_tool_given_name_from_an_authors(name, generic):
    from sodschema.gltf.importer.names import generic as is_generic

    assert is_generic(name) is generic
