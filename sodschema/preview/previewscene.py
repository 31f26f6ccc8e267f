"""What a preview draws (:mod:`sodschema.preview.picture`): the :class:`Scene` of a model, its
triangles in world space with how each is drawn (opaque, alpha-tested, blended or a glow;
textured or not; lit or unlit), its hardpoints with their names and facings, its sprites and
emitters, collected from the game's view of the model (:func:`collect`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..format.model import LightingModel, NodeType, Sod
from ..semantics.scene import (LodChoice, Role, blending, diffuse_texture, game_view, group_triangles, lighting_model, mesh_groups,
                    node_mesh, node_role, world_matrices)
from ..game.texturefiles import TextureFolder

__all__ = ["OPAQUE", "CUTOUT", "BLENDED", "GLOWING", "Scene", "collect"]

OPAQUE, CUTOUT, BLENDED, GLOWING = 0, 1, 2, 3
"""How a triangle is drawn (:attr:`Scene.kinds`): opaque, alpha-tested, blended or a glow."""


@dataclass
class Scene:
    """What a preview draws, in the right-handed viewing frame (SOD X mirrored)."""

    triangles: np.ndarray
    """``(n, 3, 3)`` float64 world-space corners."""
    hardpoints: np.ndarray
    """``(m, 3)`` float64 world-space hardpoint positions."""
    meshes: int = 0
    """Mesh nodes drawn."""
    texcoords: np.ndarray = field(default_factory=lambda: np.zeros((0, 3, 2)))
    """``(n, 3, 2)`` float64 texture coordinates of the corners (0 where a mesh has none)."""
    kinds: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int8))
    """``(n,)`` how each triangle is drawn: opaque, alpha-tested, blended or a glow."""
    images: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    """``(n,)`` index into :attr:`textures` of each triangle's texture, -1 for none."""
    unlit: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    """``(n,)`` true where the lighting model is constant (no shading)."""
    textures: list[np.ndarray] = field(default_factory=list)
    """``(h, w, 4)`` uint8 RGBA texture images (row 0 the image's top)."""
    hardpoint_names: list[str] = field(default_factory=list)
    facings: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    """``(m, 3)`` each hardpoint's +Z axis in world space."""
    sprites: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    emitters: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    emitter_names: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    """What could not be drawn as asked (a texture not found or unreadable)."""

    def __post_init__(self) -> None:  # a scene given triangles alone: opaque, untextured, lit
        n = len(self.triangles)
        if len(self.texcoords) != n:
            self.texcoords = np.zeros((n, 3, 2))
        if len(self.kinds) != n:
            self.kinds = np.zeros(n, np.int8)
        if len(self.images) != n:
            self.images = np.full(n, -1, np.int64)
        if len(self.unlit) != n:
            self.unlit = np.zeros(n, bool)


def _kind(drawn: str, lighting_name: str) -> int:
    """How a group is composed, from how its texture material is drawn (:func:`scene.blending`)."""
    if drawn == "additive" or "glow" in lighting_name.lower():
        return GLOWING
    return {"cutout": CUTOUT, "blended": BLENDED}.get(drawn, OPAQUE)


class _Images:
    """Texture images by lower-case name, loaded once; notes for those not found."""

    def __init__(self, folder: TextureFolder | None) -> None:
        self.folder = folder
        self.index: dict[str, int] = {}
        self.arrays: list[np.ndarray] = []
        self.notes: list[str] = []

    def __call__(self, name: str) -> int:
        if self.folder is None or not name:
            return -1
        key = name.lower()
        if key not in self.index:
            image = self.folder.image(name)
            if isinstance(image, str):
                self.notes.append(image + ": drawn untextured")
                self.index[key] = -1
            else:
                self.arrays.append(np.asarray(image.convert("RGBA")))
                self.index[key] = len(self.arrays) - 1
        return self.index[key]


def collect(sod: Sod, *, lod: LodChoice = "best", overlays: bool = False,
            textures: TextureFolder | None = None) -> Scene:
    """What is drawn, in world space: the triangles of the game's view (see
    :func:`~sodschema.semantics.scene.game_view` for ``lod`` and ``overlays``) with how each is drawn,
    the hardpoints with their names and facings, the sprites and the emitters.

    Faces that :func:`~sodschema.semantics.scene.group_triangles` leaves out (indices out of range,
    non-finite vertices) are not drawn, nor triangles a transform sends to infinity.
    """
    kept = set(game_view(sod, lod=lod, overlays=overlays))
    world = world_matrices(sod)
    models: dict[str, LightingModel | None] = {}
    for lm in sod.lighting_materials:  # the first of a name wins; the byte's meaning depends on the version
        models.setdefault(lm.name, lighting_model(lm, sod.version))
    mirror = np.array([-1.0, 1.0, 1.0])
    images = _Images(textures)
    parts: list[np.ndarray] = []
    uvs: list[np.ndarray] = []
    looks: list[tuple[int, int, bool, int]] = []  # (kind, image, unlit, triangles) per part
    hardpoints, names, facings, sprites, emitters, emitter_names = [], [], [], [], [], []
    meshes = 0
    for root in sod.tree():
        for _, tree_node in root.walk():
            index, node = tree_node.index, tree_node.node
            if index not in kept:
                continue
            m = world[index]
            mesh = node_mesh(sod, node)  # its own, or the one of the list that it names (1.0)
            if mesh is not None:
                drawn = False
                image = images(diffuse_texture(mesh))
                for group in mesh_groups(mesh):  # vertex-lighting groups, or the polygons' fans
                    tris = group_triangles(mesh, group)
                    if not len(tris.indices):
                        continue
                    corners = tris.indices.astype(np.int64)
                    points = tris.positions.astype(np.float64) @ m[:3, :3] + m[3, :3]
                    parts.append(points[corners] * mirror)
                    uv = tris.texcoords if tris.texcoords is not None else np.zeros((len(points), 2))
                    uvs.append(uv.astype(np.float64)[corners])
                    constant = models.get(group.lighting_material) == LightingModel.CONSTANT
                    looks.append((_kind(blending(mesh), group.lighting_material), image, constant,
                                  len(corners)))
                    drawn = True
                meshes += drawn
            elif node_role(tree_node) == Role.HARDPOINT:
                hardpoints.append(m[3, :3] * mirror)
                facings.append(m[2, :3] * mirror)
                names.append(node.name)
            elif node.node_type == NodeType.SPRITE:
                sprites.append(m[3, :3] * mirror)
            elif node.node_type == NodeType.EMITTER:
                emitters.append(m[3, :3] * mirror)
                emitter_names.append(node.emitter or node.name)
    triangles = np.concatenate(parts) if parts else np.zeros((0, 3, 3))
    texcoords = np.concatenate(uvs) if uvs else np.zeros((0, 3, 2))
    counts = [n for *_, n in looks]
    kinds = np.repeat(np.array([k for k, *_ in looks], np.int8), counts)
    which = np.repeat(np.array([i for _, i, *_ in looks], np.int64), counts)
    unlit = np.repeat(np.array([u for _, _, u, _ in looks], bool), counts)
    with np.errstate(invalid="ignore"):
        good = np.all(np.isfinite(triangles), axis=(1, 2))
    spots = np.array(hardpoints).reshape(-1, 3)
    faces = np.array(facings).reshape(-1, 3)
    seen = np.all(np.isfinite(spots), axis=1)
    sprite_at = np.array(sprites).reshape(-1, 3)
    emitter_at = np.array(emitters).reshape(-1, 3)
    emitter_seen = np.all(np.isfinite(emitter_at), axis=1)
    return Scene(triangles[good], spots[seen], meshes, texcoords=texcoords[good], kinds=kinds[good],
                 images=which[good], unlit=unlit[good], textures=images.arrays,
                 hardpoint_names=[n for n, ok in zip(names, seen) if ok], facings=faces[seen],
                 sprites=sprite_at[np.all(np.isfinite(sprite_at), axis=1)], emitters=emitter_at[emitter_seen],
                 emitter_names=[n for n, ok in zip(emitter_names, emitter_seen) if ok], notes=images.notes)
