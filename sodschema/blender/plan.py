"""What the Blender import makes of a SOD model, decided without Blender.

:func:`plan_import` reads the model through the scene layer (:mod:`sodschema.semantics.scene`:
roles, the game view, the damage overlays, which node each channel animates, the model's size)
and answers in plain dataclasses: each object to make, its role, its collection, its parent,
its matrix in Blender's frame, the values the export checks it by (its place in the file, the
file's name, type, emitter and mesh fields), its keyframes; each mesh as the arrays Blender
takes; each material and image. :mod:`sodschema.blender.importer` then only makes Blender data
of it. Nothing here imports Blender, so the plan is tested in the normal test run.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sodschema.format.model import ChannelType, Sod
from sodschema.format.tree import TreeNode
from sodschema.game.texturefiles import TextureFolder
from sodschema.semantics.scene import (
    Role,
    channel_targets,
    diffuse_texture,
    drops_nothing,
    game_view,
    mesh_groups,
    model_extent,
    node_mesh,
    node_role,
    overlay_meshes,
)
from sodschema.blender.frame import blender_matrix, key_values, to_blender_points, to_blender_uv

__all__ = ["ImportPlan", "ObjectPlan", "MeshPlan", "MaterialPlan", "Curve", "plan_import",
           "SHOWN", "DAMAGE", "OTHER_LODS", "EMPTY_SHAPES"]

SHOWN = ""
"""The collection key of what the game's normal view shows: the model's own collection."""
DAMAGE = "damage"
"""The hidden collection of the damage overlays (:func:`~sodschema.semantics.scene.overlay_meshes`)
and what hangs below them."""
OTHER_LODS = "other LODs"
"""The hidden collection of the levels of detail the game view does not choose."""

EMPTY_SHAPES = {Role.HARDPOINT: "SINGLE_ARROW", Role.SPRITE: "SPHERE", Role.EMITTER: "CONE",
                Role.DAMAGE_POINT: "CUBE"}
"""How an empty of each role is drawn (others: plain axes)."""


@dataclass
class Curve:
    """One keyframed property of an object: ``values`` ``(n, k)`` at ``frames`` ``(n,)``, for
    Blender's ``data_path`` (``location``, ``rotation_quaternion`` or ``scale``), axis by axis."""

    data_path: str
    frames: np.ndarray
    values: np.ndarray


@dataclass
class ObjectPlan:
    """One Blender object: a node of the file."""

    index: int
    """The node's place in ``sod.nodes``: the hint the export finds the file's node by."""
    name: str
    """The file's node name (Blender may have to change the object's)."""
    role: str
    """:class:`~sodschema.semantics.scene.Role` of the node."""
    node_type: int
    parent: int | None
    """The index of the parent node, ``None`` for a root."""
    collection: str
    """:data:`SHOWN`, :data:`DAMAGE` or :data:`OTHER_LODS`."""
    matrix: np.ndarray
    """The node's transform as Blender's ``matrix_basis`` (4x4, column vectors, float64)."""
    matrix_exact: bool
    """Whether ``matrix`` says all the file's transform does (finite, no fourth column lost);
    where not, the export writes the file's transform while the object is untouched."""
    mesh: int | None = None
    """Index into :attr:`ImportPlan.meshes`, ``None`` for an empty."""
    emitter: str = ""
    texture: str = ""
    texture_material: str = ""
    cull_type: int = 0
    empty_display: str = "PLAIN_AXES"
    empty_size: float = 1.0
    show_name: bool = False
    channels: list[int] = field(default_factory=list)
    """The animation channels that animate this node (:func:`~sodschema.semantics.scene.channel_targets`)."""
    curves: list[Curve] = field(default_factory=list)
    """The keyframes made of those channels."""


@dataclass
class MeshPlan:
    """One Blender mesh, shared by every node that shows the same SOD mesh."""

    name: str
    vertices: np.ndarray
    """``(n, 3)`` float32, Blender's frame (exactly the file's values, permuted and negated)."""
    corners: np.ndarray
    """``(m, 2)`` int64: each face corner's vertex and texture-coordinate index, faces in file order."""
    totals: np.ndarray
    """Corners per face."""
    slots: np.ndarray
    """Material slot per face."""
    materials: list[int]
    """Index into :attr:`ImportPlan.materials` per slot."""
    uv: np.ndarray
    """``(m, 2)`` float32: each corner's texture coordinate, Blender's V up (0 where the index is past the list)."""
    skipped: int = 0
    """Faces left out: they index past the vertices, which no Blender face can hold."""


@dataclass
class MaterialPlan:
    """One Blender material: a lighting material used with one diffuse texture."""

    label: str
    lighting_material: str
    index: int
    """The lighting material's place in the file, -1 for the game's default lighting."""
    values: dict[str, Any]
    """The lighting material's values for the panel (none for the default lighting)."""
    colour: list[float]
    """The base colour shown: the diffuse colour clipped to 0..1, alpha 1."""
    texture: str
    """The diffuse texture, a key of :attr:`ImportPlan.images` where a file of it was found."""


@dataclass
class ImportPlan:
    """What the import makes of one model."""

    name: str
    """The model's collection."""
    objects: list[ObjectPlan]
    """In node order."""
    meshes: list[MeshPlan]
    materials: list[MaterialPlan]
    images: dict[str, Path]
    """Texture name to the file found in the texture folder."""
    size: float
    """The model's extent in the world (1.0 without vertices), for the size of empties."""
    notes: list[str] = field(default_factory=list)


def plan_import(sod: Sod, *, name: str, textures: str | Path | None = None, fps: float = 24.0) -> ImportPlan:
    """The plan of ``sod``'s import as the collection ``name``; ``textures`` is a folder of the
    game's ``.tga`` files (found by name without case), ``fps`` the scene's frame rate.

    >>> from sodschema.format.model import Node, NodeType
    >>> sod = Sod(version="1.8", nodes=[Node(name="ship"), Node(name="hp01", parent="ship")])
    >>> plan = plan_import(sod, name="ship")
    >>> [(o.name, o.role, o.parent, o.empty_display) for o in plan.objects]
    [('ship', 'null', None, 'PLAIN_AXES'), ('hp01', 'hardpoint', 0, 'SINGLE_ARROW')]
    """
    tree: list[TreeNode] = [None] * len(sod.nodes)  # type: ignore[list-item]
    roots = sod.tree()
    for root in roots:
        for _, t in root.walk():
            tree[t.index] = t
    extent = model_extent(sod)
    size = extent if extent > 0 else 1.0
    materials = _Materials(sod, TextureFolder(textures) if textures else None)
    collections = _collections(sod, roots, tree)
    meshes: dict[int, int] = {}
    mesh_plans: list[MeshPlan] = []
    objects = []
    for i, node in enumerate(sod.nodes):
        t = tree[i]
        role = node_role(t)
        record = node_mesh(sod, node)
        o = ObjectPlan(index=i, name=node.name, role=role, node_type=int(node.node_type),
                       parent=t.parent.index if t.parent is not None else None, collection=collections[i],
                       matrix=blender_matrix(node.local_transform), matrix_exact=_exact(node.local_transform),
                       emitter=node.emitter or "")
        if record is not None:
            if id(record) not in meshes:
                meshes[id(record)] = len(mesh_plans)
                mesh_plans.append(_mesh(record, node.name or "mesh", materials))
            o.mesh = meshes[id(record)]
            o.texture = diffuse_texture(record)
            o.texture_material = record.texture_material or ""
            o.cull_type = int(record.cull_type or 0)
        else:
            o.empty_display = EMPTY_SHAPES.get(role, "PLAIN_AXES")
            o.empty_size = max(size * (0.03 if role == Role.HARDPOINT else 0.015), 1e-4)
            o.show_name = role == Role.HARDPOINT
        objects.append(o)
    _animation(sod, objects, fps)
    plan = ImportPlan(name=name, objects=objects, meshes=mesh_plans, materials=materials.plans,
                      images=materials.images, size=size)
    plan.notes = _notes(plan)
    return plan


def _exact(local_transform: np.ndarray) -> bool:
    m = np.asarray(local_transform, dtype="<f4")
    return bool(np.all(np.isfinite(m))) and drops_nothing(local_transform, bits=True)


def _collections(sod: Sod, roots: list[TreeNode], tree: list[TreeNode]) -> list[str]:
    """Each node's collection: shown where the game view shows it, else with the damage
    overlays where it is one or hangs below one, else with the other levels of detail."""
    shown = set(game_view(sod, tree=roots))
    overlays = set(overlay_meshes(sod, roots))
    out = []
    for i, t in enumerate(tree):
        if i in shown:
            out.append(SHOWN)
            continue
        above: TreeNode | None = t
        while above is not None and above.index not in overlays:
            above = above.parent
        out.append(DAMAGE if above is not None else OTHER_LODS)
    return out


def _notes(plan: ImportPlan) -> list[str]:
    notes = []
    inexact = [o.name for o in plan.objects if not o.matrix_exact]
    if inexact:
        notes.append(f"{len(inexact)} node transform{'s' if len(inexact) > 1 else ''} Blender shows otherwise than "
                     f"the file holds them (a NaN, or a fourth column of 16 FLOATs), kept for the export: "
                     + ", ".join(repr(n) for n in inexact[:5]) + (" ..." if len(inexact) > 5 else ""))
    skipped = sum(m.skipped for m in plan.meshes)
    if skipped:
        notes.append(f"{skipped} face{'s' if skipped > 1 else ''} indexing past their mesh's vertices left out of "
                     "Blender (kept for the export while the mesh is untouched)")
    return notes


class _Materials:
    """One material per lighting material and diffuse texture used together."""

    def __init__(self, sod: Sod, folder: TextureFolder | None) -> None:
        self.index = {m.name: i for i, m in reversed(list(enumerate(sod.lighting_materials)))}
        self.sod = sod
        self.folder = folder
        self.made: dict[tuple[str, str], int] = {}
        self.plans: list[MaterialPlan] = []
        self.images: dict[str, Path] = {}
        self.looked: set[str] = set()

    def get(self, lighting_material: str, texture: str) -> int:
        key = (lighting_material, texture.lower())
        if key in self.made:
            return self.made[key]
        i = self.index.get(lighting_material, -1)
        first = not any(k[0] == lighting_material for k in self.made)
        label = lighting_material or "SOD default"
        values: dict[str, Any] = {}
        diffuse = [1.0, 1.0, 1.0]  # the panel's default: the game's default lighting is white
        if i >= 0:
            record = self.sod.lighting_materials[i]
            values = {"ambient": [float(x) for x in record.ambient], "diffuse": [float(x) for x in record.diffuse],
                      "specular": [float(x) for x in record.specular],
                      "specular_power": float(record.specular_power), "lighting_model": int(record.lighting_model),
                      "extra": int(record.extra or 0)}
            diffuse = values["diffuse"]
        colour = [float(np.clip(np.nan_to_num(c), 0.0, 1.0)) for c in diffuse] + [1.0]
        self._image(texture)
        self.made[key] = len(self.plans)
        self.plans.append(MaterialPlan(label=label if first or not texture else f"{label} {texture}",
                                       lighting_material=lighting_material, index=i, values=values,
                                       colour=colour, texture=texture))
        return self.made[key]

    def _image(self, texture: str) -> None:
        if not texture or self.folder is None or texture in self.looked:
            return
        self.looked.add(texture)
        path = self.folder.find(texture)
        if path is not None:
            self.images[texture] = Path(path)


def _mesh(record: Any, name: str, materials: _Materials) -> MeshPlan:
    """A mesh's faces in file order (the polygons of the oldest meshes as they are), a slot per
    vertex-lighting group; faces that index past the vertices left out."""
    vertices = to_blender_points(record.vertices)
    texture = diffuse_texture(record)
    skipped = 0
    if record.polygons is not None and record.vertex_lighting_groups is None:
        every = [np.asarray(p.corners, dtype=np.int64).reshape(-1, 2) for p in record.polygons]
        corners = [c for c in every if len(c) >= 3 and c[:, 0].max() < len(vertices)]
        skipped = sum(1 for c in every if len(c) >= 3) - len(corners)
        totals = np.array([len(c) for c in corners], dtype=np.int64)
        flat = np.concatenate(corners) if corners else np.zeros((0, 2), np.int64)
        slots = np.zeros(len(corners), dtype=np.int64)
        slot_materials = [materials.get(record.lighting_material or "", texture)]
    else:
        groups = mesh_groups(record)
        every_face = [np.asarray(g.faces, dtype=np.int64).reshape(-1, 3, 2) for g in groups]
        faces = [f[f[:, :, 0].max(axis=1) < len(vertices)] if len(f) else f for f in every_face]
        skipped = sum(len(f) for f in every_face) - sum(len(f) for f in faces)
        flat = np.concatenate(faces).reshape(-1, 2) if faces else np.zeros((0, 2), np.int64)
        totals = np.full(len(flat) // 3, 3, dtype=np.int64)
        slots = np.concatenate([np.full(len(f), k) for k, f in enumerate(faces)]) if faces else np.zeros(0, np.int64)
        slot_materials = [materials.get(g.lighting_material, texture) for g in groups]
    texcoords = to_blender_uv(record.texcoords)
    index = flat[:, 1]
    inside = index < len(texcoords)
    uv = np.zeros((len(flat), 2), dtype=np.float32)
    uv[inside] = texcoords[index[inside]]
    return MeshPlan(name=name, vertices=vertices, corners=flat, totals=totals, slots=slots,
                    materials=slot_materials, uv=uv, skipped=skipped)


def _animation(sod: Sod, objects: list[ObjectPlan], fps: float) -> None:
    """Animation channels as keyframes on the node each animates: a matrix channel as location,
    rotation (quaternion) and scale keys, a scale channel as scale keys (the first of each kind
    per node); ``period`` seconds at ``fps`` frames a second, the first key at frame 1."""
    channels = sod.animation_channels or []
    for c, target in enumerate(channel_targets(sod)):
        if target is not None:
            objects[target].channels.append(c)
    for o in objects:
        taken: set[int] = set()
        for c in o.channels:
            channel = channels[c]
            keys = np.asarray(channel.keys)
            n = len(keys)
            kind = int(channel.channel_type)
            if n == 0 or kind in taken or kind not in (ChannelType.MATRIX, ChannelType.SCALE):
                continue
            taken.add(kind)
            period = float(channel.period)
            step = period / n if np.isfinite(period) and period > 0 else 1.0 / fps
            frames = 1.0 + np.arange(n) * step * fps
            if kind == ChannelType.MATRIX:
                values = np.array([key_values(k) for k in keys])
                o.curves += [Curve("location", frames, values[:, :3]),
                             Curve("rotation_quaternion", frames, values[:, 3:7]),
                             Curve("scale", frames, values[:, 7:])]
            else:
                o.curves.append(Curve("scale", frames, keys.astype(np.float64).reshape(-1, 1).repeat(3, axis=1)))
