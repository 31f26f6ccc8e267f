"""Texture files for a model: ``<name>.tga`` found by name in a folder and its subfolders.

SOD files name their textures without a folder or an extension (``Fbattle``); the game looks
them up in its texture folder, and Windows compares names without case. A :class:`TextureFolder`
does the same: every ``.tga`` under the folder, keyed by its lower-case stem (the first one in
sorted path order wins). A name with a folder part or a ``.tga`` ending (``ships\\hull.tga``
occurs; ``sod validate`` warns about it) is also tried without them. Only files found under
the folder are ever read, whatever a name from a file says.

The game's smaller copies of a texture for distant levels of detail are files ``NAME.1`` to
``NAME.4`` beside ``NAME.tga`` (no ``.tga`` ending: the stock ``Textures/RGB`` has
``Bbee.1``, ``Bbee.2`` ...); :attr:`TextureFolder.lods` lists them. ``NAME.1.tga`` is not one:
it is a texture of its own, named ``NAME.1`` by a model (the stock background tiles
``MbgBorg.1`` to ``MbgBorg.6``).
"""

from __future__ import annotations

import re
from pathlib import Path

from ..base.paths import PathLike

__all__ = ["LOD_LEVELS", "TextureFolder", "texture_keys"]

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


class TextureFolder:
    """``<name>.tga`` files under a folder, found by name case-insensitively."""

    def __init__(self, folder: PathLike | None) -> None:
        self.files: dict[str, Path] = {}
        self.lods: dict[str, dict[int, Path]] = {}
        """Lower-cased ``NAME`` -> level -> its ``NAME.N`` copy (the first in sorted path order)."""
        self.given = folder is not None
        if folder is not None:
            root = Path(folder)
            if not root.is_dir():
                raise NotADirectoryError(f"texture folder {root} is not a folder")
            for path in sorted(root.rglob("*")):
                suffix = path.suffix.lower()
                if suffix == ".tga" and path.is_file():
                    self.files.setdefault(path.stem.lower(), path)
                elif suffix[1:].isdigit() and int(suffix[1:]) in LOD_LEVELS and path.stem and path.is_file():
                    self.lods.setdefault(path.stem.lower(), {}).setdefault(int(suffix[1:]), path)

    def find(self, name: str) -> Path | None:
        """The file for a texture name, or ``None``."""
        return next((self.files[k] for k in texture_keys(name) if k in self.files), None)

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
