"""A cheap check of a Truevision TGA file: is it an image the header says it is, all there?

Textures of the game are TGA files (every stock *Armada* one is uncompressed, 24 or 32 bits).
:func:`check_tga` reads the 18-byte header and checks what it can without decoding colours:

- the header: an image type the format defines (1 colour-mapped, 2 true-colour, 3 grey, and
  their run-length encoded forms 9, 10, 11), a colour map where the type needs one, a width and
  height above 0 and a pixel depth that the type allows;
- uncompressed images (types 1 to 3): the file holds at least the bytes the header implies
  (header, image id, colour map, ``width * height`` pixels), found from the file's size
  without reading the pixels;
- run-length encoded images (types 9 to 11): every packet is walked to the ``width * height``
  pixels the header implies, so a truncated file or packets running past the image are found.

Anything after the image (the TGA 2.0 extension area and footer) is allowed.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path

from ..base.words import count

__all__ = ["HEADER_SIZE", "TgaHeader", "check_tga", "read_header"]

HEADER_SIZE = 18
_HEADER = struct.Struct("<BBBHHBHHHHBB")
_DEPTHS = {1: (8, 16), 2: (15, 16, 24, 32), 3: (8, 16)}
"""Pixel depths each uncompressed image type allows (the RLE type is the same plus 8)."""
_COLOUR_MAP_DEPTHS = (15, 16, 24, 32)


@dataclass(frozen=True)
class TgaHeader:
    """The fields of a TGA header that say how many bytes the image takes."""

    id_length: int
    colour_map_type: int
    image_type: int
    colour_map_length: int
    colour_map_depth: int
    width: int
    height: int
    pixel_depth: int

    @property
    def data_offset(self) -> int:
        """Where the pixel data begin: after the header, the image id and the colour map."""
        entry = (self.colour_map_depth + 7) // 8 if self.colour_map_type else 0
        return HEADER_SIZE + self.id_length + self.colour_map_length * entry

    @property
    def pixel_bytes(self) -> int:
        return (self.pixel_depth + 7) // 8

    @property
    def run_length_encoded(self) -> bool:
        return self.image_type >= 8


def read_header(head: bytes) -> TgaHeader | str:
    """The header of a file that begins with ``head``, or why it is not a TGA image (a string)."""
    if len(head) < HEADER_SIZE:
        return f"{count(len(head), 'byte')}, shorter than the {HEADER_SIZE}-byte TGA header"
    (id_length, cmap_type, image_type, _first, cmap_length, cmap_depth,
     _x, _y, width, height, depth, _descriptor) = _HEADER.unpack_from(head)
    header = TgaHeader(id_length, cmap_type, image_type, cmap_length, cmap_depth, width, height, depth)
    base = image_type - 8 if image_type >= 8 else image_type
    if base not in _DEPTHS:
        return (f"image type {image_type} is not a TGA image type this check reads (1, 2, 3 and "
                "run-length encoded 9, 10, 11)" if image_type else "image type 0: the file holds no image")
    if cmap_type not in (0, 1):
        return f"colour map type {cmap_type} (TGA defines 0 and 1)"
    if base == 1 and not (cmap_type == 1 and cmap_length):
        return f"image type {image_type} is colour-mapped but the file has no colour map"
    if cmap_type == 1 and cmap_depth not in _COLOUR_MAP_DEPTHS:
        return f"colour map entries of {cmap_depth} bits (TGA allows {', '.join(map(str, _COLOUR_MAP_DEPTHS))})"
    if depth not in _DEPTHS[base]:
        return (f"pixel depth {depth} bits for image type {image_type} (allowed: "
                f"{', '.join(map(str, _DEPTHS[base]))})")
    if width == 0 or height == 0:
        return f"image of {width} x {height} pixels"
    return header


def check_tga(path: Path | str) -> str | None:
    """``None`` when ``path`` passes the checks above, otherwise what is wrong (never raises)."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            header = read_header(f.read(HEADER_SIZE))
            if isinstance(header, str):
                return header
            size = os.fstat(f.fileno()).st_size
            if header.data_offset > size:
                return (f"{size} bytes, but the header, image id and colour map take "
                        f"{header.data_offset}")
            if not header.run_length_encoded:
                needed = header.data_offset + header.width * header.height * header.pixel_bytes
                if size < needed:
                    return (f"{size} bytes, but a {header.width} x {header.height} image of "
                            f"{header.pixel_depth} bits needs {needed}")
                return None
            f.seek(header.data_offset)
            return _walk_packets(f.read(), header)
    except OSError as exc:
        return f"cannot be read: {exc.strerror or exc}"


def _walk_packets(data: bytes, header: TgaHeader) -> str | None:
    """Follow the run-length packets to the image's pixel count."""
    want = header.width * header.height
    step = header.pixel_bytes
    pixels = at = 0
    end = len(data)
    while pixels < want:
        if at >= end:
            return (f"run-length data end after {pixels} of the {want} pixels of a "
                    f"{header.width} x {header.height} image")
        packet = data[at]
        count = (packet & 0x7F) + 1
        at += 1 + (step if packet & 0x80 else count * step)
        pixels += count
    if at > end:
        return f"the last run-length packet is cut off ({at - end} bytes missing)"
    if pixels > want:
        return f"run-length packets hold {pixels} pixels, the header says {want}"
    return None
