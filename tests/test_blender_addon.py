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
    return jobs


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
    jobs = [{"in": str(f.path), "out": str(root / f"{_stem(f.name)}.sod")} for f in files]
    edits = edit_jobs(root)
    jobs += [e["job"] for e in edits.values()]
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
    return {"which": which, "root": root, "files": files, "edits": edits, "status": status, "log": log}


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
    from sodschema.semantics.validate import validate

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


def test_a_moved_keyframe_changes_that_key_alone(blender_run):
    original, data, _ = _edit(blender_run, "keyframe")
    back = sodschema.parse(data)
    step = blender_run["edits"]["keyframe"]["job"]["edit"][0]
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
