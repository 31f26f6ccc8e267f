"""The fast path's parse generator: the source of ``parse(d) -> (record, end)`` for one version,
written from the version's resolved schema (see :mod:`sodschema.codec.fastpath`)."""

from __future__ import annotations

import struct
import weakref
from typing import Any, Callable

import numpy as np
from construct import Bytes, FormatField, GreedyBytes, Switch

from ..format.blocks import BulkArray, Count, Float32, Guard, Identifier, IntEnumField, Items, Magic, Unknown, VersionField
from ..format.records import Record
from ..format.walk import Block, Code, SchemaError, Scope, Walker, expr_python, source
from .fastcode import Writer, field_atom, fields_of, length_char, run_from, switch_chain


F32 = np.dtype("<f4")
"""The dtype of a FLOAT read on its own (its value a float32 scalar)."""


class ParseGen(Walker):
    """Source of ``parse(d) -> (record, end)`` for one version. ``d`` is bytes; ``p`` the position.

    Reads of known size in a row advance ``p`` once: each reads at ``p + k``, ``k`` the sizes
    before it (:meth:`at`), and :meth:`flush` adds them up before anything of a size known only
    at run time, a branch or a loop, and at the end of each branch and loop body.
    """

    name = "fast parse"
    resolved = True

    def __init__(self, w: Writer) -> None:
        self.w = w
        self.k = 0
        self.top = len(w.lines)  # where :meth:`declare_views` puts the views it names
        self.views: dict[tuple[str, tuple[int, ...]], tuple[str, int, tuple[int, ...]]] = {}

    def view(self, dtype, item_shape: tuple[int, ...]) -> str:
        """The local naming a view of ``b`` whose entry ``i`` is the item of ``dtype`` and
        ``item_shape`` at byte ``i`` (strides of one byte on its first axis): an item at
        ``q`` is ``view[q]``, ``n`` of them in a row ``view[q:q + n * size:size]``, each a
        view of its own region of ``b``, where ``ndarray(shape, dtype, b, q)`` costs about
        twice as much. The slice of a run that passes the end of the data comes out short,
        as a text does (see :meth:`text`): ``p`` then passes the end, and the parse declines.
        """
        dt = self.w.const(dtype, "DT")
        key = (dt, tuple(item_shape))
        if key not in self.views:
            strides = [dtype.itemsize]
            for n in reversed(item_shape[1:]):
                strides.insert(0, strides[0] * n)
            size = dtype.itemsize * int(np.prod(item_shape, dtype=np.int64))
            self.views[key] = (self.w.fresh("w"), size, tuple(strides[:len(item_shape)]))
        return self.views[key][0]

    def declare_views(self) -> None:
        """Insert, where the parse starts, the views :meth:`view` named."""
        if not self.views:
            return
        n = self.w.fresh("n")
        lines = [f"    {n} = len(b)"]
        for (dt, shape), (name, size, strides) in self.views.items():
            items = f"{n} - {size - 1} if {n} > {size - 1} else 0" if size > 1 else n
            dims = ", ".join([items, *map(str, shape)])
            lines.append(f"    {name} = ndarray(({dims},), {dt}, b, 0, {(1, *strides)!r})")
        self.w.lines[self.top:self.top] = lines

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
        atom = field_atom(con, scope, floats=True)
        if atom is None:
            raise SchemaError(f"a {type(con).__name__} of no fixed size")
        return self.run([atom], scope)[0]

    def identifier(self, con: Identifier, scope: Scope) -> str:
        w = self.w
        char = length_char(con)
        n = w.fresh("n")
        w.line(f"{n} = {w.packer('<' + char)}.unpack_from(d, {self.at()})[0]")
        self.k += con.length_field.sizeof()
        return self.text(n)

    def bulk(self, con: BulkArray, scope: Scope) -> str:
        w = self.w
        out = w.fresh("v")
        spec = con.spec
        # a view of ``b``, the parse's one writable copy of the data: each array its own
        # region of it, so writing one changes no other
        items = self.view(spec.dtype, spec.item_shape)
        if con.count is None:
            w.line(f"{out} = {items}[{self.at()}]")
            self.k += spec.item_size
        else:
            count = source(expr_python(con.count, scope))
            q = w.fresh("q")
            w.line(f"{q} = {self.at()}")
            w.line(f"p = {q} + {count} * {spec.item_size}")
            w.line(f"{out} = {items}[{q}:p:{spec.item_size}]")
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
        switch_chain(self.w, con, scope, case)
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
        out, q = w.fresh("v"), w.fresh("q")
        # where the text starts, then its end as the new p: two additions where the slice
        # and the move of p apart took four
        w.line(f"{q} = {self.at()}")
        w.line(f"p = {q} + {length}")
        w.line(f"{out} = t[{q}:p]")  # t: the data as latin-1, a character per byte
        self.k = 0
        return out

    def run(self, atoms, scope) -> list[str]:
        """One ``struct`` call for consecutive integer fields; enum values mapped after. A
        FLOAT is skipped by the call (``struct`` would widen it to a double, a NaN's payload
        with it) and taken as a float32 of its own bytes from a view (:meth:`view`)."""
        w = self.w
        chars = ["4x" if char == "f" else char for char, _ in atoms]
        fmt = "<" + "".join(chars)
        names = []
        for char, con in atoms:
            names.append(w.fresh("v" if char == "f" else "i") if char else "None")
        real = [n for c, n in zip(chars, names) if n != "None" and c != "4x"]
        start = self.k
        if real:
            w.line(f"{', '.join(real)}, = {w.packer(fmt)}.unpack_from(d, {self.at()})")
        self.k += struct.calcsize(fmt)
        for k, ((char, con), name) in enumerate(zip(atoms, names)):
            if isinstance(con, IntEnumField):
                w.line(f"{name} = {w.const(con.members, 'ENUM')}.get({name}, {name})")
            elif char == "f":
                at = start + struct.calcsize("<" + "".join(chars[:k]))
                w.line(f"{name} = {self.view(F32, ())}[{f'p + {at}' if at else 'p'}]")
        return names

    def record(self, con: Record, parent: Scope) -> str:
        w = self.w
        scope = Scope(_=parent, _root=parent["_root"], _parsing=parent["_parsing"], _params=parent["_params"])
        fields = fields_of(con.subcon)
        values: dict[str, str] = {}
        i = 0
        while i < len(fields):
            run, ident = run_from(fields, i, scope)
            # an IDENTIFIER after the run: the run reads its length too, then its text follows
            text = ident is not None
            if ident is not None:
                run.append((length_char(ident), None))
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
        # the record made without its constructor, nor its class's __setattr__: its fields
        # set in field order, as the constructor sets them, on an object of a plain class of
        # the same layout, which then becomes the record's class (see ``stand_in``); where
        # the class allows no stand-in, its dict filled key by key
        out = w.fresh("r")
        plain = stand_in(con.cls, con.fields)
        if plain is not None:
            w.line(f"{out} = {w.const(plain, 'PLAIN')}()")
            for name in con.fields:
                w.line(f"{out}.{name} = {values[name]}")
            w.line(f"{out}.__class__ = {w.const(con.cls, 'CLS')}")
            return out
        fill = w.fresh("rd")
        w.line(f"{out} = new({w.const(con.cls, 'CLS')})")
        w.line(f"{fill} = {out}.__dict__")
        for name in con.fields:
            w.line(f"{fill}[{name!r}] = {values[name]}")
        return out


_STAND_INS: "weakref.WeakKeyDictionary[type, type | None]" = weakref.WeakKeyDictionary()


def stand_in(cls: type, fields: list[str]) -> type | None:
    """A plain class (no ``__setattr__``, no attributes of its own) whose objects can become
    ``cls`` objects by assigning ``__class__``: the generated parse sets a record's fields on
    one of those, each a plain attribute store, then assigns the class, in less time than
    filling the record's dict key by key (an attribute store on ``cls`` itself would run its
    ``__setattr__``). ``None`` where Python refuses the assignment (another layout, as one
    with slots) or a field would not be a plain instance attribute of it."""
    if cls not in _STAND_INS:
        plain = type(cls.__name__, (), {"__module__": __name__, "__qualname__": f"stand_in({cls.__qualname__})"})
        try:
            probe = plain()
            probe.__class__ = cls
            fits = True
        except TypeError:
            fits = False
        _STAND_INS[cls] = plain if fits else None
    made = _STAND_INS[cls]
    if made is None or any(not name.isidentifier() or hasattr(made, name) for name in fields):
        return None
    return made


ParseGen.rules.update({
    Record: lambda g, con, scope: g.record(con, scope),
    Guard: ParseGen.guard,
    FormatField: ParseGen.atom,
    IntEnumField: ParseGen.atom,
    Count: ParseGen.atom,
    Bytes: ParseGen.atom,
    Float32: ParseGen.atom,
    Identifier: ParseGen.identifier,
    BulkArray: ParseGen.bulk,
    type(GreedyBytes): ParseGen.greedy,
    Items: ParseGen.items,
    Switch: ParseGen.switch,
    Unknown: ParseGen.unknown,
    Magic: ParseGen.magic,
    VersionField: ParseGen.version,
})
