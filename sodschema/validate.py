"""Checks beyond the layout: what parses and builds but the game (or a modder) would trip on.

:func:`validate` returns a list of :class:`Finding`, each with a severity, a stable code, a
message and the field path it concerns (the codec's paths: ``nodes[3].mesh.texcoords``).
Nothing here raises for a bad model: a model that is wrong in every way gives findings.

Severities: ``error`` (the file is broken: the game cannot place a node, a face indexes past
its data), ``warning`` (suspicious, or depends on engine behaviour nobody has confirmed),
``info`` (worth knowing, seen in stock files).

======  ========  =================================================================
code    severity  check
======  ========  =================================================================
H101    error     a node's parent names no node (missing parent)
H102    warning   a node's parent name is carried by several nodes (ambiguous parent)
H103    error     parent links form a cycle (a node is its own ancestor)
H104    warning   several root nodes (null parent)
H105    warning   a child comes before its parent in the node list
H106    error     no root node at all
M201    error     a face's vertex index is not below the mesh's vertex count
M202    error     a face's texcoord index is not below the mesh's texcoord count
M203    error     an end index is not below the mesh's vertex count
M204    warning   an empty mesh: no vertices or no triangles
M205    warning   a texture name with a path separator or an image extension
M206    error     vertex positions or texture coordinates that are not finite
L301    warning   a lighting material referenced but not defined in this file
L302    warning   a lighting material name defined more than once
T401    warning   a matrix that is not orthonormal (scale or shear beyond tolerance)
T402    info      a mirrored matrix (its axes are left-handed: determinant below 0)
T403    error     a matrix with a value that is not finite
E501    warning   an unknown node type
E502    warning   an unknown lighting model
E503    warning   an unknown cull type
E504    warning   an unknown texture material name
E505    warning   an unknown animation reference type (not 4)
A601    warning   an animation channel names no node
A602    warning   an animation reference names no node
======  ========  =================================================================

Tolerances and choices, measured on the 207 corpus files (6,967 node matrices):

- Orthonormal (T401): the 3x3 part ``R`` (right, up, front rows) passes when every entry of
  ``R @ R.T - I`` is within :data:`ORTHONORMAL_TOLERANCE` (0.01: a row length off by about
  0.5 %, or axes about 0.57 degrees from square). In the corpus the largest dot product of two
  normalised axes is 9e-8 and the largest row-length error 0.0037 (65 matrices of one Fleet
  Operations file); every other matrix is within 3e-7. So 0.01 passes every stock file and
  catches a real scale or shear. Animation keys are matrices too and are checked the same way.
- Mirrored (T402) is info: 109 matrices of 14 stock files are mirrored.
- An extension (M205) is one of :data:`IMAGE_EXTENSIONS`: stock Armada backgrounds are named
  ``Mbg01.5`` and the like (54 meshes), whose dot is part of the name, not an extension.
- Lighting model 3 (E502) occurs in 7 stock materials; it stays a warning (meaning unknown).
- A null lighting material (``""``) means the default one and is not reported; a null
  texture material likewise. The corpus has no undefined lighting material (L301).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from typing import Iterable, Iterator

import numpy as np

from .model import ChannelType, CullType, LightingModel, Mesh, NodeType, Sod
from .schema import TEXTURE_MATERIALS
from .words import count as counted
from .tree import node_tree

__all__ = ["Finding", "validate", "counts", "texture_fields", "CODES", "SEVERITIES", "ORTHONORMAL_TOLERANCE", "IMAGE_EXTENSIONS"]

SEVERITIES = ("error", "warning", "info")
"""The severities, most serious first."""

CODES: dict[str, tuple[str, str]] = {
    "H101": ("error", "missing parent"),
    "H102": ("warning", "ambiguous parent"),
    "H103": ("error", "parent cycle"),
    "H104": ("warning", "several roots"),
    "H105": ("warning", "child before parent"),
    "H106": ("error", "no root"),
    "M201": ("error", "vertex index out of range"),
    "M202": ("error", "texcoord index out of range"),
    "M203": ("error", "end index out of range"),
    "M204": ("warning", "empty mesh"),
    "M205": ("warning", "texture name with path or extension"),
    "M206": ("error", "non-finite mesh data"),
    "L301": ("warning", "lighting material not defined"),
    "L302": ("warning", "lighting material defined twice"),
    "T401": ("warning", "matrix not orthonormal"),
    "T402": ("info", "mirrored matrix"),
    "T403": ("error", "non-finite matrix"),
    "E501": ("warning", "unknown node type"),
    "E502": ("warning", "unknown lighting model"),
    "E503": ("warning", "unknown cull type"),
    "E504": ("warning", "unknown texture material"),
    "E505": ("warning", "unknown animation reference type"),
    "A601": ("warning", "animation channel names no node"),
    "A602": ("warning", "animation reference names no node"),
}
"""Every code: its severity and a short title (the module docstring's table)."""

ORTHONORMAL_TOLERANCE = 0.01
"""Largest allowed entry of ``R @ R.T - I`` for a matrix's 3x3 part ``R``."""

IMAGE_EXTENSIONS = (".tga", ".bmp", ".png", ".jpg", ".jpeg", ".dds", ".tif", ".tiff", ".gif", ".pcx")
"""Endings that make a texture name a file name: the engine adds ``.tga`` itself."""

REFERENCE_TYPE = 4
"""The only animation reference type the spec allows."""

_SHOW = 8  # at most this many indices named in one message


@dataclass(frozen=True)
class Finding:
    """One thing :func:`validate` found."""

    severity: str
    """``"error"``, ``"warning"`` or ``"info"``."""
    code: str
    """The stable code (``"H101"``): see :data:`CODES`."""
    message: str
    """What is wrong, in words, with the values involved."""
    path: str
    """The field path it concerns (``nodes[3].parent``); ``""`` for the whole file."""

    def to_dict(self) -> dict:
        """The finding as a JSON-ready dict."""
        return {"severity": self.severity, "code": self.code, "message": self.message, "path": self.path}


def _finding(code: str, message: str, path: str) -> Finding:
    return Finding(CODES[code][0], code, message, path)


def validate(sod: Sod) -> list[Finding]:
    """Every finding for ``sod``, in file order within each group of checks."""
    with np.errstate(all="ignore"):  # NaN, infinities and overflow are findings, not warnings
        return _validate(sod)


def _validate(sod: Sod) -> list[Finding]:
    findings: list[Finding] = []
    findings.extend(_hierarchy(sod))
    findings.extend(_lighting_materials(sod))
    suspect = _suspect_transforms(sod)
    for i, node in enumerate(sod.nodes):
        path = f"nodes[{i}]"
        if not isinstance(node.node_type, NodeType):
            findings.append(_finding("E501", f"node {node.name!r} has node type {int(node.node_type)}, "
                                             "which no version defines", f"{path}.node_type"))
        if suspect[i]:
            findings.extend(_matrices(node.local_transform[None], f"{path}.local_transform", single=True))
        if node.mesh is not None:
            findings.extend(_mesh(sod, node.mesh, f"{path}.mesh", node.name))
    findings.extend(_animation(sod))
    return findings


# --------------------------------------------------------------------------------------------
# hierarchy


def _hierarchy(sod: Sod) -> Iterator[Finding]:
    nodes = sod.nodes
    holders: dict[str, list[int]] = defaultdict(list)
    for i, node in enumerate(nodes):
        holders[node.name].append(i)
    roots = [i for i, node in enumerate(nodes) if node.parent == ""]
    if nodes and not roots:
        yield _finding("H106", "no node has a null parent, so the hierarchy has no root", "nodes")
    if len(roots) > 1:
        yield _finding("H104", f"{len(roots)} nodes have a null parent (nodes {_list(roots)}); "
                               "real files have exactly one root", "nodes")
    tree = {t.index: t for root in node_tree(nodes) for _, t in root.walk()}
    for i, node in enumerate(nodes):
        if node.parent == "":
            continue
        path = f"nodes[{i}].parent"
        named = holders.get(node.parent, [])
        if not named:
            yield _finding("H101", f"node {node.name!r} names parent {node.parent!r}, which no node has", path)
            continue
        if len(named) > 1:
            yield _finding("H102", f"node {node.name!r} names parent {node.parent!r}, the name of "
                                   f"{len(named)} nodes ({_list(named)})", path)
        item = tree[i]
        if item.cycle or named == [i]:
            yield _finding("H103", f"node {node.name!r} is its own ancestor through parent {node.parent!r}", path)
        elif item.parent is not None and item.parent.index > i:
            yield _finding("H105", f"node {node.name!r} comes before its parent {node.parent!r} "
                                   f"(node {item.parent.index})", path)


def _list(indices: list[int]) -> str:
    shown = ", ".join(str(i) for i in indices[:_SHOW])
    return shown + (f" and {len(indices) - _SHOW} more" if len(indices) > _SHOW else "")


# --------------------------------------------------------------------------------------------
# lighting materials and meshes


def _lighting_materials(sod: Sod) -> Iterator[Finding]:
    seen: dict[str, int] = {}
    for i, material in enumerate(sod.lighting_materials):
        path = f"lighting_materials[{i}]"
        if material.name in seen:
            yield _finding("L302", f"lighting material {material.name!r} is defined again "
                                   f"(first as lighting_materials[{seen[material.name]}])", f"{path}.name")
        else:
            seen[material.name] = i
        if not isinstance(material.lighting_model, LightingModel):
            yield _finding("E502", f"lighting material {material.name!r} has lighting model "
                                   f"{int(material.lighting_model)} (known: 0 constant, 1 lambert, 2 phong)",
                           f"{path}.lighting_model")


def _mesh(sod: Sod, mesh: Mesh, path: str, name: str) -> Iterator[Finding]:
    nvertices, ntexcoords = len(mesh.vertices), len(mesh.texcoords)
    triangles = sum(len(g.faces) for g in mesh.vertex_lighting_groups)
    if nvertices == 0 or triangles == 0:
        yield _finding("M204", f"mesh {name!r} has {nvertices} vertices and {triangles} triangles", path)
    for field, values in (("vertices", mesh.vertices), ("texcoords", mesh.texcoords)):
        if not values.size:
            continue
        bad = np.flatnonzero(~np.isfinite(values).all(axis=-1))
        if len(bad):
            yield _finding("M206", f"{len(bad)} of the {len(values)} {field} of mesh {name!r} are not finite "
                                   f"(first: {field}[{bad[0]}] = {values[bad[0]].tolist()})", f"{path}.{field}[{bad[0]}]")
    defined = {m.name for m in sod.lighting_materials}
    for g, group in enumerate(mesh.vertex_lighting_groups):
        gpath = f"{path}.vertex_lighting_groups[{g}]"
        if group.lighting_material and group.lighting_material not in defined:
            yield _finding("L301", f"lighting material {group.lighting_material!r} is not defined in this file "
                                   "(the game shares lighting materials by name: it may come from another file)",
                           f"{gpath}.lighting_material")
        faces = group.faces
        for column, code, what, count in ((0, "M201", "vertices", nvertices), (1, "M202", "texcoords", ntexcoords)):
            if not faces.size:
                continue
            out = faces[:, :, column] >= count
            if out.any():
                f, c = (int(x) for x in np.argwhere(out)[0])
                n = int(out.any(axis=1).sum())
                yield _finding(code, f"{counted(n, 'face')} of mesh {name!r} {'indexes' if n == 1 else 'index'} "
                                     f"beyond its {count} {what} (first: face {f} corner {c}, "
                                     f"index {int(faces[f, c, column])})",
                               f"{gpath}.faces[{f}]")
    if mesh.end_indices.size:
        beyond = np.flatnonzero(mesh.end_indices >= nvertices)
        if len(beyond):
            yield _finding("M203", f"{counted(len(beyond), 'end index', 'end indexes')} of mesh {name!r} "
                                   f"{'is' if len(beyond) == 1 else 'are'} not below its {nvertices} "
                                   f"vertices (first: end_indices[{beyond[0]}] = {int(mesh.end_indices[beyond[0]])})",
                           f"{path}.end_indices[{beyond[0]}]")
    for tpath, texture in texture_fields(mesh, path):
        why = _file_like(texture)
        if why:
            yield _finding("M205", f"texture name {texture!r} of mesh {name!r} {why}: the engine looks up "
                                   "Textures/RGB/<name>.tga by base name", tpath)
    material = mesh.texture_material
    if material and material not in TEXTURE_MATERIALS:
        yield _finding("E504", f"texture material {material!r} of mesh {name!r} is not one the executable knows "
                               f"({', '.join(TEXTURE_MATERIALS)})", f"{path}.texture_material")
    if not isinstance(mesh.cull_type, CullType):
        yield _finding("E503", f"mesh {name!r} has cull type {int(mesh.cull_type)} (known: 0 none, 1 back faces)",
                       f"{path}.cull_type")


def texture_fields(mesh: Mesh, path: str) -> Iterator[tuple[str, str]]:
    """``(field path, name)`` of every texture ``mesh`` names (not null): its texture, or every
    entry of its 1.93 texture list, and its assimilation texture; ``path`` is the mesh's path."""
    if mesh.texture:
        yield f"{path}.texture", mesh.texture
    for t, texture in enumerate(mesh.textures or []):
        if texture.name:
            yield f"{path}.textures[{t}].name", texture.name
    if mesh.assimilation_texture:
        yield f"{path}.assimilation_texture", mesh.assimilation_texture


def _file_like(name: str) -> str:
    if any(sep in name for sep in ("/", "\\", ":")):
        return "holds a path separator"
    if name.lower().endswith(IMAGE_EXTENSIONS):
        return "ends in a file extension"
    return ""


# --------------------------------------------------------------------------------------------
# matrices


def _matrices(matrices: np.ndarray, path: str, *, single: bool) -> Iterator[Finding]:
    """Checks of ``(n, 4, 3)`` MATRIX34s; one finding per check names the first bad one."""
    if not len(matrices):
        return
    where = (lambda k: path) if single else (lambda k: f"{path}[{k}]")
    m = matrices.astype(np.float64)
    finite: np.ndarray = np.asarray(np.isfinite(m).all(axis=(1, 2)))
    if not finite.all():
        k = int(np.flatnonzero(~finite)[0])
        yield _finding("T403", f"{_count(~finite, single)}matrix has a value that is not finite: "
                               f"{matrices[k].tolist()}", where(k))
    r = np.where(finite[:, None, None], m[:, :3, :], np.eye(3))
    deviation = np.abs(r @ r.transpose(0, 2, 1) - np.eye(3)).max(axis=(1, 2))
    skewed = deviation > ORTHONORMAL_TOLERANCE
    if skewed.any():
        k = int(np.flatnonzero(skewed)[0])
        lengths = np.linalg.norm(r[k], axis=1)
        yield _finding("T401", f"{_count(skewed, single)}matrix is not orthonormal: R R^T differs from I by "
                               f"{deviation[k]:.4g} (tolerance {ORTHONORMAL_TOLERANCE}); axis lengths "
                               f"{', '.join(f'{x:.4g}' for x in lengths)}", where(k))
    mirrored = np.linalg.det(r) < 0
    if mirrored.any():
        k = int(np.flatnonzero(mirrored)[0])
        yield _finding("T402", f"{_count(mirrored, single)}matrix is mirrored (left-handed axes, "
                               "determinant below 0)", where(k))


def _suspect_transforms(sod: Sod) -> np.ndarray:
    """Which node matrices :func:`_matrices` might report, screened for all nodes at once with
    looser bounds (a per-node numpy call costs more than the whole screen); only those are
    checked one by one, so the findings are exactly those of checking every node."""
    try:
        m = np.stack([node.local_transform for node in sod.nodes]).astype(np.float64).reshape(-1, 4, 3)
    except (ValueError, TypeError, AttributeError):  # a model holding something odd: check every node
        return np.ones(len(sod.nodes), dtype=bool)
    finite = np.isfinite(m).all(axis=(1, 2))
    r = np.where(finite[:, None, None], m[:, :3, :], np.eye(3))
    deviation = np.abs(r @ r.transpose(0, 2, 1) - np.eye(3)).max(axis=(1, 2))
    return ~finite | (deviation > ORTHONORMAL_TOLERANCE / 2) | (np.linalg.det(r) < 0.5)


def _count(mask: np.ndarray, single: bool) -> str:
    return "" if single else f"{int(mask.sum())} of {len(mask)} keys: first "


# --------------------------------------------------------------------------------------------
# animation


def _animation(sod: Sod) -> Iterator[Finding]:
    names = {node.name for node in sod.nodes}
    for k, channel in enumerate(sod.animation_channels):
        path = f"animation_channels[{k}]"
        if channel.node not in names:
            yield _finding("A601", f"animation channel {k} animates node {channel.node!r}, which no node has",
                           f"{path}.node")
        if channel.channel_type == ChannelType.MATRIX and isinstance(channel.keys, np.ndarray) and channel.keys.ndim == 3:
            yield from _matrices(channel.keys, f"{path}.keys", single=False)
    for k, reference in enumerate(sod.animation_references or []):
        path = f"animation_references[{k}]"
        if reference.node not in names:
            yield _finding("A602", f"animation reference {k} ({reference.anim!r}) names node {reference.node!r}, "
                                   "which no node has", f"{path}.node")
        if reference.reference_type != REFERENCE_TYPE:
            yield _finding("E505", f"animation reference {k} has type {reference.reference_type} "
                                   f"(the spec allows only {REFERENCE_TYPE})", f"{path}.reference_type")


def counts(findings: Iterable[Finding]) -> dict[str, int]:
    """How many findings of each severity, every severity present (for summaries)."""
    out = {severity: 0 for severity in SEVERITIES}
    for finding in findings:
        out[finding.severity] += 1
    return out
