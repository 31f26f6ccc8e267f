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
``H1xx`` to ``A6xx``, unchanged) followed by those of the mod check (codes ``X7xx``);
:func:`table_findings` gives the sprite tables' own findings, one list per table.

The codes, their severities and titles are :data:`~sodschema.game.checkcodes.CODES` (its module
docstring has the table). :func:`lod_findings` (:mod:`sodschema.game.lodcheck`) checks the
level-of-detail copies of the texture folders, and :func:`odf_findings`
(:mod:`sodschema.game.odfcheck`) ODF files (:mod:`sodschema.game.odf`) against the models' node names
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

from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..format.model import LightingMaterial, NodeType, Sod
from ..semantics.scene import Role, lighting_model, node_role
from .checkcodes import CODES, TEXTURE_SUFFIX, finding as _finding, nodes_named as _nodes, shown_names as _names
from .lodcheck import lod_findings
from .modresources import Resources, find_textures, load_resources
from .odfcheck import (HARDPOINT_KEYS, KNOWN_KEYS, ODF_REFERENCE_KEYS, SPRITE_KEYS, SPRITE_TABLE_KEYS, OdfFinding,
                       key_pattern, known_spelling, odf_findings)
from .spr import SpriteTables
from .tga import check_tga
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


def model_index(*groups: dict[Path, FileFacts]) -> dict[str, tuple[str, ...]]:
    """Lower-cased SOD file name without its ending -> the file's node names; the first group
    (and file) that has a name wins."""
    out: dict[str, tuple[str, ...]] = {}
    for group in groups:
        for path, facts in group.items():
            out.setdefault(path.stem.lower(), facts.nodes)
    return out
