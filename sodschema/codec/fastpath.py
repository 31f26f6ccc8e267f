"""Fast paths derived from the schema: generated Python for parse, build and sizeof.

The interpreted schema (:mod:`sodschema.format.schema` run by construct) stays the source of truth.
This module walks that same schema (two walkers, :class:`~sodschema.format.walk.Walker`, a rule per
building block) and writes straight-line Python source for each supported version: it starts
from the version's resolved schema (:func:`~sodschema.format.walk.resolve`: version guards decided,
``ByVersion`` chosen), runs of fixed-size integer and float fields (with the
length of an IDENTIFIER that follows them) become one ``struct`` call, bulk arrays one numpy
call, records are made without their constructor (their dict filled in field order), and
the size of fixed parts is summed ahead of time. No field name, count or byte size
is written here: all come from the schema.

The generated code checks less than construct does, so it is only allowed to *decline*:

* parse declines (raises) on any short read, bad magic, unknown version, unknown case or
  trailing byte, and the codec then runs the interpreted parse, which raises the proper
  ``SodError`` with path and offset (or, if the generated code was merely conservative,
  returns the same result);
* build and sizeof accept only exact types (``type(x) is int``, the exact dtype object, the
  exact record class ...) and decline everything else, so whatever they accept, the
  interpreted path accepts with the same bytes; the rest goes to the interpreted path.

A schema part with no rule here (a construct class added later) is a loud
:class:`~sodschema.format.walk.SchemaError` from :func:`compiled` (or, for a rule only the build
and sizeof generator lacks, from the first build or sizeof, which generates that code), not a
silent slowdown; the vocabulary test checks that every block of the schema has a rule here.

construct's own ``compile()`` is not used: compiled construct code skips checks (short reads,
wrong lengths), and this fallback design is what keeps errors exactly as good. The same
design would hold for any faster code: only the interpreted schema ever raises.

:data:`ENABLED` (``SODSCHEMA_FASTPATH=0`` in the environment) switches the fast paths off.
"""

from __future__ import annotations

import functools
import operator
import os
import struct
from typing import Any, Callable

import numpy as np
from construct import Bytes, Construct, FormatField, GreedyBytes, ListContainer, Switch

from ..format.blocks import (
    BulkArray,
    Count,
    Float32,
    Guard,
    Identifier,
    IntEnumField,
    Items,
    Magic,
    Unknown,
    VersionField,
    look_through,
)
from ..format.records import Record, version_in
from ..format.versions import supported
from ..format.walk import Block, Code, SchemaError, Scope, Walker, expr_python, resolve, source

__all__ = ["ENABLED", "Declined", "FastCodec", "compiled", "parse", "build", "sizeof"]


class Declined(Exception):
    """The generated code does not take this input; the interpreted path decides."""


# --------------------------------------------------------------------------------------------
# the code writer


class _Writer:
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
_LISTS = frozenset({list, ListContainer})
"""The list types the generated build takes (what parse gives, and plain lists)."""


def _fields(struct_con) -> list[tuple[str | None, Construct]]:
    """(name, construct without its Renamed wrappers) for each field of a Struct."""
    return [(sc.name, look_through(sc).unnamed) for sc in struct_con.subcons]


def _unrenamed(con):
    return look_through(con).unnamed


def _atom(con, scope: Scope, floats: bool = False):
    """A field ``struct`` can pack in a run: ``(format char, con)``, ``("", None)`` if absent here.

    ``None`` when the field is not a fixed-size integer field (in this version), nor, with
    ``floats``, a FLOAT (build packs those in runs too; parse keeps their float32 objects).
    """
    con = _unrenamed(con)
    if isinstance(con, Guard):
        present = expr_python(con.condition, scope)
        if isinstance(present, Code):
            return None
        if not present:
            return ("", None)
        return _atom(con.subcon, scope, floats)
    if floats and type(con) is Float32:
        return ("f", con)
    inner = _unrenamed(con.subcon) if isinstance(con, (Count, IntEnumField)) else con
    if type(inner) is FormatField and inner.fmtstr[0] == "<" and len(inner.fmtstr) == 2 and inner.fmtstr[1] in "BHILQbhilq":
        return (inner.fmtstr[1], con)
    if type(inner) is Bytes and type(inner.length) is int:
        return (f"{inner.length}s", con)
    return None


def _identifier(con, scope: Scope):
    """The IDENTIFIER construct of a field that is one (and present here), else ``None``."""
    con = _unrenamed(con)
    if isinstance(con, Guard):
        return _identifier(con.subcon, scope) if expr_python(con.condition, scope) is True else None
    return con if type(con) is Identifier else None


def _run_from(fields: list[tuple[str | None, Construct]], i: int, scope: Scope) -> tuple[list[Any], Identifier | None]:
    """The run of fields ``struct`` packs in one call from ``fields[i]`` on (their
    :func:`_atom` values, floats included), and the IDENTIFIER that follows the run, if one does:
    what parse and build both group before they write a line (the generated code is theirs)."""
    run: list[Any] = []
    while i + len(run) < len(fields):
        atom = _atom(fields[i + len(run)][1], scope, floats=True)
        if atom is None:
            break
        run.append(atom)
    end = i + len(run)
    return run, _identifier(fields[end][1], scope) if end < len(fields) else None


def _length_char(con: Identifier) -> str:
    """The ``struct`` character of an IDENTIFIER's length field. The generated code reads the
    text as latin-1 (one character per byte); another encoding has no rule here."""
    length = con.length_field
    if con.encoding != "latin-1" or type(length) is not FormatField or len(length.fmtstr) != 2 \
            or length.fmtstr[0] != "<" or length.fmtstr[1] not in "BHIL":
        raise SchemaError(f"an IDENTIFIER of {length} length and {con.encoding} text")
    return length.fmtstr[1]


def _static_guard(con, scope):
    """For a Guard: True/False when decided here, or a Code; for any other field: True."""
    con = _unrenamed(con)
    if isinstance(con, Guard):
        return expr_python(con.condition, scope)
    return True


# --------------------------------------------------------------------------------------------
# parse



def _switch(w: "_Writer", con: Switch, scope: "Scope", case: Callable[[Construct], Any]) -> None:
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
    default = _unrenamed(con.default)
    if isinstance(default, Unknown):
        w.line("raise Declined")
    else:
        case(default)
    w.depth -= 1


class _ParseGen(Walker):
    """Source of ``parse(d) -> (record, end)`` for one version. ``d`` is bytes; ``p`` the position.

    Reads of known size in a row advance ``p`` once: each reads at ``p + k``, ``k`` the sizes
    before it (:meth:`at`), and :meth:`flush` adds them up before anything of a size known only
    at run time, a branch or a loop, and at the end of each branch and loop body.
    """

    name = "fast parse"
    resolved = True

    def __init__(self, w: _Writer) -> None:
        self.w = w
        self.k = 0

    def at(self) -> str:
        """Where the next read starts: ``p`` and the known sizes read since ``p`` last moved."""
        return f"p + {self.k}" if self.k else "p"

    def flush(self) -> None:
        """Move ``p`` over the reads of known size since it last moved."""
        if self.k:
            self.w.line(f"p += {self.k}")
            self.k = 0

    @classmethod
    def kind_rule(cls, block: Block) -> Callable[..., Any] | None:
        # a block the fast path does not compile (``fast = False``): the generated code
        # declines it, as it does an undefined case, and the interpreted schema reads it
        return None if block.fast else cls.unknown

    def value(self, con, scope: Scope) -> str:
        """Emit code reading one value of ``con`` at ``p``; returns the local that holds it."""
        return self.visit(con, scope)

    def nested(self, header: str, con, scope: Scope, put: str) -> None:
        """The line ``header`` (an ``if`` or a ``for``), then, under it, the code that parses
        ``con`` and the line ``put`` with that value in place of ``{}``."""
        self.flush()
        self.w.line(header)
        self.w.depth += 1
        got = self.value(con, scope)
        self.flush()
        self.w.line(put.format(got))
        self.w.depth -= 1

    def guard(self, con: Guard, scope: Scope) -> str:
        w = self.w
        present = expr_python(con.condition, scope)
        if present is True:
            return self.value(con.subcon, scope)
        out = w.fresh("g")
        if present is False:
            w.line(f"{out} = None")
            return out
        self.nested(f"if {present.src}:", con.subcon, scope, f"{out} = {{}}")
        w.line("else:")
        w.line(f"    {out} = None")
        return out

    def atom(self, con, scope: Scope) -> str:
        atom = _atom(con, scope, floats=True)
        if atom is None:
            raise SchemaError(f"a {type(con).__name__} of no fixed size")
        return self.run([atom], scope)[0]

    def identifier(self, con: Identifier, scope: Scope) -> str:
        w = self.w
        char = _length_char(con)
        n = w.fresh("n")
        w.line(f"{n} = {w.packer('<' + char)}.unpack_from(d, {self.at()})[0]")
        self.k += con.length_field.sizeof()
        return self.text(n)

    def bulk(self, con: BulkArray, scope: Scope) -> str:
        w = self.w
        out = w.fresh("v")
        spec = con.spec
        dt = w.const(spec.dtype, "DT")
        # a view of ``b``, the parse's one writable copy of the data: each array its own
        # region of it, so writing one changes no other
        if con.count is None:
            w.line(f"{out} = ndarray({spec.item_shape!r}, {dt}, b, {self.at()})")
            self.k += spec.item_size
        else:
            count = source(expr_python(con.count, scope))
            shape = "(" + ", ".join([count, *map(str, spec.item_shape)]) + ",)"
            w.line(f"{out} = ndarray({shape}, {dt}, b, {self.at()})")
            w.line(f"p += {self.k} + {count} * {spec.item_size}" if self.k else f"p += {count} * {spec.item_size}")
            self.k = 0
        return out

    def greedy(self, con, scope: Scope) -> str:
        out = self.w.fresh("v")
        self.flush()
        self.w.line("if p > len(d): raise Declined")  # a text cut short before: see text()
        self.w.line(f"{out} = d[p:]")
        self.w.line("p = len(d)")
        return out

    def items(self, con: Items, scope: Scope) -> str:
        w = self.w
        out = w.fresh("v")
        count = source(expr_python(con.count, scope))
        add = w.fresh("a")
        self.flush()
        w.line(f"{out} = ListContainer()")
        w.line(f"{add} = {out}.append")
        self.nested(f"for _ in range({count}):", con.subcon, scope, f"{add}({{}})")
        return out

    def switch(self, con: Switch, scope: Scope) -> str:
        out = self.w.fresh("v")

        def case(sub):
            got = self.value(sub, scope)
            self.flush()
            self.w.line(f"{out} = {got}")

        self.flush()
        _switch(self.w, con, scope, case)
        return out

    def unknown(self, con: Unknown, scope: Scope) -> str:
        out = self.w.fresh("v")
        self.w.line("raise Declined")
        self.w.line(f"{out} = None")
        return out

    def magic(self, con: Magic, scope: Scope) -> str:
        w = self.w
        out = w.fresh("v")
        if len({len(v) for v in con.values}) != 1:
            raise SchemaError("magics of different lengths")
        values = w.const(con.values, "MAGICS")
        at = self.k
        w.line(f"{out} = d[p + {at}:p + {at + con.length}]" if at else f"{out} = d[p:p + {con.length}]")
        w.line(f"if {out} not in {values}: raise Declined")
        self.k += con.length
        w.line(f"{out} = {out}.decode('latin-1')")
        return out

    def version(self, con: VersionField, scope: Scope) -> str:
        w = self.w
        out = w.fresh("v")
        name = scope["_root"]["version"]
        bits = con._encode(name, None, "")
        w.line(f"if {w.packer('<I')}.unpack_from(d, {self.at()})[0] != {bits}: raise Declined")
        self.k += 4
        w.line(f"{out} = {name!r}")
        return out

    def text(self, length: str) -> str:
        """Emit code reading ``length`` bytes at ``p`` as an IDENTIFIER's text (latin-1).

        A text the data ends inside comes out short, unchecked: ``p`` then passes the end of
        the data, from where every later read fails and ``p`` only grows (the greedy rest
        checks it), so the parse declines at the latest where its end is compared with the
        data's length.
        """
        w = self.w
        out = w.fresh("v")
        at = self.at()
        w.line(f"{out} = t[{at}:{at} + {length}]")  # t: the data as latin-1, a character per byte
        w.line(f"p += {self.k} + {length}" if self.k else f"p += {length}")
        self.k = 0
        return out

    def run(self, atoms, scope) -> list[str]:
        """One ``struct`` call for consecutive integer fields; enum values mapped after."""
        w = self.w
        fmt = "<" + "".join(a[0] for a in atoms)
        names = []
        for char, con in atoms:
            names.append(w.fresh("i") if char else "None")
        real = [n for n in names if n != "None"]
        start = self.k
        if real:
            w.line(f"{', '.join(real)}, = {w.packer(fmt)}.unpack_from(d, {self.at()})")
            self.k += struct.calcsize(fmt)
        for k, ((char, con), name) in enumerate(zip(atoms, names)):
            if isinstance(con, IntEnumField):
                w.line(f"{name} = {w.const(con.members, 'ENUM')}.get({name}, {name})")
            elif char == "f":
                # the double struct gives is the float32 exactly, except a NaN, whose payload
                # the widening may change: that one is read again from its own bytes
                at = start + struct.calcsize("<" + "".join(a[0] for a in atoms[:k]))
                v = w.fresh("v")
                w.line(f"{v} = float32({name}) if {name} == {name} else ndarray((), F32, d, p + {at})[()]")
                names[k] = v
        return names

    def record(self, con: Record, parent: Scope) -> str:
        w = self.w
        scope = Scope(_=parent, _root=parent["_root"], _parsing=parent["_parsing"], _params=parent["_params"])
        fields = _fields(con.subcon)
        values: dict[str, str] = {}
        i = 0
        while i < len(fields):
            run, ident = _run_from(fields, i, scope)
            # an IDENTIFIER after the run: the run reads its length too, then its text follows
            text = ident is not None
            if ident is not None:
                run.append((_length_char(ident), None))
            if run:
                got = self.run(run, scope)
                if text:
                    got[-1] = self.text(got[-1])
                for (name, _), var in zip(fields[i:i + len(run)], got):
                    if name:
                        values[name] = var
                        scope[name] = Code(var) if var != "None" else None
                i += len(run)
                continue
            name, sub = fields[i]
            var = self.value(sub, scope)
            if name:
                values[name] = var
                scope[name] = Code(var)
            i += 1
        # the record made without its constructor, nor its class's __setattr__: its dict
        # filled in field order, as the constructor fills it (the class's shared keys)
        out, fill = w.fresh("r"), w.fresh("rd")
        w.line(f"{out} = new({w.const(con.cls, 'CLS')})")
        w.line(f"{fill} = {out}.__dict__")
        for name in con.fields:
            w.line(f"{fill}[{name!r}] = {values[name]}")
        return out


_ParseGen.rules.update({
    Record: lambda g, con, scope: g.record(con, scope),
    Guard: _ParseGen.guard,
    FormatField: _ParseGen.atom,
    IntEnumField: _ParseGen.atom,
    Count: _ParseGen.atom,
    Bytes: _ParseGen.atom,
    Float32: _ParseGen.atom,
    Identifier: _ParseGen.identifier,
    BulkArray: _ParseGen.bulk,
    type(GreedyBytes): _ParseGen.greedy,
    Items: _ParseGen.items,
    Switch: _ParseGen.switch,
    Unknown: _ParseGen.unknown,
    Magic: _ParseGen.magic,
    VersionField: _ParseGen.version,
})


# --------------------------------------------------------------------------------------------
# build and sizeof


class _BuildGen(Walker):
    """Source of ``build(obj) -> bytes`` (``sizing=False``) or ``size(obj) -> int``.

    Build appends the pieces of the output to the list ``o`` (through ``a``, its append),
    arrays as they are (their buffers), and joins them once at the end; sizeof adds to ``n``
    the sizes it gathers (:meth:`flush`): one sum per record part, and the sizes a list's
    items always have multiplied by its length, outside the loop. Both check the same things:
    exact types, the exact dtype object, shapes, ``None`` exactly where a field is absent.
    """

    name = "fast build and sizeof"
    resolved = True

    def __init__(self, w: _Writer, sizing: bool) -> None:
        self.w = w
        self.sizing = sizing
        self.lengths: dict[str, str] = {}
        """Count locals made as ``len(x)``: count -> x."""
        self.sizes: list[int | str] = []
        """sizeof: the sizes since ``n`` last grew, numbers and Python expressions."""

    @classmethod
    def kind_rule(cls, block: Block) -> Callable[..., Any] | None:
        return None if block.fast else cls.unknown  # declined, as in parse

    def emit(self, data: str, size: int | str) -> None:
        if self.sizing:
            self.sizes.append(size)
        else:
            self.w.line(f"a({data})")

    def flush(self) -> int:
        """sizeof: add the gathered sizes to ``n``, in one statement (the numbers summed here);
        returns the sum of the numbers."""
        fixed = sum(s for s in self.sizes if isinstance(s, int))
        terms = [s for s in self.sizes if isinstance(s, str)] + ([str(fixed)] if fixed else [])
        if terms:
            self.w.line(f"n += {' + '.join(terms)}")
        self.sizes = []
        return fixed

    def body(self, emit: Callable[[], None], times: str | None = None) -> None:
        """Emit a branch's or a loop's body (``emit``) with sizes of its own, added up inside it;
        for a loop run ``times`` times, the numbers are multiplied by that outside it instead."""
        outer, self.sizes = self.sizes, []
        emit()
        if times is None or not self.sizing:
            self.flush()
        else:
            fixed = sum(s for s in self.sizes if isinstance(s, int))
            self.sizes = [s for s in self.sizes if isinstance(s, str)]
            self.flush()
            if fixed:
                outer.append(f"{fixed} * {times}")
        self.sizes = outer

    def value(self, con, obj: str, scope: Scope) -> None:
        """Emit code building (or sizing) ``obj``, the local holding a value of ``con``."""
        self.visit(con, obj, scope)

    def guard(self, con: Guard, obj: str, scope: Scope) -> None:
        w = self.w
        present = expr_python(con.condition, scope)
        if present is True:
            return self.value(con.subcon, obj, scope)
        if present is False:
            if not con.derived:
                w.line(f"if {obj} is not None: raise Declined")
            return None
        w.line(f"if {present.src}:")
        w.depth += 1
        self.body(lambda: self.value(con.subcon, obj, scope))
        w.line("pass")
        w.depth -= 1
        if not con.derived:
            w.line(f"elif {obj} is not None: raise Declined")
        return None

    def atom(self, con, obj: str, scope: Scope) -> None:
        atom = _atom(con, scope)
        if atom is None:
            raise SchemaError(f"a {type(con).__name__} of no fixed size")
        self.run([(atom, obj)])

    def identifier(self, con: Identifier, obj: str, scope: Scope) -> None:
        w = self.w
        char = _length_char(con)
        if self.sizing:
            # latin-1 is a byte per character: the text's length is its size, once it is known
            # to encode (an ASCII text does; another is encoded, which fails where build fails)
            w.line(f"if type({obj}) is not str or len({obj}) > {con.max_length}"
                   f" or not {obj}.isascii() and not {obj}.encode('latin-1'): raise Declined")
            self.sizes += [con.length_field.sizeof(), f"len({obj})"]
            return
        b = self.encode(obj)  # struct refuses a length the field cannot hold
        w.line(f"a({w.packer('<' + char)}.pack(len({b})))")
        w.line(f"a({b})")

    def bulk(self, con: BulkArray, obj: str, scope: Scope) -> None:
        w = self.w
        spec = con.spec
        dt = w.const(spec.dtype, "DT")
        size: int | str = spec.item_size  # of an array of exactly this dtype and shape
        if con.count is None:
            shape = repr(spec.item_shape)
        else:
            count = source(expr_python(con.count, scope))
            shape = "(" + ", ".join([count, *map(str, spec.item_shape)]) + ",)"
            size = f"{count} * {spec.item_size}" if count.isidentifier() else f"({count}) * {spec.item_size}"
        w.line(f"if type({obj}) is not ndarray or {obj}.dtype is not {dt} or {obj}.shape != {shape}: raise Declined")
        # the array itself: join takes its buffer (one that is not C-contiguous is refused,
        # and declined, where tobytes would have copied it in C order)
        self.emit(obj, size)

    def greedy(self, con, obj: str, scope: Scope) -> None:
        self.w.line(f"if type({obj}) is not bytes: raise Declined")
        self.emit(obj, f"len({obj})")

    def float32(self, con: Float32, obj: str, scope: Scope) -> None:
        self.w.line(f"if type({obj}) is not float32: raise Declined")
        self.emit(f"{obj}.tobytes()", 4)

    def items(self, con: Items, obj: str, scope: Scope) -> None:
        w = self.w
        w.line(f"if type({obj}) not in {w.const(_LISTS, 'LISTS')}: raise Declined")
        count = source(expr_python(con.count, scope))
        if self.lengths.get(count) != obj:  # a count derived from this very list needs no check
            w.line(f"if len({obj}) != {count}: raise Declined")
        item = w.fresh("e")
        w.line(f"for {item} in {obj}:")
        w.depth += 1
        self.body(lambda: self.value(con.subcon, item, scope), f"len({obj})")
        w.depth -= 1

    def switch(self, con: Switch, obj: str, scope: Scope) -> None:
        def case(sub):
            self.body(lambda: self.value(sub, obj, scope))
            self.w.line("pass")

        _switch(self.w, con, scope, case)

    def unknown(self, con: Unknown, obj: str, scope: Scope) -> None:
        self.w.line("raise Declined")

    def magic(self, con: Magic, obj: str, scope: Scope) -> None:
        w = self.w
        values = w.const(con.values, "MAGICS")
        m = w.fresh("m")
        w.line(f"if type({obj}) is not str: raise Declined")
        w.line(f"{m} = {obj}.encode('latin-1')")
        w.line(f"if {m} not in {values}: raise Declined")
        self.emit(m, con.length)

    def version(self, con: VersionField, obj: str, scope: Scope) -> None:
        name = scope["_root"]["version"]
        self.w.line(f"if {obj} != {name!r}: raise Declined")
        self.emit(repr(struct.pack("<I", con._encode(name, None, ""))), 4)

    def run(self, items, conds: list[str] | None = None, before: list[str] | None = None) -> None:
        """Consecutive integer and float fields: checked in one test (with the record's
        ``conds``), then one ``struct.pack`` (build) or a constant size (sizeof). ``before``:
        lines that need the checks passed and must come before the pack."""
        w = self.w
        fmt = "<"
        args = []
        conds = list(conds or ())
        converts: list[str] = []
        nans: list[tuple[str, str, str]] = []
        for (char, con), obj in items:
            if not char:
                continue
            fmt += char
            args.append(obj)
            if char == "f":
                conds.append(f"type({obj}) is not float32")
                if not self.sizing:
                    # a float32 widens to a double exactly and packs back to the same bits,
                    # except a NaN, whose payload could change: its own bytes go over it after
                    x = w.fresh("x")
                    converts.append(f"{x} = float({obj})")
                    args[-1] = x
                    nans.append((x, obj, fmt[:-1]))
                continue
            if con is None:  # an IDENTIFIER's length: struct refuses one over 65,535
                continue
            if isinstance(con, IntEnumField):
                conds.append(f"type({obj}) not in {w.const(frozenset({int, con.enum_type}), 'INTS')}")
            elif self.sizing and not isinstance(con, Count):  # a count is a len(): an int >= 0
                conds.append(f"type({obj}) is not {'bytes' if char.endswith('s') else 'int'}")
            if self.sizing:
                if isinstance(con, Count):
                    bits = struct.calcsize("<" + char) * 8
                    conds.append(f"{obj} > {2**bits - 1}")
                elif char.endswith("s"):
                    conds.append(f"len({obj}) != {char[:-1]}")
                else:
                    bits = struct.calcsize("<" + char) * 8
                    lo, hi = (0, 2**bits - 1) if char.isupper() else (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1)
                    conds.append(f"not {lo} <= {obj} <= {hi}")
            elif char.endswith("s"):
                # struct pads or cuts a wrong length silently; construct refuses it
                conds.append(f"type({obj}) is not bytes or len({obj}) != {char[:-1]}")
        if conds:
            w.line(f"if {' or '.join(conds)}: raise Declined")
        for line in [*(before or ()), *converts]:
            w.line(line)
        if not args:
            return
        if self.sizing:
            self.sizes.append(struct.calcsize(fmt))
            return
        w.line(f"a({w.packer(fmt)}.pack({', '.join(args)}))")
        for x, obj, head in nans:
            w.line(f"if {x} != {x}: o[-1] = nan_bits(o[-1], {struct.calcsize(head)}, {obj})")

    def record(self, con: Record, obj: str, parent: Scope) -> None:
        w = self.w
        scope = Scope(_=parent, _root=parent["_root"], _parsing=parent["_parsing"], _params=parent["_params"])
        cls = w.const(con.cls, "CLS")
        w.line(f"if type({obj}) is not {cls}: raise Declined")
        fields = _fields(con.subcon)
        local: dict[str | None, str] = {}
        for name, sub in fields:
            if name and name in con.fields:
                local[name] = w.fresh("f")
        if len(local) > 1:  # the record's values in one call
            getter = w.const(operator.itemgetter(*local), "GET")
            w.line(f"{', '.join(local.values())}, = {getter}({obj}.__dict__)")
        for name, var in local.items() if len(local) == 1 else ():
            w.line(f"{var} = {obj}.__dict__[{name!r}]")
        for name, sub in fields:  # derived counts: the length of what they count
            inner = _unrenamed(sub.subcon) if isinstance(sub, Guard) else sub
            if isinstance(inner, Count):
                if _static_guard(sub, scope) is False:
                    local[name] = "None"
                    continue
                if isinstance(_static_guard(sub, scope), Code):
                    raise SchemaError("a count under a record-dependent condition")
                local[name] = w.fresh("c")
                w.line(f"{local[name]} = len({local[inner.of]})")
                self.lengths[local[name]] = local[inner.of]
            elif name and name not in local:
                raise SchemaError(f"field {name!r} is neither public nor a count")
        for name in local:
            scope[name] = Code(local[name]) if local[name] != "None" else None
        i = 0
        while i < len(fields):
            atoms, ident = _run_from(fields, i, scope)
            run: list[Any] = [(atom, local.get(name, "None")) for atom, (name, _) in zip(atoms, fields[i:])]
            conds = [f"{value} is not None" for (atom, value), (name, sub) in zip(run, fields[i:])
                     if atom == ("", None) and not _unrenamed(sub).derived]
            text, before = None, []  # build: an IDENTIFIER after the run; its length ends the run
            if not self.sizing and ident is not None:
                name = local[fields[i + len(run)][0]]
                text = w.fresh("b")
                conds.append(f"type({name}) is not str")
                before.append(f"{text} = {name}.encode('latin-1')")
                run.append(((_length_char(ident), None), f"len({text})"))
            if run:
                self.run(run, conds, before)
                if text is not None:
                    w.line(f"a({text})")  # the text's bytes follow its length
                i += len(run)
                continue
            name, sub = fields[i]
            self.value(sub, local[name], scope)
            i += 1

    def encode(self, obj: str) -> str:
        """Check and encode an IDENTIFIER's text (build); returns the local holding its bytes."""
        b = self.w.fresh("b")
        self.w.line(f"if type({obj}) is not str: raise Declined")
        self.w.line(f"{b} = {obj}.encode('latin-1')")
        return b


_BuildGen.rules.update({
    Record: lambda g, con, obj, scope: g.record(con, obj, scope),
    Guard: _BuildGen.guard,
    FormatField: _BuildGen.atom,
    IntEnumField: _BuildGen.atom,
    Count: _BuildGen.atom,
    Bytes: _BuildGen.atom,
    Float32: _BuildGen.float32,
    Identifier: _BuildGen.identifier,
    BulkArray: _BuildGen.bulk,
    type(GreedyBytes): _BuildGen.greedy,
    Items: _BuildGen.items,
    Switch: _BuildGen.switch,
    Unknown: _BuildGen.unknown,
    Magic: _BuildGen.magic,
    VersionField: _BuildGen.version,
})


# --------------------------------------------------------------------------------------------
# the generated module


def _nan_bits(packed: bytes, at: int, value: np.float32) -> bytes:
    """``packed`` with a NaN's own four bytes at ``at``: ``struct`` packs a FLOAT through a
    double, which may change a NaN's payload."""
    return packed[:at] + value.tobytes() + packed[at + 4:]


_GLOBALS = {
    "Declined": Declined,
    "join": b"".join,
    "nan_bits": _nan_bits,
    "ndarray": np.ndarray,
    "float32": np.float32,
    "F32": np.dtype("<f4"),
    "ListContainer": ListContainer,
    "new": object.__new__,
}


class FastCodec:
    """Generated functions for one version: ``parse`` (for one set of parse options), ``build``
    and ``size``. ``parse`` is generated here; ``build`` and ``size`` on first use, so that a
    command that only reads (``sod info``) does not pay for writing code it never runs.
    ``source`` keeps the generated text of each function made so far, for reading and for tests."""

    def __init__(self, schema: Record, version: str, params: dict[str, Any] | None = None) -> None:
        self.version = version
        self.source: dict[str, str] = {}
        self._schema = resolve(schema, version)
        self._root = {"version": version}
        w = _Writer()
        scope = Scope(_root=self._root, _parsing=True, _params=dict(params or {}))
        w.line("p = 0")
        w.line("b = bytearray(d)")  # the arrays' memory: one copy of the data, writable
        w.line("t = d.decode('latin-1')")  # the texts: slices of the data read once as latin-1
        gen = _ParseGen(w)
        result = gen.value(self._schema, scope)
        gen.flush()
        w.line(f"return {result}, p")
        self.parse: Callable[[bytes], tuple[Any, int]] = self._define("parse", "d", w)

    @functools.cached_property
    def build(self) -> Callable[[Any], bytes]:
        return self._writer(sizing=False)

    @functools.cached_property
    def size(self) -> Callable[[Any], int]:
        return self._writer(sizing=True)

    def _writer(self, sizing: bool):
        w = _Writer()
        scope = Scope(_root=self._root, _parsing=False, _params={})
        w.line("n = 0" if sizing else "o = []")
        if not sizing:
            w.line("a = o.append")
        gen = _BuildGen(w, sizing)
        gen.value(self._schema, "obj", scope)
        gen.flush()
        w.line("return n" if sizing else "return join(o)")
        return self._define("size" if sizing else "build", "obj", w)

    def _define(self, name: str, arg: str, w: _Writer):
        source = f"def {name}({arg}):\n" + "\n".join(w.lines) + "\n"
        self.source[name] = source
        namespace = dict(_GLOBALS, **w.consts)
        exec(compile(source, f"<sodschema fast {name} {self.version}>", "exec"), namespace)
        return namespace[name]


ENABLED: bool = os.environ.get("SODSCHEMA_FASTPATH", "1").strip().lower() not in ("0", "no", "off", "false")
"""Whether the codec tries the generated code first. ``SODSCHEMA_FASTPATH=0`` in the
environment (read at import) or ``sodschema.codec.fastpath.ENABLED = False`` at run time makes
every parse, build and sizeof run the interpreted schema only: the escape hatch."""

_CACHE: dict[tuple, tuple[Record, FastCodec | None]] = {}
"""Generated codecs by (schema id, version, options); the schema is kept so its id stays its own."""


def _default_schema() -> Record:
    from ..format.schema import SOD

    return SOD


def compiled(version: Any, schema: Record | None = None, **params: Any) -> FastCodec | None:
    """The generated codec of ``schema`` (default: :data:`sodschema.format.schema.SOD`) for a
    supported version name and parse options, made on first use and then kept; ``None``
    when the version is not supported. A block the generator has no rule for is a
    :class:`~sodschema.format.walk.SchemaError`, raised here (the parse code is generated here,
    build and size on their first use), never a silent slow path."""
    if type(version) is not str:
        return None
    if schema is None:
        schema = _default_schema()
    key = (id(schema), version, *sorted(params.items()))
    try:
        return _CACHE[key][1]
    except KeyError:
        pass
    codec = FastCodec(schema, version, params) if version in supported() else None
    _CACHE[key] = (schema, codec)
    return codec


def parse(data: bytes, schema: Record | None = None, **params: Any):
    """The generated parse of ``data`` (bytes) with parse options ``params`` (``trailing=``);
    raises :class:`Declined` (or any other exception) where it does not take the input."""
    if schema is None:
        schema = _default_schema()
    row = version_in(data, schema)
    codec = compiled(row.name if row is not None else None, schema, **params)
    if codec is None:
        raise Declined
    sod, end = codec.parse(data)
    if end != len(data):
        raise Declined
    return sod


def build(sod, schema: Record | None = None) -> bytes:
    """The generated build of ``sod``; raises :class:`Declined` (or anything) if not taken."""
    codec = compiled(getattr(sod, "version", None), schema, trailing="error")
    if codec is None:
        raise Declined
    return codec.build(sod)


def sizeof(sod, schema: Record | None = None) -> int:
    """The generated size of ``sod``; raises :class:`Declined` (or anything) if not taken."""
    codec = compiled(getattr(sod, "version", None), schema, trailing="error")
    if codec is None:
        raise Declined
    return codec.size(sod)
