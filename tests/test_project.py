"""The project's own promises: shipped examples are made by us, README and CI agree."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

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
    from setuptools import find_packages

    tomllib = pytest.importorskip("tomllib")  # Python 3.11+

    config = tomllib.loads((TOP / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]["find"]
    shipped = set(find_packages(str(TOP), include=config["include"]))
    on_disk = {
        ".".join(p.parent.relative_to(TOP).parts) for p in (TOP / "sodschema").rglob("__init__.py")
    }
    assert on_disk <= shipped, on_disk - shipped


def _python_blocks() -> list[tuple[str, int, str]]:
    """Every ```python block of README.md and docs/*.md: (file, block number in it, code)."""
    found = []
    for path in [TOP / "README.md", *sorted((TOP / "docs").glob("*.md"))]:
        blocks = re.findall(r"^```python\n(.*?)^```", path.read_text(encoding="utf-8"), flags=re.S | re.M)
        found.extend((path.relative_to(TOP).as_posix(), number, code) for number, code in enumerate(blocks, 1))
    return found


_NO_TIMING = """
from hypothesis import HealthCheck as _HealthCheck, settings as _settings
_settings.register_profile("docs", deadline=None, derandomize=True, database=None,
                           suppress_health_check=[_HealthCheck.too_slow, _HealthCheck.data_too_large])
_settings.load_profile("docs")
"""
"""Put before a block that uses Hypothesis: the same examples every run and no timing checks
(a loaded machine draws slowly; what the example shows does not depend on it), as the test
session's own profile has."""

_RUN_TESTS = """
for _name, _value in list(globals().items()):
    if _name.startswith("test_") and callable(_value):
        _value()
"""
"""Appended to a block: the ``@given`` tests a block defines run too."""


def test_the_docs_hold_python_examples():
    files = {name for name, _, _ in _python_blocks()}
    assert "README.md" in files and len(files) >= 3, files


@pytest.mark.parametrize(("name", "number", "code"), _python_blocks(),
                         ids=[f"{name}-{number}" for name, number, _ in _python_blocks()])
def test_python_example_runs_in_a_fresh_interpreter(name, number, code, tmp_path):
    """Every Python example of the README and the docs runs as printed, on its own, in a new
    interpreter started in the checkout (so it cannot lean on what another example or the
    test session imported); what it saves goes to a temporary folder, and the ``@given``
    tests it defines pass."""
    program = code.replace("/tmp/", f"{tmp_path.as_posix()}/") + _RUN_TESTS
    if "hypothesis" in code:
        program = _NO_TIMING + program
    done = subprocess.run([sys.executable, "-c", program], cwd=TOP, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"{name} python block {number} failed:\n{done.stderr}"
    if "print(sod.version, len(sod.nodes))" in code:
        assert "1.8 14" in done.stdout
    if "/tmp/big_shuttle.sod" in code:
        assert (tmp_path / "big_shuttle.sod").exists()


def test_the_first_install_command_installs_what_render_and_gltf_need_and_hints_name_it():
    """The README's first command is a plain install; Pillow and pygltflib (render, glTF) are
    regular dependencies, and a hint for a missing package names the README's own command."""

    from sodschema.base.install import INSTALL, install_hint

    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    first = _readme_commands()[0]
    assert first.startswith(INSTALL + " ")
    project = tomllib.loads((TOP / "pyproject.toml").read_text())["project"]
    needed = {re.split(r"[<>=]", d)[0].lower() for d in project["dependencies"]}
    assert {"construct", "numpy", "pillow", "pygltflib"} <= needed
    readme = (TOP / "docs" / "format.md").read_text(encoding="utf-8")
    assert install_hint("generate") in readme and "hypothesis" in " ".join(project["optional-dependencies"]["all"])
    for module in ("preview/picture.py", "game/texturefiles.py", "gltf/export.py", "cli/commands/generate.py"):
        text = (TOP / "sodschema" / module).read_text(encoding="utf-8")
        assert "sodschema[" not in text, module  # no install command the README does not write
def test_ci_installs_the_node_tools_the_test_session_installs():
    """.ci/run and the test session (tests/conftest.py) install the same pinned node tools with
    the same command, so the README's test command runs the cross-checks CI runs."""
    from conftest import NODE_TOOLS, NPM_INSTALL

    ci = (TOP / ".ci" / "run").read_text().splitlines()
    assert any(line.startswith(" ".join(NPM_INSTALL) + " ") or line == " ".join(NPM_INSTALL) for line in ci)
    assert NPM_INSTALL[-len(NODE_TOOLS):] == NODE_TOOLS
    assert all(re.fullmatch(r"@?[\w./-]+@\d[\w.-]*", tool) for tool in NODE_TOOLS)  # every tool pinned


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


def test_no_two_modules_of_the_package_share_a_basename():
    """A module's file name says what it holds once: ``sodschema/cli/commands/check.py`` is the
    ``sod check`` command, so the mod check below it is ``game/modcheck.py``, not a second
    ``check.py`` (``__init__.py`` aside, one per folder)."""
    where: dict[str, list[str]] = {}
    for path in sorted((TOP / "sodschema").rglob("*.py")):
        if path.name != "__init__.py":
            where.setdefault(path.name, []).append(path.relative_to(TOP).as_posix())
    assert len(where) > 50  # the walk found the package's modules
    shared = {name: paths for name, paths in where.items() if len(paths) > 1}
    assert not shared, f"module basenames used more than once: {shared}"
