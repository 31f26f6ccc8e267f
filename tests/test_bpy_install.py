"""The test session makes the Blender 4.5 module itself (tests/conftest.py), once and under a
lock, with the commands ``.ci/run`` runs. Proven here with a stand-in for the commands, in a
temporary folder: the real environment (about 370 MB) is neither made nor touched."""

from __future__ import annotations

import fcntl
import shlex
import subprocess
from pathlib import Path

import pytest

import conftest
from conftest import BPY_INSTALL, BPY_REQUIREMENT, BPY_VENV, install_bpy

TOP = Path(__file__).resolve().parent.parent


class _FakeCommands:
    """Runs nothing: makes what the venv and pip commands would make (a ``bin/python`` and the
    ``bpy`` package's metadata), records each command, and checks the install lock is held."""

    def __init__(self, prefix: Path, *, fail: str = "") -> None:
        self.prefix, self.fail, self.ran = prefix, fail, []

    def __call__(self, command, **kwargs):
        lock = self.prefix.parent / f".{self.prefix.name}.install.lock"
        with open(lock) as other:  # another worker cannot take the lock while this one installs
            with pytest.raises(BlockingIOError):
                fcntl.flock(other, fcntl.LOCK_EX | fcntl.LOCK_NB)
        self.ran.append(list(command))
        if self.fail and self.fail in command:
            return subprocess.CompletedProcess(command, 1, "", "ERROR: No matching distribution found for bpy")
        if "venv" in command:
            (self.prefix / "bin").mkdir(parents=True)
            (self.prefix / "bin" / "python").write_text("")
        else:
            (self.prefix / "lib" / "python3.11" / "site-packages" / "bpy-4.5.18.dist-info").mkdir(parents=True)
        return subprocess.CompletedProcess(command, 0, "", "")


def test_the_session_makes_the_module_once_with_the_ci_commands(tmp_path):
    prefix = tmp_path / ".ci" / "bpy45"
    fake = _FakeCommands(prefix)
    assert install_bpy(prefix, run=fake) == ""
    python = str(prefix / "bin" / "python")
    assert fake.ran == [["python3", "-m", "venv", str(prefix)],
                        [python, "-m", "pip", "install", "--quiet", BPY_REQUIREMENT]]
    assert install_bpy(prefix, run=fake) == "" and len(fake.ran) == 2  # there now: nothing runs again


def test_an_environment_without_the_module_gets_only_the_pip_install(tmp_path):
    prefix = tmp_path / "bpy45"
    (prefix / "bin").mkdir(parents=True)
    (prefix / "bin" / "python").write_text("")
    fake = _FakeCommands(prefix)
    assert install_bpy(prefix, run=fake) == ""
    assert [c[1:4] for c in fake.ran] == [["-m", "pip", "install"]]


def test_a_failed_install_says_which_command_and_why(tmp_path):
    prefix = tmp_path / "bpy45"
    problem = install_bpy(prefix, run=_FakeCommands(prefix, fail="pip"))
    assert "pip install --quiet bpy==4.5.*" in problem and "No matching distribution" in problem


def test_without_python3_it_says_so(tmp_path, monkeypatch):
    monkeypatch.setattr(conftest.shutil, "which", lambda program: None)
    problem = install_bpy(tmp_path / "bpy45", run=_FakeCommands(tmp_path / "bpy45"))
    assert problem.startswith("python3 is not installed") and shlex.join(BPY_INSTALL) in problem


def test_sod_bpy_python_is_used_as_given(tmp_path, monkeypatch):
    python = tmp_path / "python"
    python.write_text("")
    monkeypatch.setenv("SOD_BPY_PYTHON", str(python))
    monkeypatch.setattr(conftest, "install_bpy", lambda *a, **k: pytest.fail("installed although given"))
    assert conftest.bpy_python() == str(python)


def test_ci_makes_the_module_with_the_session_s_commands():
    """.ci/run makes the same environment with the same commands (before the clock starts)."""
    ci = (TOP / ".ci" / "run").read_text().splitlines()
    assert shlex.join(BPY_VENV) in ci and shlex.join(BPY_INSTALL) in ci


def test_the_readme_says_the_first_run_downloads_blender():
    readme = (TOP / "README.md").read_text(encoding="utf-8")
    assert "370 MB" in readme and "Blender 4.5" in readme and conftest.BLENDER_APT in readme
