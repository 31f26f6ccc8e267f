"""GLB containers for tests that rewrite glTF files by hand: split one into its JSON and binary
chunk, and join them back (glTF 2.0, section 4.4). Written here so that the tests of the import
never read their inputs through the code under test."""

from __future__ import annotations

import json
import struct

import numpy as np


def split(data: bytes) -> tuple[dict, bytes]:
    """The JSON document and the BIN chunk (``b""`` if none) of a well-formed GLB."""
    magic, version, length = struct.unpack_from("<4sII", data)
    assert magic == b"glTF" and version == 2 and length == len(data)
    size, kind = struct.unpack_from("<I4s", data, 12)
    assert kind == b"JSON"
    doc = json.loads(data[20:20 + size])
    at = 20 + size
    binary = b""
    if at < length:
        bin_size, bin_kind = struct.unpack_from("<I4s", data, at)
        assert bin_kind == b"BIN\0"
        binary = data[at + 8:at + 8 + bin_size]
    return doc, binary


LITERAL = "@literal@"
"""A string value that :func:`join` replaces by its ``literal`` text (``1e999`` has no
Python value that ``json.dumps`` writes as such)."""


def join(doc: dict, binary: bytes = b"", *, set_length: bool = True, literal: str | None = None) -> bytes:
    """A GLB of ``doc`` and ``binary`` (both padded to 4 bytes); ``buffers[0].byteLength`` is
    set to the binary's length when there is one (unless ``set_length`` is false). With
    ``literal``, every string value :data:`LITERAL` is written as that JSON text instead."""
    if binary:
        binary = binary + b"\0" * (-len(binary) % 4)
        if set_length:
            doc.setdefault("buffers", [{}])
            doc["buffers"][0]["byteLength"] = len(binary)
    text = json.dumps(doc, separators=(",", ":"))
    if literal is not None:
        text = text.replace(json.dumps(LITERAL), literal)
    text = text.encode()
    text += b" " * (-len(text) % 4)
    chunks = struct.pack("<I4s", len(text), b"JSON") + text
    if binary:
        chunks += struct.pack("<I4s", len(binary), b"BIN\0") + binary
    return struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks


COMPONENTS = {5120: "<i1", 5121: "<u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


def read_accessor(doc: dict, binary: bytes, index: int) -> np.ndarray:
    """A tightly packed (not interleaved, not sparse) accessor of buffer 0 as ``(count, width)``."""
    accessor = doc["accessors"][index]
    view = doc["bufferViews"][accessor["bufferView"]]
    dtype = np.dtype(COMPONENTS[accessor["componentType"]])
    width = WIDTH[accessor["type"]]
    start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
    assert view.get("byteStride") in (None, dtype.itemsize * width)
    count = accessor["count"]
    return np.frombuffer(binary, dtype, count * width, start).reshape(count, width).copy()
