"""The archives' fields stored where they stand (:mod:`sodschema.format.archiveblocks` holds
the blocks that place data elsewhere): :class:`FixedText`, a name in a fixed number of bytes,
and :class:`Ciphered`, bytes stored XORed with a key. Each is a construct class with the same
declarations as the SOD blocks (see :class:`sodschema.format.walk.Block`) and raises
:class:`FieldError` alone, of the archive's kinds (:mod:`sodschema.base.errors`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from construct import Construct, Subconstruct, evaluate, stream_read, stream_write

from .blocks import FieldError, bytes_left
from .valuekinds import Text
from ..base import errors

__all__ = ["FixedText", "Ciphered"]


class FixedText(Construct):
    r"""A name in a fixed number of bytes: the text, then NUL bytes to the end of the field (a
    name that fills the field has no NUL). Text is latin-1, byte for byte.

    Refused, reading and writing alike: a NUL inside the name, padding that is not all NUL
    (bytes a rewrite would lose) and a name no file could safely take: empty, ``.`` or ``..``,
    holding a path separator (``/``, ``\``), a drive colon or a control character.

    ``length`` is an expression (an earlier field); ``file_name=False`` takes any name.

    >>> from construct import Int8ul, Struct, this
    >>> NAMED = Struct("size" / Int8ul, "name" / FixedText(this.size))
    >>> NAMED.build({"size": 6, "name": "a.odf"})
    b'\x06a.odf\x00'
    >>> NAMED.parse(b"\x04abcd").name  # a name that fills its field has no NUL
    'abcd'
    """

    leaf = True
    same_in_every_version = True
    fast = False
    holds = Text

    UNSAFE = frozenset("/\\:") | frozenset(chr(c) for c in range(32))
    """The characters a file name may not hold: separators, the drive colon, controls."""

    def __init__(self, length: Any, *, file_name: bool = True, encoding: str = "latin-1") -> None:
        super().__init__()
        self.length = length
        self.file_name = file_name
        self.encoding = encoding

    def _size(self, context, path) -> int:
        size = evaluate(self.length, context)
        if isinstance(size, bool) or not isinstance(size, int) or size < 1:
            raise FieldError(f"a name field of {size!r} bytes cannot hold a name", path=path)
        return size

    def check(self, text: str, path: str) -> None:
        """Refuse a name that is no safe file name (where ``file_name`` is true)."""
        if not self.file_name:
            return
        if text in ("", ".", ".."):
            raise FieldError(kind=errors.EntryNameError, name=text, problem="is not a file name", path=path)
        bad = sorted(set(text) & self.UNSAFE)
        if bad:
            raise FieldError(kind=errors.EntryNameError, name=text, path=path,
                             problem=f"holds {', '.join(repr(c) for c in bad)}: a name is one file name, "
                             "with no path separator, drive colon or control character")

    def _parse(self, stream, context, path):
        size = self._size(context, path)
        left = bytes_left(stream)
        if left is not None and left < size:
            stream.read(left)
            raise FieldError(kind=errors.TruncatedError, needed=size, available=left, what="a name", path=path)
        raw = stream_read(stream, size, path)
        end = raw.find(b"\0")
        if end < 0:
            end = size  # a name that fills the field has no NUL (one stock name does)
        if raw[end:].strip(b"\0"):
            raise FieldError(kind=errors.EntryNameError, name=raw[:end].decode(self.encoding), path=path,
                             problem=f"is followed by bytes other than NUL padding: {raw[end:]!r}")
        text = raw[:end].decode(self.encoding)
        self.check(text, path)
        return text

    def _encode(self, obj, context, path) -> bytes:
        if not isinstance(obj, str):
            raise FieldError(f"expected a str, got {type(obj).__name__}", path=path)
        self.check(obj, path)
        try:
            data = obj.encode(self.encoding)
        except UnicodeEncodeError as exc:
            raise FieldError(f"character {obj[exc.start]!r} in {obj!r} cannot be stored: names are 8-bit "
                             "(one byte per character, U+0000 to U+00FF)", path=path) from None
        if b"\0" in data:
            raise FieldError(f"name {obj!r} holds a NUL", path=path)
        size = self._size(context, path)
        if len(data) > size:
            raise FieldError(f"name {obj!r} is {len(data)} bytes: at most {size} fit", path=path)
        return data + bytes(size - len(data))

    def _build(self, obj, stream, context, path):
        data = self._encode(obj, context, path)
        stream_write(stream, data, len(data), path)
        return obj

    def _sizeof(self, context, path):
        return self._size(context, path)

    def sizeof_value(self, obj, context, path, size_of):
        return len(self._encode(obj, context, path))


class Ciphered(Subconstruct):
    """Bytes stored ciphered: every whole 32-bit little-endian word XORed with the key, the
    last ``size % 4`` bytes stored as they are. A key of 0 stores them unchanged; the cipher
    is its own inverse.

    The value is the plain bytes; ``key`` is an expression (an earlier field).

    >>> from construct import Bytes
    >>> Ciphered(0x01020304, Bytes(6)).build(b"abcdef")  # 'abcd' XORed, 'ef' plain
    b'eaaeef'
    >>> Ciphered(0x01020304, Bytes(6)).parse(b"eaaeef")
    b'abcdef'
    """

    parts = ("subcon",)
    same_in_every_version = True
    fast = False

    WORD = 4
    """The bytes of one ciphered word."""

    def __init__(self, key: Any, subcon) -> None:
        super().__init__(subcon)
        self.key = key

    @classmethod
    def apply(cls, data: bytes, key: int) -> bytes:
        """``data`` ciphered (or deciphered) with ``key``."""
        whole = len(data) - len(data) % cls.WORD
        if not key or not whole:
            return bytes(data)
        words = np.frombuffer(data, dtype="<u4", count=whole // cls.WORD) ^ np.uint32(key)
        return words.tobytes() + bytes(data[whole:])

    def _key(self, context, path) -> int:
        key = evaluate(self.key, context)
        if isinstance(key, bool) or not isinstance(key, int) or not 0 <= key < 1 << 32:
            raise FieldError(kind=errors.OutOfRangeError, what="key", value=key,
                             allowed="a UINT32, 0 to 4,294,967,295", path=path)
        return key

    def _parse(self, stream, context, path):
        return self.apply(self.subcon._parsereport(stream, context, path), self._key(context, path))

    def _build(self, obj, stream, context, path):
        if not isinstance(obj, (bytes, bytearray)):
            raise FieldError(f"expected bytes, got {type(obj).__name__}", path=path)
        self.subcon._build(self.apply(obj, self._key(context, path)), stream, context, path)
        return obj

    def _sizeof(self, context, path):
        return self.subcon._sizeof(context, path)

    def sizeof_value(self, obj, context, path, size_of):
        if not isinstance(obj, (bytes, bytearray)):
            raise FieldError(f"expected bytes, got {type(obj).__name__}", path=path)
        self._key(context, path)
        return len(obj)  # the cipher keeps the length
