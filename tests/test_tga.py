"""check_tga: header, size and run-length packets of images made here, and every stock texture."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest

from conftest import corpus_root
from sodschema.game.tga import HEADER_SIZE, check_tga, read_header


def tga(*, image_type: int = 2, width: int = 4, height: int = 2, depth: int = 24, pixels: bytes | None = None,
        cmap_type: int = 0, cmap_length: int = 0, cmap_depth: int = 0, image_id: bytes = b"", footer: bool = False) -> bytes:
    """A TGA file; ``pixels`` default to the uncompressed bytes the header implies."""
    header = struct.pack("<BBBHHBHHHHBB", len(image_id), cmap_type, image_type, 0, cmap_length, cmap_depth,
                         0, 0, width, height, depth, 0x20)
    cmap = bytes(cmap_length * ((cmap_depth + 7) // 8))
    if pixels is None:
        pixels = bytes(width * height * ((depth + 7) // 8))
    tail = bytes(8) + b"TRUEVISION-XFILE.\x00" if footer else b""
    return header + image_id + cmap + pixels + tail


def write(tmp_path: Path, data: bytes, name: str = "t.tga") -> Path:
    path = tmp_path / name
    path.write_bytes(data)
    return path


@pytest.mark.parametrize("data", [
    tga(), tga(depth=32, footer=True), tga(image_type=3, depth=8), tga(image_id=b"made by a test"),
    tga(image_type=1, depth=8, cmap_type=1, cmap_length=16, cmap_depth=24),
], ids=["rgb24", "rgba32-footer", "grey8", "image-id", "colour-mapped"])
def test_good_uncompressed_images_pass(tmp_path, data):
    assert check_tga(write(tmp_path, data)) is None


@pytest.mark.parametrize("data, words", [
    (b"", "shorter than the 18-byte"),
    (tga()[:10], "10 bytes"),
    (b"\0", "1 byte, shorter than"),
    (tga(image_type=0), "holds no image"),
    (tga(image_type=7), "image type 7"),
    (tga(image_type=32), "image type 32"),
    (tga(cmap_type=2), "colour map type 2"),
    (tga(image_type=1, depth=8), "no colour map"),
    (tga(image_type=1, depth=8, cmap_type=1, cmap_length=4, cmap_depth=12), "colour map entries of 12 bits"),
    (tga(depth=12), "pixel depth 12"),
    (tga(width=0), "0 x 2"),
    (tga()[:-1], "but a 4 x 2 image of 24 bits needs 42"),
    (tga(image_id=b"x" * 200, pixels=b"")[:100], "image id and colour map take 218"),
], ids=["empty", "cut-header", "one-byte", "type0", "type7", "type32", "cmap-type", "cmap-missing", "cmap-depth", "depth",
        "no-width", "cut-pixels", "cut-id"])
def test_broken_images_are_reported(tmp_path, data, words):
    problem = check_tga(write(tmp_path, data))
    assert problem is not None and words in problem, problem


def rle(packets: list[tuple[bool, list]]) -> bytes:
    """Run-length packets: ``(True, [count, pixel])`` is a run, ``(False, [pixel, ...])`` raw pixels."""
    out = b""
    for repeat, items in packets:
        if repeat:
            count, pixel = items
            out += bytes([0x80 | (count - 1)]) + pixel
        else:
            out += bytes([len(items) - 1]) + b"".join(items)
    return out


PIXEL = b"\x10\x20\x30"


def test_run_length_images_are_walked_to_their_pixel_count(tmp_path):
    # 4 x 2 = 8 pixels: a run of 5 and 3 raw pixels
    good = rle([(True, [5, PIXEL]), (False, [PIXEL] * 3)])
    assert check_tga(write(tmp_path, tga(image_type=10, pixels=good))) is None
    assert check_tga(write(tmp_path, tga(image_type=10, pixels=good, footer=True))) is None
    short = rle([(True, [5, PIXEL])])
    assert "end after 5 of the 8 pixels" in check_tga(write(tmp_path, tga(image_type=10, pixels=short)))
    cut = good[:-2]
    assert "cut off (2 bytes missing)" in check_tga(write(tmp_path, tga(image_type=10, pixels=cut)))
    over = rle([(True, [5, PIXEL]), (True, [4, PIXEL])])
    assert "hold 9 pixels, the header says 8" in check_tga(write(tmp_path, tga(image_type=10, pixels=over)))
    grey = bytes([0x87, 0x55])  # one run of 8 one-byte pixels
    assert check_tga(write(tmp_path, tga(image_type=11, depth=8, pixels=grey))) is None


def test_a_file_that_cannot_be_opened_is_a_problem_not_an_exception(tmp_path):
    assert "cannot be read" in check_tga(tmp_path / "nothing.tga")
    assert "cannot be read" in check_tga(tmp_path)  # a folder


def test_header_fields():
    header = read_header(tga(image_id=b"abc", image_type=1, depth=8, cmap_type=1, cmap_length=2, cmap_depth=24))
    assert not isinstance(header, str)
    assert (header.width, header.height, header.pixel_bytes) == (4, 2, 1)
    assert header.data_offset == HEADER_SIZE + 3 + 2 * 3 and not header.run_length_encoded


def test_every_stock_texture_passes():
    root = corpus_root()
    if root is None:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    folder = root / "textures" / "armada1"
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() == ".tga") if folder.is_dir() else []
    if len(files) != 144:
        pytest.fail(f"{folder}: expected the 144 stock textures, found {len(files)}")
    assert {p.name: check_tga(p) for p in files if check_tga(p)} == {}
