"""The game's .zfs archives: the schema (sodschema.format.archive), the API (sodschema.game.zfsarchives)
and the blocks they add to the vocabulary, on the two stock archives, on archives drawn from
the schema, and on hostile ones."""

from __future__ import annotations

import json
import os
import struct
from pathlib import Path

import pytest
from hypothesis import given

from sodschema.base.errors import SodBuildError, SodError, SodParseError
from sodschema.derived.hexview import explain
from sodschema.derived.jsonform import from_json, to_json
from sodschema.derived.strategies import archive_files, archives
from sodschema.format.archiveblocks import Ciphered
from sodschema.format.archive import ARCHIVE
from sodschema.game import zfsarchives
from sodschema.game.zfsarchives import Archive, Entry

from conftest import corpus_root
from conftest import stock_archive as stock

STOCK = ("assets.zfs", "objtxt.zfs")
HEADER = struct.Struct("<4s6I")
"""The header as the issue describes it, read here by hand to check the schema against."""
ENTRY = struct.Struct("<16s5I")




def by_hand(data: bytes, *, where: bool = False) -> list[tuple]:
    """The entries of an archive read with struct alone, the cipher undone word by word:
    (name, id, stamp, reserved, plain data), and with ``where`` the data's offset and size.
    An independent reading of the layout."""
    magic, version, name_length, per_block, n, key, at = HEADER.unpack_from(data)
    assert (magic, version, name_length) == (b"ZFSF", 1, 16)
    out = []
    while at:
        following, = struct.unpack_from("<I", data, at)
        for i in range(min(per_block, n - len(out))):
            name, offset, ident, size, stamp, reserved = ENTRY.unpack_from(data, at + 4 + ENTRY.size * i)
            raw = data[offset:offset + size]
            words = len(raw) // 4
            plain = b"".join(struct.pack("<I", struct.unpack_from("<I", raw, 4 * w)[0] ^ key) for w in range(words))
            out.append((name.rstrip(b"\0").decode("latin-1"), ident, stamp, reserved, plain + raw[4 * words:],
                        *((offset, size) if where else ())))
        at = following
    assert len(out) == n
    return out


# --------------------------------------------------------------------------------------------
# the stock archives


@pytest.mark.parametrize("name", STOCK)
def test_stock_archive_builds_back_byte_for_byte(name):
    data = stock(name).read_bytes()
    archive = zfsarchives.parse(data)
    assert zfsarchives.build(archive) == data
    assert zfsarchives.sizeof(archive) == len(data)


@pytest.mark.parametrize("name", STOCK)
def test_stock_entries_are_what_a_reading_by_hand_gives(name):
    data = stock(name).read_bytes()
    archive = zfsarchives.load(stock(name))
    assert [(e.name, e.id, e.stamp, e.reserved, e.data) for e in archive.entries] == by_hand(data)


def test_stock_counts_key_and_blocks():
    assets, objtxt = (zfsarchives.load(stock(n)) for n in STOCK)
    assert len(assets.entries) == 516 and len(objtxt.entries) == 81
    assert assets.key == 0x9466279B and objtxt.key == 0
    names = assets.names()
    assert sum(n.endswith(".odf") for n in names) == 489 and sum(n.endswith(".tt") for n in names) == 27
    assert [e.id for e in assets.entries] == list(range(516))
    data = stock("assets.zfs").read_bytes()
    links = [s for s in explain(data, schema=ARCHIVE).spans if ".next_block[" in s.path]
    assert [s.start for s in links] == [28, 180751, 443112, 550058, 769947, 818191]  # between the data
    assert [s.value for s in links] == [180751, 443112, 550058, 769947, 818191, 0]


def test_every_stock_entry_is_plain_text_once_deciphered():
    for name in STOCK:
        for entry in zfsarchives.load(stock(name)).entries:
            text = entry.data.decode("cp1252")  # 28 stock ODFs hold curly quotes (0x91, 0x92)
            assert all(c in "\r\n\t" or c >= " " for c in text), entry.name
            assert text.count("\r\n") == text.count("\n") or "\n" not in text, entry.name


def test_the_cipher_against_entries_by_hand():
    """Three entries: the stored bytes XORed word by word with the key give the text the
    entry starts with, and the last size % 4 bytes are stored as they are."""
    data = stock("assets.zfs").read_bytes()
    archive = zfsarchives.parse(data)
    key = struct.pack("<I", archive.key)
    placed = {row[0]: row[-2:] for row in by_hand(data, where=True)}
    for name, start in (("craft.odf", b"//This is the main file for all craft"), ("borg4.tt", b"fbase.odf"),
                        ("fed1.tt", b"fbase.odf")):
        entry = archive.get(name)
        offset, size = placed[name]
        stored = data[offset:offset + size]
        assert stored[:len(start)] != start  # really ciphered
        plain = bytes(b ^ key[j % 4] for j, b in enumerate(stored[:size - size % 4])) + stored[size - size % 4:]
        assert plain.startswith(start) and plain == entry.data
        assert stored[size - size % 4:] == entry.data[size - size % 4:]
    objtxt = stock("objtxt.zfs").read_bytes()
    first = zfsarchives.parse(objtxt).entries[0]
    _, offset, _, size, _, _ = ENTRY.unpack_from(objtxt, 32)
    assert objtxt[offset:offset + size] == first.data  # key 0: stored plain


@pytest.mark.parametrize("name", STOCK)
def test_explain_tiles_a_stock_archive(name):
    data = stock(name).read_bytes()
    found = explain(data, schema=ARCHIVE)
    assert found.error is None
    at = 0
    for span in found.spans:
        assert span.start == at, span
        at = span.end
    assert at == len(data)


def test_a_full_length_name_has_no_nul():
    archive = zfsarchives.load(stock("objtxt.zfs"))
    assert archive.get("TESTOBJECTIVES.T").name == "testobjectives.t"  # 16 bytes: the whole field
    assert zfsarchives.parse(zfsarchives.build(Archive(entries=[Entry(name="x" * 16)]))).entries[0].name == "x" * 16
    with pytest.raises(SodBuildError, match="at most 16 fit") as err:
        zfsarchives.build(Archive(entries=[Entry(name="x" * 17)]))
    assert err.value.path == "entries[0].name"


# --------------------------------------------------------------------------------------------
# the API


def test_an_archive_of_nothing_has_one_empty_block():
    data = zfsarchives.build(Archive())
    assert HEADER.unpack_from(data)[4:] == (0, 0, 28)
    assert len(data) == 28 + 4 + 100 * 36 and data[28:] == bytes(len(data) - 28)
    assert zfsarchives.parse(data) == Archive()


def test_blocks_and_data_are_placed_in_turn():
    entries = [Entry(name=f"f{i}.odf", id=i, data=bytes([i]) * i) for i in range(5)]
    data = zfsarchives.build(Archive(entries_per_block=2, key=0x01020304, entries=entries))
    spans = [(s.path, s.start) for s in explain(data, schema=ARCHIVE).spans if s.path.endswith(("]", ".data"))]
    block = 4 + 2 * 36
    assert spans == [
        ("entries.next_block[0]", 28), ("entries[0].data", 28 + block), ("entries[1].data", 28 + block),
        ("entries.next_block[1]", 28 + block + 1), ("entries[2].data", 29 + 2 * block),
        ("entries[3].data", 31 + 2 * block), ("entries.next_block[2]", 34 + 2 * block),
        ("entries.empty_slots[2]", 34 + 2 * block + 4 + 36), ("entries[4].data", 34 + 3 * block)]
    assert zfsarchives.parse(data).entries == entries


def test_an_archive_laid_out_otherwise_is_read_and_written_in_the_stock_layout():
    plain = zfsarchives.build(Archive(entries=[Entry(name="a.odf", data=b"alpha"), Entry(name="b.odf", data=b"beta")]))
    # move the first entry's data to the end of the file, past four bytes nobody points at
    moved = bytearray(plain + b"\xff" * 4 + b"alpha")
    struct.pack_into("<I", moved, 32 + 16, len(plain) + 4)
    archive = zfsarchives.parse(bytes(moved))
    assert [e.data for e in archive.entries] == [b"alpha", b"beta"]
    assert zfsarchives.build(archive) == plain


def test_get_compares_names_without_case():
    archive = Archive(entries=[Entry(name="Craft.ODF", data=b"1"), Entry(name="craft.odf", data=b"2")])
    assert archive.get("CRAFT.odf").data == b"1"  # the first, as the game finds it
    assert archive.get("missing.odf") is None


def test_from_files_ids_stamps_and_names(tmp_path):
    files = []
    for i, name in enumerate(("b.odf", "A.tt", "c.txt")):
        path = tmp_path / name
        path.write_bytes(name.encode() * (i + 1))
        os.utime(path, (1_000_000 + i, 952_551_972 + i))
        files.append(path)
    archive = zfsarchives.from_files(files, key=7)
    assert [(e.name, e.id, e.stamp, e.data) for e in archive.entries] == [
        ("b.odf", 0, 952_551_972, b"b.odf"), ("A.tt", 1, 952_551_973, b"A.ttA.tt"),
        ("c.txt", 2, 952_551_974, b"c.txtc.txtc.txt")]
    assert zfsarchives.from_files(files, stamp=5).entries[2].stamp == 5
    assert zfsarchives.parse(zfsarchives.build(archive)) == archive and archive.key == 7
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "B.ODF").write_bytes(b"")
    with pytest.raises(SodBuildError, match="taken by .*b.odf"):
        zfsarchives.from_files([*files, tmp_path / "x" / "B.ODF"])
    long = tmp_path / "seventeen_chars.x"
    long.write_bytes(b"")
    with pytest.raises(SodBuildError, match="at most 16 fit"):
        zfsarchives.from_files([long])


def test_save_writes_what_build_makes(tmp_path):
    archive = Archive(key=3, entries=[Entry(name="a", data=b"12345")])
    assert zfsarchives.save(archive, tmp_path / "a.zfs") == len(zfsarchives.build(archive))
    assert zfsarchives.load(tmp_path / "a.zfs") == archive


def test_build_refuses_what_the_layout_cannot_hold():
    cases = [
        (Archive(key=1 << 32, entries=[Entry(name="a", data=b"abcd")]), "4294967296", "key"),
        (Archive(entries=[Entry(name="a/b")]), "path separator", "entries[0].name"),
        (Archive(entries=[Entry(name="..")]), "not a file name", "entries[0].name"),
        (Archive(entries=[Entry(name="é€")]), "cannot be stored", "entries[0].name"),
        (Archive(entries=[Entry(name="a", data="text")]), "expected bytes", "entries[0].data"),
        (Archive(entries_per_block=0), "at least 1", "entries"),
    ]
    for archive, reason, path in cases:
        with pytest.raises(SodBuildError, match=reason) as err:
            zfsarchives.build(archive)
        assert err.value.path == path
        with pytest.raises(SodBuildError, match=reason):
            zfsarchives.sizeof(archive)


def test_the_json_form_round_trips():
    archive = Archive(key=9, entries=[Entry(name="a.odf", id=4, stamp=5, data=b"\x00\xffabc")])
    form = to_json(archive, schema=ARCHIVE)
    assert form["entries"] == [{"name": "a.odf", "id": 4, "stamp": 5, "reserved": 0, "data": "00ff616263"}]
    assert from_json(form, schema=ARCHIVE) == archive
    form["entries"][0]["name"] = "../a"
    with pytest.raises(SodError, match="path separator") as err:
        from_json(form, schema=ARCHIVE)
    assert err.value.path == "$.entries[0].name"


def test_the_cipher_is_its_own_inverse_and_keeps_the_tail():
    data = bytes(range(11))
    ciphered = Ciphered.apply(data, 0xA0B0C0D0)
    assert ciphered[8:] == data[8:] and ciphered[:4] == bytes(b ^ k for b, k in zip(data, b"\xd0\xc0\xb0\xa0"))
    assert Ciphered.apply(ciphered, 0xA0B0C0D0) == data
    assert Ciphered.apply(data, 0) == data


# --------------------------------------------------------------------------------------------
# drawn from the schema


@given(archives(plausible=True))
def test_plausible_archives_round_trip(archive):
    data = zfsarchives.build(archive)
    assert zfsarchives.sizeof(archive) == len(data)
    assert zfsarchives.parse(data) == archive
    names = [e.name.lower() for e in archive.entries]
    assert len(set(names)) == len(names)


@given(archive_files(plausible=False))
def test_structural_archive_files_round_trip(data):
    archive = zfsarchives.parse(data)
    assert zfsarchives.build(archive) == data
    assert zfsarchives.sizeof(archive) == len(data)


@given(archives(plausible=False, max_entries=7, max_per_block=2))
def test_structural_archives_span_blocks_and_explain_tiles_them(archive):
    data = zfsarchives.build(archive)
    found = explain(data, schema=ARCHIVE)
    assert found.error is None and found.sod == archive
    assert sum(s.end - s.start for s in found.spans) == len(data)


# --------------------------------------------------------------------------------------------
# hostile archives


def sample() -> bytearray:
    """A small archive of three entries in two blocks (two entries a block), ciphered."""
    entries = [Entry(name=n, id=i, stamp=10 + i, data=n.encode() * 3) for i, n in enumerate(("a.odf", "b.tt", "c.txt"))]
    return bytearray(zfsarchives.build(Archive(entries_per_block=2, key=0x55AA55AA, entries=entries)))


BLOCK = 4 + 2 * 36
SECOND = 28 + BLOCK + 15 + 12  # the second block follows the data of the first two entries


def patched(offset: int, value: int) -> bytes:
    data = sample()
    struct.pack_into("<I", data, offset, value)
    return bytes(data)


def named(offset: int, name: bytes) -> bytes:
    data = sample()
    data[offset:offset + 16] = name.ljust(16, b"\0")
    return bytes(data)


HOSTILE = [
    ("a chain that loops", patched(SECOND, 28), "loops back to offset 28", "entries", SECOND),
    ("a chain that loops on itself", patched(SECOND, SECOND), "loops back", "entries", SECOND),
    ("a first block that links to itself", patched(28, 28), "loops back to offset 28", "entries", 28),
    ("a first block past the end", patched(24, 1 << 30), "offset of entries 1073741824 is out of range .at most 222, the end",
     "first_block", 24),
    ("a first block that ends past the end", patched(24, 200), "ends past the end", "entries", 24),
    ("a next block past the end", patched(28, 1 << 31), "block 1 at offset 2,147,483,648 ends past", "entries", 28),
    ("a chain that ends early", patched(28, 0), "ends after 1 blocks", "entries", 28),
    ("a chain that goes on", patched(SECOND, 28 + BLOCK), "goes on past the last record", "entries", SECOND),
    ("a count larger than the file", patched(16, 1 << 24), "cannot fit", "entries", 24),
    ("a count near the UINT32 limit", patched(16, 0xFFFFFFFF), "cannot fit", "entries", 24),
    ("no entries per block", patched(12, 0), "at least 1", "entries", 24),
    ("a huge block", patched(12, 0xFFFFFFFF), "ends past the end of the data", "entries", 24),
    ("a huge name length", patched(8, 0xFFFFFFFF), "cannot fit", "entries", 24),
    ("no name length", patched(8, 0), "cannot hold a name", "entries.name", 24),
    ("a data offset past the end", patched(32 + 16, 1 << 20), "offset of data 1048576 is out of range .at most",
     "entries[0].data_offset", 48),
    ("a data size past the end", patched(32 + 24, 1 << 20), "file ends inside", "entries[0].data", None),
    ("a name with a slash", named(32, b"../../etc/x"), "path separator", "entries[0].name", 32),
    ("a name with a backslash", named(32 + 36, b"..\\x"), "path separator", "entries[1].name", 68),
    ("a name that is ..", named(32, b".."), "not a file name", "entries[0].name", 32),
    ("an empty name", named(32, b""), "not a file name", "entries[0].name", 32),
    ("a drive name", named(32, b"c:x"), "drive colon", "entries[0].name", 32),
    ("a control character", named(32, b"a\nb"), "control character", "entries[0].name", 32),
    ("bytes after a name's NUL", named(32, b"a.odf\0junk"), "other than NUL padding", "entries[0].name", 32),
    ("an empty slot that is not empty", patched(SECOND + 4 + 36 + 20, 1), "not empty", "entries", None),
    ("not an archive", b"Storm3D_SW" + bytes(40), "not a ZFS archive", "magic", 0),
    ("nothing", b"", "not a ZFS archive", "magic", 0),
]


@pytest.mark.parametrize("case", HOSTILE, ids=[c[0] for c in HOSTILE])
def test_a_hostile_archive_is_a_located_error(case):
    what, data, reason, path, offset = case
    with pytest.raises(SodParseError, match=reason) as err:
        zfsarchives.parse(data)
    assert err.value.path == path, err.value
    if offset is not None:
        assert err.value.offset == offset, err.value
    assert 0 <= err.value.offset <= len(data)


def test_every_cut_of_an_archive_is_a_located_error():
    data = bytes(sample())
    for end in range(len(data)):
        with pytest.raises(SodParseError) as err:
            zfsarchives.parse(data[:end])
        assert 0 <= err.value.offset <= end


def test_every_flipped_byte_parses_or_is_a_located_error():
    data = sample()
    for i in range(len(data)):
        for value in (0x00, 0xFF, data[i] ^ 0x80):
            hostile = bytearray(data)
            hostile[i] = value
            try:
                archive = zfsarchives.parse(bytes(hostile))
            except SodParseError as exc:
                assert 0 <= exc.offset <= len(data)
                continue
            assert zfsarchives.parse(zfsarchives.build(archive)) == archive


def test_load_names_the_file(tmp_path):
    path = tmp_path / "bad.zfs"
    path.write_bytes(patched(SECOND, 28))
    with pytest.raises(SodParseError, match=r"bad\.zfs: the directory block chain loops"):
        zfsarchives.load(path)


# --------------------------------------------------------------------------------------------
# sod zfs


def run_sod(capsys, *argv: str) -> tuple[int, str, str]:
    from sodschema.cli import main

    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_extract_writes_every_stock_entry_deciphered(tmp_path, capsys):
    status, out, err = run_sod(capsys, "zfs", "extract", *(str(stock(n)) for n in STOCK), "-o", str(tmp_path / "out"))
    assert status == 0, err
    written = {p.name: p.read_bytes() for p in (tmp_path / "out").iterdir() if not p.name.endswith(".zfs.json")}
    expected = {e.name: e.data for n in STOCK for e in zfsarchives.load(stock(n)).entries}
    assert written == expected and len(written) == 597
    assert "extracted 516 of 516 entries" in out


def test_extract_replaces_nothing_without_force_and_compares_names_without_case(tmp_path, capsys):
    archive = tmp_path / "a.zfs"
    zfsarchives.save(Archive(entries=[Entry(name="craft.odf", data=b"new"), Entry(name="other.odf", data=b"o")]), archive)
    out = tmp_path / "out"
    out.mkdir()
    (out / "CRAFT.ODF").write_bytes(b"mine")
    status, _, err = run_sod(capsys, "zfs", "extract", str(archive), "-o", str(out))
    assert status == 1 and "CRAFT.ODF exists; refusing to replace it (use --force)" in err
    assert (out / "CRAFT.ODF").read_bytes() == b"mine" and (out / "other.odf").read_bytes() == b"o"
    assert sorted(p.name for p in out.iterdir()) == ["CRAFT.ODF", "other.odf"]
    status, _, err = run_sod(capsys, "zfs", "extract", str(archive), "-o", str(out), "--force")
    assert status == 0, err
    assert (out / "craft.odf").read_bytes() == b"new"


def test_extract_refuses_a_second_entry_of_a_name_and_names_no_file_may_take(tmp_path, capsys):
    one, two = tmp_path / "one.zfs", tmp_path / "two.zfs"
    zfsarchives.save(Archive(entries=[Entry(name="a.odf", data=b"1"), Entry(name="A.ODF", data=b"2"),
                              Entry(name="con.odf", data=b"device"), Entry(name="b*.odf", data=b"glob")]), one)
    zfsarchives.save(Archive(entries=[Entry(name="a.Odf", data=b"3"), Entry(name="c.odf", data=b"4")]), two)
    out = tmp_path / "out"
    status, _, err = run_sod(capsys, "zfs", "extract", str(one), str(two), "-o", str(out), "--force")
    assert status == 1
    assert sorted(p.name for p in out.iterdir()) == ["a.odf", "c.odf"]
    assert (out / "a.odf").read_bytes() == b"1"  # the first, as the game reads it
    assert err.count("a second entry of this name") == 2
    assert "'con.odf': not a plain file name here" in err and "'b*.odf': not a plain file name here" in err
    assert not list(tmp_path.glob("*.odf"))  # nothing outside the folder


def test_extract_of_a_hostile_archive_writes_nothing(tmp_path, capsys):
    hostile = tmp_path / "h.zfs"
    hostile.write_bytes(named(32, b"../evil"))
    status, _, err = run_sod(capsys, "zfs", "extract", str(hostile), "-o", str(tmp_path / "out"))
    assert status == 1 and "path separator" in err and "entries[0].name" in err
    assert list((tmp_path / "out").iterdir()) == [] and not (tmp_path / "evil").exists()


def test_pack_then_list_round_trips(tmp_path, capsys):
    src = tmp_path / "src"
    src.mkdir()
    for name, data in (("B.odf", b"b" * 7), ("a.tt", b"tree\r\n"), ("c.txt", b"")):
        (src / name).write_bytes(data)
    extra = tmp_path / "z.odf"
    extra.write_bytes(b"zz")
    archive = tmp_path / "new.zfs"
    status, out, err = run_sod(capsys, "zfs", "pack", str(src), str(extra), "-o", str(archive), "--key", "0x9466279B",
                               "--stamp", "952551972")
    assert status == 0, err
    assert out.startswith(f"{archive}: 4 entries")
    status, out, err = run_sod(capsys, "zfs", "list", "--json", str(archive))
    assert status == 0, err
    import json

    listed = json.loads(out)["archives"]
    assert listed == [{"file": str(archive), "version": 1, "key": 0x9466279B, "entries": [
        {"name": "a.tt", "id": 0, "size": 6, "stamp": 952551972},
        {"name": "B.odf", "id": 1, "size": 7, "stamp": 952551972},
        {"name": "c.txt", "id": 2, "size": 0, "stamp": 952551972},
        {"name": "z.odf", "id": 3, "size": 2, "stamp": 952551972}]}]
    status, out, _ = run_sod(capsys, "zfs", "list", str(archive))
    assert out.splitlines()[0] == f"{archive}: ZFS archive version 1, 4 entries, ciphered (key 0x9466279B)"
    assert out.splitlines()[2].split() == ["1", "7", "952551972", "2000-03-08", "21:46:12", "B.odf"]
    back = tmp_path / "back"
    assert run_sod(capsys, "zfs", "extract", str(archive), "-o", str(back))[0] == 0
    assert {p.name: p.read_bytes() for p in back.iterdir() if p.name != "new.zfs.json"} == {
        "a.tt": b"tree\r\n", "B.odf": b"b" * 7, "c.txt": b"", "z.odf": b"zz"}


def test_pack_refuses_what_it_cannot_make(tmp_path, capsys):
    (tmp_path / "a.odf").write_bytes(b"1")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "A.ODF").write_bytes(b"2")
    archive = tmp_path / "x.zfs"
    status, _, err = run_sod(capsys, "zfs", "pack", str(tmp_path / "a.odf"), str(tmp_path / "sub"), "-o", str(archive))
    assert status == 1 and "is taken by" in err and not archive.exists()
    status, _, err = run_sod(capsys, "zfs", "pack", str(tmp_path / "missing"), "-o", str(archive))
    assert status == 1 and "no such file" in err
    assert run_sod(capsys, "zfs", "pack", str(tmp_path / "a.odf"), "-o", str(archive))[0] == 0
    status, _, err = run_sod(capsys, "zfs", "pack", str(tmp_path / "a.odf"), "-o", str(archive))
    assert status == 1 and "exists; refusing to replace it (use --force)" in err
    assert run_sod(capsys, "zfs", "pack", str(tmp_path / "a.odf"), "-o", str(archive), "--force")[0] == 0
    status, _, err = run_sod(capsys, "zfs", "pack", str(archive), "-o", str(archive), "--force")
    assert status == 1 and "is an input" in err
    with pytest.raises(SystemExit) as usage:
        run_sod(capsys, "zfs", "pack", str(tmp_path / "a.odf"), "-o", str(archive), "--key", "-1")
    assert usage.value.code == 2


def test_list_reports_a_bad_archive_in_its_place(tmp_path, capsys):
    good = tmp_path / "good.zfs"
    zfsarchives.save(Archive(entries=[Entry(name="a")]), good)
    bad = tmp_path / "bad.zfs"
    bad.write_bytes(patched(28, 28))
    status, out, err = run_sod(capsys, "zfs", "list", "--json", str(bad), str(good))
    import json

    listed = json.loads(out)["archives"]
    assert status == 1 and listed[0]["file"] == str(bad) and "loops back" in listed[0]["error"]
    assert listed[1]["entries"] == [{"name": "a", "id": 0, "size": 0, "stamp": 0}]


def test_the_offsets_spec_zfs_md_states_are_where_the_fields_are():
    """spec/zfs.md is true: each offset its tables give (with the stock header) is where
    explain finds that field, in a stock archive and in one built here."""
    from sodschema.derived.docs import archive_markdown, layout, record_offsets

    records = {rt.name: rt for rt in layout(ARCHIVE)}
    stock_values = {"name_length": 16}
    built = zfsarchives.build(Archive(key=5, entries=[Entry(name="a.odf", data=b"12345")]))
    datas = [built]
    if corpus_root() is not None:
        datas.append(stock("objtxt.zfs").read_bytes())
    markdown = archive_markdown()
    for data in datas:
        spans = {s.path: s.start for s in explain(data, schema=ARCHIVE).spans}
        for field, at in record_offsets(records["ARCHIVE"], stock_values).items():
            if field in spans:
                assert spans[field] == at, field
                assert f"| {at} | `{field}` |" in markdown
        entry_start = spans["entries[0].name"]
        for field, at in record_offsets(records["ENTRY"], stock_values).items():
            if field != "data":
                assert spans[f"entries[0].{field}"] - entry_start == at, field
                assert f"| {at} | `{field}` |" in markdown


def test_sod_explain_shows_an_archive_field_by_field(tmp_path, capsys):
    path = tmp_path / "a.zfs"
    zfsarchives.save(Archive(key=0x01010101, entries=[Entry(name="a.odf", data=b"hello")]), path)
    status, out, _ = run_sod(capsys, "explain", str(path), "--path", "entries[0].data")
    assert status == 0
    lines = out.splitlines()
    assert lines[0] == f"{path}: ZFS archive version 1, {path.stat().st_size} bytes, 16 fields"  # 7 of the header, a link, 7 of the entry, the empty slots
    assert lines[2].split()[:6] == [f"{28 + 4 + 100 * 36:08x}", "69", "64", "6d", "6d", "6f"]  # 'hell' ciphered, 'o' plain
    assert lines[2].split()[-3:] == ["entries[0].data", "(5", "bytes)"]
    bad = tmp_path / "bad.zfs"
    bad.write_bytes(patched(28, 28))
    status, out, err = run_sod(capsys, "explain", str(bad))
    assert status == 1 and "loops back to offset 28" in err and "entries" in err


# --------------------------------------------------------------------------------------------
# an extraction packs back to the archive; entries changed in place


def slot_at(data: bytes, index: int) -> int:
    """The byte offset of directory slot ``index``, found by walking the blocks by hand."""
    _, _, _, per_block, _, _, at = HEADER.unpack_from(data)
    for _ in range(index // per_block):
        at, = struct.unpack_from("<I", data, at)
    return at + 4 + ENTRY.size * (index % per_block)


def differing(a: bytes, b: bytes) -> list[int]:
    """The offsets where two byte strings of one length differ."""
    assert len(a) == len(b)
    return [i for i, (x, y) in enumerate(zip(a, b)) if x != y]


@pytest.mark.parametrize("name", STOCK)
def test_extract_keeps_each_stamp_and_the_extraction_packs_to_the_archive_byte_for_byte(name, tmp_path, capsys):
    data = stock(name).read_bytes()
    out = tmp_path / "out"
    status, said, err = run_sod(capsys, "zfs", "extract", str(stock(name)), "-o", str(out))
    assert status == 0, err
    described = out / (Path(name).stem + ".zfs.json")
    assert f"the archive's order and header in {described.name}" in said
    for entry in zfsarchives.parse(data).entries:
        assert int((out / entry.name).stat().st_mtime) == entry.stamp
    status, said, err = run_sod(capsys, "zfs", "pack", str(out), "-o", str(tmp_path / "back.zfs"))
    assert status == 0, err
    assert (tmp_path / "back.zfs").read_bytes() == data
    # a copy that lost the modification times, packed through its description: the same bytes
    copy = tmp_path / "copy"
    copy.mkdir()
    for file in out.iterdir():
        (copy / file.name).write_bytes(file.read_bytes())
    status, said, err = run_sod(capsys, "zfs", "pack", str(copy / described.name), "-o", str(tmp_path / "again.zfs"))
    assert status == 0, err
    assert (tmp_path / "again.zfs").read_bytes() == data and "changed since extraction" not in said


def test_an_edited_file_of_an_extraction_gets_its_time_and_the_rest_stays(tmp_path, capsys):
    data = stock("objtxt.zfs").read_bytes()
    out = tmp_path / "out"
    assert run_sod(capsys, "zfs", "extract", str(stock("objtxt.zfs")), "-o", str(out))[0] == 0
    (out / "b3ob2.txt").write_bytes(b"new objective\r\n")
    os.utime(out / "b3ob2.txt", (1_000_000_000, 1_000_000_000))
    (out / "stray.txt").write_bytes(b"not listed")
    status, said, err = run_sod(capsys, "zfs", "pack", str(out), "-o", str(tmp_path / "new.zfs"))
    assert status == 0, err
    assert "1 file changed since extraction, stamped with their modification times: b3ob2.txt" in said
    assert "left out 1 file" in said and "stray.txt" in said
    before, after = by_hand(data), by_hand((tmp_path / "new.zfs").read_bytes())
    k = [e[0] for e in before].index("b3ob2.txt")
    assert after[k] == ("b3ob2.txt", before[k][1], 1_000_000_000, 0, b"new objective\r\n")
    assert after[:k] + after[k + 1:] == before[:k] + before[k + 1:]


def test_pack_refuses_an_extraction_it_cannot_give_back(tmp_path, capsys):
    out = tmp_path / "out"
    zfsarchives.save(Archive(entries=[Entry(name="a.odf", data=b"1"), Entry(name="b.odf", data=b"2")]), tmp_path / "x.zfs")
    zfsarchives.save(Archive(entries=[Entry(name="c.odf", data=b"3")]), tmp_path / "y.zfs")
    assert run_sod(capsys, "zfs", "extract", str(tmp_path / "x.zfs"), str(tmp_path / "y.zfs"), "-o", str(out))[0] == 0
    target = str(tmp_path / "new.zfs")
    status, _, err = run_sod(capsys, "zfs", "pack", str(out), "-o", target)
    assert status == 1 and "holds the extractions of 2 archives (x.zfs.json, y.zfs.json); name the one to pack" in err
    status, _, err = run_sod(capsys, "zfs", "pack", str(out / "x.zfs.json"), str(out / "c.odf"), "-o", target)
    assert status == 1 and "give it alone" in err
    status, said, err = run_sod(capsys, "zfs", "pack", str(out / "y.zfs.json"), "-o", target)
    assert status == 0 and "left out" not in said  # the other extraction's files are its own
    (out / "b.odf").unlink()
    status, _, err = run_sod(capsys, "zfs", "pack", str(out / "x.zfs.json"), "-o", target, "--force")
    assert status == 1 and "no file 'b.odf'" in err and "entries[1]" in err
    described = json.loads((out / "y.zfs.json").read_text())
    described["header"]["key"] = "0x1"
    (out / "y.zfs.json").write_text(json.dumps(described))
    status, _, err = run_sod(capsys, "zfs", "pack", str(out / "y.zfs.json"), "-o", target, "--force")
    assert status == 1 and "expected int, got str" in err and "header.key" in err
    (out / "y.zfs.json").write_text("{")
    status, _, err = run_sod(capsys, "zfs", "pack", str(out / "y.zfs.json"), "-o", target, "--force")
    assert status == 1 and "not JSON" in err


def test_no_description_is_written_for_an_extraction_that_is_not_whole(tmp_path, capsys):
    archive = tmp_path / "a.zfs"
    zfsarchives.save(Archive(entries=[Entry(name="con.odf", data=b"device"), Entry(name="b.odf", data=b"b")]), archive)
    status, said, _ = run_sod(capsys, "zfs", "extract", str(archive), "-o", str(tmp_path / "out"))
    assert status == 1 and "a.zfs.json not written, since not every entry was" in said
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["b.odf"]


@pytest.mark.parametrize("name", STOCK)
def test_add_of_a_file_of_the_same_size_changes_only_its_stamp_and_data(name, tmp_path, capsys):
    data = stock(name).read_bytes()
    archive = tmp_path / name
    archive.write_bytes(data)
    entries = by_hand(data, where=True)
    k = len(entries) // 2
    entry_name, offset, size = entries[k][0], entries[k][5], entries[k][6]
    new = tmp_path / entry_name.upper()  # names compared without case, as the game compares them
    new.write_bytes(bytes(reversed(entries[k][4])))
    os.utime(new, (1_200_000_000, 1_200_000_000))
    status, said, err = run_sod(capsys, "zfs", "add", str(archive), str(new))
    assert status == 0, err
    assert f"replaced 1 entry ({entry_name})" in said
    after = archive.read_bytes()
    stamp_at = slot_at(data, k) + 16 + 12  # name, offset, id, size, then the stamp
    assert set(differing(data, after)) <= {*range(stamp_at, stamp_at + 4), *range(offset, offset + size)}
    assert by_hand(after)[k] == (entry_name, k, 1_200_000_000, 0, new.read_bytes())


@pytest.mark.parametrize("name", STOCK)
def test_add_of_a_new_file_touches_only_the_count_its_slot_and_the_end(name, tmp_path, capsys):
    data = stock(name).read_bytes()
    archive = tmp_path / name
    archive.write_bytes(data)
    new = tmp_path / "mymod.odf"
    new.write_bytes(b'classLabel = "craft"\r\nbuildTime = 1\r\n')
    status, said, err = run_sod(capsys, "zfs", "add", str(archive), str(new), "--stamp", "952551972")
    assert status == 0, err
    after = archive.read_bytes()
    n = HEADER.unpack_from(data)[4]
    slot = slot_at(data, n)  # the first free slot of the last block (both stock archives have one)
    count_at = struct.calcsize("<4s3I")  # magic, version, name length, entries per block, then the count
    assert set(differing(data, after[:len(data)])) <= {*range(count_at, count_at + 4), *range(slot, slot + ENTRY.size)}
    assert by_hand(after)[:n] == by_hand(data) and by_hand(after)[n] == ("mymod.odf", n, 952551972, 0, new.read_bytes())
    assert after[len(data):] == Ciphered.apply(new.read_bytes(), zfsarchives.parse(data).key)


def test_add_of_a_file_of_another_size_keeps_every_other_entry(tmp_path, capsys):
    data = stock("assets.zfs").read_bytes()
    archive = tmp_path / "assets.zfs"
    archive.write_bytes(data)
    new = tmp_path / "fed1.tt"
    new.write_bytes(b"fbase.odf    0\r\n")
    assert run_sod(capsys, "zfs", "add", str(archive), str(new))[0] == 0
    before, after = by_hand(data), by_hand(archive.read_bytes())
    k = [e[0] for e in before].index("fed1.tt")
    assert after[k][4] == new.read_bytes() and after[:k] + after[k + 1:] == before[:k] + before[k + 1:]
    # before the slot: only the link to the next block moves (the blocks after it moved)
    changed = differing(data[:slot_at(data, k)], archive.read_bytes()[:slot_at(data, k)])
    assert changed and set(changed) <= set(range(HEADER.size, HEADER.size + 4))


def test_add_refuses_what_it_cannot_write_and_leaves_the_archive_as_it_was(tmp_path, capsys):
    archive = tmp_path / "a.zfs"
    zfsarchives.save(Archive(entries=[Entry(name="a.odf", data=b"1")]), archive)
    data = archive.read_bytes()
    long = tmp_path / "a_name_of_17_byte"
    long.write_bytes(b"x")
    status, _, err = run_sod(capsys, "zfs", "add", str(archive), str(long))
    assert status == 1 and "entries[1].name" in err
    (tmp_path / "A.odf").write_bytes(b"2")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "a.ODF").write_bytes(b"3")
    status, _, err = run_sod(capsys, "zfs", "add", str(archive), str(tmp_path / "A.odf"), str(tmp_path / "sub" / "a.ODF"))
    assert status == 1 and "is taken by" in err
    status, _, err = run_sod(capsys, "zfs", "add", str(archive), str(archive))
    assert status == 1 and "is one of the files to add to it" in err
    status, _, err = run_sod(capsys, "zfs", "add", str(archive), str(tmp_path / "missing"))
    assert status == 1 and "no such file" in err
    assert archive.read_bytes() == data
    assert sorted(p.name for p in tmp_path.iterdir()) == ["A.odf", "a.zfs", "a_name_of_17_byte", "sub"]  # no temporary file


def test_add_to_an_archive_laid_out_otherwise_says_it_is_rewritten_in_the_stock_layout(tmp_path, capsys):
    archive = tmp_path / "a.zfs"
    zfsarchives.save(Archive(entries=[Entry(name="a.odf", data=b"1"), Entry(name="b.odf", data=b"22")]), archive)
    data = bytearray(archive.read_bytes())
    first, second = by_hand(bytes(data), where=True)
    # swap the two entries' data and offsets: a layout build does not make
    data[first[5]:first[5] + 3] = b"22" + b"1"
    struct.pack_into("<I", data, slot_at(bytes(data), 0) + 16, first[5] + 2)
    struct.pack_into("<I", data, slot_at(bytes(data), 1) + 16, first[5])
    archive.write_bytes(bytes(data))
    assert zfsarchives.parse(bytes(data)).entries[0].data == b"1"
    (tmp_path / "c.odf").write_bytes(b"3")
    status, _, err = run_sod(capsys, "zfs", "add", str(archive), str(tmp_path / "c.odf"))
    assert status == 0 and "warning: it was not laid out as the stock archives are" in err
    assert [e.data for e in zfsarchives.load(archive).entries] == [b"1", b"22", b"3"]


@pytest.mark.parametrize("argv", [["extract", "x.zfs", "-o", "-"], ["pack", "x.odf", "-o", "-"]])
def test_zfs_refuses_standard_output(argv, capsys):
    status, out, err = run_sod(capsys, "zfs", *argv)
    assert status == 2 and out == "" and "-o -:" in err


def test_add_to_a_full_last_block_links_a_new_block_at_the_end(tmp_path, capsys):
    archive = tmp_path / "a.zfs"
    zfsarchives.save(Archive(entries_per_block=2, entries=[Entry(name="a.odf", data=b"1"), Entry(name="b.odf", id=1, data=b"2")]),
             archive)
    data = archive.read_bytes()
    (tmp_path / "c.odf").write_bytes(b"3")
    assert run_sod(capsys, "zfs", "add", str(archive), str(tmp_path / "c.odf"), "--stamp", "7")[0] == 0
    after = archive.read_bytes()
    count_at = struct.calcsize("<4s3I")
    assert set(differing(data, after[:len(data)])) <= {*range(count_at, count_at + 4),
                                                        *range(HEADER.size, HEADER.size + 4)}
    assert slot_at(after, 2) == len(data) + 4  # the new block starts where the archive ended
    assert by_hand(after)[2] == ("c.odf", 2, 7, 0, b"3")


@given(archives(plausible=False, max_entries=6))
def test_any_archive_described_and_written_as_files_comes_back_the_same(archive):
    """describe() and the entries' files give back every archive the schema draws, any header
    (key, block size, name field) and any stamp, id and reserved word: what is described is
    all that the files do not hold. Names a file may not take are skipped (extract refuses them)."""
    import tempfile

    from sodschema.base.outputs import safe_name

    archive.entries = [e for e in archive.entries if safe_name(e.name) == e.name and not e.name.startswith(".")]
    seen: set[str] = set()
    archive.entries = [e for e in archive.entries if not (e.name.lower() in seen or seen.add(e.name.lower()))]
    described = json.loads(json.dumps(zfsarchives.describe(archive)))
    with tempfile.TemporaryDirectory() as folder:
        for entry in archive.entries:
            (Path(folder) / entry.name).write_bytes(entry.data)
        back, changed = zfsarchives.from_extraction(described, folder)
    assert changed == [] and zfsarchives.build(back) == zfsarchives.build(archive)
