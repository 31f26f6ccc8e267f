"""What every building block shares: :class:`FieldError`, the one error a block raises (with
the field's path, and the :class:`~sodschema.base.errors.SodError` kind the codec raises for
it), and :func:`bytes_left`, how much of a stream is left to read."""

from __future__ import annotations

import io
from typing import Any

from construct import (
    ConstructError,
)

from ..base import errors

__all__ = ["FieldError", "bytes_left"]


class FieldError(ConstructError):
    """A value that cannot be parsed or built, raised with the construct path of its field.

    ``kind`` is the :class:`~sodschema.base.errors.SodError` class the codec raises for it and
    ``fields`` that class's fields (the message is made from them, by the kind); without a
    kind, the codec raises the plain parse or build error with ``message``.

    >>> error = FieldError(kind=errors.TruncatedError, needed=4, available=1, path="(parsing) -> x")
    >>> error.kind.__name__, error.fields["needed"], error.message
    ('TruncatedError', 4, 'file ends inside this field: 4 bytes needed, 1 left')
    """

    def __init__(self, message: str = "", path: str | None = None, *,
                 kind: type[errors.SodError] | None = None, **fields: Any) -> None:
        if kind is not None and not message:
            message = kind.reason_of(**fields)  # type: ignore[attr-defined]
        super().__init__(message, path=path)
        self.message = message
        self.kind = kind
        self.fields = fields

    def at(self, path: str) -> "FieldError":
        """The same error, of the same kind, at ``path``."""
        return type(self)(self.message, path=path, kind=self.kind, **self.fields)


def bytes_left(stream) -> int | None:
    """Bytes from the position to the end of a seekable stream; ``None`` if it cannot tell."""
    try:
        here = stream.tell()
        end = stream.seek(0, io.SEEK_END)
        stream.seek(here)
    except (AttributeError, OSError, ValueError):
        return None
    return end - here
