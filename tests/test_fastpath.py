"""The generated fast paths: same results as the interpreted schema, same errors, derived.

The codec tries :mod:`sodschema.codec.fastpath` first and falls back to the interpreted schema on
anything the generated code declines. These tests hold the fast path to the interpreted one
(every corpus file, generated objects of every version, every error case of
``test_errors.py``), show that it is generated from the schema (change the schema, the code
changes; an unknown construct class means no fast path and a working codec), and test the
escape hatch that forces the interpreted path.
"""

from __future__ import annotations

import dataclasses
import inspect
import os
import re
import shutil
import struct
import subprocess
import sys
from typing import Any

import numpy as np
import pytest
from construct import Construct, Int8ul, Int16ul, Struct, this
from hypothesis import HealthCheck, given, settings

import sodschema
from sodschema import codec
from sodschema.codec import fastpath
from sodschema.format.blocks import VEC3, BulkArray, Count, Float32, Items
from sodschema.format.records import Record, same_value
from sodschema.format.schema import IDENTIFIER, SOD
from sodschema.derived.strategies import sods
from sodschema.format.walk import SchemaError
from conftest import corpus_files, need
import test_errors
from test_versions import full_model
from test_worked_example import REFERENCE_18, worked_example


@pytest.fixture
def interpreted(monkeypatch):
    """Run the codec on the interpreted schema only (the escape hatch)."""
    monkeypatch.setattr(fastpath, "ENABLED", False)


def _interpreted(call, *args, **kwargs):
    saved = fastpath.ENABLED
    fastpath.ENABLED = False
    try:
        return call(*args, **kwargs)
    finally:
        fastpath.ENABLED = saved


# --------------------------------------------------------------------------------------------
# same results


def _same_everywhere(data: bytes) -> None:
    """The generated parse, build and sizeof take ``data`` and agree with the interpreted ones."""
    expected = _interpreted(sodschema.parse, data)
    fast = fastpath.parse(data)  # raises Declined if the generated code did not take it
    assert fast == expected
    assert type(fast) is type(expected)
    assert fastpath.build(expected) == data == _interpreted(sodschema.build, expected)
    assert fastpath.sizeof(expected) == len(data) == _interpreted(sodschema.sizeof, expected)
    kept = fastpath.parse(data + b"\x01\x02", trailing="keep")
    assert kept == _interpreted(sodschema.parse, data + b"\x01\x02", trailing="keep")
    assert kept.trailing == b"\x01\x02" and fastpath.build(kept) == data + b"\x01\x02"


@pytest.mark.parametrize("corpus_file", corpus_files())
def test_fast_path_matches_the_interpreted_schema_on_real_files(corpus_file):
    _same_everywhere(need(corpus_file).read())


def test_full_models_of_every_version():
    for version in sodschema.SUPPORTED:
        _same_everywhere(_interpreted(sodschema.build, full_model(version)))


@pytest.mark.parametrize("plausible", [True, False], ids=["plausible", "structural"])
@pytest.mark.parametrize("version", sodschema.SUPPORTED)
def test_fast_path_matches_on_generated_objects(version, plausible):
    @settings(max_examples=20, deadline=None, database=None, suppress_health_check=list(HealthCheck))
    @given(sods(version, plausible))
    def check(sod):
        data = _interpreted(sodschema.build, sod)
        assert fastpath.build(sod) == data
        assert fastpath.sizeof(sod) == len(data) == _interpreted(sodschema.sizeof, sod)
        _same_everywhere(data)

    check()


def test_fast_parse_declines_what_it_must_not_decide():
    with pytest.raises(fastpath.Declined):
        fastpath.parse(REFERENCE_18 + b"\0")  # trailing bytes: only the interpreted path words that
    for cut in (0, 5, 13, 100, 280, 293):
        with pytest.raises(Exception):
            fastpath.parse(REFERENCE_18[:cut])
    sod = worked_example()
    sod.nodes[1].mesh.vertices = sod.nodes[1].mesh.vertices.astype("<f8")
    for call in (fastpath.build, fastpath.sizeof):
        with pytest.raises(fastpath.Declined):
            call(sod)


def test_values_the_fast_path_declines_still_work_through_the_codec():
    # a list of dataclasses, a big-endian copy of an equal dtype, a Python float and an int
    # subclass: the generated code takes only exact types; the interpreted path takes these
    sod = worked_example()
    sod.nodes[0].local_transform = sod.nodes[0].local_transform.astype(">f4").astype("<f4").copy()
    sod.lighting_materials[0].specular_power = 4.0
    sod.nodes = tuple(sod.nodes)  # type: ignore[assignment]
    with pytest.raises(fastpath.Declined):
        fastpath.build(sod)
    assert sodschema.build(sod) == REFERENCE_18
    assert sodschema.sizeof(sod) == len(REFERENCE_18)


# --------------------------------------------------------------------------------------------
# same errors


class _Recorder:
    """Wraps the public codec functions and records every outcome: value or error details."""

    NAMES = ("parse", "build", "sizeof", "load", "save")

    def __init__(self, monkeypatch) -> None:
        self.calls: list[tuple] = []
        for name in self.NAMES:
            monkeypatch.setattr(sodschema, name, self._wrap(name, getattr(codec, name)))

    def _wrap(self, name, real):
        def call(*args, **kwargs):
            try:
                result = real(*args, **kwargs)
            except sodschema.SodError as exc:
                self.calls.append((name, type(exc), exc.reason, exc.path, exc.offset, exc.version))
                raise
            self.calls.append((name, "ok", result if name != "save" else "saved"))
            return result

        return call


_ERROR_TESTS = [
    (name, fn) for name, fn in inspect.getmembers(test_errors, inspect.isfunction)
    if name.startswith("test_") and fn.__module__ == test_errors.__name__
]


@pytest.mark.parametrize("name, test", _ERROR_TESTS, ids=[n for n, _ in _ERROR_TESTS])
def test_every_error_case_gives_identical_errors(name, test, monkeypatch, tmp_path):
    runs = []
    for enabled in (True, False):
        with monkeypatch.context() as m:
            m.setattr(fastpath, "ENABLED", enabled)
            recorder = _Recorder(m)
            folder = tmp_path / "run"  # the same path both times: errors name the file
            if folder.exists():
                shutil.rmtree(folder)
            folder.mkdir()
            kwargs = {"tmp_path": folder} if "tmp_path" in inspect.signature(test).parameters else {}
            test(**kwargs)
            runs.append(recorder.calls)
    fast, slow = runs
    assert fast == slow
    if fast:  # a case that calls the codec (two only build error objects) meets a SodError
        assert any(call[1] != "ok" for call in fast), "the case raised no SodError through the codec"


def _unknown_version(value: float) -> bytes:
    """The worked example with another version float: a version the table does not have."""
    return REFERENCE_18[:10] + struct.pack("<f", value) + REFERENCE_18[14:]


@pytest.mark.parametrize("value", [1.1, 1.3, 2.0], ids=str)  # every real version is supported now
def test_unknown_versions_give_identical_errors(value):
    data = _unknown_version(value)
    errors = []
    for enabled in (True, False):
        fastpath.ENABLED, saved = enabled, fastpath.ENABLED
        try:
            with pytest.raises(sodschema.UnsupportedVersionError) as info:
                sodschema.parse(data)
        finally:
            fastpath.ENABLED = saved
        errors.append((info.value.reason, info.value.path, info.value.offset, info.value.version))
    assert errors[0] == errors[1]


def test_every_cut_of_a_real_layout_gives_identical_errors():
    data = sodschema.build(full_model("1.93"))
    for cut in range(len(data)):
        got = []
        for enabled in (True, False):
            fastpath.ENABLED, saved = enabled, fastpath.ENABLED
            try:
                with pytest.raises(sodschema.SodParseError) as info:
                    sodschema.parse(data[:cut])
            finally:
                fastpath.ENABLED = saved
            got.append((info.value.reason, info.value.path, info.value.offset))
        assert got[0] == got[1], cut


# --------------------------------------------------------------------------------------------
# derived from the schema


@dataclasses.dataclass(eq=False)
class _Point:
    kind: Any
    name: Any
    weight: Any
    position: Any


def _point_schema(extra: bool) -> Record:
    fields = [
        "kind" / Int16ul,
        "name" / IDENTIFIER,
        "weight" / Float32(),
        "position" / BulkArray(VEC3),
    ]
    cls: type = _Point
    if extra:
        fields.append("flags" / Int8ul)
        cls = dataclasses.make_dataclass(
            "_FlaggedPoint", [(f.name, Any) for f in dataclasses.fields(_Point)] + [("flags", Any)], eq=False
        )
    return Record(cls, Struct(*fields))


def _fields_of(record) -> dict:
    """A record's fields, arrays as (dtype, shape, bytes), for comparing."""
    out = {}
    for f in dataclasses.fields(record):
        value = getattr(record, f.name)
        out[f.name] = (value.dtype.str, value.shape, value.tobytes()) if isinstance(value, np.ndarray) else value
    return out


def test_the_generated_code_follows_the_schema():
    plain, flagged = _point_schema(False), _point_schema(True)
    fast_plain = fastpath.FastCodec(plain, "1.8")
    fast_flagged = fastpath.FastCodec(flagged, "1.8")
    assert fast_plain.source != fast_flagged.source
    # the field's name is in the generated parse (as the attribute it sets) only where the schema has it
    assert re.search(r"\bflags\b", fast_flagged.source["parse"]) and not re.search(r"\bflags\b", fast_plain.source["parse"])

    data = b"\x07\x00\x03\x00abc" + np.float32(2.5).tobytes() + np.arange(3, dtype="<f4").tobytes()
    point, end = fast_plain.parse(data)
    assert end == len(data) and _fields_of(point) == _fields_of(plain.parse(data))
    assert bytes(fast_plain.build(point)) == plain.build(point) == data
    assert fast_plain.size(point) == len(data)

    flagged_data = data + b"\x05"
    point, end = fast_flagged.parse(flagged_data)
    assert end == len(flagged_data) and point.flags == 5
    assert _fields_of(point) == _fields_of(flagged.parse(flagged_data))
    assert bytes(fast_flagged.build(point)) == flagged_data
    assert fast_flagged.size(point) == len(flagged_data)


def test_counts_and_lists_are_derived_too():
    @dataclasses.dataclass(eq=False)
    class Bag:
        names: Any
        points: Any

    schema = Record(Bag, Struct(
        "name_count" / Count(Int8ul, "names"),
        "point_count" / Count(Int16ul, "points"),
        "names" / Items(this.name_count, IDENTIFIER),
        "points" / BulkArray(VEC3, this.point_count),
    ))
    fast = fastpath.FastCodec(schema, "1.8")
    bag = Bag(names=["a", "bc"], points=np.ones((2, 3), "<f4"))
    data = schema.build(bag)
    assert bytes(fast.build(bag)) == data and fast.size(bag) == len(data)
    back, end = fast.parse(data)
    assert end == len(data) and _fields_of(back) == _fields_of(schema.parse(data))


class _Mystery(Construct):
    """A construct class the generator has no rule for: one byte, always 0x07."""

    def __init__(self) -> None:
        super().__init__()
        self.flagbuildnone = True  # it takes no value from the record

    def _parse(self, stream, context, path):
        return stream.read(1)[0]

    def _build(self, obj, stream, context, path):
        stream.write(b"\x07")
        return 7

    def _sizeof(self, context, path):
        return 1

    def sizeof_value(self, obj, context, path, size_of):
        return 1


def test_an_unknown_construct_class_is_a_loud_error_not_a_silent_slow_path(monkeypatch):
    fields = list(SOD.subcon.subcons)
    mystery = Record(sodschema.Sod, Struct(*fields[:-1], _Mystery(), fields[-1]))
    with pytest.raises(SchemaError, match="_Mystery.*not a building block"):
        fastpath.compiled("1.8", mystery)
    assert fastpath.compiled("1.8") is not None  # the real schema still has its fast path
    monkeypatch.setattr(codec, "SOD", mystery)
    with pytest.raises(SchemaError, match="_Mystery"):
        sodschema.parse(REFERENCE_18 + b"\x07")  # not hidden behind the interpreted path
    # the interpreted schema itself still runs it: the error is the generator's, not construct's
    monkeypatch.setattr(fastpath, "ENABLED", False)
    data = REFERENCE_18 + b"\x07"
    sod = sodschema.parse(data)
    assert sod == worked_example()
    assert sodschema.build(sod) == data


def test_reading_generates_the_parse_code_alone():
    # what a command that only reads pays at start-up: build and sizeof code is made on first use
    fast = fastpath.FastCodec(SOD, "1.8", {"trailing": "error"})
    sod, end = fast.parse(REFERENCE_18)
    assert end == len(REFERENCE_18) and set(fast.source) == {"parse"}
    assert bytes(fast.build(sod)) == REFERENCE_18 and set(fast.source) == {"parse", "build"}
    assert fast.size(sod) == len(REFERENCE_18) and set(fast.source) == {"parse", "build", "size"}
    assert fast.build is fast.build and fast.size is fast.size  # generated once, then kept


def test_unsupported_versions_have_no_fast_path():
    assert fastpath.compiled("1.3") is None and fastpath.compiled(1.8) is None
    assert fastpath.compiled("1.8") is fastpath.compiled("1.8")  # generated once, then kept


# --------------------------------------------------------------------------------------------
# the escape hatch


def test_the_module_flag_forces_the_interpreted_path(monkeypatch):
    used = []
    for name in ("parse", "build", "sizeof"):
        real = getattr(fastpath, name)
        monkeypatch.setattr(fastpath, name, lambda *a, _real=real, _name=name, **k: (used.append(_name), _real(*a, **k))[1])
    sod = sodschema.parse(REFERENCE_18)
    assert sodschema.build(sod) == REFERENCE_18 and sodschema.sizeof(sod) == 294
    assert used == ["parse", "build", "sizeof"]
    used.clear()
    monkeypatch.setattr(fastpath, "ENABLED", False)
    sod = sodschema.parse(REFERENCE_18)
    assert sodschema.build(sod) == REFERENCE_18 and sodschema.sizeof(sod) == 294
    assert used == []


@pytest.mark.parametrize("value, enabled", [("0", False), ("off", False), ("1", True), (None, True)])
def test_the_environment_variable_sets_the_flag(value, enabled):
    env = {k: v for k, v in os.environ.items() if k != "SODSCHEMA_FASTPATH"}
    if value is not None:
        env["SODSCHEMA_FASTPATH"] = value
    code = "import sodschema, sodschema.codec.fastpath as f; print(f.ENABLED)"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == str(enabled)


def test_the_interpreted_path_alone_still_round_trips(interpreted):
    for version in sodschema.SUPPORTED:
        sod = full_model(version)
        data = sodschema.build(sod)
        assert sodschema.parse(data) == sod and sodschema.sizeof(sod) == len(data)


def test_float_payloads_survive_the_packed_build():
    # build packs FLOATs with struct via a double; a NaN's own bytes are written over it
    sod = worked_example()
    signalling = np.frombuffer(bytes.fromhex("0100807f"), "<f4")[0]
    sod.lighting_materials[0].specular_power = signalling
    data = fastpath.build(sod)
    assert data == _interpreted(sodschema.build, sod)
    assert data[58:62] == bytes.fromhex("0100807f")  # offset 58: the worked example's specular power
    assert fastpath.parse(data) == _interpreted(sodschema.parse, data)


def test_lengths_and_counts_past_the_table_of_small_ones():
    # build writes a text's length or a list's count under 256 from a table of their bytes
    # and a larger one with struct, an ASCII text's bytes by UTF-8 (the same bytes) and any
    # other's by latin-1: all give the interpreted bytes; past the field's range the fast path
    # declines and the interpreted path refuses, as it does without the table
    sod = worked_example()
    sod.lighting_materials = sod.lighting_materials * 300  # a count of 300
    for length, letter in [(0, "n"), (255, "n"), (256, "n"), (300, "é"), (65_535, "n"), (65_535, "ÿ")]:
        sod.nodes[1].name = letter * length  # ASCII, and latin-1 beyond it (one byte each)
        data = fastpath.build(sod)
        assert data == _interpreted(sodschema.build, sod)
        assert fastpath.sizeof(sod) == len(data) == _interpreted(sodschema.sizeof, sod)
    sod.nodes[1].name = "n" * 65_536
    for call in (fastpath.build, fastpath.sizeof):
        with pytest.raises(Exception):
            call(sod)
    for call in (sodschema.build, sodschema.sizeof):
        outcome = _outcome(call, sod)
        assert outcome[0] != "ok" and outcome == _outcome(lambda s: _interpreted(call, s), sod)  # noqa: B023  (called at once)


def test_parsed_arrays_are_the_callers_to_write():
    # each array the fast parse gives is writable, and a write changes that array alone,
    # never another array, the caller's bytes or the next parse
    data = bytes(REFERENCE_18)
    sod = fastpath.parse(data)
    mesh = sod.nodes[1].mesh
    arrays = [m.ambient for m in sod.lighting_materials] + [n.local_transform for n in sod.nodes]
    arrays += [mesh.vertices, mesh.texcoords, mesh.end_indices] + [g.faces for g in mesh.vertex_lighting_groups]
    before = [a.copy() for a in arrays]
    for i, array in enumerate(arrays):
        assert array.flags.writeable, i
        array[...] = 7
        assert (array == 7).all()
        for j, other in enumerate(arrays):
            if j != i:
                assert same_value(other, before[j]), (i, j)
        array[...] = before[i]
    assert data == REFERENCE_18
    mesh.vertices += 1
    assert fastpath.parse(data) == _interpreted(sodschema.parse, data) != sod
    assert sodschema.build(sod) == _interpreted(sodschema.build, sod) != data


@pytest.mark.parametrize("version", sodschema.SUPPORTED)
def test_parsed_records_are_their_classes_own(version):
    # the fast parse sets a record's fields on a plain stand-in that then takes the record's
    # class: every record is exactly its class, its dict in field order as the interpreted
    # parse makes it, and a field set afterwards goes through the class's own coercion
    data = _interpreted(sodschema.build, full_model(version))
    fast, slow = fastpath.parse(data), _interpreted(sodschema.parse, data)
    pairs = list(zip(_records(fast), _records(slow), strict=True))
    assert len(pairs) > 5
    for (path, got), (_, want) in pairs:
        assert type(got) is type(want), path
        assert list(vars(got)) == list(vars(want)) == [f.name for f in dataclasses.fields(want)], path
    node = fast.nodes[0]
    node.local_transform = [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 0]]
    assert type(node.local_transform) is np.ndarray and node.local_transform.dtype == np.dtype("<f4")


class _Open:
    """A base that gives its subclasses a ``__dict__``."""


@dataclasses.dataclass(eq=False)
class _SlottedPoint(_Open):
    __slots__ = ("note",)  # one slot beside the dict: a layout no plain object can take
    kind: Any
    name: Any
    weight: Any
    position: Any


def test_a_class_without_a_stand_in_still_parses_fast():
    # a record class no plain object can become has no stand-in: its records are made by
    # filling their dict, and the parse still agrees with the interpreted one
    from sodschema.codec.fastparse import stand_in

    fields = ["kind", "name", "weight", "position"]
    assert stand_in(_SlottedPoint, fields) is None and stand_in(_Point, fields) is not None
    record = Record(_SlottedPoint, Struct("kind" / Int16ul, "name" / IDENTIFIER, "weight" / Float32(),
                                          "position" / BulkArray(VEC3)))
    fast = fastpath.FastCodec(record, "1.8")
    assert "PLAIN" not in fast.source["parse"] and "__dict__" in fast.source["parse"]
    data = b"\x07\x00\x03\x00abc" + np.float32(2.5).tobytes() + np.arange(3, dtype="<f4").tobytes()
    point, end = fast.parse(data)
    assert end == len(data) and type(point) is _SlottedPoint
    assert _fields_of(point) == _fields_of(record.parse(data))


_BAD_VALUES = [None, "x", "Ω", b"xy", 1.5, np.float64(2.0), 1e39, -1, 70_000, 2**40, True, [], [1],
               np.zeros(3, "<f8"), np.zeros((2, 3), "<f4"), np.zeros((1, 4, 3), ">f4"), np.zeros(0, "<u2")]


def _records(obj, path=""):
    """(path, record) of every record inside a Sod, the Sod first."""
    yield path, obj
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        items = value if isinstance(value, list) else [value]
        for i, item in enumerate(items):
            if dataclasses.is_dataclass(item):
                yield from _records(item, f"{path}{f.name}[{i}]." if isinstance(value, list) else f"{path}{f.name}.")


def _outcome(call, sod):
    try:
        return ("ok", call(sod))
    except sodschema.SodError as exc:
        return (type(exc), exc.reason, exc.path, exc.offset, exc.version)


@pytest.mark.parametrize("version", ["1.6", "1.8", "1.93"])  # legacy table; the reference; texture list
def test_any_wrong_value_in_any_field_gives_the_interpreted_outcome(version):
    # every field of every record of a full model, set to values of every wrong kind: build
    # and sizeof through the fast path give exactly what the interpreted path gives
    model = full_model(version)
    compared = 0
    for path, record in list(_records(model)):
        for f in dataclasses.fields(record):
            original = getattr(record, f.name)
            for bad in _BAD_VALUES:
                setattr(record, f.name, bad)
                try:
                    for call in (sodschema.build, sodschema.sizeof):
                        fast = _outcome(call, model)
                        slow = _outcome(lambda s: _interpreted(call, s), model)  # noqa: B023  (called at once)
                        assert fast == slow, (path + f.name, bad, call.__name__)
                        compared += 1
                finally:
                    setattr(record, f.name, original)
    assert compared > 100
