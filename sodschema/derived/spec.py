"""The files of ``spec/``: the format documentation, all generated from the schema walk (the
SOD files' and the ``.zfs`` archives').

``sod doc`` writes them and ``tests/test_spec.py`` checks that the committed ones are current;
both take the names and texts from :func:`generate`, so the two cannot disagree.
"""

from __future__ import annotations

from typing import Callable, Iterable

from .diagram import svg
from .docs import archive_markdown, markdown
from .ksy import archive_ksy_text, ksy_text

__all__ = ["FILES", "FORMATS", "generate"]

FILES: dict[str, tuple[str, Callable[[], str]]] = {
    "md": ("sod.md", lambda: markdown(diagram="sod.svg", kaitai="sod.ksy")),
    "ksy": ("sod.ksy", ksy_text),
    "svg": ("sod.svg", svg),
    "zfs-md": ("zfs.md", lambda: archive_markdown(kaitai="zfs.ksy")),
    "zfs-ksy": ("zfs.ksy", archive_ksy_text),
}
"""Format name -> (file name in ``spec/``, the function making its text)."""

FORMATS: tuple[str, ...] = tuple(FILES)
"""The formats ``sod doc --format`` takes (besides ``all``)."""


def generate(formats: Iterable[str] = FORMATS) -> dict[str, str]:
    """File name -> text for each format asked for, in the order of ``FORMATS``.

    ``KeyError`` for a format that is not one of ``FORMATS``.
    """
    wanted = set(formats)
    unknown = wanted - set(FILES)
    if unknown:
        raise KeyError(f"unknown documentation format(s): {sorted(unknown)}; known: {list(FORMATS)}")
    return {FILES[f][0]: FILES[f][1]() for f in FORMATS if f in wanted}
