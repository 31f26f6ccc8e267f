"""ODF files (object definition files): what makes a SOD model a unit of the game.

An ODF is text, one statement a line (:mod:`sodschema.game.odftext` reads one file: its
syntax, worked out from the 489 stock *Armada* ODFs, all inside ``assets.zfs``); this module
finds files and resolves their includes.

Which copy of a key counts (the game's rule is not written down anywhere known here):

- Within one file, the **first** copy counts, as modders' guides say; a later copy with a
  different value is a :class:`OdfProblem` (``duplicate``; three stock keys in two files:
  ``cbltphot.odf`` ``radius`` and ``spriteDuration``, ``zkahless.odf`` ``soundThrust``).
- A key of the file itself counts before the same key of a file it includes, wherever the
  ``#include`` line stands: the stock includes stand at the top, and ``station.odf`` says its
  values are "default values for ALL stations (can be overriden in successive ODF files)";
  565 stock keys are set both in a file and in what it directly includes, with different
  values (a ship's own ``eventSelect`` over its class's). Read as plain text inclusion, the first-copy
  rule would let the class win, so the game must look keys up file by file: the file, then
  each include in the order written, each depth first. :func:`resolve` does that.

Where a file is found (:class:`Places`): by name, without case (the game runs on Windows), in
the places given in order: folders (searched below, the first path in sorted order winning) and
``.zfs`` archives (read through :mod:`sodschema.game.zfsarchives`); the first place that has a name wins,
so a mod's folder given before the game's archive overrides a stock file. References name an ODF
with or without ``.odf`` (``weapon1 = "fbphas"``, ``minimalUnits1 = "bconst.odf"``).

Nothing here raises for what a file holds: a line the reader does not understand, an include
that names no file of the places, an include cycle and a key set twice are
:class:`OdfProblem`\\ s with their file and line, and the rest is still read. A place that is
not there raises ``FileNotFoundError``; an archive that does not read raises the archive
reader's :class:`~sodschema.base.errors.SodError`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator

from ..base.errors import SodError
from .odftext import ODF_SUFFIX, OdfFile, OdfProblem, Setting, Source, Value, odf_name, parse_odf

__all__ = [
    "ODF_SUFFIX",
    "ARCHIVE_SUFFIX",
    "Odf",
    "OdfFile",
    "OdfProblem",
    "Places",
    "Setting",
    "Source",
    "Value",
    "odf_name",
    "parse_odf",
    "resolve",
]


ARCHIVE_SUFFIX = ".zfs"


# --------------------------------------------------------------------------------------------
# where files are found


class Places:
    """ODF files by name (case-insensitively) in folders, single ``.odf`` files and ``.zfs``
    archives, in the order given: the first place that has a name wins.

    Raises ``FileNotFoundError`` for a place that does not exist, ``SodError`` for a file
    that is neither an ODF nor an archive, and the archive reader's ``SodError`` for an archive
    it cannot read.
    """

    def __init__(self, places: Iterable[Path | str]) -> None:
        self.places = [Path(p) for p in places]
        self._found: dict[str, tuple[Source, bytes | None]] = {}
        self._parsed: dict[str, OdfFile] = {}
        self.origin: dict[str, int] = {}
        """Lower-cased name -> the index of the place it was found in."""
        for index, place in enumerate(self.places):
            for source, data in self._entries(place):
                key = source.name.lower()
                if key not in self._found:
                    self._found[key] = (source, data)
                    self.origin[key] = index

    @staticmethod
    def _entries(place: Path) -> Iterator[tuple[Source, bytes | None]]:
        if place.is_dir():
            for path in sorted(place.rglob("*")):
                if path.suffix.lower() == ODF_SUFFIX and path.is_file():
                    yield Source(path.name, None, path), None
        elif place.is_file() and place.suffix.lower() == ARCHIVE_SUFFIX:
            from .zfsarchives import load

            for entry in load(place).entries:
                yield Source(entry.name, place), bytes(entry.data)
        elif place.is_file() and place.suffix.lower() == ODF_SUFFIX:
            yield Source(place.name, None, place), None
        elif not place.exists():
            raise FileNotFoundError(f"ODF place {place} does not exist")
        else:
            raise SodError(f"{place} is not a folder, an {ODF_SUFFIX} file or a {ARCHIVE_SUFFIX} archive")

    def names(self, places: Iterable[int] | None = None) -> list[str]:
        """Every ODF's lower-cased name (the ``.odf`` ones), by place, then by name; only those
        found first in the places of the given indices, if given."""
        wanted = None if places is None else set(places)
        return sorted((name for name, index in self.origin.items()
                       if name.endswith(ODF_SUFFIX) and (wanted is None or index in wanted)),
                      key=lambda name: (self.origin[name], name))

    def __contains__(self, name: str) -> bool:
        return name.lower() in self._found

    def source(self, name: str) -> Source | None:
        """Where a file of that name is found (any case), or ``None``."""
        found = self._found.get(name.lower())
        return found[0] if found else None

    def read(self, name: str) -> OdfFile | None:
        """The file of that name, parsed (once), or ``None`` when no place has it."""
        key = name.lower()
        parsed = self._parsed.get(key)
        if parsed is not None:
            return parsed
        found = self._found.get(key)
        if found is None:
            return None
        source, data = found
        if data is None:
            assert source.path is not None
            try:
                data = source.path.read_bytes()
            except OSError as exc:
                parsed = OdfFile(source, problems=[OdfProblem(source, 0, "", f"cannot be read: {exc.strerror or exc}")])
                self._parsed[key] = parsed
                return parsed
        parsed = self._parsed[key] = parse_odf(data, source)
        return parsed


# --------------------------------------------------------------------------------------------
# includes resolved


@dataclass
class Odf:
    """An ODF with its includes resolved: every key's effective setting, and where it is."""

    file: OdfFile
    chain: list[OdfFile] = field(default_factory=list)
    """The files keys are looked up in, in that order: this one, then its includes, depth first."""
    values: dict[str, Setting] = field(default_factory=dict)
    """Lower-cased key -> the setting that counts (see the module docstring)."""
    problems: list[OdfProblem] = field(default_factory=list)
    """The problems of every file of the chain, and its missing includes and cycles."""

    @property
    def source(self) -> Source:
        return self.file.source

    def get(self, key: str) -> Setting | None:
        """The setting of ``key`` (any case) that counts, or ``None``."""
        return self.values.get(key.lower())

    def inherited(self, setting: Setting) -> bool:
        """Whether ``setting`` comes from an included file rather than this one."""
        return setting.source != self.file.source


def resolve(places: Places, name: str) -> Odf | None:
    """The ODF of that name (any case, ``.odf`` optional) with its includes resolved, or
    ``None`` when no place has it."""
    top = places.read(odf_name(name))
    if top is None:
        return None
    odf = Odf(top)
    seen: set[str] = set()

    def enter(file: OdfFile) -> None:
        seen.add(file.source.name.lower())
        odf.chain.append(file)
        odf.problems.extend(file.problems)
        for setting_key, setting in file.own.items():
            odf.values.setdefault(setting_key, setting)

    # depth first, without recursion (a chain of includes may be as long as a mod makes it):
    # each entry is a file, the names from the top down to it, and its includes still to follow
    enter(top)
    stack: list[tuple[OdfFile, tuple[str, ...], Iterator[tuple[str, int, str]]]] = [
        (top, (top.source.name.lower(),), iter(top.includes))]
    while stack:
        file, path, includes = stack[-1]
        item = next(includes, None)
        if item is None:
            stack.pop()
            continue
        included, number, line = item
        target = odf_name(included)
        if target in path:
            cycle = " -> ".join([*path[path.index(target):], target])
            odf.problems.append(OdfProblem(file.source, number, line, f"include cycle: {cycle}; not followed",
                                           "cycle", included))
            continue
        if target in seen:
            continue  # reached already through another include: looked up there first
        child = places.read(target)
        if child is None:
            odf.problems.append(OdfProblem(file.source, number, line,
                                           f"includes {included!r}, which no ODF place given has", "include", included))
            continue
        enter(child)
        stack.append((child, (*path, target), iter(child.includes)))
    return odf
