"""``sod convert``: glTF and version conversions through the batch runner."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

import sodschema
from sodschema.cli import main

pytest.importorskip("pygltflib")
from PIL import Image  # noqa: E402

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture
def inputs(tmp_path) -> Path:
    folder = tmp_path / "in"
    folder.mkdir()
    for name in ("shuttle.sod", "shuttle_193.sod"):
        shutil.copy(EXAMPLES / name, folder / name)
    return folder


def test_glb_for_one_file_and_gltf_for_a_folder(inputs, tmp_path, capsys):
    out = tmp_path / "one.glb"
    assert main(["convert", str(inputs / "shuttle.sod"), "--to", "glb", "-o", str(out)]) == 0
    assert out.read_bytes()[:4] == b"glTF"
    assert "-> " + str(out) + " (60 vertices, 36 triangles)" in capsys.readouterr().out
    folder = tmp_path / "many"
    assert main(["convert", str(inputs), "--to", "gltf", "-o", str(folder) + "/"]) == 0
    assert sorted(p.name for p in folder.iterdir()) == ["shuttle.bin", "shuttle.gltf", "shuttle_193.bin", "shuttle_193.gltf"]
    doc = json.loads((folder / "shuttle_193.gltf").read_text())
    assert doc["buffers"][0]["uri"] == "shuttle_193.bin" and doc["asset"]["extras"]["sod_version"] == "1.93"
    assert "2 inputs, 2 ok, 0 failed" in capsys.readouterr().err


def test_default_output_goes_beside_the_input_and_suffix_of_o_chooses_the_format(inputs, capsys):
    assert main(["convert", str(inputs / "shuttle.sod"), "--to", "glb"]) == 0
    assert (inputs / "shuttle.glb").is_file()
    assert main(["convert", str(inputs / "shuttle.sod"), "-o", str(inputs / "x.gltf")]) == 0
    assert json.loads((inputs / "x.gltf").read_text())["asset"]["version"] == "2.0"


def test_textures_folder_writes_png_beside_the_gltf(inputs, tmp_path):
    textures = tmp_path / "tex"
    textures.mkdir()
    Image.new("RGB", (2, 2), (1, 2, 3)).save(textures / "Shuttle.tga")
    out = tmp_path / "t"
    assert main(["convert", str(inputs / "shuttle.sod"), "--to", "gltf", "--textures", str(textures), "-o", str(out) + "/"]) == 0
    assert (out / "shuttle.png").is_file()
    assert main(["convert", str(inputs / "shuttle.sod"), "--to", "gltf", "--textures", str(tmp_path / "nope")]) == 2


def test_a_failing_file_is_reported_and_the_batch_goes_on(inputs, tmp_path, capsys):
    (inputs / "broken.sod").write_bytes(b"Storm3D_SW\x66\x66\xe6\x3f\x01")
    out = tmp_path / "out"
    assert main(["convert", str(inputs), "--to", "glb", "-o", str(out) + "/"]) == 1
    err = capsys.readouterr().err
    assert "broken.sod" in err and "3 inputs, 2 ok, 1 failed" in err
    assert sorted(p.name for p in out.iterdir()) == ["shuttle.glb", "shuttle_193.glb"]


def test_version_conversion_keeps_names_and_refuses_to_replace_inputs(inputs, tmp_path, capsys):
    before = (inputs / "shuttle.sod").read_bytes()
    assert main(["convert", str(inputs / "shuttle.sod"), "--version", "1.93"]) == 1
    assert "is an input; refusing to overwrite it (use --force)" in capsys.readouterr().err
    assert (inputs / "shuttle.sod").read_bytes() == before
    out = tmp_path / "v"
    assert main(["convert", str(inputs / "shuttle.sod"), "--version", "1.93", "-o", str(out) + "/"]) == 0
    assert sodschema.load(out / "shuttle.sod").version == "1.93"
    assert main(["convert", str(inputs / "shuttle.sod"), "--version", "1.6", "--force"]) == 0
    upgraded = sodschema.load(inputs / "shuttle.sod")
    assert upgraded.version == "1.6" and upgraded.magic == "Storm3D_SW" and upgraded.legacy_table == []


def test_what_the_target_cannot_hold_fails_unless_lossy(inputs, tmp_path, capsys):
    out = tmp_path / "s18.sod"
    assert main(["convert", str(inputs / "shuttle_193.sod"), "--version", "1.8", "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "mesh_flags" in err and "lossy" in err and not out.exists()
    assert main(["convert", str(inputs / "shuttle_193.sod"), "--version", "1.8", "--lossy", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "dropped 2 values" in printed and "  dropped nodes[13].mesh.mesh_flags: 4" in printed
    assert sodschema.load(out).version == "1.8"


@pytest.mark.parametrize("argv", [
    ["convert", "x.sod"],                                      # no target
    ["convert", "x.sod", "--to", "glb", "--version", "1.8"],   # both
    ["convert", "x.sod", "--to", "glb", "-o", "y.gltf"],       # -o disagrees with --to
    ["convert", "x.sod", "--version", "2.0"],                  # not a version
    ["convert", "x.sod", "--to", "glb", "--lossy"],            # --lossy without --version
    ["convert", "x.sod", "--version", "1.8", "--textures", "."],
])
def test_bad_command_lines_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as stop:
        raise SystemExit(main(argv))
    assert stop.value.code == 2
    assert capsys.readouterr().err


def test_version_conversion_down_to_1_2_needs_lossy_and_back_up_keeps_the_meshes(inputs, tmp_path, capsys):
    old = tmp_path / "old"
    assert main(["convert", str(inputs / "shuttle.sod"), "--version", "1.2", "-o", str(old) + "/"]) == 1
    err = capsys.readouterr().err
    assert "version 1.2 cannot hold 1 value of this 1.8 model; --lossy drops them" in err
    assert "nodes[*].mesh.cull_type: 1" in err
    assert main(["convert", str(inputs / "shuttle.sod"), "--version", "1.2", "--lossy", "-o", str(old) + "/"]) == 0
    assert "dropped nodes[13].mesh.cull_type: 1" in capsys.readouterr().out
    twelve = sodschema.load(old / "shuttle.sod")
    source = sodschema.load(inputs / "shuttle.sod")
    assert twelve.version == "1.2" and twelve.magic == "StarTrekDB"
    [mesh] = [n.mesh for n in twelve.nodes if n.mesh is not None]
    [group] = next(n.mesh for n in source.nodes if n.mesh is not None).vertex_lighting_groups
    assert mesh.lighting_material == group.lighting_material and len(mesh.polygons) == len(group.faces)
    new = tmp_path / "new"
    assert main(["convert", str(old / "shuttle.sod"), "--version", "1.8", "-o", str(new) + "/"]) == 0
    back = sodschema.load(new / "shuttle.sod")
    assert [n.mesh.vertex_lighting_groups for n in back.nodes if n.mesh is not None] == [[group]]
    assert [m.lighting_model for m in back.lighting_materials] == [m.lighting_model for m in source.lighting_materials]


def test_a_level_the_model_does_not_have_fails_the_export(tmp_path, capsys):
    out = tmp_path / "c.glb"
    assert main(["convert", str(EXAMPLES / "cruiser.sod"), "--to", "glb", "--lod", "7", "-o", str(out)]) == 1
    assert "--lod 7: this model has no level 7; it has 2 levels (0, 1)" in capsys.readouterr().err
    assert not out.exists()
    assert main(["convert", str(EXAMPLES / "cruiser.sod"), "--to", "glb", "--lod", "0", "-o", str(out)]) == 0


def test_an_import_beside_a_file_of_the_same_name_in_other_case_replaces_it(tmp_path, capsys):
    """``sod convert Rbattle.glb --to sod --force`` beside ``Rbattle.SOD`` writes ``Rbattle.SOD``
    (one file on Windows and macOS, and now here too), not a second ``Rbattle.sod``."""
    assert main(["convert", str(EXAMPLES / "shuttle.sod"), "--to", "glb", "-o", str(tmp_path / "Rbattle.glb")]) == 0
    old = tmp_path / "Rbattle.SOD"
    old.write_bytes(b"an older copy")
    assert main(["convert", str(tmp_path / "Rbattle.glb"), "--to", "sod"]) == 1
    assert "Rbattle.sod (as Rbattle.SOD) exists; refusing to replace it (use --force)" in capsys.readouterr().err
    assert main(["convert", str(tmp_path / "Rbattle.glb"), "--to", "sod", "--force"]) == 0
    assert f"-> {old} (SOD 1.8" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["Rbattle.SOD", "Rbattle.glb"]
    assert old.read_bytes() == (EXAMPLES / "shuttle.sod").read_bytes()


def test_texture_folders_are_repeatable_and_do_not_take_the_files(inputs, tmp_path):
    first, second = tmp_path / "mod", tmp_path / "game"
    first.mkdir()
    second.mkdir()
    Image.new("RGB", (2, 2), (9, 9, 9)).save(second / "Shuttle.tga")
    out = tmp_path / "t"
    assert main(["convert", "--to", "gltf", "--textures", str(first), "--textures", str(second),
                 str(inputs / "shuttle.sod"), "-o", str(out) + "/"]) == 0
    assert (out / "shuttle.png").is_file()


@pytest.mark.parametrize("many", [False, True])
def test_a_few_notes_are_listed_and_more_are_counted_with_the_way_to_see_them(many, tmp_path, capsys, monkeypatch):
    """Up to NOTES_SHOWN notes are listed under the file's line; more are counted, and the
    line says that -v lists them (which it then does)."""
    from sodschema.cli.commands.convert import NOTES_SHOWN
    import sodschema.gltf as gltf

    glb = tmp_path / "shuttle.glb"
    assert main(["convert", str(EXAMPLES / "shuttle.sod"), "--to", "glb", "-o", str(glb)]) == 0
    real = gltf.load_gltf
    made = [f"note number {i}" for i in range(NOTES_SHOWN + 1 if many else NOTES_SHOWN)]

    def noted(*args, **kwargs):
        result = real(*args, **kwargs)
        result.notes = made + result.notes
        return result

    monkeypatch.setattr(gltf, "load_gltf", noted)
    capsys.readouterr()
    out = tmp_path / "back.sod"
    assert main(["convert", str(glb), "--to", "sod", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    if many:
        assert f"{len(made)} notes: -v lists them)" in printed and "note number 0" not in printed
        assert main(["convert", str(glb), "--to", "sod", "-o", str(out), "--force", "-v"]) == 0
        printed = capsys.readouterr().out
    assert all(f"\n  {note}" in printed for note in made)
    assert "-v lists them" not in printed


def test_a_version_conversion_says_when_it_kept_a_material_once(tmp_path, capsys):
    """A material two 1.2 meshes share is held twice in 1.2; going up it is kept once, and
    the file's line says so (a note, listed: there is one)."""
    from sodschema import LegacyEntry, LightingMaterial, Mesh, Node, NodeType, Polygon, Sod

    square = dict(vertices=[[0, 0, 0], [1, 0, 0], [1, 1, 0]], texcoords=[[0, 0], [1, 0], [1, 1]])

    def mesh():
        return Mesh(texture="hulltex", lighting_material="hull", polygons=[Polygon(corners=[[0, 0], [1, 1], [2, 2]])],
                    **square)

    entry = LegacyEntry(first="hulltex", second="hulltex", data=bytes(7))
    sod = Sod(magic="StarTrekDB", version="1.2", legacy_table=[entry, entry],
              lighting_materials=[LightingMaterial(name="hull", lighting_model=3),
                                  LightingMaterial(name="hull", lighting_model=3)],
              nodes=[Node(node_type=NodeType.MESH, name="m_hull", mesh=mesh()),
                     Node(node_type=NodeType.MESH, name="m_fin", parent="m_hull", mesh=mesh())])
    old = tmp_path / "old.sod"
    old.write_bytes(sodschema.build(sod))
    out = tmp_path / "new.sod"
    assert main(["convert", str(old), "--version", "1.8", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "SOD 1.2 -> 1.8" in printed and ", 1 note)" in printed
    assert "\n  lighting_materials: kept once each 1 material defined again alike ('hull' 2 times" in printed
    assert [m.name for m in sodschema.load(out).lighting_materials] == ["hull"]
    assert main(["validate", str(out)]) == 0 and "L302" not in capsys.readouterr().out
