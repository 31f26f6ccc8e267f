"""The small readers every stage of the import shares: hints of the extras (each ``None`` where
the value is not what it should be), SOD names and the SOD limits."""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from anyascii import anyascii

from ...format.schema import MAX_COUNT
from ..document import FLOAT32_MAX, fail, finite

LIMIT = MAX_COUNT
"""Most vertices, texture coordinates, faces per group and nodes a SOD file can count (the
format layer's ``MAX_COUNT``; also the most bytes of an IDENTIFIER and the largest UINT16)."""
SUFFIX = re.compile(r"^(.*)\.\d{3,}$")
"""A tool's ``.NNN`` suffix on a name it made unique (Blender)."""
ZERO3, ONE3, UNIT_Q = np.zeros(3), np.ones(3), np.array([0.0, 0.0, 0.0, 1.0])
"""The defaults of a node's translation, scale and rotation."""


def hint_number(value: Any) -> float | None:
    """A number of the extras (non-finite ones are the strings ``nan``, ``inf``), or ``None``."""
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return float(value) if finite(value) else None
    if isinstance(value, str) and value in ("nan", "inf", "-inf"):
        return float(value)
    return None


def hint_f32s(values: Any, n: int | None = None) -> np.ndarray | None:
    """A list of numbers of the extras as float32, or ``None`` (:func:`hint_number` each)."""
    if not isinstance(values, list) or (n is not None and len(values) != n):
        return None
    if all(type(v) is float and -FLOAT32_MAX <= v <= FLOAT32_MAX for v in values):  # NaN compares false
        return np.array(values, dtype="<f4")
    out = [hint_number(v) for v in values]
    if any(v is None for v in out):
        return None
    return np.asarray(out, dtype=np.float64).astype("<f4")


def hint_whole(value: Any, top: int) -> int | None:
    """An integer of the extras from 0 to ``top`` (a float with a whole value too: Blender
    writes the ints of a number list as floats when one of them is a float)."""
    if type(value) is float and value.is_integer():
        value = int(value)
    return value if type(value) is int and 0 <= value <= top else None


def hint_u16(value: Any) -> int | None:
    return hint_whole(value, LIMIT)


def hint_u8(value: Any) -> int | None:
    return hint_whole(value, 0xFF)


def hint_u32(value: Any) -> int | None:
    return hint_whole(value, 0xFFFFFFFF)


def hint_text(value: Any) -> str | None:
    """A hint naming something: a str that a SOD identifier can hold."""
    if isinstance(value, str) and len(value) <= LIMIT and (value.isascii() or max(value) <= "\xff") and "\0" not in value:
        return value
    return None


_WORDS: dict[Any, dict[str, Any]] = {}
"""Enum -> its members by lower-case name (the first member of a name, in the enum's order)."""


def hint_enum(word: Any, enum: Any) -> Any:
    if isinstance(word, str):
        words = _WORDS.get(enum)
        if words is None:
            words = _WORDS[enum] = {}
            for member in enum:
                words.setdefault(member.name.lower(), member)
        return words.get(word)
    value = hint_u16(word)
    if value is None:
        return None
    return enum(value) if value in enum._value2member_map_ else value


def extras_of(obj: dict) -> dict:
    extras = obj.get("extras") if isinstance(obj, dict) else None
    return extras if isinstance(extras, dict) else {}


def undo_suffix(name: str, wanted: Any) -> str:
    """``name`` without a tool's ``.NNN`` suffix when the hint says that is the original name."""
    if isinstance(wanted, str) and name != wanted:
        m = SUFFIX.match(name)
        if m and m.group(1) == wanted:
            return wanted
    return name


def sod_name(name: str, path: str, notes: list[str], what: str = "name") -> str:
    """``name`` as a SOD identifier holds it: a character latin-1 cannot hold is transliterated
    (anyascii: ``стекло`` is ``steklo``), with a note; a name too long or holding NUL is an error."""
    try:
        name.encode("latin-1")
    except UnicodeEncodeError:
        spelled = "".join(c if ord(c) < 256 else anyascii(c) for c in name)
        notes.append(f"{path}: {what} {name!r} spelled {spelled!r} (a SOD name is latin-1)")
        name = spelled
    if len(name) > LIMIT:
        raise fail(path, f"{what} of {len(name)} bytes: a SOD name holds at most {LIMIT}")
    if "\0" in name:
        raise fail(path, f"{what} {name!r} holds a NUL character")
    return name


def fresh(name: str, taken: set) -> str:
    """``name``, or ``name_2``, ``name_3`` ... where it is taken."""
    candidate, n = name, 1
    while candidate in taken:
        n += 1
        candidate = f"{name}_{n}"
    return candidate


def stem(name: str) -> str:
    """A texture name without folder and extension."""
    base = re.split(r"[\\/]", name)[-1]
    head, dot, ext = base.rpartition(".")
    return head if dot and head and len(ext) <= 4 else base
