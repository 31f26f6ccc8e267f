"""The texture folders' level-of-detail chains checked (``X703`` to ``X706``): each ``NAME.N``
copy beside ``NAME.tga`` half the size of the level before it, with no gap and no copy
without its base texture (``docs/check.md`` says how each resolves).
"""

from __future__ import annotations

from pathlib import Path

from ..semantics.checks import Finding
from .checkcodes import TEXTURE_SUFFIX, finding as _finding
from .modresources import Resources
from .texturefiles import LOD_LEVELS
from .tga import HEADER_SIZE, check_tga, read_header

__all__ = ["lod_findings"]


def _dimensions(path: Path) -> tuple[int, int] | str:
    """A TGA file's width and height, or why they cannot be read."""
    problem = check_tga(path)
    if problem:
        return problem
    with open(path, "rb") as f:
        header = read_header(f.read(HEADER_SIZE))
    assert not isinstance(header, str)  # check_tga read the same header
    return header.width, header.height


def lod_findings(resources: Resources) -> dict[Path, list[Finding]]:
    """The texture folders' level-of-detail chains (:attr:`TextureFolder.lods`) checked (X703 to
    X706), by copy; paths are ``""`` (the whole file). Each ``NAME.N`` is compared with the level before it (``NAME.tga``
    for ``NAME.1``): half its width and half its height, rounded down, at least 1."""
    out: dict[Path, list[Finding]] = {}
    if resources.textures is None:
        return out
    lods, textures = resources.textures.lods, resources.textures.files
    sizes: dict[Path, tuple[int, int] | str] = {}

    def size(path: Path) -> tuple[int, int] | str:
        if path not in sizes:
            sizes[path] = _dimensions(path)
        return sizes[path]

    for key in sorted(lods):
        levels = lods[key]
        base = textures.get(key)
        for level in sorted(levels):
            path = levels[level]
            name = path.name
            here = out.setdefault(path, [])
            if base is None and level == min(levels):
                here.append(_finding("X705", f"{name} is a level-of-detail copy, and no {path.stem}{TEXTURE_SUFFIX} "
                                             "is in any texture folder", ""))
            missing = [n for n in LOD_LEVELS if n < level and n not in levels]
            if missing and level == min(n for n in levels if n > missing[-1]):
                here.append(_finding("X704", f"{name} follows a gap: no {', '.join(f'{path.stem}.{n}' for n in missing)} "
                                             "in the texture folders", ""))
            measured = size(path)
            if isinstance(measured, str):
                here.append(_finding("X706", f"{name} is not a readable TGA image: {measured}", ""))
                continue
            before = levels.get(level - 1) if level > 1 else base
            if before is None:
                continue
            previous = size(before)
            if isinstance(previous, str):
                continue  # reported at that file (X706) or, for the base texture, by X702 when a model names it
            expected = (max(1, previous[0] // 2), max(1, previous[1] // 2))
            if measured != expected:
                here.append(_finding("X703", f"{name} is {measured[0]}x{measured[1]}; half of {before.name} "
                                             f"({previous[0]}x{previous[1]}) is {expected[0]}x{expected[1]}", ""))
    return {path: found for path, found in out.items() if found}
