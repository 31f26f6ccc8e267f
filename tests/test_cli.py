"""The `sod` command and `python -m sodschema`."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import sodschema
from sodschema.cli import main

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_info_prints_version_counts_and_tree(capsys):
    assert main(["info", str(EXAMPLES / "shuttle.sod")]) == 0
    out = capsys.readouterr().out
    assert "SOD 1.8 (Storm3D_SW)" in out
    assert "nodes 14, meshes 1, vertices 24, triangles 36" in out
    assert "      hardpoints [null]\n        hp01 [hardpoint]" in out
    assert "e_exhaust [emitter] (@exhaust)" in out


def test_info_reports_bad_files_and_goes_on(tmp_path, capsys):
    bad = tmp_path / "bad.sod"
    bad.write_bytes(b"Storm3D_SW\x66\x66\xe6\x3f\x01")
    assert main(["info", str(bad), str(EXAMPLES / "shuttle_193.sod"), str(tmp_path / "nope.sod")]) == 1
    captured = capsys.readouterr()
    assert "SOD 1.93" in captured.out
    assert "bad.sod" in captured.err and "lighting_material_count" in captured.err
    assert "nope.sod: no such file" in captured.err


def test_python_dash_m_runs_the_same_command():
    result = subprocess.run([sys.executable, "-m", "sodschema", "info", str(EXAMPLES / "shuttle.sod")],
                            capture_output=True, text=True)
    assert result.returncode == 0 and "m_hull [mesh]" in result.stdout
    usage = subprocess.run([sys.executable, "-m", "sodschema"], capture_output=True, text=True)
    assert usage.returncode == 2 and "usage: sod" in usage.stderr


PROBE = """
import gc, sys
from sodschema import cli
from sodschema.cli.commands import info

def probe(args):
    # what the command sees: the collector on, the start-up's objects frozen out of collections
    print("enabled", gc.isenabled(), "frozen", gc.get_freeze_count())
    return 3

info.run = probe
sys.argv = ["sod", "info", sys.argv[1]]
cli.run()
"""


def test_the_program_runs_its_command_with_the_collector_on_and_the_start_up_frozen():
    result = subprocess.run([sys.executable, "-c", PROBE, str(EXAMPLES / "shuttle.sod")],
                            capture_output=True, text=True)
    assert result.returncode == 3, result.stderr  # run() exits with the command's status
    words = result.stdout.split()
    assert words[:2] == ["enabled", "True"]
    assert int(words[3]) > 10_000  # numpy, construct and the schema: tens of thousands of objects


def test_main_leaves_the_callers_collector_as_it_was(capsys):
    import gc

    frozen = gc.get_freeze_count()
    was = gc.isenabled()
    try:
        gc.disable()
        assert main(["info", str(EXAMPLES / "shuttle.sod")]) == 0
        assert not gc.isenabled()
        gc.enable()
        assert main(["info", str(EXAMPLES / "shuttle.sod")]) == 0
        assert gc.isenabled() and gc.get_freeze_count() == frozen
    finally:
        (gc.enable if was else gc.disable)()
    capsys.readouterr()


def test_a_double_dash_ends_the_options_wherever_it_stands(tmp_path, capsys):
    """A trailing ``--`` (``sod check FILE --``) used to be "unrecognized arguments"; what follows
    one is files, also after files given before it, even a name that starts with a dash."""
    shuttle = str(EXAMPLES / "shuttle.sod")
    assert main(["check", shuttle, "--"]) == 0
    assert main(["check", shuttle, "--json", "--"]) == 0
    capsys.readouterr()
    dashed = tmp_path / "-dashed.sod"
    dashed.write_bytes((EXAMPLES / "shuttle_193.sod").read_bytes())
    assert main(["info", shuttle, "--", str(dashed)]) == 0
    assert main(["info", "--", str(dashed)]) == 0
    out = capsys.readouterr().out
    assert out.count("SOD 1.93") == 2 and "SOD 1.8" in out
    try:
        main(["info", shuttle, "--bogus", "--", shuttle])
    except SystemExit as stop:
        assert stop.code == 2
    else:
        raise AssertionError("an unknown option before -- is still a usage error")
    assert "unrecognized arguments: --bogus" in capsys.readouterr().err


def test_folder_options_take_one_folder_each_and_leave_the_files(tmp_path, capsys):
    """``sod check --textures DIR FILE`` used to fail with "the following arguments are required:
    FILE": a many-valued option took the file as a second folder."""
    textures, sprites, base = (tmp_path / name for name in ("textures", "sprites", "base"))
    for folder in (textures, sprites, base):
        folder.mkdir()
    (textures / "shuttle.tga").write_bytes(bytes([0, 0, 2]) + bytes(9) + bytes([1, 0, 1, 0, 24, 0]) + bytes(3))
    (sprites / "lights.spr").write_text("sprite_table\n@sprite_node redlight s const (.5,.5) (1,0,0)\n"
                                        "@sprite_node greenlight s const (.5,.5) (0,1,0)\n"
                                        "@emitter exhaust\ntype=spray\n@end_emitter\n")
    (base / "stock.sod").write_bytes((EXAMPLES / "cruiser.sod").read_bytes())
    shuttle = str(EXAMPLES / "shuttle.sod")
    assert main(["check", "--textures", str(textures), shuttle]) == 0
    assert "X701" not in capsys.readouterr().out
    assert main(["check", "--textures", str(tmp_path), "--textures", str(textures), "--sprites", str(sprites),
                 "--base", str(base), "--base", str(EXAMPLES / "shuttle_193.sod"), shuttle, "--json"]) == 0
    captured = capsys.readouterr()
    assert '"X701"' not in captured.out and "X711" not in captured.out
    assert "texture names not checked" not in captured.err and "sprite and emitter names not checked" not in captured.err
    assert main(["render", "--textures", str(textures), shuttle, "-o", str(tmp_path / "s.png")]) == 0
    assert main(["render", "--textures", str(tmp_path / "nowhere"), shuttle]) == 2
    assert "--textures " + str(tmp_path / "nowhere") + ": not a folder" in capsys.readouterr().err


def test_counted_nouns_take_the_number_they_follow(tmp_path, capsys):
    one = sodschema.Sod(version="1.8", lighting_materials=[sodschema.LightingMaterial(name="m")], nodes=[
        sodschema.Node(node_type=sodschema.NodeType.MESH, name="tri", mesh=sodschema.Mesh(
            texture="", vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0]], texcoords=[],
            vertex_lighting_groups=[sodschema.VertexLightingGroup(lighting_material="m",
                                                                   faces=[[[0, 0], [1, 0], [2, 0]]])]))])
    path = tmp_path / "one.sod"
    sodschema.save(one, path)
    assert main(["info", str(path)]) == 0
    assert "tri [mesh] (3 vertices, 1 triangle)" in capsys.readouterr().out
    assert main(["generate", "-n", "1", "--version", "any", str(tmp_path / "any")]) == 0
    out = capsys.readouterr().out
    assert "wrote 1 plausible SOD file (any version, " in out and "SOD any" not in out
    assert main(["generate", "-n", "2", "--version", "any", "--structural", str(tmp_path / "many")]) == 0
    assert "wrote 2 structural SOD files (any version, " in capsys.readouterr().out


def test_a_double_dash_before_the_files_of_zfs_pack(tmp_path):
    plain, dashed = tmp_path / "plain.odf", tmp_path / "-dashed.odf"
    plain.write_text("a = 1\n")
    dashed.write_text("b = 2\n")
    archive = tmp_path / "mod.zfs"
    assert main(["zfs", "pack", str(plain), "-o", str(archive), "--", str(dashed)]) == 0
    from sodschema.game import zfsarchives

    assert [e.name for e in zfsarchives.load(archive).entries] == ["plain.odf", "-dashed.odf"]
