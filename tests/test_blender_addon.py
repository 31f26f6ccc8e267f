"""The Blender add-on (``sodschema.blender``) in the Blenders it is for: Debian's Blender 3.4
(the ``blender`` program) and Blender 4.5 LTS as a Python module (``bpy`` in a virtual
environment of its own: ``SOD_BPY_PYTHON`` names its python, else ``.ci/bpy45/bin/python``).

Each Blender runs once for this module (starting one is the slow part): ``tests/blender/
sod_addon.py`` imports every corpus file and exports it again, makes the edits of
``tests/blender/edits.py`` and builds a ship from nothing. What it wrote is checked here:
untouched files come back byte for byte; an edited file is the original with that edit made in
Python, byte for byte; the new ship passes ``sod validate``. Without a Blender these tests
skip, saying why; under ``CI`` (which installs both) they fail.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import corpus_files, corpus_root
from conftest import missing_tool as _missing

import sodschema
from sodschema.cli.commands.blender import blender_environment, stage
from sodschema.format.model import Node, NodeType
from sodschema.semantics.scene import Role, game_view, node_role, world_matrices

HERE = Path(__file__).resolve().parent
SCRIPT = HERE / "blender" / "sod_addon.py"
BLENDERS = ("3.4", "4.5")

MOVE = ("armada1/Fbase.sod", "fleetops/fed_intrepidT.SOD")
"""Files edited in Blender: a vertex moved and a material's colour changed."""
RETYPE = "armada1/Fbattle.sod"
"""Renamed and retyped nodes; a hidden level of detail deleted (a file with animation)."""
KEYED = "armada1/Fmining.sod"
"""A keyframe moved in Blender (a file whose matrix channels hold many keys)."""
ADD = "fleetops/fed_intrepidT.SOD"
"""A hardpoint and a mesh added; node and material properties set as the panels do."""


def _bpy_python() -> str:
    from conftest import bpy_python

    return bpy_python()  # SOD_BPY_PYTHON, else .ci/bpy45 (made by the test session on first use)


def run_blender(which: str, jobs: list[dict], root: Path) -> str:
    """Run ``jobs`` through ``sod_addon.py`` in one Blender; its output."""
    vendor = stage(root / "addon") / "vendor"
    jobs_file = root / "jobs.json"
    jobs_file.write_text(json.dumps(jobs))
    if which == "3.4":
        blender = shutil.which("blender")
        if blender is None:
            _missing("Blender is not on PATH (apt-get install blender python3-numpy): Blender 3.4 tests skipped")
        command = [blender, "-b", "--factory-startup", "--python-exit-code", "1", "--python", str(SCRIPT), "--", str(jobs_file)]
        env = blender_environment(blender)
    else:
        command = [_bpy_python(), str(SCRIPT), "--", str(jobs_file)]
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
        env["SOD_HARD_EXIT"] = "1"
    env["SOD_ADDON_PATH"] = str(vendor)
    env["OMP_NUM_THREADS"] = "1"
    proc = subprocess.run(command, capture_output=True, text=True, env=env, timeout=1800, stdin=subprocess.DEVNULL)
    if proc.returncode != 0:
        pytest.fail(f"Blender {which} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return proc.stdout


def _files() -> list:
    params = corpus_files(supported=None)
    return [p.values[0] for p in params if p.values[0] is not None]


def _stem(name: str) -> str:
    return name.replace("/", "__")


def mesh_node_of(name: str) -> int:
    sod = sodschema.load(corpus_root() / name)
    return next(i for i, n in enumerate(sod.nodes) if n.mesh is not None and len(n.mesh.vertices))


def _hardpoint_parent(sod: sodschema.Sod) -> int:
    return next(i for i, n in enumerate(sod.nodes) if n.parent == "")


def edit_jobs(root: Path) -> dict[str, dict]:
    """The edit jobs by key, each ``{"job": ..., "file": corpus name}``."""
    base = corpus_root()
    assert base is not None
    jobs: dict[str, dict] = {}

    def add(key: str, name: str, steps: list[dict], version: str | None = None, export: dict | None = None) -> None:
        jobs[key] = {"file": name, "job": {"in": str(base / name), "out": str(root / f"{key}.sod"), "edit": steps,
                                           "version": version, "report": str(root / f"{key}.json"),
                                           "export": export or {}}}

    for name in MOVE:
        sod = sodschema.load(base / name)
        target = next(i for i, n in enumerate(sod.nodes) if n.mesh is not None and len(n.mesh.vertices)
                      and any(len(g.faces) for g in n.mesh.vertex_lighting_groups))
        used = next(g.lighting_material for g in sod.nodes[target].mesh.vertex_lighting_groups if len(g.faces))
        material = next(k for k, m in enumerate(sod.lighting_materials) if m.name == used)
        add(f"move-{_stem(name)}", name, [{"do": "move_vertex", "index": target, "vertex": 0, "by": [0.25, -0.5, 0.75]},
                                          {"do": "base_colour", "material_index": material, "rgb": [0.125, 0.625, 0.25]}])
    sod = sodschema.load(base / RETYPE)
    counts: dict[str, int] = {}
    for n in sod.nodes:
        counts[n.name] = counts.get(n.name, 0) + 1
    renamed = next(i for i, n in enumerate(sod.nodes) if counts[n.name] == 1 and any(m.parent == n.name for m in sod.nodes))
    retyped = next(i for i, n in enumerate(sod.nodes) if n.node_type == NodeType.NULL and n.name.lower().startswith("hp"))
    emitter = next(i for i, n in enumerate(sod.nodes) if n.node_type == NodeType.EMITTER)
    add("rename", RETYPE, [{"do": "rename", "index": renamed, "to": "renamed_node"},
                           {"do": "set_node", "index": retyped, "node_type": int(NodeType.SPRITE)},
                           {"do": "set_node", "index": emitter, "emitter": "other_emitter"}])
    keyed = sodschema.load(base / KEYED)
    channel = next(c for c in keyed.animation_channels if c.channel_type == 0 and len(c.keys) >= 3)
    animated = next(i for i, n in enumerate(keyed.nodes) if n.name == channel.node)
    add("keyframe", KEYED, [{"do": "move_key", "index": animated, "path": "location", "axis": 0, "key": 1, "by": 0.5}])
    add("earlier-keys", KEYED, [{"do": "earlier_keys", "index": animated},
                                {"do": "move_key", "index": animated, "path": "location", "axis": 0, "key": 1, "by": 0.5}])
    add("cleared", KEYED, [{"do": "clear_keys", "index": animated}])
    add("unkeyed", KEYED, [{"do": "move", "index": animated, "by": [1.0, 0.0, 0.0]}])
    add("version", MOVE[0], [], version="1.8")
    add("reopened", KEYED, [{"do": "save_and_open", "path": str(root / "reopened.blend")}])
    add("edit-mode", ADD, [{"do": "edit_mode", "index": mesh_node_of(ADD)}])
    add("stray", ADD, [{"do": "new_object", "name": "stray"}, {"do": "new_object", "name": "stray cube", "kind": "MESH"}])
    lod = next(i for i, n in enumerate(sod.nodes) if n.name == "lod0")
    add("delete-lod", RETYPE, [{"do": "delete_tree", "index": lod}])
    add("add", ADD, [{"do": "add_hardpoint", "parent": _hardpoint_parent(sodschema.load(base / ADD)), "name": "hp_added",
                      "location": [1.0, 2.0, 3.0]},
                     {"do": "add_mesh", "parent": _hardpoint_parent(sodschema.load(base / ADD)), "name": "box", "size": 2.0}])
    sod = sodschema.load(base / ADD)
    mesh_node = next(i for i, n in enumerate(sod.nodes) if n.mesh is not None)
    add("panel", ADD, [{"do": "set_node", "index": mesh_node, "texture_material": "additive", "cull_type": 1 - int(sod.nodes[mesh_node].mesh.cull_type),
                        "texture": "other_texture"},
                       {"do": "set_material", "material_index": 0, "specular_power": 7.5, "ambient": [0.25, 0.5, 0.125],
                        "extra": 1 - int(sod.lighting_materials[0].extra)}],
        export={"textures": str(base / "textures" / "armada1")})
    scaled = sodschema.load(base / SCALED)
    leaf = hardpoint_of(scaled)
    group = next(i for i, n in enumerate(scaled.nodes) if n.name.lower() == "hardpoints")
    add("scale-empty", SCALED, [{"do": "scale", "index": leaf, "by": [2.0, 2.0, 2.0]}])
    add("scale-group", SCALED, [{"do": "scale", "index": group, "by": [2.0, 2.0, 2.0]}])
    names = root / "names.sod"
    sodschema.save(names_model(), names)
    jobs["rename-taken"] = {"file": None, "job": {
        "in": str(names), "out": str(root / "rename-taken.sod"), "report": str(root / "rename-taken.json"),
        "edit": [{"do": "rename", "index": 1, "to": "REDSTROBE_03"}, {"do": "copy", "index": 3, "rename": 2}],
        "version": None, "export": {}}}
    return jobs


SCALED = "armada1/Kturret.SOD"
"""A 1.6 file (channels without keys) whose ``hardpoints`` node holds empties alone: one of
them scaled, then the ``hardpoints`` node scaled."""

VIEW = "armada1/Fbattle.sod"
"""Imported with the stock textures; its game view, levels of detail and hardpoints checked."""


def names_model() -> sodschema.Sod:
    """Names Blender cannot hold as they are: longer than its 63 bytes (in characters, and in
    UTF-8 bytes only), repeated (as sprites are in real files), with a NUL."""
    nodes = [Node(name="ship"), Node(name="x" * 100, parent="ship"), Node(name="\xe9" * 40, parent="ship"),
             Node(name="redstrobe_03", parent="ship", node_type=NodeType.SPRITE),
             Node(name="redstrobe_03", parent="ship", node_type=NodeType.SPRITE), Node(name="a\x00b", parent="ship")]
    return sodschema.Sod(version="1.8", nodes=nodes)


def broken_model() -> sodschema.Sod:
    """A face that indexes past the vertices and the texture coordinates (``sod validate``'s
    M201, M202): no Blender face can hold it."""
    from sodschema.format.model import Mesh, VertexLightingGroup

    faces = [[[0, 0], [1, 0], [2, 0]], [[0, 0], [1, 0], [9, 5]]]
    mesh = Mesh(vertices=np.eye(3, dtype="<f4"), texcoords=np.zeros((1, 2), "<f4"),
                vertex_lighting_groups=[VertexLightingGroup(lighting_material="", faces=faces)])
    return sodschema.Sod(version="1.8", nodes=[Node(name="n", node_type=NodeType.MESH, mesh=mesh)])


@pytest.fixture(scope="module", params=BLENDERS)
def blender_run(request, tmp_path_factory):
    """Every corpus file, the edits and the new ship through one Blender; per job what it wrote."""
    if corpus_root() is None:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    which = request.param
    root = tmp_path_factory.mktemp(f"blender{which}")
    files = _files()
    assert files, f"no corpus files at {corpus_root()}"
    jobs = []
    hardpoints = []
    for f in files:  # each file exported untouched, then with its first hardpoint moved
        job = {"in": str(f.path), "out": str(root / f"{_stem(f.name)}.sod")}
        h = hardpoint_of(sodschema.load(f.path))
        if h is not None:
            hardpoints.append((f, h))
            job["then"] = [{"edit": [{"do": "move", "index": h, "by": HARDPOINT_MOVE}],
                            "out": str(root / f"{_stem(f.name)}-hardpoint.sod")}]
        jobs.append(job)
    edits = edit_jobs(root)
    jobs += [e["job"] for e in edits.values()]
    properties = property_jobs(root, files)
    jobs += [e["job"] for e in properties.values()]
    new = new_scene_jobs(root, properties)
    jobs += list(new.values())
    jobs.append({"in": None, "out": str(root / "ship-default.sod"), "edit": [{"do": "new_ship", "image": str(root / "ship_hull.png")}]})
    for version in ("1.8", "1.93"):
        jobs.append({"in": None, "out": str(root / f"ship-{version}.sod"), "version": version,
                     "edit": [{"do": "new_ship", "image": str(root / "ship_hull.png")}], "report": str(root / f"ship-{version}.json")})
    jobs.append({"in": None, "out": str(root / "snowman.sod"), "edit": [{"do": "new_object", "name": "Ship \u2603"}]})
    (root / "big.sod").write_bytes(b"kept")  # a file the refused export must leave as it is
    jobs.append({"in": None, "out": str(root / "big.sod"), "edit": [{"do": "new_grid", "name": "big", "segments": 256}]})
    names = root / "names.sod"
    sodschema.save(names_model(), names)
    jobs.append({"in": str(names), "out": str(root / "names-again.sod")})
    jobs.append({"in": str(names), "out": str(root / "names-renamed.sod"), "edit": [{"do": "rename", "index": 1, "to": "short"}]})
    broken = root / "broken.sod"
    sodschema.save(broken_model(), broken)
    jobs.append({"in": str(broken), "out": str(root / "broken-again.sod")})
    textures = corpus_root() / "textures" / "armada1"
    jobs.append({"in": str(corpus_root() / VIEW), "out": str(root / "view.sod"), "import": {"textures": str(textures)},
                 "report": str(root / "view.json")})
    log = run_blender(which, jobs, root)
    status = {}
    for line in log.splitlines():
        m = re.match(r"SODJOB (ok|error) (.*?)(?: ([0-9.]+)|: .*)$", line)
        if m:
            status[m.group(2)] = (m.group(1), float(m.group(3) or 0), line)
    return {"which": which, "root": root, "files": files, "edits": edits, "status": status, "log": log,
            "properties": properties, "hardpoints": hardpoints, "new": new}


def _written(run, out: str) -> bytes:
    state = run["status"].get(out)
    assert state is not None and state[0] == "ok", f"Blender {run['which']}: {state[2] if state else 'no job line'}"
    path = Path(out)
    assert path.is_file(), f"Blender {run['which']} wrote no {path.name}"
    return path.read_bytes()


def test_every_corpus_file_comes_back_byte_for_byte(blender_run):
    """Import, export, nothing edited: the same bytes, for every corpus file of every version."""
    same, different = [], []
    for f in blender_run["files"]:
        out = str(blender_run["root"] / f"{_stem(f.name)}.sod")
        (same if _written(blender_run, out) == f.read() else different).append(f.name)
    versions: dict[str, int] = {}
    for f in blender_run["files"]:
        if f.name in same:
            versions[f.version] = versions.get(f.version, 0) + 1
    assert different == [], f"Blender {blender_run['which']}: {len(same)} same, {len(different)} differ: {different[:10]}"
    assert len(same) == len(blender_run["files"]) and len(versions) >= 8, versions


def _edit(run, key: str) -> tuple[sodschema.Sod, bytes, dict]:
    entry = run["edits"][key]
    data = _written(run, entry["job"]["out"])
    report = json.loads(Path(entry["job"]["report"]).read_text())
    return sodschema.load(Path(entry["job"]["in"])), data, report


@pytest.mark.parametrize("name", MOVE)
def test_a_moved_vertex_and_a_changed_colour_arrive_and_nothing_else_changes(blender_run, name):
    original, data, _ = _edit(blender_run, f"move-{_stem(name)}")
    steps = blender_run["edits"][f"move-{_stem(name)}"]["job"]["edit"]
    move, colour = steps
    expected = sodschema.load(blender_run["edits"][f"move-{_stem(name)}"]["job"]["in"])
    vertices = np.array(expected.nodes[move["index"]].mesh.vertices, dtype="<f4")
    dx, dy, dz = move["by"]
    delta = (-dx, dz, -dy)  # Blender's axes to the game's
    vertices[0] = [np.float32(float(v) + d) for v, d in zip(vertices[0], delta)]
    expected.nodes[move["index"]].mesh.vertices = vertices
    expected.lighting_materials[colour["material_index"]].diffuse = np.array(colour["rgb"], dtype="<f4")
    assert sodschema.build(expected) != sodschema.build(original)
    assert data == sodschema.build(expected)


def test_a_renamed_and_a_retyped_node_arrive_and_nothing_else_changes(blender_run):
    _, data, _ = _edit(blender_run, "rename")
    job = blender_run["edits"]["rename"]["job"]
    rename, retype, emitter = job["edit"]
    expected = sodschema.load(job["in"])
    old = expected.nodes[rename["index"]].name
    expected.nodes[rename["index"]].name = rename["to"]
    for n in expected.nodes:
        if n.parent == old:
            n.parent = rename["to"]
    for c in [*(expected.animation_channels or []), *(expected.animation_references or [])]:
        if c.node == old:
            c.node = rename["to"]
    expected.nodes[retype["index"]].node_type = NodeType(retype["node_type"])
    expected.nodes[emitter["index"]].emitter = emitter["emitter"]
    assert data == sodschema.build(expected)


def test_a_deleted_level_of_detail_leaves_with_its_nodes_alone(blender_run):
    _, data, _ = _edit(blender_run, "delete-lod")
    job = blender_run["edits"]["delete-lod"]["job"]
    expected = sodschema.load(job["in"])
    top = job["edit"][0]["index"]
    tree = {t.index: t for root in expected.tree() for _, t in root.walk()}
    gone = {t.index for _, t in tree[top].walk()}
    names_gone = {expected.nodes[i].name for i in gone} - {n.name for i, n in enumerate(expected.nodes) if i not in gone}
    expected.nodes = [n for i, n in enumerate(expected.nodes) if i not in gone]
    expected.animation_channels = [c for c in expected.animation_channels if c.node not in names_gone]
    assert len(gone) > 1
    assert data == sodschema.build(expected)


def test_an_added_hardpoint_and_mesh_are_new_nodes_after_the_files_own(blender_run):
    original, data, report = _edit(blender_run, "add")
    back = sodschema.parse(data)
    job = blender_run["edits"]["add"]["job"]
    hardpoint, box = job["edit"]
    parent = original.nodes[hardpoint["parent"]].name
    added = back.nodes[len(original.nodes):]
    assert [(n.name, n.parent, n.node_type) for n in added] == [
        ("box", parent, NodeType.MESH), ("hp_added", parent, NodeType.NULL)]
    rest = sodschema.parse(data)
    rest.nodes = rest.nodes[:len(original.nodes)]
    rest.lighting_materials = rest.lighting_materials[:len(original.lighting_materials)]
    assert sodschema.build(rest) == sodschema.build(original)
    hp = added[1]
    x, y, z = hardpoint["location"]
    assert np.allclose(np.asarray(hp.local_transform)[3], (-x, z, -y), atol=1e-5)
    assert np.allclose(np.asarray(hp.local_transform)[:3], np.eye(3), atol=1e-6)
    mesh = added[0].mesh
    assert len(mesh.vertices) == 8 and sum(len(g.faces) for g in mesh.vertex_lighting_groups) == 12
    assert np.allclose(np.abs(mesh.vertices), box["size"] / 2, atol=1e-6)
    from sodschema.semantics.checks import validate

    assert [f for f in validate(back) if f.severity == "error"] == []


def test_panel_properties_arrive_in_the_file(blender_run):
    _, data, _ = _edit(blender_run, "panel")
    job = blender_run["edits"]["panel"]["job"]
    node_step, material_step = job["edit"]
    expected = sodschema.load(job["in"])
    mesh = expected.nodes[node_step["index"]].mesh
    mesh.texture_material = node_step["texture_material"]
    mesh.cull_type = node_step["cull_type"]
    mesh.textures[0].name = node_step["texture"]
    m = expected.lighting_materials[material_step["material_index"]]
    m.specular_power = np.float32(material_step["specular_power"])
    m.ambient = np.array(material_step["ambient"], dtype="<f4")
    m.extra = material_step["extra"]
    assert data == sodschema.build(expected)


@pytest.mark.parametrize("version", ["1.8", "1.93"])
def test_a_ship_built_in_blender_exports_and_validates(blender_run, version, tmp_path):
    out = blender_run["root"] / f"ship-{version}.sod"
    data = _written(blender_run, str(out))
    report = json.loads((blender_run["root"] / f"ship-{version}.json").read_text())
    sod = sodschema.parse(data)
    assert sod.version == version
    from sodschema.cli import main

    assert main(["validate", "-q", str(out)]) == 0
    objects = {name: e for name, e in report["objects"].items() if e["type"] in ("MESH", "EMPTY")}
    assert {n.name for n in sod.nodes} == set(objects)
    by_name = {n.name: i for i, n in enumerate(sod.nodes)}
    worlds = world_matrices(sod)
    size = 4.0
    for name, entry in objects.items():
        i = by_name[name]
        node = sod.nodes[i]
        assert node.parent == (entry["parent"] or ""), name
        x, y, z = entry["world_position"]
        assert np.allclose(worlds[i][3, :3], (-x, z, -y), atol=1e-4 * size), name
        if entry["type"] == "MESH":
            assert node.node_type == NodeType.MESH
            assert sum(len(g.faces) for g in node.mesh.vertex_lighting_groups) == entry["triangles"], name
            corners = np.c_[np.asarray(node.mesh.vertices, dtype=np.float64), np.ones(len(node.mesh.vertices))] @ worlds[i]
            low, high = np.array(entry["bounds"][0]), np.array(entry["bounds"][1])
            blender = np.stack([-corners[:, 0], -corners[:, 2], corners[:, 1]], axis=1)  # the game's axes to Blender's
            assert np.allclose(blender.min(axis=0), low, atol=1e-4 * size), name
            assert np.allclose(blender.max(axis=0), high, atol=1e-4 * size), name
            used = sorted({g.lighting_material for g in node.mesh.vertex_lighting_groups if len(g.faces)})
            assert used == entry["materials"], name
        else:
            assert node.node_type == NodeType.NULL
    saucer = sod.nodes[by_name["saucer"]].mesh
    assert (saucer.texture if saucer.texture is not None else saucer.textures[0].name) == "ship_hull"
    engine = next(m for m in sod.lighting_materials if m.name == "engine_glow")
    assert np.allclose(engine.diffuse, [0.9, 0.5, 0.1], atol=1e-6)
    for n in sod.nodes:  # scale and shear are in the vertices: every transform is a rotation
        rows = np.asarray(n.local_transform, dtype=np.float64)[:3]
        assert np.allclose(rows @ rows.T, np.eye(3), atol=1e-5), n.name


def test_a_name_latin1_cannot_hold_writes_nothing_and_says_which_object(blender_run):
    out = blender_run["root"] / "snowman.sod"
    assert not out.exists()
    log = blender_run["log"]
    assert re.search(r"not written: object 'Ship \u2603'.*U\+2603", log), log[-2000:]


def test_names_blender_cannot_hold_are_kept_and_a_rename_wins(blender_run):
    original = sodschema.build(names_model())
    assert _written(blender_run, str(blender_run["root"] / "names-again.sod")) == original
    expected = names_model()
    expected.nodes[1].name = "short"
    assert _written(blender_run, str(blender_run["root"] / "names-renamed.sod")) == sodschema.build(expected)


def test_the_game_view_shows_the_most_detailed_level_and_hides_the_rest(blender_run):
    sod = sodschema.load(corpus_root() / VIEW)
    assert _written(blender_run, str(blender_run["root"] / "view.sod")) == (corpus_root() / VIEW).read_bytes()
    report = json.loads((blender_run["root"] / "view.json").read_text())
    by_index = {e["index"]: e for e in report["objects"].values()}
    shown = set(game_view(sod))
    roles = {t.index: node_role(t) for root in sod.tree() for _, t in root.walk()}
    assert len(by_index) == len(sod.nodes)
    for i, node in enumerate(sod.nodes):
        entry = by_index[i]
        assert entry["sod_name"] == node.name
        assert entry["hidden"] == (i not in shown), (i, node.name, entry["collections"])
        if roles[i] == Role.HARDPOINT:
            assert entry["display"] == "SINGLE_ARROW" and entry["show_name"], node.name
    assert any("other LODs" in c for e in by_index.values() for c in e["collections"])
    images = {name.lower() for e in by_index.values() for name in e["images"]}
    textures = {n.mesh.texture.lower() for n in sod.nodes if n.mesh is not None and n.mesh.texture}
    assert images and {Path(i).stem for i in images} <= textures


@pytest.mark.parametrize("key", ["keyframe", "earlier-keys"])
def test_a_moved_keyframe_changes_that_key_alone(blender_run, key):
    """Also in a scene keyed as the add-on's earlier imports keyed it (Blender's float32 split
    of each matrix, which differs in the last bits from the float64 one for most keys)."""
    original, data, _ = _edit(blender_run, key)
    back = sodschema.parse(data)
    step = blender_run["edits"][key]["job"]["edit"][-1]
    name = original.nodes[step["index"]].name
    c = next(k for k, ch in enumerate(original.animation_channels) if ch.node == name)
    old, new = np.asarray(original.animation_channels[c].keys), np.asarray(back.animation_channels[c].keys)
    assert old.shape == new.shape
    changed = [k for k in range(len(old)) if old[k].tobytes() != new[k].tobytes()]
    assert changed == [step["key"]]
    moved = new[step["key"]] - old[step["key"]]
    assert np.allclose(moved[3], (-step["by"], 0.0, 0.0), atol=1e-5)  # Blender's +x is the game's -x
    assert np.allclose(moved[:3], 0.0, atol=1e-5)
    back.animation_channels[c].keys = old
    assert sodschema.build(back) == sodschema.build(original)


def test_an_export_in_another_version_is_the_version_conversion(blender_run):
    from sodschema.semantics.versionconv import convert_version

    original, data, _ = _edit(blender_run, "version")
    assert original.version != "1.8"
    assert data == sodschema.build(convert_version(original, "1.8")[0])


def test_a_ship_made_in_blender_is_written_as_1_8_unless_asked(blender_run):
    assert sodschema.parse(_written(blender_run, str(blender_run["root"] / "ship-default.sod"))).version == "1.8"


def test_a_face_blender_cannot_hold_is_left_out_of_blender_and_kept_in_the_file(blender_run):
    assert _written(blender_run, str(blender_run["root"] / "broken-again.sod")) == sodschema.build(broken_model())


def test_objects_that_are_not_part_of_the_ship_are_left_out(blender_run):
    """An object elsewhere in the scene (Blender's default cube, a camera rig) is not written:
    only what is in the ship's collection or below its objects."""
    original, data, _ = _edit(blender_run, "stray")
    assert data == sodschema.build(original)
    assert re.search(r"objects 'stray', 'stray cube' left out|objects 'stray cube', 'stray' left out", blender_run["log"])


def test_with_a_texture_folder_the_export_runs_the_mod_check(blender_run):
    """The panel job exports with the stock texture folder, in which the texture it names does not exist."""
    _edit(blender_run, "panel")
    assert re.search(r"X701 .*other_texture", blender_run["log"]), blender_run["log"][-3000:]


@pytest.mark.parametrize("key", ["reopened", "edit-mode"])
def test_saving_the_blend_file_or_entering_edit_mode_changes_nothing(blender_run, key):
    """The hints live in the .blend file (saved and opened again, keyframes too), and a trip
    through edit mode that edits nothing leaves the mesh as the file has it."""
    original, data, _ = _edit(blender_run, key)
    assert data == sodschema.build(original)


def test_unregister_takes_everything_away(blender_run):
    assert "SODUNREGISTER ok" in blender_run["log"], [x for x in blender_run["log"].splitlines() if "SODUNREGISTER" in x]


def test_a_count_over_65535_writes_nothing_and_says_which_object(blender_run):
    assert (blender_run["root"] / "big.sod").read_bytes() == b"kept"
    assert "not written: object 'big': 66,049 vertices; a SOD mesh holds at most 65,535" in blender_run["log"]


# ------------------------------------------------------------------ every edit, every version

PROPERTIES = ("location", "rotation", "scale", "parent", "name", "node_type", "visibility", "vertices", "faces",
              "uvs", "material_slot", "material_values", "texture", "texture_material", "cull_type", "keyframes")
"""What the import shows or Blender lets a user change, one edit each."""
VERSIONS = ("1.0", "1.2", "1.4", "1.5", "1.6", "1.7", "1.8", "1.93")
CANNOT = {**{("texture_material", v): "texture material" for v in ("1.0", "1.2", "1.4", "1.5", "1.6")},
          **{("cull_type", v): "cull type" for v in ("1.0", "1.2")},
          **{("keyframes", v): "keyframes cannot be written" for v in ("1.0", "1.2")},
          ("material_slot", "1.0"): "name no lighting material", ("material_values", "1.0"): "name no lighting material"}
"""Edits a version cannot hold: the export refuses them, naming the object and why, and writes nothing."""
HARDPOINT_MOVE = [0.5, -0.25, 1.0]
"""Blender's axes; the game's are (-x, z, -y)."""
FPS = 24.0
"""The frame rate of Blender's factory settings, which the tests run with."""


def _game(d) -> np.ndarray:
    x, y, z = d
    return np.array([-x, z, -y], dtype=np.float64)


def _leaf_mesh(sod: sodschema.Sod) -> int | None:
    """The first node that shows a mesh of two faces or more and has no children."""
    from sodschema.semantics.scene import mesh_groups, node_mesh

    parents = {n.parent for n in sod.nodes}
    for i, n in enumerate(sod.nodes):
        m = node_mesh(sod, n)
        if m is not None and n.name not in parents and sum(len(g.faces) for g in mesh_groups(m)) >= 2:
            return i
    return None


def property_files(files) -> dict[str, tuple]:
    """Per version, the smallest corpus file of two nodes or more with a leaf mesh: (file, mesh node)."""
    chosen: dict[str, tuple] = {}
    for f in sorted(files, key=lambda f: (f.size, f.name)):
        if f.version in chosen:
            continue
        sod = sodschema.load(f.path)
        m = _leaf_mesh(sod) if len(sod.nodes) >= 2 else None
        if m is not None:
            chosen[f.version] = (f, m)
    return chosen


def _ancestors(sod: sodschema.Sod, i: int) -> set[int]:
    by_name = {n.name: k for k, n in reversed(list(enumerate(sod.nodes)))}
    out: set[int] = set()
    k = by_name.get(sod.nodes[i].parent)
    while k is not None and k not in out:
        out.add(k)
        k = by_name.get(sod.nodes[k].parent)
    return out


def _new_parent(sod: sodschema.Sod, m: int) -> int | None:
    """Another node to move the mesh below (a sibling or a cousin), else none (the mesh a root)."""
    up = _ancestors(sod, m)
    direct = next((k for k, n in enumerate(sod.nodes) if n.name == sod.nodes[m].parent), None)
    return next((k for k in range(len(sod.nodes)) if k != m and k != direct and k not in up
                 and sod.nodes[k].name not in {n.name for i, n in enumerate(sod.nodes) if i != k}), None)


def _retyped(sod: sodschema.Sod, m: int) -> int:
    return next((k for k, n in enumerate(sod.nodes) if int(n.node_type) == int(NodeType.NULL) and not n.mesh_name), m)


def property_steps(prop: str, sod: sodschema.Sod, m: int) -> list[dict]:
    from sodschema.semantics.scene import node_mesh

    mesh = node_mesh(sod, sod.nodes[m])
    steps = {
        "location": {"do": "move", "index": m, "by": HARDPOINT_MOVE},
        "rotation": {"do": "turn", "index": m, "degrees": 90.0, "axis": "Z"},
        "scale": {"do": "scale", "index": m, "by": [2.0, 2.0, 2.0]},
        "parent": {"do": "reparent", "index": m, "to": _new_parent(sod, m)},
        "name": {"do": "rename", "index": m, "to": "renamed_node"},
        "node_type": {"do": "set_node", "index": _retyped(sod, m),
                      "node_type": int(NodeType.SPRITE) if int(sod.nodes[_retyped(sod, m)].node_type) == 0 else 0},
        "visibility": {"do": "hide", "index": m, "hidden": m in set(game_view(sod))},
        "vertices": {"do": "move_vertex", "index": m, "vertex": 0, "by": [0.25, -0.5, 0.75]},
        "faces": {"do": "delete_face", "index": m, "face": -1},
        "uvs": {"do": "move_uv", "index": m, "corner": 0, "to": [0.25, 0.75]},
        "material_slot": {"do": "assign_material", "index": m, "slot": 0, "name": "slot_test", "rgb": [0.125, 0.625, 0.25]},
        "material_values": {"do": "material_of", "index": m, "specular_power": 7.5, "ambient": [0.25, 0.5, 0.125]},
        "texture": {"do": "set_node", "index": m, "texture": "other_texture"},
        "texture_material": {"do": "set_node", "index": m,
                             "texture_material": "alpha" if (mesh.texture_material or "") == "additive" else "additive"},
        "cull_type": {"do": "set_node", "index": m, "cull_type": 1 - int(mesh.cull_type or 0)},
        "keyframes": {"do": "insert_keys", "index": m, "keys": [[1, [0.0, 0.0, 0.0]], [11, [1.0, 0.0, 0.0]]]},
    }
    return [steps[prop]]


def property_jobs(root: Path, files) -> dict[tuple[str, str], dict]:
    jobs = {}
    for version, (f, m) in property_files(files).items():
        sod = sodschema.load(f.path)
        for prop in PROPERTIES:
            key = f"prop-{version}-{prop}"
            job = {"in": str(f.path), "out": str(root / f"{key}.sod"), "edit": property_steps(prop, sod, m)}
            if prop == "visibility" or (prop, version) in CANNOT:  # the export's notes or its refusal
                job["report"] = str(root / f"{key}.json")
            jobs[(version, prop)] = {"file": f, "mesh": m, "job": job}
    return jobs


def hardpoint_of(sod: sodschema.Sod) -> int | None:
    return next((t.index for r in sod.tree() for _, t in r.walk() if node_role(t) == Role.HARDPOINT), None)


def _copy_rows(node, written_node, rows) -> None:
    lt = np.array(node.local_transform, dtype="<f4")
    for r in rows:
        lt[r] = np.asarray(written_node.local_transform, dtype="<f4")[r]
    node.local_transform = lt


def expected_edit(prop: str, original: sodschema.Sod, written: sodschema.Sod, step: dict, m: int,
                  report: dict) -> sodschema.Sod:
    """``original`` with the edit made in Python; what Blender's floats give (a matrix, a key) is
    checked here against the exact answer and then taken from ``written``."""
    from sodschema.blender.frame import to_blender_matrix, to_sod_matrix
    from sodschema.format.model import AnimationChannel, ChannelType
    from sodschema.semantics.scene import matrix4, node_mesh

    e = original
    node, wnode = e.nodes[m], written.nodes[m]
    mesh, wmesh = node_mesh(e, node), node_mesh(written, wnode)
    lt = np.asarray(node.local_transform, dtype=np.float64)
    wlt = np.asarray(wnode.local_transform, dtype=np.float64)
    if prop == "location":
        assert np.allclose(wlt[3, :3], lt[3, :3] + _game(step["by"]), atol=1e-5), (wlt, lt)
        _copy_rows(node, wnode, [3])
    elif prop == "rotation":
        turn = np.array([[0.0, -1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
        want = to_sod_matrix(turn @ to_blender_matrix(matrix4(lt)))
        assert np.allclose(wlt[:, :3], want, atol=1e-5), (wlt, want)
        node.local_transform = wnode.local_transform
    elif prop == "scale":
        scale = float(np.abs(np.asarray(mesh.vertices)).max()) or 1.0
        assert np.allclose(wmesh.vertices, np.asarray(mesh.vertices, dtype=np.float64) * 2.0, atol=1e-6 * scale)
        mesh.vertices = wmesh.vertices
    elif prop == "parent":
        node.parent = e.nodes[step["to"]].name if step["to"] is not None else ""
        assert np.allclose(wlt, lt, atol=1e-5)
        node.local_transform = wnode.local_transform
    elif prop == "name":
        old = node.name
        for n in e.nodes:
            if n.parent == old:
                n.parent = step["to"]
        for c in [*(e.animation_channels or []), *(e.animation_references or [])]:
            if c.node == old:
                c.node = step["to"]
        node.name = step["to"]
    elif prop == "node_type":
        t = e.nodes[step["index"]]
        t.node_type = NodeType(step["node_type"])
        if t.node_type != NodeType.MESH and not t.mesh_name:
            t.mesh = None
    elif prop == "visibility":
        assert any("holds no visibility" in note for note in report["notes"]), report["notes"]
    elif prop == "vertices":
        v = np.array(mesh.vertices, dtype="<f4")
        v[0] = v[0] + _game(step["by"]).astype("<f4")
        mesh.vertices = v
    elif prop == "faces":
        if mesh.vertex_lighting_groups is not None:
            g = next(g for g in reversed(mesh.vertex_lighting_groups) if len(g.faces))
            g.faces = np.asarray(g.faces)[:-1]
        else:
            mesh.polygons = mesh.polygons[:-1]
    elif prop == "uvs":
        tc = np.asarray(mesh.texcoords, dtype="<f4").reshape(-1, 2)
        mesh.texcoords = np.concatenate([tc, np.array([[0.25, 0.25]], "<f4")])
        if mesh.vertex_lighting_groups is not None:
            g = next(g for g in mesh.vertex_lighting_groups if len(g.faces))
            faces = np.array(g.faces)
            faces[0, 0, 1] = len(tc)
            g.faces = faces
        else:
            corners = np.array(mesh.polygons[0].corners)
            corners[0, 1] = len(tc)
            mesh.polygons[0].corners = corners
    elif prop in ("material_slot", "material_values"):
        first = mesh.vertex_lighting_groups[0].lighting_material if mesh.vertex_lighting_groups else mesh.lighting_material
        record = next((r for r in e.lighting_materials if r.name == first), None)
        if prop == "material_values" and record is not None:
            record.specular_power = np.float32(step["specular_power"])
            record.ambient = np.array(step["ambient"], dtype="<f4")
        else:
            new = written.lighting_materials[-1]
            assert len(written.lighting_materials) == len(e.lighting_materials) + 1
            if prop == "material_slot":
                assert new.name == step["name"] and np.allclose(new.diffuse, step["rgb"], atol=1e-6)
            else:
                assert np.float32(new.specular_power) == np.float32(step["specular_power"])
                assert np.allclose(new.ambient, step["ambient"], atol=1e-6)
            e.lighting_materials = [*e.lighting_materials, new]
            if mesh.vertex_lighting_groups:
                mesh.vertex_lighting_groups[0].lighting_material = new.name
            else:
                mesh.lighting_material = new.name
    elif prop == "texture":
        if mesh.textures is not None:
            mesh.textures[0].name = step["texture"]
        else:
            mesh.texture = step["texture"]
    elif prop == "texture_material":
        mesh.texture_material = step["texture_material"]
    elif prop == "cull_type":
        mesh.cull_type = step["cull_type"]
    elif prop == "keyframes":
        ch = next((c for c in written.animation_channels if c.node == node.name and len(c.keys)), None)
        assert ch is not None and int(ch.channel_type) == int(ChannelType.MATRIX) and len(ch.keys) == 2
        keys = np.asarray(ch.keys, dtype=np.float64)
        assert np.allclose(keys[0], lt[:, :3], atol=1e-5), (keys[0], lt)
        moved = lt[:, :3].copy()
        moved[3] += _game(step["keys"][1][1])
        assert np.allclose(keys[1], moved, atol=1e-5), (keys[1], moved)
        assert np.isclose(float(ch.period), 2 * 10 / FPS, rtol=1e-6), ch.period
        own = next((c for c in e.animation_channels if c.node == node.name and int(c.channel_type) == 0), None)
        if own is not None:  # the node's channel without keys (1.4 to 1.6 files) gets them
            own.keys, own.period = ch.keys, ch.period
        else:
            e.animation_channels = [*e.animation_channels,
                                    AnimationChannel(node=ch.node, period=ch.period, channel_type=ch.channel_type, keys=ch.keys)]
    else:
        raise AssertionError(prop)
    return e


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("prop", PROPERTIES)
def test_an_edit_of_each_property_arrives_and_nothing_else_changes(blender_run, prop, version):
    """For one corpus file of each version: the edit in Blender, exported, is the original with
    that edit made in Python (compared through the JSON form); where the version cannot hold it,
    the export says which object and why, and writes nothing."""
    from sodschema.derived.jsonform import to_json

    entry = blender_run["properties"].get((version, prop))
    assert entry is not None, f"no corpus file of version {version} with a leaf mesh"
    job = entry["job"]
    out = Path(job["out"])
    if (prop, version) in CANNOT:
        report = json.loads(Path(job["report"]).read_text())
        assert not out.exists(), f"{out.name} written"
        assert report["error"] and CANNOT[(prop, version)] in report["error"] and "object '" in report["error"], report
        assert report["result"] == ["CANCELLED"] and f"not written: {report['error']}" in blender_run["log"]
        return
    written = sodschema.parse(_written(blender_run, job["out"]))
    report = json.loads(Path(job["report"]).read_text()) if job.get("report") else {}
    original = sodschema.load(Path(job["in"]))
    expected = expected_edit(prop, sodschema.load(Path(job["in"])), written, job["edit"][0], entry["mesh"], report)
    assert to_json(expected) != to_json(original) or prop == "visibility"
    assert to_json(written) == to_json(expected)
    if prop == "visibility":
        assert written.version == original.version and sodschema.build(written) == (Path(job["in"])).read_bytes()


def test_a_moved_hardpoint_arrives_in_every_corpus_file_that_has_one(blender_run):
    """Every corpus file with a hardpoint: moved in Blender after the untouched export, the node's
    position is moved and nothing else in the file changed (the original with that position, byte
    for byte)."""
    passed, failed = [], []
    for f, h in blender_run["hardpoints"]:
        out = str(blender_run["root"] / f"{_stem(f.name)}-hardpoint.sod")
        state = blender_run["status"].get(out)
        if state is None or state[0] != "ok":
            failed.append((f.name, state[2] if state else "no job line"))
            continue
        data = Path(out).read_bytes()
        written = sodschema.parse(data)
        e = sodschema.load(f.path)
        lt = np.asarray(e.nodes[h].local_transform, dtype=np.float64)
        wlt = np.asarray(written.nodes[h].local_transform, dtype=np.float64)
        if not np.allclose(wlt[3, :3], lt[3, :3] + _game(HARDPOINT_MOVE), atol=1e-5):
            failed.append((f.name, f"node {h} at {wlt[3, :3]}, not {lt[3, :3] + _game(HARDPOINT_MOVE)}"))
            continue
        _copy_rows(e.nodes[h], written.nodes[h], [3])
        if sodschema.build(e) != data:
            failed.append((f.name, "other values changed"))
            continue
        passed.append(f.name)
    print(f"Blender {blender_run['which']}: a moved hardpoint arrives in {len(passed)} of {len(blender_run['hardpoints'])} files")
    assert failed == [] and len(passed) == len(blender_run["hardpoints"]) and passed, failed[:10]


# ------------------------------------------------------------------ names, new keyframes, texture lists

LONG = "x" * 40
NEW_SCENE = [{"do": "new_cube", "name": "Hull"}, {"do": "new_empty", "name": "hull", "parent": "Hull"},
             {"do": "new_empty", "name": LONG + "a", "parent": "hull"}, {"do": "new_empty", "name": LONG + "b", "parent": "hull"},
             {"do": "new_empty", "name": "hp01", "parent": LONG + "a", "location": [0.0, 1.0, 0.0]},
             {"do": "insert_keys", "index": "hull", "keys": [[1, [0.0, 0.0, 0.0]], [5, [0.0, 1.0, 0.0]], [9, [0.0, 2.0, 0.0]]]}]
"""A scene made in Blender whose names the game would take as repeats: ``Hull`` and ``hull``
(one name to the game), two names alike in their first 29 bytes; new keyframes on one node."""


def new_scene_jobs(root: Path, properties: dict) -> dict[str, dict]:
    base = corpus_root()
    assert base is not None
    names = root / "names.sod"
    sodschema.save(names_model(), names)
    old, m = properties[("1.2", "location")]["file"], properties[("1.2", "location")]["mesh"]
    late = [{"in": str(old.path), "out": str(root / f"late-{what}.sod"), "version": "1.4", "edit": steps}
            for what, steps in (("keys", [{"do": "insert_keys", "index": m, "keys": [[1, [0.0, 0.0, 0.0]], [11, [1.0, 0.0, 0.0]]]}]),
                                ("cull", [{"do": "set_node", "index": m, "cull_type": 1}]))]
    return dict(zip(("late-keys", "late-cull", "new", "names", "untextured"), late + [
        {"in": None, "out": str(root / "new-names.sod"), "version": "1.93", "edit": NEW_SCENE,
         "report": str(root / "new-names.json")},
        {"in": str(names), "out": str(root / "names-added.sod"), "report": str(root / "names-added.json"),
         "edit": [{"do": "new_empty", "name": "REDSTROBE_03", "parent": "ship"}]},
        {"in": str(properties[("1.93", "location")]["file"].path), "out": str(root / "untextured-193.sod"),
         "report": str(root / "untextured-193.json"), "edit": [{"do": "new_cube", "name": "plain"}]},
    ]))


def test_a_new_scene_gets_unique_names_its_parents_follow_and_one_note_counts_them(blender_run):
    root = blender_run["root"]
    sod = sodschema.parse(_written(blender_run, str(root / "new-names.sod")))
    report = json.loads((root / "new-names.json").read_text())
    short = "x" * 29
    assert [(n.name, n.parent) for n in sod.nodes] == [
        ("Hull", ""), ("hull.1", "Hull"), ("hp01", short), (short, "hull.1"), ("x" * 27 + ".1", "hull.1")] or [
        (n.name, n.parent) for n in sod.nodes] == [
        ("Hull", ""), ("hull.1", "Hull"), (short, "hull.1"), ("x" * 27 + ".1", "hull.1"), ("hp01", short)], \
        [(n.name, n.parent) for n in sod.nodes]
    notes = [n for n in report["notes"] if "made unique" in n]
    assert len(notes) == 1 and notes[0].startswith("3 node names made unique"), report["notes"]
    assert len({n.name.lower() for n in sod.nodes}) == len(sod.nodes)


def test_new_keyframes_on_a_new_node_are_its_animation_channel(blender_run):
    """Keys at frames 1, 5 and 9 (the node moved up 1 and 2): a matrix channel of three keys
    spaced as the import spaces them, over 12 frames."""
    sod = sodschema.parse(_written(blender_run, str(blender_run["root"] / "new-names.sod")))
    (channel,) = sod.animation_channels
    assert channel.node == "hull.1" and int(channel.channel_type) == 0
    keys = np.asarray(channel.keys, dtype=np.float64)
    assert keys.shape == (3, 4, 3)
    assert np.allclose(keys[:, 3], [[0, 0, 0], [0, 0, -1], [0, 0, -2]], atol=1e-6)  # Blender's +y is the game's -z
    assert np.allclose(keys[:, :3], np.eye(3), atol=1e-6)
    assert np.isclose(float(channel.period), 3 * 4 / FPS, rtol=1e-6)


def test_an_untextured_mesh_at_1_93_gets_one_texture_entry_with_no_name(blender_run):
    """A mesh with no texture, made in a new scene or added to a 1.93 file: one entry, an empty
    name, flags 0, as the format's readers expect (they read at least one)."""
    from sodschema.format.model import Texture

    root = blender_run["root"]
    new = sodschema.parse(_written(blender_run, str(root / "new-names.sod")))
    added = sodschema.parse(_written(blender_run, str(root / "untextured-193.sod")))
    for sod, name in ((new, "Hull"), (added, "plain")):
        mesh = next(n.mesh for n in sod.nodes if n.name == name)
        assert sod.version == "1.93"
        assert [(t.name, t.flags) for t in mesh.textures] == [("", 0)], mesh.textures
        assert all(1 <= len(n.mesh.textures) <= 2 for n in sod.nodes if n.mesh is not None)
    assert Texture(name="").flags == 0
    job = blender_run["new"]["untextured"]
    original = sodschema.load(job["in"])
    back = sodschema.parse(_written(blender_run, job["out"]))
    back.nodes = back.nodes[:len(original.nodes)]
    assert sodschema.build(back) == sodschema.build(original)


def test_names_of_the_file_are_kept_and_a_new_one_does_not_repeat_them(blender_run):
    root = blender_run["root"]
    sod = sodschema.parse(_written(blender_run, str(root / "names-added.sod")))
    original = names_model()
    assert [n.name for n in sod.nodes[:len(original.nodes)]] == [n.name for n in original.nodes]
    (added,) = sod.nodes[len(original.nodes):]
    assert added.name.lower() not in {n.name.lower() for n in original.nodes}
    assert added.name.startswith("REDSTROBE_03.") and added.parent == "ship"
    report = json.loads((root / "names-added.json").read_text())
    assert any(n.startswith("1 node name made unique") for n in report["notes"]), report["notes"]


def test_what_the_files_version_cannot_hold_arrives_in_a_version_that_can(blender_run):
    """Keyframes and a cull type on a 1.2 file (which has neither) exported as 1.4: the version
    conversion of the file, with the node's new channel and the mesh's cull type."""
    from sodschema.semantics.versionconv import convert_version

    keys, cull = blender_run["new"]["late-keys"], blender_run["new"]["late-cull"]
    m = keys["edit"][0]["index"]
    converted = convert_version(sodschema.load(keys["in"]), "1.4")[0]
    written = sodschema.parse(_written(blender_run, keys["out"]))
    (channel,) = [c for c in written.animation_channels if len(c.keys)]
    assert channel.node == converted.nodes[m].name and len(channel.keys) == 2
    assert np.isclose(float(channel.period), 20 / FPS, rtol=1e-6)
    written.animation_channels = [c for c in written.animation_channels if c is not channel]
    assert sodschema.build(written) == sodschema.build(converted)
    converted.nodes[m].mesh.cull_type = 1
    assert _written(blender_run, cull["out"]) == sodschema.build(converted)


def test_keyframes_taken_away_leave_the_channel_without_keys(blender_run):
    """The node's keyframes cleared in Blender: its matrix channel is written with no keys (as
    the channels of 1.4 to 1.6 files are); the rest of the file is as it was, the node's own
    transform the file's or the pose Blender left it in (the channel's first key)."""
    original, data, _ = _edit(blender_run, "cleared")
    back = sodschema.parse(data)
    i = blender_run["edits"]["cleared"]["job"]["edit"][0]["index"]
    name = original.nodes[i].name
    owned = [k for k, c in enumerate(original.animation_channels) if c.node == name]
    assert owned and all(len(original.animation_channels[k].keys) for k in owned)
    for k in owned:
        assert len(back.animation_channels[k].keys) == 0
        back.animation_channels[k].keys = original.animation_channels[k].keys
        back.animation_channels[k].period = original.animation_channels[k].period
    first = np.asarray(original.animation_channels[owned[0]].keys[0], dtype=np.float64)
    written = np.asarray(back.nodes[i].local_transform, dtype=np.float64)
    file_own = np.asarray(original.nodes[i].local_transform, dtype=np.float64)
    assert np.array_equal(written, file_own) or np.allclose(written, first, atol=1e-5), (written, file_own, first)
    back.nodes[i].local_transform = original.nodes[i].local_transform
    assert sodschema.build(back) == sodschema.build(original)


def test_an_animated_node_moved_without_a_keyframe_is_refused(blender_run):
    """Its channel would undo the move in the game: the export names the object and the
    property, and writes nothing."""
    job = blender_run["edits"]["unkeyed"]["job"]
    report = json.loads(Path(job["report"]).read_text())
    assert not Path(job["out"]).exists()
    assert report["result"] == ["CANCELLED"]
    assert re.match(r"object '.+': its location\[0\] is .* without a keyframe", report["error"] or ""), report["error"]


# ------------------------------------------------------------------ a scaled empty; a rename to a name taken


def test_a_scaled_empty_writes_no_scale_and_says_which_object(blender_run):
    """A node's matrix holds no scale (the format's 3x3 part is orthogonal) and a node without a
    mesh has no vertices to take it: the file is written as it was, and a note names the object."""
    original, data, report = _edit(blender_run, "scale-empty")
    assert data == sodschema.build(original)
    name = report["done"][0]["scaled"]
    notes = [n for n in report["notes"] if "scale (the object's own or its parent's) not written" in n]
    assert len(notes) == 1 and notes[0].startswith(f"object {name!r}:"), report["notes"]


def test_a_scaled_group_of_empties_moves_the_nodes_below_it(blender_run):
    """The ``hardpoints`` node scaled by 2: the positions of the nodes below it are twice as far
    from it, nothing else in the file changes, and the note names the scaled objects."""
    original, data, report = _edit(blender_run, "scale-group")
    back = sodschema.parse(data)
    top = blender_run["edits"]["scale-group"]["job"]["edit"][0]["index"]
    tree = {t.index: t for root in original.tree() for _, t in root.walk()}
    below = [t.index for _, t in tree[top].walk()][1:]
    assert below
    for i in below:
        old = np.asarray(original.nodes[i].local_transform, dtype=np.float64)
        new = np.asarray(back.nodes[i].local_transform, dtype=np.float64)
        assert np.allclose(new[3], old[3] * 2.0, atol=1e-5), (i, new[3], old[3])
        assert np.allclose(new[:3], old[:3], atol=1e-6), i
        _copy_rows(original.nodes[i], back.nodes[i], [0, 1, 2, 3])
    assert data == sodschema.build(original)
    notes = [n for n in report["notes"] if "not written" in n and "scale" in n]
    assert len(notes) == 1 and repr(report["done"][0]["scaled"]) in notes[0], report["notes"]


def test_a_file_node_renamed_to_a_name_taken_is_made_unique(blender_run):
    """Renamed in Blender to ``REDSTROBE_03`` (the file's sprites are ``redstrobe_03``, one name
    to the game) and to a copy's name in capitals: the rename is numbered, the copy (a new node) yields to the renamed file node, the file's own repeated names
    stay, and one note counts the renames."""
    job = blender_run["edits"]["rename-taken"]["job"]
    data = _written(blender_run, job["out"])
    report = json.loads(Path(job["report"]).read_text())
    back = sodschema.parse(data)
    original = names_model()
    copy = report["done"][1]["copy"]
    names = [n.name for n in back.nodes]
    # numbered past the file's two redstrobe_03 (the numbering counts them, though they stay)
    assert names[1] == "REDSTROBE_03.2" and names[2] == copy.upper(), names
    assert names[3] == names[4] == "redstrobe_03"  # the file's own repeats
    assert len(back.nodes) == len(original.nodes) + 1 and names[-1] == copy + ".1", names
    assert (back.nodes[-1].parent, back.nodes[-1].node_type) == ("ship", NodeType.SPRITE)
    user_made = [names[1], names[2], names[-1]]
    assert len({n.lower() for n in user_made} | {n.lower() for n in names[:1] + names[3:6]}) == len(user_made) + 3
    notes = [n for n in report["notes"] if "made unique" in n]
    assert len(notes) == 1 and notes[0].startswith("2 node names made unique"), report["notes"]
    back.nodes = back.nodes[:len(original.nodes)]
    back.nodes[1].name, back.nodes[2].name = original.nodes[1].name, original.nodes[2].name
    assert sodschema.build(back) == sodschema.build(original)
