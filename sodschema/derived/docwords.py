"""The format documentation's words for what the schema says: a field's type (``UINT16``,
``VECTOR3 × vertex_count``), its size (a number, or the expression it depends on), when it
exists, and its offsets; one rule per kind of value a leaf holds and per block that needs its
own. Also the Markdown pieces every page shares (tables, docstrings as plain lines)."""

from __future__ import annotations

import inspect
import re
from typing import Any

from construct import Construct, Struct, Switch

from ..format import kinds
from ..format import versions as version_table
from ..format.versions import REFERENCE_VERSION, VersionSet
from ..format.valuekinds import Float, Integer, Raw, Text
from ..format.walk import Walker, block_of, expr_words, fields_of, resolve, value_of
from .doclayout import Field, RecordType, upper_words

__all__ = ["expr_text", "condition_text", "per_version", "type_text", "fixed_size", "size_text", "sum_text",
           "directory_text", "field_versions", "reference_offsets", "type_in", "anchor_of", "link_to", "cell", "table", "plain",
           "first_sentence"]


def expr_text(expr: Any, record: RecordType | None = None) -> str:
    """A construct expression in plain words: ``this.vertex_count`` -> ``vertex_count``; a
    field of the outermost record (``this._root.name_length``) by its name."""
    return re.sub(r"\b_root\.", "", expr_words(expr, record.enum_of if record is not None else None))


def condition_text(f: Field) -> str:
    """When the field exists: ``1.9 and later``, ``node_type == 1 (MESH)``, or empty."""
    parts = []
    if f.versions is not None:
        parts.append(f.versions.describe())
    parts += [expr_text(c, f.record) for c in f.other_conditions]
    return "; ".join(parts)


def per_version(con: kinds.ByVersion, text: Any) -> str:
    """A ``ByVersion``'s alternatives, each with its versions: ``UINT16 in 1.4 to 1.93; UINT32 in 1.94``."""
    return "; ".join(f"{text(alt)} in {versions.describe()}" for versions, alt in con.by_versions())


class _TypeText(Walker):
    """The type of a field in the format's words: a rule per block, ``rule(con, record, link)``."""

    name = "docs type"
    through = Walker.through | {kinds.Guard, kinds.Count, kinds.Placed}  # a field's type, whatever its condition



def _text_type(con, record, link) -> str:
    """A leaf of text: ``CHAR[n]`` where it takes a fixed number of bytes, else its block's name."""
    length = value_of(con).length
    return block_of(con).name.upper() if length is None else f"CHAR[{expr_text(length, record)}]"


def _raw_type(con, record, link) -> str:
    length = value_of(con).length
    return "UINT8[...] to the end of the file" if length is None else f"UINT8[{expr_text(length, record)}]"


def type_text(con: Construct, record: RecordType | None = None, *, link=lambda name: name) -> str:
    """The field's type in the format's words: ``UINT16``, ``VECTOR3 × vertex_count`` ..."""
    con, rule = _TypeText.rule_for(con)
    return rule(con, record, link)


def _switch_type(con: Switch, record, link) -> str:
    key = expr_text(con.keyfunc, record)
    enum_type = record.enum_of(key) if record is not None else None
    cases = []
    for value, case in con.cases.items():
        label = f"{key} == {value}" + (f" ({enum_type(value).name})" if enum_type else "")
        cases.append(f"{type_text(case, record, link=link)} if {label}")
    if isinstance(con.default, kinds.Unknown):
        cases.append("other values: not defined")
    return "; ".join(cases)


def _bulk_type(con: kinds.BulkArray, record, link) -> str:
    if con.count is None:
        return con.spec.name
    return f"{con.spec.name} × {expr_text(con.count, record)}"


_TypeText.rules.update({
    kinds.ByVersion: lambda con, record, link: per_version(con, lambda alt: type_text(alt, record, link=link)),
    kinds.VersionField: lambda con, record, link: "FLOAT",
    kinds.Magic: lambda con, record, link: f"CHAR[{con.length}]",
    kinds.IntEnumField: lambda con, record, link: f"{type_text(con.subcon)} ({link(con.enum_type.__name__)})",
    kinds.BulkArray: _bulk_type,
    kinds.Record: lambda con, record, link: link(upper_words(con.cls.__name__)),
    kinds.Items: lambda con, record, link: f"{type_text(con.subcon, record, link=link)} × {expr_text(con.count, record)}",
    Switch: _switch_type,
    kinds.Unknown: lambda con, record, link: "undefined",
    Struct: lambda con, record, link: "a struct",
    kinds.Ciphered: lambda con, record, link: f"{type_text(con.subcon, record, link=link)}, ciphered with "
                                        f"{expr_text(con.key, record)}",
    kinds.At: lambda con, record, link: f"{type_text(con.subcon, record, link=link)} at offset {expr_text(con.offset, record)}",
    kinds.Directory: lambda con, record, link: (f"{type_text(con.item, record, link=link)} × {expr_text(con.count, record)}"
                                          f", in blocks from offset {expr_text(con.first, record)}"),
})

_TypeText.values.update({  # one rule per kind of value a leaf holds
    Integer: lambda con, record, link: value_of(con).name,
    Float: lambda con, record, link: value_of(con).name,
    Raw: _raw_type,
    Text: _text_type,
})


class _FixedSize(Walker):
    """The size of a block when it does not depend on the data: ``rule(con, version)``."""

    name = "docs size"
    through = Walker.through | {kinds.Count, kinds.Ciphered, kinds.Placed}  # a cipher keeps the size



def _length_size(con, version: str | None) -> int | None:
    length = value_of(con).length  # raw bytes or text: its length where it is a number
    return length if isinstance(length, int) else None


def fixed_size(con: Construct, version: str | None = None) -> int | None:
    """The size in bytes when it does not depend on the data; version guards decided by ``version``.

    ``None`` for a variable size, and for a guard that is not a version condition.
    """
    con, rule = _FixedSize.rule_for(con)
    return rule(con, version)


def _guard_size(con: kinds.Guard, version: str | None) -> int | None:
    if isinstance(con.condition, VersionSet) and version is not None:
        return fixed_size(con.subcon, version) if version in con.condition.names else 0
    return None


def _by_version_size(con: kinds.ByVersion, version: str | None) -> int | None:
    if version is not None:
        return fixed_size(con.choice(version), version)
    sizes = {fixed_size(alt) for alt in con.alternatives()}
    return sizes.pop() if len(sizes) == 1 else None


def _struct_size(con: Struct, version: str | None) -> int | None:
    total = 0
    for sc in con.subcons:
        size = fixed_size(sc, version)
        if size is None:
            return None
        total += size
    return total


def _items_size(con: kinds.Items, version: str | None) -> int | None:
    item = fixed_size(con.subcon, version)
    return item * con.count if item is not None and isinstance(con.count, int) else None


def _bulk_size(con: kinds.BulkArray, version: str | None) -> int | None:
    if con.count is None:
        return con.spec.item_size
    return con.spec.item_size * con.count if isinstance(con.count, int) else None


def _sub_size(con, version: str | None) -> int | None:
    return fixed_size(con.subcon, version)


def _varies(con, version: str | None) -> None:
    return None


_FixedSize.rules.update({
    kinds.Guard: _guard_size,
    kinds.ByVersion: _by_version_size,
    kinds.IntEnumField: _sub_size,
    kinds.Record: _sub_size,
    Struct: _struct_size,
    kinds.Items: _items_size,
    kinds.BulkArray: _bulk_size,
    kinds.VersionField: lambda con, version: 4,
    kinds.Magic: lambda con, version: con.length,
    Switch: _varies,
    kinds.Unknown: _varies,
    kinds.At: lambda con, version: 0,  # none where it is declared
    kinds.Directory: _varies,
})

_FixedSize.values.update({  # one rule per kind of value a leaf holds
    Integer: lambda con, version: value_of(con).size,
    Float: lambda con, version: value_of(con).size,
    Raw: _length_size,
    Text: _length_size,
})


class _SizeText(Walker):
    """The size of a field in words: ``rule(con, record)``; a fixed size as its number."""

    name = "docs size text"
    through = Walker.through | {kinds.Guard, kinds.Count, kinds.Ciphered, kinds.Placed}  # a field's size where it is present



def _text_size_text(con, record) -> str:
    kind = value_of(con)  # a leaf of text: its length, a number or an expression, or its prefix's
    if kind.length is None:
        return "varies" if kind.prefix is None else f"{kind.prefix.size} + length"
    return expr_text(kind.length, record)


def size_text(con: Construct, record: RecordType | None = None) -> str:
    """The size: a number of bytes, or the expression it depends on (``12 × vertex_count``)."""
    con, rule = _SizeText.rule_for(con)
    return rule(con, record)


def _fixed_text(con, record) -> str:
    size = fixed_size(con)
    return str(size) if size is not None else "varies"


def _items_text(con: kinds.Items, record) -> str:
    item = fixed_size(con.subcon)
    count = expr_text(con.count, record)
    return f"{item} × {count}" if item is not None else f"sum of {count} records"


def _bulk_text(con: kinds.BulkArray, record) -> str:
    if con.count is None:
        return _fixed_text(con, record)
    return f"{con.spec.item_size} × {expr_text(con.count, record)}"


def _raw_text(con, record) -> str:
    length = value_of(con).length
    if length is None:
        return "the rest of the file"
    return str(length) if isinstance(length, int) else expr_text(length, record)


def sum_text(con: Construct, record: RecordType | None = None) -> str:
    """The size of a record as a sum: its fixed fields added up, the others in words
    (``_root.name_length + 20``)."""
    con = con.subcon if isinstance(con, kinds.Record) else con
    fixed, words = 0, []
    for f in fields_of(con):
        size = fixed_size(f.con)
        if size is None:
            words.append(size_text(f.con, record))
        else:
            fixed += size
    return " + ".join([*words, str(fixed)] if fixed or not words else words)


def directory_text(con: kinds.Directory, record) -> str:
    slot_text = f"({sum_text(con.item, record)})"
    return (f"blocks of {fixed_size(con.link)} + {slot_text} × {expr_text(con.per_block, record)} bytes, "
            f"one for each {expr_text(con.per_block, record)} of the {expr_text(con.count, record)} records "
            "(at least one)")


def _by_version_text(con: kinds.ByVersion, record) -> str:
    texts = {size_text(alt, record) for alt in con.alternatives()}
    if len(texts) == 1:
        return texts.pop()
    return per_version(con, lambda alt: size_text(alt, record))


_SizeText.rules.update({
    kinds.ByVersion: _by_version_text,
    kinds.BulkArray: _bulk_text,
    kinds.Items: _items_text,
    Switch: lambda con, record: " or ".join(size_text(case, record) for case in con.cases.values()),
    kinds.At: lambda con, record: f"{size_text(con.subcon, record)}, at {expr_text(con.offset, record)}",
    kinds.Directory: directory_text,
    **{cls: _fixed_text for cls in (kinds.Record, Struct, kinds.IntEnumField, kinds.VersionField, kinds.Magic,
                                    kinds.Unknown)},
})

_SizeText.values.update({  # one rule per kind of value a leaf holds
    Integer: _fixed_text,
    Float: _fixed_text,
    Raw: _raw_text,
    Text: _text_size_text,
})


def field_versions(f: Field) -> list[str]:
    """The supported versions that have this field (node-type conditions aside)."""
    sets = f.versions
    return list(version_table.SUPPORTED) if sets is None else sets.supported()


def reference_offsets(rt: RecordType, version: str = REFERENCE_VERSION) -> dict[str, int | None]:
    """Byte offset of each field from the start of its record in ``version``, where it is fixed."""
    offsets: dict[str, int | None] = {}
    at: int | None = 0
    for f in rt.fields:
        present = version in field_versions(f)
        offsets[f.name] = at if present else None
        if at is None or not present:
            continue
        size = None if f.other_conditions else fixed_size(f.con, version)
        at = None if size is None else at + size
    return offsets


def type_in(f: Field, version: str, *, link=lambda name: name) -> str:
    """The field's type in ``version`` (a ``ByVersion`` decided)."""
    return type_text(resolve(f.con, version), f.record, link=link)


# --------------------------------------------------------------------------------------------
# Markdown pieces the pages share


def anchor_of(name: str) -> str:
    return "#" + re.sub(r"[^a-z0-9_ -]", "", name.lower()).replace(" ", "-")


def link_to(name: str) -> str:
    return f"[{name}]({anchor_of(name)})"


def cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(cell(c) for c in row) + " |" for row in rows]
    return lines


def plain(doc: str) -> str:
    """A docstring as one line of Markdown: paragraphs joined, ``code`` as `code`; the
    paragraphs of examples (``>>>``, for doctest) are left out."""
    paragraphs = re.split(r"\n\s*\n", inspect.cleandoc(doc))
    text = " ".join(" ".join(p.split()) for p in paragraphs if not p.lstrip().startswith(">>>"))
    return text.replace("``", "`")


def first_sentence(doc: str) -> str:
    """The first sentence of a docstring: what the thing is (the rest is about the Python API)."""
    text = plain(doc)
    end = text.find(". ")
    return text if end < 0 else text[: end + 1]
