"""The walk the format documentation stands on: every record of a schema in the order of the
bytes (:func:`layout`), each with its fields (:class:`Field`, :class:`RecordType`), and what the
records use: enumerations, bulk element types, the IDENTIFIER block. The Markdown
(:mod:`sodschema.derived.docs`), the diagram and the Kaitai export read it."""

from __future__ import annotations

import ast
import enum
import inspect
import re
import textwrap
from dataclasses import dataclass, field
from typing import Any

from ..format import kinds
from ..format.blocks import ArraySpec
from ..format.schema import SOD
from ..format.walk import Field as SchemaField
from ..format.walk import block_of, fields_of, records_in

__all__ = ["Field", "RecordType", "upper_words", "field_records", "layout", "record_named", "enumerations",
           "enum_member_docs", "blocks_in", "array_specs", "identifier_of"]


@dataclass(frozen=True, eq=False)
class Field(SchemaField):
    """One field of a record, as the schema declares it (:class:`sodschema.format.walk.Field`), and
    the record it belongs to."""

    record: Any = None
    """The :class:`RecordType` the field belongs to."""

    @property
    def path(self) -> str:
        return f"{self.record.name}.{self.name}"


@dataclass(eq=False)
class RecordType:
    """A record of the format (a ``Record`` adapter): its name, description and fields."""

    con: kinds.Record
    name: str
    """``LIGHTING_MATERIAL``: the dataclass name in the format's upper-case words."""
    doc: str
    fields: list[Field] = field(default_factory=list)

    @property
    def snake(self) -> str:
        return self.name.lower()

    def enum_of(self, name: str) -> type[enum.IntEnum] | None:
        for f in self.fields:
            if f.name == name and isinstance(f.con, kinds.IntEnumField):
                return f.con.enum_type
        return None


def upper_words(name: str) -> str:
    return re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", name).upper()


def field_records(f: Field) -> list[kinds.Record]:
    """The records a field holds (a counted list of them, one record, a case of a switch)."""
    return list(dict.fromkeys(records_in(f.con)))


def layout(root: kinds.Record = SOD) -> list[RecordType]:
    """Every record reachable from ``root``, depth first in the order of the bytes."""
    seen: dict[int, RecordType] = {}
    order: list[RecordType] = []

    def visit(rec: kinds.Record) -> None:
        if id(rec) in seen:
            return
        rt = RecordType(rec, upper_words(rec.cls.__name__), inspect.cleandoc(rec.cls.__doc__ or ""))
        seen[id(rec)] = rt
        order.append(rt)
        for f in fields_of(rec):
            rt.fields.append(Field(f.name, f.con, f.declared, f.conditions, f.hint, f.doc, record=rt))
        for f in rt.fields:
            for child in records_in(f.con):
                visit(child)

    visit(root)
    return order


def record_named(records: list[RecordType], rec: kinds.Record) -> RecordType:
    return next(r for r in records if r.con is rec)


def enumerations(records: list[RecordType]) -> list[type[enum.IntEnum]]:
    """Every enumeration the schema uses, in the order of first use."""
    found: list[type[enum.IntEnum]] = []
    for rt in records:
        for f in rt.fields:
            if isinstance(f.con, kinds.IntEnumField) and f.con.enum_type not in found:
                found.append(f.con.enum_type)
    return found


def enum_member_docs(enum_type: type[enum.Enum]) -> dict[str, str]:
    """The docstrings written under enum members (``NULL = 0`` then ``\"\"\"...\"\"\"``)."""
    try:
        source = textwrap.dedent(inspect.getsource(enum_type))
    except (OSError, TypeError):
        return {}
    body = ast.parse(source).body[0]
    docs: dict[str, str] = {}
    statements = getattr(body, "body", [])
    for stmt, nxt in zip(statements, statements[1:]):
        if (isinstance(stmt, ast.Assign) and len(stmt.targets) == 1 and isinstance(stmt.targets[0], ast.Name)
                and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
                and isinstance(nxt.value.value, str)):
            docs[stmt.targets[0].id] = inspect.cleandoc(nxt.value.value)
    return docs


def blocks_in(records: list[RecordType]) -> list[Any]:
    """Every construct the records' fields hold, records aside, in the order of first use."""
    found: dict[int, Any] = {}

    def visit(con: Any) -> None:
        if id(con) in found or isinstance(con, kinds.Record):
            return
        found[id(con)] = con
        for child in block_of(con).children(con):
            visit(child)

    for rt in records:
        for f in rt.fields:
            visit(f.declared)
    return list(found.values())


def array_specs(records: list[RecordType]) -> list[ArraySpec]:
    """The bulk element types the schema uses, in the order of first use."""
    return list(dict.fromkeys(con.spec for con in blocks_in(records) if isinstance(con, kinds.BulkArray)))


def identifier_of(records: list[RecordType]) -> kinds.Identifier:
    """The IDENTIFIER block the records use: where its facts (length field, encoding) are read."""
    return next(con for con in blocks_in(records) if isinstance(con, kinds.Identifier))
