"""Textures the game can load: sizes a power of two within the game's limit, TGA files as the
stock ``Textures/RGB`` holds them, with their distant copies, and a colour picture for a
texture a model names but does not ship.

Measured on the stock *Armada* folder (``$SOD_CORPUS/textures/armada1``): every texture is an
uncompressed true-colour TGA (24-bit, or 32-bit with 8 alpha bits), at most 256 x 256; the
distant copies ``NAME.1`` ... are uncompressed TGA of the same depth as ``NAME.tga``, rows bottom
first, each half the size of the one before, down to 16 x 16, with the TGA 2.0 footer
(``TRUEVISION-XFILE``) and no extension area. Pillow's TGA writer (uncompressed) writes that
layout, so it writes every file here.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from ..base.errors import SodError
from ..base.outputs import atomic_write, path_inside
from ..base.paths import PathLike

__all__ = [
    "DISTANT_COPIES",
    "SMALLEST_COPY",
    "COLOUR_SIZE",
    "Picture",
    "colour_picture",
    "distant_copies",
    "game_size",
    "open_picture",
    "planned_textures",
    "tga_bytes",
    "write_textures",
]

DISTANT_COPIES = 4
"""The most distant copies a texture has: ``NAME.1`` to ``NAME.4``, as the stock folder."""
SMALLEST_COPY = 16
"""The shortest side of the smallest distant copy (the stock chains end at 16 x 16)."""
COLOUR_SIZE = 64
"""The side of the picture made of a material's colour for a texture the model lacks."""


@dataclass
class Picture:
    """One texture as it is written: the picture (Pillow, ``RGB`` or ``RGBA``) and what was done."""

    name: str
    image: Any
    note: str = ""


def open_picture(data: bytes) -> Any:
    """An encoded picture (PNG, JPEG, TGA, WebP ...) as 8-bit ``RGB``, or ``RGBA`` where any
    pixel is not opaque (an alpha channel opaque everywhere is dropped)."""
    from PIL import Image

    with Image.open(io.BytesIO(data)) as image:
        image.load()
        has_alpha = "A" in image.getbands() or "transparency" in image.info
        converted = image.convert("RGBA" if has_alpha else "RGB")
    if has_alpha and int(np.asarray(converted)[:, :, 3].min(initial=255)) == 255:
        converted = converted.convert("RGB")
    return converted


def _power_of_two(side: int, limit: int) -> int:
    """The largest power of two at most ``side`` and ``limit`` (at least 1)."""
    out = 1
    while out * 2 <= min(side, limit):
        out *= 2
    return out


def game_size(width: int, height: int, limit: int) -> tuple[int, int]:
    """A picture's size for the game: each side the largest power of two no larger than it
    and than ``limit``.

    >>> game_size(400, 400, 256)
    (256, 256)
    >>> game_size(2048, 1024, 512)
    (512, 512)
    >>> game_size(300, 100, 256)
    (256, 64)
    """
    return _power_of_two(width, limit), _power_of_two(height, limit)


def resized(image: Any, limit: int) -> tuple[Any, str]:
    """``image`` at its :func:`game_size` (Lanczos filter), and a note when its size changed."""
    from PIL import Image

    size = game_size(image.width, image.height, limit)
    if size == image.size:
        return image, ""
    note = f"{image.width} x {image.height} resized to {size[0]} x {size[1]}"
    return image.resize(size, Image.Resampling.LANCZOS), note


def distant_copies(image: Any) -> list[Any]:
    """The distant copies of a texture: each half the size of the one before (Lanczos), while
    the shorter side stays at least :data:`SMALLEST_COPY`, at most :data:`DISTANT_COPIES`."""
    from PIL import Image

    copies: list[Any] = []
    while len(copies) < DISTANT_COPIES and min(image.size) // 2 >= SMALLEST_COPY:
        image = image.resize((image.width // 2, image.height // 2), Image.Resampling.LANCZOS)
        copies.append(image)
    return copies


def colour_picture(rgb: Iterable[float]) -> Any:
    """A :data:`COLOUR_SIZE` square picture of one colour (components 0 to 1, as a lighting
    material's diffuse)."""
    from PIL import Image

    values = [float(c) for c in rgb][:3]
    colour = tuple(int(round(min(1.0, max(0.0, c if np.isfinite(c) else 0.0)) * 255)) for c in values)
    return Image.new("RGB", (COLOUR_SIZE, COLOUR_SIZE), colour)


def tga_bytes(image: Any) -> bytes:
    """``image`` as an uncompressed TGA: 24-bit for ``RGB``, 32-bit (8 alpha bits) for
    ``RGBA``, rows bottom first, with the TGA 2.0 footer."""
    buffer = io.BytesIO()
    image.save(buffer, format="TGA", compression=None)
    return buffer.getvalue()


def planned_textures(folder: PathLike, pictures: list[Picture]) -> list[Path]:
    """The files :func:`write_textures` writes for ``pictures`` in ``folder``."""
    out = []
    for picture in pictures:
        out.append(Path(folder) / f"{picture.name}.tga")
        size, level = picture.image.size, 1
        while level <= DISTANT_COPIES and min(size) // 2 >= SMALLEST_COPY:
            size = (size[0] // 2, size[1] // 2)
            out.append(Path(folder) / f"{picture.name}.{level}")
            level += 1
    return out


def write_textures(folder: PathLike, pictures: list[Picture]) -> list[Path]:
    """Write each picture as ``NAME.tga`` with its distant copies ``NAME.1`` ... in ``folder``
    (made if missing; each file written whole or not at all); the paths written.

    Raises:
        SodError: a picture whose name is no safe file name.
    """
    out = Path(folder)
    planned: list[tuple[Path, bytes]] = []
    for picture in pictures:
        try:
            base = path_inside(out, f"{picture.name}.tga")
        except OSError as exc:
            raise SodError(f"texture {picture.name!r}: not a file name the texture folder can hold ({exc})") from exc
        planned.append((base, tga_bytes(picture.image)))
        for level, copy in enumerate(distant_copies(picture.image), start=1):
            planned.append((path_inside(out, f"{picture.name}.{level}"), tga_bytes(copy)))
    out.mkdir(parents=True, exist_ok=True)
    for path, data in planned:
        atomic_write(path, data)
    return [path for path, _ in planned]
