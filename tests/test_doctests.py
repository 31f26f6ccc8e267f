"""The examples in the docstrings of the schema's vocabulary run, as construct's own docs' do.

Every module of ``sodschema/format/`` is run through :mod:`doctest` here, so the README's
test command (and so CI) runs them; ``python3 -m pytest --doctest-modules sodschema/format``
runs the same examples on their own. Each building block of the vocabulary that is ours
(:data:`sodschema.format.walk.BLOCKS`; construct's own are documented by construct) has one.
"""

from __future__ import annotations

import doctest
import importlib
from pathlib import Path

import pytest

FORMAT = Path(__file__).resolve().parent.parent / "sodschema" / "format"
MODULES = sorted(f"sodschema.format.{p.stem}" for p in FORMAT.glob("*.py") if p.stem != "__init__")


@pytest.mark.parametrize("name", MODULES)
def test_the_examples_of_the_module_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed (run pytest --doctest-modules {name.replace('.', '/')}.py)"


def test_every_building_block_of_ours_has_an_example():
    from sodschema.format.walk import BLOCKS

    ours = [b for cls, b in BLOCKS.items() if cls.__module__.startswith("sodschema.")]
    assert len(ours) >= 12
    without = [b.name for b in ours if ">>>" not in (b.cls.__doc__ or "")]
    assert without == []


def test_the_identifier_and_the_walker_layer_have_examples():
    from sodschema.format import schema, walk

    assert ">>> IDENTIFIER" in (schema.__doc__ or "")
    assert ">>> block_of" in (walk.__doc__ or "")
