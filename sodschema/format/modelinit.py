"""The ``__init__`` a record gives its dataclass (:func:`direct_init`, used by
:class:`sodschema.format.records.Record`): what the dataclass's own does, each value coerced
as the record's rules say, written into the record's dict directly.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

from .fieldvalues import DEFAULT

__all__ = ["direct_init"]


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
