"""The `sod` command and `python -m sodschema`."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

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
