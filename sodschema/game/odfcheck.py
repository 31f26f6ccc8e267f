"""ODF files checked against the models and the sprite tables (``X751`` to ``X773``): the
keys the check reads, each line's own findings, and with its includes resolved the weapons
and the model's hardpoints (``docs/check.md`` says how each resolves).
"""

from __future__ import annotations

import re
from collections import defaultdict
from dataclasses import dataclass
from typing import Iterable, Iterator

from ..semantics.checks import Finding
from .checkcodes import CODES
from .odf import Odf, OdfProblem, Places, Setting, Source, odf_name, resolve
from .spr import SpriteTables

__all__ = [
    "HARDPOINT_KEYS",
    "KNOWN_KEYS",
    "NUMBERED",
    "ODF_REFERENCE_KEYS",
    "OdfFinding",
    "SPRITE_KEYS",
    "SPRITE_TABLE_KEYS",
    "key_pattern",
    "known_spelling",
    "odf_findings",
]


NUMBERED = "#"
"""Stands for the number of a numbered key (``weaponHardpoints#``: ``weaponHardpoints1`` ...)."""
HARDPOINT_KEYS = (
    "weaponHardpoints#", "enginesTargetHardpoints", "lifeSupportTargetHardpoints", "weaponsTargetHardpoints",
    "shieldGeneratorTargetHardpoints", "sensorsTargetHardpoints", "hullTargetHardpoints",
    "criticalTargetHardpoints", "buildHardpoint", "podHardpoints", "workerBeeHardpoints", "repairHardpoint",
)
"""Keys whose words are hardpoint nodes of the ODF's model."""
WEAPON_KEY, WEAPON_HARDPOINTS_KEY = "weapon#", "weaponHardpoints#"
ODF_REFERENCE_KEYS = (
    "ordName", "weapon#", "buildItem#", "minimalUnits#", "standardUnits#", "superUnits#", "physicsFile",
    "fireball", "shockwave", "officerUpgradeODF", "freighterName",
)
"""Keys whose words name other ODFs (``.odf`` optional)."""
SPRITE_KEYS = ("Sprite", "wpnReticle", "mapSprite", "explosionSprite", "weldingBeamSprite")
"""Keys whose words name sprites of the sprite tables (``NAME TEXTURE U V W H`` lines)."""
SPRITE_TABLE_KEYS = ("interfaceSprites",)
"""Keys whose words name sprite tables (``gui_borg.spr``)."""
MODEL_KEY, SHOT_KEY = "baseName", "shotGeometry"
"""The model of a unit when it is not the ODF's own name; the model of a projectile."""
KNOWN_KEYS = tuple(dict.fromkeys((*HARDPOINT_KEYS, *ODF_REFERENCE_KEYS, *SPRITE_KEYS, *SPRITE_TABLE_KEYS,
                                  MODEL_KEY, SHOT_KEY)))
"""The keys this check reads: a key one edit away from one of them is X764."""
SOD_SUFFIX = ".sod"


def key_pattern(key: str) -> tuple[str, str]:
    """A key's lower-cased pattern (a trailing number as ``#``) and that number
    (``weaponHardpoints3`` -> ``("weaponhardpoints#", "3")``)."""
    low = key.lower()
    stem = low.rstrip("0123456789")
    return (stem + NUMBERED, low[len(stem):]) if stem != low and stem else (low, "")


_PATTERNS = {key.lower(): key for key in KNOWN_KEYS}


def _one_edit(a: str, b: str) -> bool:
    """Whether ``b`` is ``a`` with one character inserted, deleted, replaced, or two
    neighbours swapped."""
    if a == b or abs(len(a) - len(b)) > 1:
        return False
    if len(a) == len(b):
        diff = [i for i in range(len(a)) if a[i] != b[i]]
        return len(diff) == 1 or (len(diff) == 2 and diff[1] == diff[0] + 1
                                  and a[diff[0]] == b[diff[1]] and a[diff[1]] == b[diff[0]])
    short, long = (a, b) if len(a) < len(b) else (b, a)
    i = next((i for i in range(len(short)) if short[i] != long[i]), len(short))
    return short[i:] == long[i + 1:]


def known_spelling(key: str) -> str | None:
    """The known key (:data:`KNOWN_KEYS`) one edit away from ``key``, spelt as known with the
    key's number, or ``None`` (also for a known key itself)."""
    pattern, number = key_pattern(key)
    if pattern in _PATTERNS:
        return None
    for known, spelt in _PATTERNS.items():
        if _one_edit(pattern, known):
            return spelt.replace(NUMBERED, number or "1") if spelt.endswith(NUMBERED) else spelt
    return None


@dataclass(frozen=True)
class OdfFinding(Finding):
    """A finding of an ODF line: the file the line is in (with its archive), the key and the value."""

    file: str = ""
    """The ODF the line is in: an archive entry's name, or a file's path."""
    archive: str | None = None
    """The ``.zfs`` archive holding :attr:`file`, or ``None``."""
    key: str = ""
    value: str = ""
    """The value concerned (one hardpoint name, or the whole value as written)."""

    def to_dict(self) -> dict:
        return {**super().to_dict(), "file": self.file, "archive": self.archive, "key": self.key, "value": self.value}


def _source_fields(source: Source) -> tuple[str, str | None]:
    if source.archive is not None:
        return source.name, str(source.archive)
    return str(source.path if source.path is not None else source.name), None


def _at(code: str, message: str, source: Source, line: int, key: str = "", value: str = "") -> OdfFinding:
    file, archive = _source_fields(source)
    return OdfFinding(CODES[code][0], code, message, f"line {line}" if line else "", file, archive, key, value)


def _setting_finding(code: str, message: str, odf: Odf, setting: Setting, value: str) -> OdfFinding:
    if odf.inherited(setting):
        message += f" (set in {setting.source.name} line {setting.line}, which {odf.source.name} includes)"
    return _at(code, message, setting.source, setting.line, setting.key, value)


def _problem_finding(problem: OdfProblem) -> OdfFinding:
    code = {"syntax": "X751", "include": "X752", "cycle": "X753", "duplicate": "X754"}[problem.kind]
    text = problem.text.strip()
    message = problem.reason + (f": {text}" if text and problem.kind == "syntax" else "")
    return _at(code, message, problem.source, problem.line, problem.key, text)


def odf_findings(places: Places, checked: Iterable[str], models: dict[str, tuple[str, ...]],
                 sprites: SpriteTables | None = None) -> dict[Source, list[Finding]]:
    """The findings of each checked ODF (names of ``places``; the others are looked up but get
    no findings): its own lines (X751, X754, X764, X771 to X773, X752 and X753 at its
    ``#include`` lines), and, with its includes resolved, its weapons (X763) and its model's
    hardpoints (X761, X762, X766; X765 for a model not among ``models``)."""
    names = [odf_name(n) for n in checked]
    resolved = {name: odf for name in names if (odf := resolve(places, name)) is not None}
    include_problems: dict[Source, dict[tuple[int, str], OdfProblem]] = defaultdict(dict)
    for odf in resolved.values():
        for problem in odf.problems:
            if problem.kind in ("include", "cycle"):
                include_problems[problem.source].setdefault((problem.line, problem.kind), problem)
    out: dict[Source, list[Finding]] = {}
    for name, odf in resolved.items():
        own: list[tuple[int, Finding]] = []
        for problem in [*odf.file.problems, *include_problems.get(odf.source, {}).values()]:
            own.append((problem.line, _problem_finding(problem)))
        for setting in odf.file.settings:
            own.extend((setting.line, f) for f in _line_findings(setting, places, sprites))
        own.sort(key=lambda item: item[0])
        found = [f for _, f in own]
        found.extend(_weapons(odf))
        found.extend(_models(odf, models))
        out[odf.source] = found
    return out


def _line_findings(setting: Setting, places: Places, sprites: SpriteTables | None) -> Iterator[Finding]:
    source, line, key = setting.source, setting.line, setting.key
    spelt = known_spelling(key)
    if spelt is not None:
        yield _at("X764", f"key {key!r} is one edit away from {spelt!r}, which this check knows; the game "
                          f"reads {key!r} as a key of its own, so the value {setting.value.text or '(none)'} is "
                          "probably not used as meant", source, line, key, setting.value.text)
    pattern = key_pattern(key)[0]
    if pattern in _REFERENCE_PATTERNS:
        for word in setting.value.words:
            if word.strip() and odf_name(word) not in places:
                yield _at("X771", f"{key} names {word!r}, and no ODF place given has {odf_name(word)}",
                          source, line, key, word)
    if sprites is None:
        return
    if pattern in _SPRITE_PATTERNS:
        for word in setting.value.words:
            if word.strip() and word.strip().lower() not in sprites.sprites:
                yield _at("X772", f"{key} names the sprite {word!r}, which no sprite table given defines",
                          source, line, key, word)
    elif pattern in _TABLE_PATTERNS:
        tables = {t.path.name.lower() for t in sprites.tables}
        for word in setting.value.words:
            if word.strip() and re.split(r"[\\/]", word.strip())[-1].lower() not in tables:
                yield _at("X773", f"{key} names the sprite table {word!r}, which is not among the sprite "
                                  "tables given", source, line, key, word)


_REFERENCE_PATTERNS = {k.lower() for k in ODF_REFERENCE_KEYS}
_SPRITE_PATTERNS = {k.lower() for k in SPRITE_KEYS}
_TABLE_PATTERNS = {k.lower() for k in SPRITE_TABLE_KEYS}
_HARDPOINT_PATTERNS = {k.lower() for k in HARDPOINT_KEYS}
_WEAPON_HARDPOINTS = WEAPON_HARDPOINTS_KEY.lower()


def _weapons(odf: Odf) -> Iterator[Finding]:
    for low, setting in odf.values.items():
        pattern, number = key_pattern(low)
        if pattern != WEAPON_KEY.lower() or not setting.value.words:
            continue
        partner = WEAPON_HARDPOINTS_KEY.replace(NUMBERED, number)
        given = odf.get(partner)
        if given is None or not any(w.strip() for w in given.value.words):
            what = "no" if given is None else f"an empty {partner} (line {given.line} of {given.source.name}), no"
            yield _setting_finding("X763", f"{setting.key} = {setting.value.text} has {what} {partner}: the "
                                           "weapon has no hardpoint to fire from", odf, setting, setting.value.text)


def _model_name(setting: Setting | None, fallback: str) -> str:
    name = setting.value.first.strip() if setting is not None and setting.value.words else fallback
    name = re.split(r"[\\/]", name)[-1]
    return name[:-len(SOD_SUFFIX)] if name.lower().endswith(SOD_SUFFIX) else name


def _models(odf: Odf, models: dict[str, tuple[str, ...]]) -> Iterator[Finding]:
    hardpoints = [s for low, s in odf.values.items() if key_pattern(low)[0] in _HARDPOINT_PATTERNS]
    base, shot = odf.get(MODEL_KEY), odf.get(SHOT_KEY)
    stem = odf.source.name[:-len(".odf")] if odf.source.name.lower().endswith(".odf") else odf.source.name
    if shot is not None:
        model = _model_name(shot, "")
        if model.lower() not in models:
            yield _setting_finding("X765", f"the projectile's model {model}{SOD_SUFFIX} ({SHOT_KEY}) is not among "
                                           "the SOD files checked or given as base", odf, shot, shot.value.first)
    if not hardpoints and base is None:
        return
    model = _model_name(base, stem)
    nodes = models.get(model.lower())
    if nodes is None:
        how = f"{MODEL_KEY}, line {base.line} of {base.source.name}" if base is not None else "the ODF's name"
        yield _at("X765", f"the model {model}{SOD_SUFFIX} ({how}) is not among the SOD files checked or given as "
                          f"base: its hardpoints are not checked", odf.source, 0,
                  base.key if base is not None else "", model)
        return
    exact = set(nodes)
    lower: dict[str, list[str]] = defaultdict(list)
    for node in nodes:
        lower[node.lower()].append(node)
    for setting in sorted(hardpoints, key=lambda s: (odf.inherited(s), s.source.name, s.line)):
        for word in setting.value.words:
            if word != word.strip() or " " in word:
                bare = word.strip()
                also = (f"; {bare!r} is a node of {model}" if bare in exact else
                        f"; {bare!r} is no node of {model} either" if bare.lower() not in lower else "")
                yield _setting_finding("X762", f"{setting.key} names {word!r}, with spaces inside the quotes, and "
                                               f"no node of the model {model} is named so{also}", odf, setting, word)
            elif word in exact:
                continue
            elif word.lower() in lower:
                yield _setting_finding("X766", f"{setting.key} names {word!r}; the model {model} has it only as "
                                               f"{', '.join(map(repr, lower[word.lower()]))} (whether the game "
                                               "compares names with case is not known)", odf, setting, word)
            else:
                effect = ("the weapon fires from the model's centre" if key_pattern(setting.key)[0] == _WEAPON_HARDPOINTS
                          else "what it marks has no place on the model")
                yield _setting_finding("X761", f"{setting.key} names {word!r}, which is no node of the model "
                                               f"{model}: {effect}", odf, setting, word)
