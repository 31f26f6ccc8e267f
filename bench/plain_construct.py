"""Baseline (b): the schema as plain construct, with no bulk arrays and no compilation.

Derived by walking :data:`sodschema.format.schema.SOD`, not written out again: every sodschema
building block becomes the stock construct class a first construct version would use, so
the layout is the same one and only the machinery differs.

* ``BulkArray`` of VECTOR3, FACE, MATRIX34 ... -> nested ``Array`` of ``Float32l`` / ``Int16ul``
  (one construct call per number),
* ``Float32`` -> ``Float32l``, IDENTIFIER -> ``PascalString(Int16ul, "latin-1")``,
* ``Items`` -> ``Array``, ``Count`` -> ``Rebuild(len_(this.x))``, ``Guard`` -> ``If``,
  ``ByVersion`` -> ``IfThenElse`` on each case's version set,
  ``Unknown`` -> ``Error``, ``Magic`` -> ``Select`` of ``Const``,
* records and enumerations stay plain ``Container`` and int (no dataclasses, no adapters);
  the version field keeps its table lookup, since the schema's conditions name versions.

Parsing gives nested Containers and lists of Python floats; nothing is ever ``compile()``-d.
"""

from __future__ import annotations

import numpy as np
from construct import (
    Array,
    Bytes,
    Const,
    Error,
    FormatField,
    GreedyBytes,
    If,
    IfThenElse,
    PascalString,
    Rebuild,
    Renamed,
    Select,
    Struct,
    Switch,
    len_,
    this,
)

from sodschema.format.hints import Hinted
from sodschema.format.blocks import (
    BulkArray,
    ByVersion,
    Count,
    Float32,
    Guard,
    IntEnumField,
    Items,
    Magic,
    Unknown,
    VersionField,
    Identifier,
)
from sodschema.format.records import Record
from sodschema.format.schema import SOD

__all__ = ["plain", "PLAIN_SOD"]


def _number(dtype: np.dtype):
    """The construct number field of one array element (``<f4`` -> Float32l, ``<u2`` -> Int16ul)."""
    return FormatField("<", dtype.char)


def plain(con):
    """The plain-construct counterpart of one schema construct (recursively)."""
    if isinstance(con, Hinted):
        return plain(con.subcon)
    if isinstance(con, Renamed):
        return Renamed(plain(con.subcon), newname=con.name)
    if isinstance(con, Record):
        return plain(con.subcon)
    if isinstance(con, Struct):
        return Struct(*(plain(sc) for sc in con.subcons))
    if isinstance(con, BulkArray):
        item = _number(con.spec.dtype)
        for dim in reversed(con.spec.item_shape):
            item = Array(dim, item)
        return item if con.count is None else Array(con.count, item)
    if isinstance(con, Float32):
        return FormatField("<", "f")
    if isinstance(con, IntEnumField):
        return plain(con.subcon)
    if isinstance(con, Identifier):
        return PascalString(con.length_field, con.encoding)
    if isinstance(con, Items):
        return Array(con.count, plain(con.subcon))
    if isinstance(con, Count):
        return Rebuild(plain(con.subcon), len_(this[con.of]))
    if isinstance(con, Guard):
        return If(con.condition, plain(con.subcon))
    if isinstance(con, ByVersion):
        chosen = plain(con.default)
        for versions, case in reversed(con.cases):
            chosen = IfThenElse(versions, plain(case), chosen)
        return chosen
    if isinstance(con, Switch):
        return Switch(con.keyfunc, {k: plain(v) for k, v in con.cases.items()}, default=plain(con.default))
    if isinstance(con, Unknown):
        return Error
    if isinstance(con, Magic):
        return Select(*(Const(v) for v in con.values))
    if isinstance(con, VersionField):
        return con
    if isinstance(con, (FormatField, Bytes)) or con is GreedyBytes:
        return con
    raise TypeError(f"no plain-construct counterpart for {type(con).__name__}")


PLAIN_SOD = plain(SOD)
"""The whole file as plain construct."""
