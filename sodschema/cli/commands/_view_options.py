"""``--lod best|all|N`` and ``--overlays``: which view of a model ``sod render`` draws and
``sod convert --to gltf|glb`` writes (:func:`sodschema.semantics.scene.game_view`).

A level number the model does not have fails that file (exit status 1), naming the levels it
has: the view would otherwise fall back to ``best`` without a word."""

from __future__ import annotations

import argparse

from ...base.errors import SodError
from ...base.words import count
from ...format.model import Sod
from ...semantics.scene import LodChoice, lod_levels

__all__ = ["add_lod_arguments", "lod_choice", "require_level"]


def lod_choice(text: str) -> str | int:
    """``--lod``: ``best``, ``all`` or a level number."""
    word = text.strip().lower()
    if word in ("best", "all"):
        return word
    try:
        return int(word)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--lod {text!r}: use best, all or a level number N (lodN)") from None


def add_lod_arguments(parser: argparse.ArgumentParser, *, default: str | None = "best", note: str = "") -> None:
    """``--lod best|all|N`` (``default`` when not given) and ``--overlays``."""
    parser.add_argument("--lod", type=lod_choice, default=default, metavar="best|all|N",
                        help="which level of detail: best (the one with the most triangles; the default), "
                             "all, or N (the level named lodN; a model without it fails)"
                             + (f"; {note}" if note else ""))
    parser.add_argument("--overlays", action="store_true",
                        help="also the meshes below the damage node (Borg plating, damage), left out by default")


def require_level(sod: Sod, lod: LodChoice | None) -> None:
    """Raise :class:`SodError` when ``lod`` is a level number the model has no level of."""
    if lod is None or isinstance(lod, str):
        return
    levels = lod_levels(sod)
    if lod in levels:
        return
    if not levels:
        raise SodError(f"--lod {lod}: this model has no levels of detail; use --lod best or all")
    raise SodError(f"--lod {lod}: this model has no level {lod}; it has "
                   f"{count(len(levels), 'level')} ({', '.join(map(str, levels))}), or use best or all")
