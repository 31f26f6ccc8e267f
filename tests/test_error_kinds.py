"""The error kinds, each raised by a real file corrupted the way the kind says, caught by its
class, with its fields: what a caller reads instead of parsing a message."""

from __future__ import annotations

import pickle
import struct

import pytest

import sodschema
from conftest import need, _FILES, stock_archive
from sodschema.base.errors import (
    ArchiveError,
    BadMagicError,
    BuildOutOfRangeError,
    DirectoryError,
    EntryNameError,
    OutOfRangeError,
    ParseOutOfRangeError,
    SodBuildError,
    SodError,
    SodParseError,
    TrailingBytesError,
    TruncatedError,
    UnsupportedVersionError,
)
from sodschema.codec import fastpath
from sodschema.game import zfsarchives as zfs


def _real(name: str) -> bytes:
    """The bytes of the corpus file ``name`` (skipped without the corpus, failed if missing)."""
    if _FILES is None:
        pytest.skip("SOD_CORPUS is not set: real-file tests skipped")
    found = [f for f in _FILES if f.name == name]
    return need(found[0] if found else None).read()


def _archive(name: str = "assets.zfs") -> bytes:
    return stock_archive(name).read_bytes()


def _one_per_version() -> list[str]:
    """One corpus file of each version the codec reads (the smallest), by name."""
    if not _FILES:
        return ["armada1/Borpod1.SOD"]
    smallest: dict[str, object] = {}
    for f in sorted(_FILES, key=lambda f: f.size):
        if f.version in sodschema.SUPPORTED:
            smallest.setdefault(f.version, f.name)
    return sorted(smallest.values())  # type: ignore[arg-type]


def _both_paths(data: bytes) -> tuple[SodParseError, SodParseError]:
    """The error of ``parse(data)`` with the fast path on, and with it off."""
    errors = []
    for enabled in (True, False):
        before = fastpath.ENABLED
        fastpath.ENABLED = enabled
        try:
            with pytest.raises(SodParseError) as info:
                sodschema.parse(data)
        finally:
            fastpath.ENABLED = before
        errors.append(info.value)
    return errors[0], errors[1]


def _fields(error: SodError) -> tuple:
    return type(error), error.reason, error.path, error.offset, error.version, dict(vars(error))


def test_the_kinds_are_one_family():
    from sodschema.base.outputs import OutputError
    from sodschema.cli.commands.blender import AddonError
    from sodschema.derived.ksy import KsyError
    from sodschema.gltf import GltfImportError

    for kind in (TruncatedError, BadMagicError, TrailingBytesError, UnsupportedVersionError, ArchiveError,
                 DirectoryError, EntryNameError):
        assert issubclass(kind, SodParseError)
    assert issubclass(ParseOutOfRangeError, OutOfRangeError) and issubclass(ParseOutOfRangeError, SodParseError)
    assert issubclass(BuildOutOfRangeError, OutOfRangeError) and issubclass(BuildOutOfRangeError, SodBuildError)
    assert issubclass(UnsupportedVersionError, ParseOutOfRangeError)
    for kind in (KsyError, AddonError, OutputError, GltfImportError):
        assert issubclass(kind, SodError), kind
    assert issubclass(OutputError, OSError)  # callers catching OSError keep catching it


@pytest.mark.parametrize("name", _one_per_version())
def test_a_cut_file_is_truncated_with_bytes_needed_and_left(name):
    data = _real(name)
    for cut in sorted({11, 13, 20, len(data) // 3, len(data) // 2, len(data) - 1}):  # past the magic
        fast, slow = _both_paths(data[:cut])
        assert _fields(fast) == _fields(slow)
        assert isinstance(fast, TruncatedError), (cut, fast)
        assert fast.needed > fast.available >= 0
        assert fast.offset + fast.available == cut  # the field starts where the bytes left start
        assert f"{fast.needed} bytes needed" in fast.reason or fast.needed == 1


@pytest.mark.parametrize("name", _one_per_version())
def test_a_changed_magic_is_bad_magic_with_expected_and_actual(name):
    data = bytearray(_real(name))
    data[0:4] = b"PK\x03\x04"
    fast, slow = _both_paths(bytes(data))
    assert _fields(fast) == _fields(slow)
    assert isinstance(fast, BadMagicError)
    assert fast.expected == (b"Storm3D_SW", b"StarTrekDB") and fast.actual == bytes(data[:10])
    assert (fast.path, fast.offset, fast.what) == ("magic", 0, "a SOD file")


@pytest.mark.parametrize("name", _one_per_version())
def test_appended_bytes_are_trailing_with_their_count(name):
    data = _real(name)
    fast, slow = _both_paths(data + b"xyz")
    assert _fields(fast) == _fields(slow)
    assert isinstance(fast, TrailingBytesError)
    assert (fast.count, fast.size, fast.offset) == (3, len(data) + 3, len(data))
    assert sodschema.parse(data + b"xyz", trailing="keep").trailing == b"xyz"


def test_an_unknown_channel_type_is_a_value_out_of_range():
    data = bytearray(_real("armada1/Borpod1.SOD"))
    from sodschema.derived.hexview import explain

    span = next(s for s in explain(bytes(data)).spans if s.path == "animation_channels[0].channel_type")
    struct.pack_into("<H", data, span.start, 9)
    fast, slow = _both_paths(bytes(data))
    assert _fields(fast) == _fields(slow)
    assert isinstance(fast, ParseOutOfRangeError) and isinstance(fast, OutOfRangeError)
    assert (fast.value, fast.what, fast.path) == (9, "animation channel type", "animation_channels[0].keys")
    assert fast.offset == span.start  # the type that chose no case
    assert fast.allowed.startswith("0 (MATRIX) or 5 (SCALE)")


def test_an_unknown_version_is_unsupported_with_its_bits():
    data = bytearray(_real("armada1/Borpod1.SOD"))
    bits = struct.unpack("<I", struct.pack("<f", 2.2))[0]
    struct.pack_into("<I", data, 10, bits)
    fast, slow = _both_paths(bytes(data))
    assert _fields(fast) == _fields(slow)
    assert isinstance(fast, UnsupportedVersionError) and isinstance(fast, OutOfRangeError)
    assert fast.bits == bits and fast.value == pytest.approx(2.2) and fast.note is None
    assert all(v in fast.allowed for v in sodschema.SUPPORTED) and (fast.path, fast.offset) == ("version", 10)


def test_load_names_the_file_in_its_own_field(tmp_path):
    data = _real("armada1/Borpod1.SOD")
    path = tmp_path / "cut.sod"
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(TruncatedError) as info:
        sodschema.load(path)
    err = info.value
    assert err.file == str(path) and str(path) not in err.reason
    assert str(err).startswith(f"{path}: file ends inside")
    with pytest.raises(TruncatedError) as again:
        sodschema.parse(data[: len(data) // 2])
    assert again.value.file is None and _fields(again.value)[:5] == _fields(err)[:5]


def test_the_kinds_keep_their_fields_through_pickling():
    data = _real("armada1/Borpod1.SOD")
    with pytest.raises(TruncatedError) as info:
        sodschema.parse(data[:100])
    err = info.value.in_file("ship.sod")
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is TruncatedError and vars(back) == vars(err) and str(back) == str(err)
    from sodschema.base.outputs import OutputError

    refused = pickle.loads(pickle.dumps(OutputError("ship.sod exists; refusing to replace it")))
    assert type(refused) is OutputError and isinstance(refused, OSError) and refused.reason.startswith("ship.sod")


def test_a_float_beyond_float32_is_a_build_value_out_of_range():
    sod = sodschema.parse(_real("armada1/Borpod1.SOD"))
    sod.animation_channels[0].period = 1e39
    with pytest.raises(BuildOutOfRangeError) as info:
        sodschema.build(sod)
    err = info.value
    assert isinstance(err, SodBuildError) and (err.value, err.what) == (1e39, "float")
    assert err.path == "animation_channels[0].period" and "float32" in err.allowed
    with pytest.raises(BuildOutOfRangeError):
        sodschema.sizeof(sod)


# --------------------------------------------------------------------------------------------
# the archive's kinds, from the stock archive


def _header(data: bytes) -> tuple:
    return struct.unpack_from("<4s6I", data)


def test_an_archive_with_another_magic_is_bad_magic():
    data = bytearray(_archive())
    data[0:4] = b"ZFSX"
    with pytest.raises(BadMagicError) as info:
        zfs.parse(bytes(data))
    err = info.value
    assert (err.expected, err.actual, err.what, err.offset) == ((b"ZFSF",), b"ZFSX", "a ZFS archive", 0)


def test_an_archive_whose_directory_loops_is_a_directory_error():
    data = bytearray(_archive())
    first = _header(data)[6]
    struct.pack_into("<I", data, first, first)  # the first block links to itself
    with pytest.raises(DirectoryError) as info:
        zfs.parse(bytes(data))
    err = info.value
    assert isinstance(err, ArchiveError)
    assert (err.problem, err.at, err.block, err.path, err.offset) == ("loop", first, 1, "entries", first)


def test_an_archive_cut_inside_its_directory_is_a_directory_error():
    data = _archive()
    per_block, count, first = _header(data)[3], _header(data)[4], _header(data)[6]
    assert count > per_block  # more than one block
    following, = struct.unpack_from("<I", data, first)
    with pytest.raises(DirectoryError) as info:
        zfs.parse(data[: following + 4])
    err = info.value
    assert (err.problem, err.block, err.at) == ("past_end", 1, following) and err.end == following + 4


def test_an_archive_entry_with_a_path_for_a_name_is_an_entry_name_error():
    data = bytearray(_archive())
    first = _header(data)[6]
    data[first + 4:first + 20] = b"..\\boot.ini".ljust(16, b"\0")
    with pytest.raises(EntryNameError) as info:
        zfs.parse(bytes(data))
    err = info.value
    assert err.name == "..\\boot.ini" and "path separator" in err.problem
    assert (err.path, err.offset) == ("entries[0].name", first + 4)


def test_an_archive_entry_placed_past_the_end_is_out_of_range():
    data = bytearray(_archive())
    first = _header(data)[6]
    struct.pack_into("<I", data, first + 4 + 16, len(data) + 1)  # the first entry's data offset
    with pytest.raises(ParseOutOfRangeError) as info:
        zfs.parse(bytes(data))
    err = info.value
    assert (err.value, err.what, err.path) == (len(data) + 1, "the offset of data", "entries[0].data_offset")
    assert f"{len(data):,}" in err.allowed


def test_a_cut_archive_file_is_truncated_and_names_the_file(tmp_path):
    data = _archive()
    path = tmp_path / "cut.zfs"
    path.write_bytes(data[:22])  # inside the header's key
    with pytest.raises(TruncatedError) as info:
        zfs.load(path)
    err = info.value
    assert err.file == str(path) and str(path) not in err.reason and err.offset + err.available == 22


def test_a_key_beyond_uint32_is_a_build_value_out_of_range():
    archive = zfs.parse(_archive("objtxt.zfs"))
    archive.key = 1 << 32
    with pytest.raises(BuildOutOfRangeError) as info:
        zfs.build(archive)
    assert (info.value.value, info.value.path, info.value.allowed) == (1 << 32, "key", "0 to 4,294,967,295, what 4 bytes hold")
    archive.key = (1 << 32) - 1  # the largest UINT32 is a key
    assert zfs.parse(zfs.build(archive)).key == (1 << 32) - 1


def test_explain_of_a_corrupted_archive_gives_the_codec_s_kind():
    from sodschema.derived.hexview import explain
    from sodschema.format.archive import ARCHIVE

    data = bytearray(_archive())
    first = _header(data)[6]
    struct.pack_into("<I", data, first, first)
    error = explain(bytes(data), schema=ARCHIVE).error
    with pytest.raises(DirectoryError) as info:
        zfs.parse(bytes(data))
    assert isinstance(error, DirectoryError) and _fields(error) == _fields(info.value)
