"""The codes of the mod check (``X7xx``): each one's severity and title, and the wording every
finding of them shares (at most a few names shown in one message).

:mod:`sodschema.game.modcheck` gives a file's findings, :mod:`sodschema.game.lodcheck` the texture
folders' level-of-detail copies and :mod:`sodschema.game.odfcheck` the ODF files; each makes its
findings here, by code.

======  ========  =================================================================
code    severity  check
======  ========  =================================================================
X701    error     a texture a mesh names has no ``NAME.tga`` in the texture folders
X702    error     the texture's ``.tga`` is not a readable TGA image (header, size, packets)
X703    warning   a texture LOD copy ``NAME.N`` not half the size of the level before
X704    warning   a texture LOD chain with a gap (``NAME.3`` and no ``NAME.2``)
X705    warning   a texture LOD copy with no ``NAME.tga``
X706    error     a texture LOD copy that is not a readable TGA
X711    warning   a sprite node's name matches no ``@sprite_node`` of the sprite tables
X712    error     an emitter node's emitter name matches no ``@emitter`` of the sprite tables
X721    warning   a lighting material name defined with different values in different files
X731    warning   a hardpoint name carried by several nodes of one file
X741    warning   a sprite table line the reader does not understand
X742    warning   a sprite table ``@include`` naming no sprite table given
X751    warning   an ODF line the reader does not understand
X752    error     an ODF ``#include`` naming no ODF of the places given
X753    error     an ODF include cycle
X754    warning   an ODF key set twice in one file with different values
X761    error     a hardpoint name an ODF gives is no node of its model
X762    error     a hardpoint name with spaces inside its quotes
X763    error     ``weaponN`` without ``weaponHardpointsN`` (includes resolved)
X764    warning   an ODF key one edit away from a key of :data:`KNOWN_KEYS`
X765    info      an ODF's model is not among the SOD files given
X766    warning   a hardpoint name matching a node only in another case
X771    error     an ODF reference (``ordName``, ``weaponN`` ...) naming no ODF
X772    warning   a sprite an ODF names is no sprite of the sprite tables
X773    warning   a sprite table an ODF names (``interfaceSprites``) is not given
======  ========  =================================================================
"""

from __future__ import annotations

from typing import Sequence

from ..base.words import count
from ..semantics.checks import Finding

__all__ = ["CODES", "SHOW", "TEXTURE_SUFFIX", "finding", "shown_names", "nodes_named"]

CODES: dict[str, tuple[str, str]] = {
    "X701": ("error", "texture not found"),
    "X702": ("error", "texture file not a readable TGA"),
    "X703": ("warning", "texture LOD copy not half the size of the level before"),
    "X704": ("warning", "texture LOD chain with a gap"),
    "X705": ("warning", "texture LOD copy without its base texture"),
    "X706": ("error", "texture LOD copy not a readable TGA"),
    "X711": ("warning", "sprite not defined"),
    "X712": ("error", "emitter not defined"),
    "X721": ("warning", "lighting material defined differently in other files"),
    "X731": ("warning", "hardpoint name used twice"),
    "X741": ("warning", "sprite table line not understood"),
    "X742": ("warning", "sprite table include not found"),
    "X751": ("warning", "ODF line not understood"),
    "X752": ("error", "ODF include not found"),
    "X753": ("error", "ODF include cycle"),
    "X754": ("warning", "ODF key set twice in one file"),
    "X761": ("error", "ODF hardpoint not a node of the model"),
    "X762": ("error", "ODF hardpoint name with spaces inside the quotes"),
    "X763": ("error", "ODF weapon without its hardpoints"),
    "X764": ("warning", "ODF key one edit away from a known key"),
    "X765": ("info", "ODF model not found"),
    "X766": ("warning", "ODF hardpoint matches a node only in another case"),
    "X771": ("error", "ODF reference names no ODF"),
    "X772": ("warning", "ODF sprite reference not in the sprite tables"),
    "X773": ("warning", "ODF sprite table reference not found"),
}
"""Every code of the mod check: its severity and a short title (the module docstring's table)."""

TEXTURE_SUFFIX = ".tga"
"""What the game adds to a texture name to find its file."""
SHOW = 6
"""At most this many names (nodes, files) in one message."""


def finding(code: str, message: str, path: str) -> Finding:
    """A finding of ``code``, its severity from :data:`CODES`."""
    return Finding(CODES[code][0], code, message, path)


def shown_names(items: list[str]) -> str:
    """The first :data:`SHOW` of ``items``, and how many more there are."""
    shown = ", ".join(items[:SHOW])
    return shown + (f" and {len(items) - SHOW} more" if len(items) > SHOW else "")


def nodes_named(uses: Sequence[tuple[str, ...]]) -> str:
    """The nodes of ``uses`` (each use's last item is a node's name): ``node 'a'`` or ``3 nodes: ...``."""
    names = list(dict.fromkeys(repr(u[-1]) for u in uses))
    return f"{count(len(uses), 'node')}: {shown_names(names)}" if len(uses) > 1 else f"node {names[0]}"
