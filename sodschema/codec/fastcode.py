"""The shared parts of the fast path's two generators (:mod:`sodschema.codec.fastparse`,
:mod:`sodschema.codec.fastbuild`): the code writer, the plans of fixed-size fields that one
``struct`` call reads or writes, and the if/elif chain of a Switch. See
:mod:`sodschema.codec.fastpath` for the design."""

from __future__ import annotations

import struct
from typing import Any, Callable

from construct import Bytes, Construct, FormatField, ListContainer, Switch

from ..format.blocks import Count, Float32, Guard, Identifier, IntEnumField, Unknown, look_through
from ..format.walk import Code, SchemaError, Scope, expr_python


class Declined(Exception):
    """The generated code does not take this input; the interpreted path decides."""


# --------------------------------------------------------------------------------------------
# the code writer


class Writer:
    def __init__(self) -> None:
        self.lines: list[str] = []
        self.depth = 1
        self.consts: dict[str, Any] = {}
        self._ids: dict[int, str] = {}
        self._n = 0

    def line(self, text: str) -> None:
        self.lines.append("    " * self.depth + text)

    def fresh(self, stem: str) -> str:
        self._n += 1
        return f"{stem}{self._n}"

    def const(self, value: Any, stem: str = "K") -> str:
        """A global name for an object the generated code uses (a class, a dtype, a Struct)."""
        key = id(value)
        if key not in self._ids:
            name = f"{stem}_{len(self.consts)}"
            self.consts[name] = value
            self._ids[key] = name
        return self._ids[key]

    def packer(self, fmt: str) -> str:
        return self.const(_STRUCTS.setdefault(fmt, struct.Struct(fmt)), "S")


_STRUCTS: dict[str, struct.Struct] = {}
LISTS = frozenset({list, ListContainer})
"""The list types the generated build takes (what parse gives, and plain lists)."""


def fields_of(struct_con) -> list[tuple[str | None, Construct]]:
    """(name, construct without its Renamed wrappers) for each field of a Struct."""
    return [(sc.name, look_through(sc).unnamed) for sc in struct_con.subcons]


def unrenamed(con):
    return look_through(con).unnamed


def field_atom(con, scope: Scope, floats: bool = False):
    """A field ``struct`` can pack in a run: ``(format char, con)``, ``("", None)`` if absent here.

    ``None`` when the field is not a fixed-size integer field (in this version), nor, with
    ``floats``, a FLOAT (build packs those in runs too; parse keeps their float32 objects).
    """
    con = unrenamed(con)
    if isinstance(con, Guard):
        present = expr_python(con.condition, scope)
        if isinstance(present, Code):
            return None
        if not present:
            return ("", None)
        return field_atom(con.subcon, scope, floats)
    if floats and type(con) is Float32:
        return ("f", con)
    inner = unrenamed(con.subcon) if isinstance(con, (Count, IntEnumField)) else con
    if type(inner) is FormatField and inner.fmtstr[0] == "<" and len(inner.fmtstr) == 2 and inner.fmtstr[1] in "BHILQbhilq":
        return (inner.fmtstr[1], con)
    if type(inner) is Bytes and type(inner.length) is int:
        return (f"{inner.length}s", con)
    return None


def field_identifier(con, scope: Scope):
    """The IDENTIFIER construct of a field that is one (and present here), else ``None``."""
    con = unrenamed(con)
    if isinstance(con, Guard):
        return field_identifier(con.subcon, scope) if expr_python(con.condition, scope) is True else None
    return con if type(con) is Identifier else None


def run_from(fields: list[tuple[str | None, Construct]], i: int, scope: Scope) -> tuple[list[Any], Identifier | None]:
    """The run of fields ``struct`` packs in one call from ``fields[i]`` on (their
    :func:`field_atom` values, floats included), and the IDENTIFIER that follows the run, if one does:
    what parse and build both group before they write a line (the generated code is theirs)."""
    run: list[Any] = []
    while i + len(run) < len(fields):
        atom = field_atom(fields[i + len(run)][1], scope, floats=True)
        if atom is None:
            break
        run.append(atom)
    end = i + len(run)
    return run, field_identifier(fields[end][1], scope) if end < len(fields) else None


def length_char(con: Identifier) -> str:
    """The ``struct`` character of an IDENTIFIER's length field. The generated code reads the
    text as latin-1 (one character per byte); another encoding has no rule here."""
    length = con.length_field
    if con.encoding != "latin-1" or type(length) is not FormatField or len(length.fmtstr) != 2 \
            or length.fmtstr[0] != "<" or length.fmtstr[1] not in "BHIL":
        raise SchemaError(f"an IDENTIFIER of {length} length and {con.encoding} text")
    return length.fmtstr[1]


def static_guard(con, scope):
    """For a Guard: True/False when decided here, or a Code; for any other field: True."""
    con = unrenamed(con)
    if isinstance(con, Guard):
        return expr_python(con.condition, scope)
    return True


def switch_chain(w: "Writer", con: Switch, scope: "Scope", case: Callable[[Construct], Any]) -> None:
    """An if/elif chain over a Switch's int cases; ``case(sub)`` writes one branch's body. A
    default that is ``Unknown`` declines, any other default is one more branch."""
    key = expr_python(con.keyfunc, scope)
    if not isinstance(key, Code):
        raise SchemaError("a Switch with a static key")
    first = True
    for value, sub in con.cases.items():
        if type(value) is not int:
            raise SchemaError("a Switch case that is not an int")
        w.line(f"{'if' if first else 'elif'} {key.src} == {value!r}:")
        first = False
        w.depth += 1
        case(sub)
        w.depth -= 1
    w.line("else:")
    w.depth += 1
    default = unrenamed(con.default)
    if isinstance(default, Unknown):
        w.line("raise Declined")
    else:
        case(default)
    w.depth -= 1
