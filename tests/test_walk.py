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
