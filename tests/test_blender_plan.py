"""The Blender import's plan (``sodschema.blender.plan``), without Blender: what each node
becomes, where it goes, what it is animated by, its matrix in Blender's frame; and the shared
key and frame helpers. The Blender side (that the plan made into Blender data exports back
byte for byte) is ``tests/test_blender_addon.py``."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import corpus_files, need

import sodschema
from sodschema.blender.frame import blender_matrix, decompose, key_values, to_sod_matrix
from sodschema.blender.plan import DAMAGE, OTHER_LODS, SHOWN, plan_import
from sodschema.format.model import AnimationChannel, ChannelType, Mesh, Node, NodeType, Sod, VertexLightingGroup
from sodschema.semantics.scene import channel_targets, game_view, matrix34, overlay_meshes

BLENDER_FREE = ("sodschema.blender", "sodschema.blender.plan", "sodschema.blender.frame",
                "sodschema.blender.fingerprint", "sodschema.blender.exportstate", "sodschema.blender.exportchecks")
"""The add-on's modules that need no Blender: its face, the plan, the frame change, the fingerprints,
the export's shared state and its refusals."""


def test_the_blender_free_modules_import_where_blender_cannot():
    """In a fresh interpreter where importing ``bpy``, ``mathutils`` or ``bmesh`` fails (as on a
    machine without Blender, even where one is installed)."""
    guard = "import sys\nfor name in ('bpy', 'mathutils', 'bmesh', 'bpy_extras'):\n    sys.modules[name] = None\n"
    ok = subprocess.run([sys.executable, "-c", guard + "".join(f"import {m}\n" for m in BLENDER_FREE)],
                        capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    # the guard bites: the build, which makes Blender data, is what needs Blender
    build = subprocess.run([sys.executable, "-c", guard + "import sodschema.blender.importer\n"],
                           capture_output=True, text=True)
    assert build.returncode != 0 and "blender/importer.py" in build.stderr and "import of bpy halted" in build.stderr


@pytest.mark.parametrize("name", ["sodschema.blender.plan", "sodschema.blender.frame"])
def test_the_examples_of_the_blender_free_modules_run(name):
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted and result.failed == 0, result


def _mesh(faces, n=3, material="hull") -> Mesh:
    return Mesh(vertices=np.arange(n * 3, dtype="<f4").reshape(n, 3), texcoords=np.zeros((1, 2), "<f4"),
                vertex_lighting_groups=[VertexLightingGroup(lighting_material=material, faces=faces)])


def _ship() -> Sod:
    tri = [[[0, 0], [1, 0], [2, 0]]]
    nodes = [Node(name="ship"),
             Node(name="geometry", parent="ship"),
             Node(name="lod0", parent="geometry"), Node(name="small", parent="lod0", node_type=NodeType.MESH, mesh=_mesh(tri)),
             Node(name="lod1", parent="geometry"),
             Node(name="big", parent="lod1", node_type=NodeType.MESH, mesh=_mesh(tri + tri + [[[0, 0], [1, 0], [9, 0]]])),
             Node(name="damage", parent="ship"), Node(name="crew", parent="damage"),
             Node(name="plating", parent="damage", node_type=NodeType.MESH, mesh=_mesh(tri)),
             Node(name="below plating", parent="plating"),
             Node(name="hp01", parent="ship")]
    nan = np.eye(4, 3, dtype="<f4")
    nan[3, 0] = np.nan
    nodes[-1].local_transform = nan
    channels = [AnimationChannel(node="crew", channel_type=ChannelType.MATRIX, period=np.float32(2.0),
                                 keys=np.stack([np.eye(4, 3, dtype="<f4")] * 4)),
                AnimationChannel(node="crew", channel_type=ChannelType.SCALE, period=np.float32(0.0),
                                 keys=np.array([1.0, 2.0], "<f4")),
                AnimationChannel(node="hp01", channel_type=ChannelType.MATRIX, keys=np.zeros((0, 4, 3), "<f4")),
                AnimationChannel(node="nowhere", channel_type=ChannelType.MATRIX, keys=np.zeros((0, 4, 3), "<f4"))]
    return Sod(version="1.8", nodes=nodes, animation_channels=channels)


def test_each_node_is_one_object_in_its_collection():
    sod = _ship()
    plan = plan_import(sod, name="ship", fps=24.0)
    by = {o.name: o for o in plan.objects}
    assert [o.index for o in plan.objects] == list(range(len(sod.nodes)))
    assert [o.parent for o in plan.objects] == [None, 0, 1, 2, 1, 4, 0, 6, 6, 8, 0]
    # the game view: the level of detail with most triangles, no overlays; the rest hidden by why
    shown = set(game_view(sod))
    assert {o.index for o in plan.objects if o.collection == SHOWN} == shown
    assert by["small"].collection == OTHER_LODS and by["lod0"].collection == OTHER_LODS
    assert by["plating"].collection == DAMAGE and by["below plating"].collection == DAMAGE
    assert set(overlay_meshes(sod)) == {by["plating"].index}
    assert by["crew"].collection == SHOWN and by["crew"].role == "damage point" and by["crew"].empty_display == "CUBE"
    assert by["hp01"].empty_display == "SINGLE_ARROW" and by["hp01"].show_name
    assert by["big"].mesh is not None and by["ship"].mesh is None


def test_what_blender_cannot_hold_is_counted_in_notes():
    plan = plan_import(_ship(), name="ship")
    by = {o.name: o for o in plan.objects}
    assert not by["hp01"].matrix_exact and np.array_equal(by["hp01"].matrix, np.eye(4))
    assert all(o.matrix_exact for o in plan.objects if o.name != "hp01")
    big = plan.meshes[by["big"].mesh]
    assert big.skipped == 1 and len(big.totals) == 2 and len(big.corners) == 6
    assert any(n.startswith("1 node transform ") and "'hp01'" in n for n in plan.notes), plan.notes
    assert any(n.startswith("1 face indexing past") for n in plan.notes), plan.notes


def test_channels_go_to_the_node_each_animates_and_become_keyframes():
    sod = _ship()
    plan = plan_import(sod, name="ship", fps=24.0)
    targets = channel_targets(sod)
    for o in plan.objects:
        assert o.channels == [c for c, t in enumerate(targets) if t == o.index]
    crew = next(o for o in plan.objects if o.name == "crew")
    assert [c.data_path for c in crew.curves] == ["location", "rotation_quaternion", "scale", "scale"]
    assert np.array_equal(crew.curves[0].frames, 1 + np.arange(4) * 0.5 * 24)  # 4 keys over 2 s
    assert np.array_equal(crew.curves[3].frames, [1.0, 2.0])  # no period: a frame apart
    assert np.array_equal(crew.curves[3].values, [[1, 1, 1], [2, 2, 2]])
    hp = next(o for o in plan.objects if o.name == "hp01")
    assert hp.channels == [2] and hp.curves == []  # a channel with no keys: named, nothing keyed
    assert targets[3] is None


def test_materials_are_one_per_lighting_material_and_texture_and_images_are_found(tmp_path):
    (tmp_path / "HULL_TEX.TGA").write_bytes(b"")
    sod = _ship()
    sod.lighting_materials = [sodschema.LightingMaterial(name="hull", diffuse=np.array([2.0, 0.5, np.nan], "<f4"))]
    for node in sod.nodes:
        if node.mesh is not None:
            node.mesh.texture = "hull_tex" if node.name != "plating" else "other"
    plan = plan_import(sod, name="ship", textures=tmp_path)
    assert [(m.label, m.index, m.texture) for m in plan.materials] == [("hull", 0, "hull_tex"), ("hull other", 0, "other")]
    assert plan.materials[0].colour == [1.0, 0.5, 0.0, 1.0]
    assert plan.images == {"hull_tex": tmp_path / "HULL_TEX.TGA"}
    assert all(plan.meshes[o.mesh].materials in ([0], [1]) for o in plan.objects if o.mesh is not None)


def test_empties_are_sized_by_the_model():
    sod = _ship()
    plan = plan_import(sod, name="ship")
    assert plan.size == 6.0  # the vertices (0 1 2), (3 4 5), (6 7 8) span 6 on every axis
    hp = next(o for o in plan.objects if o.name == "hp01")
    assert hp.empty_size == pytest.approx(plan.size * 0.03)
    empty = plan_import(Sod(version="1.8", nodes=[Node(name="alone")]), name="x")
    assert empty.size == 1.0


def test_a_key_decomposes_as_blender_keys_it_and_composes_back():
    rng = np.random.default_rng(7)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        w, x, y, z = q
        r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        scale = rng.uniform(0.1, 3.0, 3) * (-1 if rng.random() < 0.3 else 1)
        m = np.eye(4)
        m[:3, :3] = r * scale
        m[:3, 3] = rng.normal(size=3)
        location, rotation, size = decompose(m)
        assert rotation[0] >= 0 and np.isclose(np.linalg.norm(rotation), 1.0)
        w, x, y, z = rotation
        back = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]) * size
        assert np.allclose(back, m[:3, :3], atol=1e-12) and np.allclose(location, m[:3, 3])
    assert key_values(np.zeros((4, 3), "<f4")).tolist() == [0.0] * 3 + [1.0, 0.0, 0.0, 0.0] + [0.0] * 3


FILES = corpus_files(supported=None)


@pytest.mark.parametrize("corpus_file", FILES)
def test_the_plan_of_every_corpus_file_holds_its_nodes_exactly(corpus_file):
    """Every node an object, its parent the tree's, its matrix the file's values exactly through
    the frame change (where Blender can show it), every channel with a target on its object,
    every shown node the game view's."""
    f = need(corpus_file)
    sod = sodschema.load(f.path)
    plan = plan_import(sod, name=f.name)
    tree = {t.index: t for root in sod.tree() for _, t in root.walk()}
    assert len(plan.objects) == len(sod.nodes)
    shown = set(game_view(sod))
    for o, node in zip(plan.objects, sod.nodes):
        t = tree[o.index]
        assert o.parent == (t.parent.index if t.parent is not None else None)
        assert (o.collection == SHOWN) == (o.index in shown)
        if o.matrix_exact:
            rows = to_sod_matrix(o.matrix).astype("<f4")  # by value: the frame's sums make -0.0 0.0
            assert np.array_equal(rows, matrix34(node.local_transform)), node.name
    targets = channel_targets(sod)
    assert sorted(c for o in plan.objects for c in o.channels) == [c for c, t in enumerate(targets) if t is not None]
    for o in plan.objects:  # the first matrix channel with keys: its keys, recomposed, are the channel's
        first = next((sod.animation_channels[c] for c in o.channels
                      if int(sod.animation_channels[c].channel_type) == ChannelType.MATRIX
                      and len(sod.animation_channels[c].keys)), None)
        if first is None:
            continue
        location, rotation, scale = o.curves[:3]
        assert [location.data_path, rotation.data_path, scale.data_path] == ["location", "rotation_quaternion", "scale"]
        assert len(location.frames) == len(first.keys)
        for k, key in enumerate(np.asarray(first.keys)):
            want = blender_matrix(key)
            assert np.allclose(_compose(location.values[k], rotation.values[k], scale.values[k]), want,
                               atol=1e-5 * max(1.0, float(np.abs(want).max()))), (o.name, k)


def _compose(location, rotation, scale) -> np.ndarray:
    w, x, y, z = np.asarray(rotation, dtype=np.float64) / np.linalg.norm(rotation)
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m = np.eye(4)
    m[:3, :3] = r * np.asarray(scale, dtype=np.float64)
    m[:3, 3] = location
    return m
