"""The one state the stages of the import share, every field declared here.

A stage reads the fields the stages before it filled and fills its own (the comment of each
field names the stage that fills it); no stage adds an attribute of its own.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...format.model import LightingMaterial, AnimationChannel, Mesh, Node, Sod
from ..document import Document

IDENTITY: np.ndarray = np.eye(3)
IDENTITY.flags.writeable = False
"""The carried part of a node that carries nothing (compared by identity: ``carried is IDENTITY``)."""


@dataclass
class GltfImport:
    """The result of an import: the model, what was changed or dropped, the images found."""

    sod: Sod
    notes: list[str] = field(default_factory=list)
    """What was changed, dropped or derived, one line each."""
    images: dict[str, bytes] = field(default_factory=dict)
    """Texture name -> the encoded image (PNG, JPEG...) of each base-colour texture found."""
    contract: int | None = None
    """The extras contract version the file carries, or ``None`` for a file of another tool."""


@dataclass(slots=True)
class NodeOut:
    """One SOD node being made, with what its children need."""

    gltf: int | None
    node: Node
    raw_name: str = ""
    """The glTF node's name as the file has it (``node{i}`` where it has none)."""
    mesh_at: int | None = None
    """The glTF node whose mesh this SOD mesh node shows (itself, or a folded child); ``None``
    when it shows none."""
    carried: np.ndarray = field(default_factory=lambda: IDENTITY)
    """The part of the glTF transform not kept in the SOD matrix (scale, shear, mirror), in the
    SOD frame as a 3x3 for row vectors: baked into this node's vertices and children."""
    children: list[int] = field(default_factory=list)
    """Indexes into the output list."""
    order: Any = None
    """The contract's place of the node in the file (:data:`~sodschema.gltf.contract.Key.INDEX`)."""
    gltf_mesh: int | None = None
    """The glTF mesh this node's mesh came from (not for the sibling nodes of a split mesh)."""
    role: Any = None
    """The node's ``sod_type`` word, as the glTF holds it."""
    type_hint: int | None = None
    """The stored node type of the contract (:data:`Key.NODE_TYPE`), where it holds one."""
    mesh_name_hint: str | None = None
    """The mesh name the node stored (:data:`Key.MESH_NAME`, the oldest layout)."""
    split: list[Mesh] = field(default_factory=list)
    """Further meshes of this node's glTF mesh, each a sibling mesh node ``NAME_1`` ..."""


@dataclass
class Material:
    """What one glTF material gives a SOD mesh and its vertex-lighting group."""

    lighting: str
    """The lighting material's name."""
    texture: str = ""
    texture_material: str = "default"
    alpha_mode: str = "OPAQUE"
    double: bool = False
    """``doubleSided``: no culling."""
    bump: str = ""
    gltf: int | None = None
    """The glTF material's index (``None``: the primitive has none)."""
    unlit: bool = False
    colour: np.ndarray | None = None
    """``baseColorFactor`` (RGBA)."""
    roughness: float = 1.0
    extras: dict = field(default_factory=dict)
    emissive: np.ndarray | None = None
    """``emissiveFactor`` times ``KHR_materials_emissive_strength`` (RGB), where not black."""
    texcoord: int = 0
    """The ``TEXCOORD_n`` set the base colour reads (``baseColorTexture.texCoord``)."""
    uv_transform: np.ndarray | None = None
    """``KHR_texture_transform`` of the base colour as a 3x3 matrix for UV columns, or ``None``."""

    @property
    def key(self) -> tuple:
        """What one SOD mesh holds once: texture, texture material, cull type."""
        return (self.texture, self.texture_material, self.double)


@dataclass(slots=True)
class Part:
    """One primitive read: its triangles in the SOD frame and what its material gives."""

    where: str
    positions: np.ndarray
    """float32 ``(n, 3)`` in the SOD frame (the node's carried part applied)."""
    texcoords: np.ndarray | None
    triangles: np.ndarray
    """``(t, 3)`` indexes into ``positions``, clockwise SOD fronts."""
    sod_index: np.ndarray | None
    """The contract's SOD index pair behind each vertex (``_SOD_INDEX``)."""
    material: Material
    key: tuple
    """The mesh this part goes into (:attr:`Material.key`, plus the lighting material where a
    mesh holds one)."""


@dataclass(slots=True)
class ImportState:
    """Everything the stages of one import share (slots: a stage cannot add a field of its own)."""

    doc: Document
    """The glTF document (read first, by :class:`~sodschema.gltf.document.Document`)."""
    asked_version: str | None = None
    """The SOD version the caller asked for, if any."""
    model: str = "model"
    """The model's name (the file's stem, or its folder's name for a ``scene.*``): made part of
    generic names and the prefix of every texture name, so models do not collide."""
    asked_animation: str | None = None
    """The glTF animation asked for by name (or index), where a file has several."""

    # hierarchy
    parent_of: dict[int, int] = field(default_factory=dict)
    children_of: dict[int, list[int]] = field(default_factory=dict)
    tops: list[int] = field(default_factory=list)
    """The scenes' top nodes, each once."""
    walk: list[int] = field(default_factory=list)
    """The glTF nodes imported, parents first (depth-first pre-order)."""
    contract_node: int | None = None
    hints: dict = field(default_factory=dict)
    """The file's extras of the contract (on the root node, or ``asset.extras``)."""
    contract: int | None = None
    """The contract version the file carries, or ``None`` for a file of another tool."""
    source_version: str = ""
    oldest: bool = False
    """Meshes in a list of their own that nodes name (1.0)."""
    polygon_layout: bool = False
    """Faces stored as polygons, one lighting material per mesh (1.0, 1.2)."""
    folded: set[int] = field(default_factory=set)
    """glTF nodes whose mesh their parent took (:func:`~.hierarchy.fold_mesh_child`)."""
    outs: list[NodeOut] = field(default_factory=list)
    """The SOD nodes being made, in walk order (split siblings after their node)."""
    index_of: dict[int, int] = field(default_factory=dict)
    """glTF node -> its index in :attr:`outs`."""

    # transforms
    first_keys: dict[int, dict[str, np.ndarray]] = field(default_factory=dict)
    """glTF node -> TRS path -> its animation's value at the first key (contract files)."""
    affine: dict[int, np.ndarray] = field(default_factory=dict)
    """glTF node -> a 4x3 SOD-frame affine map its mesh's vertices take (a folded child's
    transform, or a moved mesh origin)."""
    matrix16: dict[int, np.ndarray] = field(default_factory=dict)
    """glTF node -> the 16 FLOATs of its transform, where the contract's hint agreed."""
    world: dict[int, np.ndarray] = field(default_factory=dict)
    """glTF node -> its world matrix in the glTF frame (4x4, column vectors), for skins."""

    # meshes (and the materials and textures they name)
    materials: dict[int, Material] = field(default_factory=dict)
    """glTF material -> what it gives (read once, on first use)."""
    used_lighting: dict[str, Material] = field(default_factory=dict)
    """Lighting material name -> the first glTF material that names it, in order of use."""
    listed_lighting: set[str] = field(default_factory=set)
    """The names of the contract's lighting materials."""
    degenerate: dict[str, int] = field(default_factory=dict)
    """glTF mesh (its JSON path) -> the faces dropped from it for repeating a vertex once welded."""
    bumps: dict[int, str] = field(default_factory=dict)
    """id(mesh) -> the bump texture of a file without the contract, added once the mesh is 1.93."""
    image_names: dict[int, str] = field(default_factory=dict)
    """glTF image -> its texture name."""
    bump_images: set[int] = field(default_factory=set)
    """glTF images a material uses as its normal texture."""
    colour_images: set[int] = field(default_factory=set)
    """glTF images a material uses as its base colour."""
    texture_names: set[str] = field(default_factory=set)
    """Texture names given so far (lower case), so two images never share one."""

    # materials
    lighting_materials: list[LightingMaterial] = field(default_factory=list)

    # textures
    images: dict[str, bytes] = field(default_factory=dict)
    """Texture name -> the encoded image."""

    # animation
    gltf_to_name: dict[int, str] = field(default_factory=dict)
    channels: list[AnimationChannel] = field(default_factory=list)
    channel_nodes: dict[int, int] = field(default_factory=dict)
    """id(channel) -> the glTF node it drives (its name follows the node's when names are made unique)."""

    # tables
    sod: Sod | None = None

    # every stage
    notes: list[str] = field(default_factory=list)
