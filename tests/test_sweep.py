"""Systematic corruption of every corpus file: truncations by field, and single-byte changes.

Why cuts by field are enough. The codec reads a file front to back, and a parse of
``data[:k]`` reads exactly what the parse of ``data`` reads until it asks for byte ``k``. So
the outcome of cutting at ``k`` depends only on the field that holds byte ``k`` and on how much
of that field is left: nothing of it (cut at its first byte), part of its first unit (its
second byte: half of a count, of an identifier's length), or all but its last byte. Those
three cuts of every field are the equivalence classes of every cut; ``explain`` gives the
fields, tiling the file. A bulk array (vertices, faces, keys ...) is one read, checked against
the bytes left before anything is allocated, so its items are one field here.

Bounded for CI. Each cut re-parses the file up to the cut (twice: the codec re-reads a
failing file to locate the error), so cutting every field of a file costs its field count
squared, and the largest files have thousands of fields: every field of every file took
several minutes of CPU. So, deterministic sampling, said plainly: every field of every file
up to ``ALL_FIELDS_UP_TO`` bytes; in larger files the first occurrence of every *kind* of field
(the path without indices, e.g. ``nodes[].mesh.vertex_count``), which reaches every code path
a cut can take, plus ``SPREAD_FIELDS`` fields spread evenly (the last field included). The
byte changes take, in every file, the first occurrence of every kind of count and enum field
(low and high byte of a count) and ``SPREAD_BYTES`` more of them spread over the file, plus
``SPREAD_BYTES`` offsets spread over the whole file; each byte is set to 0x00, 0xFF and its
value + 1. Measured over the 200 supported corpus files: 22,479 cuts and 21,069 changed files,
about 75 s of CPU in total (``pytest tests/test_sweep.py``).
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import pytest
from construct import Rebuild, Renamed

import sodschema
from conftest import corpus_files, need
from sodschema import SodError
from sodschema.derived.hexview import explain
from sodschema.format.hints import Hinted
from sodschema.format.blocks import Guard, IntEnumField
from sodschema.format.schema import SOD

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from fuzz.oracle import check_error  # noqa: E402  (the fuzzer's own rule for a located error)

pytestmark = pytest.mark.slow  # every corpus file, field by field: .ci/run runs it, the README's command does not

ALL_FIELDS_UP_TO = 2_500
"""Files up to this size are cut at every field."""
SPREAD_FIELDS = 12
"""Fields cut in a larger file besides the first of each kind."""
SPREAD_BYTES = 8
"""Count or enum fields changed in a file besides the first of each kind, and as many other
offsets spread over the file."""

_ITEM = re.compile(r"\[\d+\]$")
_INDEX = re.compile(r"\[\d+\]")


# --------------------------------------------------------------------------------------------
# what the schema says about fields


def _unwrap(con):
    while isinstance(con, (Renamed, Hinted, Guard)):
        con = con.subcon
    return con


@lru_cache(maxsize=None)
def field_kinds() -> dict[str, type]:
    """Field name -> the construct class that reads it, for every named field of the schema."""
    kinds: dict[str, type] = {}
    seen: set[int] = set()
    stack = [SOD]
    while stack:
        con = stack.pop()
        if id(con) in seen:
            continue
        seen.add(id(con))
        if isinstance(con, Renamed) and con.name:
            leaf = _unwrap(con)
            kinds.setdefault(con.name, type(leaf))
        for attr in ("subcon", "subcons", "cases", "default"):
            child = getattr(con, attr, None)
            if isinstance(child, dict):
                stack.extend(child.values())
            elif isinstance(child, (list, tuple)):
                stack.extend(child)
            elif child is not None and hasattr(child, "_parse"):
                stack.append(child)
    return kinds


def _name_of(path: str) -> str:
    return _INDEX.sub("", path.rsplit(".", 1)[-1])


def is_count(path: str) -> bool:
    """A count field: rebuilt from the length of what it counts."""
    kind = field_kinds().get(_name_of(path))
    return kind is not None and issubclass(kind, Rebuild)


def is_enum(path: str) -> bool:
    kind = field_kinds().get(_name_of(path))
    return kind is not None and issubclass(kind, IntEnumField)


def test_schema_has_counts_and_enums():
    """The walk finds what the sweep relies on (so an empty selection cannot pass silently)."""
    counts = {n for n, k in field_kinds().items() if issubclass(k, Rebuild)}
    enums = {n for n, k in field_kinds().items() if issubclass(k, IntEnumField)}
    assert {"node_count", "vertex_count", "face_count", "texture_count", "key_count"} <= counts
    assert {"node_type", "cull_type", "channel_type", "lighting_model"} <= enums


# --------------------------------------------------------------------------------------------
# fields of a file


@dataclass(frozen=True)
class Field:
    start: int
    end: int
    path: str

    @property
    def kind(self) -> str:
        return _INDEX.sub("[]", self.path)


def fields(data: bytes) -> list[Field]:
    """The fields of a good file in byte order; a bulk array's items merged into one field."""
    found: list[Field] = []
    explained = explain(data)
    assert explained.error is None, explained.error
    for span in explained.spans:
        array = _ITEM.sub("", span.path) if _ITEM.search(span.path) else None
        if array is not None and found and found[-1].path == array and found[-1].end == span.start:
            found[-1] = Field(found[-1].start, span.end, array)
        else:
            found.append(Field(span.start, span.end, array or span.path))
    assert found[0].start == 0 and found[-1].end == len(data)
    assert all(a.end == b.start for a, b in zip(found, found[1:])), "fields do not tile the file"
    return found


def _first_of_each_kind(items: list[Field]) -> set[int]:
    first: dict[str, int] = {}
    for i, f in enumerate(items):
        first.setdefault(f.kind, i)
    return set(first.values())


def _spread(n: int, count: int) -> set[int]:
    if n <= count:
        return set(range(n))
    return {round(i * (n - 1) / (count - 1)) for i in range(count)}


def fields_to_cut(data: bytes) -> list[Field]:
    """Every field of a small file; the sample described in the module docstring otherwise."""
    items = fields(data)
    if len(data) <= ALL_FIELDS_UP_TO:
        return items
    chosen = _first_of_each_kind(items) | _spread(len(items), SPREAD_FIELDS)
    return [items[i] for i in sorted(chosen)]


def cuts(field: Field) -> list[int]:
    """The cut offsets standing for every cut inside ``field``: its first, second and last byte."""
    return sorted({field.start, min(field.start + 1, field.end - 1), field.end - 1})


def _located(exc: SodError, size: int) -> None:
    assert isinstance(exc.offset, int) and 0 <= exc.offset <= size, f"offset outside 0..{size}: {exc}"
    assert exc.reason


# --------------------------------------------------------------------------------------------
# the sweeps


@pytest.mark.parametrize("corpus_file", corpus_files())
def test_truncation_by_field(corpus_file):
    data = need(corpus_file).read()
    checked = 0
    for field in fields_to_cut(data):
        for k in cuts(field):
            cut = data[:k]
            try:
                sod = sodschema.parse(cut)
            except SodError as exc:
                _located(exc, len(cut))
                assert exc.offset >= field.start, f"cut at {k} in {field}: error before the field: {exc}"
                assert exc.path == field.path, f"cut at {k} in {field}: the error names another field: {exc}"
            else:  # the shorter bytes happen to be a whole file
                assert sodschema.build(sod) == cut
            checked += 1
    assert checked >= 3


def byte_offsets(data: bytes) -> list[int]:
    """The offsets changed in a file: counts (low and high byte), enums, and a spread."""
    counts_enums = [f for f in fields(data) if is_count(f.path) or is_enum(f.path)]
    offsets: set[int] = set()
    for i in _first_of_each_kind(counts_enums) | _spread(len(counts_enums), SPREAD_BYTES):
        f = counts_enums[i]
        offsets.add(f.start)
        if is_count(f.path):
            offsets.add(f.end - 1)
    offsets |= {round(i * (len(data) - 1) / (SPREAD_BYTES - 1)) for i in range(SPREAD_BYTES)}
    return sorted(offsets)


@pytest.mark.parametrize("corpus_file", corpus_files())
def test_single_byte_changes(corpus_file):
    data = need(corpus_file).read()
    offsets = byte_offsets(data)
    assert any(is_count(f.path) for f in fields(data))
    for at in offsets:
        for value in {0x00, 0xFF, (data[at] + 1) & 0xFF} - {data[at]}:
            changed = bytearray(data)
            changed[at] = value
            changed = bytes(changed)
            try:
                sod = sodschema.parse(changed)
            except SodError as exc:
                check_error(exc, len(changed))
            else:
                assert sodschema.build(sod) == changed, f"byte {at} = {value}: does not build back"
