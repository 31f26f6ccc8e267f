"""What every path that writes a file makes opens in the community's readers, checked from the
bytes written: every 1.93 mesh has 1 or 2 textures (readers read at least one entry), and a
glTF import names every node as no other node is (readers key nodes by name; parents are
linked by name). Every glTF model of the corpus is imported (at its default version and at
1.93) and every corpus file converted to 1.8 and to 1.93."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest
from conftest import corpus_files, corpus_root, need

import sodschema
from sodschema.semantics.checks import validate
from sodschema.semantics.versionconv import convert_version

pytest.importorskip("pygltflib")
from sodschema.gltf import load_gltf  # noqa: E402


def _gltf_models() -> list:
    root = corpus_root()
    if root is None:
        return [pytest.param(None, marks=pytest.mark.skip(reason="SOD_CORPUS is not set: real-file tests skipped"),
                             id="no-corpus")]
    folder = root / "gltf"
    found = sorted(p for p in folder.rglob("*") if p.suffix.lower() in (".gltf", ".glb")) if folder.is_dir() else []
    return [pytest.param(p, id=str(p.relative_to(folder))) for p in found] or [pytest.param(None, id="gltf-missing")]


def _texture_counts(sod) -> Counter:
    """How many meshes hold each number of textures (1.93), or ``None`` (a single texture)."""
    meshes = [n.mesh for n in sod.nodes if n.mesh is not None] + list(sod.meshes or [])
    return Counter(None if m.textures is None else len(m.textures) for m in meshes)


def _check_written(sod, data: bytes) -> None:
    back = sodschema.parse(data)  # what was written, read again
    counts = _texture_counts(back)
    if back.version == "1.93":
        assert set(counts) <= {1, 2}, counts
    else:
        assert set(counts) <= {None}, counts
    assert not [f for f in validate(back) if f.code == "M209"]
    assert sodschema.build(back) == data


@pytest.mark.parametrize("version", [None, "1.93"])
@pytest.mark.parametrize("path", _gltf_models())
def test_every_corpus_gltf_model_imports_with_unique_names_and_readable_texture_lists(path, version):
    if path is None:
        pytest.fail(f"SOD_CORPUS={corpus_root()} has no gltf/ models")
    result = load_gltf(path, version=version)
    data = sodschema.build(result.sod)
    _check_written(result.sod, data)
    back = sodschema.parse(data)
    names = [n.name.lower() for n in back.nodes]
    assert len(names) == len(set(names)), [n for n, k in Counter(names).items() if k > 1]
    assert all(len(n.name.encode("latin-1")) <= 29 for n in back.nodes)
    holders = Counter(names)
    assert all(holders[n.parent.lower()] == 1 for n in back.nodes if n.parent)  # every parent link is one node
    codes = {f.code for f in validate(back)}
    assert not codes & {"H101", "H102", "M209", "M210"}, codes
    assert len([n for n in result.notes if "renamed" in n]) <= 1


@pytest.mark.parametrize("version", ["1.8", "1.93"])
@pytest.mark.parametrize("corpus_file", corpus_files())
def test_every_corpus_file_converted_holds_readable_texture_lists(corpus_file, version):
    f = need(corpus_file)
    sod = sodschema.load(f.path)
    converted, _ = convert_version(sod, version, lossy=True)
    data = sodschema.build(converted)
    _check_written(converted, data)
    back = sodschema.parse(data)
    # a conversion up makes and changes no name: a real file's repeated names stay
    assert [n.name for n in back.nodes] == [n.name for n in sod.nodes]
    if sod.version == version:
        assert data == f.read()  # a conversion to the file's own version copies it


def test_untextured_meshes_written_at_1_93_hold_one_entry_with_a_null_name(tmp_path):
    """The CLI path: an untextured 1.8 mesh through `sod convert --version 1.93`."""
    from sodschema.cli import main

    sod = sodschema.load(Path(__file__).resolve().parent.parent / "examples" / "shuttle.sod")
    mesh = next(n.mesh for n in sod.nodes if n.mesh is not None)
    mesh.texture = ""
    source = tmp_path / "plain.sod"
    sodschema.save(sod, source)
    out = tmp_path / "out"
    assert main(["convert", str(source), "--version", "1.93", "-o", str(out) + "/"]) == 0
    written = sodschema.load(out / "plain.sod")
    (entry,) = next(n.mesh for n in written.nodes if n.mesh is not None).textures
    assert (entry.name, entry.flags) == ("", 0)
