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
from construct import Construct, Int16ul, Int32ul, Struct, Subconstruct, this
from construct.core import stream_read, stream_write

from sodschema import codec
from sodschema.base.errors import SodError

from sodschema.codec import fastpath
from sodschema.format.hints import Hinted
from sodschema.format.blocks import VEC3, BulkArray, ByVersion, Count, FieldError, Float32, Items, Magic, VersionField
from sodschema.format.records import Record
from sodschema.format.archive import ARCHIVE
from sodschema.format.schema import IDENTIFIER, SOD
from sodschema.format.valuekinds import Float, Integer, Raw
from sodschema.format.versions import MAGICS, SUPPORTED, since, until, version_named
from sodschema.format.walk import (
    BLOCKS,
    TEXT,
    WALKERS,
    MissingRule,
    UnknownBlock,
    Walker,
    block_of,
    declared,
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
    with pytest.raises(Exception, match=r"value 65536 is out of range \(0 to 65,535"):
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


def test_the_json_form_follows_a_widened_count(made_up_version):
    from sodschema.derived.jsonform import from_json, to_json

    schema = widening_schema(made_up_version)
    for version in ("1.93", made_up_version):
        bag = _bag(version)
        doc = to_json(bag, schema=schema)
        assert list(doc) == ["magic", "version", "names", "points"]  # the count is derived
        assert _same(from_json(doc, schema=schema), bag)


def test_strategies_draw_values_of_a_widened_count(made_up_version):
    from hypothesis import HealthCheck, given, settings

    from sodschema.derived.strategies import Sizes, from_schema

    schema = widening_schema(made_up_version)
    for version, fmt in (("1.93", "<H"), (made_up_version, "<I")):
        drawn: list = []

        @settings(max_examples=10, database=None, deadline=None, derandomize=True,
                  suppress_health_check=list(HealthCheck))
        @given(from_schema(schema, version=version, sizes=Sizes(knobs={"vertices": 3, "nodes": 2})))
        def collect(value):
            drawn.append(value)  # noqa: B023  (run at once, inside the loop)

        collect()
        assert drawn
        for bag in drawn:
            data = schema.build(bag)
            at = 10 + 4 + 2 + sum(2 + len(n.text.encode("latin-1")) + 4 for n in bag.names)
            assert struct.unpack_from(fmt, data, at)[0] == len(bag.points)
            assert _same(schema.parse(data), bag)


def test_explain_spans_a_widened_count(made_up_version):
    from sodschema.derived.hexview import explain

    schema = widening_schema(made_up_version)
    for version, width in (("1.93", 2), (made_up_version, 4)):
        data = _bytes(version, "<H" if width == 2 else "<I")
        result = explain(data, schema=schema)
        assert result.error is None
        span = next(s for s in result.spans if s.path == "point_count")
        assert span.end - span.start == width and span.value == 3
        assert result.spans[-1].end == len(data)


def test_docs_tell_a_widened_count_per_version(made_up_version):
    from sodschema.derived.docs import markdown

    text = markdown(None, None, schema=widening_schema(made_up_version))
    row = next(line for line in text.splitlines() if line.startswith("|  | `point_count`"))
    assert "UINT16 in 1.0 to 1.93; UINT32 in 1.94" in row and "2 in 1.0 to 1.93; 4 in 1.94" in row
    section = text.split(f"### Version {made_up_version}")[1]
    assert "`BAG.point_count` | changes type (in 1.8: UINT16) | UINT32 | 4 |" in section
    assert "The same layout as 1.8." in text.split("### Version 1.93")[1].split("###")[0]


def test_kaitai_switches_a_widened_count_on_the_version(made_up_version, tmp_path):
    import importlib.util
    import sys

    from sodschema.derived.ksy import ksy_spec, ksy_text
    from test_ksy import compile_ksy

    schema = widening_schema(made_up_version)
    entry = next(e for e in ksy_spec(schema=schema)["seq"] if e["id"] == "point_count")
    assert entry["type"] == {"switch-on": "_root.version", "cases": {"sod_version::v1_94": "u4", "_": "u2"}}
    # and the Kaitai compiler's own parser reads both widths
    ksy = tmp_path / "bag.ksy"
    ksy.write_text(ksy_text(schema=schema))
    assert compile_ksy(ksy, "python", tmp_path)["files"] == ["bag.py"]
    spec = importlib.util.spec_from_file_location("kaitai_generated_bag", tmp_path / "bag.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    for version, fmt in (("1.93", "<H"), (made_up_version, "<I")):
        bag = module.Bag.from_bytes(_bytes(version, fmt))
        assert bag.point_count == 3 and len(bag.points) == 3
        assert [n.text.text for n in bag.names] == ["a", "bc"]


# --------------------------------------------------------------------------------------------
# the closed vocabulary


def _walker_modules() -> None:
    """Import every tool that walks the schema, so that its walkers are registered."""
    import sodschema.codec  # noqa: F401
    import sodschema.derived.diagram  # noqa: F401
    import sodschema.derived.docs  # noqa: F401
    import sodschema.derived.hexview  # noqa: F401
    import sodschema.codec.fastpath  # noqa: F401
    import sodschema.derived.jsonform  # noqa: F401
    import sodschema.derived.ksy  # noqa: F401
    import sodschema.derived.strategies  # noqa: F401
    import sodschema.semantics.versionconv  # noqa: F401


def test_every_walker_has_a_rule_for_every_block_of_the_schema():
    _walker_modules()
    names = {w.name for w in WALKERS}
    assert {"sizeof", "fast parse", "fast build and sizeof", "JSON encode", "JSON decode", "strategies", "explain",
            "docs type", "docs size", "Kaitai", "version conversion", "resolve"} <= names
    assert set(reachable(SOD)) <= set(BLOCKS)
    assert set(reachable(ARCHIVE)) <= set(BLOCKS)
    missing = []
    for walker in WALKERS:
        for schema in (SOD, ARCHIVE):
            try:
                walker.check(schema)
            except MissingRule as exc:
                missing.append(str(exc))
    assert not missing, "\n".join(missing)


def test_every_walker_knows_by_version(made_up_version):
    _walker_modules()
    schema = widening_schema(made_up_version)
    assert ByVersion in reachable(schema)
    for walker in WALKERS:
        walker.check(schema)  # raises naming the walker and the block


def test_a_missing_rule_names_the_block_and_the_walker():
    class Partial(Walker, register=False):
        name = "partial"

    Partial.rules.update({cls: (lambda w, con: None) for cls in BLOCKS if cls is not Float32})
    with pytest.raises(MissingRule, match=r"the partial walker \(Partial\) has no rule for the block Float32"):
        Partial.check(SOD)
    with pytest.raises(MissingRule, match="no rule for the block Float32"):
        Partial().visit(Float32())
    assert Partial().visit(Int16ul) is None


def test_a_construct_outside_the_vocabulary_is_named():
    from construct import Pass

    with pytest.raises(UnknownBlock, match="Pass.*not a building block"):
        reachable(Struct("a" / Int16ul, "b" / Pass))
    with pytest.raises(UnknownBlock, match="Pass"):
        block_of(Pass)


def test_identifier_facts_are_read_from_the_block():
    from sodschema.derived.docs import layout, size_text
    from sodschema.derived.ksy import ksy_spec
    from sodschema.format.blocks import Identifier

    ident = Identifier(Int32ul)
    assert ident.max_length == 0xFFFFFFFF and ident.encoding == "latin-1"
    assert size_text(ident) == "4 + length"
    assert ident.build("ab") == b"\x02\x00\x00\x00ab"
    plain = Identifier()
    assert plain.max_length == 0xFFFF and size_text(plain) == "2 + length"
    assert ksy_spec()["types"]["identifier"]["seq"][0] == {"id": "length", "type": "u2"}
    assert layout()  # the schema's records


# --------------------------------------------------------------------------------------------
# expressions and fields


def test_expressions_translate_to_words_kaitai_and_python():
    from sodschema.format.model import NodeType
    from sodschema.format.walk import Code, Scope, expr_python

    enum_of = {"node_type": NodeType}.get
    expr = this.node_type == int(NodeType.MESH)
    assert path_of(this._.vertex_count) == ("_", "vertex_count")
    assert path_of(3) is None
    assert expr_words(expr, enum_of) == "node_type == 1 (MESH)"
    assert expr_kaitai(expr, enum_of, version_bits="_root.v") == "node_type == node_type::mesh"
    assert expr_kaitai(this._.count, version_bits="_root.v") == "_parent.count"
    assert expr_kaitai(since("1.93"), version_bits="_root.v") == f"_root.v >= 0x{version_named('1.93').bits:08x}"
    code = expr_python(expr, Scope(node_type=Code("t")))
    assert isinstance(code, Code) and code.src == "(t == 1)"
    assert expr_python(since("1.9"), Scope(_root={"version": "1.8"})) is False
    assert expr_words(since("1.9")) == "version 1.9 and later"


def test_a_field_view_has_name_versions_hint_description_and_what_it_counts():
    fields = {f.name: f for f in fields_of(SOD)}
    count = fields["animation_reference_count"]
    assert count.counts == "animation_references" and count.derived and not count.public
    assert count.versions is not None and count.versions.supported()[0] == "1.6"
    assert count.doc.startswith("number of animation references")
    nodes = fields["nodes"]
    assert nodes.hint.size == "nodes" and nodes.public and nodes.versions is None
    assert [f.name for f in fields_of(SOD) if f.public] == list(SOD.fields)
    assert SUPPORTED  # the table the version sets are drawn from


# --------------------------------------------------------------------------------------------
# a new building block is its class and its entry in BLOCKS


class Noted(Subconstruct):
    """A new wrapper that passes its value through: a field with a note for readers."""

    passes_through = True
    parts = ("subcon",)

    def __init__(self, subcon, note: str) -> None:
        super().__init__(subcon)
        self.note = note

    def _parse(self, stream, context, path):
        return self.subcon._parsereport(stream, context, path)

    def _build(self, obj, stream, context, path):
        return self.subcon._build(obj, stream, context, path)

    def _sizeof(self, context, path):
        return self.subcon._sizeof(context, path)

    def sizeof_value(self, obj, context, path, size_of):
        return size_of(self.subcon, obj, context, path)


class Tag(Construct):
    """A new leaf of text: ASCII in a fixed number of bytes, NUL-padded; not compiled by the
    fast path, the same in every version."""

    leaf = True
    same_in_every_version = True
    fast = False
    holds = TEXT

    def __init__(self, length: int) -> None:
        super().__init__()
        self.length = length
        self.encoding = "ascii"

    def _encode(self, obj, path) -> bytes:
        data = obj.encode(self.encoding) if isinstance(obj, str) else None
        if data is None or len(data) > self.length or b"\0" in data:
            raise FieldError(f"a tag is at most {self.length} ASCII characters, not {obj!r}", path=path)
        return data + bytes(self.length - len(data))

    def _parse(self, stream, context, path):
        return stream_read(stream, self.length, path).rstrip(b"\0").decode(self.encoding)

    def _build(self, obj, stream, context, path):
        stream_write(stream, self._encode(obj, path), self.length, path)
        return obj

    def _sizeof(self, context, path):
        return self.length

    def sizeof_value(self, obj, context, path, size_of):
        return len(self._encode(obj, path))


@dataclasses.dataclass(eq=False)
class Labelled:
    """A test record that uses both new blocks."""

    magic: Any
    version: Any
    name: Any
    label: Any
    weight: Any


LABELLED = Record(Labelled, Struct(
    "magic" / Magic(MAGICS) * "the magic",
    "version" / VersionField() * "the version",
    "name" / IDENTIFIER * "a name",
    "label" / Noted(Tag(8), "the label a reader sees") * "a label",
    "weight" / Float32() * "a weight",
))
LABEL_BYTES = b"Storm3D_SW" + struct.pack("<I", version_named("1.8").bits) + b"\x01\x00a" + b"hull\0\0\0\0" + b"\0\0\0?"


@pytest.fixture
def planted(monkeypatch):
    """The two new blocks in the vocabulary: one entry of BLOCKS each, and nothing else."""
    monkeypatch.setitem(BLOCKS, Noted, declared(Noted, "Noted", "a field with a note for readers"))
    monkeypatch.setitem(BLOCKS, Tag, declared(Tag, "Tag", "ASCII text in a fixed number of bytes"))
    _walker_modules()


def test_a_new_block_of_each_kind_is_walked_by_every_walker_from_its_declaration(planted):
    from hypothesis import HealthCheck, given, settings

    from sodschema.derived.docs import markdown
    from sodschema.derived.hexview import explain
    from sodschema.derived.jsonform import from_json, to_json
    from sodschema.derived.ksy import ksy_spec
    from sodschema.derived.strategies import from_schema

    assert {Noted, Tag} <= set(reachable(LABELLED))
    for walker in WALKERS:  # no walker names either block, and every walker has a rule for both
        assert Noted not in walker.rules and Tag not in walker.rules
        walker.check(LABELLED)
    value = Labelled(magic="Storm3D_SW", version="1.8", name="a", label="hull", weight=np.float32(0.5))
    # parse, build and the size walk (the size comes from the blocks)
    assert codec.build_with(LABELLED, value) == LABEL_BYTES
    assert codec.sizeof_with(LABELLED, value) == len(LABEL_BYTES)
    assert codec.parse_with(LABELLED, LABEL_BYTES).label == "hull"
    # the fast path declines the leaf it does not compile: the generated code refuses, no error
    fast = fastpath.FastCodec(LABELLED, "1.8")
    with pytest.raises(fastpath.Declined):
        fast.parse(LABEL_BYTES)
    # the JSON form, both ways
    doc = to_json(value, schema=LABELLED)
    assert doc["label"] == "hull" and from_json(doc, schema=LABELLED).label == "hull"
    with pytest.raises(SodError, match=r"expected a string.*\$\.label"):
        from_json({**doc, "label": 7}, schema=LABELLED)
    # explain: one span for the leaf, looked at through the wrapper
    span = next(s for s in explain(LABEL_BYTES, schema=LABELLED).spans if s.path == "label")
    assert (span.start, span.end, span.value) == (17, 25, "hull")
    # the docs and the Kaitai export
    row = next(line for line in markdown(None, None, schema=LABELLED).splitlines() if "`label`" in line)
    assert "CHAR[8]" in row and "| 8 |" in row
    entry = next(e for e in ksy_spec(schema=LABELLED)["seq"] if e["id"] == "label")
    assert entry["type"] == "strz" and entry["encoding"] == "ASCII"
    # resolve keeps both (nothing versioned inside), version conversion copies the value
    assert resolve(LABELLED, "1.8") is LABELLED
    conversion = next(w for w in WALKERS if w.name == "version conversion")
    con, rule = conversion.rule_for(LABELLED.subcon.subcons[3])
    assert isinstance(con, Tag) and rule(None, con, "hull", {}, {}, "label") == "hull"
    # the strategies draw labels that build and parse back
    drawn: list = []

    @settings(max_examples=20, database=None, deadline=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(from_schema(LABELLED, version="1.8"))
    def collect(labelled):
        drawn.append(labelled)

    collect()
    assert drawn and all(codec.parse_with(LABELLED, codec.build_with(LABELLED, d)).label == d.label for d in drawn)


def test_a_version_copy_rebuilds_a_new_wrapper_around_what_changes(planted, made_up_version):
    schema = Record(Name, Struct("text" / IDENTIFIER,
                                 "weight" / Noted(ByVersion(Int16ul, (since(made_up_version), Int32ul)), "w")))
    old, new = resolve(schema, "1.93"), resolve(schema, made_up_version)
    inner = {f.name: f.declared for f in fields_of(old)}["weight"]
    assert isinstance(inner.subcon, Noted) and inner.subcon.subcon is Int16ul and inner.subcon.note == "w"
    assert {f.name: f.declared for f in fields_of(new)}["weight"].subcon.subcon is Int32ul
    assert schema.subcon.subcons[1].subcon.subcon.__class__ is ByVersion  # the schema is not changed


# --------------------------------------------------------------------------------------------
# a new leaf of any kind of value is its class and its entry in BLOCKS


class Int16be(Construct):
    """A new leaf of an integer: signed, 16 bits, big-endian."""

    leaf = True
    same_in_every_version = True
    fast = False
    holds = Integer

    def value_kind(self) -> Integer:
        return Integer(2, signed=True, order="big")

    def _parse(self, stream, context, path):
        return int.from_bytes(stream_read(stream, 2, path), "big", signed=True)

    def _build(self, obj, stream, context, path):
        stream_write(stream, self._encode(obj, path), 2, path)
        return obj

    def _encode(self, obj, path) -> bytes:
        try:
            return int(obj).to_bytes(2, "big", signed=True)
        except (OverflowError, TypeError, ValueError):
            raise FieldError(f"{obj!r} is no INT16", path=path) from None

    def _sizeof(self, context, path):
        return 2

    def sizeof_value(self, obj, context, path, size_of):
        return len(self._encode(obj, path))


class Float64(Construct):
    """A new leaf of a float: 8 bytes, little-endian, kept bit for bit as ``numpy.float64``."""

    leaf = True
    same_in_every_version = True
    fast = False
    holds = Float

    def value_kind(self) -> Float:
        return Float(8)

    def _parse(self, stream, context, path):
        return np.frombuffer(stream_read(stream, 8, path), dtype="<f8")[0]

    def _build(self, obj, stream, context, path):
        stream_write(stream, np.float64(obj).tobytes(), 8, path)
        return obj

    def _sizeof(self, context, path):
        return 8

    def sizeof_value(self, obj, context, path, size_of):
        return 8


class Blob(Construct):
    """A new leaf of raw bytes: a fixed number of them."""

    leaf = True
    same_in_every_version = True
    fast = False
    holds = Raw

    def __init__(self, length: int) -> None:
        super().__init__()
        self.length = length

    def value_kind(self) -> Raw:
        return Raw(self.length)

    def _parse(self, stream, context, path):
        return stream_read(stream, self.length, path)

    def _build(self, obj, stream, context, path):
        stream_write(stream, self._check(obj, path), self.length, path)
        return obj

    def _check(self, obj, path) -> bytes:
        if not isinstance(obj, bytes) or len(obj) != self.length:
            raise FieldError(f"expected {self.length} bytes, got {obj!r}", path=path)
        return obj

    def _sizeof(self, context, path):
        return self.length

    def sizeof_value(self, obj, context, path, size_of):
        return len(self._check(obj, path))


@dataclasses.dataclass(eq=False)
class Probe:
    """A test record that uses the three new leaves."""

    magic: Any
    version: Any
    name: Any
    depth: Any
    mass: Any
    seal: Any


PROBE = Record(Probe, Struct(
    "magic" / Magic(MAGICS) * "the magic",
    "version" / VersionField() * "the version",
    "name" / IDENTIFIER * "a name",
    "depth" / Int16be() * "a depth",
    "mass" / Float64() * "a mass",
    "seal" / Blob(4) * "a seal",
))
PROBE_BYTES = (b"Storm3D_SW" + struct.pack("<I", version_named("1.8").bits) + b"\x01\x00a" + struct.pack(">h", -300)
               + struct.pack("<d", 0.1) + b"\x01\x02\x03\x04")
NEW_LEAVES = (Int16be, Float64, Blob)


@pytest.fixture
def planted_leaves(monkeypatch):
    """The three new leaves in the vocabulary: one entry of BLOCKS each (a patched copy of
    the table, put back after the test), and nothing else."""
    monkeypatch.setitem(BLOCKS, Int16be, declared(Int16be, "Int16be", "a signed big-endian 16-bit integer"))
    monkeypatch.setitem(BLOCKS, Float64, declared(Float64, "Float64", "an 8-byte float"))
    monkeypatch.setitem(BLOCKS, Blob, declared(Blob, "Blob", "a fixed number of raw bytes"))
    _walker_modules()


def test_a_new_leaf_of_each_value_kind_is_walked_by_every_walker_from_its_declaration(planted_leaves):
    from sodschema.derived.docs import fixed_size, markdown, size_text, type_text
    from sodschema.derived.hexview import explain
    from sodschema.derived.jsonform import from_json, to_json
    from sodschema.derived.ksy import ksy_spec
    from sodschema.derived.strategies import from_schema

    assert set(NEW_LEAVES) <= set(reachable(PROBE))
    for walker in WALKERS:  # no walker names a new leaf, and every walker has a rule for each
        assert not set(NEW_LEAVES) & set(walker.rules)
        walker.check(PROBE)
    value = Probe(magic="Storm3D_SW", version="1.8", name="a", depth=-300, mass=np.float64(0.1), seal=b"\x01\x02\x03\x04")
    # parse, build and the size walk
    assert codec.build_with(PROBE, value) == PROBE_BYTES
    assert codec.sizeof_with(PROBE, value) == len(PROBE_BYTES)
    back = codec.parse_with(PROBE, PROBE_BYTES)
    assert (back.depth, back.mass, back.seal) == (-300, 0.1, b"\x01\x02\x03\x04")
    # the JSON form, both ways: the integer's range and the float's bits from the kinds
    doc = to_json(value, schema=PROBE)
    assert (doc["depth"], doc["mass"], doc["seal"]) == (-300, 0.1, "01020304")
    again = from_json(doc, schema=PROBE)
    assert (again.depth, again.mass, again.seal) == (value.depth, value.mass, value.seal)
    nan = np.uint64(0x7FF0000000000001).view(np.float64)  # a signalling NaN: kept to the bit
    tagged = to_json(dataclasses.replace(value, mass=nan), schema=PROBE)["mass"]
    assert tagged == {"f64": "7ff0000000000001"}
    assert from_json({**doc, "mass": tagged}, schema=PROBE).mass.tobytes() == nan.tobytes()
    with pytest.raises(SodError, match=r"-32768 to 32767.*\$\.depth"):
        from_json({**doc, "depth": 40000}, schema=PROBE)
    with pytest.raises(SodError, match=r"8 hex digits \(4 bytes\).*\$\.seal"):
        from_json({**doc, "seal": "01"}, schema=PROBE)
    # explain: one span per leaf
    spans = {s.path: (s.start, s.end) for s in explain(PROBE_BYTES, schema=PROBE).spans}
    assert spans["depth"] == (17, 19) and spans["mass"] == (19, 27) and spans["seal"] == (27, 31)
    # the docs: each type in the format's words, with its size
    fields = {f.name: f.declared for f in fields_of(PROBE)}
    assert [type_text(fields[n]) for n in ("depth", "mass", "seal")] == ["INT16 (big-endian)", "DOUBLE", "UINT8[4]"]
    assert [fixed_size(fields[n]) for n in ("depth", "mass", "seal")] == [2, 8, 4]
    assert [size_text(fields[n]) for n in ("depth", "mass", "seal")] == ["2", "8", "4"]
    rows = [line for line in markdown(None, None, schema=PROBE).splitlines() if "`mass`" in line]
    assert rows and "DOUBLE" in rows[0] and "| 8 |" in rows[0]
    # the Kaitai export names each type
    seq = {e["id"]: e for e in ksy_spec(schema=PROBE)["seq"]}
    assert seq["depth"]["type"] == "s2be" and seq["mass"]["type"] == "f8" and seq["seal"]["size"] == 4
    # resolve keeps the leaves; version conversion copies them (the same in every version)
    assert resolve(PROBE, "1.8") is PROBE
    conversion = next(w for w in WALKERS if w.name == "version conversion")
    con, rule = conversion.rule_for(PROBE.subcon.subcons[3])
    assert isinstance(con, Int16be) and rule(None, con, -300, {}, {}, "depth") == -300
    # the fast path declines the leaves it does not compile
    with pytest.raises(fastpath.Declined):
        fastpath.FastCodec(PROBE, "1.8").parse(PROBE_BYTES)
    # the strategies draw values of each kind that build and parse back, at both levels
    for plausible in (True, False):
        drawn = _examples(from_schema(PROBE, version="1.8", plausible=plausible))
        assert drawn
        for d in drawn:
            got = codec.parse_with(PROBE, codec.build_with(PROBE, d))
            assert (got.depth, got.mass.tobytes(), got.seal) == (d.depth, np.float64(d.mass).tobytes(), d.seal)
            assert -32768 <= d.depth <= 32767 and len(d.seal) == 4


def _examples(strategy) -> list:
    """Examples of ``strategy``, the same on every run."""
    from hypothesis import HealthCheck, given, settings

    drawn: list = []

    @settings(max_examples=30, database=None, deadline=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(strategy)
    def collect(value):
        drawn.append(value)

    collect()
    return drawn


def test_a_walker_without_a_rule_for_a_kind_of_value_misses_every_leaf_of_it(planted_leaves):
    from sodschema.derived.jsonform import _FromJson

    class NoFloats(_FromJson, register=False):
        name = "partial JSON decode"

    del NoFloats.values[Float]
    with pytest.raises(MissingRule, match=r"no rule for the block Float64"):
        NoFloats.check(PROBE)
    with pytest.raises(MissingRule, match=r"no rule for the block Float32"):
        NoFloats.check(SOD)
    NoFloats.values[Float] = _FromJson.values[Float]
    NoFloats.check(PROBE)
