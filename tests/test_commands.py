"""The sod commands of issue 5 part A: info, dump, build, and what every command shares."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import sodschema
from conftest import corpus_files
from sodschema import Node, Sod
from sodschema.cli import COMMANDS, main
from sodschema.derived import jsonform

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SHUTTLE = EXAMPLES / "shuttle.sod"


# --------------------------------------------------------------------------------------------
# every command


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_has_help(command, capsys):
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: sod {command}")
    assert "-h, --help" in out


def test_the_command_list_has_every_command_in_its_help(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert all(command in out for command in COMMANDS)


@pytest.mark.parametrize("argv", [["frobnicate"], ["dump", "--no-such-option", str(SHUTTLE)], ["dump"],
                                  ["validate", "-j", "0", str(SHUTTLE)]])
def test_bad_command_lines_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2 and "usage: sod" in capsys.readouterr().err


def test_python_dash_m_exit_status():
    result = subprocess.run([sys.executable, "-m", "sodschema", "validate", str(SHUTTLE)], capture_output=True, text=True)
    assert result.returncode == 0 and "0 errors" in result.stderr


# --------------------------------------------------------------------------------------------
# sod info


def test_info_shows_roles_and_role_counts(capsys):
    assert main(["info", str(SHUTTLE)]) == 0
    out = capsys.readouterr().out
    assert "hardpoints 2, damage points 2, sprites 2, emitters 1, LODs 1" in out
    assert "        engines [damage point]\n" in out
    assert "        Lod0 [lod]\n          m_hull [mesh] (24 vertices, 36 triangles, shuttle)" in out
    assert "redlight [sprite]" in out and "textures: shuttle" in out


def test_info_json_is_one_document_for_all_files(capsys):
    assert main(["info", "--json", str(SHUTTLE), str(EXAMPLES / "shuttle_193.sod")]) == 0
    doc = json.loads(capsys.readouterr().out)
    first, second = doc["files"]
    assert first["version"] == "1.8" and second["version"] == "1.93"
    assert first["counts"]["triangles"] == 36 and first["counts"]["legacy_entries"] is None
    assert first["roles"]["hardpoint"] == 2 and first["lighting_materials"] == ["shuttle_hull"]
    tree = first["tree"]
    assert [n["index"] for n in tree] == sorted(n["index"] for n in tree)  # shuttle is in pre-order
    hp01 = next(n for n in tree if n["name"] == "hp01")
    assert hp01["role"] == "hardpoint" and tree[hp01["parent"]]["name"] == "hardpoints" and hp01["depth"] == 2
    mesh = next(n for n in tree if n["type"] == "mesh")
    assert mesh["textures"] == ["shuttle"] and mesh["vertices"] == 24


def test_info_copes_with_a_deep_chain_and_broken_hierarchy(tmp_path, capsys):
    nodes = [Node(name="n0")] + [Node(name=f"n{i}", parent=f"n{i - 1}") for i in range(1, 3000)]
    nodes.append(Node(name="lost", parent="nobody"))
    path = tmp_path / "deep.sod"
    path.write_bytes(sodschema.build(Sod(nodes=nodes)))
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "(depth 2999) n2999 [null]" in out and "lost [null] [parent not found]" in out
    assert max(len(line) for line in out.splitlines()) < 120
    assert main(["info", "--json", str(path)]) == 0
    tree = json.loads(capsys.readouterr().out)["files"][0]["tree"]
    assert tree[2999]["depth"] == 2999 and tree[-1]["parent_not_found"] == "nobody"


# --------------------------------------------------------------------------------------------
# sod dump / sod build


def _sample() -> list:
    """The smallest and the largest corpus file of each version."""
    files = [p.values[0] for p in corpus_files()]
    if files == [None] or not files:
        return files
    by_version: dict[str, list] = {}
    for f in sorted(files, key=lambda f: f.size):
        by_version.setdefault(f.version, []).append(f)
    chosen = {g[0].path: g[0] for g in by_version.values()} | {g[-1].path: g[-1] for g in by_version.values()}
    return list(chosen.values())


def test_dump_then_build_gives_the_same_bytes_through_the_commands(tmp_path, capsys):
    sample = _sample()
    if sample == [None]:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    assert sample, "SOD_CORPUS has no MANIFEST.tsv (folder missing?)"
    inputs = [str(f.path) for f in sample] + [str(SHUTTLE)]
    assert main(["dump", "-o", str(tmp_path / "json") + os.sep, *inputs]) == 0
    assert main(["build", "-o", str(tmp_path / "sod") + os.sep, str(tmp_path / "json")]) == 0
    for name in inputs:
        source = Path(name)
        assert (tmp_path / "sod" / (source.stem + ".sod")).read_bytes() == source.read_bytes(), name
    err = capsys.readouterr().err
    assert f"{len(inputs)} inputs, {len(inputs)} ok, 0 failed" in err


def test_dump_writes_beside_the_input_and_build_refuses_to_replace_an_input(tmp_path, capsys):
    sod_path = tmp_path / "ship.sod"
    sod_path.write_bytes(SHUTTLE.read_bytes())
    assert main(["dump", str(sod_path)]) == 0
    json_path = tmp_path / "ship.json"
    assert jsonform.loads(json_path.read_text()) == sodschema.load(SHUTTLE)
    assert f"{sod_path} -> {json_path}" in capsys.readouterr().out
    before = json_path.read_bytes()
    assert main(["build", str(json_path), "-o", str(json_path), "--force"]) == 2  # SOD bytes in a .json name
    assert "a .json name says JSON, but this writes SOD" in capsys.readouterr().err
    assert json_path.read_bytes() == before
    assert main(["convert", str(sod_path), "--version", "1.8", "-o", str(sod_path)]) == 1
    assert "is an input; refusing to overwrite it (use --force)" in capsys.readouterr().err
    sod_path.write_bytes(b"a modder's original")
    assert main(["build", str(json_path)]) == 1  # beside the input: ship.sod exists, not an input
    assert f"{sod_path} exists; refusing to replace it (use --force)" in capsys.readouterr().err
    assert sod_path.read_bytes() == b"a modder's original"
    assert main(["build", str(json_path), "--force"]) == 0
    assert sod_path.read_bytes() == SHUTTLE.read_bytes()


def test_build_reports_the_json_path_and_goes_on(tmp_path, capsys):
    good = tmp_path / "good.json"
    good.write_text(jsonform.dumps(sodschema.load(SHUTTLE)))
    doc = json.loads(good.read_text())
    doc["nodes"][3]["local_transform"][1] = [0.0, "up"]
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    (tmp_path / "nan.json").write_text(good.read_text().replace('"specular_power": 12.0', '"specular_power": NaN'))
    (tmp_path / "text.json").write_text("{not json")
    assert main(["build", str(tmp_path), "-o", str(tmp_path / "out") + os.sep]) == 1
    err = capsys.readouterr().err
    assert "bad.json: bad SOD JSON: " in err and "[at $.nodes[3].local_transform[1]" in err
    assert "nan.json: " in err and '"f32"' in err
    assert "text.json: not valid JSON" in err and "line 1" in err
    assert "4 inputs, 1 ok, 3 failed" in err
    assert (tmp_path / "out" / "good.sod").read_bytes() == SHUTTLE.read_bytes()
    assert not (tmp_path / "out" / "bad.sod").exists()


def test_dump_reports_unparsable_files_and_missing_inputs(tmp_path, capsys):
    broken = tmp_path / "broken.sod"
    broken.write_bytes(SHUTTLE.read_bytes()[:100])
    status = main(["dump", "-o", str(tmp_path / "out") + os.sep, str(broken), str(SHUTTLE), str(tmp_path / "none*.sod")])
    assert status == 1
    err = capsys.readouterr().err
    assert f"{broken}: file ends inside" in err and "byte offset" in err
    assert "none*.sod: no file matches" in err
    assert (tmp_path / "out" / "shuttle.json").is_file() and not (tmp_path / "out" / "broken.json").exists()


# --------------------------------------------------------------------------------------------
# what a first use ran into: each a regression test


def test_a_version_conversion_keeps_the_input_name_whatever_its_case(tmp_path, capsys):
    ship = tmp_path / "Ship.SOD"  # 86 of 94 stock files end in .SOD
    ship.write_bytes((EXAMPLES / "shuttle_193.sod").read_bytes())
    assert main(["convert", str(ship), "--version", "1.8", "--lossy"]) == 1
    assert "is an input; refusing to overwrite it (use --force)" in capsys.readouterr().err
    assert main(["convert", str(ship), "--version", "1.8", "--lossy", "--force"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["Ship.SOD"]  # no second file Ship.sod
    assert sodschema.load(ship).version == "1.8"
    assert main(["convert", str(ship), "--version", "1.93", "-o", str(tmp_path / "out") + os.sep]) == 0
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["Ship.SOD"]


def test_an_output_differing_from_an_input_only_in_case_is_that_input(tmp_path, capsys):
    ship = tmp_path / "Ship.SOD"
    ship.write_bytes(SHUTTLE.read_bytes())
    assert main(["convert", str(ship), "--version", "1.93", "-o", str(tmp_path / "ship.sod")]) == 1
    assert "is an input" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["Ship.SOD"]


def test_an_existing_file_that_is_not_an_input_is_not_replaced_without_force(tmp_path, capsys):
    json_path = tmp_path / "fb.json"
    assert main(["dump", str(SHUTTLE), "-o", str(json_path)]) == 0
    original = tmp_path / "fb.SOD"
    original.write_bytes(b"the modder's original model")
    assert main(["build", str(json_path), "-o", str(original)]) == 1
    assert f"{original} exists; refusing to replace it (use --force)" in capsys.readouterr().err
    assert main(["build", str(json_path), "-o", str(tmp_path / "FB.sod")]) == 1  # the same file on Windows
    assert f"{tmp_path / 'FB.sod'} (as fb.SOD) exists" in capsys.readouterr().err
    assert original.read_bytes() == b"the modder's original model"
    assert main(["build", str(json_path), "-o", str(original), "--force"]) == 0
    assert original.read_bytes() == SHUTTLE.read_bytes()
    assert main(["dump", str(SHUTTLE), "-o", str(json_path)]) == 1  # every command that writes
    assert main(["dump", str(SHUTTLE), "-o", str(json_path), "--force"]) == 0


def test_a_write_error_names_the_output_asked_for_not_the_temporary_file(tmp_path, capsys):
    wanted = tmp_path / "missing" / "saber.glb"
    assert main(["convert", str(SHUTTLE), "--to", "glb", "-o", str(wanted)]) == 1
    err = capsys.readouterr().err
    assert f"cannot write {wanted}: folder {wanted.parent} does not exist" in err
    assert ".tmp" not in err
    folder_in_the_way = tmp_path / "x.json"
    folder_in_the_way.mkdir()
    (folder_in_the_way / "keep").write_text("")
    assert main(["dump", str(SHUTTLE), "-o", str(folder_in_the_way / "keep" / "x.json")]) == 1
    err = capsys.readouterr().err
    assert "is not a folder" in err and ".tmp" not in err


def test_a_folder_with_no_sod_files_says_so(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "notes.txt").write_text("no models here")
    assert main(["info", str(tmp_path / "empty")]) == 1
    err = capsys.readouterr().err
    assert f"{tmp_path / 'empty'}: folder holds no SOD files" in err and "no such file" not in err
    assert main(["build", str(tmp_path / "empty")]) == 1
    assert "folder holds no .json files" in capsys.readouterr().err


@pytest.mark.parametrize("command, why", [
    (["convert", "--to", "glb"], "this writes binary glTF files (.glb), not text"),
    (["convert", "--version", "1.93"], "this writes SOD files (.sod), not text"),
    (["convert", "--to", "gltf"], "a .gltf has its .bin beside it, two files"),
])
def test_o_dash_is_refused_where_the_output_is_binary_or_several_files(tmp_path, monkeypatch, capsys, command, why):
    monkeypatch.chdir(tmp_path)
    assert main([command[0], str(SHUTTLE), *command[1:], "-o", "-"]) == 2
    err = capsys.readouterr().err
    assert "-o -: the output is a file, not standard output" in err and why in err
    assert list(tmp_path.iterdir()) == []
    assert main([command[0], str(SHUTTLE), *command[1:], "-o", "./-"]) == 0  # a file named - when asked plainly
    assert "-" in [p.name for p in tmp_path.iterdir()]  # (with its -.bin for --to gltf)
    capsys.readouterr()


@pytest.mark.parametrize("command, named, says", [
    (["dump"], "ship.SOD", "a .sod name says SOD, but this writes JSON (.json); name it .json"),
    (["dump"], "ship.png", "a .png name says PNG picture, but this writes JSON"),
    (["convert", "--version", "1.93"], "ship.json", "a .json name says JSON, but this writes SOD (.sod)"),
    (["convert", "--to", "glb"], "ship.sod", "a .sod name says SOD, but this writes binary glTF (.glb)"),
])
def test_an_o_file_named_for_another_format_is_refused(tmp_path, capsys, command, named, says):
    target = tmp_path / named
    assert main([command[0], str(SHUTTLE), *command[1:], "-o", str(target), "--force"]) == 2
    assert says in capsys.readouterr().err
    assert not target.exists()


def test_an_o_file_of_no_known_format_or_of_the_command_s_own_is_written(tmp_path, capsys):
    assert main(["dump", str(SHUTTLE), "-o", str(tmp_path / "ship.txt")]) == 0  # the user's choice of name
    assert json.loads((tmp_path / "ship.txt").read_text())["version"] == "1.8"
    assert main(["dump", str(SHUTTLE), "-o", str(tmp_path / "ship.JSON")]) == 0  # any case
    assert main(["convert", str(SHUTTLE), "--version", "1.93", "-o", str(tmp_path / "Ship.SOD")]) == 0
    assert main(["render", str(SHUTTLE), "-o", str(tmp_path / "ship.JPG")]) == 0  # render writes every picture format
    assert (tmp_path / "ship.JPG").read_bytes()[:2] == b"\xff\xd8"
    capsys.readouterr()


def test_render_o_dash_is_refused_as_binary(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["render", str(SHUTTLE), "-o", "-"]) == 2
    assert "-o -: the output is a file, not standard output: this writes PNG picture files (.png)" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_o_is_a_folder_only_when_it_exists_or_ends_with_a_separator(tmp_path, capsys):
    one = tmp_path / "one.json"
    two = [str(SHUTTLE), str(EXAMPLES / "shuttle_193.sod")]
    assert main(["dump", *two, "-o", str(one)]) == 2  # several inputs, -o names a file
    assert "2 inputs need a folder" in capsys.readouterr().err
    assert not one.exists()
    assert main(["dump", *two, "-o", str(tmp_path / "new") + "/"]) == 0
    assert sorted(p.name for p in (tmp_path / "new").iterdir()) == ["shuttle.json", "shuttle_193.json"]
    assert main(["dump", *two, "-o", str(tmp_path / "new"), "--force"]) == 0  # an existing folder
    assert main(["dump", str(SHUTTLE), "-o", str(tmp_path / "single.json")]) == 0
    assert (tmp_path / "single.json").is_file()


def test_the_lossy_refusal_names_the_flag_and_summarises(tmp_path, capsys):
    sod = sodschema.load(EXAMPLES / "shuttle_193.sod")
    mesh_node = next(n for n in sod.nodes if n.mesh is not None)
    for i in range(60):
        copy = sodschema.parse(sodschema.build(sod)).nodes[13]
        copy.name = f"m_copy{i}"
        sod.nodes.append(copy)
    assert mesh_node.mesh.mesh_flags == 4
    path = tmp_path / "many.sod"
    sodschema.save(sod, path)
    assert main(["convert", str(path), "--version", "1.8", "-o", str(tmp_path / "out.sod")]) == 1
    err = capsys.readouterr().err
    assert "--lossy drops them" in err and "convert lossy" not in err
    assert "cannot hold 62 values" in err
    assert "nodes[*].mesh.mesh_flags: 61 (" in err and "nodes[13].mesh.mesh_flags = 4" in err
    assert "... 58 more" in err and len(err) < 1200, err


def test_explain_takes_several_files(tmp_path, capsys):
    assert main(["explain", str(SHUTTLE), str(EXAMPLES / "shuttle_193.sod"), "--limit", "1"]) == 0
    out = capsys.readouterr().out
    assert f"{SHUTTLE}: SOD 1.8" in out and f"{EXAMPLES / 'shuttle_193.sod'}: SOD 1.93" in out
    assert out.count("magic") == 2
    assert main(["explain", str(SHUTTLE), str(tmp_path / "none.sod")]) == 1
    assert "none.sod: no such file" in capsys.readouterr().err


def test_json_outputs_list_the_inputs_that_failed(tmp_path, capsys):
    broken = tmp_path / "broken.sod"
    broken.write_bytes(b"Storm3D_SW\x66\x66\xe6\x3f\x01")
    assert main(["info", "--json", str(SHUTTLE), str(broken), str(tmp_path / "none.sod")]) == 1
    files = json.loads(capsys.readouterr().out)["files"]
    assert [f["file"] for f in files] == [str(SHUTTLE), str(broken), str(tmp_path / "none.sod")]
    assert "file ends inside" in files[1]["error"] and files[2] == {"file": str(tmp_path / "none.sod"),
                                                                      "error": "no such file"}


def test_counted_nouns_are_singular_for_one(tmp_path, capsys):
    from sodschema.base.words import count

    assert [count(n, "byte") for n in (0, 1, 2)] == ["0 bytes", "1 byte", "2 bytes"]
    assert count(1, "vertex", "vertices") == "1 vertex" and count(3, "vertex", "vertices") == "3 vertices"
    assert main(["info", str(tmp_path / "none.sod")]) == 1
    assert "1 input, 0 ok, 1 failed" in capsys.readouterr().err
    tri = Sod(nodes=[Node(name="root")])
    sodschema.save(tri, tmp_path / "t.sod")
    assert main(["explain", str(tmp_path / "t.sod"), "--path", "nodes[0].mesh"]) == 2
    capsys.readouterr()


def test_build_warns_with_validates_errors_and_still_writes(tmp_path, capsys):
    from sodschema.derived.jsonform import dumps

    doc = json.loads(dumps(sodschema.load(SHUTTLE)))
    faces = doc["nodes"][13]["mesh"]["vertex_lighting_groups"][0]["faces"]
    faces[1][1][0] = 999  # beyond the 24 vertices
    source = tmp_path / "bad.json"
    source.write_text(json.dumps(doc))
    assert main(["build", str(source)]) == 0
    out, err = capsys.readouterr()
    assert (tmp_path / "bad.sod").is_file() and "bad.sod" in out
    assert f"sod build: {source}: warning: M201 nodes[13].mesh.vertex_lighting_groups[0].faces" in err
    assert "1 face of vertex lighting group 0 of mesh of node 'm_hull' indexes beyond its 24 vertices" in err


# --------------------------------------------------------------------------------------------
# -o -: standard output, where the output is one file of text or JSON


def test_dump_o_dash_prints_the_json_and_says_so_on_stderr(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["dump", str(SHUTTLE), "-o", str(tmp_path / "file.json")]) == 0
    capsys.readouterr()
    assert main(["dump", str(SHUTTLE), "-o", "-"]) == 0
    out, err = capsys.readouterr()
    assert out == (tmp_path / "file.json").read_text(encoding="utf-8")  # the file's bytes, nothing else
    assert json.loads(out)["version"] == "1.8" and f"{SHUTTLE} -> -" in err
    assert [p.name for p in tmp_path.iterdir()] == ["file.json"]  # nothing written beside the input or here


def test_dump_o_dash_takes_one_input(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["dump", str(SHUTTLE), str(EXAMPLES / "shuttle_193.sod"), "-o", "-"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "standard output takes the output of one input, not of 2 inputs" in err
    assert list(tmp_path.iterdir()) == []


def test_doc_o_dash_prints_one_format(tmp_path, monkeypatch, capsys):
    from sodschema.derived.spec import generate

    monkeypatch.chdir(tmp_path)
    assert main(["doc", "--format", "zfs-ksy", "-o", "-"]) == 0
    assert capsys.readouterr().out == generate(["zfs-ksy"])["zfs.ksy"]
    assert main(["doc", "-o", "-"]) == 2
    assert "--format all writes 5 files; say which" in capsys.readouterr().err
    assert main(["doc", "--format", "md", "--check", "-o", "-"]) == 2
    assert "--check compares the files of a folder" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv, says", [
    (["generate", "-", "-n", "1"], "several, and binary"),
    (["blender", "package", "-o", "-"], "a zip is binary"),
    (["build", "x.json", "-o", "-"], "this writes SOD files (.sod), not text"),
])
def test_o_dash_is_refused_by_the_other_writers(tmp_path, monkeypatch, capsys, argv, says):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "x.json").write_text("{}")
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and says in err
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"]


def test_an_import_o_dash_is_refused_as_binary(tmp_path, capsys):
    pytest.importorskip("pygltflib")
    glb = tmp_path / "ship.glb"
    assert main(["convert", str(SHUTTLE), "--to", "glb", "-o", str(glb)]) == 0
    capsys.readouterr()
    assert main(["convert", str(glb), "--to", "sod", "-o", "-"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "this writes SOD files (.sod), not text" in err
    assert [p.name for p in tmp_path.iterdir()] == ["ship.glb"]
