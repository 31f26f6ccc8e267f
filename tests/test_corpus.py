"""Every real file (1.0 to 1.93) parses, builds back byte for byte, and sizeof is its length."""

from __future__ import annotations

import struct

import pytest

import sodschema
from conftest import corpus_files, need


@pytest.mark.parametrize("corpus_file", corpus_files())
def test_round_trip_and_size(corpus_file):
    f = need(corpus_file)
    data = f.read()
    sod = sodschema.parse(data)
    assert sod.version == f.version
    assert sod.magic == f.magic
    assert sodschema.build(sod) == data
    assert sodschema.sizeof(sod) == len(data)
    assert sodschema.parse(sodschema.build(sod)) == sod


def test_every_version_of_the_corpus_is_read():
    params = corpus_files(supported=None)
    if params[0].values[0] is None and params[0].marks:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    versions = {need(p.values[0]).version for p in params}
    assert versions == {"1.0", "1.2", "1.4", "1.5", "1.6", "1.7", "1.8", "1.93"}
    assert versions <= set(sodschema.SUPPORTED)


def test_an_unknown_version_says_so_at_its_field():
    data = bytearray(sodschema.build(sodschema.Sod(nodes=[sodschema.Node(name="root")])))
    data[10:14] = struct.pack("<f", 1.3)  # between 1.2 and 1.4: in no file, not in the table
    with pytest.raises(sodschema.UnsupportedVersionError) as info:
        sodschema.parse(bytes(data))
    assert info.value.path == "version"
    assert info.value.offset == 10
    assert "unknown SOD version 1.3" in str(info.value) and "1.0, 1.2, 1.4" in str(info.value)


def _cut_points(size: int, count: int = 97) -> list[int]:
    step = max(1, size // count)
    return sorted(set(range(0, size, step)) | {size - 1, size - 2, 13, 14, 15})


@pytest.mark.slow
@pytest.mark.parametrize("corpus_file", corpus_files())
def test_truncation_gives_located_error(corpus_file):
    """Cut every file at ~100 spread offsets (the full sweep of small files is below)."""
    data = need(corpus_file).read()
    for cut in _cut_points(len(data)):
        _check_truncated(data[:cut])


def _check_truncated(data: bytes) -> None:
    try:
        sod = sodschema.parse(data)
    except sodschema.SodParseError as exc:
        assert exc.offset is not None and 0 <= exc.offset <= len(data), (len(data), exc)
        assert exc.path, exc
    else:  # the shorter bytes happen to be a whole file
        assert sodschema.build(sod) == data


@pytest.mark.slow
def test_truncation_at_every_byte_of_the_smallest_files():
    """Every cut of the two smallest files of each version (up to 12 kB each)."""
    files = [f for f in (p.values[0] for p in corpus_files()) if f is not None and f.size <= 12_000]
    if not files:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    by_version: dict[str, list] = {}
    for f in sorted(files, key=lambda f: f.size):
        by_version.setdefault(f.version, []).append(f)
    for version, group in by_version.items():
        for f in group[:2]:
            data = need(f).read()
            for cut in range(len(data)):
                _check_truncated(data[:cut])
