"""The JSON form of a SOD file, derived from the schema by walking it.

Shape: each record of the schema (``Record``) is a JSON object whose keys are the record's
fields, in schema order; counts are left out (build derives them from what they count); a
field that the version or node type does not have (a ``Guard`` that is off) is ``null``.
Counted lists are arrays; bulk arrays are nested arrays of the item shape (a vertex
``[x, y, z]``, a face ``[[v, t], [v, t], [v, t]]``, a matrix four rows of three); integers and
enumerations are JSON integers (unknown enum values too, so nothing is lost); identifiers are
strings whose characters are the stored bytes (U+0000 to U+00FF); the 7 unknown bytes of a
legacy entry (and any other raw bytes) are a hex string; the magic is a string, the version its name (``"1.8"``).

Floats are exact. A FLOAT is a JSON number when its shortest decimal form reads back to the
same float32 bits; otherwise (NaN of any payload, signalling NaNs, the infinities, ``-0.0``, and
any value whose shortest form would not read back exactly) it is the object
``{"f32": "7fc00001"}``: the eight hex digits of its IEEE-754 bits, most significant first. So
every file is encoded losslessly as strict JSON (no ``NaN`` literals) that any JSON reader
accepts. On the way back a plain number is rounded to the nearest float32 (a number beyond the
float32 range is refused, not turned into infinity).

Reading JSON checks everything it reads: a wrong type, a missing or unknown key, an array of the
wrong shape, an integer out of range, a field present where the version cannot hold it.
Each error is a :class:`~sodschema.base.errors.SodError` whose path is the JSON path
(``$.nodes[3].mesh.vertices[2][1]``) and whose reason says what was expected.

Functions: :func:`to_json` (a ``Sod`` to plain dicts and lists), :func:`from_json` (back),
:func:`dumps` / :func:`loads` (the same through JSON text; ``dumps`` keeps each innermost
array on one line). The walk of the schema is here, one rule per kind of value a leaf holds and
per block that needs its own; the JSON values of the leaves and bulk arrays are
:mod:`sodschema.derived.jsonvalues`.
"""

from __future__ import annotations

import json
from typing import Any

from construct import (
    ConstructError,
    Construct,
    Container,
    Struct,
    Switch,
    evaluate,
)

from ..format import kinds
from ..base.errors import SodError
from ..format.model import Sod
from ..format.blocks import FieldError
from ..format.schema import SOD
from ..format import versions
from ..format.versions import version_named
from ..format.valuekinds import Float, Integer, Raw, Text
from ..format.walk import Walker, fields_of, record_context, value_of
from .jsonvalues import (
    FLOAT_TAG,
    JsonError,
    decode_float,
    encode_float,
    from_bulk,
    from_enum,
    from_greedy,
    from_integer,
    from_raw,
    from_text,
    same,
    show,
    to_bulk,
    to_bytes,
)

__all__ = ["to_json", "from_json", "dumps", "loads", "record_to_json", "FLOAT_TAG"]

# --------------------------------------------------------------------------------------------
# the walk: one rule per kind of value and per block that needs its own, in both directions


class _ToJson(Walker):
    """Objects to JSON values: a rule per block, ``rule(con, obj, context)``."""

    name = "JSON encode"
    through = Walker.through | {kinds.Count, kinds.At, kinds.Placed}  # data stored at an offset is the data



class _FromJson(Walker):
    """JSON values to objects, checking them: a rule per block, ``rule(con, value, context, path)``."""

    name = "JSON decode"
    through = Walker.through | {kinds.Count, kinds.At, kinds.Placed}



def _to(con: Construct, obj: Any, context: Container) -> Any:
    con, rule = _ToJson.rule_for(con)
    return rule(con, obj, context)


def _from(con: Construct, value: Any, context: Container, path: str) -> Any:
    con, rule = _FromJson.rule_for(con)
    return rule(con, value, context, path)


def _fields(struct_: Struct):
    """The (name, construct) of a struct's fields that JSON holds: named, not derived."""
    for f in fields_of(struct_):
        if f.public:
            yield f.name, f.declared


def _to_record(con: kinds.Record, obj: Any, context: Container) -> dict:
    if not isinstance(obj, con.cls):
        raise SodError(f"expected a {con.cls.__name__}, got {type(obj).__name__}")
    inner = record_context(context, obj.__dict__)
    return {name: _to(sc, obj.__dict__[name], inner) for name, sc in _fields(con.subcon)}


def _from_record(con: kinds.Record, value: Any, context: Container, path: str) -> Any:
    if not isinstance(value, dict):
        raise JsonError(f"expected an object ({con.cls.__name__}), got {show(value)}", path)
    names = [name for name, _ in _fields(con.subcon)]
    unknown = [k for k in value if k not in names]
    if unknown:
        raise JsonError(f"unknown key {unknown[0]!r} in {con.cls.__name__}; its keys are {', '.join(names)} "
                         "(counts are derived, never given)", path)
    inner = record_context(context)
    fields = {}
    for name, sc in _fields(con.subcon):
        if name not in value:
            raise JsonError(f"missing key {name!r} in {con.cls.__name__} (use null where the field is absent)",
                             path)
        inner[name] = value[name]  # a condition on the field's own presence (OptIn) sees the raw value
        fields[name] = inner[name] = _from(sc, value[name], inner, f"{path}.{name}")
    return con._decode(fields, context, path)


def _from_guard(con: kinds.Guard, value: Any, context: Container, path: str) -> Any:
    present = bool(evaluate(con.condition, context))
    if value is None:
        if present and con.nested:
            return _from(con.subcon, value, context, path)  # the inner guard decides
        if present:
            raise JsonError(f"a value is required here ({_where(context)}), got null", path)
        return None
    if not present:
        raise JsonError(f"this field does not exist {con.absent} ({_where(context)}); it must be null", path)
    return _from(con.subcon, value, context, path)


def _where(context: Container) -> str:
    version = context._root.get("version")
    return f"version {version}" if version is not None else "this record"


def _from_items(con: kinds.Items, value: Any, context: Container, path: str) -> list:
    if not isinstance(value, list):
        raise JsonError(f"expected an array, got {show(value)}", path)
    if len(value) > 0xFFFFFFFF:
        raise JsonError("too many items", path)
    return [_from(con.subcon, item, context, f"{path}[{i}]") for i, item in enumerate(value)]


def _from_magic(con: kinds.Magic, value: Any, context: Container, path: str) -> str:
    allowed = [v.decode("latin-1") for v in con.values]
    if value not in allowed:
        raise JsonError(f"expected one of {', '.join(map(json.dumps, allowed))}, got {show(value)}", path)
    return value


def _from_version(con: kinds.VersionField, value: Any, context: Container, path: str) -> str:
    try:
        ok = isinstance(value, str) and version_named(value).supported
    except KeyError:
        ok = False
    if not ok:
        raise JsonError(f"expected a version name, one of {', '.join(map(json.dumps, versions.SUPPORTED))}, "
                         f"got {show(value)}", path)
    return value


def _switch_case(con: Switch, context: Container) -> Construct:
    return con.cases.get(evaluate(con.keyfunc, context), con.default)


def _from_unknown(con: kinds.Unknown, value: Any, context: Container, path: str) -> Any:
    raise JsonError(con.what, path)


def _to_unknown(con: kinds.Unknown, obj: Any, context: Container) -> Any:
    raise SodError(con.what)


def _from_name(con: kinds.FixedText, value: Any, context: Container, path: str) -> str:
    if not isinstance(value, str):
        raise JsonError(f"expected a string, got {show(value)}", path)
    try:
        con.check(value, path)
    except FieldError as exc:
        raise JsonError(str(exc).split("\n")[-1], path) from None
    return value


def _from_directory(con: kinds.Directory, value: Any, context: Container, path: str) -> list:
    if not isinstance(value, list):
        raise JsonError(f"expected an array, got {show(value)}", path)
    return [_from(con.item, item, context, f"{path}[{i}]") for i, item in enumerate(value)]


_ToJson.rules.update({
    kinds.Record: _to_record,
    kinds.Guard: lambda con, obj, ctx: None if obj is None else _to(con.subcon, obj, ctx),
    kinds.ByVersion: lambda con, obj, ctx: _to(con.chosen(ctx), obj, ctx),
    kinds.Items: lambda con, obj, ctx: [_to(con.subcon, item, ctx) for item in obj],
    kinds.BulkArray: to_bulk,
    kinds.IntEnumField: lambda con, obj, ctx: int(obj),
    kinds.Magic: lambda con, obj, ctx: obj,
    kinds.VersionField: lambda con, obj, ctx: obj,
    Switch: lambda con, obj, ctx: _to(_switch_case(con, ctx), obj, ctx),
    kinds.Unknown: _to_unknown,
    kinds.Ciphered: to_bytes,  # the plain bytes, in hex
    kinds.Directory: lambda con, obj, ctx: [_to(con.item, item, ctx) for item in obj],
})

_FromJson.rules.update({
    kinds.Record: _from_record,
    kinds.Guard: _from_guard,
    kinds.ByVersion: lambda con, value, ctx, path: _from(con.chosen(ctx), value, ctx, path),
    kinds.Items: _from_items,
    kinds.BulkArray: from_bulk,
    kinds.IntEnumField: from_enum,
    kinds.Magic: _from_magic,
    kinds.VersionField: _from_version,
    Switch: lambda con, value, ctx, path: _from(_switch_case(con, ctx), value, ctx, path),
    kinds.Unknown: _from_unknown,
    kinds.FixedText: _from_name,  # a file name: the block's own checks, not only its text's
    kinds.Ciphered: from_greedy,  # any number of bytes: the count is derived from them
    kinds.Directory: _from_directory,
})

# one rule per kind of value a leaf holds (sodschema.format.valuekinds)
_ToJson.values.update({
    Integer: lambda con, obj, ctx: int(obj),
    Float: lambda con, obj, ctx: encode_float(obj, value_of(con)),
    Raw: to_bytes,
    Text: same,  # a string is its own JSON
})

_FromJson.values.update({
    Integer: from_integer,
    Float: lambda con, value, ctx, path: decode_float(value, path, value_of(con)),
    Raw: from_raw,
    Text: from_text,
})


# --------------------------------------------------------------------------------------------
# public API


def to_json(sod: Sod, *, schema: kinds.Record = SOD) -> dict:
    """The JSON form of ``sod`` as plain dicts, lists, strings and numbers (``schema``: the
    schema to walk, :data:`sodschema.format.schema.SOD` unless a test gives its own)."""
    if not isinstance(sod, schema.cls):
        raise SodError(f"to_json() takes a {schema.cls.__name__}, not {type(sod).__name__}")
    try:
        return _to(schema, sod, None)
    except (ConstructError, ValueError, TypeError, AttributeError) as exc:  # not a well-formed object
        raise SodError(f"cannot encode as JSON: {exc}") from None


def record_to_json(record: Any, version: str) -> dict:
    """The JSON form of one record of a model of ``version`` (a lighting material, a node ...),
    by the same rules as :func:`to_json`: the object that record is in the file's JSON form."""
    con = getattr(type(record), "__schema__", None)
    if not isinstance(con, kinds.Record):
        raise SodError(f"record_to_json() takes a record of the model, not {type(record).__name__}")
    root = Container(version=version)
    root._root = root
    try:
        return _to(con, record, root)
    except (ConstructError, ValueError, TypeError, AttributeError) as exc:
        raise SodError(f"cannot encode as JSON: {exc}") from None


def from_json(obj: Any, *, schema: kinds.Record = SOD) -> Sod:
    """A :class:`Sod` from its JSON form (parsed JSON: dicts, lists ...).

    Raises:
        SodError: the JSON does not have the shape of the schema; ``path`` is the JSON path.
    """
    try:
        return _from(schema, obj, None, "$")
    except JsonError as exc:
        raise SodError(f"bad SOD JSON: {exc.reason}", path=exc.path) from None


def dumps(sod: Sod) -> str:
    """JSON text of ``sod``: records indented, each innermost array (a vertex, a face row) on one line."""
    return _write(to_json(sod), "") + "\n"


def loads(text: str | bytes) -> Sod:
    """A :class:`Sod` from JSON text; malformed text is a :class:`SodError` with line and column."""
    try:
        obj = json.loads(text, parse_constant=_refuse_constant)
    except json.JSONDecodeError as exc:
        raise SodError(f"not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})") from None
    except JsonError as exc:
        raise SodError(f"not valid JSON: {exc.reason}") from None
    except (UnicodeDecodeError, RecursionError) as exc:
        raise SodError(f"not valid JSON: {exc}") from None
    return from_json(obj)


def _refuse_constant(name: str) -> Any:
    raise JsonError(f'{name} is not JSON; write such a float as {{"{FLOAT_TAG}": "<hex bits>"}}', "$")


def _write(value: Any, indent: str) -> str:
    if _is_record(value) and value:
        inner = indent + "  "
        items = [f"{inner}{json.dumps(k)}: {_write(v, inner)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + indent + "}"
    if isinstance(value, list) and value and not _inline(value):
        inner = indent + "  "
        return "[\n" + ",\n".join(inner + _write(v, inner) for v in value) + "\n" + indent + "]"
    return json.dumps(value, allow_nan=False, separators=(", ", ": "))


def _inline(items: list) -> bool:
    """One line for a list of numbers, or a few short lists of numbers (a face, a matrix)."""
    first = items[0]
    if not isinstance(first, list):
        return not any(_is_record(v) for v in items)
    return len(items) <= 4 and all(isinstance(v, list) and not any(isinstance(x, list) or _is_record(x) for x in v)
                                   for v in items)


def _is_record(value: Any) -> bool:
    return isinstance(value, dict) and set(value) != {FLOAT_TAG}
