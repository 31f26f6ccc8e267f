"""Names of a file from another tool made to work in the game: generic or missing names of
nodes, materials and images (``Material.001``, ``Image_0``, ``texture0``, none at all) made
specific to the model (its file name), so that two models can share one texture folder.

A file with the extras contract (our own export) keeps its names as they are."""

from __future__ import annotations

import re

from .state import ImportState

GENERIC = re.compile(r"^(?:(?:texture|image|img|material|mat|node|mesh|object|untitled|default|defaultmaterial"
                     r"|lambert|phong|blinn|standard|surface|none|tex|map)[ _.-]?)?\d*(?:\.\d{3,})?$",
                     re.IGNORECASE)
"""Names a tool gives when the author gave none: a word such as ``Material``, ``Image`` or
``texture``, with a number (``Material.001``, ``Image_0``, ``texture0``), or only a number."""


def generic(name: str) -> bool:
    """Whether ``name`` says nothing of the model it belongs to."""
    return GENERIC.match(name.strip()) is not None


def specific(st: ImportState, name: str | None, kind: str, index: int) -> str:
    """``name`` where it is specific, else one made from the model's name: ``MODEL_NAME`` for a
    generic name, ``MODEL_KINDi`` for none (``None``, or blank). A file with the contract keeps
    its names (``KINDi`` for none, as the import always named those)."""
    if st.contract is not None:
        return name if name is not None else f"{kind}{index}"
    if name is None or not name.strip():
        return f"{st.model}_{kind}{index}"
    if generic(name):
        return f"{st.model}_{name.strip()}"
    return name


def node_name(st: ImportState, g: int) -> str:
    """The name of a glTF node that has none."""
    return specific(st, None, "node", g)
