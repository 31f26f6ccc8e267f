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
    for name in make_examples.EXAMPLES:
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
    """`pip install .` (not editable) must ship sodschema.commands and any other subpackage."""
    import pytest
    from setuptools import find_packages

    tomllib = pytest.importorskip("tomllib")  # Python 3.11+

    config = tomllib.loads((TOP / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]["find"]
    shipped = set(find_packages(str(TOP), include=config["include"]))
    on_disk = {
        ".".join(p.parent.relative_to(TOP).parts) for p in (TOP / "sodschema").rglob("__init__.py")
    }
    assert on_disk <= shipped, on_disk - shipped
