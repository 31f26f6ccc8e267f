"""The SOD layout, written once, top-down in the order of the bytes.

Version 1.8 is the reference. Every other version goes through the same structs: a field
that only some versions have is a ``Guard`` on a version set (``since("1.9")``), next to the
field it concerns. Counts are ``Rebuild`` fields derived from what they count, so a user
never sets one. Every field carries its one-line description (``* "..."``): the format
documentation is generated from these.

The reference for every field is ``sod-format.md`` (sections in brackets below).

Each record's dataclass (what users hold, :mod:`sodschema.format.model` gives them) is made
right before the :class:`~sodschema.format.records.Record` of its layout, here, so a class
never exists without its schema, whatever a program imports first.

The parts read like the file; :data:`IDENTIFIER`, for instance, is every name in it:

>>> IDENTIFIER.build("hull"), IDENTIFIER.parse(b"\\x00\\x00")
(b'\\x04\\x00hull', '')
>>> TEXTURE.parse(IDENTIFIER.build("hull") + bytes(4))           # a record parses to its dataclass
Texture(name='hull', flags=0)
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Union

import numpy as np
from construct import Bytes, GreedyBytes, Int8ul, Int16ul, Int32ul, Struct, Switch, this

from .hints import Hinted
from .blocks import (
    COLOUR,
    CORNER,
    FACE,
    INDEX,
    MATRIX34,
    MATRIX44,
    SCALAR,
    VEC2,
    VEC3,
    BulkArray,
    ByVersion,
    Float32,
    Guard,
    Identifier,
    IntEnumField,
    Items,
    Count,
    Magic,
    OptIn,
    StoredAs,
    Unknown,
    VersionField,
)
from .records import DEFAULT, Model, Record
from .tree import TreeNode, node_tree
from .versions import MAGICS, REFERENCE_VERSION, only, since, until, version_named

__all__ = [
    "MAX_COUNT",
    "NodeType",
    "LightingModel",
    "CullType",
    "ChannelType",
    "identity_matrix",
    "IDENTITY",
    "IDENTITY44",
    "LegacyEntry",
    "LightingMaterial",
    "Texture",
    "VertexLightingGroup",
    "Polygon",
    "Mesh",
    "Node",
    "AnimationChannel",
    "AnimationReference",
    "Sod",
    "IDENTIFIER",
    "LEGACY_ENTRY",
    "LIGHTING_MATERIAL",
    "LIGHTING_MODEL",
    "TEXTURE",
    "VERTEX_LIGHTING_GROUP",
    "POLYGON",
    "MESH",
    "NODE",
    "ANIMATION_CHANNEL",
    "ANIMATION_REFERENCE",
    "SOD",
    "TEXTURE_MATERIALS",
    "TEXTURE_LISTS",
    "NAME_CHARACTERS",
]

class NodeType(enum.IntEnum):
    """Node types (UINT16). Values outside this list are kept as plain ints."""

    NULL = 0
    """Glue or locator: hardpoints, damage points, LOD groups; no payload."""
    MESH = 1
    """A polygon mesh."""
    SPRITE = 3
    """A sprite: the node name selects a sprite definition in the .spr files."""
    LOD_CONTROL = 11
    """LOD control: each child is one level of detail (seen in no real file)."""
    EMITTER = 12
    """A particle emitter, named by an @emitter of the .spr files."""


class LightingModel(enum.IntEnum):
    """Lighting models of a lighting material (UINT8). Old files store them shifted: see the
    schema's ``lighting_model`` and ``sodschema.semantics.scene.lighting_model``."""

    CONSTANT = 0
    LAMBERT = 1
    PHONG = 2


class CullType(enum.IntEnum):
    """Face culling of a mesh (UINT8)."""

    NONE = 0
    """Both sides drawn."""
    BACKFACE = 1
    """Back faces hidden."""


class ChannelType(enum.IntEnum):
    """Animation channel types (UINT16): what one key holds."""

    MATRIX = 0
    """A MATRIX34 local transform per key."""
    SCALE = 5
    """A FLOAT uniform scale factor per key (Armada II)."""


def identity_matrix() -> np.ndarray:
    """A MATRIX34 (RIGHT, UP, FRONT, POSITION rows) with no rotation and no offset."""
    return np.array(IDENTITY, dtype="<f4")


IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
"""The rows of a MATRIX34 with no rotation and no offset (the default transform)."""

IDENTITY44 = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))
"""The 4x4 identity: the default transform of the oldest files, which store 16 FLOATs."""


NAME_CHARACTERS = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_"
"""The characters of names in stock files (9.2: printable, ``[A-Za-z0-9_]+`` in the game's own)."""

IDENTIFIER = Hinted(Identifier(), text=NAME_CHARACTERS)
"""UINT16 length + that many bytes, no NUL; ``00 00`` is the null identifier (1.2)."""

TEXTURE_MATERIALS: dict[str, str] = {
    "default": "opaque",
    "additive": "additive",
    "translucent": "blended",
    "alphathreshold": "cutout",
    "alpha": "blended",
    "wireframe": "opaque",
    "wormhole": "blended",
    "opaque": "opaque",
}
"""The texture-material names the executable knows (6.6), each with how it is drawn:
``opaque``, ``blended`` (alpha blending), ``additive`` (added to what lies behind: a glow) or
``cutout`` (alpha-tested, hard edges)."""

TEXTURE_LISTS: dict[str, str] = {"texture": "textures"}
"""A mesh's single-texture field and the texture list that replaces it in 1.93 (6.3): the
list's first entry is the diffuse texture, as the single texture is."""


def colour(default: tuple[float, float, float]) -> Hinted:
    """A COLOUR, plausibly in 0.0 to 1.0."""
    return Hinted(BulkArray(COLOUR), floats=(0.0, 1.0), default=default)


def magic_of(version: str) -> str:
    """The magic real files of ``version`` carry (the version table's), else the newer one."""
    try:
        magic = version_named(version).magic
    except KeyError:
        magic = None
    return (magic or MAGICS[0]).decode("latin-1")


def count(of: str, type=Int16ul) -> Count:
    """A count field rebuilt from the length of the field it counts."""
    return Count(type, of)


MAX_COUNT = count("items").largest
"""The most items a count of the format holds: its UINT16 gives 65,535 nodes, vertices,
faces, materials at most."""


OLD_LIGHTING_MODEL = StoredAs(until("1.4"), 1, "probable (14.4): the same materials in older files have a "
                              "byte one higher, the Default material 2 where newer files have 1")
"""The lighting-model byte of 1.4 and older is the model plus one (1 constant, 2 lambert, 3 phong)."""


def transform_default(version: str) -> tuple:
    """The identity transform in the shape ``version`` stores."""
    return IDENTITY44 if version in OLDEST.names else IDENTITY


OLDEST = only("1.0")
"""The oldest layout (14.2): meshes in a list of their own that nodes name, 16-FLOAT transforms."""


LIGHTING_MODEL = IntEnumField(Int8ul, LightingModel, stored=(OLD_LIGHTING_MODEL,))
"""The lighting-model byte: its meaning per version is the field's own (``meaning``, ``stored_value``)."""


def stored_lambert(version: str) -> LightingModel | int:
    """What a lighting material's lighting-model byte holds for lambert in ``version`` (the
    default model), as the parsed field holds it."""
    return LIGHTING_MODEL.stored_value(LightingModel.LAMBERT, version)


@dataclass(eq=False, repr=False, kw_only=True)
class LegacyEntry(Model):
    """One entry of the table of old files: in 1.0 and 1.2 the texture table (entry *i* is the
    texture of the *i*-th mesh node in a post-order walk, see ``sodschema.format.meshtables``); in 1.4
    to 1.6 a legacy table of the same bytes whose meaning is unknown."""

    first: str
    second: str = DEFAULT
    data: bytes = DEFAULT


# [3.1, 14.1] The table of old files: the texture table of the oldest, a legacy table later
LEGACY_ENTRY = Record(LegacyEntry, Struct(
    "first" / IDENTIFIER * "a name: the texture of its mesh where the table is the texture table; else meaning unknown",
    "second" / Hinted(IDENTIFIER, default="") * "a second name, often null or equal to the first; meaning unknown",
    "data" / Hinted(Bytes(7), default=bytes(7)) * "7 bytes kept as they are: probably a FLOAT then 3 UINT8 (unverified); meaning unknown",
))

@dataclass(eq=False, repr=False, kw_only=True)
class LightingMaterial(Model):
    """A named lighting material, referenced by vertex-lighting groups."""

    name: str
    ambient: np.ndarray = DEFAULT
    diffuse: np.ndarray = DEFAULT
    specular: np.ndarray = DEFAULT
    specular_power: np.float32 = DEFAULT
    lighting_model: Union[LightingModel, int] = DEFAULT
    extra: int | None = DEFAULT


# [4] Lighting materials
LIGHTING_MATERIAL = Record(LightingMaterial, Struct(
    "name" / Hinted(IDENTIFIER, unique=True, min_length=1) * "material name, referenced by vertex-lighting groups (shared across files by name)",
    "ambient" / colour(default=(0.0, 0.0, 0.0)) * "ambient colour, r g b",
    "diffuse" / colour(default=(1.0, 1.0, 1.0)) * "diffuse colour, r g b",
    "specular" / colour(default=(0.0, 0.0, 0.0)) * "specular colour, r g b (used by phong only)",
    "specular_power" / Hinted(Float32(), floats=(0.0, 128.0), default=0.0) * "phong exponent (shininess)",
    "lighting_model" / Hinted(LIGHTING_MODEL, default=stored_lambert, code="E502") * "lighting model",
    "extra" / Guard(since("1.9"), Hinted(Int8ul, values=(0, 1), default=0), "before 1.9")
    * "unknown flag of Armada II (possibly self-illumination)",
))

@dataclass(eq=False, repr=False, kw_only=True)
class Texture(Model):
    """One entry of a 1.93 mesh's texture list: the diffuse texture, then a bump map."""

    name: str
    flags: int = DEFAULT


# [6.3] 1.93 texture list entry
TEXTURE = Record(Texture, Struct(
    "name" / Hinted(IDENTIFIER, texture=True) * "texture base name, no path and no extension; null means untextured (as the only entry)",
    "flags" / Hinted(Int32ul, values=(0, 0x200), default=0) * "texture flags: 0 for the diffuse texture, 0x200 for a height-map bump texture",
))

@dataclass(eq=False, repr=False, kw_only=True)
class VertexLightingGroup(Model):
    """Faces lit with one lighting material.

    ``faces`` has shape ``(n, 3, 2)``: per triangle, per corner, (vertex index, texcoord index).
    """

    lighting_material: str = DEFAULT
    faces: np.ndarray = DEFAULT


# [6.2] Vertex-lighting group; the face count comes before the name
VERTEX_LIGHTING_GROUP = Record(VertexLightingGroup, Struct(
    "face_count" / count("faces") * "number of triangles",
    "lighting_material" / Hinted(IDENTIFIER, refers_to="lighting_materials.name", optional=True, default="", code="L301")
    * "lighting material of these faces; null means default",
    "faces" / Hinted(BulkArray(FACE, this.face_count), size="faces", indexes=("vertices", "texcoords"), default=(),
             code=("M201", "M202"))
    * "triangles: per corner a vertex index then a texcoord index (independent index spaces)",
))

@dataclass(eq=False, repr=False, kw_only=True)
class Polygon(Model):
    """A polygon of the oldest meshes, which store polygons instead of vertex-lighting groups.

    ``corners`` has shape ``(n, 2)``: per corner, in the stored order, (vertex index, texcoord
    index). Real files hold triangles and quads; :func:`sodschema.semantics.scene.polygon_fans` gives the
    triangles (a fan from the first corner, winding kept).
    """

    corners: np.ndarray = DEFAULT


# [14.1] A polygon of the oldest meshes
POLYGON = Record(Polygon, Struct(
    "corner_count" / count("corners") * "number of corners (3 or 4 in real files)",
    "corners" / Hinted(BulkArray(CORNER, this.corner_count), items=(3, 4), indexes=("vertices", "texcoords"),
                       default=((0, 0), (1, 1), (2, 2)), code=("M201", "M202"))
    * "corners in order, per corner a vertex index then a texcoord index; probably drawn as a fan from the first corner",
))

@dataclass(eq=False, repr=False, kw_only=True)
class Mesh(Model):
    """The payload of a mesh node (or, in the oldest files, a record of the mesh list that
    nodes name). Defaults make a 1.8 mesh."""

    name: str | None = DEFAULT
    texture_material: str | None = DEFAULT
    texture: str | None = DEFAULT
    lighting_material: str | None = DEFAULT
    mesh_flags: int | None = DEFAULT
    textures: list[Texture] | None = DEFAULT
    assimilation_texture: str | None = DEFAULT
    texture_trailer: int | None = DEFAULT
    vertices: np.ndarray = DEFAULT
    texcoords: np.ndarray = DEFAULT
    polygons: list[Polygon] | None = DEFAULT
    vertex_lighting_groups: list[VertexLightingGroup] | None = DEFAULT
    cull_type: Union[CullType, int, None] = DEFAULT
    end_indices: np.ndarray | None = DEFAULT


# [6.1, 6.3, 6.5, 14.1, 14.2] The mesh; the part before the counts and the faces vary
MESH = Record(Mesh, Struct(
    "name" / Guard(OLDEST, Hinted(IDENTIFIER, unique=True, min_length=1), "where meshes belong to their nodes")
    * "mesh name, by which nodes show the mesh",
    "texture_material" / Guard(since("1.7"), Hinted(IDENTIFIER, values=tuple(TEXTURE_MATERIALS), optional=True, default="default", code="E504"), "before 1.7")
    * "rasteriser and blend mode by name (default, additive, alpha, opaque ...)",
    "texture" / Guard(until("1.92"), Hinted(IDENTIFIER, default="", texture=True), "in 1.93, which has a texture list")
    * "texture base name, no path or extension; null means untextured",
    "lighting_material" / Guard(only("1.2"), Hinted(IDENTIFIER, refers_to="lighting_materials.name", optional=True,
                                                      default="", code="L301"),
                                "where vertex-lighting groups name them, or none exist")
    * "lighting material of the whole mesh",
    "mesh_flags" / Guard(since("1.93"), Hinted(Int32ul, values=(0, 2, 4, 6), default=0), "before 1.93")
    * "mesh flags: 2 bump map present, 4 diffuse alpha is self-illumination",
    "texture_count" / Guard(since("1.93"), count("textures", Int32ul), "before 1.93")
    * "number of textures: 1, or 2 with a bump map",
    "textures" / Guard(since("1.93"), Hinted(Items(this.texture_count, TEXTURE), items=(1, 2), code="M209",
                                             default=((("name", ""),),)), "before 1.93")
    * "diffuse texture, then the bump map if any; an untextured mesh has one entry with a null name",
    "assimilation_texture" / Guard(since("1.92"), Hinted(IDENTIFIER, default="", texture=True), "before 1.92")
    * "texture used once the unit is assimilated, usually null",
    "texture_trailer" / Guard(since("1.91"), Hinted(Int16ul, values=(0,), default=0), "before 1.91")
    * "unknown UINT16, 0 in every file seen",
    "vertex_count" / count("vertices") * "number of vertex positions",
    "polygon_count" / Guard(until("1.2"), count("polygons"), "where faces are vertex-lighting groups")
    * "number of polygons",
    "texcoord_count" / count("texcoords") * "number of texture coordinates",
    "group_count" / Guard(since("1.4"), count("vertex_lighting_groups"), "where faces are polygons")
    * "number of vertex-lighting groups",
    "vertices" / Hinted(BulkArray(VEC3, this.vertex_count), size="vertices", default=()) * "vertex positions x y z",
    "texcoords" / Hinted(BulkArray(VEC2, this.texcoord_count), size="vertices", default=()) * "texture coordinates u v",
    "polygons" / Guard(until("1.2"), Hinted(Items(this.polygon_count, POLYGON), size="faces", default=()),
                       "where faces are vertex-lighting groups")
    * "polygons of 3 or more corners, all lit with the mesh's lighting material",
    "vertex_lighting_groups" / Guard(since("1.4"), Hinted(Items(this.group_count, VERTEX_LIGHTING_GROUP), size="groups",
                                                          default=()), "where faces are polygons")
    * "faces grouped by lighting material",
    "cull_type" / Guard(since("1.4"), Hinted(IntEnumField(Int8ul, CullType), default=CullType.NONE, code="E503"),
                        "where faces are polygons")
    * "face culling",
    "end_count" / Guard(since("1.4"), count("end_indices"), "where faces are polygons")
    * "number of end indices (the spec's 'unused, must be 0' field; not 0 in some real files)",
    "end_indices" / Guard(since("1.4"), Hinted(BulkArray(INDEX, this.end_count), indexes=("vertices",), default=(),
                                               code="M203"), "where faces are polygons")
    * "vertex indices of unknown purpose",
))

@dataclass(eq=False, repr=False, kw_only=True)
class Node(Model):
    """One node of the hierarchy. ``parent`` names the parent node ("" for a root)."""

    node_type: Union[NodeType, int] = DEFAULT
    name: str
    parent: str = DEFAULT
    local_transform: np.ndarray = DEFAULT
    mesh: Mesh | None = None
    emitter: str | None = None
    mesh_name: str | None = DEFAULT


# [5] Nodes: a flat list, each naming its parent
NODE = Record(Node, Struct(
    "node_type" / Hinted(IntEnumField(Int16ul, NodeType), default=NodeType.NULL, code="E501") * "node type; comes before the name",
    "name" / Hinted(IDENTIFIER, unique=True, min_length=1) * "node name; not unique (sprites share names)",
    "parent" / Hinted(IDENTIFIER, refers_to="nodes.name", root=True, default="", code="H101") * "name of the parent node; null for the root",
    "local_transform" / Hinted(ByVersion(Hinted(BulkArray(MATRIX34), rotation=True),
                                         (OLDEST, Hinted(BulkArray(MATRIX44), rotation=True))), default=transform_default)
    * "transform relative to the parent: right, up, front, position (where it is 16 FLOATs, a 4x4 matrix whose element order is unknown)",
    "mesh" / Guard(since("1.2"), Guard(this.node_type == int(NodeType.MESH), MESH, "in nodes that are not meshes"),
                   "where meshes are listed apart")
    * "the mesh, for mesh nodes",
    "emitter" / Guard(this.node_type == int(NodeType.EMITTER), Hinted(IDENTIFIER, min_length=1),
                      "in nodes that are not emitters")
    * "@emitter name from the .spr files, for emitter nodes",
    "mesh_name" / Guard(OLDEST, Hinted(IDENTIFIER, refers_to="meshes.name", optional=True, default="", code="H107"),
                        "where meshes belong to their nodes")
    * "name of the mesh record this node shows, whatever its node type (whose meaning is unknown here)",
))

@dataclass(eq=False, repr=False, kw_only=True)
class AnimationChannel(Model):
    """Keys for one node, spaced evenly over ``period`` seconds.

    ``keys`` has shape ``(n, 4, 3)`` for matrix channels and ``(n,)`` for scale channels.
    """

    node: str
    period: np.float32 = DEFAULT
    channel_type: Union[ChannelType, int] = DEFAULT
    keys: np.ndarray = DEFAULT


# [7] Animation channels
ANIMATION_CHANNEL = Record(AnimationChannel, Struct(
    "node" / Hinted(IDENTIFIER, refers_to="nodes.name", code="A601") * "name of the animated node",
    "key_count" / count("keys") * "number of keys",
    "period" / Hinted(Float32(), floats=(0.0, 60.0), default=0.0) * "seconds for one loop; keys are spaced evenly over it",
    "channel_type" / Hinted(IntEnumField(Int16ul, ChannelType), default=ChannelType.MATRIX) * "what one key holds",
    "keys" / Hinted(Switch(
        this.channel_type,
        {
            int(ChannelType.MATRIX): Hinted(BulkArray(MATRIX34, this.key_count), rotation=True),
            int(ChannelType.SCALE): BulkArray(SCALAR, this.key_count),
        },
        default=Unknown("unknown animation channel type: the size of its keys is not known",
                        value=this.channel_type, named="animation channel type",
                        allowed=" or ".join(f"{int(t)} ({t.name})" for t in ChannelType)
                        + "; the size of other types' keys is not known"),
    ), default=()) * "the keys: a MATRIX34 local transform each, or a FLOAT scale each",
))

@dataclass(eq=False, repr=False, kw_only=True)
class AnimationReference(Model):
    """A texture (flipbook) animation from the .spr files, applied to a mesh node."""

    reference_type: int = DEFAULT
    node: str
    anim: str
    playback_offset: np.float32 | None = DEFAULT


# [8] Animation references
ANIMATION_REFERENCE = Record(AnimationReference, Struct(
    "reference_type" / Hinted(Int8ul, values=(4,), default=4, code="E505") * "reference type; 4 in every file seen",
    "node" / Hinted(IDENTIFIER, refers_to="nodes.name", code="A602") * "mesh node the animation is applied to",
    "anim" / Hinted(IDENTIFIER, min_length=1) * "animation name from the .spr files",
    "playback_offset" / Guard(since("1.8"), Hinted(Float32(), floats=(0.0, 10.0), default=0.0), "before 1.8")
    * "playback time offset in seconds",
))

@dataclass(eq=False, repr=False, kw_only=True)
class Sod(Model):
    """A whole SOD file. Defaults make an empty version 1.8 file.

    ``nodes`` is the flat node list in file order (the order build writes); ``tree()`` gives
    the hierarchy.
    """

    magic: str = DEFAULT
    version: str = DEFAULT
    legacy_table: list[LegacyEntry] | None = DEFAULT
    lighting_materials: list[LightingMaterial] = DEFAULT
    meshes: list[Mesh] | None = DEFAULT
    nodes: list[Node] = DEFAULT
    animation_channels: list[AnimationChannel] | None = DEFAULT
    animation_references: list[AnimationReference] | None = DEFAULT
    trailing: bytes | None = None
    """Bytes after the last section: ``None`` unless parsed with ``trailing="keep"``."""

    def __post_init__(self) -> None:
        # the version first: every other default may depend on it
        schema = type(self).__schema__
        if self.version is DEFAULT:
            schema.resolve(self, REFERENCE_VERSION)  # the version's own default
        schema.fit(self, self.version if isinstance(self.version, str) else REFERENCE_VERSION)

    def tree(self) -> list[TreeNode[Node]]:
        """The node hierarchy: see :func:`sodschema.format.tree.node_tree`."""
        return node_tree(self.nodes)


# [2, 3] The whole file
SOD = Record(Sod, Struct(
    "magic" / Hinted(Magic(MAGICS), default=magic_of) * "Storm3D_SW, or StarTrekDB in old files; no length, no NUL",
    "version" / Hinted(VersionField(), default=REFERENCE_VERSION) * "format version: a FLOAT, looked up by its exact bits",
    "legacy_count" / Guard(until("1.6"), count("legacy_table"), "after 1.6")
    * "number of entries of the table",
    "legacy_table" / Guard(until("1.6"), Hinted(Items(this.legacy_count, LEGACY_ENTRY), default=()), "after 1.6")
    * "the texture table where faces are polygons (one entry per mesh node, post-order), else a legacy table of unknown purpose",
    "lighting_material_count" / count("lighting_materials") * "number of lighting materials",
    "lighting_materials" / Hinted(Items(this.lighting_material_count, LIGHTING_MATERIAL), default=())
    * "lighting materials (where faces are polygons: one per mesh node, post-order, maybe one more)",
    "mesh_count" / Guard(OLDEST, count("meshes"), "where meshes belong to their nodes") * "number of mesh records",
    "meshes" / Guard(OLDEST, Hinted(Items(this.mesh_count, MESH), default=()), "where meshes belong to their nodes")
    * "meshes, each named by the nodes that show it",
    "node_count" / count("nodes") * "number of nodes",
    "nodes" / Hinted(Items(this.node_count, NODE), size="nodes", items=(1, MAX_COUNT), default=())
    * "nodes, parents before children in a depth-first walk from the root",
    "animation_channel_count" / Guard(since("1.4"), count("animation_channels"), "before 1.4")
    * "number of animation channels",
    "animation_channels" / Guard(since("1.4"), Hinted(Items(this.animation_channel_count, ANIMATION_CHANNEL), default=()),
                                 "before 1.4")
    * "transform animation channels (files of versions without them end before)",
    "animation_reference_count" / Guard(since("1.6"), count("animation_references"), "before 1.6")
    * "number of animation references",
    "animation_references" / Guard(since("1.6"), Hinted(Items(this.animation_reference_count, ANIMATION_REFERENCE), default=()), "before 1.6")
    * "texture animation references (files of versions without them end before)",
    "trailing" / Guard(OptIn("trailing", "keep", "trailing"), GreedyBytes, 'unless parsed with trailing="keep"')
    * "bytes after the last section, in no real file: an error unless the caller keeps them",
))
"""The whole SOD file."""
