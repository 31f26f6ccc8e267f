"""The base of the dataclasses users hold (:class:`Model`) and the ``__init__`` a record gives
each of them (:func:`direct_init`): what every record of :mod:`sodschema.format.records`
shares, read from its schema.
"""

from __future__ import annotations

import dataclasses
import enum
from typing import TYPE_CHECKING, Any, Callable, ClassVar

import numpy as np

from .fieldvalues import DEFAULT, DEFAULTED, same_value
from .versions import REFERENCE_VERSION

if TYPE_CHECKING:
    from .records import Record

__all__ = ["Model", "direct_init"]


def direct_init(cls: type, coercions: dict[str, Callable[[Any, Any], Any]]) -> Callable[..., None] | None:
    """An ``__init__`` for the dataclass ``cls`` that does what its own does (the same keyword
    parameters and defaults; each value through ``Model.__setattr__``, that is coerced unless it
    is DEFAULT, in field order; then ``__post_init__``) but writes the record's dict directly.
    ``None`` where the dataclass is of a form it does not make (positional or non-init fields,
    default factories)."""
    if not dataclasses.is_dataclass(cls) or "__init__" not in cls.__dict__:
        return None  # a class whose __init__ is not its dataclass's own
    fields = dataclasses.fields(cls)
    reserved = {"self", "d", "DEFAULT"}
    if any(f.default_factory is not dataclasses.MISSING or not f.init or not f.kw_only  # type: ignore[misc]
           or f.name in reserved or f.name.startswith("_") for f in fields):
        return None
    namespace: dict[str, Any] = {"DEFAULT": DEFAULT}
    params, body = [], ["    d = self.__dict__"]
    for i, f in enumerate(fields):
        if f.default is dataclasses.MISSING:
            params.append(f.name)
        else:
            namespace[f"_default{i}"] = f.default
            params.append(f"{f.name}=_default{i}")
        rule = coercions.get(f.name)
        if rule is None:
            body.append(f"    d[{f.name!r}] = {f.name}")
        else:
            namespace[f"_coerce{i}"] = rule
            body.append(f"    d[{f.name!r}] = {f.name} if {f.name} is DEFAULT else _coerce{i}({f.name}, self)")
    body.append("    self.__post_init__()")
    exec(f"def __init__(self, *, {', '.join(params)}) -> None:\n" + "\n".join(body), namespace)
    init = namespace["__init__"]
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    init.__module__ = cls.__module__
    init.__annotations__ = dict(getattr(cls.__dict__["__init__"], "__annotations__", {}))
    return init


class Model:
    """The base of the dataclasses users hold (:mod:`sodschema.format.model`): what every record
    shares, read from its schema, the :class:`Record` of its layout, which the module defining
    the class makes right after it (``__schema__``): a value assigned to a field becomes the
    format's type the same way in the constructor and afterwards (a list of numbers an array,
    a number a FLOAT); a field left at :data:`DEFAULT` takes the default the schema declares
    beside it; value equality (bitwise for arrays and floats) and a short repr."""

    __schema__: ClassVar[Record]
    """The record of this class's layout: :class:`Record` sets it when it is made, in the module
    that defines the class, so a class is never without it."""

    def __setattr__(self, name: str, value: Any) -> None:
        if value is not DEFAULT:
            rule = self.__schema__.coercions.get(name)
            if rule is not None:
                value = rule(value, self)
        defaulted = self.__dict__.get(DEFAULTED)
        if defaulted:
            defaulted.pop(name, None)  # set by the user: no longer the default
        object.__setattr__(self, name, value)

    def __post_init__(self) -> None:
        type(self).__schema__.resolve(self, REFERENCE_VERSION)

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(same_value(self.__dict__[f.name], other.__dict__[f.name]) for f in _fields(self))

    __hash__ = None  # type: ignore[assignment]  # mutable

    def __repr__(self) -> str:
        parts = []
        for f in _fields(self):
            value = self.__dict__[f.name]
            if value is None:
                continue
            parts.append(f"{f.name}={_short(value)}")
        return f"{type(self).__name__}({', '.join(parts)})"


def _fields(record: Any) -> tuple[dataclasses.Field, ...]:
    return dataclasses.fields(record)


def _short(value: Any) -> str:
    if isinstance(value, np.ndarray):
        if value.size <= 6:
            return np.array2string(value, separator=", ").replace("\n", "")
        return f"<{value.dtype.name} array {'x'.join(map(str, value.shape))}>"
    if isinstance(value, np.floating):
        return repr(float(value))
    if isinstance(value, enum.Enum):
        return f"{type(value).__name__}.{value.name}"
    if isinstance(value, list):
        if len(value) <= 2:
            return "[" + ", ".join(_short(v) for v in value) + "]"
        kinds = {type(v).__name__ for v in value}
        return f"[<{len(value)} {'/'.join(sorted(kinds))}>]"
    return repr(value)
