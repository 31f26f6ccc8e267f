"""Parse, build and size SOD files through the one schema, with errors that say where.

Every failure becomes a :class:`~sodschema.base.errors.SodError` naming the field path, the byte
offset and the version. ``sizeof`` walks the schema with the object's values (it never
builds), so it answers from the same field definitions that parse and build use.

Speed: parse, build and sizeof first try the code :mod:`sodschema.codec.fastpath` generates from
this same schema (per version, on first use). That code only ever *declines*: on any input
it does not take, or any failure at all, the interpreted schema runs instead and raises the
error, so errors (class, reason, path, offset) are exactly those of the interpreted path.
``SODSCHEMA_FASTPATH=0`` (or ``sodschema.codec.fastpath.ENABLED = False``) forces the interpreted
path.
"""

from __future__ import annotations

import io
import re
from pathlib import Path
from typing import Any, Callable

from construct import Construct, ConstructError, Container

from . import fastpath
from ..base.errors import (
    BuildOutOfRangeError,
    OutOfRangeError,
    ParseOutOfRangeError,
    SodBuildError,
    SodError,
    SodParseError,
    TrailingBytesError,
    TruncatedError,
)
from ..format.model import Sod
from ..base.outputs import atomic_write
from ..base.paths import PathLike
from ..format.blocks import FieldError
from ..format.records import Record, version_in
from ..format.schema import SOD
from ..format.walk import Block, SchemaError, Walker, root_context

__all__ = ["parse", "build", "sizeof", "load", "save", "size_of", "parse_with", "build_with", "sizeof_with"]



# --------------------------------------------------------------------------------------------
# the fast path, else the interpreted schema


_DECLINED: Any = object()
"""What :func:`_fast` gives when the generated code did not take the input."""


def _fast(operation: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """``operation`` of :mod:`fastpath` (its parse, build or sizeof) on the arguments, or
    :data:`_DECLINED` where the fast path is off, declines or fails in any way: then the
    interpreted schema decides, with its errors. A :class:`SchemaError` (a fault of the
    schema or the generator) is never hidden."""
    if not fastpath.ENABLED:
        return _DECLINED
    try:
        return operation(*args, **kwargs)
    except SchemaError:
        raise
    except Exception:  # declined or failed: the interpreted path decides
        return _DECLINED


# --------------------------------------------------------------------------------------------
# parse


TRAILING = ("error", "keep")
"""What ``parse`` does with bytes after the last section: refuse them, or keep them."""


def parse(data: bytes | bytearray | memoryview, *, trailing: str = "error") -> Sod:
    """Read a whole SOD file from its bytes.

    ``trailing="keep"`` accepts bytes after the last section and keeps them in
    ``Sod.trailing`` (``b""`` when there are none), so that build writes them back; by
    default they are an error saying how many there are and where they start.

    Raises:
        SodParseError: truncated or corrupt data, or (by default) bytes after the end of the file.
        UnsupportedVersionError: a version the codec does not decode (1.0, 1.2, unknown).
    """
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise TypeError(f"parse() takes bytes, not {type(data).__name__}")
    if trailing not in TRAILING:
        raise ValueError(f"trailing must be one of {TRAILING}, not {trailing!r}")
    data = bytes(data)
    fast = _fast(fastpath.parse, data, SOD, trailing=trailing)
    if fast is not _DECLINED:
        return fast
    stream = io.BytesIO(data)
    try:
        sod = SOD.parse_stream(stream, trailing=trailing)
    except Exception as exc:  # every failure becomes a SodError, located by a traced re-read
        raise _locate_parse_error(data, exc, trailing) from None
    end = stream.tell()
    if end != len(data):
        raise TrailingBytesError(len(data) - end, len(data), path="", offset=end, version=sod.version)
    return sod


class _TracedStream(io.BytesIO):
    """Remembers where the last read started: the field that failed, when a parse fails."""

    last_read = 0

    def read(self, size=-1):
        self.last_read = self.tell()
        return super().read(size)

    def readinto(self, buffer):
        self.last_read = self.tell()
        return super().readinto(buffer)


def _locate_parse_error(data: bytes, first: Exception, trailing: str) -> SodError:
    stream = _TracedStream(data)
    exc: Exception = first
    try:
        SOD.parse_stream(stream, trailing=trailing)
    except Exception as again:
        exc = again
    offset = min(stream.last_read, len(data))
    row = version_in(data, SOD)
    version = row.name if row is not None else None
    return _error(exc, parsing=True, path=_field_path(exc), offset=offset, version=version)




# --------------------------------------------------------------------------------------------
# build


def build(sod: Sod) -> bytes:
    """Encode a :class:`Sod` to bytes. Counts are derived; nothing is written on failure.

    Raises:
        SodBuildError: a value the format or the object's version cannot hold, with its path.
    """
    if not isinstance(sod, Sod):
        raise SodBuildError(f"build() takes a Sod, not {type(sod).__name__}")
    fast = _fast(fastpath.build, sod, SOD)
    if fast is not _DECLINED:
        return fast
    stream = io.BytesIO()
    try:
        SOD.build_stream(sod, stream)
    except Exception as exc:
        raise _error(_typed(SOD, sod, exc), parsing=False, path=_field_path(exc), offset=stream.tell(),
                     version=_str_or_none(sod.version)) from None
    return stream.getvalue()


def _typed(schema: Construct, obj: Any, exc: Exception) -> Exception:
    """The build failure ``exc``, of its kind: construct's own blocks (an integer field) raise
    untyped errors, and the size walk, which checks the same values in the same order with
    typed errors, names the kind where it fails at the same field."""
    if getattr(exc, "kind", None) is not None or not isinstance(exc, ConstructError):
        return exc
    try:
        size_of(schema, obj, root_context(sizing=True), "(sizeof)")
    except FieldError as again:
        if again.kind is not None and _field_path(again) == _field_path(exc):
            return again
    except Exception:  # the walk fails otherwise: the build's own error stands
        pass
    return exc


def _str_or_none(value: Any) -> str | None:
    return value if isinstance(value, str) else None


# --------------------------------------------------------------------------------------------
# sizeof: a walk of the schema with the object's values


def sizeof(sod: Sod) -> int:
    """The number of bytes ``build(sod)`` produces, computed from the schema without building.

    Raises:
        SodBuildError: the same value errors that build would raise.
    """
    if not isinstance(sod, Sod):
        raise SodBuildError(f"sizeof() takes a Sod, not {type(sod).__name__}")
    fast = _fast(fastpath.sizeof, sod, SOD)
    if fast is not _DECLINED:
        return fast
    context = root_context(sizing=True)
    try:
        return size_of(SOD, sod, context, "(sizeof)")
    except Exception as exc:
        raise _error(exc, parsing=False, path=_field_path(exc), version=_str_or_none(sod.version)) from None


class _Size(Walker):
    """The size walk: every block answers the size of the value it would build (its
    ``sizeof_value``, or the size :data:`~sodschema.format.walk.BLOCKS` gives for construct's
    own blocks), so the walk holds no rule of its own."""

    name = "sizeof"

    @classmethod
    def kind_rule(cls, block: Block) -> Callable[..., Any] | None:
        return block.size


def size_of(con: Construct, obj: Any, context: Container, path: str) -> int:
    """The size in bytes of ``obj`` built by ``con`` in ``context``."""
    con, rule = _Size.rule_for(con)
    return rule(con, obj, context, path, size_of)


# --------------------------------------------------------------------------------------------
# any other schema of the vocabulary (the game's archives)


def parse_with(schema: Record, data: bytes | bytearray | memoryview) -> Any:
    """Parse ``data`` through ``schema`` (a record of the vocabulary), with the errors of
    :func:`parse`: a :class:`SodParseError` naming the field path and byte offset."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise TypeError(f"parse takes bytes, not {type(data).__name__}")
    data = bytes(data)
    stream = _TracedStream(data)
    try:
        return schema.parse_stream(stream)
    except Exception as exc:  # every failure becomes a SodError, located where the read was
        offset = min(stream.last_read, len(data))
        raise _error(exc, parsing=True, path=_field_path(exc), offset=offset) from None


def build_with(schema: Record, obj: Any) -> bytes:
    """Build ``obj`` through ``schema``, with the errors of :func:`build`."""
    if not isinstance(obj, schema.cls):
        raise SodBuildError(f"build takes a {schema.cls.__name__}, not {type(obj).__name__}")
    stream = io.BytesIO()
    try:
        schema.build_stream(obj, stream)
    except Exception as exc:
        raise _error(_typed(schema, obj, exc), parsing=False, path=_field_path(exc), offset=stream.tell()) from None
    return stream.getvalue()


def sizeof_with(schema: Record, obj: Any) -> int:
    """The bytes ``build_with(schema, obj)`` makes, from a walk of the schema (no build)."""
    if not isinstance(obj, schema.cls):
        raise SodBuildError(f"sizeof takes a {schema.cls.__name__}, not {type(obj).__name__}")
    try:
        return size_of(schema, obj, root_context(sizing=True), "(sizeof)")
    except Exception as exc:
        raise _error(exc, parsing=False, path=_field_path(exc)) from None


# --------------------------------------------------------------------------------------------
# files


def load(path: PathLike, *, trailing: str = "error") -> Sod:
    """Read and parse a SOD file (``trailing`` as in :func:`parse`). A ``SodError`` from it
    names the file in its ``file`` (and its message)."""
    data = Path(path).read_bytes()
    try:
        return parse(data, trailing=trailing)
    except SodError as exc:
        raise exc.in_file(path) from None


def save(sod: Sod, path: PathLike) -> int:
    """Build ``sod`` and write it to ``path`` atomically; returns the number of bytes written.

    The object is built in memory first, so a build error leaves the file system untouched,
    and the bytes go to a temporary file in the same folder that replaces ``path`` only once
    complete: a failed save never leaves a partial file.
    """
    return atomic_write(path, build(sod))


# --------------------------------------------------------------------------------------------
# error wording


def _field_path(exc: Exception) -> str:
    """``(parsing) -> nodes -> nodes[3] -> mesh -> mesh`` -> ``nodes[3].mesh``."""
    raw = getattr(exc, "path", None)
    if not raw:
        return ""
    parts: list[str] = []
    for part in raw.split(" -> ")[1:]:
        if not part or part == "None" or part == "(???)":
            continue
        if parts and (part == parts[-1] or part.startswith(parts[-1] + "[")):
            parts[-1] = part
            continue
        parts.append(part)
    return ".".join(parts)


def _error(exc: Exception, *, parsing: bool, **where: Any) -> SodError:
    """The :class:`SodError` for a failure of the schema: of the kind the block named (with its
    fields), a short read of construct's own blocks as a :class:`TruncatedError`, else the
    plain parse or build error; ``where`` is its path, offset and version."""
    plain = SodParseError if parsing else SodBuildError
    kind = getattr(exc, "kind", None)
    if kind is None:
        short = _SHORT_READ.match(_text(exc)) if parsing and isinstance(exc, ConstructError) else None
        if short:
            return TruncatedError(int(short.group(1)), int(short.group(2)), **where)
        return plain(_reason(exc), **where)
    if kind is OutOfRangeError:  # the block does not know which way the value went; the codec does
        kind = ParseOutOfRangeError if parsing else BuildOutOfRangeError
    if issubclass(kind, plain):
        return kind(**getattr(exc, "fields", {}), **where)
    return plain(_reason(exc), **where)  # a parse kind met while building (a bad name): a build error


_SHORT_READ = re.compile(r"stream read less than specified amount, expected (\d+), found (\d+)")


def _text(exc: ConstructError) -> str:
    """A construct error's message without the path construct puts before it."""
    text = str(exc)
    if getattr(exc, "path", None) and text.startswith("Error in path"):
        text = text.split("\n", 1)[1] if "\n" in text else ""
    return text


def _reason(exc: Exception) -> str:
    if isinstance(exc, ConstructError):
        text = _text(exc)
        short = _SHORT_READ.match(text)
        if short:
            return TruncatedError.reason_of(needed=int(short.group(1)), available=int(short.group(2)))
        return text or type(exc).__name__
    return f"unexpected {type(exc).__name__}: {exc}"
