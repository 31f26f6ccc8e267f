"""What a mod's names resolve against (:mod:`sodschema.game.modcheck`): the texture folders,
indexed by texture name, and the sprite tables, read once for the whole check.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

from .spr import SpriteTables, load_tables
from .texturefiles import TextureFolder

__all__ = ["Resources", "find_textures", "load_resources"]


@dataclass
class Resources:
    """What names resolve against; ``None`` means not given, so those names are not checked."""

    textures: TextureFolder | None = None
    """The texture folders: :attr:`TextureFolder.files` maps each lower-cased texture name (file
    name without ``.tga``) to its file."""
    sprites: SpriteTables | None = None


def find_textures(folders: Iterable[Path | str]) -> dict[str, Path]:
    """``NAME.tga`` files (any case) in the folders and below (:class:`~sodschema.game.texturefiles.TextureFolder`),
    keyed by lower-cased ``NAME``; where several folders have a name, the first folder's wins,
    and within a folder the true-colour copy (``RGB/``) over a palette one (``Index8/``).

    Raises ``NotADirectoryError`` for a folder that is not one.
    """
    return TextureFolder(list(folders)).files


def load_resources(textures: Iterable[Path | str] | None = None,
                   sprites: Iterable[Path | str] | None = None) -> Resources:
    """Index the texture folders and read the sprite tables (``None``: that check is off)."""
    resources = Resources()
    if textures is not None:
        resources.textures = TextureFolder(list(textures))
    if sprites is not None:
        for place in sprites:
            if not Path(place).exists():
                raise FileNotFoundError(f"sprite folder {place} does not exist")
        resources.sprites = load_tables(sprites)
    return resources
