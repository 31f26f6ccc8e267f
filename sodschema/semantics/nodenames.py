"""Node names a writer makes: unique, recognisable, within the game's limits.

A SOD file links a node to its parent by name (reference 5.4), and the game and the community's
readers find nodes by name, so a writer that makes names (a glTF import, a Blender export of a
new scene) gives every node a name no other node has. A repeated name keeps its first holder
and the others take a numbered suffix, as stock files number their copies
(``portwinganimnode.1``, ``portwinganimnode.2``); a name too long for the game's tools is cut to
make room for the suffix. Real files that repeat names are not renamed: this module is for
names a writer makes, never for a file that is only copied.
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["NAME_LIMIT", "unique_names", "fit_name"]

NAME_LIMIT = 29
"""The longest node name, in bytes, that a writer makes. The engine's limit is not known
(reference 9.6); the community's tools read names into 30-byte buffers with a terminating NUL,
so 29 bytes is what every reader holds. The longest name of the real files is 22 bytes."""


def fit_name(name: str, limit: int = NAME_LIMIT) -> str:
    """``name`` cut to at most ``limit`` bytes of latin-1 (the format's names are 8-bit).

    >>> fit_name("a" * 40)
    'aaaaaaaaaaaaaaaaaaaaaaaaaaaaa'
    """
    data = name.encode("latin-1", "replace")
    return data[:limit].decode("latin-1") if len(data) > limit else name


def unique_names(names: Sequence[str], limit: int = NAME_LIMIT, *,
                 separators: Sequence[str] | None = None, kept: Sequence[bool] | None = None) -> list[str]:
    """``names`` made unique and at most ``limit`` bytes each, in order: the first holder of a
    name keeps it; each later one takes the first ``NAME.N`` (N from 1) that no other name
    holds or will hold, ``NAME`` cut so that the suffix fits. Names compare as the game's Windows file system and its look-ups do,
    ignoring case (``Hull`` and ``hull`` are one name). Unique names within the limit come back
    unchanged; an empty name stays empty (it means no name, as a root's null parent does).
    ``separators`` gives each name the text before its number (``.`` for all by default): a
    sprite node's name selects its sprite by the part before its first ``_``, so a writer
    numbers sprites ``redstrobe_1`` to keep that part. ``kept`` marks names the writer did
    not make (a real file's, restored): they stay as they are, repeats among them too, and
    no other name takes one of them.

    >>> unique_names(["hull", "Hull", "hull", "hull.1", "engine"])
    ['hull', 'Hull.2', 'hull.3', 'hull.1', 'engine']
    >>> unique_names(["x" * 40, "x" * 40])[1]
    'xxxxxxxxxxxxxxxxxxxxxxxxxxx.1'
    >>> unique_names(["redstrobe", "redstrobe"], separators=["_", "_"])
    ['redstrobe', 'redstrobe_1']
    >>> unique_names(["hull", "strobe", "strobe", "strobe"], kept=[False, True, True, False])
    ['hull', 'strobe', 'strobe', 'strobe.1']
    """
    out = [n if kept is not None and kept[i] else fit_name(n, limit) if n else n for i, n in enumerate(names)]
    taken = {n.lower() for n in out if n}
    seen: set[str] = {n.lower() for i, n in enumerate(out) if kept is not None and kept[i]}
    for i, name in enumerate(out):
        key = name.lower()
        if kept is not None and kept[i]:
            continue
        if not name or key not in seen:
            seen.add(key)
            continue
        n = 1
        while True:
            suffix = f"{separators[i] if separators is not None else '.'}{n}"
            candidate = fit_name(name, limit - len(suffix)) + suffix
            if candidate.lower() not in taken and candidate.lower() not in seen:
                break
            n += 1
        out[i] = candidate
        taken.add(candidate.lower())
        seen.add(candidate.lower())
    return out
