"""``sod ready`` and :mod:`sodschema.ready`: a detailed model made game-ready.

Over every model of ``$SOD_CORPUS/gltf`` and a generated 184,000-triangle ship (a bumpy torus,
two materials, one texture with a UV seam): budgets held per level, levels nested and named
as stock files, texture sizes and distant copies as the stock folder holds them, and
``sod check`` with the stock textures finding no error in the mod folder.
"""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import corpus_root, missing_tool
from glb import join

import sodschema
import sodschema.gltf
from sodschema.base.errors import SodError
from sodschema.cli import main
from sodschema.format.model import NodeType
from sodschema.game.tga import read_header
from sodschema.ready import fitting as fitting_module
from sodschema.ready import levels as levels_module
from sodschema.ready.levels import level_targets, make_levels, parts_of, shares
from sodschema.ready.pictures import distant_copies, game_size, tga_bytes
from sodschema.ready.pipeline import GAMES, check_folder, make_ready
from sodschema.ready.quality import TriangleIndex, closest_distances, nearest_vertices, surface_error, world_triangles
from sodschema.semantics.scene import game_view, lod_levels, node_mesh, texture_names, triangle_count

FOOTER = b"TRUEVISION-XFILE.\x00"


def _corpus() -> Path:
    root = corpus_root()
    if root is None:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    if not (root / "gltf").is_dir():
        pytest.fail(f"SOD_CORPUS={root} has no gltf folder")
    return root


def _shared_models() -> list:
    root = corpus_root()
    if root is None:
        return [pytest.param(None, marks=pytest.mark.skip(reason="SOD_CORPUS is not set: real-file tests skipped"),
                             id="no-corpus")]
    found = sorted(p.relative_to(root / "gltf").as_posix() for p in (root / "gltf").rglob("*")
                   if p.suffix.lower() in (".gltf", ".glb"))
    return [pytest.param(name, id=name) for name in found] or [pytest.param(None, id="gltf-missing")]


def _stock_textures(root: Path) -> Path:
    folder = root / "textures" / "armada1"
    if not folder.is_dir():
        pytest.fail(f"SOD_CORPUS={root} has no textures/armada1")
    return folder


def _level_triangles(sod, number: int) -> int:
    return sum(triangle_count(node_mesh(sod, sod.nodes[i])) for i in game_view(sod, lod=number)
               if sod.nodes[i].node_type == NodeType.MESH)


def _errors(found: dict) -> list[str]:
    return [f"{name}: {f.code} {f.path}: {f.message}" for name, findings in found.items()
            for f in findings if f.severity == "error"]


def _assert_textures(folder: Path, limit: int) -> None:
    """Every NAME.tga of the mod a power of two at most ``limit``, 24-bit or 32-bit with alpha
    bits, and its copies NAME.1 ... each half the one before down to 16, same depth, footer."""
    for base in folder.glob("*.tga"):
        header = read_header(base.read_bytes()[:18])
        assert not isinstance(header, str)
        for side in (header.width, header.height):
            assert side <= limit and side & (side - 1) == 0, (base.name, header.width, header.height)
        assert (header.pixel_depth, header.image_type) in ((24, 2), (32, 2))
        size, level = (header.width, header.height), 1
        while min(size) // 2 >= 16 and level <= 4:
            copy = folder / f"{base.stem}.{level}"
            data = copy.read_bytes()
            there = read_header(data[:18])
            assert not isinstance(there, str)
            size = (size[0] // 2, size[1] // 2)
            assert (there.width, there.height) == size and there.pixel_depth == header.pixel_depth
            assert data.endswith(FOOTER)
            level += 1
        assert not (folder / f"{base.stem}.{level}").exists()


# --------------------------------------------------------------------------------------------
# every shared glTF model


@pytest.mark.parametrize("game", sorted(GAMES))
@pytest.mark.parametrize("name", _shared_models())
def test_every_shared_model_becomes_a_mod_folder_the_check_finds_no_error_in(name, game, tmp_path):
    root = _corpus()
    if name is None:
        pytest.fail(f"SOD_CORPUS={root}: no glTF models in gltf/")
    rules = GAMES[game]
    ready = make_ready(root / "gltf" / name, tmp_path / "mod", game=game)
    assert ready.sod_path == tmp_path / "mod" / "SOD" / f"{ready.name}.sod"
    back = sodschema.load(ready.sod_path)
    assert back.version == rules.version
    numbers = lod_levels(back)
    source_triangles = sum(p.triangles for p in levels_module.parts_of(sodschema.gltf.load_gltf(root / "gltf" / name).sod))
    if source_triangles <= rules.triangles:
        assert numbers == [] and ready.levels.summary[0].endswith("left alone")
    elif rules.levels == 1:
        assert numbers == []
        assert _level_triangles(back, 0) <= rules.triangles
    else:
        assert numbers == list(range(rules.levels))
        geometry = [n for n in back.nodes if n.name == "geometry"]
        assert len(geometry) == 1 and geometry[0].parent == back.nodes[0].name
        lods = [n for n in back.nodes if n.parent == "geometry"]
        assert [n.name for n in lods] == [f"lod{k}" for k in range(rules.levels)]
        counts = [_level_triangles(back, k) for k in range(rules.levels)]
        assert counts[-1] <= rules.triangles  # the most detailed, the highest number, within the budget
        assert counts == sorted(counts) and counts[0] < counts[-1]
        for level in ready.levels.levels:
            assert _level_triangles(back, level.number) == level.triangles
    _assert_textures(tmp_path / "mod" / "Textures" / "RGB", rules.texture_size)
    for node in back.nodes:
        for _, texture in texture_names(node.mesh) if node.mesh is not None else []:
            assert (tmp_path / "mod" / "Textures" / "RGB" / f"{texture}.tga").is_file()
    found = check_folder(ready, textures=[_stock_textures(root)])
    assert _errors(found) == []
    assert not [f for path, fs in found.items() if "Textures" in path for f in fs]  # chains complete (X703-X706)


def test_the_command_writes_the_folder_and_prints_the_levels_and_the_check(tmp_path, capsys):
    root = _corpus()
    status = main(["ready", str(root / "gltf" / "Duck.glb"), "--game", "armada1", "-o", str(tmp_path / "mod"),
                   "--textures", str(_stock_textures(root)), "--name", "duckship"])
    out, err = capsys.readouterr()
    assert status == 0, out + err
    assert (tmp_path / "mod" / "SOD" / "duckship.sod").is_file()
    said = re.search(r"lod2: ([\d,]+) triangles", out)
    made = sodschema.load(tmp_path / "mod" / "SOD" / "duckship.sod")
    assert said and int(said.group(1).replace(",", "")) == _level_triangles(made, 2), out
    assert 900 <= _level_triangles(made, 2) <= 1000
    assert "sod ready: 0 errors" in err


def test_files_already_in_the_folder_are_replaced_only_with_force(tmp_path):
    root = _corpus()
    model = root / "gltf" / "CesiumMan.glb"
    make_ready(model, tmp_path, game="armada2")
    before = (tmp_path / "SOD" / "CesiumMan.sod").read_bytes()
    with pytest.raises(SodError, match="already in"):
        make_ready(model, tmp_path, game="armada1")
    assert (tmp_path / "SOD" / "CesiumMan.sod").read_bytes() == before  # nothing written
    make_ready(model, tmp_path, game="armada1", force=True)
    assert sodschema.load(tmp_path / "SOD" / "CesiumMan.sod").version == "1.8"


def test_the_command_refuses_a_bad_option_value(tmp_path, capsys):
    root = _corpus()
    status = main(["ready", str(root / "gltf" / "Duck.glb"), "--game", "armada1", "-o", str(tmp_path), "--levels", "0"])
    assert status == 2 and "--levels 0" in capsys.readouterr().err
    with pytest.raises(SodError, match="not a plain file name"):
        make_ready(root / "gltf" / "Duck.glb", tmp_path, name="a/b")


def test_a_picture_the_model_names_and_lacks_becomes_its_material_colour(tmp_path):
    root = _corpus()
    cube = root / "gltf" / "tinygltf" / "Cube"
    if not cube.is_dir():
        pytest.fail(f"SOD_CORPUS={root} has no gltf/tinygltf/Cube")
    copy = tmp_path / "Cube"
    shutil.copytree(cube, copy)
    doc = json.loads((copy / "Cube.gltf").read_text())
    for image in doc["images"]:
        (copy / image["uri"]).unlink(missing_ok=True)
    ready = make_ready(copy / "Cube.gltf", tmp_path / "mod", game="armada1")
    named = {t for n in ready.sod.nodes if n.mesh is not None for _, t in texture_names(n.mesh)}
    assert named
    for texture in named:
        written = tmp_path / "mod" / "Textures" / "RGB" / f"{texture}.tga"
        from PIL import Image

        with Image.open(written) as picture:
            assert len(np.unique(np.asarray(picture).reshape(-1, len(picture.getbands())), axis=0)) == 1  # one colour
        assert any(texture in note and "material's colour" in note for note in ready.notes)
    assert _errors(check_folder(ready, textures=[_stock_textures(root)])) == []


# --------------------------------------------------------------------------------------------
# the levels


def test_a_stock_ship_with_levels_gets_new_ones_and_keeps_its_hardpoints(tmp_path):
    root = _corpus()
    source = sodschema.load(root / "armada1" / "Fbattle.sod")
    made = make_levels(source, budget=600, levels=3)
    sod = made.sod
    assert lod_levels(sod) == [0, 1, 2]
    assert [n.name for n in sod.nodes if n.name.lower().startswith("lod")] == ["lod0", "lod1", "lod2"]
    assert _level_triangles(sod, 2) <= 600
    hardpoints = sorted(n.name for n in source.nodes if n.name.lower().startswith("hp"))
    assert sorted(n.name for n in sod.nodes if n.name.lower().startswith("hp")) == hardpoints
    assert sodschema.parse(sodschema.build(sod)).nodes[0].name == "root"


def _moved_world(sod, index: int, key: int) -> np.ndarray:
    """Node ``index``'s transform to the world at key ``key`` of the channels moving it (each
    node of its chain at its matrix key, or at rest where it has none)."""
    from sodschema.semantics.scene import channel_targets, matrix4

    keys = {t: np.asarray(c.keys, np.float64) for c, t in zip(sod.animation_channels or [], channel_targets(sod))
            if t is not None and int(c.channel_type) == 0 and len(c.keys)}
    tree = {t.index: t for r in sod.tree() for _, t in r.walk()}
    out, at = np.eye(4), tree[index]
    while at is not None:
        local = matrix4(keys[at.index][key]) if at.index in keys else matrix4(at.node.local_transform)
        out, at = out @ local, at.parent
    return out


def _animated_file(name: str):
    root = _corpus()
    path = root / "armada1" / name
    if not path.is_file():
        pytest.fail(f"SOD_CORPUS={root} has no armada1/{name}")
    return sodschema.load(path)


def test_the_level_copies_of_an_animated_mesh_node_move_as_it_did():
    source = _animated_file("Rmining.SOD")  # 12 mesh nodes with channels of their own, own levels
    animated = {c.node for c in source.animation_channels}
    meshes = {source.nodes[p.index].name for p in parts_of(source)} & animated
    assert len(meshes) == 12
    made = make_levels(source, budget=300, levels=2)
    sod = made.sod
    by_name = {n.name: i for i, n in enumerate(sod.nodes)}
    carried = {c.node: c for c in sod.animation_channels}
    for name in sorted(meshes):
        for number in (0, 1):
            copy = carried[f"{name}_lod{number}"]  # KeyError: the copy stands still
            original = next(c for c in source.animation_channels if c.node == name)
            assert len(copy.keys) == len(original.keys) and copy.period == original.period
            for key in (0, len(copy.keys) // 2, len(copy.keys) - 1):
                want = _moved_world(source, source.nodes.index(next(n for n in source.nodes if n.name == name)), key)
                got = _moved_world(sod, by_name[f"{name}_lod{number}"], key)
                assert np.allclose(got, want, atol=1e-4), (name, number, key)
    assert not [n for n in made.notes if "cannot carry" in n]
    rebuilt = sodschema.parse(sodschema.build(sod))
    assert {c.node for c in rebuilt.animation_channels} <= {n.name for n in rebuilt.nodes}


def test_a_mesh_node_whose_motion_cannot_be_carried_is_named_in_the_note():
    source = _animated_file("Zmama.SOD")  # children animated with 36 keys below parents with 40
    made = make_levels(source, budget=200, levels=2)
    note = next(n for n in made.notes if "cannot carry" in n)
    names = {c.node for c in made.sod.animation_channels}
    lost = [p for p in parts_of(source) if f"{source.nodes[p.index].name}_lod0" not in names
            and source.nodes[p.index].name in {c.node for c in source.animation_channels}]
    assert lost and note.startswith(f"{len(lost)} mesh node") and source.nodes[lost[0].index].name in note


def test_levels_made_in_place_keep_the_channels_of_their_nodes():
    source = _animated_file("Ryard2.SOD")  # no levels of its own: one level is made in place
    made = make_levels(source, budget=300, levels=1)
    assert lod_levels(made.sod) == []
    assert [c.node for c in made.sod.animation_channels] == [c.node for c in source.animation_channels]


def test_a_model_within_its_budget_is_left_alone():
    root = _corpus()
    sod = sodschema.gltf.load_gltf(root / "gltf" / "BoxEmbedded.gltf").sod
    made = make_levels(sod, budget=1000, levels=3)
    assert made.sod is sod and lod_levels(made.sod) == [] and "left alone" in made.summary[0]


def test_fitting_the_kept_vertices_to_the_source_brings_each_level_closer(monkeypatch):
    root = _corpus()
    duck = next((root / "gltf").rglob("Duck.glb"), None)
    if duck is None:
        pytest.fail(f"SOD_CORPUS={root} has no Duck.glb in its gltf folder")
    sod = sodschema.gltf.load_gltf(duck, version="1.8").sod
    source = world_triangles(sod)
    fitted = make_levels(sod, budget=1000, levels=3)
    monkeypatch.setattr(fitting_module, "FIT_ROUNDS", 0)
    placed = make_levels(sod, budget=1000, levels=3)
    for number in (2, 0):
        near = surface_error(source, world_triangles(fitted.sod, lod=number), samples=600)
        far = surface_error(source, world_triangles(placed.sod, lod=number), samples=600)
        assert near.mean < 0.85 * far.mean, (number, near, far)
        got = [m for m in fitted.levels if m.number == number][0]
        assert got.triangles == [m for m in placed.levels if m.number == number][0].triangles  # only vertices moved


def test_closest_distances_are_those_of_every_triangle_measured():
    from sodschema.ready.quality import closest_on_triangles

    rng = np.random.default_rng(4)
    # triangles of very different sizes (long slivers among small ones), points near and far
    corners = rng.random((300, 1, 3)) * 10 + rng.normal(0, 1, (300, 3, 3)) * rng.choice([0.05, 0.5, 4.0], (300, 1, 1))
    positions, triangles = corners.reshape(-1, 3), np.arange(900).reshape(300, 3)
    points = np.concatenate([rng.random((400, 3)) * 10, rng.random((100, 3)) * 40 - 15])
    got = closest_distances(points, positions, triangles)
    p = np.repeat(points, len(triangles), axis=0)
    t = np.tile(triangles, (len(points), 1))
    every = np.linalg.norm(p - closest_on_triangles(p, *(positions[t[:, k]] for k in range(3))), axis=1)
    assert np.allclose(got, every.reshape(len(points), -1).min(axis=1), rtol=0, atol=1e-12)
    # the index says which triangle: the one at that distance
    distance, which = TriangleIndex(positions, triangles).nearest(points)
    assert np.array_equal(distance, got)
    assert np.allclose(every.reshape(len(points), -1)[np.arange(len(points)), which], got, rtol=0, atol=1e-12)


def test_nearest_vertices_are_those_of_every_vertex_measured():
    rng = np.random.default_rng(5)
    vertices, points = rng.normal(size=(500, 3)), rng.normal(size=(800, 3)) * 2
    every = np.linalg.norm(points[:, None, :] - vertices[None, :, :], axis=2)
    assert np.array_equal(nearest_vertices(points, vertices), every.argmin(axis=1))


def test_budget_shares_follow_area_with_a_floor():
    assert shares([1.0, 1.0, 8.0], [100, 100, 100], 120) == [12, 12, 96]
    assert shares([1.0, 0.0], [10, 500], 100) == [10, 90]
    assert shares([1.0] * 20, [50] * 20, 100) == [12] * 20  # the floors over the budget: the floors
    assert level_targets(3000, 1) == [3000]


# --------------------------------------------------------------------------------------------
# a generated 184,000-triangle ship


def torus_mesh(folder: Path, rows: int, columns: int):
    """The one mesh of :func:`ship_glb` as the glTF import gives it (the file written in
    ``folder``)."""
    path = folder / "torus.glb"
    path.write_bytes(ship_glb(rows, columns))
    sod = sodschema.gltf.load_gltf(path, version="1.8").sod
    (mesh,) = [node_mesh(sod, n) for n in sod.nodes if node_mesh(sod, n) is not None]
    return mesh


def ship_glb(rows: int = 230, columns: int = 400) -> bytes:
    """A bumpy torus of ``2 * rows * columns`` triangles as a GLB: one mesh, two materials
    (the halves of the ring), one 1024 x 512 texture wrapped once round (a UV seam)."""
    from PIL import Image

    i, j = np.meshgrid(np.arange(rows + 1), np.arange(columns + 1), indexing="ij")
    theta, phi = 2 * np.pi * i / rows, 2 * np.pi * j / columns
    tube = 1.0 + 0.08 * np.sin(7 * theta) * np.sin(5 * phi)
    x = (4 + tube * np.cos(theta)) * np.cos(phi)
    z = (4 + tube * np.cos(theta)) * np.sin(phi)
    y = tube * np.sin(theta)
    positions = np.stack([x, y, z], axis=-1).reshape(-1, 3).astype(np.float32)
    uv = np.stack([j / columns, i / rows], axis=-1).reshape(-1, 2).astype(np.float32)
    at = (i[:-1, :-1] * (columns + 1) + j[:-1, :-1]).reshape(-1)
    quads = np.stack([at, at + columns + 1, at + 1, at + 1, at + columns + 1, at + columns + 2], axis=1)
    column = j[:-1, :-1].reshape(-1)
    halves = [quads[column < columns // 2].reshape(-1).astype(np.uint32),
              quads[column >= columns // 2].reshape(-1).astype(np.uint32)]
    picture = io.BytesIO()
    grid = np.zeros((512, 1024, 3), np.uint8)
    grid[:, :, 0] = np.linspace(0, 255, 1024)[None, :]
    grid[:, :, 1] = np.linspace(0, 255, 512)[:, None]
    Image.fromarray(grid, "RGB").save(picture, format="PNG")
    chunks = [positions.tobytes(), uv.tobytes(), halves[0].tobytes(), halves[1].tobytes(), picture.getvalue()]
    views, binary = [], b""
    for chunk in chunks:
        views.append({"buffer": 0, "byteOffset": len(binary), "byteLength": len(chunk)})
        binary += chunk + b"\0" * (-len(chunk) % 4)
    accessors = [
        {"bufferView": 0, "componentType": 5126, "count": len(positions), "type": "VEC3",
         "min": positions.min(axis=0).tolist(), "max": positions.max(axis=0).tolist()},
        {"bufferView": 1, "componentType": 5126, "count": len(uv), "type": "VEC2"},
        {"bufferView": 2, "componentType": 5125, "count": len(halves[0]), "type": "SCALAR"},
        {"bufferView": 3, "componentType": 5125, "count": len(halves[1]), "type": "SCALAR"},
    ]
    texture = {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0}
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "hull"}],
        "meshes": [{"name": "hull", "primitives": [
            {"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0},
            {"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 3, "material": 1}]}],
        "materials": [{"name": "hullpaint", "pbrMetallicRoughness": texture},
                      {"name": "hullplate", "pbrMetallicRoughness": dict(texture, baseColorFactor=[0.8, 0.8, 0.9, 1])}],
        "textures": [{"source": 0}], "images": [{"bufferView": 4, "mimeType": "image/png", "name": "hullskin"}],
        "buffers": [{"byteLength": len(binary)}], "bufferViews": views, "accessors": accessors,
    }
    return join(doc, binary)


@pytest.fixture(scope="module")
def ship(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("ship") / "torus.glb"
    path.write_bytes(ship_glb())
    return path


@pytest.fixture(scope="module")
def ready_ship(ship, tmp_path_factory):
    return make_ready(ship, tmp_path_factory.mktemp("mod"), game="armada1")


@pytest.mark.slow  # the 184,000-triangle ship: about a minute of CPU
def test_the_generated_ship_is_brought_within_the_budget_level_by_level(ship, ready_ship):
    source = sodschema.gltf.load_gltf(ship, version="1.8").sod
    assert sum(triangle_count(n.mesh) for n in source.nodes if n.mesh is not None) == 184_000
    sod = sodschema.load(ready_ship.sod_path)
    assert lod_levels(sod) == [0, 1, 2]
    counts = [_level_triangles(sod, k) for k in range(3)]
    assert counts[2] <= 1000 and counts[1] <= 500 and counts[0] <= 250
    assert counts[0] >= 0.8 * 250 and counts[1] >= 0.8 * 500 and counts[2] >= 0.8 * 1000
    _assert_textures(ready_ship.folder / "Textures" / "RGB", 256)
    assert (ready_ship.folder / "Textures" / "RGB" / "torus_hullskin.4").is_file()  # named for the model; 256 -> 128, 64, 32, 16
    assert _errors(check_folder(ready_ship)) == []


def test_a_seam_whose_two_sides_are_a_rounding_apart_stays_closed(tmp_path):
    # the torus's seam round the tube (where its rows wrap) has its two sides at y 0 and at
    # y sin(2 pi) = -2.4e-16: two open borders to a simplifier that takes positions as they are
    from sodschema.ready.simplify import simplify_mesh

    mesh = torus_mesh(tmp_path, 60, 80)
    v = np.asarray(mesh.vertices, np.float64).reshape(-1, 3)
    assert len(np.unique(v, axis=0)) > len(np.unique(np.round(v, 6), axis=0))  # the seam is there
    out, _, _ = simplify_mesh(mesh, 800)
    positions = np.asarray(out.vertices, np.float64).reshape(-1, 3)
    _, point = np.unique(positions, axis=0, return_inverse=True)  # after the level, exactly one
    faces = np.concatenate([np.asarray(g.faces, np.int64).reshape(-1, 3, 2)[:, :, 0] for g in out.vertex_lighting_groups])
    faces = point.reshape(-1)[faces]
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, uses = np.unique(edges, axis=0, return_counts=True)
    assert triangle_count(out) <= 800 and (uses == 2).all()  # closed: every edge on two faces, no crack


def _outward(positions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Whether each face of the torus looks away from the tube's centre circle (radius 4)."""
    a, b, c = (positions[triangles[:, k]] for k in range(3))
    centres = (a + b + c) / 3
    ring = centres.copy()
    ring[:, 1] = 0
    ring = ring / np.linalg.norm(ring, axis=1, keepdims=True) * 4
    return np.einsum("ij,ij->i", np.cross(b - a, c - a), centres - ring) > 0


@pytest.mark.slow  # the 184,000-triangle ship: about a minute of CPU
def test_the_levels_keep_the_uv_seam_the_material_border_and_every_face_turned_out(ship, ready_ship):
    sod = sodschema.load(ready_ship.sod_path)
    source = world_triangles(sodschema.gltf.load_gltf(ship, version="1.8").sod)
    looks = _outward(*source)
    assert looks.all() or not looks.any()  # the source's faces all look one way (the frame says which)
    expected = bool(looks[0])
    for number in (0, 1, 2):
        for i in game_view(sod, lod=number):
            mesh = sod.nodes[i].mesh
            if mesh is None:
                continue
            uv = np.asarray(mesh.texcoords)
            groups = mesh.vertex_lighting_groups
            assert [g.lighting_material for g in groups] == ["hullpaint", "hullplate"]
            for group in groups:
                faces = np.asarray(group.faces).reshape(-1, 3, 2)
                u = uv[faces[:, :, 1], 0]
                assert (u.max(axis=1) - u.min(axis=1)).max() < 0.5  # no face across the seam
            # the border between the materials: the two halves still meet along it
            first, second = (set(np.asarray(g.faces).reshape(-1, 3, 2)[:, :, 0].reshape(-1)) for g in groups)
            assert len(first & second) >= 4
        facing = _outward(*world_triangles(sod, lod=number))
        # every face looks as the source's faces do, but for a few edge-on folds over the bumps
        # (their corners' source normals summed say they look the right way)
        assert np.count_nonzero(facing != expected) <= 0.01 * len(facing)
        positions, triangles = world_triangles(sod, lod=number)
        centres = positions[triangles].mean(axis=1)
        assert np.median(closest_distances(centres[:200], *source)) < 0.1


@pytest.mark.slow  # the 184,000-triangle ship: about a minute of CPU
def test_the_level_error_is_measured_on_both_surfaces(ship, ready_ship):
    sod = sodschema.load(ready_ship.sod_path)
    source = world_triangles(sodschema.gltf.load_gltf(ship, version="1.8").sod)
    errors = [surface_error(source, world_triangles(sod, lod=k), samples=300) for k in (2, 0)]
    assert 0 < errors[0].mean <= errors[0].hausdorff
    assert errors[0].mean < errors[1].mean  # fewer triangles, further from the source
    same = surface_error(source, source, samples=300)
    assert same.hausdorff < 1e-6


# --------------------------------------------------------------------------------------------
# pictures


def test_picture_sizes_and_distant_copies_follow_the_stock_folder():
    from PIL import Image

    root = _corpus()
    stock = _stock_textures(root)
    assert game_size(400, 400, 256) == (256, 256) and game_size(2048, 300, 512) == (512, 256)
    agree = chains = 0
    for base in sorted(stock.glob("*.tga")):
        copies = [stock / f"{base.stem}.{n}" for n in range(1, 5) if (stock / f"{base.stem}.{n}").is_file()]
        if not copies:
            continue
        chains += 1
        with Image.open(base) as image:
            ours = distant_copies(image.convert("RGBA" if image.mode == "RGBA" else "RGB"))
        theirs = [read_header(p.read_bytes()[:18]) for p in copies]
        if [(c.width, c.height) for c in ours] != [(h.width, h.height) for h in theirs]:
            continue  # a chain stopping above 16 or going on to 8 (a few stock ones)
        for copy, header, path in zip(ours, theirs, copies):
            data = tga_bytes(copy)
            mine = read_header(data[:18])
            assert (mine.pixel_depth, mine.image_type, data[17]) == (header.pixel_depth, header.image_type,
                                                                      path.read_bytes()[17])
            assert data.endswith(FOOTER)
        agree += 1
    assert chains >= 40 and agree >= 0.8 * chains, (agree, chains)  # 40 of 49 when measured
    rgba = tga_bytes(Image.new("RGBA", (16, 16), (1, 2, 3, 4)))
    assert struct.unpack_from("<B", rgba, 16)[0] == 32 and rgba[17] == 8


# --------------------------------------------------------------------------------------------
# hardpoints from a stock ship


def test_like_a_stock_ship_takes_its_hardpoints_onto_the_new_hull_and_includes_its_odf(tmp_path):
    root = _corpus()
    stock_path = root / "armada1" / "Fbattle.sod"
    archive = root / "archives" / "armada1" / "assets.zfs"
    if not archive.is_file():
        pytest.fail(f"SOD_CORPUS={root} has no archives/armada1/assets.zfs")
    ready = make_ready(root / "gltf" / "CesiumMan.glb", tmp_path / "mod", game="armada1", like=stock_path,
                       odf=[archive], name="cesium")
    stock = sodschema.load(stock_path)
    sod = sodschema.load(ready.sod_path)
    roles = {"hardpoint", "damage point", "emitter"}
    from sodschema.semantics.scene import node_role

    def named(model) -> dict[str, str]:
        return {t.node.name: node_role(t) for r in model.tree() for _, t in r.walk() if node_role(t) in roles}

    assert named(sod) == named(stock)  # the same names, the same roles
    hull = world_triangles(sod)
    size = float(np.ptp(hull[0][np.unique(hull[1])], axis=0).max())
    from sodschema.semantics.scene import world_matrices

    world = world_matrices(sod)
    points = np.array([world[i][3, :3] for i, n in enumerate(sod.nodes) if n.name in named(stock)])
    assert closest_distances(points, *hull).max() < 1e-4 * size  # each on the new hull's surface
    text = ready.odf_path.read_text()
    assert ready.odf_path == tmp_path / "mod" / "ODF" / "cesium.odf"
    assert '#include "fbattle.odf"' in text and 'unitName = "cesium"' in text and len(text.splitlines()) <= 6
    assert ready.builders and all(b.lower().endswith(".odf") for b in ready.builders)
    found = check_folder(ready, textures=[_stock_textures(root)], odf=[archive], base=[root / "armada1"])
    assert _errors(found) == []
    odf_findings = [f for name, fs in found.items() if "cesium.odf" in name for f in fs]
    assert not [f for f in odf_findings if f.code in ("X761", "X765", "X766")]
    assert any("cesium.odf" in name for name in found)  # the ODF was checked


def test_the_stock_odf_is_found_and_its_builders_named():
    root = _corpus()
    from sodschema.game.odf import Places
    from sodschema.ready.hardpoints import builders, stock_odf

    places = Places([root / "archives" / "armada1" / "assets.zfs"])
    odf = stock_odf(places, "Fbattle")
    assert odf is not None and odf.source.name.lower() == "fbattle.odf"
    built_by = builders(places, "fbattle.odf")
    for name in built_by:
        file = places.read(name)
        assert any(s.key.lower().startswith("builditem") and "fbattle" in s.value.text.lower() for s in file.settings)
    assert built_by


@pytest.mark.slow  # the 184,000-triangle ship: about a minute of CPU
def test_the_levels_sheet_draws_the_source_and_each_level_side_by_side(ready_ship, ship, tmp_path):
    out = tmp_path / "sheet.png"
    status = main(["render", str(ready_ship.sod_path), "--levels-sheet", "--source", str(ship), "--size", "200x150",
                   "-o", str(out), "--textures", str(ready_ship.folder / "Textures")])
    assert status == 0
    from PIL import Image

    with Image.open(out) as sheet:
        assert sheet.size == (4 * 200, 150)  # the source, lod2, lod1, lod0
        pixels = np.asarray(sheet.convert("RGB")).astype(int)
    panels = [pixels[:, k * 200:(k + 1) * 200] for k in range(4)]
    assert all(np.abs(p - p[0, -1]).sum(axis=2).max() > 60 for p in panels)  # something drawn in each
    assert np.abs(panels[0] - panels[3]).sum() > 0  # the coarsest level is not the source
    status = main(["render", str(ready_ship.sod_path), "--source", str(ship), "-o", str(tmp_path / "x.png")])
    assert status == 2


# --------------------------------------------------------------------------------------------
# the atlas


COLOURS = [(200, 30, 30), (30, 200, 30), (30, 30, 200), (200, 200, 30), (200, 30, 200), (30, 200, 200)]


def boxes_glb() -> bytes:
    """Six boxes side by side as a GLB, each with a texture of its own of one colour."""
    from PIL import Image

    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], np.float32)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    positions, uvs, indices = [], [], []
    for a, b, c, d in quads:  # each face its own four corners, UVs over the whole picture
        base = len(positions)
        positions += [corners[a], corners[b], corners[c], corners[d]]
        uvs += [(0, 0), (1, 0), (1, 1), (0, 1)]
        indices += [base, base + 1, base + 2, base, base + 2, base + 3]
    positions = np.array(positions, np.float32)
    uvs = np.array(uvs, np.float32)
    indices = np.array(indices, np.uint32)
    binary, views, accessors, meshes, nodes, materials, textures, images = b"", [], [], [], [], [], [], []

    def add(data: bytes) -> int:
        nonlocal binary
        views.append({"buffer": 0, "byteOffset": len(binary), "byteLength": len(data)})
        binary += data + b"\0" * (-len(data) % 4)
        return len(views) - 1

    for k, colour in enumerate(COLOURS):
        moved = positions + np.array([2.0 * k, 0, 0], np.float32)
        accessors.append({"bufferView": add(moved.tobytes()), "componentType": 5126, "count": len(moved),
                          "type": "VEC3", "min": moved.min(axis=0).tolist(), "max": moved.max(axis=0).tolist()})
        accessors.append({"bufferView": add(uvs.tobytes()), "componentType": 5126, "count": len(uvs), "type": "VEC2"})
        accessors.append({"bufferView": add(indices.tobytes()), "componentType": 5125, "count": len(indices),
                          "type": "SCALAR"})
        picture = io.BytesIO()
        Image.new("RGB", (64, 64), colour).save(picture, format="PNG")
        images.append({"bufferView": add(picture.getvalue()), "mimeType": "image/png", "name": f"paint{k}"})
        textures.append({"source": k})
        materials.append({"name": f"coat{k}", "pbrMetallicRoughness": {"baseColorTexture": {"index": k}}})
        meshes.append({"primitives": [{"attributes": {"POSITION": 3 * k, "TEXCOORD_0": 3 * k + 1},
                                       "indices": 3 * k + 2, "material": k}]})
        nodes.append({"mesh": k, "name": f"box{k}"})
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": list(range(len(nodes)))}], "nodes": nodes,
           "meshes": meshes, "materials": materials, "textures": textures, "images": images,
           "buffers": [{"byteLength": len(binary)}], "bufferViews": views, "accessors": accessors}
    return join(doc, binary)


def test_the_atlas_bakes_many_textures_into_one(tmp_path):
    from PIL import Image

    model = tmp_path / "boxes.glb"
    model.write_bytes(boxes_glb())
    ready = make_ready(model, tmp_path / "mod", game="armada1", atlas=True)
    sod = sodschema.load(ready.sod_path)
    named = {t for n in sod.nodes if n.mesh is not None for _, t in texture_names(n.mesh)}
    assert named == {"boxes_atlas"}
    folder = tmp_path / "mod" / "Textures" / "RGB"
    assert sorted(p.name for p in folder.iterdir()) == ["boxes_atlas.1", "boxes_atlas.2", "boxes_atlas.3",
                                                         "boxes_atlas.4", "boxes_atlas.tga"]
    _assert_textures(folder, 256)
    with Image.open(folder / "boxes_atlas.tga") as picture:
        atlas = np.asarray(picture.convert("RGB")).astype(int)
    for node in sod.nodes:
        if node.mesh is None:
            continue
        k = int(node.name[len("box"):].split("_")[0])
        uv = np.asarray(node.mesh.texcoords)
        for group in node.mesh.vertex_lighting_groups:
            for face in np.asarray(group.faces).reshape(-1, 3, 2):
                centre = uv[face[:, 1]].mean(axis=0)
                texel = atlas[int(centre[1] * 256), int(centre[0] * 256)]
                assert np.abs(texel - COLOURS[k]).max() <= 2, (node.name, texel)  # each face its own picture
    assert _errors(check_folder(ready)) == []
    single = make_ready(model, tmp_path / "plain", game="armada1")
    assert len({t for n in single.sod.nodes if n.mesh is not None for _, t in texture_names(n.mesh)}) == 6


# --------------------------------------------------------------------------------------------
# a ship made in Blender


BLENDER_SHIP = r"""
import sys
import bpy

out = sys.argv[sys.argv.index("--") + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)


def painted(name, colour):
    image = bpy.data.images.new(name, 128, 128)
    image.pixels = [c for _ in range(128 * 128) for c in colour]
    image.pack()
    material = bpy.data.materials.new(name)
    material.use_nodes = True
    texture = material.node_tree.nodes.new("ShaderNodeTexImage")
    texture.image = image
    shader = material.node_tree.nodes["Principled BSDF"]
    material.node_tree.links.new(texture.outputs["Color"], shader.inputs["Base Color"])
    return material


bpy.ops.mesh.primitive_uv_sphere_add(segments=96, ring_count=48, location=(0, 0, 0))
hull = bpy.context.active_object
hull.name = "hull"
hull.scale = (1.0, 3.0, 0.6)
hull.data.materials.append(painted("hullpaint", (0.6, 0.6, 0.7, 1.0)))
bpy.ops.mesh.primitive_cylinder_add(vertices=128, radius=2.5, depth=0.2, location=(0, 2.0, 0.7))
saucer = bpy.context.active_object
saucer.name = "saucer"
saucer.data.materials.append(painted("saucerpaint", (0.8, 0.8, 0.8, 1.0)))
bpy.ops.object.modifier_add(type="SUBSURF")
saucer.modifiers[0].levels = 2
for side in (-1, 1):
    bpy.ops.mesh.primitive_cylinder_add(vertices=48, radius=0.25, depth=3.0, location=(side * 1.6, -1.5, 0.9),
                                        rotation=(1.5708, 0, 0))
    nacelle = bpy.context.active_object
    nacelle.name = f"nacelle{side + 1}"
    nacelle.data.materials.append(painted(f"glow{side + 1}", (0.2, 0.4, 1.0, 1.0)))
bpy.ops.export_scene.gltf(filepath=out, export_format="GLB", export_apply=True)
"""


def test_a_ship_made_in_blender_becomes_a_checked_mod(tmp_path):
    python = os.environ.get("SOD_BPY_PYTHON") or str(Path(__file__).resolve().parent.parent / ".ci" / "bpy45" / "bin" / "python")
    if not Path(python).is_file():
        missing_tool(f"no Blender 4.5 module at {python} (or set SOD_BPY_PYTHON): the Blender ship is not made")
    root = _corpus()
    script, model = tmp_path / "ship.py", tmp_path / "blendership.glb"
    script.write_text(BLENDER_SHIP)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    done = subprocess.run([python, str(script), "--", str(model)], capture_output=True, text=True, env=env,
                          timeout=600, stdin=subprocess.DEVNULL)
    assert done.returncode == 0 and model.is_file(), done.stderr[-2000:]
    source = sodschema.gltf.load_gltf(model, version="1.8").sod
    assert sum(triangle_count(n.mesh) for n in source.nodes if n.mesh is not None) > 10_000
    archive = root / "archives" / "armada1" / "assets.zfs"
    ready = make_ready(model, tmp_path / "mod", game="armada1", like=root / "armada1" / "Fbattle.sod", odf=[archive])
    sod = sodschema.load(ready.sod_path)
    assert lod_levels(sod) == [0, 1, 2] and _level_triangles(sod, 2) <= 1000
    materials = {g.lighting_material for n in sod.nodes if n.mesh is not None for g in n.mesh.vertex_lighting_groups}
    assert {"hullpaint", "saucerpaint"} <= materials  # every part keeps its material at every level
    for number in (0, 1, 2):
        shown = {g.lighting_material for i in game_view(sod, lod=number) if sod.nodes[i].mesh is not None
                 for g in sod.nodes[i].mesh.vertex_lighting_groups if len(g.faces)}
        assert {"hullpaint", "saucerpaint", "glow0", "glow2"} <= shown, (number, shown)  # no part vanishes
    _assert_textures(tmp_path / "mod" / "Textures" / "RGB", 256)
    found = check_folder(ready, textures=[_stock_textures(root)], odf=[archive], base=[root / "armada1"])
    assert _errors(found) == []


class _HeldTimer:
    """A stand-in for :class:`threading.Timer` whose time passes only when a test says so."""

    made: list["_HeldTimer"] = []

    def __init__(self, interval, function, args=()):
        self.interval, self.function, self.args = interval, function, args
        self.started = self.cancelled = False
        _HeldTimer.made.append(self)

    def start(self):
        self.started = True

    def cancel(self):
        self.cancelled = True

    def elapse(self):
        """The interval has passed: the timer fires unless it was cancelled."""
        if self.started and not self.cancelled:
            self.function(*self.args)


class _Stream(io.StringIO):
    def __init__(self, terminal: bool):
        super().__init__()
        self.terminal = terminal

    def isatty(self) -> bool:
        return self.terminal


def test_the_progress_line_is_said_on_a_terminal_for_a_stage_outliving_its_delay_only():
    from sodschema.cli.commands.ready import PROGRESS_AFTER, _Progress

    _HeldTimer.made.clear()
    terminal = _Stream(terminal=True)
    progress = _Progress(terminal, timer=_HeldTimer)
    progress("levels")  # a long stage: its timer runs out before the next stage starts
    long_stage = _HeldTimer.made[-1]
    assert long_stage.interval == PROGRESS_AFTER == 1.0
    long_stage.elapse()
    progress("textures")  # a short stage: the next one starts before its timer runs out
    short_stage = _HeldTimer.made[-1]
    progress.stop()
    short_stage.elapse()
    assert terminal.getvalue() == "sod ready: levels ...\n"
    assert short_stage.cancelled and long_stage is not short_stage

    _HeldTimer.made.clear()
    piped = _Stream(terminal=False)
    progress = _Progress(piped, timer=_HeldTimer)
    progress("levels")
    progress.stop()
    assert not _HeldTimer.made and piped.getvalue() == ""


class _FiringTimer(_HeldTimer):
    """A timer whose interval has always passed: every stage counts as long work."""

    def start(self):
        self.started = True
        self.elapse()


@pytest.mark.parametrize("terminal", [True, False], ids=["terminal", "pipe"])
def test_the_command_says_each_long_stage_on_a_terminal_and_nothing_on_a_pipe(terminal, tmp_path, monkeypatch):
    import functools

    from sodschema.cli.commands import ready as command

    stream = _Stream(terminal)
    monkeypatch.setattr(command, "_Progress", functools.partial(command._Progress, timer=_FiringTimer))
    monkeypatch.setattr(command.sys, "stderr", stream)
    status = main(["ready", str(Path(sodschema.__file__).parent.parent / "examples" / "shuttle.sod"), "--game",
                   "armada1", "-o", str(tmp_path / "mod"), "--triangles", "40", "--levels", "2"])
    said = [line for line in stream.getvalue().splitlines() if line.endswith(" ...")]
    assert status in (0, 1), stream.getvalue()
    if terminal:
        assert said[:2] == ["sod ready: read ...", "sod ready: levels ..."] and "sod ready: check ..." in said
    else:
        assert said == []
