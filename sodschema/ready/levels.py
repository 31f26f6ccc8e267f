"""Levels of detail by simplification: a detailed model brought within the game's triangle
budget, with levels of about half the triangles each, nested as stock files nest them.

Stock *Armada* ships hold their levels as null nodes ``lod0`` ... ``lodN`` below a null node
``geometry`` below the root, the highest number the most detailed (``Fbattle.sod``: ``lod0``
136, ``lod1`` 240, ``lod2`` 1,250 triangles), each level's meshes below it. :func:`make_levels`
writes that layout, so :func:`~sodschema.semantics.scene.lod_levels` and
:func:`~sodschema.semantics.scene.game_view` (``sod render --lod N``) see the levels.

The simplifier is meshoptimizer's ``simplify_with_attributes`` (an edge-collapse simplifier
with quadric error metrics, already a dependency of the glTF import, kept up to date with
the C++ library): texture coordinates are an attribute of the metric, so a collapse that
would smear a texture costs more; a vertex at a UV seam (two vertices at one position, as
(position, texcoord) pairs make them) collapses only along the seam, so textures stay on
their faces; meshoptimizer refuses a collapse that turns a triangle over. Each lighting
material's group of a mesh is simplified on its own, with the vertices it shares with another
group (a material border) or with another mesh of the model (where one mesh was split in
several, as the glTF import splits by texture) locked, so borders and the seams between
meshes stay closed. Afterwards every triangle's normal is compared with the source surface
at its corners; a group whose result turns a face over is simplified again to more
triangles, and kept as it was where no count is free of turned faces.

Budgets: each mesh of the level gets a share of the level's triangles by its surface area,
with a floor (:data:`FLOOR`, or all its triangles where it has fewer), so small parts do not
vanish; a share above a mesh's own triangles is given to the others. A model within the
budget is left alone.

The stages are modules of their own: ``ready/budgets.py`` (the parts and their shares),
``ready/simplify.py`` (one mesh simplified), ``ready/fitting.py`` (its kept vertices placed
and fitted to the source), ``ready/arrange.py`` (the levels put into the model) and
``ready/motion.py`` (the animation channels of the level copies). The names below are
importable from here as before.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..base.errors import SodError
from ..base.words import count
from ..format.model import Mesh, Sod
from ..semantics.scene import triangle_count
from .arrange import arranged
from .budgets import FLOOR, Part, merge_meshes, parts_of, shared_positions, shares
from .quality import TriangleIndex
from .simplify import MESH_VERTICES, UV_WEIGHT, simplify_mesh, source_index, unified_vertices

__all__ = [
    "FLOOR",
    "UV_WEIGHT",
    "Level",
    "Levels",
    "Part",
    "level_targets",
    "make_levels",
    "merge_meshes",
    "parts_of",
    "shares",
    "simplify_mesh",
    "unified_vertices",
]


@dataclass
class Level:
    """One level of detail made."""

    number: int
    """Its number: ``lodN`` (the highest number the most detailed)."""
    target: int
    triangles: int
    error: float
    """The simplifier's geometric error of the level against the source, in world units: the
    largest over its meshes (0 for a level left as the source). Each level is made from the
    source, not from the level above."""
    meshes: list[Mesh] = field(default_factory=list)
    """One mesh per part, in the order of the parts."""


@dataclass
class Levels:
    """What :func:`make_levels` made: the model with its levels, each level, the notes."""

    sod: Sod
    levels: list[Level]
    """Most detailed first."""
    notes: list[str] = field(default_factory=list)
    """What was done beside the levels (a mesh simplified by position alone, nodes replaced)."""
    summary: list[str] = field(default_factory=list)
    """One line per level: its triangles and geometric error (or why the model is left alone)."""



def level_targets(budget: int, levels: int) -> list[int]:
    """The triangles of each level, most detailed first: ``budget``, then about half each.

    >>> level_targets(1000, 3)
    [1000, 500, 250]
    """
    return [max(1, round(budget / 2 ** k)) for k in range(levels)]



def make_levels(sod: Sod, *, budget: int, levels: int, floor: int = FLOOR) -> Levels:
    """``sod`` with its game view's meshes brought within ``budget`` triangles and ``levels``
    levels of detail of about half each, as ``geometry/lod0`` ... ``lodN`` below the root (the
    model's own levels, if any, replaced: the most detailed one is the source); one level of
    a model without levels is its meshes simplified where they are. The source
    model is not changed. A model within the budget comes back as it is (one level, no
    ``lodN`` nodes added), with a note.

    Raises:
        SodError: a budget or level count below 1, or a model with no root.
    """
    if budget < 1 or levels < 1:
        raise SodError(f"a budget of {budget} triangles in {levels} levels: both must be at least 1")
    parts = parts_of(sod)
    total = sum(p.triangles for p in parts)
    if total <= budget:
        top = Level(0, budget, total, 0.0, [p.mesh for p in parts])
        note = (f"{count(total, 'triangle')} in the game's view, within the budget of {budget}: "
                "the geometry is left alone")
        return Levels(sod, [top], summary=[note])
    notes: list[str] = []
    locked = shared_positions(parts)
    made: list[Level] = []
    sources = [p.mesh for p in parts]
    surfaces: dict[int, TriangleIndex] = {}  # each source mesh's triangles, indexed once for all levels
    for k, target in enumerate(level_targets(budget, levels)):
        given = shares([p.area for p in parts], [triangle_count(m) for m in sources], target, floor)
        meshes, worst = [], 0.0
        for at, (part, mesh, want, lock) in enumerate(zip(parts, sources, given, locked)):
            if want < triangle_count(mesh) and at not in surfaces:
                surfaces[at] = source_index(mesh)
            simplified, error, sloppy = simplify_mesh(mesh, want, locked=lock, indexed=surfaces.get(at))
            if len(simplified.vertices) > MESH_VERTICES:
                raise SodError(f"lod{levels - 1 - k}: {part.name!r} keeps {len(simplified.vertices)} vertices, more "
                               f"than a SOD mesh holds ({MESH_VERTICES}); a smaller budget makes it fit",
                               path=f"nodes[{part.index}].mesh.vertices")
            if sloppy:
                notes.append(f"lod{levels - 1 - k}: {part.name!r} simplified by position alone (its seams and "
                             "borders stopped the simplifier above its share): textures may stretch at its seams")
            scale = float(np.abs(np.linalg.det(part.world[:3, :3])) ** (1 / 3)) or 1.0
            worst = max(worst, error * scale)
            meshes.append(simplified)
        made.append(Level(levels - 1 - k, target, sum(triangle_count(m) for m in meshes), worst, meshes))
    summary = []
    for level in made:
        over = f" (over the target of {level.target}: the floors of its meshes)" if level.triangles > level.target else ""
        summary.append(f"lod{level.number}: {count(level.triangles, 'triangle')}{over}, geometric error "
                     f"{level.error:.4g}")
    return Levels(arranged(sod, parts, made, notes), made, notes, summary)
