"""The walker layer: the closed vocabulary, the walker base, fields, expressions and versions.

The ``ByVersion`` tests use a schema of their own, shaped like a SOD section, in which a count
widens from UINT16 to UINT32 in a made-up version (the ``made_up_version`` fixture adds it to
the version table): one line of schema, and every tool follows.
"""

from __future__ import annotations

import dataclasses
import struct
from typing import Any

import numpy as np
import pytest
from construct import Int16ul, Int32ul, Struct, this

from sodschema import codec, fastpath
from sodschema.errors import SodError
from sodschema.hints import Hinted
from sodschema.primitives import VEC3, BulkArray, ByVersion, Count, Float32, Guard, Items, Magic, Record, VersionField
from sodschema.schema import IDENTIFIER, SOD
from sodschema.versions import MAGICS, SUPPORTED, since, until, version_named
from sodschema.walk import (
    BLOCKS,
    WALKERS,
    MissingRule,
    UnknownBlock,
    Walker,
    block_of,
    expr_kaitai,
    expr_words,
    fields_of,
    path_of,
    reachable,
    resolve,
    root_context,
)


# --------------------------------------------------------------------------------------------
# a schema of our own whose count widens in a made-up version


@dataclasses.dataclass(eq=False)
class Bag:
    """A bag of points: a test record shaped like a SOD file."""

    magic: Any
    version: Any
    names: Any
    points: Any


@dataclasses.dataclass(eq=False)
class Name:
    """One name of the bag."""

    text: Any
    weight: Any


def widening_schema(new: str) -> Record:
    """Points counted by a UINT16 up to the last real version, by a UINT32 from ``new``."""
    name = Record(Name, Struct(
        "text" / IDENTIFIER * "a name",
        "weight" / Float32() * "a weight",
    ))
    return Record(Bag, Struct(
        "magic" / Magic(MAGICS) * "the magic",
        "version" / VersionField() * "the version",
        "name_count" / Count(Int16ul, "names") * "number of names",
        "names" / Items(this.name_count, name) * "the names",
        "point_count" / Count(ByVersion(Int16ul, (since(new), Int32ul)), "points") * "number of points",
        "points" / Hinted(BulkArray(VEC3, this.point_count), size="vertices") * "the points",
    ))


def _bag(version: str, points: int = 3) -> Bag:
    return Bag(magic="Storm3D_SW", version=version,
               names=[Name(text="a", weight=np.float32(0.5)), Name(text="bc", weight=np.float32(2.0))],
               points=np.arange(3 * points, dtype="<f4").reshape(points, 3))


def _bytes(version: str, count_format: str, points: int = 3) -> bytes:
    return (b"Storm3D_SW" + struct.pack("<I", version_named(version).bits) + struct.pack("<H", 2)
            + b"\x01\x00a" + np.float32(0.5).tobytes() + b"\x02\x00bc" + np.float32(2.0).tobytes()
            + struct.pack(count_format, points) + np.arange(3 * points, dtype="<f4").tobytes())


def _same(a: Bag, b: Bag) -> bool:
    return (a.magic == b.magic and a.version == b.version and a.points.tobytes() == b.points.tobytes()
            and a.points.shape == b.points.shape
            and [(n.text, n.weight.tobytes()) for n in a.names] == [(n.text, n.weight.tobytes()) for n in b.names])


def test_a_widened_count_parses_builds_and_sizes_in_each_version(made_up_version):
    schema = widening_schema(made_up_version)
    for version, fmt in (("1.93", "<H"), ("1.8", "<H"), (made_up_version, "<I")):
        data = _bytes(version, fmt)
        bag = _bag(version)
        assert schema.build(bag) == data
        assert _same(schema.parse(data), bag)
        assert codec.size_of(schema, bag, root_context(sizing=True), "(sizeof)") == len(data)
        fast = fastpath.FastCodec(schema, version)  # generated from the version's resolved schema
        assert bytes(fast.build(bag)) == data and fast.size(bag) == len(data)
        parsed, end = fast.parse(data)
        assert end == len(data) and _same(parsed, bag)
    # the wider count holds what the narrow one cannot, and the narrow one says so
    many = 0x10000
    assert len(schema.build(_bag(made_up_version, many))) == len(_bytes(made_up_version, "<I", many))
    with pytest.raises(Exception, match="'<H' error"):
        schema.build(_bag("1.93", many))
    with pytest.raises(Exception, match="cannot store 65536 as <H"):
        codec.size_of(schema, _bag("1.93", many), root_context(sizing=True), "(sizeof)")


def test_resolve_decides_guards_and_chooses_by_version(made_up_version):
    schema = widening_schema(made_up_version)
    old, new = resolve(schema, "1.93"), resolve(schema, made_up_version)
    count = {f.name: f for f in fields_of(old)}["point_count"].con
    assert count.subcon is Int16ul
    assert {f.name: f for f in fields_of(new)}["point_count"].con.subcon is Int32ul
    assert resolve(schema, "1.93") is old  # made once
    assert ByVersion not in reachable(old) and ByVersion in reachable(schema)
    # guards on version sets are decided, other conditions kept; unchanged parts are shared
    sod = resolve(SOD, "1.8")
    guards = [f for f in fields_of(sod) if f.conditions]
    assert all(c in (True, False) for f in guards for c in f.conditions if f.name != "trailing")
    assert {f.name: f for f in fields_of(sod)}["legacy_count"].conditions == (False,)
    channels = {f.name: f for f in fields_of(sod)}["animation_channels"].con
    assert channels is {f.name: f for f in fields_of(SOD)}["animation_channels"].con  # no version guard inside


def test_by_version_cases_may_not_overlap():
    with pytest.raises(ValueError, match="overlap"):
        ByVersion(Int16ul, (since("1.8"), Int32ul), (until("1.9"), Int32ul))
    with pytest.raises(TypeError, match="version set"):
        ByVersion(Int16ul, (this.x == 1, Int32ul))
