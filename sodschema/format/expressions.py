"""One translator of the schema's ``this.`` expressions, with three outputs.

Python source (:func:`expr_python`, for the generated fast path), Kaitai (:func:`expr_kaitai`)
and words (:func:`expr_words`, for the docs); :func:`path_of` reads a ``this.`` path. Only
the expressions of the vocabulary translate (``this.`` paths and operators, version sets,
parse options); anything else is a :class:`~sodschema.format.vocabulary.SchemaError`.

>>> from construct import this
>>> expr_words(this.vertex_count == 3), path_of(this._.vertex_count)
('vertex_count == 3', ('_', 'vertex_count'))
"""

from __future__ import annotations

import enum
import operator
import re
from typing import Any, Callable

from construct.expr import BinExpr, Path, UniExpr

from .blocks import OptIn
from .versions import VersionSet, supported, version_named
from .vocabulary import SchemaError

__all__ = ["path_of", "Code", "Scope", "source", "expr_python", "EnumOf", "expr_words", "kaitai_name",
           "expr_kaitai"]


class _Keys:
    def __init__(self, keys: tuple = ()) -> None:
        self.keys = keys

    def __getitem__(self, key: Any) -> "_Keys":
        return _Keys((*self.keys, key))


def path_of(expr: Any) -> tuple[str, ...] | None:
    """The names of a ``this.`` path (``this._.vertex_count`` -> ``("_", "vertex_count")``);
    None for anything else. Read by calling the path on a recorder, its public behaviour."""
    if type(expr) is not Path:
        return None
    got = expr(_Keys())
    return got.keys if isinstance(got, _Keys) else None


_PYTHON_OPS = {
    operator.eq: "==", operator.ne: "!=", operator.lt: "<", operator.le: "<=",
    operator.gt: ">", operator.ge: ">=", operator.add: "+", operator.sub: "-",
    operator.mul: "*", operator.floordiv: "//", operator.mod: "%",
    operator.and_: "&", operator.or_: "|", operator.xor: "^",
}
_PYTHON_UNARY = {operator.neg: "-", operator.not_: "not ", operator.inv: "~"}
_WORD_OPS = {operator.eq: "==", operator.ne: "!=", operator.lt: "<", operator.le: "<=",
             operator.gt: ">", operator.ge: ">=", operator.and_: "and", operator.or_: "or"}
_KAITAI_OPS = dict(_WORD_OPS)


class Code:
    """A value known only at run time, as Python source (a local, or an expression)."""

    def __init__(self, src: str) -> None:
        self.src = src


class Scope(dict):
    """What an expression sees when translated to Python: the record's fields as static
    values or :class:`Code`, ``_`` the enclosing scope, ``_root`` (the version name),
    ``_parsing`` and ``_params`` (the parse options). A name it does not hold is a
    :class:`SchemaError`."""

    def __missing__(self, key: Any) -> Any:
        raise SchemaError(f"an expression reads {key!r}, which is not known where it is used")


def _literal(value: Any) -> str:
    if type(value) in (int, bool, str, bytes, float) or value is None:
        return repr(value)
    raise SchemaError(f"constant {value!r} in an expression")


def source(value: Any) -> str:
    """Python source of a translated value: a :class:`Code`'s text or a literal."""
    return value.src if isinstance(value, Code) else _literal(value)


def expr_python(expr: Any, scope: Scope) -> Any:
    """``expr`` over ``scope``: a static bool or int where it is decided, else :class:`Code`.

    Only the expressions of the vocabulary translate (``this.`` paths and operators, version
    sets, parse options); anything else is a :class:`SchemaError`.
    """
    if type(expr) in (int, bool):
        return expr
    if isinstance(expr, VersionSet):
        return scope["_root"]["version"] in expr.names
    if isinstance(expr, OptIn):
        if scope["_parsing"]:
            return scope["_params"].get(expr.option) == expr.value
        held = scope[expr.name]
        return False if held is None else Code(f"({held.src} is not None)")
    parts = path_of(expr)
    if parts is not None:
        value: Any = scope
        for part in parts:
            if not isinstance(value, dict):
                raise SchemaError(f"path {expr!r}")
            value = value[part]
        if isinstance(value, (Code, dict)) or type(value) in (int, bool, str):
            return value
        raise SchemaError(f"path {expr!r} gives {value!r}")
    if type(expr) is BinExpr and expr.op in _PYTHON_OPS:
        lhs, rhs = expr_python(expr.lhs, scope), expr_python(expr.rhs, scope)
        if not isinstance(lhs, Code) and not isinstance(rhs, Code):
            return expr.op(lhs, rhs)
        return Code(f"({source(lhs)} {_PYTHON_OPS[expr.op]} {source(rhs)})")
    if type(expr) is UniExpr and expr.op in _PYTHON_UNARY:
        operand = expr_python(expr.operand, scope)
        if not isinstance(operand, Code):
            return expr.op(operand)
        return Code(f"({_PYTHON_UNARY[expr.op]}{operand.src})")
    raise SchemaError(f"no Python translation of the expression {expr!r}")


EnumOf = Callable[[str], "type[enum.IntEnum] | None"]


def expr_words(expr: Any, enum_of: EnumOf | None = None) -> str:
    """``expr`` in plain words: ``this.vertex_count`` -> ``vertex_count``, ``node_type == 1
    (MESH)``, ``version 1.9 and later``. ``enum_of(name)`` names the enumeration of a field."""
    parts = path_of(expr)
    if parts is not None:
        return ".".join(parts)
    if isinstance(expr, BinExpr):
        lhs, rhs = expr_words(expr.lhs, enum_of), expr_words(expr.rhs, enum_of)
        text = f"{lhs} {_WORD_OPS.get(expr.op, str(expr.op))} {rhs}"
        enum_type = enum_of(lhs) if enum_of is not None and path_of(expr.lhs) is not None else None
        if enum_type is not None and isinstance(expr.rhs, int):
            try:
                text += f" ({enum_type(expr.rhs).name})"
            except ValueError:
                pass
        return text
    if isinstance(expr, VersionSet):
        return f"version {expr.describe()}"
    if isinstance(expr, OptIn):
        return f"only when parsed with {expr.option}={expr.value!r}"
    return str(expr)


def kaitai_name(name: str) -> str:
    """``LIGHTING_MATERIAL`` / ``LightingModel`` -> ``lighting_material`` / ``lighting_model``."""
    return re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", name).lower()


def _kaitai_versions(versions: VersionSet, bits: str) -> str:
    """A version set as comparisons of the version bits, one range per run of versions
    (positive float32 bit patterns sort like the floats)."""
    names = versions.supported()
    order = supported()
    if not names:
        return "false"
    runs: list[list[str]] = []
    for name in order:
        if name in names:
            if runs and runs[-1][-1] == order[order.index(name) - 1]:
                runs[-1].append(name)
            else:
                runs.append([name])
    parts = []
    for run in runs:
        bounds = []
        if run[0] != order[0]:
            bounds.append(f"{bits} >= 0x{version_named(run[0]).bits:08x}")
        if run[-1] != order[-1]:
            bounds.append(f"{bits} <= 0x{version_named(run[-1]).bits:08x}")
        parts.append(" and ".join(bounds) if bounds else "true")
    return " or ".join(f"({p})" if len(parts) > 1 and " and " in p else p for p in parts)


def expr_kaitai(expr: Any, enum_of: EnumOf | None = None, *, version_bits: str) -> str:
    """``expr`` as a Kaitai expression: ``_`` is ``_parent``, an enum value its ``enum::member``,
    a version set comparisons of ``version_bits`` (where the spec reads the version's raw
    bits). A :class:`SchemaError` where Kaitai has no translation."""
    if isinstance(expr, VersionSet):
        return _kaitai_versions(expr, version_bits)
    parts = path_of(expr)
    if parts is not None:
        return ".".join("_parent" if part == "_" else part for part in parts)
    if isinstance(expr, BinExpr):
        op = _KAITAI_OPS.get(expr.op)
        if op is None:
            raise SchemaError(f"no Kaitai operator for {expr_words(expr)}")
        lhs = expr_kaitai(expr.lhs, enum_of, version_bits=version_bits)
        rhs = expr_kaitai(expr.rhs, enum_of, version_bits=version_bits)
        enum_type = enum_of(lhs) if enum_of is not None and path_of(expr.lhs) is not None else None
        if enum_type is not None and isinstance(expr.rhs, int):
            rhs = f"{kaitai_name(enum_type.__name__)}::{enum_type(expr.rhs).name.lower()}"
        return f"{lhs} {op} {rhs}"
    if isinstance(expr, bool):
        return "true" if expr else "false"
    if isinstance(expr, int):
        return str(expr)
    raise SchemaError(f"no Kaitai expression for {expr!r}")
