"""Hostile input: counts that lie, deep and cyclic hierarchies, trailing bytes, names that try
to leave the output folder, interrupted writes, and objects the format cannot hold.

Which fields are counts, identifiers and so on is found by walking the schema (through
``explain`` on files that use every field of every version), never listed here.
"""

from __future__ import annotations

import os
import struct
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

import sodschema
from sodschema import Mesh, Node, NodeType, Sod, SodBuildError, SodError, SodParseError
from sodschema.base import outputs
from sodschema.derived.hexview import explain
from sodschema.base.outputs import OutputError, atomic_write, path_inside, safe_name
from sodschema.format.versions import SUPPORTED, since
from test_sweep import fields, is_count
from test_versions import full_model
from test_worked_example import REFERENCE_18, worked_example

MEMORY_BOUND = 64 * 1024
"""Bytes a parse of a tiny file may allocate besides 32 per input byte. Trusting any one
hostile count would need more: 65,535 UINT16 end indices alone are 131,070 bytes."""


def peak_allocation(call, *, warm) -> tuple[int, SodError | None]:
    """The peak of bytes allocated while ``call()`` runs, and the SodError it raised (or
    ``None``); ``warm()`` runs first, so that caches filled once are not counted."""
    warm()
    tracemalloc.start()
    try:
        try:
            call()
            error = None
        except SodError as exc:
            error = exc
        return tracemalloc.get_traced_memory()[1], error
    finally:
        tracemalloc.stop()


def _peak_parse(data: bytes) -> tuple[int, SodError | None]:
    return peak_allocation(lambda: sodschema.parse(data), warm=lambda: sodschema.parse(worked_example_bytes()))


def worked_example_bytes() -> bytes:
    return REFERENCE_18


def _every_count(version: str):
    data = sodschema.build(full_model(version))
    return data, [f for f in fields(data) if is_count(f.path)]


# --------------------------------------------------------------------------------------------
# resource limits


@pytest.mark.parametrize("version", SUPPORTED)
def test_every_hostile_count_fails_fast_without_allocating(version):
    """Each count of a file using every field of the version, set to its largest value
    (65,535, or 0xFFFFFFFF for the UINT32 texture count of 1.93): a located error, and a peak
    allocation bounded by the input size, not by the count."""
    data, counts = _every_count(version)
    names = {f.path.rsplit(".", 1)[-1] for f in counts}
    # the oldest layouts count polygons and their corners instead of faces, and have no keys
    faces = {"face_count", "key_count"} if version in since("1.4").names else {"polygon_count", "corner_count"}
    assert {"node_count", "vertex_count", "lighting_material_count", *faces} <= names
    if version == "1.0":
        assert "mesh_count" in names
    for f in counts:
        hostile = bytearray(data)
        hostile[f.start:f.end] = b"\xff" * (f.end - f.start)
        peak, error = _peak_parse(bytes(hostile))
        assert error is not None, f"{f.path} = max parsed"
        assert 0 <= error.offset <= len(hostile) and error.path, error
        assert peak < MEMORY_BOUND + 32 * len(hostile), f"{f.path}: parse allocated {peak} bytes"


def test_texture_count_of_193_is_uint32():
    data, counts = _every_count("1.93")
    texture_count = next(f for f in counts if f.path.endswith("texture_count"))
    assert texture_count.end - texture_count.start == 4
    hostile = bytearray(data)
    hostile[texture_count.start:texture_count.end] = struct.pack("<I", 0xFFFFFFFF)
    peak, error = _peak_parse(bytes(hostile))
    assert error is not None and "textures" in error.path
    assert peak < MEMORY_BOUND + 32 * len(hostile)


@pytest.mark.parametrize("version", ["1.4", "1.6", "1.8", "1.93"])
def test_hostile_identifier_lengths_fail_fast(version):
    """Every identifier's length set to 65,535: no identifier reads past the data."""
    data = sodschema.build(full_model(version))
    spans = [s for s in explain(data).spans if isinstance(s.value, str) and s.path not in ("magic", "version")]
    assert len(spans) > 5
    for span in spans:
        hostile = bytearray(data)
        hostile[span.start:span.start + 2] = b"\xff\xff"
        peak, error = _peak_parse(bytes(hostile))
        assert error is not None, span.path
        assert error.offset >= span.start and error.path, error
        assert peak < MEMORY_BOUND + 32 * len(hostile), f"{span.path}: parse allocated {peak} bytes"


def test_a_tiny_file_claiming_65535_nodes_of_the_smallest_kind():
    """The rest of the file is as many minimal nodes as fit: the loop ends at the data's end."""
    head = sodschema.build(Sod(nodes=[Node(name="r")]))
    node_count = next(f for f in fields(head) if f.path == "node_count")
    one_node = head[node_count.end:]
    assert one_node.endswith(b"\0\0\0\0")  # no channels, no references
    minimal = one_node[:-4]
    body = head[:node_count.start] + b"\xff\xff" + minimal * 20
    peak, error = _peak_parse(body)
    assert error is not None and error.path.startswith("nodes[20]"), error
    assert peak < MEMORY_BOUND + 32 * len(body)


def _chain(n: int, *, cycle: bool = False) -> Sod:
    nodes = [Node(name=f"n{i}", parent=f"n{i - 1}" if i else "") for i in range(n)]
    if cycle:
        nodes[0].parent = f"n{n - 1}"
    return Sod(nodes=nodes)


def test_a_65535_deep_chain_terminates_everywhere():
    """Through the file, the tree view, world transforms, node roles and JSON: no RecursionError."""
    from sodschema.semantics import scene

    sod = sodschema.parse(sodschema.build(_chain(65_535)))
    roots = sod.tree()
    assert len(roots) == 1
    depths = [depth for depth, _ in roots[0].walk()]
    assert max(depths) == 65_534
    assert len(scene.world_matrices(sod)) == 65_535
    roles = {scene.node_role(t) for root in roots for _, t in root.walk()}
    assert roles == {"null"}


def test_node_roles_of_a_deep_chain_below_hardpoints():
    """The role lookup walks the ancestors; it must remember them (it once took minutes)."""
    from sodschema.semantics import scene

    nodes = [Node(name="hardpoints")] + [Node(name=f"n{i}", parent=f"n{i - 1}" if i else "hardpoints")
                                         for i in range(65_534)]
    roots = Sod(nodes=nodes).tree()
    roles = [scene.node_role(t) for _, t in roots[0].walk()]
    assert roles[0] == "null" and set(roles[1:]) == {"hardpoint"}


def test_a_65535_long_cycle_is_cut_once():
    sod = _chain(65_535, cycle=True)
    roots = sod.tree()
    assert len(roots) == 1 and roots[0].cycle
    assert sum(1 for _ in roots[0].walk()) == 65_535


def test_self_parent_and_two_cycles():
    nodes = [Node(name="a", parent="a"), Node(name="b", parent="c"), Node(name="c", parent="b")]
    roots = Sod(nodes=nodes).tree()
    reached = sorted(t.index for root in roots for _, t in root.walk())
    assert reached == [0, 1, 2]


@pytest.mark.parametrize("cycle", [False, True])
def test_validate_and_glTF_export_of_deep_and_cyclic_chains_terminate(cycle):
    """3,000 deep: enough for any recursion to fail (Python's limit is 1,000), cheap to export."""
    from sodschema.semantics.checks import validate

    sod = _chain(3_000, cycle=cycle)
    validate(sod)
    gltf = pytest.importorskip("sodschema.gltf", reason="glTF export needs the gltf extra")
    result = gltf.to_gltf(sod, binary=True)
    assert result.files


# --------------------------------------------------------------------------------------------
# trailing bytes


@pytest.mark.parametrize("version", SUPPORTED)
@pytest.mark.parametrize("extra", [b"\0", b"\xff" * 3, b"x" * 1000])
def test_trailing_bytes_say_how_many_and_where(version, extra):
    data = sodschema.build(full_model(version))
    with pytest.raises(SodParseError) as info:
        sodschema.parse(data + extra)
    err = info.value
    assert err.offset == len(data)
    assert f"{len(extra)} {'byte' if len(extra) == 1 else 'bytes'} after the end" in err.reason
    assert str(len(data)) in str(err)
    kept = sodschema.parse(data + extra, trailing="keep")
    assert kept.trailing == extra
    assert sodschema.build(kept) == data + extra
    assert sodschema.sizeof(kept) == len(data) + len(extra)
    assert sodschema.parse(data, trailing="keep").trailing == b""


def test_trailing_keep_is_asked_for_by_name():
    with pytest.raises(ValueError):
        sodschema.parse(REFERENCE_18, trailing="ignore")


# --------------------------------------------------------------------------------------------
# safe output

HOSTILE_NAMES = [
    "..", ".", "../../x", "..\\..\\x", "/etc/x", "/etc/passwd", "C:\\x", "C:x", "a/b", "a\\b",
    "x\x00y", "\x01\x02\x1f\x7f", "\n", "con", "CON", "CON.png", "nul.tga", "LPT1", "com9.x",
    "x" * 5000, "", " ", ". .", "...", "~", "-rf", "a:b", "*?<>|\"",
]


@pytest.mark.parametrize("name", HOSTILE_NAMES, ids=range(len(HOSTILE_NAMES)))
def test_safe_name_is_one_plain_name(name):
    out = safe_name(name)
    assert out and len(out) <= 120
    assert not any(c in out for c in "/\\:\x00") and all(ord(c) >= 0x20 and c != "\x7f" for c in out)
    assert out not in (".", "..") and not out.startswith(".")
    assert _plain(Path(out))


@pytest.mark.parametrize("name", HOSTILE_NAMES, ids=range(len(HOSTILE_NAMES)))
def test_path_inside_stays_inside(tmp_path, name):
    folder = tmp_path / "out"
    folder.mkdir()
    target = path_inside(folder, name)
    assert target.parent == folder.resolve()
    atomic_write(target, b"data")
    assert [p.name for p in tmp_path.iterdir()] == ["out"]
    assert [p for p in folder.iterdir()] == [target]


def test_path_inside_refuses_a_symlink_out(tmp_path):
    folder = tmp_path / "out"
    folder.mkdir()
    (tmp_path / "elsewhere").mkdir()
    (folder / "link").symlink_to(tmp_path / "elsewhere" / "x")
    with pytest.raises(OutputError):
        path_inside(folder, "link")


def _textured(names: list[str]) -> Sod:
    sod = worked_example()
    mesh_node = next(n for n in sod.nodes if n.mesh is not None)
    sod.nodes = [n for n in sod.nodes if n.mesh is None]
    for i, name in enumerate(names):
        node = Node(node_type=NodeType.MESH, name=f"m{i}", parent=sod.nodes[0].name,
                    local_transform=mesh_node.local_transform.copy(), mesh=Mesh(
                        texture=name, vertices=mesh_node.mesh.vertices.copy(),
                        texcoords=mesh_node.mesh.texcoords.copy(),
                        vertex_lighting_groups=mesh_node.mesh.vertex_lighting_groups))
        sod.nodes.append(node)
    return sod


# names a texture folder can hold (the export writes a PNG only for a texture it finds)
TEXTURE_NAMES = ["../../x", "..\\..\\x", "/etc/x", "C:\\x", "a/b", "sub/../../../x", "..", "CON",
                 "CON.tga", "x\x01y", "y" * 300, "Z.TGA"]
RESERVED = {"CON", "PRN", "AUX", "NUL", *(f"COM{i}" for i in range(1, 10)), *(f"LPT{i}" for i in range(1, 10))}


def _plain(path: Path) -> bool:
    """A name Windows would create as a file: not a device name, with or without extensions."""
    return path.name.split(".")[0].rstrip(" ").upper() not in RESERVED


def _texture_folder(root: Path) -> Path:
    from PIL import Image

    folder = root / "textures"
    folder.mkdir()
    for stem in ("x", "b", "CON", "x\x01y", "y" * 200, "z"):
        Image.new("RGB", (2, 2), (255, 0, 0)).save(folder / f"{stem}.tga")
    return folder


def _files_under(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


def test_hostile_texture_names_stay_in_the_glTF_folder(tmp_path):
    gltf = pytest.importorskip("sodschema.gltf", reason="glTF export needs the gltf extra")
    pytest.importorskip("PIL", reason="textures need Pillow")
    work = tmp_path / "work"
    work.mkdir()
    textures = _texture_folder(work)
    out = work / "out"
    out.mkdir()
    before = _files_under(tmp_path)
    result = gltf.save_gltf(_textured(TEXTURE_NAMES), out / "model.gltf", textures=textures)
    written = _files_under(tmp_path) - before
    assert written and all(p.parent == out for p in written), sorted(map(str, written))
    pngs = [p for p in written if p.suffix == ".png"]
    assert len(pngs) >= 4, (sorted(p.name for p in written), result.notes)
    assert all(_plain(p) for p in written), sorted(p.name for p in written)
    assert not any(name.startswith(".") for name in os.listdir(out))  # no temporaries left


def test_hostile_texture_names_through_sod_convert(tmp_path):
    pytest.importorskip("sodschema.gltf", reason="glTF export needs the gltf extra")
    pytest.importorskip("PIL", reason="textures need Pillow")
    from sodschema.cli import main

    work = tmp_path / "work"
    work.mkdir()
    textures = _texture_folder(work)
    source = work / "ship.sod"
    sodschema.save(_textured(TEXTURE_NAMES), source)
    out = work / "out"
    out.mkdir()
    before = _files_under(tmp_path)
    status = main(["convert", str(source), "--to", "gltf", "--textures", str(textures),
                   "-o", str(out / "ship.gltf"), "--no-progress", "-j", "1"])
    assert status == 0
    written = _files_under(tmp_path) - before
    assert any(p.suffix == ".png" for p in written)
    assert all(p.parent == out for p in written), sorted(map(str, written))


class _Interrupted(BaseException):
    pass


def test_an_interrupted_write_leaves_no_partial_file(tmp_path, monkeypatch):
    target = tmp_path / "model.sod"
    target.write_bytes(b"old")
    real_fsync = os.fsync

    def failing_fsync(fd):
        real_fsync(fd)
        raise _Interrupted()  # the bytes are in the temporary file, not yet in place

    monkeypatch.setattr(outputs.os, "fsync", failing_fsync)
    with pytest.raises(_Interrupted):
        atomic_write(target, REFERENCE_18)
    with pytest.raises(_Interrupted):
        atomic_write(tmp_path / "new.sod", REFERENCE_18)
    assert sorted(os.listdir(tmp_path)) == ["model.sod"]
    assert target.read_bytes() == b"old"


def test_an_interrupted_batch_leaves_complete_files_only(tmp_path, monkeypatch):
    """``sod convert`` of three files, the write of the second killed half-way."""
    from sodschema.cli import main

    sources = []
    for i in range(3):
        path = tmp_path / f"in{i}.sod"
        path.write_bytes(REFERENCE_18)
        sources.append(path)
    out = tmp_path / "out"
    out.mkdir()
    calls = {"n": 0}
    real_replace = os.replace

    def replace_then_die(src, dst):
        calls["n"] += 1
        if calls["n"] == 2:
            with open(src, "r+b") as half:  # a partial write, then the interruption
                half.truncate(10)
            raise KeyboardInterrupt
        return real_replace(src, dst)

    monkeypatch.setattr(outputs.os, "replace", replace_then_die)
    status = main(["convert", *map(str, sources), "--version", "1.93", "-o", str(out),
                   "--no-progress", "-j", "1"])
    assert status == 130
    left = sorted(os.listdir(out))
    assert left == ["in0.sod"], left  # the first complete, nothing of the second, no temporary
    assert sodschema.load(out / "in0.sod").version == "1.93"


# --------------------------------------------------------------------------------------------
# build side: what the format cannot hold is refused, naming the field, before writing


def _refused(sod: Sod, tmp_path: Path) -> SodBuildError:
    with pytest.raises(SodBuildError) as info:
        sodschema.build(sod)
    with pytest.raises(SodBuildError) as sized:
        sodschema.sizeof(sod)
    assert sized.value.path == info.value.path
    target = tmp_path / "out.sod"
    with pytest.raises(SodBuildError):
        sodschema.save(sod, target)
    assert not target.exists() and os.listdir(tmp_path) == []
    return info.value


def _mesh(sod: Sod) -> Mesh:
    return next(n.mesh for n in sod.nodes if n.mesh is not None)


@pytest.mark.parametrize("change, path", [
    (lambda s: setattr(_mesh(s), "texcoords", np.zeros((2, 2), "<f8")), "nodes[1].mesh.texcoords"),
    (lambda s: setattr(_mesh(s), "texcoords", np.zeros((2, 3), "<f4")), "nodes[1].mesh.texcoords"),
    (lambda s: setattr(_mesh(s), "vertices", np.zeros((2, 3), ">f4")), "nodes[1].mesh.vertices"),
    (lambda s: setattr(_mesh(s), "end_indices", np.array([-1], "<i4")), "nodes[1].mesh.end_indices"),
    (lambda s: setattr(_mesh(s), "end_indices", np.zeros(70_000, "<u2")), "nodes[1].mesh.end_count"),
    (lambda s: setattr(_mesh(s), "vertices", np.zeros((70_000, 3), "<f4")), "nodes[1].mesh.vertex_count"),
    (lambda s: setattr(_mesh(s).vertex_lighting_groups[0], "faces", np.zeros((1, 3, 2), "<i8")),
     "nodes[1].mesh.vertex_lighting_groups[0].faces"),
    (lambda s: setattr(s.nodes[1], "local_transform", np.zeros((3, 4), "<f4")), "nodes[1].local_transform"),
    (lambda s: setattr(s.lighting_materials[0], "name", "é" * 70_000), "lighting_materials[0].name"),
    (lambda s: setattr(s.lighting_materials[0], "name", "\u20ac"), "lighting_materials[0].name"),
    (lambda s: setattr(s.nodes[0], "parent", "\ud800"), "nodes[0].parent"),
    (lambda s: setattr(s.nodes[0], "name", None), "nodes[0].name"),
    (lambda s: setattr(s.nodes[0], "name", b"bytes"), "nodes[0].name"),
    (lambda s: setattr(s.lighting_materials[0], "specular_power", np.float64(1e300)),
     "lighting_materials[0].specular_power"),
    (lambda s: setattr(s.lighting_materials[0], "lighting_model", float("nan")), "lighting_materials[0].lighting_model"),
    (lambda s: setattr(s.lighting_materials[0], "lighting_model", 256), "lighting_materials[0].lighting_model"),
    (lambda s: setattr(s.lighting_materials[0], "lighting_model", True), "lighting_materials[0].lighting_model"),
    (lambda s: setattr(s.nodes[0], "node_type", -1), "nodes[0].node_type"),
    (lambda s: setattr(s.lighting_materials[0], "extra", 1), "lighting_materials[0].extra"),
    (lambda s: setattr(_mesh(s), "textures", []), "nodes[1].mesh.textures"),
    (lambda s: setattr(_mesh(s), "assimilation_texture", "b"), "nodes[1].mesh.assimilation_texture"),
    (lambda s: setattr(s, "legacy_table", []), "legacy_table"),
    (lambda s: setattr(s, "animation_references", None), "animation_references"),
    (lambda s: setattr(_mesh(s), "texture", None), "nodes[1].mesh.texture"),
    (lambda s: setattr(s, "lighting_materials", [object()]), "lighting_materials[0]"),
    (lambda s: setattr(s, "nodes", {"a": 1}), "nodes"),
    (lambda s: setattr(s, "magic", "Storm3D_SX"), "magic"),
    (lambda s: setattr(s, "version", 1.8), "version"),
], ids=lambda v: v if isinstance(v, str) else None)
def test_unencodable_changes_are_refused_by_field(tmp_path, change, path):
    sod = worked_example()
    change(sod)
    err = _refused(sod, tmp_path)
    assert err.path == path, err
    assert err.reason


def test_65536_groups_are_refused_before_writing(tmp_path):
    sod = worked_example()
    group = _mesh(sod).vertex_lighting_groups[0]
    _mesh(sod).vertex_lighting_groups = [group] * 65_536
    err = _refused(sod, tmp_path)
    assert err.path == "nodes[1].mesh.group_count" and "65536" in err.reason


def test_faces_over_65535_are_refused(tmp_path):
    sod = worked_example()
    _mesh(sod).vertex_lighting_groups[0].faces = np.zeros((65_536, 3, 2), "<u2")
    err = _refused(sod, tmp_path)
    assert err.path == "nodes[1].mesh.vertex_lighting_groups[0].face_count"


def test_nan_as_a_count_like_value_is_refused(tmp_path):
    sod = worked_example()
    sod.nodes[0].node_type = float("nan")
    err = _refused(sod, tmp_path)
    assert err.path == "nodes[0].node_type"


# --------------------------------------------------------------------------------------------
# inputs that once exposed a defect (tests/regressions/README.md says which and why)

REGRESSIONS = Path(__file__).resolve().parent / "regressions"
_REGRESSION_FILES = sorted(p for p in REGRESSIONS.iterdir() if p.is_file() and p.suffix != ".md")


def _oracle():
    import sys

    root = str(Path(__file__).resolve().parent.parent)
    if root not in sys.path:
        sys.path.insert(0, root)
    from fuzz import oracle

    return oracle


def test_the_fuzz_oracle_runs_every_stage_of_the_pipeline(monkeypatch):
    """The oracle's stages are the package's own functions, imported by their paths: a move of
    a module is an import error, never a stage quietly left out of every fuzzing run."""
    oracle = _oracle()
    ran = []
    for name in ("to_json", "from_json", "dumps", "loads", "validate", "to_gltf"):
        real = getattr(oracle, name)
        monkeypatch.setattr(oracle, name, lambda *a, _real=real, _name=name, **k: (ran.append(_name), _real(*a, **k))[1])
    oracle.check(REFERENCE_18)
    assert sorted(set(ran)) == ["dumps", "from_json", "loads", "to_gltf", "to_json", "validate"]
    text = oracle.dumps(worked_example()).encode()
    ran.clear()
    oracle.check_json(text)
    assert ran == ["loads"]


def test_regression_folder_is_not_empty():
    assert _REGRESSION_FILES


@pytest.mark.parametrize("path", _REGRESSION_FILES, ids=lambda p: p.name)
def test_regression_inputs(path, tmp_path):
    data = path.read_bytes()
    _oracle().check(data)
    try:
        sod = sodschema.parse(data)
    except SodError:
        return
    if not any(n.mesh is not None and (n.mesh.texture or n.mesh.textures) for n in sod.nodes):
        return
    gltf = pytest.importorskip("sodschema.gltf", reason="glTF export needs the gltf extra")
    pytest.importorskip("PIL", reason="textures need Pillow")
    textures = _texture_folder(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    before = _files_under(tmp_path)
    gltf.save_gltf(sod, out / "model.gltf", textures=textures)
    written = _files_under(tmp_path) - before
    assert written and all(p.parent == out for p in written), sorted(map(str, written))
    assert all(_plain(p) for p in written), sorted(p.name for p in written)
