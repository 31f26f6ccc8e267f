"""The bulk numpy arrays of the schema: :class:`ArraySpec`, the element type of an array (a
little-endian dtype and the shape of one item: VECTOR3, FACE, MATRIX34 ...), and
:class:`BulkArray`, ``count`` items read and written in one step as a numpy array."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from construct import (
    Construct,
    evaluate,
    stream_read,
    stream_write,
)

from ..base import errors
from .blockbase import FieldError, bytes_left

__all__ = ["ArraySpec", "VEC2", "VEC3", "COLOUR", "MATRIX34", "MATRIX44", "FACE", "CORNER", "INDEX", "SCALAR",
           "BulkArray"]


@dataclass(frozen=True)
class ArraySpec:
    """The element type of a bulk array: a little-endian dtype and the shape of one item.

    >>> VEC3.item_size, FACE.item_shape, FACE.dtype.str
    (12, (3, 2), '<u2')
    >>> VEC2.coerce([[0, 1], [1, 0]]).dtype.str
    '<f4'
    """

    name: str
    """The format's name for one item: VECTOR3, FACE, MATRIX34 ..."""
    dtype: np.dtype
    item_shape: tuple[int, ...]
    parts: tuple[str, ...] = ()
    """Words for the axes of one item, outermost first (a FACE's three corners)."""

    @property
    def item_size(self) -> int:
        return int(self.dtype.itemsize * int(np.prod(self.item_shape, dtype=np.int64)))

    def coerce(self, value: Any, *, count: int | None = None) -> Any:
        """Turn a nested sequence into an array of this spec; keep an ndarray as it is.

        An ndarray is left alone so that its dtype and shape are checked, not silently
        converted, when it is built. ``count`` is the item count of a fixed-size value.
        """
        if isinstance(value, np.ndarray) or value is None:
            return value
        try:
            arr = np.array(value, dtype=self.dtype)
        except (TypeError, ValueError, OverflowError) as exc:
            raise ValueError(f"cannot make {self.name} items of {self.dtype} from {value!r}: {exc}") from None
        if arr.size == 0 and count is None:
            arr = arr.reshape((0, *self.item_shape))
        return arr

    def check(self, obj: Any, count: int | None, path: str) -> np.ndarray:
        """Validate an array to be built; ``count`` None means one item with no leading axis."""
        if not isinstance(obj, np.ndarray):
            raise FieldError(
                f"expected a numpy array of {self.name} ({self.dtype.str}), got {type(obj).__name__}",
                path=path,
            )
        shape = self.item_shape if count is None else (count, *self.item_shape)
        if obj.dtype != self.dtype:
            raise FieldError(
                f"expected dtype {self.dtype.str} ({self.dtype.name}), got {obj.dtype.str}: "
                f"convert it with .astype({self.dtype.str!r}) if that is what you mean",
                path=path,
            )
        if obj.shape != shape:
            want = ("n", *self.item_shape) if count is not None else self.item_shape
            raise FieldError(f"expected shape {_shape(want)}, got {_shape(obj.shape)}", path=path)
        return obj


def _shape(shape: tuple) -> str:
    return "(" + ", ".join(str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"


VEC2 = ArraySpec("VECTOR2", np.dtype("<f4"), (2,))
VEC3 = ArraySpec("VECTOR3", np.dtype("<f4"), (3,))
COLOUR = ArraySpec("COLOUR", np.dtype("<f4"), (3,))
MATRIX34 = ArraySpec("MATRIX34", np.dtype("<f4"), (4, 3))
MATRIX44 = ArraySpec("MATRIX44", np.dtype("<f4"), (4, 4))
FACE = ArraySpec("FACE", np.dtype("<u2"), (3, 2), ("corner",))
CORNER = ArraySpec("CORNER", np.dtype("<u2"), (2,))
INDEX = ArraySpec("UINT16", np.dtype("<u2"), ())
SCALAR = ArraySpec("FLOAT", np.dtype("<f4"), ())


def _read_array(stream, spec: ArraySpec, shape: tuple[int, ...], path: str) -> np.ndarray:
    want = spec.dtype.itemsize * int(np.prod(shape, dtype=np.int64))
    if want == 0:
        return np.empty(shape, dtype=spec.dtype)
    left = bytes_left(stream)
    if left is not None and left < want:
        # a count says more than the rest of the data holds: refuse before allocating. Reading
        # what is left puts the failure at this array's first byte, where the codec reports it.
        stream.read(left)
        raise FieldError(kind=errors.TruncatedError, needed=want, available=left, what=f"{spec.name} data", path=path)
    arr = np.empty(shape, dtype=spec.dtype)
    readinto = getattr(stream, "readinto", None)
    if readinto is not None:
        got = readinto(arr.reshape(-1).view(np.uint8).data)
        if got != want:
            raise FieldError(kind=errors.TruncatedError, needed=want, available=got, what=f"{spec.name} data",
                             path=path)
        return arr
    data = stream_read(stream, want, path)
    return np.frombuffer(data, dtype=spec.dtype).reshape(shape).copy()


class BulkArray(Construct):
    """``count`` items of one ``ArraySpec``, decoded and encoded in one step as a numpy array.

    With ``count=None`` the field is a single fixed-shape item (a MATRIX34, a COLOUR) with
    no leading axis. Float bits, NaN payloads included, pass through untouched.

    >>> from construct import Int16ul, Struct, this
    >>> points = Struct("count" / Int16ul, "xyz" / BulkArray(VEC3, this.count))
    >>> got = points.parse(bytes.fromhex("0100") + bytes(12))
    >>> got.xyz.shape, got.xyz.dtype.str
    ((1, 3), '<f4')
    >>> BulkArray(COLOUR).build(np.array([1.0, 0.5, 0.0], "<f4")).hex()
    '0000803f0000003f00000000'
    """

    leaf = True
    same_in_every_version = True

    def __init__(self, spec: ArraySpec, count: Any = None) -> None:
        super().__init__()
        self.spec = spec
        self.count = count

    def _shape(self, context) -> tuple[int, ...]:
        if self.count is None:
            return self.spec.item_shape
        return (int(evaluate(self.count, context)), *self.spec.item_shape)

    def _parse(self, stream, context, path):
        return _read_array(stream, self.spec, self._shape(context), path)

    def _build(self, obj, stream, context, path):
        count = None if self.count is None else evaluate(self.count, context)
        arr = self.spec.check(obj, count, path)
        stream_write(stream, arr.tobytes(), arr.nbytes, path)
        return obj

    def _sizeof(self, context, path):
        if self.count is None:
            return self.spec.item_size
        return super()._sizeof(context, path)

    def sizeof_value(self, obj, context, path, size_of):
        # the count field is derived from this array, so its length is the count
        count = None
        if self.count is not None:
            count = obj.shape[0] if isinstance(obj, np.ndarray) and obj.ndim else -1
        return self.spec.check(obj, count, path).nbytes
