"""Checks of SOD files against the game's other files: textures, sprite tables, each other.

:func:`validate` looks at one file on its own; a model that passes it can still show up
untextured or without its lights, because a name it holds resolves to nothing. This module
checks those names, in two steps so that the first can run in worker processes:

1. :func:`file_facts` reads what the checks need from one parsed file (a picklable
   :class:`FileFacts`): the texture, sprite and emitter names with the nodes using them, the
   lighting materials, and the findings that need this file only (validate's own, and
   duplicate hardpoint names).
2. :func:`check` resolves every file's names against :class:`Resources` (texture folders,
   sprite tables; :func:`load_resources`) and compares the lighting materials of all files,
   giving each file its list of :class:`~sodschema.semantics.checks.Finding`.

A check's findings include every finding of :func:`~sodschema.semantics.checks.validate` (codes
``H1xx`` to ``A6xx``, unchanged) followed by these (codes ``X7xx``); :func:`table_findings`
gives the sprite tables' own findings, one list per table.

======  ========  =================================================================
code    severity  check
======  ========  =================================================================
X701    error     a texture a mesh names has no ``NAME.tga`` in the texture folders
X702    error     the texture's ``.tga`` is not a readable TGA image (header, size, packets)
X703    warning   a texture LOD copy ``NAME.N`` not half the size of the level before
X704    warning   a texture LOD chain with a gap (``NAME.3`` and no ``NAME.2``)
X705    warning   a texture LOD copy with no ``NAME.tga``
X706    error     a texture LOD copy that is not a readable TGA
X711    warning   a sprite node's name matches no ``@sprite_node`` of the sprite tables
X712    error     an emitter node's emitter name matches no ``@emitter`` of the sprite tables
X721    warning   a lighting material name defined with different values in different files
X731    warning   a hardpoint name carried by several nodes of one file
X741    warning   a sprite table line the reader does not understand
X742    warning   a sprite table ``@include`` naming no sprite table given
X751    warning   an ODF line the reader does not understand
X752    error     an ODF ``#include`` naming no ODF of the places given
X753    error     an ODF include cycle
X754    warning   an ODF key set twice in one file with different values
X761    error     a hardpoint name an ODF gives is no node of its model
X762    error     a hardpoint name with spaces inside its quotes
X763    error     ``weaponN`` without ``weaponHardpointsN`` (includes resolved)
X764    warning   an ODF key one edit away from a key of :data:`KNOWN_KEYS`
X765    info      an ODF's model is not among the SOD files given
X766    warning   a hardpoint name matching a node only in another case
X771    error     an ODF reference (``ordName``, ``weaponN`` ...) naming no ODF
X772    warning   a sprite an ODF names is no sprite of the sprite tables
X773    warning   a sprite table an ODF names (``interfaceSprites``) is not given
======  ========  =================================================================

:func:`lod_findings` checks the level-of-detail copies of the texture folders, and
:func:`odf_findings` ODF files (:mod:`sodschema.game.odf`) against the models' node names
(:func:`model_index`) and the sprite tables; ``docs/check.md`` says how each resolves.

How names resolve:

- Textures (X701): every name of :func:`~sodschema.semantics.scene.texture_names` (the texture, or
  each entry of a 1.93 texture list, bump maps too, and the assimilation texture) is looked
  up as ``NAME.tga`` by file name, case-insensitively (the game runs on Windows), in the
  texture folders and below; the first folder given that has it wins, and within a folder the
  true-colour copy (the game's ``RGB/``, 24 or 32 bits) over a palette one (``Index8/``). The name is taken as
  written: one with a folder part or a ``.tga`` ending (validate's M205) is not stripped, as
  the game adds ``.tga`` itself (``sod render`` and the glTF export are more forgiving). A missing name is
  reported once per file, with the nodes that use it. A name found is checked once per run
  by :func:`sodschema.game.tga.check_tga` (X702).
- Sprites (X711): the node's name, lower-cased and cut at its first ``_`` (``redstrobe_03``
  is ``redstrobe``), is an ``@sprite_node`` name (lower-cased). Reported once per name and
  file, with the nodes. A warning: 18 names in stock *Armada* files match no stock table (the
  ``assim...`` nodes below each ``borg`` node, and 4 planet and pod sprites), and the game
  ships with them.
- Emitters (X712): the emitter name, lower-cased, is an ``@emitter`` name (lower-cased). No
  stock file has one that is not; what the game does with one is not known.
- Lighting materials (X721): materials are shared across files by name (case-sensitively
  here), and the game keeps the first one it loads; its load order is not known, so a
  conflict is reported to every file of the check that defines the name, with each set of
  values and the files holding it, and no claim of which wins. A file's first definition of
  a name counts (a second one in the same file is validate's L302). The values compared are
  ambient, diffuse, specular (by their float32 bits), specular power and lighting model (what
  its byte means in its file's version: old files store it one higher);
  ``extra`` (1.9 and later, meaning unknown) is not. Files given as base (``--base``) take
  part but get no findings.
- Hardpoints (X731): nodes whose role (:func:`sodschema.semantics.scene.node_role`) is a hardpoint,
  names compared case-insensitively; reported at each repeat.
"""

from __future__ import annotations

import re
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator, Sequence

import numpy as np

from ..base.words import count
from ..format.model import LightingMaterial, NodeType, Sod
from ..semantics.scene import Role, lighting_model, node_role
from .odf import Odf, OdfProblem, Places, Setting, Source, odf_name, resolve
from .spr import SpriteTables, load_tables
from .texturefiles import LOD_LEVELS, TextureFolder
from .tga import HEADER_SIZE, check_tga, read_header
from ..semantics.scene import texture_names
from ..semantics.checks import Finding, validate

__all__ = [
    "CODES",
    "FileFacts",
    "HARDPOINT_KEYS",
    "KNOWN_KEYS",
    "ODF_REFERENCE_KEYS",
    "OdfFinding",
    "SPRITE_KEYS",
    "SPRITE_TABLE_KEYS",
    "key_pattern",
    "known_spelling",
    "lod_findings",
    "model_index",
    "odf_findings",
    "Resources",
    "check",
    "file_facts",
    "find_textures",
    "load_resources",
    "sprite_key",
    "table_findings",
]

CODES: dict[str, tuple[str, str]] = {
    "X701": ("error", "texture not found"),
    "X702": ("error", "texture file not a readable TGA"),
    "X703": ("warning", "texture LOD copy not half the size of the level before"),
    "X704": ("warning", "texture LOD chain with a gap"),
    "X705": ("warning", "texture LOD copy without its base texture"),
    "X706": ("error", "texture LOD copy not a readable TGA"),
    "X711": ("warning", "sprite not defined"),
    "X712": ("error", "emitter not defined"),
    "X721": ("warning", "lighting material defined differently in other files"),
    "X731": ("warning", "hardpoint name used twice"),
    "X741": ("warning", "sprite table line not understood"),
    "X742": ("warning", "sprite table include not found"),
    "X751": ("warning", "ODF line not understood"),
    "X752": ("error", "ODF include not found"),
    "X753": ("error", "ODF include cycle"),
    "X754": ("warning", "ODF key set twice in one file"),
    "X761": ("error", "ODF hardpoint not a node of the model"),
    "X762": ("error", "ODF hardpoint name with spaces inside the quotes"),
    "X763": ("error", "ODF weapon without its hardpoints"),
    "X764": ("warning", "ODF key one edit away from a known key"),
    "X765": ("info", "ODF model not found"),
    "X766": ("warning", "ODF hardpoint matches a node only in another case"),
    "X771": ("error", "ODF reference names no ODF"),
    "X772": ("warning", "ODF sprite reference not in the sprite tables"),
    "X773": ("warning", "ODF sprite table reference not found"),
}
"""Every code of this module: its severity and a short title (the module docstring's table)."""

TEXTURE_SUFFIX = ".tga"
"""What the game adds to a texture name to find its file."""
_SHOW = 6  # at most this many names (nodes, files) in one message


def _finding(code: str, message: str, path: str) -> Finding:
    return Finding(CODES[code][0], code, message, path)


def _names(items: list[str]) -> str:
    shown = ", ".join(items[:_SHOW])
    return shown + (f" and {len(items) - _SHOW} more" if len(items) > _SHOW else "")


def sprite_key(node_name: str) -> str:
    """The ``@sprite_node`` name a sprite node selects: lower-cased, cut at its first ``_``."""
    return node_name.lower().split("_", 1)[0]


# --------------------------------------------------------------------------------------------
# step 1: one file


MaterialValues = tuple
"""A lighting material's compared values: float32 bits of ambient, diffuse, specular and
specular power, and the lighting model (see :func:`_material_values`)."""


@dataclass
class FileFacts:
    """What the checks need from one SOD file (picklable, so workers can make it)."""

    version: str
    findings: list[Finding] = field(default_factory=list)
    """validate's findings and those needing this file only (X731)."""
    textures: dict[str, list[tuple[str, str, str]]] = field(default_factory=dict)
    """Lower-cased texture name -> ``(name as written, field path, node name)`` of each use."""
    sprites: dict[str, list[tuple[str, str]]] = field(default_factory=dict)
    """:func:`sprite_key` -> ``(field path, node name)`` of each sprite node."""
    emitters: dict[str, list[tuple[str, str, str]]] = field(default_factory=dict)
    """Lower-cased emitter name -> ``(emitter name as written, field path, node name)``."""
    materials: list[tuple[str, int, MaterialValues]] = field(default_factory=list)
    """``(name, index, values)`` of the first definition of each lighting material name."""
    nodes: tuple[str, ...] = ()
    """Every node's name, in file order (what an ODF's hardpoint names are looked up in)."""


def _material_values(material: LightingMaterial, version: str) -> MaterialValues:
    colours = tuple(np.asarray(getattr(material, f), dtype="<f4").tobytes()
                    for f in ("ambient", "diffuse", "specular"))
    power = np.asarray(material.specular_power, dtype="<f4").tobytes()
    # the model the byte means in its file's version (old files store it one higher), so the
    # same material in a 1.4 and a 1.5 file is no conflict; a byte of no model, as stored
    model = lighting_model(material, version)
    return (*colours, power, model.name.lower() if model is not None else f"byte {int(material.lighting_model)}")


def file_facts(sod: Sod, *, validated: bool = True) -> FileFacts:
    """The facts of one parsed file; ``validated=False`` leaves out every finding (base files)."""
    facts = FileFacts(sod.version, nodes=tuple(node.name for node in sod.nodes))
    seen: set[str] = set()
    for i, material in enumerate(sod.lighting_materials):
        if material.name not in seen:
            seen.add(material.name)
            facts.materials.append((material.name, i, _material_values(material, sod.version)))
    if not validated:
        return facts
    facts.findings.extend(validate(sod))
    for i, node in enumerate(sod.nodes):
        path = f"nodes[{i}]"
        if node.mesh is not None:
            for tpath, name in texture_names(node.mesh, f"{path}.mesh"):
                facts.textures.setdefault(name.lower(), []).append((name, tpath, node.name))
        elif node.node_type == NodeType.SPRITE:
            facts.sprites.setdefault(sprite_key(node.name), []).append((f"{path}.name", node.name))
        elif node.node_type == NodeType.EMITTER and node.emitter is not None:
            facts.emitters.setdefault(node.emitter.lower(), []).append((node.emitter, f"{path}.emitter", node.name))
    for i, mesh in enumerate(sod.meshes or []):  # the mesh list of the oldest files
        for tpath, name in texture_names(mesh, f"meshes[{i}]"):
            facts.textures.setdefault(name.lower(), []).append((name, tpath, mesh.name or ""))
    facts.findings.extend(_hardpoints(sod))
    return facts


def _hardpoints(sod: Sod) -> list[Finding]:
    holders: dict[str, list[int]] = defaultdict(list)
    for root in sod.tree():
        for _, tree_node in root.walk():
            if node_role(tree_node) == Role.HARDPOINT:
                holders[tree_node.node.name.lower()].append(tree_node.index)
    repeats: list[tuple[int, Finding]] = []
    for indices in holders.values():
        if len(indices) < 2:
            continue
        indices.sort()
        spellings = sorted({repr(sod.nodes[i].name) for i in indices})
        for i in indices[1:]:
            repeats.append((i, _finding(
                "X731", f"hardpoint name {sod.nodes[i].name!r} is carried by {len(indices)} nodes "
                        f"({', '.join(map(str, indices))}; spelt {', '.join(spellings)}): a look-up by that "
                        "name cannot tell them apart", f"nodes[{i}].name")))
    return [finding for _, finding in sorted(repeats, key=lambda item: item[0])]


# --------------------------------------------------------------------------------------------
# step 2: against the game's files and each other


@dataclass
class Resources:
    """What names resolve against; ``None`` means not given, so those names are not checked."""

    textures: TextureFolder | None = None
    """The texture folders: :attr:`TextureFolder.files` maps each lower-cased texture name (file
    name without ``.tga``) to its file."""
    sprites: SpriteTables | None = None


def find_textures(folders: Iterable[Path | str]) -> dict[str, Path]:
    """``NAME.tga`` files (any case) in the folders and below (:class:`~sodschema.game.texturefiles.TextureFolder`),
    keyed by lower-cased ``NAME``; where several folders have a name, the first folder's wins,
    and within a folder the true-colour copy (``RGB/``) over a palette one (``Index8/``).

    Raises ``NotADirectoryError`` for a folder that is not one.
    """
    return TextureFolder(list(folders)).files


def load_resources(textures: Iterable[Path | str] | None = None,
                   sprites: Iterable[Path | str] | None = None) -> Resources:
    """Index the texture folders and read the sprite tables (``None``: that check is off)."""
    resources = Resources()
    if textures is not None:
        resources.textures = TextureFolder(list(textures))
    if sprites is not None:
        for place in sprites:
            if not Path(place).exists():
                raise FileNotFoundError(f"sprite folder {place} does not exist")
        resources.sprites = load_tables(sprites)
    return resources


def table_findings(resources: Resources) -> dict[Path, list[Finding]]:
    """The sprite tables' own findings (X741, X742), by table; paths are ``line N``."""
    out: dict[Path, list[Finding]] = {}
    if resources.sprites is None:
        return out
    for problem in resources.sprites.problems:
        code = "X742" if problem.include else "X741"
        where = f"line {problem.line}" if problem.line else ""
        text = f": {problem.text.strip()}" if problem.text.strip() else ""
        out.setdefault(problem.file, []).append(_finding(code, problem.reason + text, where))
    return out


def check(files: dict[Path, FileFacts], resources: Resources,
          base: dict[Path, FileFacts] | None = None) -> dict[Path, list[Finding]]:
    """Every file's findings: its own (validate's, X731), then textures, sprites, emitters and
    lighting materials compared with the other files and ``base`` (which get no findings)."""
    tga_problems: dict[Path, str | None] = {}
    conflicts = _material_conflicts(files, base or {})
    out: dict[Path, list[Finding]] = {}
    for path, facts in files.items():
        findings = list(facts.findings)
        if resources.textures is not None:
            findings.extend(_textures(facts, resources.textures.files, tga_problems))
        if resources.sprites is not None:
            findings.extend(_sprites(facts, resources.sprites))
        findings.extend(conflicts.get(path, []))
        out[path] = findings
    return out


def _nodes(uses: Sequence[tuple[str, ...]]) -> str:
    names = list(dict.fromkeys(repr(u[-1]) for u in uses))
    return f"{count(len(uses), 'node')}: {_names(names)}" if len(uses) > 1 else f"node {names[0]}"


def _textures(facts: FileFacts, textures: dict[str, Path], tga_problems: dict[Path, str | None]) -> list[Finding]:
    findings = []
    for key, uses in facts.textures.items():
        name, path, _ = uses[0]
        found = textures.get(key)
        if found is None:
            findings.append(_finding("X701", f"texture {name!r} (used by {_nodes(uses)}) is in no texture "
                                             f"folder: no {name}{TEXTURE_SUFFIX} in any case", path))
            continue
        if found not in tga_problems:
            tga_problems[found] = check_tga(found)
        problem = tga_problems[found]
        if problem:
            findings.append(_finding("X702", f"texture {name!r} (used by {_nodes(uses)}) is {found}, which is "
                                             f"not a readable TGA image: {problem}", path))
    return findings


def _sprites(facts: FileFacts, tables: SpriteTables) -> list[Finding]:
    findings = []
    for key, uses in facts.sprites.items():
        if key in tables.sprite_nodes:
            continue
        names = list(dict.fromkeys(u[1] for u in uses))
        nodes = (f"{len(uses)} sprite nodes ({_names([repr(n) for n in names])}) select"
                 if len(uses) > 1 else f"sprite node {names[0]!r} selects")
        selects = (f"{nodes} {key!r} (the name lower-cased, cut at its first '_'), which no @sprite_node "
                   "of the sprite tables defines")
        if names == [key]:
            selects = f"sprite node {key!r} matches no @sprite_node of the sprite tables"
        findings.append(_finding("X711", selects, uses[0][0]))
    for key, emitter_uses in facts.emitters.items():
        if key not in tables.emitters:
            name, path, _ = emitter_uses[0]
            findings.append(_finding("X712", f"emitter {name!r} (of {_nodes(emitter_uses)}) is no @emitter of the "
                                             "sprite tables", path))
    return findings


_VALUE_FIELDS = ("ambient", "diffuse", "specular", "specular power", "lighting model")


def _describe(values: MaterialValues, fields: list[int]) -> str:
    parts = []
    for k in fields:
        value = values[k]
        if isinstance(value, bytes):
            numbers = np.frombuffer(value, dtype="<f4")
            shown = ", ".join(np.format_float_positional(x, unique=True, trim="-") for x in numbers)
            parts.append(f"{_VALUE_FIELDS[k]} {shown}" if len(numbers) == 1 else f"{_VALUE_FIELDS[k]} ({shown})")
        else:
            parts.append(f"{_VALUE_FIELDS[k]} {value}")
    return ", ".join(parts)


def _material_conflicts(files: dict[Path, FileFacts], base: dict[Path, FileFacts]) -> dict[Path, list[Finding]]:
    definitions: dict[str, dict[MaterialValues, list[Path]]] = defaultdict(lambda: defaultdict(list))
    for group in (files, base):
        for path, facts in group.items():
            for name, _, values in facts.materials:
                holders = definitions[name][values]
                if path not in holders:
                    holders.append(path)
    out: dict[Path, list[Finding]] = defaultdict(list)
    for path, facts in files.items():
        for name, index, values in facts.materials:
            variants = definitions[name]
            if len(variants) < 2:
                continue
            differing = [k for k in range(len(_VALUE_FIELDS)) if len({v[k] for v in variants}) > 1]
            others = []
            for other, holders in variants.items():
                if other == values:
                    continue
                names = [p.name for p in holders]
                others.append(f"{_describe(other, differing)} in {_names(names)}")
            total = sum(len(h) for h in variants.values())
            out[path].append(_finding(
                "X721", f"lighting material {name!r} is defined with {len(variants)} different values in "
                        f"{total} files, and the game keeps the one it loads first (the order is not known): "
                        f"here {_describe(values, differing)}; " + "; ".join(others),
                f"lighting_materials[{index}]"))
    return out


# --------------------------------------------------------------------------------------------
# texture LOD chains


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


# --------------------------------------------------------------------------------------------
# ODF files against the models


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


def model_index(*groups: dict[Path, FileFacts]) -> dict[str, tuple[str, ...]]:
    """Lower-cased SOD file name without its ending -> the file's node names; the first group
    (and file) that has a name wins."""
    out: dict[str, tuple[str, ...]] = {}
    for group in groups:
        for path, facts in group.items():
            out.setdefault(path.stem.lower(), facts.nodes)
    return out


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
