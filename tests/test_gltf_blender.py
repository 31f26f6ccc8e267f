"""Blender as the real client of the glTF import: SOD -> glb -> Blender -> glb -> SOD.

Blender 3.4 (Debian's ``blender`` package, with its own glTF add-on) runs headless, one process
for every file of a test (starting Blender is the slow part): ``tests/blender/roundtrip.py``
imports each of our exports, optionally edits it, and exports it again with custom properties
as extras; ``tests/blender/new_ship.py`` builds a ship from nothing and says what Blender
sees. Blender keeps node, mesh and material extras but neither ``asset.extras`` nor custom
vertex attributes, so what comes back is read from those extras, the accessors and welding.

Without Blender these tests skip, saying why; under ``CI`` (which installs it) they fail.
The round trip takes a sample of the corpus (``QUOTA``, ``ALSO``); ``SOD_BLENDER_ALL=1`` in
the environment sends every supported corpus file through instead.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import corpus_files, need
from same_model import blender_to_sod, differences, match_triangles, summarise

import sodschema

pytest.importorskip("pygltflib")

from sodschema.gltf import load_gltf, save_gltf  # noqa: E402

HERE = Path(__file__).resolve().parent
SCRIPTS = HERE / "blender"
TEXTURES = "textures/armada1"
"""Below SOD_CORPUS: the stock textures, embedded into a few of the exports."""

QUOTA = {("armada1", "1.0"): 1, ("armada1", "1.2"): 2, ("armada1", "1.4"): 3, ("armada1", "1.5"): 1, ("armada1", "1.6"): 7, ("armada1", "1.7"): 6,
         ("armada1", "1.8"): 8, ("fleetops", "1.8"): 1, ("fleetops", "1.93"): 10}
"""Files per (folder, version) in the round trip, spread evenly over the names in order."""
ALSO = ("armada1/Mborgpl.SOD", "armada1/Ryard.SOD", "armada1/Fbattle.sod")
"""Added by name: repeated node names, faces on the same three vertices (both windings), a
large hierarchy with sprites, emitters and animation."""
WITH_TEXTURES = ("armada1/Fbattle.sod", "armada1/Bbee.SOD", "armada1/Kbase.SOD")
"""Exported with their textures embedded (as PNG), which Blender re-encodes."""
EDITED = ("armada1/Fbase.sod", "fleetops/fed_intrepidT.SOD")
"""Edited in Blender: one vertex moved, one material's colour changed."""


def _sample() -> list:
    params = corpus_files()
    files = [p.values[0] for p in params]
    if any(f is None for f in files):
        return params  # the skip (no corpus) or the failing placeholder (corpus missing)
    if os.environ.get("SOD_BLENDER_ALL"):  # every supported corpus file (about 3 minutes more)
        return [pytest.param(f, id=f.name) for f in files]
    by_group: dict[tuple[str, str], list] = {}
    for f in files:
        by_group.setdefault((f.name.split("/")[0], f.version), []).append(f)
    chosen = []
    for key, quota in sorted(QUOTA.items()):
        group = sorted(by_group.get(key, []), key=lambda f: f.name)
        if group:
            picks = {round(i * (len(group) - 1) / max(quota - 1, 1)) for i in range(quota)} if quota > 1 else {len(group) // 2}
            chosen += [group[i] for i in sorted(picks)]
    names = {f.name for f in chosen}
    chosen += [f for f in files if f.name in ALSO and f.name not in names]
    return [pytest.param(f, id=f.name) for f in chosen]


SAMPLE = _sample()




def _blender() -> str:
    from conftest import blender_program

    return blender_program()


def run_blender(script: str, *args: str, timeout: float = 900) -> str:
    """Run one of tests/blender/ headless; its stdout (fails the test if Blender fails)."""
    blender = _blender()
    # Blender's Python finds its standard library from the first python3 on PATH: put the
    # one beside Blender (the system's, which Debian's Blender is built for) first, and keep
    # our virtual environment's settings away from it
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env["PATH"] = os.path.dirname(os.path.realpath(blender)) + os.pathsep + env.get("PATH", "")
    env["OMP_NUM_THREADS"] = "1"
    proc = subprocess.run([blender, "-b", "--factory-startup", "--python-exit-code", "1",
                           "--python", str(SCRIPTS / script), "--", *args],
                          capture_output=True, text=True, timeout=timeout, env=env)
    if proc.returncode != 0:
        pytest.fail(f"Blender failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return proc.stdout


def _stem(name: str) -> str:
    return name.replace("/", "__")


def _edit_for(sod: sodschema.Sod, export) -> dict:
    """One vertex of the first mesh node with a name of its own; the colour of a lighting
    material that became exactly one glTF material."""
    counts: dict[str, int] = {}
    for node in sod.nodes:
        counts[node.name] = counts.get(node.name, 0) + 1
    target = next(n for n in sod.nodes if n.mesh is not None and counts[n.name] == 1
                  and any(len(g.faces) for g in n.mesh.vertex_lighting_groups) and len(n.name) < 60)
    glTF_names = [m.name for m in export.document.materials]
    material = next(m for m in glTF_names if glTF_names.count(m) == 1 and len(m) < 60)
    return {"move_vertex": {"object": target.name, "by": [0.25, -0.5, 0.75]},
            "colour": {"material": material, "rgba": [0.125, 0.625, 0.25, 1.0]}}


@pytest.fixture(scope="module")
def round_trip(tmp_path_factory):
    """Export the sample, send every file through one Blender process, return per file name
    ``{"sod", "blender", "edited", "edit", "log"}`` (paths of Blender's exports)."""
    files = [p.values[0] for p in SAMPLE]
    if not files or files[0] is None:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    root = tmp_path_factory.mktemp("blender")
    textures = Path(os.environ["SOD_CORPUS"]) / TEXTURES
    jobs, out = [], {}
    for f in files:
        need(f)
        sod = sodschema.load(f.path)
        ours = root / f"{_stem(f.name)}.glb"
        export = save_gltf(sod, ours, textures=textures if f.name in WITH_TEXTURES else None)
        entry = out[f.name] = {"sod": sod, "blender": root / f"{_stem(f.name)}.blender.glb"}
        jobs.append({"in": str(ours), "out": str(entry["blender"])})
        if f.name in EDITED:
            entry["edit"] = _edit_for(sod, export)
            entry["edited"] = root / f"{_stem(f.name)}.edited.glb"
            jobs.append({"in": str(ours), "out": str(entry["edited"]), "edit": entry["edit"]})
    jobs_file = root / "jobs.json"
    jobs_file.write_text(json.dumps(jobs))
    log = run_blender("roundtrip.py", str(jobs_file))
    done = [json.loads(line.split(" ", 2)[2]) for line in log.splitlines() if line.startswith("ROUNDTRIP edit ")]
    for entry in out.values():
        entry["log"] = log
        entry["done"] = done
    return out


def _through_blender(round_trip, corpus_file, key: str = "blender") -> sodschema.Sod:
    entry = round_trip[corpus_file.name]
    path = entry[key]
    if not path.is_file():
        errors = [line for line in entry["log"].splitlines() if line.startswith("ROUNDTRIP error")]
        pytest.fail(f"Blender wrote no {path.name}: {errors}")
    result = load_gltf(path)
    back = sodschema.parse(sodschema.build(result.sod))  # a file the codec writes and reads
    assert back == result.sod
    return result.sod


def test_the_sample_covers_both_games_every_version_and_the_hard_cases():
    files = [p.values[0] for p in SAMPLE]
    if not files or files[0] is None:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    assert len(files) >= 30
    assert {f.name.split("/")[0] for f in files} == {"armada1", "fleetops"}
    assert {f.version for f in files} == {"1.0", "1.2", "1.4", "1.5", "1.6", "1.7", "1.8", "1.93"}
    sods = {f.name: sodschema.load(f.path) for f in files}
    types = {int(n.node_type) for s in sods.values() for n in s.nodes}
    assert {0, 1, 3, 12} <= types  # null, mesh, sprite, emitter
    assert any(s.animation_channels for s in sods.values())
    assert any(len({n.name for n in s.nodes}) < len(s.nodes) for s in sods.values())
    assert any(len(r) for s in sods.values() for r in summarise(s).one_face_per_corner_set)


@pytest.mark.parametrize("corpus_file", SAMPLE)
def test_blender_round_trip_gives_the_same_model(round_trip, corpus_file):
    """Same nodes (names, types, parents, order), world positions within 1e-4 of the model's
    size, the same triangles, lighting materials, textures and version. Blender holds one face
    per set of three vertices, so of faces on the same three corners only the first is
    expected back."""
    corpus_file = need(corpus_file)
    original = round_trip[corpus_file.name]["sod"]
    back = _through_blender(round_trip, corpus_file)
    assert differences(original, back, one_face_per_vertex_set=True) == []
    assert back.version == original.version and back.magic == original.magic


@pytest.mark.parametrize("corpus_file", SAMPLE)
def test_a_plain_blender_round_trip_says_nothing_was_changed(round_trip, corpus_file):
    """What Blender keeps unchanged gets no note: an unlit material for which Blender writes a
    roughness of 0.9 is not "edited", and a channel whose animation Blender renumbered (it sorts
    them by name) is still read from the extras."""
    corpus_file = need(corpus_file)
    path = round_trip[corpus_file.name]["blender"]
    if not path.is_file():
        pytest.fail(f"Blender wrote no {path.name}")
    assert load_gltf(path).notes == []


def _moved(original: sodschema.Sod, back: sodschema.Sod, node_name: str, before, after) -> None:
    """``back`` is ``original`` with the corner at ``before`` (world, SOD frame) of some faces
    of ``node_name`` at ``after``; nothing else changed."""
    a, b = summarise(original), summarise(back)
    i = next(k for k, n in enumerate(a.nodes) if n[0] == node_name)
    tol = 1e-4 * a.size
    kept = np.delete(a.triangles[i], a.one_face_per_corner_set[i], axis=0)
    lost, added = match_triangles(kept, b.triangles[i], tol)
    assert lost and len(lost) == len(added), (len(lost), len(added))
    for t in kept[lost]:
        assert np.abs(t - before).max(axis=1).min() <= tol
    for t in b.triangles[i][added]:
        assert np.abs(t - after).max(axis=1).min() <= tol
    others = differences(a, b, one_face_per_vertex_set=True, compare_materials=False)
    assert all(f"{node_name!r}: " in line and "triangles" in line for line in others), others


@pytest.mark.parametrize("name", EDITED)
def test_an_edit_made_in_blender_arrives(round_trip, name):
    """A vertex moved in Blender is moved in the SOD; a base colour changed in Blender is the
    lighting material's diffuse colour (its other values kept)."""
    if name not in round_trip:  # the round trip ran over the corpus, so SOD_CORPUS is set
        pytest.fail(f"{name} is not in the corpus at {os.environ.get('SOD_CORPUS')!r}")
    entry = round_trip[name]
    original = entry["sod"]
    back = _through_blender(round_trip, next(p.values[0] for p in SAMPLE if p.values[0].name == name), "edited")
    moved = next(d for d in entry["done"] if d.get("moved") == entry["edit"]["move_vertex"]["object"])
    before, after = blender_to_sod(moved["world_before"]), blender_to_sod(moved["world_after"])
    assert np.linalg.norm(after - before) > 0.1
    _moved(original, back, moved["moved"], before, after)

    material = entry["edit"]["colour"]["material"]
    lm = next(m for m in back.lighting_materials if m.name == material)
    old = next(m for m in original.lighting_materials if m.name == material)
    assert np.allclose(lm.diffuse, entry["edit"]["colour"]["rgba"][:3], atol=1e-6)
    assert not np.allclose(old.diffuse, lm.diffuse)
    others = {m.name for m in original.lighting_materials} - {material}
    assert {m.name for m in back.lighting_materials} >= others & set(summarise(original).materials)


# --------------------------------------------------------------------------------------------
# a ship made in Blender


@pytest.fixture(scope="module")
def new_ship(tmp_path_factory):
    root = tmp_path_factory.mktemp("new_ship")
    glb = root / "ship.glb"
    log = run_blender("new_ship.py", str(glb))
    assert f"NEWSHIP ok {glb}" in log
    report = json.loads((root / "ship.json").read_text())
    return glb, report["objects"]


@pytest.mark.parametrize("version", ["1.8", "1.93"])
def test_a_ship_built_in_blender_imports_validates_and_renders(new_ship, version, tmp_path):
    glb, _ = new_ship
    result = load_gltf(glb, version=version)
    sod = result.sod
    assert sod.version == version
    out = tmp_path / f"ship_{version}.sod"
    sodschema.save(sod, out)
    from sodschema.cli import main

    assert main(["validate", "-q", str(out)]) == 0
    from sodschema.semantics.checks import validate

    assert [f for f in validate(sodschema.load(out)) if f.severity == "error"] == []
    png = tmp_path / "ship.png"
    assert main(["render", str(out), "-o", str(png), "--size", "160x120"]) == 0
    from PIL import Image

    with Image.open(png) as image:
        pixels = np.asarray(image.convert("RGB"), dtype=np.int16)
    background = pixels[0, 0]
    assert np.count_nonzero(np.any(pixels != background, axis=2)) > 0.05 * pixels.shape[0] * pixels.shape[1]


def test_a_ship_built_in_blender_has_blenders_positions_triangles_and_bounds(new_ship):
    """Every object is a node of the same name and kind, at the world position Blender reports;
    each mesh object's triangles (Blender's count of its evaluated mesh: quads and n-gons
    triangulated, modifiers applied) and world bounds are those of its node(s)."""
    glb, objects = new_ship
    sod = load_gltf(glb).sod
    s = summarise(sod)
    by_name: dict[str, list[int]] = {}
    for i, node in enumerate(sod.nodes):
        by_name.setdefault(node.name, []).append(i)
    tol = 1e-4 * s.size
    assert {o: e["type"] for o, e in objects.items()} == {
        n.name: ("MESH" if n.mesh is not None else "EMPTY") for n in sod.nodes}
    for name, entry in objects.items():
        (i,) = by_name[name]
        assert np.abs(s.positions[i] - blender_to_sod(entry["world_position"])).max() <= tol, name
        parent = entry["parent"] or ""
        assert sod.nodes[i].parent == parent, name
        if entry["type"] != "MESH":
            assert sod.nodes[i].node_type == sodschema.NodeType.NULL
            continue
        assert sod.nodes[i].node_type == sodschema.NodeType.MESH
        assert len(s.triangles[i]) == entry["triangles"], name
        corners = s.triangles[i].reshape(-1, 3)
        low, high = (blender_to_sod(c) for c in entry["bounds"])
        low, high = np.minimum(low, high), np.maximum(low, high)
        assert np.abs(corners.min(axis=0) - low).max() <= tol, name
        assert np.abs(corners.max(axis=0) - high).max() <= tol, name
    assert sum(len(t) for t in s.triangles) == sum(e.get("triangles", 0) for e in objects.values())


def test_a_ship_built_in_blender_keeps_its_materials_and_texture(new_ship):
    """Each Blender material is a lighting material of that name on the faces that had it
    (``team_`` kept, for the player's colour); the painted image is the saucer's texture."""
    glb, objects = new_ship
    sod = load_gltf(glb).sod
    for name, entry in objects.items():
        if entry["type"] == "MESH":
            node = next(n for n in sod.nodes if n.name == name)
            used = sorted({g.lighting_material for g in node.mesh.vertex_lighting_groups if len(g.faces)})
            assert used == entry["materials"], name
    assert {m.name for m in sod.lighting_materials} >= {"fed_hull", "team_stripe", "engine_glow", "grey"}
    saucer = next(n for n in sod.nodes if n.name == "saucer").mesh
    assert (saucer.texture or saucer.textures[0].name) == "ship_hull"
    engine = next(m for m in sod.lighting_materials if m.name == "engine_glow")
    assert np.allclose(engine.diffuse, [0.9, 0.5, 0.1], atol=1e-6)
