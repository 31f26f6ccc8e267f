"""The one exception family of sodschema.

Every failure to parse or build a SOD file is a :class:`SodError`. It says what went wrong
(``reason``), where (``path``, the field path such as ``nodes[3].mesh.vertex_lighting_groups[0]
.faces``, and ``offset``, the byte offset in the file), and for which format version.
"""

from __future__ import annotations

__all__ = [
    "SodError",
    "SodParseError",
    "SodBuildError",
    "UnsupportedVersionError",
]


class SodError(ValueError):
    """A SOD file or object that the codec cannot handle.

    Attributes:
        reason: what is wrong, in words.
        path: the field path, e.g. ``nodes[3].mesh.texcoords``; ``""`` for the whole file.
        offset: the byte offset in the file (parse) or in the output (build), or ``None``.
        version: the format version involved (``"1.8"``), or ``None`` where unknown.
    """

    def __init__(
        self,
        reason: str,
        *,
        path: str = "",
        offset: int | None = None,
        version: str | None = None,
    ) -> None:
        self.reason = reason
        self.path = path
        self.offset = offset
        self.version = version
        super().__init__(self._message())

    def _message(self) -> str:
        where = []
        if self.path:
            where.append(f"at {self.path}")
        if self.offset is not None:
            where.append(f"byte offset {self.offset} (0x{self.offset:x})")
        if self.version is not None:
            where.append(f"version {self.version}")
        return f"{self.reason} [{', '.join(where)}]" if where else self.reason

    def __reduce__(self):  # keep keyword-only attributes through pickling (multiprocessing)
        return (_rebuild, (type(self), self.reason, self.path, self.offset, self.version))


def _rebuild(cls, reason, path, offset, version):
    return cls(reason, path=path, offset=offset, version=version)


class SodParseError(SodError):
    """The bytes are not a SOD file this codec can read (truncated, corrupt, trailing bytes)."""


class SodBuildError(SodError):
    """The object cannot be encoded: a value the format or its version cannot hold."""


class UnsupportedVersionError(SodParseError):
    """The file's version is known but not decoded yet (1.0, 1.2), or not known at all."""
