"""``sod blender install`` and ``sod blender package``: the add-on lands where Blender 3.4 finds
it, enabled, in a clean user folder (``BLENDER_USER_SCRIPTS`` and ``BLENDER_USER_CONFIG`` in a
temporary folder), and its operators run there: the project's example ship imports and exports
byte for byte. Without Blender on PATH the Blender parts skip (under ``CI`` they fail)."""

from __future__ import annotations

import json
import os
import subprocess
import zipfile
from pathlib import Path

import pytest

from sodschema.cli import main
from sodschema.cli.commands.blender import ADDON, blender_environment

HERE = Path(__file__).resolve().parent
EXAMPLE = HERE.parent / "examples" / "cruiser.sod"


def _blender() -> str:
    from conftest import blender_program

    return blender_program()


@pytest.fixture
def clean_blender(tmp_path, monkeypatch):
    """A Blender 3.4 whose user scripts and preferences are in empty temporary folders."""
    blender = _blender()
    monkeypatch.setenv("BLENDER_USER_SCRIPTS", str(tmp_path / "scripts"))
    monkeypatch.setenv("BLENDER_USER_CONFIG", str(tmp_path / "config"))
    return blender


def _operators_run(blender: str, tmp_path: Path) -> None:
    """Start that Blender as a user would (its preferences read) and import and export the example."""
    out = tmp_path / "cruiser-again.sod"
    jobs = tmp_path / "jobs.json"
    jobs.write_text(json.dumps([{"in": str(EXAMPLE), "out": str(out)}]))
    env = blender_environment(blender)
    env["SOD_ADDON_ENABLED"] = ADDON
    proc = subprocess.run([blender, "-b", "--python-exit-code", "1", "--python", str(HERE / "blender" / "sod_addon.py"),
                           "--", str(jobs)], capture_output=True, text=True, env=env, timeout=600, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert f"SODJOB ok {out}" in proc.stdout, proc.stdout[-2000:]
    assert out.read_bytes() == EXAMPLE.read_bytes()


def test_package_writes_a_zip_with_the_addon_and_its_libraries(tmp_path, capsys):
    out = tmp_path / "sod-addon.zip"
    assert main(["blender", "package", "-o", str(out)]) == 0
    with zipfile.ZipFile(out) as z:
        names = z.namelist()
        init = z.read(f"{ADDON}/__init__.py").decode()
    assert {n.split("/")[0] for n in names} == {ADDON}
    assert f"{ADDON}/blender_manifest.toml" in names
    for module in ("sodschema/__init__.py", "sodschema/blender/ui.py", "sodschema/codec/__init__.py", "construct/__init__.py"):
        assert f"{ADDON}/vendor/{module}" in names, module
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)
    assert "bl_info" in init and "def register" in init
    assert str(out) in capsys.readouterr().out


def test_the_zip_installs_into_a_clean_blender_and_its_operators_run(clean_blender, tmp_path):
    archive = tmp_path / "sod-addon.zip"
    assert main(["blender", "package", "-o", str(archive)]) == 0
    script = ("import bpy\n"
              f"bpy.ops.preferences.addon_install(filepath={str(archive)!r})\n"
              f"bpy.ops.preferences.addon_enable(module={ADDON!r})\n"
              "bpy.ops.wm.save_userpref()\n")
    proc = subprocess.run([clean_blender, "-b", "--python-exit-code", "1", "--python-expr", script], capture_output=True,
                          text=True, env=blender_environment(clean_blender), timeout=600, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert (tmp_path / "scripts" / "addons" / ADDON / "vendor" / "construct").is_dir()
    _operators_run(clean_blender, tmp_path)


def test_the_zip_installs_from_disk_in_blender_4_5_and_its_operators_run(tmp_path):
    """Blender 4.5's Install from Disk (``extensions.package_install_files``) takes the zip into
    a clean user folder as an add-on and enables it; the example ship comes back byte for byte,
    and the default scene's cube, not part of the ship, is left out of the export."""
    from test_blender_addon import _bpy_python

    python = _bpy_python()
    archive = tmp_path / "sod-addon.zip"
    assert main(["blender", "package", "-o", str(archive)]) == 0
    out = tmp_path / "cruiser-again.sod"
    script = ("import os, sys, bpy\n"
              f"bpy.ops.extensions.package_install_files(filepath={str(archive)!r}, repo='user_default', enable_on_install=True)\n"
              f"print('ENABLED', {ADDON!r} in bpy.context.preferences.addons, flush=True)\n"
              f"bpy.ops.import_scene.sod(filepath={str(EXAMPLE)!r})\n"
              f"bpy.ops.export_scene.sod(filepath={str(out)!r})\n"
              "sys.stdout.flush(); os._exit(0)\n")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    for what in ("SCRIPTS", "CONFIG", "RESOURCES", "EXTENSIONS"):
        env[f"BLENDER_USER_{what}"] = str(tmp_path / what.lower())
    proc = subprocess.run([python, "-c", script], capture_output=True, text=True, env=env, timeout=600,
                          stdin=subprocess.DEVNULL)
    assert "ENABLED True" in proc.stdout, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert (tmp_path / "scripts" / "addons" / ADDON / "vendor" / "sodschema").is_dir()
    assert out.read_bytes() == EXAMPLE.read_bytes()
    assert "object 'Cube' left out" in proc.stdout


def test_install_puts_the_addon_into_blenders_user_folder_enabled(clean_blender, tmp_path, capsys):
    assert main(["blender", "install", "--blender", clean_blender]) == 0
    where = tmp_path / "scripts" / "addons" / ADDON
    assert str(where) in capsys.readouterr().out
    assert (where / "__init__.py").is_file() and (where / "vendor" / "sodschema" / "blender" / "exporter.py").is_file()
    _operators_run(clean_blender, tmp_path)


def test_install_without_a_blender_says_so(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PATH", str(tmp_path))
    assert main(["blender", "install"]) == 1
    assert "no Blender found" in capsys.readouterr().err
    assert main(["blender", "install", "--blender", str(tmp_path / "nothing")]) == 1
    assert f"no Blender at {tmp_path / 'nothing'}" in capsys.readouterr().err
