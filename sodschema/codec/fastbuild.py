"""The fast path's build and sizeof generator: the source of ``build(obj) -> bytes`` and
``size(obj) -> int`` for one version, from the version's resolved schema, with the same checks
(see :mod:`sodschema.codec.fastpath`)."""

from __future__ import annotations

import operator
import struct
from typing import Any, Callable

from construct import Bytes, FormatField, GreedyBytes, Switch

from ..format.blocks import BulkArray, Count, Float32, Guard, Identifier, IntEnumField, Items, Magic, Unknown, VersionField
from ..format.records import Record
from ..format.walk import Block, Code, SchemaError, Scope, Walker, expr_python, source
from .fastcode import LISTS, Writer, field_atom, fields_of, length_char, run_from, static_guard, switch_chain, unrenamed


def latin1(text: str) -> str:
    """The expression of the latin-1 bytes of the str ``text``: an ASCII text's are its UTF-8
    bytes, which ``encode()`` gives without looking an encoding up by its name."""
    return f"{text}.encode() if {text}.isascii() else {text}.encode('latin-1')"


_TABLES: dict[str, tuple[bytes, ...]] = {}
"""A ``struct`` character -> the bytes of the values 0 to 255 in that format (see ``small``)."""
_UNSIGNED = frozenset("BHILQ")


def _bounds(char: str) -> tuple[int, int]:
    """The least and the greatest value of the ``struct`` integer format ``char``."""
    bits = struct.calcsize("<" + char) * 8
    return (0, 2**bits - 1) if char.isupper() else (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1)


def shape_test(obj: str, count: str | None, item: tuple[int, ...], counted: bool) -> str:
    """The test that the array ``obj`` (of the right type and dtype) has not the shape
    ``(count, *item)`` (``item`` alone where ``count`` is ``None``); ``counted``: ``count`` is
    ``len(obj)`` itself. An array's ``shape`` is a new tuple at each access, its ``ndim``, ``size``
    and ``len()`` are numbers, several times cheaper (callgrind), so the shapes of one or two
    axes are fixed by those: ``ndim`` says the axes, ``len()`` the first one and ``size`` the
    second, except where the first is 0 (then ``size`` is 0 whatever the second), which the
    shape itself decides. Deeper shapes are compared whole."""
    if count is None:
        if len(item) == 1:
            return f"{obj}.ndim != 1 or len({obj}) != {item[0]}"
        return f"{obj}.shape != {item!r}"
    count = count if count.isidentifier() else f"({count})"
    first = "" if counted else f" or len({obj}) != {count}"
    if not item:
        return f"{obj}.ndim != 1{first}"
    if len(item) == 1:
        return (f"{obj}.ndim != 2{first} or {obj}.size != {count} * {item[0]}"
                f" or not {count} and {obj}.shape != (0, {item[0]})")
    return f"{obj}.shape != ({', '.join([count, *map(str, item)])},)"


class BuildGen(Walker):
    """Source of ``build(obj) -> bytes`` (``sizing=False``) or ``size(obj) -> int``.

    Build appends the pieces of the output to the list ``o`` (through ``a``, its append),
    arrays as they are (their buffers), and joins them once at the end; sizeof adds to ``n``
    the sizes it gathers (:meth:`flush`): one sum per record part, and the sizes a list's
    items always have multiplied by its length, outside the loop. Both check the same things:
    exact types, the exact dtype object, shapes, ``None`` exactly where a field is absent.
    Build writes a length or count under 256 from a table of its bytes (:meth:`small`) and an
    ASCII text's bytes by ``encode()`` (:func:`latin1`), each cheaper than the general call.
    """

    name = "fast build and sizeof"
    resolved = True

    def __init__(self, w: Writer, sizing: bool) -> None:
        self.w = w
        self.sizing = sizing
        self.lengths: dict[str, str] = {}
        """Count locals made as ``len(x)``: count -> x."""
        self.sizes: list[int | str] = []
        """sizeof: the sizes since ``n`` last grew, numbers and Python expressions."""
        self.packs: dict[str, str] = {}
        """build: a ``struct`` format -> the global name of its bound ``pack``."""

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

    def pack(self, fmt: str) -> str:
        """The global name of the bound ``pack`` of the ``struct`` format ``fmt`` (a call of it
        skips the method lookup a ``Struct(...).pack(...)`` does each time)."""
        if fmt not in self.packs:
            self.packs[fmt] = self.w.const(struct.Struct(fmt).pack, "P")
        return self.packs[fmt]

    def small(self, char: str, value: str, natural: bool) -> str:
        """The bytes of one unsigned integer field of format ``char`` holding ``value`` (an
        exact ``int``; ``natural``: known not negative, a length), looked up in a table of the
        first 256 values' bytes where it is one of them, else packed: a table lookup costs a
        fraction of a ``struct`` call, and most lengths and counts are small. The table gives
        what ``struct`` gives; a value out of the field's range still goes to ``struct``,
        which refuses it. ``value`` is evaluated once (a name, or bound to one here)."""
        table = self.w.const(_TABLES.setdefault(char, tuple(struct.pack("<" + char, i) for i in range(256))), "T")
        if not value.isidentifier():
            v = self.w.fresh("v")
            value, test = v, f"({v} := {value})"
        else:
            test = value
        low = "" if natural else "0 <= "
        return f"{table}[{value}] if {low}{test} < 256 else {self.pack('<' + char)}({value})"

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
        atom = field_atom(con, scope)
        if atom is None:
            raise SchemaError(f"a {type(con).__name__} of no fixed size")
        self.run([(atom, obj)])

    def identifier(self, con: Identifier, obj: str, scope: Scope) -> None:
        w = self.w
        char = length_char(con)
        if self.sizing:
            # latin-1 is a byte per character: the text's length is its size, once it is known
            # to encode (an ASCII text does; another is encoded, which fails where build fails)
            n = w.fresh("l")  # the length, measured once for the check and the size
            w.line(f"if type({obj}) is not str or ({n} := len({obj})) > {con.max_length}"
                   f" or not {obj}.isascii() and not {obj}.encode('latin-1'): raise Declined")
            self.sizes += [con.length_field.sizeof(), n]
            return
        b = self.encode(obj)  # struct refuses a length the field cannot hold
        w.line(f"a({self.small(char, f'len({b})', True)})")
        w.line(f"a({b})")

    def bulk(self, con: BulkArray, obj: str, scope: Scope) -> None:
        w = self.w
        spec = con.spec
        dt = w.const(spec.dtype, "DT")
        size: int | str = spec.item_size  # of an array of exactly this dtype and shape
        if con.count is None:
            shape = shape_test(obj, None, spec.item_shape, False)
        else:
            count = source(expr_python(con.count, scope))
            shape = shape_test(obj, count, spec.item_shape, self.lengths.get(count) == obj)
            size = f"{count} * {spec.item_size}" if count.isidentifier() else f"({count}) * {spec.item_size}"
        w.line(f"if type({obj}) is not ndarray or {obj}.dtype is not {dt} or {shape}: raise Declined")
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
        w.line(f"if type({obj}) not in {w.const(LISTS, 'LISTS')}: raise Declined")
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

        switch_chain(self.w, con, scope, case)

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
        exact: bool | None = None  # the last value: a len() (True), a checked int (False), else None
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
            # a len() (an IDENTIFIER's length, a count), or an int this code checks, or neither
            exact = True if con is None or isinstance(con, Count) else False if isinstance(con, IntEnumField) else None
            if con is None:  # an IDENTIFIER's length: struct refuses one over 65,535
                continue
            if self.sizing and isinstance(con, IntEnumField) and not char.endswith("s"):
                conds.append(self.enum_in_range(char, con, obj))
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
                    lo, hi = _bounds(char)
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
        if len(args) == 1 and fmt[1:] in _UNSIGNED and exact is not None:
            w.line(f"a({self.small(fmt[1:], args[0], exact)})")  # a length, a count or a checked enum
            return
        w.line(f"a({self.pack(fmt)}({', '.join(args)}))")
        for x, obj, head in nans:
            w.line(f"if {x} != {x}: o[-1] = nan_bits(o[-1], {struct.calcsize(head)}, {obj})")

    def enum_in_range(self, char: str, con: IntEnumField, obj: str) -> str:
        """sizeof: the test that ``obj``, the value of an enumerated integer field of format
        ``char``, is not what build takes: neither a member of the enum nor an int, or out of
        the field's range. Where every member fits the field (the usual case), a member needs
        no range check, and the test is one ``type()`` call for it (what parse gives) where
        the membership test and the member test were two."""
        w = self.w
        lo, hi = _bounds(char)
        if all(lo <= int(m) <= hi for m in con.enum_type):
            return f"type({obj}) is not {w.const(con.enum_type, 'ENUM')} and (type({obj}) is not int or not {lo} <= {obj} <= {hi})"
        ints = w.const(frozenset({int, con.enum_type}), "INTS")
        return f"type({obj}) not in {ints} or not {lo} <= {obj} <= {hi}"

    def record(self, con: Record, obj: str, parent: Scope) -> None:
        w = self.w
        scope = Scope(_=parent, _root=parent["_root"], _parsing=parent["_parsing"], _params=parent["_params"])
        cls = w.const(con.cls, "CLS")
        w.line(f"if type({obj}) is not {cls}: raise Declined")
        fields = fields_of(con.subcon)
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
            inner = unrenamed(sub.subcon) if isinstance(sub, Guard) else sub
            if isinstance(inner, Count):
                if static_guard(sub, scope) is False:
                    local[name] = "None"
                    continue
                if isinstance(static_guard(sub, scope), Code):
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
            atoms, ident = run_from(fields, i, scope)
            run: list[Any] = [(atom, local.get(name, "None")) for atom, (name, _) in zip(atoms, fields[i:])]
            conds = [f"{value} is not None" for (atom, value), (name, sub) in zip(run, fields[i:])
                     if atom == ("", None) and not unrenamed(sub).derived]
            text, before = None, []  # build: an IDENTIFIER after the run; its length ends the run
            if not self.sizing and ident is not None:
                name = local[fields[i + len(run)][0]]
                text = w.fresh("b")
                conds.append(f"type({name}) is not str")
                before.append(f"{text} = {latin1(name)}")
                run.append(((length_char(ident), None), f"len({text})"))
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
        self.w.line(f"{b} = {latin1(obj)}")
        return b


BuildGen.rules.update({
    Record: lambda g, con, obj, scope: g.record(con, obj, scope),
    Guard: BuildGen.guard,
    FormatField: BuildGen.atom,
    IntEnumField: BuildGen.atom,
    Count: BuildGen.atom,
    Bytes: BuildGen.atom,
    Float32: BuildGen.float32,
    Identifier: BuildGen.identifier,
    BulkArray: BuildGen.bulk,
    type(GreedyBytes): BuildGen.greedy,
    Items: BuildGen.items,
    Switch: BuildGen.switch,
    Unknown: BuildGen.unknown,
    Magic: BuildGen.magic,
    VersionField: BuildGen.version,
})
