"""Texture files for a model: ``<name>.tga`` found by name in folders and their subfolders.

SOD files name their textures without a folder or an extension (``Fbattle``); the game looks
them up in its texture folder, and Windows compares names without case. A :class:`TextureFolder`
does the same: every ``.tga`` under the folders, keyed by its lower-case stem. Where one
folder holds several files of a name (the game's ``Textures`` folder has ``RGB/Fbattle.tga``,
24 or 32 bits, beside an 8-bit ``Index8/Fbattle.tga`` palette copy), the true-colour one is
taken: 24 or 32 bits first, then 15 or 16 bits, then colour-mapped and grey images, each
kind in sorted path order (the TGA header says which, :func:`sodschema.game.tga.read_header`).
Where several folders are given, the first folder that has a name wins (a mod's textures
before the game's). A name with a folder part or a ``.tga`` ending (``ships\\hull.tga``
occurs; ``sod validate`` warns about it) is also tried without them. Only files found under
the folders are ever read, whatever a name from a file says.

The game's smaller copies of a texture for distant levels of detail are files ``NAME.1`` to
``NAME.4`` beside ``NAME.tga`` (no ``.tga`` ending: the stock ``Textures/RGB`` has
``Bbee.1``, ``Bbee.2`` ...); :attr:`TextureFolder.lods` lists them. ``NAME.1.tga`` is not one:
it is a texture of its own, named ``NAME.1`` by a model (the stock background tiles
``MbgBorg.1`` to ``MbgBorg.6``). Where a folder holds several copies of a level, the one
beside the ``NAME.tga`` taken wins, else the first in sorted path order; where several folders
do, the first folder's.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Sequence

from ..base.paths import PathLike
from .tga import HEADER_SIZE, TgaHeader, read_header

__all__ = ["LOD_LEVELS", "TextureFolder", "texture_keys", "colour_kind"]

LOD_LEVELS = range(1, 5)
"""The level-of-detail copies a texture may have: ``NAME.1`` to ``NAME.4``."""


def texture_keys(name: str) -> list[str]:
    """Lower-case stems to look a texture name up by: the name, then its last path component,
    each also without a ``.tga`` ending."""
    keys: list[str] = []
    for candidate in (name, re.split(r"[\\/]", name)[-1]):
        low = candidate.lower()
        for key in (low, low[:-4] if low.endswith(".tga") else low):
            if key and key not in keys:
                keys.append(key)
    return keys


def _header(path: Path) -> TgaHeader | str:
    try:
        with open(path, "rb") as stream:
            return read_header(stream.read(HEADER_SIZE))
    except OSError as exc:
        return exc.strerror or str(exc)


def _rank(header: TgaHeader | str) -> int:
    """0 for a 24- or 32-bit true-colour image, 1 for 15 or 16 bits, 2 for colour-mapped and grey
    images, 3 for a file that is not a TGA image this reads."""
    if isinstance(header, str):
        return 3
    if header.image_type in (2, 10):
        return 0 if header.pixel_depth >= 24 else 1
    return 2


def colour_kind(path: Path) -> str:
    """What a TGA file's header says its pixels are: ``24-bit true colour``, ``8-bit colour-mapped``,
    ``8-bit grey``, or why it is not a TGA image."""
    header = _header(path)
    if isinstance(header, str):
        return f"not a TGA image: {header}"
    kind = {1: "colour-mapped", 2: "true colour", 3: "grey"}[header.image_type & 7]
    return f"{header.pixel_depth}-bit {kind}"


class TextureFolder:
    """``<name>.tga`` files under one or several folders, found by name case-insensitively."""

    def __init__(self, folders: PathLike | Sequence[PathLike] | None) -> None:
        self.files: dict[str, Path] = {}
        """Lower-case stem -> the file taken for it."""
        self.passed_over: dict[str, list[Path]] = {}
        """Lower-case stem -> the other files of that name in the folder it was taken from."""
        self.used: dict[str, Path] = {}
        """Texture name as looked up -> the file :meth:`find` gave for it, in look-up order."""
        self.lods: dict[str, dict[int, Path]] = {}
        """Lower-case ``NAME`` -> level -> its ``NAME.N`` copy (see the module docstring)."""
        if folders is None:
            roots: list[Path] = []
        elif isinstance(folders, (str, os.PathLike)):
            roots = [Path(folders)]
        else:
            roots = [Path(folder) for folder in folders]
        self.given = bool(roots)
        for root in roots:
            if not root.is_dir():
                raise NotADirectoryError(f"texture folder {root} is not a folder")
            copies: dict[str, list[Path]] = {}
            levels: dict[tuple[str, int], list[Path]] = {}
            for path in sorted(root.rglob("*")):
                suffix = path.suffix.lower()
                if suffix == ".tga" and path.stem.lower() not in self.files and path.is_file():
                    copies.setdefault(path.stem.lower(), []).append(path)
                elif suffix[1:].isdigit() and int(suffix[1:]) in LOD_LEVELS and path.stem and path.is_file():
                    levels.setdefault((path.stem.lower(), int(suffix[1:])), []).append(path)
            for key, paths in copies.items():
                if len(paths) > 1:  # only names held twice cost a header read
                    paths = sorted(paths, key=lambda p: _rank(_header(p)))  # stable: path order within a kind
                    self.passed_over[key] = paths[1:]
                self.files[key] = paths[0]
            for (key, level), paths in levels.items():
                taken = self.lods.setdefault(key, {})
                if level not in taken:
                    base = self.files.get(key)
                    taken[level] = next((p for p in paths if base is not None and p.parent == base.parent), paths[0])

    def find(self, name: str) -> Path | None:
        """The file for a texture name, or ``None``."""
        found = next((self.files[k] for k in texture_keys(name) if k in self.files), None)
        if found is not None:
            self.used.setdefault(name, found)
        return found

    def describe(self, name: str) -> str:
        """Which file a texture name gives and why that one: ``'fbattle': T/RGB/Fbattle.tga (24-bit
        true colour; over T/Index8/Fbattle.tga, 8-bit colour-mapped)``."""
        path = self.find(name)
        if path is None:
            return f"texture {name!r}: no {name}.tga in the texture folders"
        others = self.passed_over.get(path.stem.lower(), [])
        over = "; over " + ", ".join(f"{other} ({colour_kind(other)})" for other in others) if others else ""
        return f"texture {name!r}: {path} ({colour_kind(path)}{over})"

    def image(self, name: str):
        """The texture as a loaded Pillow image (RGB, or RGBA when the file has alpha), or why
        not (a string)."""
        path = self.find(name)
        if path is None:
            return f"texture {name!r}: no {name}.tga in the texture folder"
        from PIL import Image  # imported here: a command that reads no texture does not pay for it
        try:
            with Image.open(path) as image:
                image.load()
                return image.convert("RGBA" if "A" in image.getbands() else "RGB")
        except Exception as exc:  # noqa: BLE001  (Pillow raises many kinds for a broken file)
            return f"texture {name!r}: {path.name} could not be read ({type(exc).__name__}: {exc})"
