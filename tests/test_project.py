"""The project's own promises: shipped examples are made by us, README and CI agree."""

from __future__ import annotations

import re
import sys
from pathlib import Path

TOP = Path(__file__).resolve().parent.parent


def test_examples_are_exactly_what_the_script_makes(tmp_path):
    sys.path.insert(0, str(TOP / "examples"))
    try:
        import make_examples
    finally:
        sys.path.pop(0)
    make_examples.main(tmp_path)
    for name in [*make_examples.EXAMPLES, *make_examples.TEXTURES]:
        assert (tmp_path / name).read_bytes() == (TOP / "examples" / name).read_bytes(), name


def _readme_commands() -> list[str]:
    text = (TOP / "README.md").read_text()
    return re.findall(r"```(?:sh|bash|shell)\n(.*?)\n```", text, re.S)


def test_readme_starts_with_the_two_commands_and_ci_runs_the_test_command():
    first_two = _readme_commands()[:2]
    assert "sod info examples/" in first_two[0]
    test_command = first_two[1].strip().splitlines()[-1]
    ci = (TOP / ".ci" / "run").read_text()
    assert test_command in ci.splitlines(), (test_command, ci)


def test_every_subpackage_is_installed_by_a_plain_install():
    """`pip install .` (not editable) must ship sodschema.cli.commands and any other subpackage."""
    import pytest
    from setuptools import find_packages

    tomllib = pytest.importorskip("tomllib")  # Python 3.11+

    config = tomllib.loads((TOP / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]["find"]
    shipped = set(find_packages(str(TOP), include=config["include"]))
    on_disk = {
        ".".join(p.parent.relative_to(TOP).parts) for p in (TOP / "sodschema").rglob("__init__.py")
    }
    assert on_disk <= shipped, on_disk - shipped


def _readme_python_blocks() -> list[str]:
    text = "".join(p.read_text(encoding="utf-8") for p in [TOP / "README.md", *sorted((TOP / "docs").glob("*.md"))])
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def test_readme_python_examples_run(tmp_path, monkeypatch, capsys):
    """Every Python example of the README runs as printed (the save goes to a temporary folder),
    and the ``@given`` tests it defines pass."""
    blocks = _readme_python_blocks()
    assert len(blocks) >= 2
    monkeypatch.chdir(TOP)
    for number, block in enumerate(blocks, 1):
        code = block.replace("/tmp/", f"{tmp_path.as_posix()}/")
        namespace: dict = {"__name__": f"readme_block_{number}"}
        exec(compile(code, f"README.md python block {number}", "exec"), namespace)
        for name, value in list(namespace.items()):
            if name.startswith("test_") and callable(value):
                value()
    assert "1.8 14" in capsys.readouterr().out
    assert (tmp_path / "big_shuttle.sod").exists()


def test_the_first_install_command_installs_what_render_and_gltf_need_and_hints_name_it():
    """The README's first command is a plain install; Pillow and pygltflib (render, glTF) are
    regular dependencies, and a hint for a missing package names the README's own command."""
    import pytest

    from sodschema.base.install import INSTALL, install_hint

    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    first = _readme_commands()[0]
    assert first.startswith(INSTALL + " ")
    project = tomllib.loads((TOP / "pyproject.toml").read_text())["project"]
    needed = {re.split(r"[<>=]", d)[0].lower() for d in project["dependencies"]}
    assert {"construct", "numpy", "pillow", "pygltflib"} <= needed
    readme = (TOP / "docs" / "format.md").read_text(encoding="utf-8")
    assert install_hint("generate") in readme and "hypothesis" in " ".join(project["optional-dependencies"]["all"])
    for module in ("preview/render.py", "game/textures.py", "gltf/export.py", "cli/commands/generate.py"):
        text = (TOP / "sodschema" / module).read_text(encoding="utf-8")
        assert "sodschema[" not in text, module  # no install command the README does not write
def test_ci_runs_the_slow_tests_the_readme_command_leaves_out():
    test_command = _readme_commands()[1].strip().splitlines()[-1]
    assert '-m "not slow"' in test_command
    ci = (TOP / ".ci" / "run").read_text().splitlines()
    assert test_command.replace('-m "not slow"', "-m slow") in ci
    assert any("ruff check" in line for line in ci) and any("mypy" in line for line in ci)


def test_the_package_names_are_imported_on_first_use_from_where_type_checkers_see_them():
    """``sodschema/__init__.py`` names each public name twice, once for type checkers (the
    ``TYPE_CHECKING`` imports) and once for run time (``_FROM``): the two must agree, and
    ``import sodschema`` alone must not import numpy (the start-up of ``sod``)."""
    import ast
    import subprocess

    import sodschema

    tree = ast.parse((TOP / "sodschema" / "__init__.py").read_text())
    block = next(n for n in tree.body if isinstance(n, ast.If) and ast.unparse(n.test) == "TYPE_CHECKING")
    imported = {alias.name: node.module for node in block.body if isinstance(node, ast.ImportFrom)
                for alias in node.names}
    assert imported == sodschema._FROM
    assert sorted(sodschema.__all__) == sorted(imported)
    for name in sodschema.__all__:
        assert getattr(sodschema, name) is getattr(__import__(f"sodschema.{imported[name]}", fromlist=[name]), name)
    run = subprocess.run([sys.executable, "-c", "import sys, sodschema; print('numpy' in sys.modules)"],
                         capture_output=True, text=True, cwd=TOP, check=True)
    assert run.stdout.strip() == "False"
