"""The text of one ODF (object definition file): its lines read into settings, includes and
sections, and what the reader does not take as written.

An ODF is text, worked out from the 489 stock *Armada* ODFs (all inside ``assets.zfs``), one
statement a line:

- Lines end in CR LF (one stock file has bare LF); both, and a lone CR, end a line. Bytes are
  latin-1 (a byte is a character: the Klingon ship names' ``\\x92`` stays one character).
- ``//`` starts a comment, outside quotes, anywhere on a line
  (``buildItem2 = "borgoff" //the actual upgrade ...``).
- ``#include "x.odf"``: another ODF this one builds on (284 stock files; chains such as ship ->
  class -> ``craft.odf``).
- ``[Section]``: a section header (48 stock files, one to three sections each). Settings after it
  belong to it; a key is looked up in every section (:meth:`Odf.get`).
- ``key = value``: a value is zero or more words, each a quoted string (``"hp01"``, quotes not
  part of the word) or a bare word (``1.0f``, ``0.0``, ``10;``), separated by white space. A
  value continues on the lines directly after it that hold no ``=`` (outside quotes) and are
  not a comment, a header or an ``#include`` (535 stock lines: ship names, hardpoint lists); a
  blank or comment line ends it. Keys compare without case (``weaponhardpoints1`` is
  ``weaponHardpoints1``; stock files write both).
- Numbers may carry an ``f`` suffix (``0.25f``): :meth:`Value.number`.

A file is read on its own here (:func:`parse_odf`); where files are found and how includes
resolve is :mod:`sodschema.game.odf`. Nothing here raises for what a file holds: a line the
reader does not understand and a key set twice are :class:`OdfProblem`\\ s with their file and
line, and the rest is still read.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "ODF_SUFFIX",
    "OdfFile",
    "OdfProblem",
    "Setting",
    "Source",
    "Value",
    "odf_name",
    "parse_odf",
]

ODF_SUFFIX = ".odf"

_LINES = re.compile(r"\r\n|\r|\n")
_TOKEN = re.compile(r'"([^"]*)("?)|([^\s"]+)')
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?[fF]?\Z")
_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_.]*\Z")
_INCLUDE = "#include"


@dataclass(frozen=True)
class Source:
    """Where an ODF was found: its name as stored, and the archive or the file holding it."""

    name: str
    """The file name (``fgalaxy.odf``), as the folder or archive spells it."""
    archive: Path | None = None
    """The ``.zfs`` archive it is an entry of, or ``None`` for a file of a folder."""
    path: Path | None = None
    """The file, for one of a folder."""

    def __str__(self) -> str:
        if self.archive is not None:
            return f"{self.archive}({self.name})"  # the ar(1) way of naming a member
        return str(self.path if self.path is not None else self.name)


@dataclass(frozen=True)
class OdfProblem:
    """Something of an ODF the reader does not take as written, with its file and line."""

    source: Source
    line: int
    """1-based."""
    text: str
    """The line as written."""
    reason: str
    kind: str = "syntax"
    """``syntax``, ``include`` (names no file), ``cycle``, ``duplicate`` (a key set twice)."""
    key: str = ""
    """The key (``duplicate``) or the included name (``include``, ``cycle``)."""


@dataclass(frozen=True)
class Value:
    """A value: its words as written (quotes taken off), and whether each was quoted."""

    words: tuple[str, ...]
    quoted: tuple[bool, ...]

    @property
    def text(self) -> str:
        """The words as written, quoted ones in quotes, separated by one space."""
        return " ".join(f'"{w}"' if q else w for w, q in zip(self.words, self.quoted))

    @property
    def first(self) -> str:
        """The first word (``""`` for an empty value)."""
        return self.words[0] if self.words else ""

    def number(self) -> float | None:
        """The value as one number (``0.25f`` is 0.25), or ``None`` if it is not one number."""
        if len(self.words) != 1 or not _NUMBER.match(self.words[0]):
            return None
        return float(self.words[0].rstrip("fF"))


@dataclass(frozen=True)
class Setting:
    """One ``key = value`` statement: the key as written, its value, where it stands."""

    key: str
    value: Value
    source: Source
    line: int
    section: str = ""
    """The ``[Section]`` it is in (as written), ``""`` before any header."""

    def where(self) -> str:
        """``fgalaxy.odf line 57`` (the archive too, for an entry of one)."""
        return f"{self.source} line {self.line}"


@dataclass
class OdfFile:
    """One ODF as written: its settings in order, its includes, its problems."""

    source: Source
    settings: list[Setting] = field(default_factory=list)
    includes: list[tuple[str, int, str]] = field(default_factory=list)
    """``(name as written, line, line text)`` of each ``#include``."""
    sections: list[tuple[str, int]] = field(default_factory=list)
    problems: list[OdfProblem] = field(default_factory=list)
    own: dict[str, Setting] = field(default_factory=dict)
    """Lower-cased key -> the setting that counts in this file (the first copy)."""


def odf_name(reference: str) -> str:
    """The lower-cased file name a reference means: its last path part, ``.odf`` added when it
    has none (``"fbphas"`` -> ``fbphas.odf``)."""
    name = re.split(r"[\\/]", reference.strip())[-1].lower()
    return name if name.endswith(ODF_SUFFIX) else name + ODF_SUFFIX


def _code(line: str) -> str:
    """The line without its ``//`` comment (one outside quotes)."""
    if "//" not in line:
        return line
    quoted = False
    for i, c in enumerate(line):
        if c == '"':
            quoted = not quoted
        elif c == "/" and not quoted and line.startswith("//", i):
            return line[:i]
    return line


def _equals(code: str) -> int:
    """Where the first ``=`` outside quotes is, or -1."""
    quoted = False
    for i, c in enumerate(code):
        if c == '"':
            quoted = not quoted
        elif c == "=" and not quoted:
            return i
    return -1


def _words(text: str) -> tuple[list[str], list[bool], bool]:
    """The words of a value text, whether each was quoted, and whether every quote closed."""
    words, quoted, closed = [], [], True
    for match in _TOKEN.finditer(text):
        if match.group(3) is not None:
            words.append(match.group(3))
            quoted.append(False)
        else:
            words.append(match.group(1))
            quoted.append(True)
            closed = closed and match.group(2) == '"'
    return words, quoted, closed


def parse_odf(data: bytes | str, source: Source | str = "<text>") -> OdfFile:
    """One ODF from its bytes (latin-1) or text; what it does not understand becomes
    :attr:`OdfFile.problems`, and the rest is still read. Never raises."""
    if not isinstance(source, Source):
        source = Source(str(source))
    text = data.decode("latin-1") if isinstance(data, (bytes, bytearray, memoryview)) else data
    odf = OdfFile(source)

    def problem(number: int, line: str, reason: str) -> None:
        odf.problems.append(OdfProblem(source, number, line, reason))

    section = ""
    # the statement being continued: (key, line, first line number, words, quoted)
    current: list | None = None

    def finish() -> None:
        nonlocal current
        if current is None:
            return
        key, number, line, words, quoted = current
        setting = Setting(key, Value(tuple(words), tuple(quoted)), source, number, section)
        odf.settings.append(setting)
        low = key.lower()
        first = odf.own.get(low)
        if first is None:
            odf.own[low] = setting
        elif first.section.lower() == section.lower() and first.value != setting.value:
            odf.problems.append(OdfProblem(
                source, number, line,
                f"{key!r} is set again (first at line {first.line} to {first.value.text or 'nothing'}); "
                f"the first copy counts, this one ({setting.value.text or 'nothing'}) is ignored",
                "duplicate", key))
        current = None

    if "\x00" in text:
        problem(0, "", "not a text file (holds NUL bytes)")
        return odf
    for number, line in enumerate(_LINES.split(text), 1):
        code = _code(line)
        stripped = code.strip()
        if not stripped:
            finish()
            continue
        if stripped.startswith("#"):
            finish()
            if stripped[:len(_INCLUDE)].lower() == _INCLUDE and (len(stripped) == len(_INCLUDE) or stripped[len(_INCLUDE)].isspace()):
                words, _, closed = _words(stripped[len(_INCLUDE):])
                if len(words) != 1 or not words[0].strip() or not closed:
                    problem(number, line, '#include takes one file name ("x.odf")')
                else:
                    odf.includes.append((words[0], number, line))
            else:
                problem(number, line, "a line starting with # that is not an #include")
            continue
        if stripped.startswith("["):
            finish()
            if not stripped.endswith("]") or not stripped[1:-1].strip():
                problem(number, line, "a section header is [Name]")
            else:
                section = stripped[1:-1].strip()
                odf.sections.append((section, number))
            continue
        at = _equals(code)
        if at >= 0:
            finish()
            key = code[:at].strip()
            words, quoted, closed = _words(code[at + 1:])
            if not _KEY.match(key):
                problem(number, line, "a statement is key = value, and the key is one word"
                        + ("" if key else " (there is none before the =)"))
                continue
            if not closed:
                problem(number, line, "a quote is not closed on this line (the value is read up to the line end)")
            current = [key, number, line, words, quoted]
            continue
        words, quoted, closed = _words(code)
        if current is None:
            hint = " (a comment starts with //)" if stripped.startswith("/") else ""
            problem(number, line, "not a statement: no key = value, and no value before it to continue" + hint)
            continue
        if not closed:
            problem(number, line, "a quote is not closed on this line (the value is read up to the line end)")
        current[3].extend(words)
        current[4].extend(quoted)
    finish()
    return odf
