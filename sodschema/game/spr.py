"""The game's sprite tables (``Sprites/*.spr``): what sprite and emitter nodes of a SOD file name.

A ``.spr`` file is text, one statement a line, worked out from the stock *Armada* tables:

- ``#`` starts a comment, anywhere on a line (``sprite=test    # this is the sprite_node #``),
  and so does ``//`` (``... (1,1,1) //billboard``). Blank lines are ignored.
- The first statement is the word ``sprite_table``.
- ``@include NAME``: another table, looked up by file name case-insensitively among the tables
  given (``@include tex_anim_gui.spr`` is ``TEX_ANIM_gui.SPR``).
- Settings that apply to the lines after them: ``@reference=N``, ``@referenceWidth=N``,
  ``@referenceHeight=N`` (whole numbers), ``@tmaterial=NAME``, ``@skip=VALUE``.
- A sprite (an area of a texture): ``NAME TEXTURE U V W H`` (four whole numbers), then options
  each starting with ``@`` (``@anim=tex4x4_smoke``, ``@cursor``, ``@origin=(16,16)``).
- ``@sprite_node NAME SPRITE ANIMATION (W,H) (R,G,B) [billboard]``: what a sprite node of a
  SOD file names. Two stock lines have unbalanced parentheses (``(.7,.7))``, ``(1,1,1``): such
  a line is a problem, but its name is still taken as defined, as the game evidently reads it.
- ``@animation NAME``, then ``FIELD KEYS LENGTH INTERPOLATION`` (``colour 3 0.8 linear``),
  then ``@auto=...``, ``@keyframes`` and keyframe lines of numbers and ``(a,b,c)`` tuples (in
  any order: two stock animations have no ``@keyframes`` line). The animation ends at the
  first line that is none of these.
- ``@emitter NAME``, lines ``key=value``, ``@end_emitter``: what an emitter node names.

:func:`parse_spr` reads one table and never raises: a line it does not understand is a
:class:`SprProblem` with its line number, and the rest is still read. :func:`load_tables`
reads every table of some folders and resolves their includes within them.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator

__all__ = ["HEADER", "SPR_SUFFIX", "SprProblem", "SpriteTable", "SpriteTables", "load_tables", "parse_spr"]

SPR_SUFFIX = ".spr"
HEADER = "sprite_table"
"""The word a table begins with."""

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)"
_IS_NUMBER = re.compile(_NUMBER + r"\Z")
_IS_INTEGER = re.compile(r"[-+]?\d+\Z")
_TUPLE = re.compile(r"\(\s*" + _NUMBER + r"(?:\s*,\s*" + _NUMBER + r")*\s*\)\Z")
_LOOSE_TUPLE = re.compile(r"\(*\s*" + _NUMBER + r"(?:\s*,\s*" + _NUMBER + r")*\s*\)*\Z")
_COMMENT = re.compile(r"#|//")
_SETTINGS_INTEGER = ("reference", "referencewidth", "referenceheight")
_SETTINGS_TEXT = ("tmaterial", "skip")


@dataclass(frozen=True)
class SprProblem:
    """A line of a table that the reader does not understand (or a table it cannot read)."""

    file: Path
    line: int
    """1-based; 0 for the whole file."""
    text: str
    """The line as written (without its end of line)."""
    reason: str
    include: str = ""
    """For an ``@include`` that names no table given: the name it includes."""


@dataclass
class SpriteTable:
    """What one ``.spr`` file defines, each name lower-cased, with the line it is on."""

    path: Path
    sprite_nodes: dict[str, int] = field(default_factory=dict)
    emitters: dict[str, int] = field(default_factory=dict)
    sprites: dict[str, int] = field(default_factory=dict)
    animations: dict[str, int] = field(default_factory=dict)
    includes: list[tuple[str, int, str]] = field(default_factory=list)
    """``(name as written, line number, line)`` of each ``@include``."""
    problems: list[SprProblem] = field(default_factory=list)


def _statements(text: str) -> Iterator[tuple[int, str, list[str]]]:
    """``(line number, line, words)`` of each line with something before its comment."""
    for number, line in enumerate(text.splitlines(), 1):
        code = _COMMENT.split(line, 1)[0]
        words = code.split()
        if words:
            yield number, line, words


def _numbers(words: list[str]) -> bool:
    return all(_IS_NUMBER.match(w) or _TUPLE.match(w) for w in words)


def parse_spr(text: str, path: Path | str = "<text>") -> SpriteTable:
    """One table from its text; bad lines become :attr:`SpriteTable.problems`."""
    table = SpriteTable(Path(path))
    bad = table.problems.append

    def problem(number: int, line: str, reason: str) -> None:
        bad(SprProblem(table.path, number, line, reason))

    state = "start"  # start, top, animation, keyframes, emitter
    emitter_line = (0, "")
    for number, line, words in _statements(text):
        head = words[0]
        low = head.lower()
        if state == "start":
            state = "top"
            if low == HEADER and len(words) == 1:
                continue
            problem(number, line, f"a sprite table begins with the line {HEADER!r}")
        if state == "emitter":
            if low == "@end_emitter":
                state = "top"
                continue
            if head.startswith("@"):
                problem(emitter_line[0], emitter_line[1], "@emitter without @end_emitter")
                state = "top"
            else:
                if len(words) != 1 or "=" not in head or head.startswith("="):
                    problem(number, line, "an emitter line is one key=value")
                continue
        if state == "animation":  # the line after @animation NAME
            state = "keyframes"
            if (len(words) == 4 and not head.startswith("@") and _IS_INTEGER.match(words[1])
                    and _IS_NUMBER.match(words[2])):
                continue
            problem(number, line, "after @animation: FIELD KEYS LENGTH INTERPOLATION (e.g. colour 3 0.8 linear)")
            if not head.startswith("@"):
                continue
        if state == "keyframes":
            if low == "@keyframes" or low.startswith("@auto="):
                continue
            if _numbers(words):
                continue
            state = "top"
        _top(table, number, line, words, problem)
        if low == "@animation" and len(words) == 2:
            state = "animation"
        elif low == "@emitter" and len(words) == 2:
            state, emitter_line = "emitter", (number, line)
    if state == "start":
        problem(0, "", f"empty: a sprite table begins with the line {HEADER!r}")
    elif state == "emitter":
        problem(emitter_line[0], emitter_line[1], "@emitter without @end_emitter")
    return table


def _top(table: SpriteTable, number: int, line: str, words: list[str], problem) -> None:
    head = words[0]
    low = head.lower()
    if low == "@sprite_node":
        if len(words) < 6 or not (_LOOSE_TUPLE.match(words[4]) and _LOOSE_TUPLE.match(words[5])):
            problem(number, line, "@sprite_node NAME SPRITE ANIMATION (W,H) (R,G,B) [billboard]")
            return
        table.sprite_nodes.setdefault(words[1].lower(), number)
        if not (_TUPLE.match(words[4]) and _TUPLE.match(words[5])):
            problem(number, line, f"unbalanced parentheses in {words[4]} {words[5]}; "
                                  f"the sprite node {words[1]!r} is still taken as defined")
    elif low in ("@emitter", "@animation", "@include"):
        if len(words) != 2:
            problem(number, line, f"{low} takes one name")
        elif low == "@emitter":
            table.emitters.setdefault(words[1].lower(), number)
        elif low == "@animation":
            table.animations.setdefault(words[1].lower(), number)
        else:
            table.includes.append((words[1], number, line))
    elif low == "@end_emitter":
        problem(number, line, "@end_emitter without @emitter")
    elif head.startswith("@"):
        key, _, value = low[1:].partition("=")
        if len(words) != 1 or not value:
            problem(number, line, f"unknown statement {head!r}")
        elif key in _SETTINGS_INTEGER:
            if not _IS_INTEGER.match(value):
                problem(number, line, f"@{key} takes a whole number")
        elif key not in _SETTINGS_TEXT:
            problem(number, line, f"unknown setting @{key}")
    elif len(words) >= 6 and all(_IS_INTEGER.match(w) for w in words[2:6]) and all(w.startswith("@") for w in words[6:]):
        table.sprites.setdefault(low, number)
    else:
        problem(number, line, "not a statement of a sprite table (a sprite is NAME TEXTURE U V W H)")


@dataclass
class SpriteTables:
    """Every table of some folders, their includes resolved among them."""

    tables: list[SpriteTable] = field(default_factory=list)
    problems: list[SprProblem] = field(default_factory=list)
    """Every table's bad lines, unreadable tables and includes that name no table given."""
    sprite_nodes: dict[str, Path] = field(default_factory=dict)
    """Lower-cased ``@sprite_node`` name -> the first table defining it."""
    emitters: dict[str, Path] = field(default_factory=dict)
    """Lower-cased ``@emitter`` name -> the first table defining it."""
    sprites: dict[str, Path] = field(default_factory=dict)
    """Lower-cased sprite name (``NAME TEXTURE U V W H``) -> the first table defining it."""


def _spr_in(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.is_file() and p.suffix.lower() == SPR_SUFFIX)


def load_tables(places: Iterable[Path | str]) -> SpriteTables:
    """Every ``.spr`` file in ``places`` (folders, searched recursively, or files), each read once.

    An ``@include`` is looked up by file name, case-insensitively, among the tables of the
    folders given (and, for a table given as a file, of its own folder, whose tables are read
    when included); one that names none of them is a problem at its line. Never raises: a
    table that cannot be read (missing, not text) is a problem of line 0.
    """
    out = SpriteTables()
    queue: list[Path] = []
    by_name: dict[str, Path] = {}
    beside: list[Path] = []  # tables next to a table given as a file: read only when included
    for place in map(Path, places):
        if place.is_dir():
            queue.extend(_spr_in(place))
        else:
            queue.append(place)
            if place.parent.is_dir():
                beside.extend(p for p in sorted(place.parent.iterdir())
                              if p.is_file() and p.suffix.lower() == SPR_SUFFIX)
    for path in [*queue, *beside]:
        by_name.setdefault(path.name.lower(), path)
    seen: set[Path] = set()
    while queue:
        path = queue.pop(0)
        key = path.resolve()
        if key in seen:
            continue
        seen.add(key)
        try:
            text = path.read_bytes().decode("latin-1")
        except OSError as exc:
            out.problems.append(SprProblem(path, 0, "", f"cannot be read: {exc.strerror or exc}"))
            continue
        if "\x00" in text:
            out.problems.append(SprProblem(path, 0, "", "not a text file (holds NUL bytes)"))
            continue
        table = parse_spr(text, path)
        out.tables.append(table)
        out.problems.extend(table.problems)
        for name, number, line in table.includes:
            included = by_name.get(Path(name.replace("\\", "/")).name.lower())
            if included is None:
                out.problems.append(SprProblem(path, number, line,
                                               f"includes {name!r}, which is not among the sprite tables given",
                                               include=name))
            else:
                queue.append(included)
        for name in table.sprite_nodes:
            out.sprite_nodes.setdefault(name, path)
        for name in table.emitters:
            out.emitters.setdefault(name, path)
        for name in table.sprites:
            out.sprites.setdefault(name, path)
    return out
