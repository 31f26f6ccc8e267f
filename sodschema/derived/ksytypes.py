"""The Kaitai types of the schema's blocks: the keys (``type``, ``size``, ``repeat``, ``enum``,
``valid`` ...) of one field's construct (:func:`field_type`) and of its ``seq`` entry
(:func:`seq_entry`), one rule per kind of value a leaf holds and per block that needs its own.
The specs (:mod:`sodschema.derived.ksy`, :mod:`sodschema.derived.archiveksy`) are made of them.
"""

from __future__ import annotations

import enum
import json
import re
from typing import Any

from construct import Construct, Struct, Switch

from ..base.errors import SodError
from ..format import kinds
from .doclayout import Field, RecordType
from ..format.blocks import ArraySpec, OptIn
from ..format import versions as version_table
from ..format.versions import version_named
from ..format.valuekinds import Float, Integer, Raw, Text
from ..format.walk import SchemaError, Walker, block_of, expr_kaitai, kaitai_name, unwrap, value_of

__all__ = ["KsyError", "KAITAI_ENCODINGS", "VERSION_BITS", "KEY_BYTES", "TAIL", "DIRECTORY_BLOCK", "version_enum_name",
           "kaitai_field",
           "field_id", "ksy_expr", "member_name", "spec_type", "dtype_type", "int_type", "field_type", "Boxed",
           "seq_entry", "switch_of"]


VERSION_BITS = "version_bits"
"""The Kaitai name of the version field: its raw UINT32 bits."""

_ORDERS = {"little": "", "big": "be"}
"""The suffix of a Kaitai number type in each byte order (the spec's default is little)."""
KAITAI_ENCODINGS = {"latin-1": "ISO-8859-1", "ascii": "ASCII"}
"""Kaitai's names of the encodings the schema's text is in."""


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


def ksy_expr(expr: Any, record: RecordType) -> str:
    try:
        return expr_kaitai(expr, record.enum_of, version_bits=f"_root.{VERSION_BITS}")
    except SchemaError as exc:
        raise KsyError(str(exc)) from None


def member_name(member: enum.Enum) -> str:
    return member.name.lower()


# --------------------------------------------------------------------------------------------
# types


def spec_type(spec: ArraySpec) -> str:
    if not spec.item_shape:
        return dtype_type(spec)
    return kaitai_name(spec.name)


def dtype_type(spec: ArraySpec) -> str:
    kind = {"f": "f", "u": "u", "i": "s"}[spec.dtype.kind]
    return f"{kind}{spec.dtype.itemsize}"


def int_type(con: Construct) -> str:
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
    return {"size": length if isinstance(length, int) else ksy_expr(length, record)}


class _KsyType(Walker):
    """The Kaitai keys (type, size, repeat, enum, valid ...) of a block: ``rule(con, record)``."""

    name = "Kaitai"
    through = Walker.through | {kinds.Guard, kinds.Count, kinds.Placed}  # a field's conditions, counts and offsets are read where its record is made



def _text(con, record) -> dict[str, Any]:
    """A leaf of text in a fixed number of bytes: a string padded with NULs."""
    kind = value_of(con)
    if kind.length is None:
        raise KsyError(f"no Kaitai type for {block_of(con).name}: text that stores its own length")
    return {"type": "strz", "size": ksy_expr(kind.length, record), "encoding": KAITAI_ENCODINGS[kind.encoding]}


def field_type(con: Construct, record: RecordType) -> dict[str, Any]:
    """The Kaitai keys (type, size, repeat, enum, valid ...) for one field's construct."""
    try:
        con, rule = _KsyType.rule_for(con)
    except SchemaError as exc:
        raise KsyError(str(exc)) from None
    return rule(con, record)


_PRIMITIVE = re.compile(r"^(?:[us][1248]|f[48])$")
"""A Kaitai built-in number type, as the rules above write them (anything else is a user type)."""


class Boxed(str):
    """The name of a user type holding one ``primitive`` value (``f4`` -> ``f4_value``).

    Kaitai's ``cpp_stl`` target needs the cases of a switch to be of one kind (a switch of a
    user type and a number fails with ``MatchError: AnyType``), so such a number is boxed;
    :func:`ksy_spec` defines every box that a switch names."""

    primitive: str

    def __new__(cls, primitive: str) -> Boxed:
        boxed = super().__new__(cls, f"{primitive}_value")
        boxed.primitive = primitive
        return boxed


def _one_kind(types: dict[str, str]) -> dict[str, str]:
    """Case types that are all user types, all integers or all one float type (Kaitai finds a
    common type for these in every target): numbers boxed otherwise."""
    kinds = {("int" if t[0] in "us" else t) if _PRIMITIVE.match(t) else "type" for t in types.values()}
    if len(kinds) == 1:
        return types
    return {label: Boxed(t) if _PRIMITIVE.match(t) else t for label, t in types.items()}


def _cases(record: RecordType, what: str, cases: list[tuple[str, Construct]]) -> dict[str, Any]:
    """One type switched over ``cases`` (label, construct) that repeat alike: the repeat once."""
    out: dict[str, str] = {}
    repeats = set()
    for label, case in cases:
        keys = field_type(case, record)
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
    key = ksy_expr(con.keyfunc, record)
    enum_type = record.enum_of(key)
    labelled = [(f"{kaitai_name(enum_type.__name__)}::{member_name(enum_type(value))}" if enum_type else str(value), case)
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
    keys: dict[str, Any] = {"type": spec_type(con.spec)}
    if con.count is not None:
        keys.update({"repeat": "expr", "repeat-expr": ksy_expr(con.count, record)})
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
    size = field_type(con.subcon, record).get("size")
    key = ksy_expr(con.key, record)
    if size is None or not key.endswith(tuple("abcdefghijklmnopqrstuvwxyz_")):
        raise KsyError(f"a cipher of {record.name} without a size or a key field")
    word = kinds.Ciphered.WORD
    whole = f"{size} - {size} % {word}"
    return {"size": whole, "process": f"xor({key}{KEY_BYTES})", TAIL: {"size": f"{size} % {word}", "whole": whole}}


def _at(con: kinds.At, record: RecordType) -> dict[str, Any]:
    """A field at an offset: an instance at ``pos`` in the file's stream."""
    offset = ksy_expr(con.offset, record)
    keys = {"pos": offset, "io": "_root._io", **field_type(con.subcon, record)}
    tail = keys.get(TAIL)
    if tail is not None:
        keys[TAIL] = {"pos": f"{offset} + ({tail.pop('whole')})", "io": "_root._io", **tail}
    return keys


def _directory(con: kinds.Directory, record: RecordType) -> dict[str, Any]:
    """The first block of a directory (an instance; each block an instance for the next)."""
    return {"pos": ksy_expr(con.first, record), "type": f"{DIRECTORY_BLOCK}(0)"}


def _no_type(con, record: RecordType) -> dict[str, Any]:
    raise KsyError(f"no Kaitai translation for {type(con).__name__} in {record.name}")


_KsyType.rules.update({
    kinds.ByVersion: _by_version,
    kinds.VersionField: lambda con, record: {"type": "u4", "valid": {"any-of": [version_named(v).bits
                                                                          for v in version_table.SUPPORTED]}},
    kinds.Magic: lambda con, record: {"type": "str", "size": con.length, "encoding": "ASCII",
                                "valid": {"any-of": [json.dumps(v.decode("ascii")) for v in con.values]}},
    kinds.Identifier: lambda con, record: {"type": "identifier"},  # the spec's one user type for it
    kinds.IntEnumField: lambda con, record: {**field_type(con.subcon, record),
                                       "enum": kaitai_name(con.enum_type.__name__)},
    kinds.BulkArray: _bulk,
    kinds.Record: lambda con, record: {"type": kaitai_name(con.cls.__name__)},
    kinds.Items: lambda con, record: {**field_type(con.subcon, record), "repeat": "expr",
                                "repeat-expr": ksy_expr(con.count, record)},
    Switch: _switch,
    Struct: _no_type,
    kinds.Unknown: _no_type,
    kinds.Ciphered: _ciphered,
    kinds.At: _at,
    kinds.Directory: _directory,
})

_KsyType.values.update({  # one rule per kind of value a leaf holds
    Integer: lambda con, record: {"type": int_type(con)},
    Float: lambda con, record: {"type": _float_type(con)},
    Raw: _raw,
    Text: _text,
})


def seq_entry(f: Field) -> dict[str, Any]:
    entry: dict[str, Any] = {"id": field_id(f)}
    entry.update(field_type(f.con, f.record))
    if f.conditions:
        entry["if"] = " and ".join(
            f"({c})" if len(f.conditions) > 1 else c for c in (ksy_expr(c, f.record) for c in f.conditions))
    doc = f.doc
    if isinstance(f.con, kinds.Count):
        doc += f" (the count of `{f.con.of}`)"
    if isinstance(f.con, kinds.Placed):
        doc += f" (where `{f.con.of}` is)"
    if isinstance(switch_of(f.con), Switch) and isinstance(switch_of(f.con).default, kinds.Unknown):
        doc += f"; other values: {switch_of(f.con).default.what}"
    if doc:
        entry["doc"] = doc
    return entry


def switch_of(con: Construct) -> Construct:
    return unwrap(con)[0]
