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
H107    error     a node names a mesh that the mesh list does not hold
M201    error     a face's vertex index is not below the mesh's vertex count
M202    error     a face's texcoord index is not below the mesh's texcoord count
M203    error     an end index is not below the mesh's vertex count
M204    warning   an empty mesh: no vertices or no triangles
M205    warning   a texture name with a path separator or an image extension
M206    error     vertex positions or texture coordinates that are not finite
M207    warning   a polygon of fewer than three corners (it draws nothing)
M208    warning   a texture-table entry that is not the texture of its mesh (post-order)
M209    error     a 1.93 texture list of no entry or of more than two (readers read 1 or 2)
M210    warning   a degenerate face: a triangle or polygon that repeats a vertex
L301    warning   a lighting material referenced but not defined in this file
L302    warning   a lighting material name defined more than once
L303    warning   a lighting material that is not the one of its mesh (post-order)
T401    warning   a matrix that is not orthonormal (scale or shear beyond tolerance)
T402    info      a mirrored matrix (its axes are left-handed: determinant below 0)
T403    error     a matrix with a value that is not finite
T404    info      a 16-FLOAT transform whose fourth column is not (0, 0, 0, 1)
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
- The 16 FLOATs of the oldest transforms are checked as a MATRIX34 (the rows right, up,
  front, position: :func:`sodschema.semantics.scene.matrix34`), under an assumption about their element
  order that the one real file (two identities) cannot settle; a fourth column other than
  ``(0, 0, 0, 1)`` (T404) is where that assumption would not hold.
- Where faces are polygons, the texture table and the lighting materials go with the mesh
  nodes in post-order (reference 14.1, :mod:`sodschema.format.meshtables`): an entry that differs from
  its mesh (M208, L303) is reported, and a table of the wrong length under the table's path.
  Such a file still parses and builds back as stored.
- An extension (M205) is one of :data:`IMAGE_EXTENSIONS`: stock Armada backgrounds are named
  ``Mbg01.5`` and the like (54 meshes), whose dot is part of the name, not an extension.
- Lighting models (E502) are read with their version's meaning: the 7 stock materials of 1.4
  files whose byte is 3 are phong there (the old byte is the model plus one, reference 14.4).
- A null lighting material (``""``) means the default one and is not reported; a null
  texture material likewise. The corpus has no undefined lighting material (L301).
- The reference, index, enumeration and list-length checks (H101, M201 to M203, M209, L301,
  A601, A602, E501 to E505) are not written here: they are the schema's hints that carry a code
  (:func:`check_hints`), the same hints plausible generation keeps to.
- A 1.93 texture list (M209) holds 1 or 2 entries in every real file (71 meshes of the corpus),
  and the community's readers read the first entry whatever the count says, so a count of 0
  puts them out of step with the bytes: an error. An untextured mesh has one entry with a null
  name.
- A degenerate face (M210) repeats a vertex index, so it draws nothing (no corpus file has
  one; Blender drops them on import): a warning, one per mesh, naming the first.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any, Iterable, Iterator

import numpy as np

from ..format.model import ChannelType, Mesh, Sod
from ..format.records import Record
from .scene import drops_nothing, matrix34, texture_names, triangle_count
from ..format.schema import SOD
from ..format.meshtables import has_mesh_tables, table_mismatches
from ..format.tree import node_tree
from ..base.words import count as counted
from .finding import CODES, SEVERITIES, Finding
from .finding import finding as _finding
from .hintchecks import check_hints

__all__ = ["Finding", "validate", "check_hints", "counts", "CODES", "SEVERITIES", "ORTHONORMAL_TOLERANCE",
           "IMAGE_EXTENSIONS"]

ORTHONORMAL_TOLERANCE = 0.01
"""Largest allowed entry of ``R @ R.T - I`` for a matrix's 3x3 part ``R``."""

IMAGE_EXTENSIONS = (".tga", ".bmp", ".png", ".jpg", ".jpeg", ".dds", ".tif", ".tiff", ".gif", ".pcx")
"""Endings that make a texture name a file name: the engine adds ``.tga`` itself."""

_SHOW = 8  # at most this many indices named in one message

_SOD: Record = SOD


def validate(sod: Sod) -> list[Finding]:
    """Every finding for ``sod``, in file order within each group of checks."""
    with np.errstate(all="ignore"):  # NaN, infinities and overflow are findings, not warnings
        return _validate(sod)


def _validate(sod: Sod) -> list[Finding]:
    findings: list[Finding] = []
    findings.extend(_hierarchy(sod))
    findings.extend(check_hints(_SOD, sod))
    findings.extend(_lighting_materials(sod))
    findings.extend(_tables(sod))
    suspect = _suspect_transforms(sod)
    for i, node in enumerate(sod.nodes):
        path = f"nodes[{i}]"
        if suspect[i]:
            findings.extend(_transform(node.local_transform, f"{path}.local_transform"))
        if node.mesh is not None:
            findings.extend(_mesh(sod, node.mesh, f"{path}.mesh", node.name))
    for i, mesh in enumerate(sod.meshes or []):
        findings.extend(_mesh(sod, mesh, f"meshes[{i}]", mesh.name or ""))
    findings.extend(_animation(sod))
    return findings


def _transform(transform: Any, path: str) -> Iterator[Finding]:
    m = np.asarray(transform)
    if m.shape == (4, 4) and not drops_nothing(m):
        yield _finding("T404", f"the fourth column is {m[:, 3].astype(np.float64).tolist()}, not (0, 0, 0, 1): "
                               "what the transform means is not known", path)
    yield from _matrices(matrix34(m)[None], path, single=True)


def _tables(sod: Sod) -> Iterator[Finding]:
    for mismatch in table_mismatches(sod):
        code = "L303" if mismatch.path.startswith("lighting_materials") else "M208"
        yield _finding(code, mismatch.message, mismatch.path)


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
            continue  # H101, from the parent's hint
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
    per_mesh = has_mesh_tables(sod)  # one material per mesh: the same one may be defined again, alike
    for i, material in enumerate(sod.lighting_materials):
        path = f"lighting_materials[{i}]"
        if material.name in seen and per_mesh and material == sod.lighting_materials[seen[material.name]]:
            continue
        if material.name in seen:
            yield _finding("L302", f"lighting material {material.name!r} is defined again "
                                   f"(first as lighting_materials[{seen[material.name]}])", f"{path}.name")
        else:
            seen[material.name] = i


def _mesh(sod: Sod, mesh: Mesh, path: str, name: str) -> Iterator[Finding]:
    nvertices = len(mesh.vertices)
    triangles = triangle_count(mesh)
    if nvertices == 0 or triangles == 0:
        yield _finding("M204", f"mesh {name!r} has {nvertices} vertices and {triangles} triangles", path)
    polygons = mesh.polygons or []
    short = [k for k, p in enumerate(polygons) if len(p.corners) < 3]
    if short:
        k = short[0]
        yield _finding("M207", f"{counted(len(short), 'polygon')} of mesh {name!r} {'has' if len(short) == 1 else 'have'} "
                               f"fewer than three corners (first: polygons[{k}], "
                               f"{counted(len(polygons[k].corners), 'corner')})", f"{path}.polygons[{k}]")
    yield from _degenerate(mesh, path, name)
    for field, values in (("vertices", mesh.vertices), ("texcoords", mesh.texcoords)):
        if not values.size:
            continue
        bad = np.flatnonzero(~np.isfinite(values).all(axis=-1))
        if len(bad):
            yield _finding("M206", f"{len(bad)} of the {len(values)} {field} of mesh {name!r} are not finite "
                                   f"(first: {field}[{bad[0]}] = {values[bad[0]].tolist()})", f"{path}.{field}[{bad[0]}]")
    for tpath, texture in texture_names(mesh, path):
        why = _file_like(texture)
        if why:
            yield _finding("M205", f"texture name {texture!r} of mesh {name!r} {why}: the engine looks up "
                                   "Textures/RGB/<name>.tga by base name", tpath)


def _degenerate(mesh: Mesh, path: str, name: str) -> Iterator[Finding]:
    """M210: faces that repeat a vertex index (corner 0 of each corner pair is the vertex)."""
    bad: list[tuple[str, int]] = []
    for g, group in enumerate(mesh.vertex_lighting_groups or []):
        faces = group.faces
        if not isinstance(faces, np.ndarray) or faces.ndim != 3 or not len(faces):
            continue
        v = faces[:, :, 0]
        repeat = np.flatnonzero((v[:, 0] == v[:, 1]) | (v[:, 1] == v[:, 2]) | (v[:, 0] == v[:, 2]))
        bad.extend((f"{path}.vertex_lighting_groups[{g}].faces[{k}]", int(k)) for k in repeat.tolist())
    for k, polygon in enumerate(mesh.polygons or []):
        corners = polygon.corners
        if isinstance(corners, np.ndarray) and corners.ndim == 2 and len(corners) >= 3 \
                and len(np.unique(corners[:, 0])) < len(corners):
            bad.append((f"{path}.polygons[{k}]", k))
    if bad:
        where = bad[0][0]
        yield _finding("M210", f"{counted(len(bad), 'face')} of mesh {name!r} {'repeats' if len(bad) == 1 else 'repeat'} "
                               f"a vertex, so {'it draws' if len(bad) == 1 else 'they draw'} nothing "
                               f"(first: {where[len(path) + 1:]})", where)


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
        if any(np.shape(node.local_transform) != (4, 3) for node in sod.nodes):
            return np.ones(len(sod.nodes), dtype=bool)  # 16-FLOAT transforms: each checked on its own
        m = np.stack([node.local_transform for node in sod.nodes]).astype(np.float64).reshape(-1, 4, 3)
    except (ValueError, TypeError, AttributeError):  # a model holding something odd: check every node
        return np.ones(len(sod.nodes), dtype=bool)
    finite = np.asarray(np.isfinite(m).all(axis=(1, 2)))
    r = np.where(finite[:, None, None], m[:, :3, :], np.eye(3))
    deviation = np.abs(r @ r.transpose(0, 2, 1) - np.eye(3)).max(axis=(1, 2))
    return ~finite | (deviation > ORTHONORMAL_TOLERANCE / 2) | (np.linalg.det(r) < 0.5)


def _count(mask: np.ndarray, single: bool) -> str:
    return "" if single else f"{int(mask.sum())} of {len(mask)} keys: first "


# --------------------------------------------------------------------------------------------
# animation


def _animation(sod: Sod) -> Iterator[Finding]:
    for k, channel in enumerate(sod.animation_channels or []):
        path = f"animation_channels[{k}]"
        if channel.channel_type == ChannelType.MATRIX and isinstance(channel.keys, np.ndarray) and channel.keys.ndim == 3:
            yield from _matrices(channel.keys, f"{path}.keys", single=False)


def counts(findings: Iterable[Finding]) -> dict[str, int]:
    """How many findings of each severity, every severity present (for summaries)."""
    out = {severity: 0 for severity in SEVERITIES}
    for finding in findings:
        out[finding.severity] += 1
    return out

