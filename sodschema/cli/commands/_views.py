"""``--lod best|all|N`` and ``--overlays``: which view of a model ``sod render`` draws and
``sod convert --to gltf|glb`` writes (:func:`sodschema.semantics.scene.game_view`)."""

from __future__ import annotations

import argparse

__all__ = ["add_lod_arguments", "lod_choice"]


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
                             "all, or N (the level named lodN)" + (f"; {note}" if note else ""))
    parser.add_argument("--overlays", action="store_true",
                        help="also the meshes below the damage node (Borg plating, damage), left out by default")
