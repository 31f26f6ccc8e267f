"""The JSON values of the leaves of the schema: floats exact (a number, or the tagged bits of
one that no number gives back), integers in the range of their kind, bulk arrays as nested
arrays of their item shape, text in its encoding and length, raw bytes as hex. The walk
(:mod:`sodschema.derived.jsonform`) applies them, one rule per kind of value."""

from __future__ import annotations

import json
import math
from typing import Any, cast

import numpy as np
from construct import Construct, Container, evaluate

from ..format import kinds
from ..format.valuekinds import Float, Raw
from ..format.walk import value_of

__all__ = ["FLOAT_TAG", "JsonError", "encode_float", "encode_floats", "decode_float", "show", "to_bulk",
           "from_bulk", "from_enum", "check_int", "int_range", "from_integer", "same", "from_text", "to_bytes", "from_raw",
           "from_greedy"]


FLOAT_TAG = "f32"
"""The key of the tagged form of a float that is not a plain JSON number."""

_FLOAT = Float(4)
"""A FLOAT: the kind of the floats of bulk arrays."""


class JsonError(Exception):
    def __init__(self, reason: str, path: str) -> None:
        super().__init__(reason)
        self.reason, self.path = reason, path


# --------------------------------------------------------------------------------------------
# floats


def encode_float(value: np.float32, kind: Float = _FLOAT) -> Any:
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


def encode_floats(arr: np.ndarray) -> list:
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


def decode_float(value: Any, path: str, kind: Float = _FLOAT) -> np.float32:
    tag, digits, word = _tag(kind), 2 * kind.size, f"float{8 * kind.size}"
    if isinstance(value, dict):
        hex_bits = value.get(tag)
        if set(value) != {tag} or not isinstance(hex_bits, str) or len(hex_bits) != digits:
            raise JsonError(f'expected a number or {{"{tag}": "{digits} hex digits"}}, got {show(value)}', path)
        try:
            return kind.bits.type(int(hex_bits, 16)).view(kind.dtype)
        except ValueError:
            raise JsonError(f"expected {digits} hex digits of {word} bits, got {hex_bits!r}", path) from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise JsonError(f"expected a number, got {show(value)}", path)
    if not math.isfinite(value):
        raise JsonError(f'{value} is not a JSON number: write it as {{"{tag}": "<hex bits>"}}', path)
    with np.errstate(over="ignore"):
        result = kind.dtype.type(value)
    if np.isinf(result):
        raise JsonError(f"{value} is outside the {word} range", path)
    return result


def show(value: Any) -> str:
    kind = {dict: "an object", list: "an array", str: "a string", bool: "a boolean", type(None): "null"}
    for cls, word in kind.items():
        if isinstance(value, cls):
            return f"{word} {json.dumps(value)[:40]}" if cls is str else word
    return f"{type(value).__name__} {value!r}"[:60]


# --------------------------------------------------------------------------------------------
# bulk arrays and integers


def to_bulk(con: kinds.BulkArray, obj: Any, context: Container) -> list:
    arr = con.spec.check(obj, None if con.count is None else getattr(obj, "shape", (-1,))[0], "")
    if arr.dtype.kind == "f":
        return encode_floats(arr)
    return arr.tolist()


def from_bulk(con: kinds.BulkArray, value: Any, context: Container, path: str) -> np.ndarray:
    spec = con.spec
    if con.count is None:
        shape = spec.item_shape
    else:
        if not isinstance(value, list):
            raise JsonError(f"expected an array of {spec.name}, got {show(value)}", path)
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
                decode_float(flat[i], _leaf_path(path, shape, i))  # raises with its path
            return out.reshape(shape)
        out = np.empty(len(flat), dtype=spec.dtype)
        for i, item in enumerate(flat):
            out[i] = decode_float(item, _leaf_path(path, shape, i)) if type(item) is not float else item
        return out.reshape(shape)
    limit = int(np.iinfo(spec.dtype).max)
    if not all(type(x) is int and 0 <= x <= limit for x in flat):
        i = next(i for i, x in enumerate(flat) if not (type(x) is int and 0 <= x <= limit))
        check_int(flat[i], 0, limit, _leaf_path(path, shape, i))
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
                    raise JsonError(f"expected an array of {size} ({name} has shape {_dims(shape)}), "
                                     f"got {show(item)}", where)
                raise JsonError(f"expected {size} items ({name} has shape {_dims(shape)}), got {len(item)}", where)
            nxt.extend(item)
        level = nxt
    return level


def _leaf_path(path: str, shape: tuple, flat_index: int) -> str:
    if not shape:
        return path
    return path + "".join(f"[{int(i)}]" for i in np.unravel_index(flat_index, shape))


def _dims(shape: tuple) -> str:
    return "(" + ", ".join(str(s) for s in shape) + ")"


def check_int(value: Any, low: int, high: int, path: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise JsonError(f"expected an integer {low} to {high}, got {show(value)}", path)
    if not low <= value <= high:
        raise JsonError(f"{value} is out of range: expected an integer {low} to {high}", path)
    return value


def int_range(con: Construct) -> tuple[int, int]:
    kind = value_of(con)
    return kind.low, kind.high


def from_integer(con: Construct, value: Any, context: Container, path: str) -> int:
    return check_int(value, *int_range(con), path)


def from_enum(con: kinds.IntEnumField, value: Any, context: Container, path: str) -> Any:
    number = check_int(value, *int_range(con.subcon), path)
    return con._decode(number, context, path)


# --------------------------------------------------------------------------------------------
# text and raw bytes


def same(con: Construct, obj: Any, context: Container) -> Any:
    return obj


_RANGES = {"latin-1": " (U+0000 to U+00FF)", "ascii": " (U+0000 to U+007F)"}


def from_text(con: Any, value: Any, context: Container, path: str) -> str:
    """A leaf of text: a string its encoding stores, of at most the block's ``max_length`` bytes."""
    if not isinstance(value, str):
        raise JsonError(f"expected a string, got {show(value)}", path)
    try:
        size = len(value.encode(con.encoding))
    except UnicodeEncodeError as exc:
        raise JsonError(f"character {value[exc.start]!r} cannot be stored: the text is {con.encoding}, "
                         f"one byte per character{_RANGES.get(con.encoding, '')}", path) from None
    longest = getattr(con, "max_length", None)
    if longest is not None and size > longest:
        raise JsonError(f"a {len(value)}-character text is longer than {longest:,} bytes", path)
    return value


def to_bytes(con: Construct, obj: Any, context: Container) -> str:
    return bytes(obj).hex()


def from_raw(con: Construct, value: Any, context: Container, path: str) -> bytes:
    """Raw bytes: a string of hex digits, two for each of the kind's ``length`` bytes (any
    number of them where the bytes run to the end of the data)."""
    kind = value_of(con)
    return from_greedy(con, value, context, path) if kind.greedy else _from_bytes(kind, value, context, path)


def _from_bytes(kind: Raw, value: Any, context: Container, path: str) -> bytes:
    length = evaluate(kind.length, context)
    try:
        data = bytes.fromhex(value) if isinstance(value, str) else None
    except ValueError:
        data = None
    if data is None or len(data) != length:
        raise JsonError(f"expected a string of {2 * length} hex digits ({length} bytes), got {show(value)}", path)
    return data


def from_greedy(con: Construct, value: Any, context: Container, path: str) -> bytes:
    try:
        return bytes.fromhex(value) if isinstance(value, str) else _from_bytes_error(value, path)
    except ValueError:
        return _from_bytes_error(value, path)


def _from_bytes_error(value: Any, path: str) -> bytes:
    raise JsonError(f"expected a string of hex digits (two per byte), got {show(value)}", path)
