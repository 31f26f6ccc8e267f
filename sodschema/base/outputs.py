"""Writing output files safely: atomically, inside the output folder, never over an input.

Names that come from a SOD file (texture and node names) may hold anything: ``..``, path
separators, drive letters, control characters. :func:`safe_name` turns such a name into one
plain file name, and :func:`path_inside` refuses any path that would leave its folder.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Iterable

from .errors import SodError
from .paths import PathLike

__all__ = ["OutputError", "safe_name", "path_inside", "atomic_write", "refuse_overwriting_inputs", "same_file_name",
           "PICTURE_FORMATS", "FILE_FORMATS"]


PICTURE_FORMATS = {".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG", ".bmp": "BMP", ".tif": "TIFF", ".tiff": "TIFF"}
"""Picture suffixes (lower case) and the Pillow format each is written in (``sod render``)."""

FILE_FORMATS = {".sod": "SOD", ".json": "JSON", ".gltf": "glTF", ".glb": "binary glTF",
                **{suffix: f"{kind} picture" for suffix, kind in PICTURE_FORMATS.items()}}
"""Every suffix (lower case) of a file some ``sod`` command writes, and what such a file holds."""

_UNSAFE = re.compile(r"[\x00-\x1f\x7f/\\:*?\"<>|]")
_RESERVED = {"CON", "PRN", "AUX", "NUL", *(f"COM{i}" for i in range(1, 10)), *(f"LPT{i}" for i in range(1, 10))}


class OutputError(SodError, OSError):
    """An output that would escape its folder, replace an input or an existing file unasked.

    One of the :class:`~sodschema.base.errors.SodError` family, and an ``OSError`` as well, so
    that a caller catching either gets it."""


def safe_name(name: str, *, default: str = "unnamed", max_length: int = 120) -> str:
    """One plain file name made from an untrusted name.

    Path separators, drive colons, control and shell-hostile characters become ``_``;
    leading dots and spaces are dropped (no ``..``, no hidden files); reserved device names
    (with any extension: ``CON.png``) get a ``_`` after the device name; the result is never
    empty and at most ``max_length`` characters.
    """
    cleaned = _UNSAFE.sub("_", name).strip().lstrip(".").strip()
    cleaned = cleaned.rstrip(". ")
    if not cleaned:
        cleaned = default
    stem, dot, rest = cleaned.partition(".")
    if stem.rstrip(" ").upper() in _RESERVED:  # Windows reserves CON.png as much as CON
        cleaned = f"{stem}_{dot}{rest}"
    return cleaned[:max_length]


def path_inside(folder: PathLike, name: str) -> Path:
    """``folder / safe_name(name)``, checked to resolve inside ``folder``."""
    base = Path(folder).resolve()
    target = (base / safe_name(name)).resolve()
    if target.parent != base:
        raise OutputError(f"output name {name!r} would leave {base}")
    return target


def same_file_name(a: PathLike, b: PathLike) -> bool:
    """Whether two paths name the same file as Windows and macOS see it: compared without case
    (``Ship.SOD`` is ``ship.sod``)."""
    return str(a).casefold() == str(b).casefold()


def refuse_overwriting_inputs(output: PathLike, inputs: Iterable[PathLike], *, force: bool = False) -> None:
    """Raise :class:`OutputError` when ``output`` is one of ``inputs`` (unless ``force``).

    Paths are compared resolved and without case, so ``ship.sod`` is refused for an input
    ``Ship.SOD`` on every system (on Windows and macOS it would replace it)."""
    if force:
        return
    out = Path(output).resolve()
    for item in inputs:
        if same_file_name(Path(item).resolve(), out):
            raise OutputError(f"{output} is an input; refusing to overwrite it (use --force)")


def atomic_write(path: PathLike, data: bytes) -> int:
    """Write ``data`` to ``path`` through a temporary file in the same folder.

    The file at ``path`` is replaced only once the new bytes are complete on disk, so an
    interrupted or failed write leaves either the old file or none, never a partial one.
    Errors name ``path`` (never the temporary file) and say what is wrong with it.
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    import tempfile  # here, not at import: it costs every command's start-up and only writers need it

    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise _write_error(target, folder, exc) from None
    try:
        # mkstemp makes the file private (0600); give it the mode a plain open() would have
        os.chmod(tmp, _file_mode(target))
        with os.fdopen(fd, "wb") as out:
            out.write(data)
            out.flush()
            os.fsync(out.fileno())
        os.replace(tmp, target)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise _write_error(target, folder, exc) from None
        raise
    return len(data)


def _write_error(target: Path, folder: Path, exc: OSError) -> OutputError:
    """What is wrong with ``target``, in words that name it, not the temporary file."""
    if not folder.exists():
        why = f"folder {folder} does not exist"
    elif not folder.is_dir():
        why = f"{folder} is not a folder"
    elif target.is_dir():
        why = "it is a folder"
    else:
        why = exc.strerror or str(exc)
    return OutputError(f"cannot write {target}: {why}")


def _file_mode(target: Path) -> int:
    """The mode of the file being replaced, or 0666 less the umask for a new file."""
    try:
        return target.stat().st_mode & 0o7777
    except OSError:
        pass
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask
