"""What the draws of the strategies share, and the draws of bulk arrays.

:class:`Sizes` (the upper bounds of what is drawn), :func:`cached` (a strategy made once),
:func:`lookup` (a name from the nearest context out), and :func:`bulk_array`, which draws a
whole numpy array in one draw of raw bytes, mapped into the hinted range at the plausible
level (index arrays below what they index, transforms from a quaternion)."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from hypothesis import strategies as st

from ..format import kinds
from ..format.hints import Hint

__all__ = ["Sizes", "DEFAULT_SIZES", "NO_HINT", "PLAUSIBLE_FLOATS", "cached", "lookup", "length_of", "bulk_array"]


@dataclass(frozen=True)
class Sizes:
    """Upper bounds of what is generated. A list or array names its knob in its hint
    (``Hint(size="nodes")``); one that names none is bounded by ``items``."""

    knobs: dict[str, int] = field(default_factory=dict)
    items: int = 3
    """Any counted list or array whose hint names no knob."""
    name: int = 12
    """Characters of an identifier."""

    def limit(self, knob: str | None) -> int:
        if knob is None:
            return self.items
        return self.knobs.get(knob, self.items)


DEFAULT_SIZES = {"nodes": 6, "vertices": 12, "groups": 3, "faces": 8}
"""The default size knobs of :func:`sods`."""

NO_HINT = Hint()
PLAUSIBLE_FLOATS = (-1.0e4, 1.0e4)
"""Plausible range of a float whose hint gives none: finite, and far from float32's limits."""


@functools.lru_cache(maxsize=8192)
def cached(factory: Callable[..., st.SearchStrategy], *args: Any, **kwargs: Any) -> st.SearchStrategy:
    """``factory(*args, **kwargs)``, made once: building and validating a strategy costs more
    than drawing from it, and the walk asks for the same few strategies for every field."""
    return factory(*args, **kwargs)


def lookup(ctx, key: str):
    while ctx is not None:
        if key in ctx:
            return ctx[key]
        ctx = ctx.get("_")
    return None


def length_of(value) -> int:
    return 0 if value is None else len(value)


def bulk_array(walk, con: kinds.BulkArray, ctx, hint, only, name):
    spec = con.spec
    plausible = walk.hinted(hint)
    bounds = [length_of(lookup(ctx, target)) for target in plausible.indexes]
    if con.count is None:
        shape = spec.item_shape
    else:
        empty_target = any(b == 0 for b in bounds)  # nothing to index: no item can be plausible
        shape = (walk.length(hint, 0 if empty_target else None), *spec.item_shape)
    # One draw of raw bytes for the whole array, not one per element: Hypothesis's cost is per
    # draw, and a mesh holds hundreds of numbers. Zero bytes are the simplest value, so an
    # array shrinks towards zeros (0.0, or the low end of a range without 0; index 0).
    count = int(np.prod(shape, dtype=np.int64))
    if not walk.plausible:  # any bit pattern: NaN payloads, infinities, any index
        return _raw(walk, count, spec.dtype).reshape(shape).copy()
    if spec.dtype.kind == "f":
        low, high = plausible.floats or PLAUSIBLE_FLOATS
        if plausible.rotation:
            return _transforms(walk, shape, low, high, spec.dtype)
        return _in_range(_raw(walk, count, np.dtype("<u4")), low, high, spec.dtype).reshape(shape)
    if spec.dtype.kind in "ui" and bounds:
        return _indices(walk, spec.dtype, shape, bounds)
    return _raw(walk, count, spec.dtype).reshape(shape).copy()


def _raw(walk, count: int, dtype: np.dtype) -> np.ndarray:
    """``count`` values of ``dtype`` made of drawn bytes."""
    size = count * dtype.itemsize
    return np.frombuffer(walk.draw(cached(st.binary, min_size=size, max_size=size)), dtype=dtype)


def _in_range(bits: np.ndarray, low: float, high: float, dtype: np.dtype) -> np.ndarray:
    """Floats in ``[low, high]`` from uniform uint32s; all-zero bits give 0.0 when the range
    holds it (the origin: where a shrunk vertex belongs), else ``low``."""
    if low <= 0.0 <= high:
        unit = bits.view("<i4").astype(np.float64) / 2.0**31  # [-1, 1), 0 for zero bits
        values = np.where(unit >= 0, unit * high, unit * -low)
    else:
        values = low + (high - low) * (bits.astype(np.float64) / 2.0**32)
    return np.clip(values.astype(dtype), dtype.type(low), dtype.type(high))


def _transforms(walk, shape: tuple, low: float, high: float, dtype: np.dtype) -> np.ndarray:
    """Rotation + position transforms of ``shape`` ``(..., 4, 3)``: a rotation from a drawn
    quaternion (zero bits: no rotation), a position in ``[low, high]`` (zero bits: the origin).
    Items of shape ``(4, 4)`` are the same rows with the fourth column ``(0, 0, 0, 1)``."""
    if shape[-2:] == (4, 4):
        rows = _transforms(walk, (*shape[:-2], 4, 3), low, high, dtype)
        column = np.broadcast_to(np.array([0, 0, 0, 1], dtype)[:, None], (*shape[:-2], 4, 1))
        return np.concatenate([rows, column], axis=-1).astype(dtype)
    if shape[-2:] != (4, 3):
        raise TypeError(f"rotation hint on items of shape {shape[-2:]}, not (4, 3) or (4, 4)")
    count = int(np.prod(shape[:-2], dtype=np.int64))
    q = _raw(walk, 4 * count, np.dtype("<i4")).astype(np.float64).reshape(count, 4)
    q[~q.any(axis=1), 0] = 1.0  # the simplest quaternion is the identity
    w, x, y, z = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
    rotation = np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)], axis=-1),
        np.stack([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)], axis=-1),
        np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=1)
    position = _in_range(_raw(walk, 3 * count, np.dtype("<u4")), low, high, np.dtype(np.float64))
    matrices = np.concatenate([rotation, position.reshape(count, 1, 3)], axis=1)
    return matrices.astype(dtype).reshape(shape)


def _indices(walk, dtype: np.dtype, shape: tuple, bounds: list[int]) -> np.ndarray:
    """Index arrays: column ``i`` of the last axis below ``bounds[i]`` (one bound: every value)."""
    if 0 in shape:
        return np.zeros(shape, dtype)
    top = int(np.iinfo(dtype).max)
    limits = np.array([min(b, top + 1) for b in bounds], dtype=np.uint64)
    if len(bounds) > 1 and (not shape or shape[-1] != len(bounds)):
        raise TypeError(f"{len(bounds)} index bounds for items of shape {shape}")
    count = int(np.prod(shape, dtype=np.int64))
    bits = _raw(walk, count, np.dtype("<u4")).astype(np.uint64).reshape(shape)
    return np.ascontiguousarray(bits % (limits if len(bounds) > 1 else limits[0]), dtype=dtype)
