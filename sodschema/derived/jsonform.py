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
array on one line).
"""

from __future__ import annotations

import json
import math
from typing import Any, cast

import numpy as np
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

__all__ = ["to_json", "from_json", "dumps", "loads", "record_to_json", "FLOAT_TAG"]

FLOAT_TAG = "f32"
"""The key of the tagged form of a float that is not a plain JSON number."""

_FLOAT = Float(4)
"""A FLOAT: the kind of the floats of bulk arrays."""


class _JsonError(Exception):
    def __init__(self, reason: str, path: str) -> None:
        super().__init__(reason)
        self.reason, self.path = reason, path


# --------------------------------------------------------------------------------------------
# floats


def _encode_float(value: np.float32, kind: Float = _FLOAT) -> Any:
    typed = kind.dtype.type(value)
    bits = int(typed.view(kind.bits))
    if math.isfinite(value) and bits != 1 << (8 * kind.size - 1):
        number = float(str(typed))  # numpy prints the shortest form that reads back
        if int(kind.dtype.type(number).view(kind.bits)) == bits:
            return number
    return {_tag(kind): f"{bits:0{2 * kind.size}x}"}


def _tag(kind: Float) -> str:
    """The key of the tagged form of a float of ``kind``: ``f32`` for a FLOAT, ``f64`` ..."""
    return FLOAT_TAG if kind.size == 4 else f"f{8 * kind.size}"


def _encode_floats(arr: np.ndarray) -> list:
    """Nested lists of encoded floats; each distinct bit pattern is formatted once."""
    if arr.size == 0:
        return cast(list, arr.tolist())
    bits = arr.view(np.uint32).ravel()
    unique, inverse = np.unique(bits, return_inverse=True)
    values = unique.view(np.float32)
    numbers = np.array([float(str(v)) for v in values], dtype=np.float64)
    with np.errstate(invalid="ignore", over="ignore"):
        exact = (numbers.astype(np.float32).view(np.uint32) == unique) & np.isfinite(values) & (unique != 0x80000000)
    if exact.all():
        return cast(list, numbers[inverse].reshape(arr.shape).tolist())
    encoded = np.empty(len(unique), dtype=object)
    encoded[:] = numbers.tolist()
    for i in np.flatnonzero(~exact):
        encoded[i] = {FLOAT_TAG: f"{int(unique[i]):08x}"}
    return encoded[inverse].reshape(arr.shape).tolist()


def _decode_float(value: Any, path: str, kind: Float = _FLOAT) -> np.float32:
    tag, digits, word = _tag(kind), 2 * kind.size, f"float{8 * kind.size}"
    if isinstance(value, dict):
        hex_bits = value.get(tag)
        if set(value) != {tag} or not isinstance(hex_bits, str) or len(hex_bits) != digits:
            raise _JsonError(f'expected a number or {{"{tag}": "{digits} hex digits"}}, got {_show(value)}', path)
        try:
            return kind.bits.type(int(hex_bits, 16)).view(kind.dtype)
        except ValueError:
            raise _JsonError(f"expected {digits} hex digits of {word} bits, got {hex_bits!r}", path) from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _JsonError(f"expected a number, got {_show(value)}", path)
    if not math.isfinite(value):
        raise _JsonError(f'{value} is not a JSON number: write it as {{"{tag}": "<hex bits>"}}', path)
    with np.errstate(over="ignore"):
        result = kind.dtype.type(value)
    if np.isinf(result):
        raise _JsonError(f"{value} is outside the {word} range", path)
    return result


# --------------------------------------------------------------------------------------------
# the walk: one rule per kind of value and per block that needs its own, in both directions


def _show(value: Any) -> str:
    kind = {dict: "an object", list: "an array", str: "a string", bool: "a boolean", type(None): "null"}
    for cls, word in kind.items():
        if isinstance(value, cls):
            return f"{word} {json.dumps(value)[:40]}" if cls is str else word
    return f"{type(value).__name__} {value!r}"[:60]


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
        raise _JsonError(f"expected an object ({con.cls.__name__}), got {_show(value)}", path)
    names = [name for name, _ in _fields(con.subcon)]
    unknown = [k for k in value if k not in names]
    if unknown:
        raise _JsonError(f"unknown key {unknown[0]!r} in {con.cls.__name__}; its keys are {', '.join(names)} "
                         "(counts are derived, never given)", path)
    inner = record_context(context)
    fields = {}
    for name, sc in _fields(con.subcon):
        if name not in value:
            raise _JsonError(f"missing key {name!r} in {con.cls.__name__} (use null where the field is absent)",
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
            raise _JsonError(f"a value is required here ({_where(context)}), got null", path)
        return None
    if not present:
        raise _JsonError(f"this field does not exist {con.absent} ({_where(context)}); it must be null", path)
    return _from(con.subcon, value, context, path)


def _where(context: Container) -> str:
    version = context._root.get("version")
    return f"version {version}" if version is not None else "this record"


def _from_items(con: kinds.Items, value: Any, context: Container, path: str) -> list:
    if not isinstance(value, list):
        raise _JsonError(f"expected an array, got {_show(value)}", path)
    if len(value) > 0xFFFFFFFF:
        raise _JsonError("too many items", path)
    return [_from(con.subcon, item, context, f"{path}[{i}]") for i, item in enumerate(value)]


def _to_bulk(con: kinds.BulkArray, obj: Any, context: Container) -> list:
    arr = con.spec.check(obj, None if con.count is None else getattr(obj, "shape", (-1,))[0], "")
    if arr.dtype.kind == "f":
        return _encode_floats(arr)
    return arr.tolist()


def _from_bulk(con: kinds.BulkArray, value: Any, context: Container, path: str) -> np.ndarray:
    spec = con.spec
    if con.count is None:
        shape = spec.item_shape
    else:
        if not isinstance(value, list):
            raise _JsonError(f"expected an array of {spec.name}, got {_show(value)}", path)
        shape = (len(value), *spec.item_shape)
    flat = _flatten(value, shape, spec.name, path)
    if spec.dtype.kind == "f":
        if all(type(x) is float or type(x) is int for x in flat):  # the common case, checked at once
            numbers = np.array(flat, dtype=np.float64)
            with np.errstate(over="ignore"):
                out = numbers.astype(spec.dtype)
            bad = np.flatnonzero(~np.isfinite(out))
            if len(bad):
                i = int(bad[0])
                _decode_float(flat[i], _leaf_path(path, shape, i))  # raises with its path
            return out.reshape(shape)
        out = np.empty(len(flat), dtype=spec.dtype)
        for i, item in enumerate(flat):
            out[i] = _decode_float(item, _leaf_path(path, shape, i)) if type(item) is not float else item
        return out.reshape(shape)
    limit = int(np.iinfo(spec.dtype).max)
    if not all(type(x) is int and 0 <= x <= limit for x in flat):
        i = next(i for i, x in enumerate(flat) if not (type(x) is int and 0 <= x <= limit))
        _check_int(flat[i], 0, limit, _leaf_path(path, shape, i))
    return np.array(flat, dtype=spec.dtype).reshape(shape)


def _flatten(value: Any, shape: tuple, name: str, path: str) -> list:
    """The leaves of nested arrays of exactly ``shape``; an error names the first place that differs."""
    level = [value]
    for depth, size in enumerate(shape):
        nxt: list = []
        for i, item in enumerate(level):
            if type(item) is not list or len(item) != size:
                where = _leaf_path(path, shape[:depth], i)
                if not isinstance(item, list):
                    raise _JsonError(f"expected an array of {size} ({name} has shape {_dims(shape)}), "
                                     f"got {_show(item)}", where)
                raise _JsonError(f"expected {size} items ({name} has shape {_dims(shape)}), got {len(item)}", where)
            nxt.extend(item)
        level = nxt
    return level


def _leaf_path(path: str, shape: tuple, flat_index: int) -> str:
    if not shape:
        return path
    return path + "".join(f"[{int(i)}]" for i in np.unravel_index(flat_index, shape))


def _dims(shape: tuple) -> str:
    return "(" + ", ".join(str(s) for s in shape) + ")"


def _check_int(value: Any, low: int, high: int, path: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise _JsonError(f"expected an integer {low} to {high}, got {_show(value)}", path)
    if not low <= value <= high:
        raise _JsonError(f"{value} is out of range: expected an integer {low} to {high}", path)
    return value


def _int_range(con: Construct) -> tuple[int, int]:
    kind = value_of(con)
    return kind.low, kind.high


def _from_integer(con: Construct, value: Any, context: Container, path: str) -> int:
    return _check_int(value, *_int_range(con), path)


def _from_enum(con: kinds.IntEnumField, value: Any, context: Container, path: str) -> Any:
    number = _check_int(value, *_int_range(con.subcon), path)
    return con._decode(number, context, path)


def _same(con: Construct, obj: Any, context: Container) -> Any:
    return obj


_RANGES = {"latin-1": " (U+0000 to U+00FF)", "ascii": " (U+0000 to U+007F)"}


def _from_text(con: Any, value: Any, context: Container, path: str) -> str:
    """A leaf of text: a string its encoding stores, of at most the block's ``max_length`` bytes."""
    if not isinstance(value, str):
        raise _JsonError(f"expected a string, got {_show(value)}", path)
    try:
        size = len(value.encode(con.encoding))
    except UnicodeEncodeError as exc:
        raise _JsonError(f"character {value[exc.start]!r} cannot be stored: the text is {con.encoding}, "
                         f"one byte per character{_RANGES.get(con.encoding, '')}", path) from None
    longest = getattr(con, "max_length", None)
    if longest is not None and size > longest:
        raise _JsonError(f"a {len(value)}-character text is longer than {longest:,} bytes", path)
    return value


def _to_bytes(con: Construct, obj: Any, context: Container) -> str:
    return bytes(obj).hex()


def _from_raw(con: Construct, value: Any, context: Container, path: str) -> bytes:
    """Raw bytes: a string of hex digits, two for each of the kind's ``length`` bytes (any
    number of them where the bytes run to the end of the data)."""
    kind = value_of(con)
    return _from_greedy(con, value, context, path) if kind.greedy else _from_bytes(kind, value, context, path)


def _from_bytes(kind: Raw, value: Any, context: Container, path: str) -> bytes:
    length = evaluate(kind.length, context)
    try:
        data = bytes.fromhex(value) if isinstance(value, str) else None
    except ValueError:
        data = None
    if data is None or len(data) != length:
        raise _JsonError(f"expected a string of {2 * length} hex digits ({length} bytes), got {_show(value)}", path)
    return data


def _from_greedy(con: Construct, value: Any, context: Container, path: str) -> bytes:
    try:
        return bytes.fromhex(value) if isinstance(value, str) else _from_bytes_error(value, path)
    except ValueError:
        return _from_bytes_error(value, path)


def _from_bytes_error(value: Any, path: str) -> bytes:
    raise _JsonError(f"expected a string of hex digits (two per byte), got {_show(value)}", path)


def _from_magic(con: kinds.Magic, value: Any, context: Container, path: str) -> str:
    allowed = [v.decode("latin-1") for v in con.values]
    if value not in allowed:
        raise _JsonError(f"expected one of {', '.join(map(json.dumps, allowed))}, got {_show(value)}", path)
    return value


def _from_version(con: kinds.VersionField, value: Any, context: Container, path: str) -> str:
    try:
        ok = isinstance(value, str) and version_named(value).supported
    except KeyError:
        ok = False
    if not ok:
        raise _JsonError(f"expected a version name, one of {', '.join(map(json.dumps, versions.SUPPORTED))}, "
                         f"got {_show(value)}", path)
    return value


def _switch_case(con: Switch, context: Container) -> Construct:
    return con.cases.get(evaluate(con.keyfunc, context), con.default)


def _from_unknown(con: kinds.Unknown, value: Any, context: Container, path: str) -> Any:
    raise _JsonError(con.what, path)


def _to_unknown(con: kinds.Unknown, obj: Any, context: Container) -> Any:
    raise SodError(con.what)


def _from_name(con: kinds.FixedText, value: Any, context: Container, path: str) -> str:
    if not isinstance(value, str):
        raise _JsonError(f"expected a string, got {_show(value)}", path)
    try:
        con.check(value, path)
    except FieldError as exc:
        raise _JsonError(str(exc).split("\n")[-1], path) from None
    return value


def _from_directory(con: kinds.Directory, value: Any, context: Container, path: str) -> list:
    if not isinstance(value, list):
        raise _JsonError(f"expected an array, got {_show(value)}", path)
    return [_from(con.item, item, context, f"{path}[{i}]") for i, item in enumerate(value)]


_ToJson.rules.update({
    kinds.Record: _to_record,
    kinds.Guard: lambda con, obj, ctx: None if obj is None else _to(con.subcon, obj, ctx),
    kinds.ByVersion: lambda con, obj, ctx: _to(con.chosen(ctx), obj, ctx),
    kinds.Items: lambda con, obj, ctx: [_to(con.subcon, item, ctx) for item in obj],
    kinds.BulkArray: _to_bulk,
    kinds.IntEnumField: lambda con, obj, ctx: int(obj),
    kinds.Magic: lambda con, obj, ctx: obj,
    kinds.VersionField: lambda con, obj, ctx: obj,
    Switch: lambda con, obj, ctx: _to(_switch_case(con, ctx), obj, ctx),
    kinds.Unknown: _to_unknown,
    kinds.Ciphered: _to_bytes,  # the plain bytes, in hex
    kinds.Directory: lambda con, obj, ctx: [_to(con.item, item, ctx) for item in obj],
})

_FromJson.rules.update({
    kinds.Record: _from_record,
    kinds.Guard: _from_guard,
    kinds.ByVersion: lambda con, value, ctx, path: _from(con.chosen(ctx), value, ctx, path),
    kinds.Items: _from_items,
    kinds.BulkArray: _from_bulk,
    kinds.IntEnumField: _from_enum,
    kinds.Magic: _from_magic,
    kinds.VersionField: _from_version,
    Switch: lambda con, value, ctx, path: _from(_switch_case(con, ctx), value, ctx, path),
    kinds.Unknown: _from_unknown,
    kinds.FixedText: _from_name,  # a file name: the block's own checks, not only its text's
    kinds.Ciphered: _from_greedy,  # any number of bytes: the count is derived from them
    kinds.Directory: _from_directory,
})

# one rule per kind of value a leaf holds (sodschema.format.valuekinds)
_ToJson.values.update({
    Integer: lambda con, obj, ctx: int(obj),
    Float: lambda con, obj, ctx: _encode_float(obj, value_of(con)),
    Raw: _to_bytes,
    Text: _same,  # a string is its own JSON
})

_FromJson.values.update({
    Integer: _from_integer,
    Float: lambda con, value, ctx, path: _decode_float(value, path, value_of(con)),
    Raw: _from_raw,
    Text: _from_text,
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
    except _JsonError as exc:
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
    except _JsonError as exc:
        raise SodError(f"not valid JSON: {exc.reason}") from None
    except (UnicodeDecodeError, RecursionError) as exc:
        raise SodError(f"not valid JSON: {exc}") from None
    return from_json(obj)


def _refuse_constant(name: str) -> Any:
    raise _JsonError(f'{name} is not JSON; write such a float as {{"{FLOAT_TAG}": "<hex bits>"}}', "$")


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
