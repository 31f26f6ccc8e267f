"""Kaitai Struct export: the schema as a ``.ksy`` spec (``spec/sod.ksy``).

Built from the same walk of the schema as the Markdown (:func:`sodschema.derived.docs.layout`): one
Kaitai type per record, one ``seq`` entry per field with the field's own doc, an ``if:`` for
each guard and ``repeat-expr`` for each count. Version conditions become comparisons of the
version's raw UINT32 bits (positive float32 bit patterns sort like the floats), which is exact
because ``version_bits`` is validated against the supported versions. The cases of a switch are
of one kind (all types of the spec, or one number type), boxing a number beside types (``f4`` ->
``f4_value``), so that every Kaitai target compiles the spec, C++ (``cpp_stl``) included.

The spec claims the supported versions (``sodschema.format.versions.SUPPORTED``); 1.0 and 1.2 fail
its validation, as they fail the codec.
"""

from __future__ import annotations

import enum
import json
import re
from typing import Any

from construct import Construct, Struct, Switch

from ..base.errors import SodError
from ..format import kinds
from .docs import (
    identifier_doc,
    Field,
    RecordType,
    array_specs,
    blocks_in,
    enum_member_docs,
    enumerations,
    first_sentence,
    fixed_size,
    identifier_of,
    layout,
    reference_offsets,
)
from ..format.blocks import ArraySpec, OptIn
from ..format.schema import SOD
from ..format.archive import ARCHIVE
from ..format import versions as version_table
from ..format.versions import version_named
from ..format.valuekinds import Float, Integer, Raw, Text
from ..format.walk import SchemaError, Walker, block_of, expr_kaitai, kaitai_name, path_of, unwrap, value_of

__all__ = ["KsyError", "ksy_spec", "ksy_text", "archive_ksy_spec", "archive_ksy_text", "kaitai_name",
           "version_enum_name", "VERSION_BITS", "KEY_BYTES", "TAIL", "DIRECTORY_BLOCK"]

VERSION_BITS = "version_bits"
"""The Kaitai name of the version field: its raw UINT32 bits."""

_ORDERS = {"little": "", "big": "be"}
"""The suffix of a Kaitai number type in each byte order (the spec's default is little)."""
_KAITAI_ENCODINGS = {"latin-1": "ISO-8859-1", "ascii": "ASCII"}


class KsyError(SodError):
    """A schema construct that has no Kaitai translation."""


def version_enum_name(name: str) -> str:
    """``1.91`` -> ``v1_91``: the member of the ``sod_version`` enum."""
    return "v" + name.replace(".", "_")


def kaitai_field(f: Field) -> bool:
    """Whether the spec has this field: not when only a parse option of the codec makes it exist
    (the bytes after the last section, which no real file has)."""
    return not any(isinstance(c, OptIn) for c in f.conditions)


def field_id(f: Field) -> str:
    """The Kaitai id of a field: its schema name (the version field is ``version_bits``)."""
    return VERSION_BITS if isinstance(f.con, kinds.VersionField) else f.name


def _expr(expr: Any, record: RecordType) -> str:
    try:
        return expr_kaitai(expr, record.enum_of, version_bits=f"_root.{VERSION_BITS}")
    except SchemaError as exc:
        raise KsyError(str(exc)) from None


def _member(member: enum.Enum) -> str:
    return member.name.lower()


# --------------------------------------------------------------------------------------------
# types


def _spec_type(spec: ArraySpec) -> str:
    if not spec.item_shape:
        return _dtype(spec)
    return kaitai_name(spec.name)


def _dtype(spec: ArraySpec) -> str:
    kind = {"f": "f", "u": "u", "i": "s"}[spec.dtype.kind]
    return f"{kind}{spec.dtype.itemsize}"


def _int_type(con: Construct) -> str:
    """The Kaitai type of a leaf holding an integer: ``u2``, ``s4``, ``u2be`` ..."""
    try:
        kind = value_of(con)
    except SchemaError as exc:
        raise KsyError(str(exc)) from None
    if kind.size not in (1, 2, 4, 8):
        raise KsyError(f"no Kaitai type for {kind.name}: Kaitai's integers take 1, 2, 4 or 8 bytes")
    return f"{'s' if kind.signed else 'u'}{kind.size}{_ORDERS[kind.order]}"


def _float_type(con: Construct) -> str:
    """The Kaitai type of a leaf holding a float: ``f4``, ``f8``, ``f4be``."""
    kind = value_of(con)
    if kind.size not in (4, 8):
        raise KsyError(f"no Kaitai type for {kind.name}: Kaitai's floats take 4 or 8 bytes")
    return f"f{kind.size}{_ORDERS[kind.order]}"


def _raw(con, record) -> dict[str, Any]:
    """Raw bytes of a length: ``size``; to the end of the data, none (as before: a field only
    a parse option makes exist)."""
    length = value_of(con).length
    if length is None:
        return _no_type(con, record)
    return {"size": length if isinstance(length, int) else _expr(length, record)}


class _KsyType(Walker):
    """The Kaitai keys (type, size, repeat, enum, valid ...) of a block: ``rule(con, record)``."""

    name = "Kaitai"
    through = Walker.through | {kinds.Guard, kinds.Count, kinds.Placed}  # a field's conditions, counts and offsets are read where its record is made



def _text(con, record) -> dict[str, Any]:
    """A leaf of text in a fixed number of bytes: a string padded with NULs."""
    kind = value_of(con)
    if kind.length is None:
        raise KsyError(f"no Kaitai type for {block_of(con).name}: text that stores its own length")
    return {"type": "strz", "size": _expr(kind.length, record), "encoding": _KAITAI_ENCODINGS[kind.encoding]}


def _field_type(con: Construct, record: RecordType) -> dict[str, Any]:
    """The Kaitai keys (type, size, repeat, enum, valid ...) for one field's construct."""
    try:
        con, rule = _KsyType.rule_for(con)
    except SchemaError as exc:
        raise KsyError(str(exc)) from None
    return rule(con, record)


_PRIMITIVE = re.compile(r"^(?:[us][1248]|f[48])$")
"""A Kaitai built-in number type, as the rules above write them (anything else is a user type)."""


class _Boxed(str):
    """The name of a user type holding one ``primitive`` value (``f4`` -> ``f4_value``).

    Kaitai's ``cpp_stl`` target needs the cases of a switch to be of one kind (a switch of a
    user type and a number fails with ``MatchError: AnyType``), so such a number is boxed;
    :func:`ksy_spec` defines every box that a switch names."""

    primitive: str

    def __new__(cls, primitive: str) -> _Boxed:
        boxed = super().__new__(cls, f"{primitive}_value")
        boxed.primitive = primitive
        return boxed


def _one_kind(types: dict[str, str]) -> dict[str, str]:
    """Case types that are all user types, all integers or all one float type (Kaitai finds a
    common type for these in every target): numbers boxed otherwise."""
    kinds = {("int" if t[0] in "us" else t) if _PRIMITIVE.match(t) else "type" for t in types.values()}
    if len(kinds) == 1:
        return types
    return {label: _Boxed(t) if _PRIMITIVE.match(t) else t for label, t in types.items()}


def _cases(record: RecordType, what: str, cases: list[tuple[str, Construct]]) -> dict[str, Any]:
    """One type switched over ``cases`` (label, construct) that repeat alike: the repeat once."""
    out: dict[str, str] = {}
    repeats = set()
    for label, case in cases:
        keys = _field_type(case, record)
        repeats.add((keys.pop("repeat", None), keys.pop("repeat-expr", None)))
        if set(keys) != {"type"}:
            raise KsyError(f"{what} of {record.name}: case {label} is not a plain type")
        out[label] = keys["type"]
    if len(repeats) != 1:
        raise KsyError(f"the cases of {what} in {record.name} have different counts")
    repeat, repeat_expr = repeats.pop()
    switched: dict[str, Any] = {"cases": _one_kind(out)}
    if repeat:
        switched.update({"repeat": repeat, "repeat-expr": repeat_expr})
    return switched


def _switch(con: Switch, record: RecordType) -> dict[str, Any]:
    """A switch whose cases are arrays of one count: one repeat, the element type switched."""
    key = _expr(con.keyfunc, record)
    enum_type = record.enum_of(key)
    labelled = [(f"{kaitai_name(enum_type.__name__)}::{_member(enum_type(value))}" if enum_type else str(value), case)
                for value, case in con.cases.items()]
    keys = _cases(record, "a switch", labelled)
    return {"type": {"switch-on": key, "cases": keys.pop("cases")}, **keys}


def _by_version(con: kinds.ByVersion, record: RecordType) -> dict[str, Any]:
    """A type that changes with the version: switched on the version, the default as ``_``."""
    labelled = [(f"sod_version::{version_enum_name(name)}", alt)
                for versions, alt in con.cases for name in versions.supported()]
    keys = _cases(record, "a by-version type", [*labelled, ("_", con.default)])
    return {"type": {"switch-on": "_root.version", "cases": keys.pop("cases")}, **keys}


def _bulk(con: kinds.BulkArray, record: RecordType) -> dict[str, Any]:
    keys: dict[str, Any] = {"type": _spec_type(con.spec)}
    if con.count is not None:
        keys.update({"repeat": "expr", "repeat-expr": _expr(con.count, record)})
    return keys


KEY_BYTES = "_bytes"
"""The suffix of the instance that reads a cipher's key field as bytes (``key_bytes``): Kaitai's
``xor`` process takes a key of bytes and XORs them in turn, which is the word cipher."""

TAIL = "_tail"
"""The suffix of the instance holding the last ``size % 4`` bytes of ciphered data (plain)."""

DIRECTORY_BLOCK = "directory_block"
"""The Kaitai type of one directory block; its parameter is the block's number."""


def _ciphered(con: kinds.Ciphered, record: RecordType) -> dict[str, Any]:
    """The whole words XORed with the key's bytes (Kaitai's ``xor`` process), the rest plain:
    two parts, the second under ``TAIL`` (its position is added by :func:`_at`)."""
    size = _field_type(con.subcon, record).get("size")
    key = _expr(con.key, record)
    if size is None or not key.endswith(tuple("abcdefghijklmnopqrstuvwxyz_")):
        raise KsyError(f"a cipher of {record.name} without a size or a key field")
    word = kinds.Ciphered.WORD
    whole = f"{size} - {size} % {word}"
    return {"size": whole, "process": f"xor({key}{KEY_BYTES})", TAIL: {"size": f"{size} % {word}", "whole": whole}}


def _at(con: kinds.At, record: RecordType) -> dict[str, Any]:
    """A field at an offset: an instance at ``pos`` in the file's stream."""
    offset = _expr(con.offset, record)
    keys = {"pos": offset, "io": "_root._io", **_field_type(con.subcon, record)}
    tail = keys.get(TAIL)
    if tail is not None:
        keys[TAIL] = {"pos": f"{offset} + ({tail.pop('whole')})", "io": "_root._io", **tail}
    return keys


def _directory(con: kinds.Directory, record: RecordType) -> dict[str, Any]:
    """The first block of a directory (an instance; each block an instance for the next)."""
    return {"pos": _expr(con.first, record), "type": f"{DIRECTORY_BLOCK}(0)"}


def _no_type(con, record: RecordType) -> dict[str, Any]:
    raise KsyError(f"no Kaitai translation for {type(con).__name__} in {record.name}")


_KsyType.rules.update({
    kinds.ByVersion: _by_version,
    kinds.VersionField: lambda con, record: {"type": "u4", "valid": {"any-of": [version_named(v).bits
                                                                          for v in version_table.SUPPORTED]}},
    kinds.Magic: lambda con, record: {"type": "str", "size": con.length, "encoding": "ASCII",
                                "valid": {"any-of": [json.dumps(v.decode("ascii")) for v in con.values]}},
    kinds.Identifier: lambda con, record: {"type": "identifier"},  # the spec's one user type for it
    kinds.IntEnumField: lambda con, record: {**_field_type(con.subcon, record),
                                       "enum": kaitai_name(con.enum_type.__name__)},
    kinds.BulkArray: _bulk,
    kinds.Record: lambda con, record: {"type": kaitai_name(con.cls.__name__)},
    kinds.Items: lambda con, record: {**_field_type(con.subcon, record), "repeat": "expr",
                                "repeat-expr": _expr(con.count, record)},
    Switch: _switch,
    Struct: _no_type,
    kinds.Unknown: _no_type,
    kinds.Ciphered: _ciphered,
    kinds.At: _at,
    kinds.Directory: _directory,
})

_KsyType.values.update({  # one rule per kind of value a leaf holds
    Integer: lambda con, record: {"type": _int_type(con)},
    Float: lambda con, record: {"type": _float_type(con)},
    Raw: _raw,
    Text: _text,
})


def _seq_entry(f: Field) -> dict[str, Any]:
    entry: dict[str, Any] = {"id": field_id(f)}
    entry.update(_field_type(f.con, f.record))
    if f.conditions:
        entry["if"] = " and ".join(
            f"({c})" if len(f.conditions) > 1 else c for c in (_expr(c, f.record) for c in f.conditions))
    doc = f.doc
    if isinstance(f.con, kinds.Count):
        doc += f" (the count of `{f.con.of}`)"
    if isinstance(f.con, kinds.Placed):
        doc += f" (where `{f.con.of}` is)"
    if isinstance(_switch_of(f.con), Switch) and isinstance(_switch_of(f.con).default, kinds.Unknown):
        doc += f"; other values: {_switch_of(f.con).default.what}"
    if doc:
        entry["doc"] = doc
    return entry


def _switch_of(con: Construct) -> Construct:
    return unwrap(con)[0]


def ksy_spec(*, schema: kinds.Record = SOD) -> dict[str, Any]:
    """The Kaitai spec as plain data (dicts, lists, str, int), in a stable order."""
    records = layout(schema)
    root, rest = records[0], records[1:]
    unverified = [v.name for v in version_table.VERSIONS if v.supported and not v.verified]
    verified = [v.name for v in version_table.VERSIONS if v.supported and v.verified]
    spec: dict[str, Any] = {
        "meta": {
            "id": kaitai_name(root.name),
            "title": "Storm3D Object Definition (SOD), the 3D models of Star Trek: Armada I and II",
            "file-extension": ["sod"],
            "license": "MIT",
            "endian": "le",
        },
        "doc": (
            "Generated by `sod doc --format ksy` from the sodschema schema (sodschema/schema.py); "
            "do not edit by hand. Versions " + ", ".join(version_table.SUPPORTED) + " are described; "
            + ", ".join(verified) + " are verified against real files, and "
            + ", ".join(unverified) + " have no known real file (unverified). Versions are compared "
            "by the raw bits of the version float. The file ends after the last field."
        ),
        "seq": [_seq_entry(f) for f in root.fields if kaitai_field(f)],
        "instances": {
            "version": {
                "value": VERSION_BITS,
                "enum": "sod_version",
                "doc": "the version by name",
            }
        },
        "types": {},
        "enums": {},
    }
    types = spec["types"]
    identifier = identifier_of(records)
    types["identifier"] = {
        "doc": identifier_doc(),
        "seq": [
            {"id": "length", "type": _int_type(identifier.length_field)},
            {"id": "text", "type": "str", "size": "length", "encoding": _KAITAI_ENCODINGS[identifier.encoding]},
        ],
    }
    for arr in array_specs(records):
        if not arr.item_shape:
            continue
        n = 1
        for dim in arr.item_shape:
            n *= dim
        types[kaitai_name(arr.name)] = {
            "doc": f"{arr.name}: {n} values, shape {arr.item_shape!r} with the last index fastest",
            "seq": [{"id": "values", "type": _dtype(arr), "repeat": "expr", "repeat-expr": n}],
        }
    for rt in rest:
        entry: dict[str, Any] = {}
        if rt.doc:
            entry["doc"] = first_sentence(rt.doc)
        entry["seq"] = [_seq_entry(f) for f in rt.fields if kaitai_field(f)]
        types[kaitai_name(rt.name)] = entry
    for box in sorted(_boxes(spec), key=str):
        if box in types:
            raise KsyError(f"the box for a switch's {box.primitive} is named {box}, as a type of the schema is")
        types[box] = {
            "doc": f"one {box.primitive}, boxed: a case of a switch whose other cases are types of their own "
                   "(Kaitai's cpp_stl target needs the cases of a switch to be of one kind)",
            "seq": [{"id": "value", "type": box.primitive}],
        }
    enums = spec["enums"]
    enums["sod_version"] = {
        version_named(v).bits: {"id": version_enum_name(v), "doc": version_named(v).note} for v in version_table.SUPPORTED
    }
    for enum_type in enumerations(records):
        docs = enum_member_docs(enum_type)
        enums[kaitai_name(enum_type.__name__)] = {
            int(m): ({"id": _member(m), "doc": docs[m.name]} if m.name in docs else _member(m)) for m in enum_type
        }
    return spec


def _boxes(spec: dict[str, Any]) -> set[_Boxed]:
    """The boxed numbers that the switches of ``spec`` name."""
    entries = [*spec["seq"], *(e for t in spec["types"].values() for e in t["seq"])]
    return {t for e in entries if isinstance(e.get("type"), dict)
            for t in e["type"]["cases"].values() if isinstance(t, _Boxed)}


# --------------------------------------------------------------------------------------------
# YAML text


_PLAIN = re.compile(r"^[A-Za-z_][A-Za-z0-9_.-]*$")
_YAML_WORDS = {"true", "false", "null", "yes", "no", "on", "off", "y", "n", "~"}


def _scalar(value: Any, *, key: bool = False) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return f"0x{value:08x}" if value > 0xFFFF else str(value)
    text = str(value)
    if _PLAIN.match(text) and text.lower() not in _YAML_WORDS:
        return text
    return json.dumps(text, ensure_ascii=False)  # a JSON string is a YAML double-quoted scalar


def _emit(value: Any, indent: int, lines: list[str]) -> None:
    pad = "  " * indent
    if isinstance(value, dict):
        for k, v in value.items():
            head = f"{pad}{_scalar(k, key=True)}:"
            if isinstance(v, (dict, list)) and v:
                lines.append(head)
                _emit(v, indent + 1, lines)
            else:
                lines.append(f"{head} {_scalar(v) if not isinstance(v, (dict, list)) else '{}' if isinstance(v, dict) else '[]'}")
    elif isinstance(value, list):
        for item in value:
            if isinstance(item, dict) and item:
                sub: list[str] = []
                _emit(item, indent + 1, sub)
                first = sub[0][len("  " * (indent + 1)):]
                lines.append(f"{pad}- {first}")
                lines.extend(sub[1:])
            else:
                lines.append(f"{pad}- {_scalar(item)}")
    else:
        lines.append(pad + _scalar(value))


def ksy_text(*, schema: kinds.Record = SOD) -> str:
    """The ``.ksy`` file: YAML in block style, deterministic."""
    lines: list[str] = ["# generated by `sod doc --format ksy` from sodschema/schema.py; do not edit by hand"]
    _emit(ksy_spec(schema=schema), 0, lines)
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------
# the game's archives


def _placed(f: Field) -> bool:
    """Whether a field is read elsewhere (an instance at a position), not in the sequence."""
    return "pos" in _field_type(f.con, f.record)


def _entries(rt: RecordType) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """A record's sequence and its instances (fields at an offset), each with its doc."""
    seq, instances = [], {}
    for f in rt.fields:
        if not _placed(f):
            seq.append(_seq_entry(f))
            continue
        keys = _field_type(f.con, rt)
        tail = keys.pop(TAIL, None)
        instances[f.name] = {**keys, "doc": f.doc}
        if tail is not None:
            instances[f.name + TAIL] = {**tail, "doc": f"the last bytes of {f.name} (size % {kinds.Ciphered.WORD}), stored plain"}
    return seq, instances


def _key_fields(records: list[RecordType]) -> list[str]:
    """The root fields the ciphers of ``records`` take their keys from (``_root.key`` -> ``key``)."""
    names: list[str] = []
    for con in blocks_in(records):
        if isinstance(con, kinds.Ciphered):
            parts = path_of(con.key)
            if parts is None or parts[:-1] not in ((), ("_root",)):
                raise KsyError(f"a cipher's key that is not a field of the root: {con.key!r}")
            if parts[-1] not in names:
                names.append(parts[-1])
    return names


def _in_block(expr: str, root: RecordType) -> str:
    """A root field named in a directory block's type: through ``_root``."""
    names = {f.name for f in root.fields}
    if expr not in names:
        raise KsyError(f"a directory's {expr!r} is not a field of {root.name}")
    return f"_root.{expr}"


def _block_type(con: kinds.Directory, root: RecordType) -> dict[str, Any]:
    """One directory block: its link, its records (``used``), its empty slots, the next block."""
    count = _in_block(_expr(con.count, root), root)
    per = _in_block(_expr(con.per_block, root), root)
    item = unwrap(con.item)[0]
    slot_parts, fixed = [], 0
    for f in layout(item)[0].fields:
        size = fixed_size(f.con)
        if size is None:
            inner = unwrap(f.con)[0]
            if not isinstance(inner, kinds.FixedText):
                raise KsyError(f"a slot of {item.cls.__name__} whose size Kaitai cannot add up ({f.name})")
            slot_parts.append(_expr(inner.length, root))
        else:
            fixed += size
    slot = " + ".join([*slot_parts, str(fixed)])
    left = f"{count} - index * {per}"
    return {
        "doc": f"one directory block: the offset of the next (0 after the last), then {per} slots, "
               "the records first and then empty slots",
        "params": [{"id": "index", "type": "u4", "doc": "the block's number, from 0"}],
        "seq": [
            {"id": kinds.Directory.LINK, "type": _int_type(con.link), "doc": "offset of the next block; 0 after the last"},
            {"id": "records", "type": kaitai_name(item.cls.__name__), "repeat": "expr", "repeat-expr": "used"},
            {"id": kinds.Directory.EMPTY, "size": f"({per} - used) * ({slot})",
             "doc": "the slots after the last record: zero bytes"},
        ],
        "instances": {
            "used": {"value": f"{left} < {per} ? {left} : {per}", "doc": "the records in this block"},
            "next": {"pos": kinds.Directory.LINK, "io": "_root._io", "type": f"{DIRECTORY_BLOCK}(index + 1)",
                     "if": f"{kinds.Directory.LINK} != 0", "doc": "the next block"},
        },
    }


def archive_ksy_spec(*, schema: kinds.Record = ARCHIVE) -> dict[str, Any]:
    """The Kaitai spec of the ``.zfs`` archives, as plain data, in a stable order."""
    records = layout(schema)
    root, rest = records[0], records[1:]
    seq, instances = _entries(root)
    offsets = reference_offsets(root)
    for name in _key_fields(records):  # the fields a cipher takes its key from, as the key's bytes
        field = next((f for f in root.fields if f.name == name), None)
        if field is None or offsets.get(name) is None:
            raise KsyError(f"the cipher's key {name!r} is not a field of {root.name} at a fixed offset")
        instances[name + KEY_BYTES] = {"pos": offsets[name], "size": fixed_size(field.con),
                                       "doc": f"{name} as bytes, as the cipher XORs them in turn "
                                              "(little-endian: the word's low byte first)"}
    spec: dict[str, Any] = {
        "meta": {
            "id": "zfs",
            "title": "ZFS archive (.zfs) of Star Trek: Armada",
            "file-extension": ["zfs"],
            "license": "MIT",
            "endian": "le",
        },
        "doc": ("Generated by `sod doc --format zfs-ksy` from the sodschema archive schema "
                "(sodschema/format/archive.py); do not edit by hand. " + first_sentence(root.doc)),
        "seq": seq,
        "instances": instances,
        "types": {},
    }
    types = spec["types"]
    for f in root.fields:
        inner = unwrap(f.con)[0]
        if isinstance(inner, kinds.Directory):
            types[DIRECTORY_BLOCK] = _block_type(inner, root)
    for rt in rest:
        rec_seq, rec_instances = _entries(rt)
        entry: dict[str, Any] = {"doc": first_sentence(rt.doc), "seq": rec_seq}
        if rec_instances:
            entry["instances"] = rec_instances
        types[kaitai_name(rt.name)] = entry
    return spec


def archive_ksy_text(*, schema: kinds.Record = ARCHIVE) -> str:
    """The archives' ``.ksy`` file: YAML in block style, deterministic."""
    lines: list[str] = ["# generated by `sod doc` from sodschema/format/archive.py; do not edit by hand"]
    _emit(archive_ksy_spec(schema=schema), 0, lines)
    return "\n".join(lines) + "\n"

