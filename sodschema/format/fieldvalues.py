"""What a record's fields hold, whatever the record: the :data:`DEFAULT` marker of a field whose
default the schema declares (and :data:`DEFAULTED`, where a record remembers the defaults it
took), equality by value and by bits (:func:`same_value`), how a value assigned to a field
becomes the format's type (:func:`coercion`) and the default declared beside a field
(:func:`declared_default`). :mod:`sodschema.format.records` builds records on them.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from construct import Switch, evaluate

from .blocks import ArraySpec, BulkArray, ByVersion, Float32, look_through

__all__ = ["DEFAULT", "DEFAULTED", "coercion", "declared_default", "same_value"]


DEFAULTED = "_defaulted"
"""The key under which a record remembers the fields that took a version's default (and the
value taken), so that a record made on its own and then put in a file of another version takes
that version's default instead (a lighting model's byte, a 16-FLOAT transform)."""


class _Default:
    """The marker of a model field whose default the schema declares (see :data:`DEFAULT`)."""

    _instance = None

    def __new__(cls):
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "DEFAULT"

    def __reduce__(self):
        return (_Default, ())


DEFAULT: Any = _Default()
"""A dataclass field's default that says "the schema's default for this field": the record
takes the value declared beside the field in the schema (``Hint.default``), for the version
it is made for, when it is made."""


def same_value(a: Any, b: Any) -> bool:
    """Equality by value and by bits: arrays by dtype, shape and bytes, floats by their bits."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray)
            and isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and a.tobytes() == b.tobytes()
        )
    if isinstance(a, np.floating) or isinstance(b, np.floating):
        if isinstance(a, np.floating) and isinstance(b, np.floating):
            return a.dtype == b.dtype and a.tobytes() == b.tobytes()
        return bool(a == b)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same_value(x, y) for x, y in zip(a, b))
    return bool(a == b)


def _coerce_float(value: Any, record: Any) -> Any:
    if isinstance(value, (int, float)) and not isinstance(value, bool) and not isinstance(value, np.float32):
        with np.errstate(over="raise"):
            try:
                return np.float32(value)
            except (FloatingPointError, OverflowError):
                pass
    return value  # checked, with its field path, when built


def _array_rule(spec: ArraySpec, single: bool) -> Callable[[Any, Any], Any]:
    # A value that cannot be converted is kept as it is: build refuses it, naming its field.
    def bulk(value: Any, record: Any) -> Any:
        if isinstance(value, np.ndarray) or value is None:
            return value  # what spec.coerce keeps as it is
        try:
            with np.errstate(over="raise"):
                return spec.coerce(value)
        except (ValueError, FloatingPointError):
            return value

    def single_item(value: Any, record: Any) -> Any:
        # one fixed-shape item (a COLOUR, a MATRIX34) is a value, as a float is: any numbers
        # of its shape become a fresh array of the format's type
        if value is None or (isinstance(value, np.ndarray) and value.dtype == spec.dtype):
            return value
        try:
            with np.errstate(over="raise"):
                return np.array(value, dtype=spec.dtype)
        except (TypeError, ValueError, OverflowError, FloatingPointError):
            return value

    return single_item if single else bulk


def _switch_rule(con: Any) -> Callable[[Any, Any], Any] | None:
    cases = {key: coercion(case) for key, case in con.cases.items()}
    if not any(cases.values()):
        return None

    def by_key(value: Any, record: Any) -> Any:
        try:
            key = evaluate(con.keyfunc, record.__dict__)
        except (KeyError, AttributeError, TypeError):
            return value  # the key is not set yet
        rule = cases.get(key)
        return value if rule is None else rule(value, record)

    return by_key


def coercion(con: Any) -> Callable[[Any, Any], Any] | None:
    """How a value assigned to a field of construct ``con`` becomes the format's type: lists
    of numbers become arrays, numbers FLOATs (``None`` where nothing is coerced)."""
    con = look_through(con).inner
    if isinstance(con, BulkArray):
        return _array_rule(con.spec, con.count is None)
    if isinstance(con, Float32):
        return _coerce_float
    if isinstance(con, Switch):
        return _switch_rule(con)
    if isinstance(con, ByVersion):
        # a record does not know its file's version: alternatives that coerce alike share a rule
        arrays = [look_through(alt).inner for alt in con.alternatives()]
        if all(isinstance(a, BulkArray) for a in arrays) and len({(a.spec.dtype, a.count is None) for a in arrays}) == 1:
            return coercion(arrays[0])
    return None


def declared_default(con: Any) -> Any:
    """The default declared beside a field (``Hint.default``, outer hints first); ``None``."""
    return next((h.default for h in look_through(con).hints if h.default is not None), None)
