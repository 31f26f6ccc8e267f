"""The Kaitai export, checked by the real Kaitai Struct compiler and runtime.

``spec/sod.ksy`` is compiled to Python by the npm package ``kaitai-struct-compiler`` (installed
by ``.ci/run`` into ``.ci/node``), and the generated parser reads every corpus file and files
of every version made by ``sodschema``. Its result is compared field by field with
``sodschema``'s parse: names, counts and values (floats by their bits), walking the schema's
layout, so a field added to the schema is compared with no change here.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

import sodschema
from construct import Switch

from sodschema.derived.docs import RecordType, expr_text, layout, record_named
from sodschema.format.walk import unwrap
from sodschema.derived.ksy import field_id, kaitai_field, ksy_spec, ksy_text, version_enum_name
from sodschema.format.blocks import (
    BulkArray,
    ByVersion,
    Count,
    Float32,
    IntEnumField,
    Items,
    VersionField,
    Identifier,
)
from sodschema.format.records import Record
from sodschema.format.versions import SUPPORTED, version_named

from conftest import corpus_files, need
from conftest import missing_tool as _missing
from conftest import node_tools

REPO = Path(__file__).resolve().parents[1]
KSY = REPO / "spec" / "sod.ksy"


def _node_modules() -> Path:
    """``KAITAI_NODE_MODULES`` where set, else the node tools this test session installs."""
    given = os.environ.get("KAITAI_NODE_MODULES")
    return Path(given) if given else node_tools()
RECORDS = layout()

# Compiles a .ksy with the Kaitai compiler's JavaScript build: it has no command line, only
# compile(language, spec object); js-yaml reads the YAML as the Web IDE does.
_COMPILE_JS = """
const [modules, ksyPath, lang, outDir] = process.argv.slice(1);
const fs = require("fs"), path = require("path");
const yaml = require(path.join(modules, "js-yaml"));
const compiler = require(path.join(modules, "kaitai-struct-compiler"));
compiler.compile(lang, yaml.load(fs.readFileSync(ksyPath, "utf8")), null, false).then(files => {
  for (const [name, text] of Object.entries(files)) fs.writeFileSync(path.join(outDir, name), text);
  process.stdout.write(JSON.stringify({version: compiler.version, files: Object.keys(files)}));
}).catch(err => { process.stderr.write(String(err && (err.stack || err.message) || err)); process.exit(1); });
"""


def test_committed_ksy_is_current():
    assert KSY.read_text() == ksy_text(), "spec/sod.ksy is stale: run `sod doc --format ksy`"




def compile_ksy(ksy: Path, language: str, out: Path) -> dict:
    modules = _node_modules()
    if not (modules / "kaitai-struct-compiler").is_dir():
        _missing(f"kaitai-struct-compiler is not installed in {modules}")
    done = subprocess.run(["node", "-e", _COMPILE_JS, str(modules), str(ksy), language, str(out)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"kaitai-struct-compiler rejected {ksy.name}:\n{done.stderr}"
    return json.loads(done.stdout)


@pytest.fixture(scope="module")
def kaitai_sod(tmp_path_factory):
    """The parser class the Kaitai compiler generates from spec/sod.ksy."""
    if importlib.util.find_spec("kaitaistruct") is None:
        _missing("the kaitaistruct runtime is not installed (it is in the test extra)")
    out = tmp_path_factory.mktemp("kaitai")
    result = compile_ksy(KSY, "python", out)
    assert result["files"] == ["sod.py"]
    spec = importlib.util.spec_from_file_location("kaitai_generated_sod", out / "sod.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module.Sod


# --------------------------------------------------------------------------------------------
# the comparison: walks sodschema's layout, so it names every field the schema has


def _floats_equal(ours: np.ndarray, theirs: list, dtype) -> bool:
    theirs_arr = np.array(theirs, dtype=np.float64 if dtype.kind == "f" else np.int64)
    ours_arr = ours.astype(theirs_arr.dtype).reshape(-1)
    if ours_arr.shape != theirs_arr.shape:
        return False
    if dtype.kind == "f":
        return bool(np.array_equal(ours_arr, theirs_arr, equal_nan=True)) and bool(
            np.array_equal(np.signbit(ours_arr), np.signbit(theirs_arr)))
    return bool(np.array_equal(ours_arr, theirs_arr))


def _flat(spec, theirs) -> list:
    if theirs is None:
        return []
    if not spec.item_shape:  # a number boxed for a switch (f4_value) holds it as .value
        return [getattr(v, "value", v) for v in theirs]
    items = theirs if isinstance(theirs, list) else [theirs]
    return [v for item in items for v in item.values]


_VERSION = ["1.8"]
"""The version of the file being compared."""


def compare(rt: RecordType, ours, theirs, path: str, diffs: list[str], seen: list[int]) -> None:
    """Append a line to ``diffs`` for every field where the two parses disagree."""
    for f in rt.fields:
        if not kaitai_field(f):
            continue
        where = f"{path}.{f.name}" if path else f.name
        kid = field_id(f)
        theirs_value = getattr(theirs, kid, None)
        con = f.con
        while isinstance(con, ByVersion):  # the file's version decides which type was read
            con = unwrap(con.choice(_VERSION[0]))[0]
        if isinstance(con, Count):
            counted = getattr(ours, con.of)
            ours_value = None if counted is None else len(counted)
        else:
            ours_value = getattr(ours, f.name)
        seen[0] += 1
        if ours_value is None or theirs_value is None:
            if (ours_value is None) != (theirs_value is None):
                diffs.append(f"{where}: sodschema {ours_value!r}, kaitai {theirs_value!r}")
            continue
        if isinstance(con, VersionField):
            ok = theirs_value == version_named(ours_value).bits
        elif isinstance(con, Record):
            compare(record_named(RECORDS, con), ours_value, theirs_value, where, diffs, seen)
            continue
        elif isinstance(con, Items):
            item = unwrap(con.subcon)[0]
            if len(ours_value) != len(theirs_value):
                diffs.append(f"{where}: {len(ours_value)} items in sodschema, {len(theirs_value)} in kaitai")
                continue
            for i, (a, b) in enumerate(zip(ours_value, theirs_value)):
                compare(record_named(RECORDS, item), a, b, f"{where}[{i}]", diffs, seen)
            continue
        elif isinstance(con, (BulkArray, Switch)):
            spec_con = con if isinstance(con, BulkArray) else unwrap(con.cases[int(getattr(ours, expr_text(con.keyfunc)))])[0]
            ok = _floats_equal(ours_value, _flat(spec_con.spec, theirs_value), spec_con.spec.dtype)
        elif isinstance(con, Identifier):
            ok = theirs_value.text == ours_value and theirs_value.length == len(ours_value.encode("latin-1"))
        elif isinstance(con, IntEnumField):
            ok = int(theirs_value) == int(ours_value)
        elif isinstance(con, Float32):
            ok = _floats_equal(np.array([ours_value]), [theirs_value], ours_value.dtype)
        else:
            ok = theirs_value == ours_value
        if not ok:
            diffs.append(f"{where}: sodschema {_short(ours_value)}, kaitai {_short(theirs_value)}")


def _short(value) -> str:
    text = repr(value)
    return text if len(text) < 120 else text[:117] + "..."


def both_parse(kaitai_sod, data: bytes) -> tuple[list[str], int]:
    from kaitaistruct import KaitaiStream, BytesIO

    ours = sodschema.parse(data)
    _VERSION[0] = ours.version
    stream = KaitaiStream(BytesIO(data))
    theirs = kaitai_sod(stream)
    diffs: list[str] = []
    seen = [0]
    compare(RECORDS[0], ours, theirs, "", diffs, seen)
    if stream.pos() != len(data):
        diffs.append(f"kaitai stopped at byte {stream.pos()} of {len(data)}")
    if theirs.version.name != version_enum_name(ours.version):
        diffs.append(f"version: sodschema {ours.version}, kaitai {theirs.version}")
    return diffs, seen[0]


# --------------------------------------------------------------------------------------------
# the tests


@pytest.mark.slow
@pytest.mark.parametrize("corpus_file", corpus_files())
def test_kaitai_parser_agrees_with_sodschema_on_real_files(kaitai_sod, corpus_file):
    corpus_file = need(corpus_file)
    diffs, seen = both_parse(kaitai_sod, corpus_file.read())
    assert not diffs, f"{corpus_file.name}: the two parsers differ:\n" + "\n".join(diffs[:20])
    assert seen > 10


def test_kaitai_parser_refuses_unknown_versions(kaitai_sod):
    from kaitaistruct import KaitaiStream, BytesIO, ValidationNotAnyOfError

    data = bytearray(sodschema.build(sodschema.Sod(nodes=[sodschema.Node(name="root")])))
    data[10:14] = struct.pack("<f", 1.3)  # every real version is in the spec: this one is in none
    with pytest.raises(sodschema.SodError):
        sodschema.parse(bytes(data))
    with pytest.raises(ValidationNotAnyOfError):
        kaitai_sod(KaitaiStream(BytesIO(bytes(data))))


@pytest.mark.parametrize("version", SUPPORTED)
def test_kaitai_parser_agrees_on_generated_files(kaitai_sod, version):
    """Every version, the unverified 1.9 to 1.92 included: files sodschema writes."""
    from sodschema.derived.strategies import sods

    @settings(max_examples=15, deadline=None, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
    @given(sods(version=version, max_nodes=6))
    def check(sod):
        data = sodschema.build(sod)
        diffs, _ = both_parse(kaitai_sod, data)
        assert not diffs, "\n".join(diffs[:20])

    check()


def test_comparison_reports_a_difference(kaitai_sod, tmp_path):
    """The comparison can fail: a parser that reads one field differently is caught by name."""
    from kaitaistruct import KaitaiStream, BytesIO

    data = (REPO / "examples" / "shuttle.sod").read_bytes() if (REPO / "examples" / "shuttle.sod").exists() else None
    if data is None:
        pytest.skip("examples/shuttle.sod is not built")
    ours = sodschema.parse(data)
    theirs = kaitai_sod(KaitaiStream(BytesIO(data)))
    mesh_node = next(i for i, n in enumerate(ours.nodes) if n.mesh is not None)
    theirs.nodes[mesh_node].mesh.vertices[0].values[1] += 1.0
    theirs.nodes[mesh_node].name.text += "x"
    diffs: list[str] = []
    compare(RECORDS[0], ours, theirs, "", diffs, [0])
    assert [d.split(":")[0] for d in diffs] == [f"nodes[{mesh_node}].name", f"nodes[{mesh_node}].mesh.vertices"]


def test_kaitai_rejects_a_broken_spec(tmp_path):
    """The compiler really checks: a spec with an undefined type is refused."""
    broken = tmp_path / "broken.ksy"
    broken.write_text(ksy_text().replace("type: vector3", "type: no_such_type", 1))
    with pytest.raises(AssertionError, match="rejected"):
        compile_ksy(broken, "python", tmp_path)


# Every target of kaitai-struct-compiler 0.11: engine re-implementations are written in C++, and
# cpp_stl is the strictest (the cases of a switch must be of one kind).
TARGETS = ["python", "javascript", "java", "cpp_stl", "csharp", "go", "rust", "ruby", "php", "lua", "nim", "perl"]


@pytest.mark.parametrize("language", TARGETS)
def test_kaitai_generates_sources_for_every_target(tmp_path, language):
    ksy = tmp_path / "sod.ksy"
    ksy.write_text(ksy_text())
    out = tmp_path / language
    out.mkdir()
    result = compile_ksy(ksy, language, out)
    assert result["files"] and all((out / name.lstrip("/")).stat().st_size for name in result["files"])


def _switches(spec: dict):
    for t in [spec, *spec["types"].values()]:
        for entry in t["seq"]:
            if isinstance(entry.get("type"), dict):
                yield entry["id"], entry["type"]["cases"]


def test_switch_cases_are_of_one_kind():
    """What cpp_stl needs, checked without the compiler: a switch's cases are all types of the
    spec, all integers, or all one float type; a number beside types is boxed in a type holding
    it as value."""
    spec = ksy_spec()
    switches = list(_switches(spec))
    assert switches
    for field, cases in switches:
        kinds = set(cases.values())
        integers = all(re.fullmatch(r"[us][1248]", k) for k in kinds)
        assert len(kinds) == 1 or integers or kinds <= set(spec["types"]), f"{field}: {cases}"
    boxes = [name for _, cases in switches for name in cases.values() if name.endswith("_value")]
    assert all(spec["types"][b]["seq"] == [{"id": "value", "type": b[:-len("_value")]}] for b in boxes)


def test_version_conditions_are_bit_ranges():
    text = ksy_text()
    assert f'if: "_root.version_bits >= 0x{version_named("1.9").bits:08x}"' in text
    assert f'if: "_root.version_bits <= 0x{version_named("1.6").bits:08x}"' in text
    assert "(node_type == node_type::mesh)" in text


# --------------------------------------------------------------------------------------------
# the archives: spec/zfs.ksy


ZFS_KSY = REPO / "spec" / "zfs.ksy"


@pytest.fixture(scope="module")
def kaitai_zfs(tmp_path_factory):
    """The parser class the Kaitai compiler generates from spec/zfs.ksy."""
    if importlib.util.find_spec("kaitaistruct") is None:
        _missing("the kaitaistruct runtime is not installed (it is in the test extra)")
    out = tmp_path_factory.mktemp("kaitai-zfs")
    result = compile_ksy(ZFS_KSY, "python", out)
    assert result["files"] == ["zfs.py"]
    spec = importlib.util.spec_from_file_location("kaitai_generated_zfs", out / "zfs.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module.Zfs


def kaitai_entries(kaitai_zfs, data: bytes) -> list[tuple]:
    """(name, id, stamp, reserved, data) of every entry, as the Kaitai parser reads them,
    block after block through each block's ``next``."""
    from kaitaistruct import BytesIO, KaitaiStream

    parsed = kaitai_zfs(KaitaiStream(BytesIO(data)))
    out, block = [], parsed.entries
    while True:
        out += [(r.name, r.id, r.stamp, r.reserved, r.data + r.data_tail) for r in block.records]
        assert block.empty_slots == bytes(len(block.empty_slots))
        if block.next_block == 0:
            return out
        block = block.next


def test_kaitai_reads_the_stock_archives_as_sodschema_does(kaitai_zfs):
    from test_zfs import STOCK, stock

    from sodschema.game import zfsarchives

    for name in STOCK:
        data = stock(name).read_bytes()
        ours = [(e.name, e.id, e.stamp, e.reserved, e.data) for e in zfsarchives.parse(data).entries]
        assert kaitai_entries(kaitai_zfs, data) == ours and len(ours) > 80


def test_kaitai_reads_generated_archives_as_sodschema_does(kaitai_zfs):
    """Keys, block sizes and name lengths of every kind: archives drawn from the schema."""
    from sodschema.derived.strategies import archives
    from sodschema.game import zfsarchives

    @settings(max_examples=40, deadline=None, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
    @given(archives(plausible=False, max_entries=7, max_per_block=3))
    def check(archive):
        ours = [(e.name, e.id, e.stamp, e.reserved, e.data) for e in archive.entries]
        assert kaitai_entries(kaitai_zfs, zfsarchives.build(archive)) == ours

    check()


@pytest.mark.parametrize("language", TARGETS)
def test_kaitai_generates_archive_sources_for_every_target(tmp_path, language):
    out = tmp_path / language
    out.mkdir()
    result = compile_ksy(ZFS_KSY, language, out)
    assert result["files"] and all((out / name.lstrip("/")).stat().st_size for name in result["files"])
