"""glTF export: every corpus file converts, the Khronos validator finds no error, trimesh agrees.

The expected counts are derived here from the SOD alone (triangles per vertex-lighting group,
distinct (position, texcoord) index pairs per group), not from the exporter's own helpers.
The Khronos glTF Validator runs once, in one node process, over every file written here
(``tests/gltf_validate.js``); ``.ci/run`` installs it into ``.ci/node``.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import sodschema
from sodschema import (
    AnimationChannel,
    LightingMaterial,
    LightingModel,
    Mesh,
    Node,
    NodeType,
    Sod,
    VertexLightingGroup,
    identity_matrix,
)

from conftest import corpus_files, corpus_root, need
from conftest import missing_tool as _missing
from conftest import node_tools
from old_models import oldest_model, polygon_model

pytest.importorskip("pygltflib")
trimesh = pytest.importorskip("trimesh")
from PIL import Image  # noqa: E402  (Pillow is part of the gltf and test extras)

from sodschema.gltf import decompose, from_gltf, load_gltf, mirror_matrix, save_gltf, to_gltf  # noqa: E402
from sodschema.semantics.scene import game_view  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def _node_modules() -> Path:
    """``GLTF_VALIDATOR_NODE_MODULES`` where set, else the node tools this test session installs."""
    given = os.environ.get("GLTF_VALIDATOR_NODE_MODULES")
    return Path(given) if given else node_tools()
SHUTTLE = REPO / "examples" / "shuttle.sod"

CORPUS = [p.values[0] for p in corpus_files()]
"""Every corpus file of a supported version (or one placeholder when the corpus is absent)."""




def _sample(files: list) -> set[str]:
    """Two files of each version: these are also written as .gltf + .bin."""
    seen: dict[str, int] = {}
    chosen = set()
    for f in files:
        if f is not None and seen.get(f.version, 0) < 2:
            seen[f.version] = seen.get(f.version, 0) + 1
            chosen.add(f.name)
    return chosen


def shown_mesh(sod: Sod, node: Node) -> Mesh | None:
    """The mesh a node shows: its own, or in 1.0 the first of the mesh list it names (14.2)."""
    if node.mesh is not None:
        return node.mesh
    return next((m for m in sod.meshes or [] if node.mesh_name and m.name == node.mesh_name), None)


def face_lists(mesh: Mesh) -> list[np.ndarray]:
    """The triangles of each vertex-lighting group ``(n, 3, 2)``; for the polygons of 1.0 and 1.2
    one list of their fans from the first corner (reference 14.1)."""
    if mesh.polygons is None:
        return [np.asarray(g.faces, np.int64).reshape(-1, 3, 2) for g in mesh.vertex_lighting_groups]
    fans = [(c[0], c[k], c[k + 1]) for p in mesh.polygons for c in [np.asarray(p.corners, np.int64).reshape(-1, 2)]
            for k in range(1, len(c) - 1)]
    return [np.asarray(fans, np.int64).reshape(-1, 3, 2)]


def exported_meshes(sod: Sod) -> list[Mesh]:
    """Every mesh an export writes once: the mesh list of 1.0 (nodes share them), else each node's."""
    if sod.meshes is not None:
        return list(sod.meshes)
    return [node.mesh for node in sod.nodes if node.mesh is not None]


def expected_counts(sod: Sod) -> tuple[int, int]:
    """(vertices, triangles) a correct export has: per group, distinct (pos, uv) pairs and faces."""
    vertices = triangles = 0
    for mesh in exported_meshes(sod):
        has_uv = len(mesh.texcoords) > 0
        for faces in face_lists(mesh):
            corners = {(int(p), int(t) if has_uv else 0) for face in faces for p, t in face}
            vertices += len(corners)
            triangles += len(faces)
    return vertices, triangles


def expected_bounds(sod: Sod, shown: set[int] | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """World-space bounds of every vertex a face uses (of the nodes ``shown``, by default
    all), in glTF's frame (X negated).

    Parents are found by name (names used as parents are unique in real files) and the
    MATRIX34 rows are applied as row vectors: ``p_parent = p @ [right; up; front] + position``.
    """
    by_name = {n.name: n for n in sod.nodes}

    def to_world(node: Node, points: np.ndarray) -> np.ndarray:
        while True:  # 16 FLOATs (1.0): the same rows with a fourth column, as the export assumes
            m = np.asarray(node.local_transform, dtype=np.float64).reshape(4, -1)[:, :3]
            points = points @ m[:3] + m[3]
            if not node.parent:
                return points
            node = by_name[node.parent]

    used = []
    for i, node in enumerate(sod.nodes):
        mesh = shown_mesh(sod, node)
        if mesh is not None and (shown is None or i in shown):
            for faces in face_lists(mesh):
                index = faces[:, :, 0].reshape(-1)
                if len(index):
                    used.append(to_world(node, np.asarray(mesh.vertices, np.float64)[index]))
    if not used:
        return None
    points = np.concatenate(used) * [-1.0, 1.0, 1.0]
    return points.min(axis=0), points.max(axis=0)


def _trimesh_counts(path: Path) -> tuple[int, int, "trimesh.Scene"]:
    scene = trimesh.load(str(path), force="scene", process=False)
    meshes = list(scene.geometry.values())
    return sum(len(m.vertices) for m in meshes), sum(len(m.faces) for m in meshes), scene


# --------------------------------------------------------------------------------------------
# the one validator run over everything this module writes


def _hostile_sod() -> Sod:
    names = ["../x", "/abs", "C:\\x", "..", "a\x01b\x1f", "sub/../../y", "CON", ""]
    nodes = [Node(name="root")]
    for i, name in enumerate(names):
        nodes.append(Node(node_type=NodeType.MESH, name=f"m{i}", parent="root", mesh=Mesh(
            texture=name, vertices=[[0, 0, i], [1, 0, i], [0, 1, i]], texcoords=[[0, 0], [1, 0], [0, 1]],
            vertex_lighting_groups=[VertexLightingGroup(lighting_material="mat", faces=[[[0, 0], [1, 1], [2, 2]]])],
        )))
    return Sod(lighting_materials=[LightingMaterial(name="mat")], nodes=nodes)


def _hostile_texture_folder(folder: Path) -> None:
    """TGA files whose stems are the hostile names that a Linux file name can hold."""
    folder.mkdir()
    for stem in ["..", "C:\\x", "a\x01b\x1f", "CON"]:
        Image.new("RGB", (4, 4), (200, 10, 10)).save(folder / f"{stem}.tga", format="TGA")


def _animated_sod() -> Sod:
    keys = np.stack([identity_matrix() for _ in range(4)]).astype("<f4")
    for i, key in enumerate(keys):
        angle = i * np.pi / 2
        key[0] = (np.cos(angle), 0, -np.sin(angle))
        key[2] = (np.sin(angle), 0, np.cos(angle))
        key[3] = (i, 0, 0)
    sod = sodschema.load(SHUTTLE)
    sod.animation_channels = [
        AnimationChannel(node="m_hull", period=np.float32(2.0), keys=keys),
        AnimationChannel(node="m_hull", period=np.float32(1.0), keys=np.zeros((0, 4, 3), "<f4")),
        AnimationChannel(node="no such node", period=np.float32(1.0), keys=keys[:1]),
    ]
    return sod


@pytest.fixture(scope="session")
def exported(tmp_path_factory) -> dict:
    """Every export of this module, the corpus's too, validated in one node process."""
    return _export(tmp_path_factory, corpus=True)


@pytest.fixture(scope="session")
def made_exports(tmp_path_factory) -> dict:
    """The exports of the made-up files alone (the tests that run without the slow ones)."""
    return _export(tmp_path_factory, corpus=False)


def _export(tmp_path_factory, *, corpus: bool) -> dict:
    """Write the exports, validate them all in one node process.

    Returns ``{"files": {key: path}, "reports": {path: report}, "sods": {key: Sod}}``; the keys
    are corpus file names with ``.glb``/``.gltf`` appended, and the names of the made-up files.
    """
    root = tmp_path_factory.mktemp("gltf")
    files: dict[str, Path] = {}
    sods: dict[str, Sod] = {}
    sample = _sample(CORPUS)
    for f in CORPUS if corpus else ():
        if f is None or not f.path.is_file():
            continue
        sod = sodschema.load(f.path)
        stem = f.name.replace("/", "__")
        sods[f.name] = sod
        files[f.name + ".glb"] = root / "glb" / (stem + ".glb")
        files[f.name + ".glb"].parent.mkdir(exist_ok=True)
        save_gltf(sod, files[f.name + ".glb"])
        if f.name in sample:
            files[f.name + ".gltf"] = root / "gltf" / (stem + ".gltf")
            files[f.name + ".gltf"].parent.mkdir(exist_ok=True)
            save_gltf(sod, files[f.name + ".gltf"])
    made = root / "made"
    made.mkdir()
    for key, sod in {"shuttle": sodschema.load(SHUTTLE), "shuttle_193": sodschema.load(REPO / "examples" / "shuttle_193.sod"),
                     "cruiser": sodschema.load(REPO / "examples" / "cruiser.sod"),
                     "animated": _animated_sod(), "empty": Sod(nodes=[Node(name="root")]),
                     "polygons": polygon_model(), "oldest": oldest_model()}.items():
        sods[key] = sod
        for suffix in (".glb", ".gltf"):
            files[key + suffix] = made / (key + suffix)
            save_gltf(sod, files[key + suffix])
    textures = root / "textures"
    _hostile_texture_folder(textures)
    for suffix in (".glb", ".gltf"):
        out = root / f"hostile{suffix[1:]}" / "inner"
        out.mkdir(parents=True)
        files["hostile" + suffix] = out / ("hostile" + suffix)
        save_gltf(_hostile_sod(), files["hostile" + suffix], textures=textures)
    for suffix in (".glb", ".gltf"):  # the cruiser's game view alone, for viewers like Blender
        files["cruiser_view" + suffix] = made / ("cruiser_view" + suffix)
        save_gltf(sods["cruiser"], files["cruiser_view" + suffix], view_only=True)
    broken = made / "broken.glb"
    broken.write_bytes(files["shuttle.glb"].read_bytes()[:-7])
    files["broken"] = broken

    try:
        modules: Path | None = _node_modules()
    except (pytest.skip.Exception, pytest.fail.Exception):  # said by the tests that read the reports
        modules = None
    if modules is None or not (modules / "gltf-validator").is_dir():
        reports = None
    else:
        done = subprocess.run(["node", str(REPO / "tests" / "gltf_validate.js"), str(modules / "gltf-validator"),
                               *map(str, files.values())], capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr
        reports = {Path(r["file"]): r for r in map(json.loads, done.stdout.splitlines())}
        assert len(reports) == len(files)
    return {"files": files, "reports": reports, "sods": sods, "root": root}


def _report(exported: dict, key: str) -> dict:
    if exported["reports"] is None:
        modules = _node_modules()  # skips (or, under CI, fails) saying why and what to run
        _missing(f"gltf-validator is not installed in {modules}")
    return exported["reports"][exported["files"][key]]


# --------------------------------------------------------------------------------------------
# every corpus file


@pytest.mark.slow
@pytest.mark.parametrize("corpus_file", corpus_files())
def test_corpus_file_converts_validates_and_loads_with_the_same_counts(corpus_file, exported):
    f = need(corpus_file)
    sod = exported["sods"][f.name]
    vertices, triangles = expected_counts(sod)
    bounds = expected_bounds(sod, set(game_view(sod)))  # the default scene: the game view
    for suffix in (".glb", ".gltf"):
        key = f.name + suffix
        if key not in exported["files"]:
            continue
        path = exported["files"][key]
        got_v, got_t, scene = _trimesh_counts(path)
        assert (got_v, got_t) == (vertices, triangles), key
        if bounds is not None:  # the hierarchy's matrices place the geometry where the SOD does
            lo, hi = scene.bounds
            size = max(1.0, float(np.abs(np.concatenate(bounds)).max()))
            assert np.allclose(lo, bounds[0], atol=1e-4 * size) and np.allclose(hi, bounds[1], atol=1e-4 * size), key
        report = _report(exported, key)
        assert report["errors"] == 0, report["messages"]
        assert report["warnings"] == 0, key
        assert (report["vertices"], report["triangles"]) == (vertices, triangles)


@pytest.mark.slow
@pytest.mark.parametrize("corpus_file", corpus_files())
def test_corpus_file_animations_and_node_roles(corpus_file, exported):
    f = need(corpus_file)
    sod = exported["sods"][f.name]
    result = to_gltf(sod, binary=True)
    doc = result.document
    assert [n.name for n in doc.nodes[:len(sod.nodes)]] == [n.name for n in sod.nodes]  # then the view's copies
    assert all(n.extras.get("sod_view_of") is not None for n in doc.nodes[len(sod.nodes):])
    names = {n.name for n in sod.nodes}
    assert len(doc.animations) == sum(1 for c in sod.animation_channels or [] if len(c.keys) and c.node in names)
    for node, out in zip(sod.nodes, doc.nodes):
        if node.node_type in (NodeType.SPRITE, NodeType.EMITTER) or shown_mesh(sod, node) is None:
            assert out.mesh is None
        assert out.extras["sod_type"] != "mesh" or node.node_type == NodeType.MESH or node.mesh_name
    if sod.meshes is not None:  # 1.0: one glTF mesh per mesh of the list, shared by the nodes naming it
        assert len(doc.meshes) == len(sod.meshes)
        assert [m.extras["sod_name"] for m in doc.meshes] == [m.name for m in sod.meshes]


def test_validator_reports_a_broken_file(made_exports):
    report = _report(made_exports, "broken")
    assert report["errors"] > 0


@pytest.mark.parametrize("key", ["shuttle", "shuttle_193", "cruiser", "animated", "empty", "hostile", "polygons",
                                 "oldest"])
def test_made_up_files_validate(made_exports, key):
    for suffix in (".glb", ".gltf"):
        report = _report(made_exports, key + suffix)
        assert report["errors"] == 0, (key + suffix, report["messages"])
        assert report["warnings"] == 0, (key + suffix, report["messages"])


# --------------------------------------------------------------------------------------------
# what goes where


def test_shuttle_nodes_types_materials_and_mirror():
    sod = sodschema.load(SHUTTLE)
    doc = to_gltf(sod).document
    types = {n.name: n.extras["sod_type"] for n in doc.nodes}
    assert types["hp01"] == types["hp02"] == "hardpoint"
    assert types["engines"] == types["life"] == "damage point"
    assert types["redlight"] == types["greenlight"] == "sprite"
    assert types["e_exhaust"] == "emitter" and doc.nodes[6].extras["sod_emitter"] == "exhaust"
    assert types["Lod0"] == "lod" and types["m_hull"] == "mesh"
    assert doc.scenes[0].nodes == [0]
    assert doc.nodes[0].children == [1, 4, 8, 11]
    # hp01 sits at SOD (0, 0.6, 2.5); redlight at SOD (-2.1, 0.5, 1) is at glTF x = +2.1
    assert doc.nodes[2].translation == pytest.approx([0, 0.6, 2.5])
    assert doc.nodes[9].translation == pytest.approx([2.1, 0.5, 1])
    (material,) = doc.materials
    assert material.name == "shuttle_hull"
    assert material.pbrMetallicRoughness.baseColorFactor == pytest.approx([0.7, 0.7, 0.75, 1.0])
    assert material.pbrMetallicRoughness.roughnessFactor == pytest.approx((2 / 14) ** 0.5)
    assert material.doubleSided is False and material.extras["sod_texture"] == "shuttle"
    assert material.extras["sod_lighting_material"]["lighting_model"] == "phong"  # the contract writes the word


def _signed_volume(scene) -> float:
    """Sum of the signed volumes of every triangle in world space, about the centre of the model.

    Positive when the counter-clockwise (glTF front) side of the triangles faces outwards.
    """
    total = 0.0
    if scene.bounds is None:  # nothing drawn
        return total
    centre = scene.bounds.mean(axis=0)
    for mesh in scene.dump():
        v = mesh.triangles - centre
        total += float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum()) / 6
    return total


@pytest.mark.slow
def test_winding_fronts_face_outwards_in_the_corpus(exported):
    """SOD fronts are clockwise in a left-handed frame (reference 9.5): after the X mirror with
    the corner order kept, real ships are closed shells whose glTF fronts face outwards. The
    backgrounds (``Mbg*``: sky spheres seen from inside) face inwards and are left out."""
    keys = [k for k in exported["files"] if k.endswith(".glb") and "/" in k and "/Mbg" not in k]
    if not keys:
        pytest.skip("SOD_CORPUS is not set")
    volumes = [_signed_volume(trimesh.load(str(exported["files"][k]), force="scene", process=False)) for k in keys]
    closed = [v for v in volumes if v != 0]
    outward = sum(v > 0 for v in closed)
    assert outward >= 0.95 * len(closed), (outward, len(closed))


def test_cruiser_example_has_outward_fronts_and_its_counts(made_exports):
    """The project's own ship is wound like the real files: every part's glTF fronts face out."""
    path = made_exports["files"]["cruiser.glb"]
    scene = trimesh.load(str(path), force="scene", process=False)
    for name, mesh in scene.geometry.items():
        v = mesh.triangles - mesh.triangles.reshape(-1, 3).mean(axis=0)
        assert np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() > 0, name
    sod = made_exports["sods"]["cruiser"]
    assert _trimesh_counts(path)[:2] == expected_counts(sod)
    uv_split = sum(len(n.mesh.texcoords) != len(n.mesh.vertices) for n in sod.nodes if n.mesh is not None)
    assert uv_split > 0  # the seams need vertices split by texture coordinate


def test_matrix_conversion_is_a_mirror_of_the_sod_frame():
    m = identity_matrix()
    c, s = np.cos(0.3), np.sin(0.3)
    m[0], m[2], m[3] = (c, 0, -s), (s, 0, c), (1, 2, 3)
    g = mirror_matrix(m).reshape(4, 4).T  # column-major -> rows
    point = np.array([0.5, -1.0, 2.0])
    sod_world = point @ m[:3] + m[3]
    gltf_world = g @ np.append(point * [-1, 1, 1], 1.0)
    assert gltf_world[:3] == pytest.approx(sod_world * [-1, 1, 1])
    t, r, scale, residual = decompose(m)
    assert t[0] == pytest.approx([-1, 2, 3]) and scale[0] == pytest.approx([1, 1, 1]) and residual[0] < 1e-9
    assert np.linalg.norm(r[0]) == pytest.approx(1.0)


def _quaternion_written_out(m: list[list[float]]) -> tuple[list[float], int]:
    """The quaternion of one rotation matrix, the branch formulas in Python floats (and which
    branch: 0 by the trace, 1 to 3 by m00, m11, m22)."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = m
    trace = m00 + m11 + m22
    if trace > 0:
        s = 2.0 * math.sqrt(1.0 + trace)
        return [(m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, s / 4], 0
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        return [s / 4, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s], 1
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        return [(m01 + m10) / s, s / 4, (m12 + m21) / s, (m02 - m20) / s], 2
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        return [(m02 + m20) / s, (m12 + m21) / s, s / 4, (m10 - m01) / s], 3


def test_quaternions_and_rotation_matrices_are_the_written_out_formulas_to_the_bit():
    """The stacked forms (formulas gathered from tables) give each number the formula gives:
    random rotations, the 48 axis-aligned ones (each formula taken, signed zeros) and float32
    roundings of rotations (not quite orthogonal)."""
    from sodschema.gltf.contract import quaternions, rotation_matrices

    rng = np.random.default_rng(3)
    q = rng.normal(size=(400, 4))
    r = rotation_matrices(q)
    axes = np.array([np.diag(signs)[list(order)] for order in itertools.permutations(range(3))
                     for signs in itertools.product([-1.0, 1.0], repeat=3)])
    stack = np.concatenate([r, axes, r.astype("<f4").astype(np.float64)])
    got = quaternions(stack)
    taken = set()
    for m, row in zip(stack.tolist(), got):
        formula, branch = _quaternion_written_out(m)
        taken.add(branch)
        raw = np.array(formula)
        want = raw / np.sqrt(np.add.reduce(raw * raw))
        want = -want if want[3] < 0 else want
        assert row.tobytes() == want.tobytes(), m
    assert taken == {0, 1, 2, 3}  # every formula taken
    for row, m in zip(q, r):
        x, y, z, w = (row / np.sqrt(np.add.reduce(row * row))).tolist()
        want = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
        assert m.tobytes() == np.array(want).tobytes()


def test_animation_channel_becomes_a_looping_animation():
    result = to_gltf(_animated_sod())
    (animation,) = result.document.animations
    assert animation.name == "m_hull matrix"
    assert sorted(c.target.path for c in animation.channels) == ["rotation", "scale", "translation"]
    assert {c.target.node for c in animation.channels} == {13}
    times = result.document.accessors[animation.samplers[0].input]
    assert times.count == 5 and times.min == [0.0] and times.max == [2.0]
    assert any("no keys" in n for n in result.notes) and any("no node of that name" in n for n in result.notes)


def test_textures_found_case_insensitively_and_written_as_png(tmp_path):
    folder = tmp_path / "tex" / "deep"
    folder.mkdir(parents=True)
    pixels = Image.new("RGBA", (8, 4), (10, 20, 30, 128))
    pixels.putpixel((0, 0), (255, 0, 0, 255))
    pixels.save(folder / "SHUTTLE.TGA")
    sod = sodschema.load(SHUTTLE)
    out = tmp_path / "out"
    out.mkdir()
    result = save_gltf(sod, out / "s.gltf", textures=tmp_path / "tex")
    assert sorted(p.name for p in out.iterdir()) == ["s.bin", "s.gltf", "shuttle.png"]
    with Image.open(out / "shuttle.png") as png:
        assert png.format == "PNG" and png.size == (8, 4) and png.getpixel((0, 0)) == (255, 0, 0, 255)
    assert result.document.images[0].uri == "shuttle.png" and not result.notes
    glb = to_gltf(sod, binary=True, textures=tmp_path / "tex")
    assert glb.document.images[0].bufferView is not None and list(glb.files) == ["model.glb"]
    missing = to_gltf(sod, textures=tmp_path / "out")  # a folder without the texture
    assert any("no shuttle.tga" in n for n in missing.notes) and not missing.document.images
    with pytest.raises(NotADirectoryError):
        to_gltf(sod, textures=tmp_path / "nope")
    sod.nodes[13].mesh.texture = "ships\\Shuttle.tga"  # a folder part and an ending: still found
    found = to_gltf(sod, textures=tmp_path / "tex")
    assert len(found.document.images) == 1 and not found.notes
    assert found.document.materials[0].extras["sod_texture"] == "ships\\Shuttle.tga"
    assert "\\" not in found.document.images[0].uri and "/" not in found.document.images[0].uri


def test_hostile_texture_names_never_leave_the_output_folder(made_exports):
    exported = made_exports
    root = exported["root"]
    for suffix in ("glb", "gltf"):
        top = root / f"hostile{suffix}"
        written = sorted(p.relative_to(top) for p in top.rglob("*"))
        inner = [p for p in written if p != Path("inner")]
        assert all(p.parent == Path("inner") for p in inner), written
        assert not (root / "x").exists() and not Path("/abs.png").exists() and not (root / "y.png").exists()
    gltf = json.loads(exported["files"]["hostile.gltf"].read_text())
    uris = [img["uri"] for img in gltf["images"]]
    assert len(uris) == 4 and all("/" not in u and "\\" not in u and ":" not in u and not u.startswith(".")
                                  for u in uris)
    for name in os.listdir(exported["files"]["hostile.gltf"].parent):
        assert not any(ord(ch) < 32 for ch in name)


def test_model_without_geometry_has_no_buffer():
    result = to_gltf(Sod(nodes=[Node(name="root")]), binary=True)
    assert result.document.buffers == [] and result.files["model.glb"][:4] == b"glTF"


def test_bad_faces_and_values_are_left_out_and_noted():
    sod = sodschema.load(SHUTTLE)
    mesh = sod.nodes[13].mesh
    mesh.vertices[0] = np.nan
    faces = mesh.vertex_lighting_groups[0].faces.copy()
    faces[1, 0, 0] = 999
    mesh.vertex_lighting_groups[0].faces = faces
    sod.nodes[2].local_transform[0, 0] = np.inf
    result = to_gltf(sod)
    uses_v0 = int(np.count_nonzero(np.any(faces[:, :, 0] == 0, axis=1)))
    assert result.triangles == len(faces) - 1 - uses_v0
    notes = "\n".join(result.notes)
    assert "index out of range" in notes and "non-finite vertex" in notes and "non-finite transform" in notes
    assert result.document.nodes[2].extras["sod_notes"]


def test_made_up_old_files_export_their_polygons_fans_and_mesh_list(made_exports):
    """1.2 polygons of 3 to 5 corners become their fans; a 1.0 mesh shown by two nodes is one
    glTF mesh, one no node names a glTF mesh no node shows, a name of no mesh no mesh."""
    for key in ("polygons", "oldest"):
        sod = made_exports["sods"][key]
        report = _report(made_exports, key + ".glb")
        assert (report["vertices"], report["triangles"]) == expected_counts(sod), key
    doc = to_gltf(made_exports["sods"]["oldest"]).document
    assert [n.mesh for n in doc.nodes] == [0, 0, None, None]
    assert [m.extras["sod_name"] for m in doc.meshes] == ["shared", "spare"]
    assert doc.nodes[0].extras["sod_meshes"] == [{"name": "shared", "mesh": 0}, {"name": "spare", "mesh": 1}]
    assert doc.nodes[2].extras["sod_mesh_name"] == "nothing" and doc.nodes[0].extras["sod_node_type"] == 0
    assert len(doc.nodes[2].extras["sod_matrix"]) == 16  # a fourth column the TRS cannot hold
    polygons = to_gltf(made_exports["sods"]["polygons"]).document.meshes[0].extras
    assert polygons["sod_polygons"] == [4, 4, 4, 4, 4, 4, 3, 5, 2]
    assert polygons["sod_short_polygons"] == [{"index": 8, "corners": [16, 4, 0, 4]}]
    assert "sod_cull_type" not in polygons and "sod_end_indices" not in polygons


def _corpus_file(name: str) -> Path:
    root = corpus_root()
    if root is None:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    if not (root / name).is_file():
        pytest.fail(f"corpus file missing: {root / name}")
    return root / name


def test_a_1_4_default_material_is_lambert_and_its_byte_comes_back():
    """1.4 stores the lighting model plus one (reference 14.4): the Default material's byte 2 is
    lambert (not phong), 3 is phong, 1 constant; the glTF says the meaning, the import the byte."""
    sod = sodschema.load(_corpus_file("armada1/Default.SOD"))
    assert sod.version == "1.4"
    default = next(m for m in sod.lighting_materials if m.name == "Default")
    assert int(default.lighting_model) == 2
    mesh = next(n.mesh for n in sod.nodes if n.mesh is not None)
    phong = mesh.vertex_lighting_groups[0].lighting_material
    assert int(next(m for m in sod.lighting_materials if m.name == phong).lighting_model) == 3
    mesh.vertex_lighting_groups.append(VertexLightingGroup(  # a group lit with Default, to see its material
        lighting_material="Default", faces=mesh.vertex_lighting_groups[0].faces[:1].copy()))
    doc = to_gltf(sod).document
    listed = {e["name"]: e["lighting_model"] for e in doc.nodes[0].extras["sod_lighting_materials"]}
    assert listed == {phong: "phong", "Default": "lambert"}
    materials = {m.name: m for m in doc.materials}
    lambert = materials["Default"]
    assert lambert.pbrMetallicRoughness.roughnessFactor == 1.0 and not lambert.extensions
    assert lambert.extras["sod_lighting_material"]["lighting_model"] == "lambert"
    assert materials[phong].pbrMetallicRoughness.roughnessFactor < 1.0
    sod.lighting_materials[0].lighting_model = 1
    doc = to_gltf(sod).document
    assert "KHR_materials_unlit" in {m.name: m for m in doc.materials}[phong].extensions  # 1 is constant in 1.4
    back = from_gltf(to_gltf(sod, binary=True).files["model.glb"]).sod
    assert sodschema.build(back) == sodschema.build(sod)  # the bytes as stored


def test_lighting_models_map_to_materials():
    sod = sodschema.load(SHUTTLE)
    sod.lighting_materials[0].lighting_model = LightingModel.CONSTANT
    doc = to_gltf(sod).document
    assert "KHR_materials_unlit" in doc.materials[0].extensions and doc.extensionsUsed == ["KHR_materials_unlit"]
    sod.lighting_materials = []
    doc = to_gltf(sod).document
    assert doc.materials[0].extras["sod_lighting_material_missing"] is True


# --------------------------------------------------------------------------------------------
# the default scene is the game's view; the whole model stays in the file


def test_the_default_scene_is_the_game_view_and_scene_1_holds_every_node(exported):
    sod = exported["sods"]["cruiser"]
    shown = game_view(sod)
    assert len(shown) < len(sod.nodes)  # the cruiser has two levels of detail
    for suffix in (".glb", ".gltf"):
        assert _report(exported, "cruiser" + suffix)["errors"] == 0
        assert _report(exported, "cruiser_view" + suffix)["errors"] == 0
    doc = to_gltf(sod).document
    assert doc.scene == 0 and len(doc.scenes) == 2
    view, everything = doc.scenes
    assert view.extras == {"sod_view": "game"} and everything.nodes == [0]
    copies = doc.nodes[len(sod.nodes):]
    assert sorted(c.extras["sod_view_of"] for c in copies) == shown
    assert all(c.mesh == doc.nodes[c.extras["sod_view_of"]].mesh for c in copies)
    assert not any(c.name.endswith("_lod1") for c in copies if c.mesh is not None)

    def walk(index: int) -> list[int]:
        return [index] + [i for c in doc.nodes[index].children for i in walk(c)]

    assert sorted(i for top in view.nodes for i in walk(top)) == list(range(len(sod.nodes), len(doc.nodes)))
    assert sorted(i for top in everything.nodes for i in walk(top)) == list(range(len(sod.nodes)))
    for suffix in (".glb", ".gltf"):  # the import reads the scene of the nodes themselves
        back = load_gltf(exported["files"]["cruiser" + suffix]).sod
        assert sodschema.build(back) == sodschema.build(sod), suffix


def test_trimesh_sees_the_game_view_in_the_default_scene(exported):
    sod = exported["sods"]["cruiser"]
    lo, hi = expected_bounds(sod, set(game_view(sod)))
    _, _, scene = _trimesh_counts(exported["files"]["cruiser.glb"])
    assert np.allclose(scene.bounds, [lo, hi], atol=1e-4)
    lod1 = sum(len(g.faces) for n in sod.nodes if n.mesh is not None and n.name.endswith("_lod1")
               for g in n.mesh.vertex_lighting_groups)
    drawn = sum(len(scene.geometry[name].faces) for name in scene.graph.nodes_geometry
                for name in [scene.graph[name][1]])
    assert drawn == expected_counts(sod)[1] - lod1


def test_view_only_holds_the_view_alone_and_a_full_view_writes_one_scene(exported):
    sod = exported["sods"]["cruiser"]
    alone = to_gltf(sod, view_only=True).document
    assert len(alone.scenes) == 1 and len(alone.nodes) == len(game_view(sod))
    assert not any(n.name.endswith("_lod1") for n in alone.nodes)
    every = to_gltf(sod, lod="all", overlays=True).document
    assert len(every.scenes) == 1 and len(every.nodes) == len(sod.nodes)
    one = to_gltf(sod, lod=1, view_only=True).document
    assert {n.name for n in one.nodes if n.mesh is not None} == {
        n.name for n in sod.nodes if n.mesh is not None and n.name.endswith("_lod1")}
    shuttle = to_gltf(exported["sods"]["shuttle"]).document  # one level, no overlays: one scene
    assert len(shuttle.scenes) == 1


def test_convert_lod_and_overlays_write_a_view_alone(tmp_path, capsys):
    from sodschema.cli import main

    cruiser = REPO / "examples" / "cruiser.sod"
    assert main(["convert", str(cruiser), "--to", "glb", "-o", str(tmp_path / "full.glb")]) == 0
    assert main(["convert", str(cruiser), "--to", "glb", "--lod", "best", "-o", str(tmp_path / "view.glb")]) == 0
    assert main(["convert", str(cruiser), "--to", "glb", "--lod", "1", "--overlays", "-o", str(tmp_path / "far.glb")]) == 0
    full, view, far = (from_gltf((tmp_path / n).read_bytes()).sod for n in ("full.glb", "view.glb", "far.glb"))
    sod = sodschema.load(cruiser)
    assert sodschema.build(full) == sodschema.build(sod)
    assert [n.name for n in view.nodes] == [sod.nodes[i].name for i in game_view(sod)]
    assert all(n.name.endswith("_lod1") for n in far.nodes if n.mesh is not None)
    out = capsys.readouterr().out
    assert "(view only, " in out
