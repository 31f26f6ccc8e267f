"""The game's view of a model: which level of detail (by content), which overlays."""

from __future__ import annotations

import numpy as np
import pytest

import sodschema
from sodschema import Mesh, Node, NodeType, Sod, VertexLightingGroup
from sodschema.semantics.scene import (channel_targets, drops_nothing, game_view, group_triangles, is_overlay, lod_levels,
                                       mesh_groups, most_detailed, node_mesh, overlay_meshes, triangle_count,
                                       triangles_of_groups)

from conftest import corpus_files, need


def _mesh(name: str, parent: str, triangles: int) -> Node:
    faces = [[[0, 0], [1, 0], [2, 0]]] * triangles
    return Node(node_type=NodeType.MESH, name=name, parent=parent, mesh=Mesh(
        vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0]], texcoords=[[0, 0]],
        vertex_lighting_groups=[VertexLightingGroup(lighting_material="m", faces=faces)]))


def _ship() -> Sod:
    """Levels numbered as in the stock files: the highest is not always the most detailed,
    lod0 never is; a Borg plate and its glow below damage."""
    return Sod(nodes=[
        Node(name="root"), Node(name="damage", parent="root"), Node(name="borg", parent="damage"),
        _mesh("Borgbig", "borg", 16), _mesh("Borgbigglow", "Borgbig", 4),
        Node(name="geometry", parent="root"),
        Node(name="lod1", parent="geometry"), _mesh("ship_3", "lod1", 240),
        Node(name="lod2", parent="geometry"), _mesh("ship_1", "lod2", 1250),
        Node(name="lod0", parent="geometry"), _mesh("ship_2", "lod0", 136),
        Node(name="hardpoints", parent="root"), Node(name="hp01", parent="hardpoints"),
    ])


def _meshes(sod: Sod, kept: list[int]) -> list[str]:
    return [sod.nodes[i].name for i in kept if sod.nodes[i].mesh is not None]


def test_the_default_view_is_the_level_with_most_triangles_and_no_overlays():
    sod = _ship()
    assert _meshes(sod, game_view(sod)) == ["ship_1"]
    assert most_detailed(sod) == game_view(sod)
    kept = game_view(sod)
    assert {sod.nodes[i].name for i in kept} >= {"root", "damage", "borg", "hardpoints", "hp01", "lod2"}


def test_lod_by_number_all_and_overlays():
    sod = _ship()
    assert _meshes(sod, game_view(sod, lod=0)) == ["ship_2"]
    assert _meshes(sod, game_view(sod, lod=1)) == ["ship_3"]
    assert _meshes(sod, game_view(sod, lod=7)) == ["ship_1"]  # no lod7: the best
    assert _meshes(sod, game_view(sod, lod="all")) == ["ship_3", "ship_1", "ship_2"]
    assert _meshes(sod, game_view(sod, overlays=True)) == ["Borgbig", "Borgbigglow", "ship_1"]
    assert _meshes(sod, game_view(sod, lod="all", overlays=True)) == [n.name for n in sod.nodes if n.mesh]


def test_overlay_is_a_mesh_below_damage():
    roots = _ship().tree()
    by_name = {t.node.name: t for root in roots for _, t in root.walk()}
    assert is_overlay(by_name["Borgbig"]) and is_overlay(by_name["Borgbigglow"])
    assert not is_overlay(by_name["ship_1"]) and not is_overlay(by_name["borg"])


def test_the_overlays_are_one_list_the_view_leaves_out():
    sod = _ship()
    overlays = overlay_meshes(sod)
    assert [sod.nodes[i].name for i in overlays] == ["Borgbig", "Borgbigglow"]
    roots = sod.tree()
    assert overlays == sorted(t.index for root in roots for _, t in root.walk() if is_overlay(t))
    assert not set(overlays) & set(game_view(sod, lod="all")) and set(overlays) <= set(game_view(sod, overlays=True))


def test_a_channel_animates_the_first_node_of_its_name():
    from sodschema import AnimationChannel, ChannelType

    sod = _ship()
    sod.nodes.append(Node(name="hp01", parent="root"))  # a second hp01: the first is animated
    sod.animation_channels = [AnimationChannel(node=name, channel_type=ChannelType.MATRIX)
                              for name in ("hp01", "nowhere", "lod2")]
    first = [n.name for n in sod.nodes].index("hp01")
    assert channel_targets(sod) == [first, None, [n.name for n in sod.nodes].index("lod2")]
    sod.animation_channels = None
    assert channel_targets(sod) == []


def test_a_lod_control_node_keeps_its_child_with_most_triangles():
    sod = Sod(nodes=[Node(name="root"), Node(node_type=NodeType.LOD_CONTROL, name="ctl", parent="root"),
                     _mesh("far", "ctl", 3), _mesh("near", "ctl", 30)])
    assert _meshes(sod, game_view(sod)) == ["near"]
    assert _meshes(sod, game_view(sod, lod=0)) == ["far"]


def test_the_levels_a_view_can_choose_are_those_of_every_group():
    assert lod_levels(_ship()) == [0, 1, 2]
    control = Sod(nodes=[Node(name="root"), Node(node_type=NodeType.LOD_CONTROL, name="ctl", parent="root"),
                         _mesh("far", "ctl", 3), _mesh("near", "ctl", 30), Node(name="lod_5", parent="root")])
    assert lod_levels(control) == [0, 1, 5]  # a LOD-control node's children in order; lod_5 below the root
    assert lod_levels(Sod(nodes=[Node(name="root"), _mesh("hull", "root", 1)])) == []


def test_a_deep_chain_below_damage_costs_linear_time():
    nodes = [Node(name="root"), Node(name="damage", parent="root")]
    nodes += [Node(name=f"n{i}", parent="damage" if i == 0 else f"n{i - 1}") for i in range(20000)]
    nodes.append(_mesh("deep", "n19999", 1))
    sod = Sod(nodes=nodes)
    assert "deep" not in _meshes(sod, game_view(sod))
    assert "deep" in _meshes(sod, game_view(sod, overlays=True))


STOCK = [p for p in corpus_files() if p.values[0] is None or "/" in p.values[0].name
         and p.values[0].name.startswith("armada1/")]


@pytest.mark.parametrize("corpus_file", STOCK)
def test_in_stock_files_the_best_level_holds_the_most_triangles(corpus_file):
    """What the issue found: where a stock file has several levels, the default view draws the
    one with the most triangles, and never a mesh below damage."""
    sod = sodschema.load(need(corpus_file).path)
    shown = game_view(sod)
    every = game_view(sod, lod="all", overlays=True)
    assert set(shown) <= set(every) and len(every) == len(sod.nodes)  # all, with overlays: every node
    triangles = {i: triangle_count(mesh) for i in every if (mesh := node_mesh(sod, sod.nodes[i])) is not None}
    roots = sod.tree()
    for root in roots:
        for _, t in root.walk():
            levels = [c for c in t.children if c.node.node_type == NodeType.NULL
                      and c.node.name.lower().startswith("lod") and c.node.name[3:].isdigit()]
            if len(levels) < 2:
                continue
            counts = {c.index: sum(triangles.get(n.index, 0) for _, n in c.walk()) for c in levels}
            kept = [c.index for c in levels if c.index in shown]
            if max(counts.values()):
                assert len(kept) == 1 and counts[kept[0]] == max(counts.values())
    assert not any(is_overlay(t) for root in roots for _, t in root.walk() if t.index in shown)


def test_drops_nothing_reads_the_fourth_column_by_value_or_by_bits():
    identity = np.eye(4, dtype="<f4")
    assert drops_nothing(np.zeros((4, 3), "<f4"))  # a MATRIX34 has no fourth column to drop
    assert drops_nothing(identity) and drops_nothing(identity, bits=True)
    negative_zero = identity.copy()
    negative_zero[0, 3] = -0.0
    assert drops_nothing(negative_zero)  # the same value ...
    assert not drops_nothing(negative_zero, bits=True)  # ... but not the same bits
    projective = identity.copy()
    projective[2, 3] = 0.5
    assert not drops_nothing(projective) and not drops_nothing(projective, bits=True)
    assert not drops_nothing(identity * np.float32(2))  # (0, 0, 0, 2)


_TRIANGLE_ARRAYS = ("positions", "texcoords", "indices", "source_vertices", "source_texcoords")


def _same_triangles(batched, single) -> None:
    for name in _TRIANGLE_ARRAYS:
        a, b = getattr(batched, name), getattr(single, name)
        assert (a is None) == (b is None), name
        if a is not None:
            assert (a.dtype, a.shape, a.tobytes()) == (b.dtype, b.shape, b.tobytes()), name
    assert (batched.skipped, batched.sanitised) == (single.skipped, single.sanitised)


def _groups_of(sod: Sod) -> list:
    meshes = {id(m): m for m in [node_mesh(sod, n) for n in sod.nodes] + list(sod.meshes or []) if m is not None}
    return [(mesh, group) for mesh in meshes.values() for group in mesh_groups(mesh)]


def test_the_triangles_of_all_groups_at_once_are_those_of_each_group():
    """Groups that share a mesh, groups without texture coordinates, empty ones, and groups
    the single path must mend (an index out of range, a non-finite vertex or texcoord)."""
    rng = np.random.default_rng(28)
    items, mended = [], 0
    for trial in range(200):
        vertices, texcoords = int(rng.integers(0, 10)), int(rng.choice([0, int(rng.integers(1, 10))]))
        mesh = Mesh(vertices=rng.normal(size=(vertices, 3)).astype("<f4"),
                    texcoords=rng.normal(size=(texcoords, 2)).astype("<f4"))
        if vertices and trial % 7 == 0:
            mesh.vertices[rng.integers(vertices), 1] = np.nan
        if texcoords and trial % 5 == 0:
            mesh.texcoords[rng.integers(texcoords), 0] = np.inf
        for _ in range(int(rng.integers(1, 4))):
            top = max(vertices, texcoords, 1) + (2 if trial % 3 == 0 else 0)
            faces = rng.integers(0, top, size=(int(rng.integers(0, 8)), 3, 2)).astype("<u2")
            items.append((mesh, VertexLightingGroup(lighting_material="m", faces=faces)))
    batched = triangles_of_groups(items)
    assert len(batched) == len(items)
    for got, (mesh, group) in zip(batched, items):
        single = group_triangles(mesh, group)
        _same_triangles(got, single)
        mended += bool(single.skipped or single.sanitised)
    assert 0 < mended < len(items)  # both paths taken


@pytest.mark.parametrize("corpus_file", corpus_files())
def test_the_triangles_of_a_files_groups_at_once_are_those_of_each_group(corpus_file):
    sod = sodschema.load(need(corpus_file).path)
    items = _groups_of(sod)
    for got, (mesh, group) in zip(triangles_of_groups(items), items, strict=True):
        _same_triangles(got, group_triangles(mesh, group))
