"""The public surface: every name of ``sodschema.__all__`` documented, the version names current
after the table changes, and the public modules importable by their documented names."""

from __future__ import annotations

import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest

import sodschema

TOP = Path(__file__).resolve().parent.parent
API = TOP / "docs" / "python-api.md"


def test_every_public_name_is_named_in_the_python_api_docs():
    text = API.read_text(encoding="utf-8")
    named = set(re.findall(r"`([A-Za-z_]\w*)(?:\([^`]*\))?`", text))  # `name` or `name(args)`
    assert sorted(set(sodschema.__all__) - named) == []


def test_every_public_module_is_named_in_the_python_api_docs():
    text = API.read_text(encoding="utf-8")
    for name, inner in sodschema.MODULES.items():
        assert f"| `sodschema.{name}` | `sodschema.{inner}`" in text, name


def test_supported_and_versions_follow_the_version_table(made_up_version):
    from sodschema.format import versions

    assert made_up_version in sodschema.SUPPORTED and sodschema.SUPPORTED == versions.TABLE.supported
    assert sodschema.VERSIONS[-1].name == made_up_version and sodschema.VERSIONS == versions.TABLE.rows


def test_supported_is_not_kept_as_a_copy_after_it_is_read(monkeypatch):
    from sodschema.format import versions

    first = sodschema.SUPPORTED  # read once: no copy may be kept in the package's namespace
    assert "SUPPORTED" not in vars(sodschema) and "VERSIONS" not in vars(sodschema)
    monkeypatch.setattr(versions, "TABLE", versions.TABLE.with_row(versions.Version(
        "1.95", 0x3FF9999A, True, False, "made up by a test")))
    assert sodschema.SUPPORTED == (*first, "1.95")


def _first_public(module: object) -> str:
    names = getattr(module, "__all__", None) or [n for n in vars(module) if not n.startswith("_")]
    return names[0]


@pytest.mark.parametrize("name", [*sodschema.MODULES, "gltf", "blender"])
def test_a_fresh_interpreter_imports_each_public_module_by_its_documented_name(name):
    inner = sodschema.MODULES.get(name, name)
    taken = _first_public(importlib.import_module(f"sodschema.{inner}")) if name != "blender" else "register"
    program = (f"import sys, sodschema.{name} as m\n"
               f"from sodschema.{name} import {taken}\n"
               "import sodschema, importlib\n"
               f"assert m is sodschema.{name} is importlib.import_module('sodschema.{inner}'), m\n"
               f"assert m.__spec__.name == 'sodschema.{inner}' and getattr(m, {taken!r}) is {taken}\n"
               "print(m.__name__)")
    done = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True, cwd=TOP, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"sodschema.{inner}"


def test_import_sodschema_imports_no_folder_module():
    program = "import sys, sodschema\nprint(sorted(m for m in sys.modules if m.startswith('sodschema.') or m == 'numpy'))"
    done = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True, cwd=TOP, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
