"""The objects a SOD file parses into: plain dataclasses, one per record of the format.

Their fields are exactly the schema's fields (``sodschema.format.schema`` checks this when it is
built), in the order of the bytes; counts are not fields, since build derives them. A field
that a version or node type does not have is ``None``.

What a record does with its values is read from the schema, not written here: a field left
out takes the default declared beside it in the schema (:data:`DEFAULT` marks those fields
below; a record made on its own takes the reference version's, and a :class:`Sod` fits every
record it holds to its own version when made), and a value assigned to a field, in the
constructor or later, is converted the way the field's type says (a list of numbers becomes
the field's array, a number a FLOAT).

Bulk data are numpy arrays of the format's own little-endian types: ``<f4`` for positions,
texture coordinates, colours, matrices and keys, ``<u2`` for indices. Scalars that are FLOATs
are ``numpy.float32``, so that their exact bits survive. Identifiers are ``str`` whose
characters are the stored bytes (U+0000 to U+00FF).

Equality compares by value and by bits: two arrays are equal when dtype, shape and bytes are
equal, so ``parse(build(x)) == x`` holds with NaNs and negative zeros too.
"""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass
from typing import Any, Union

import numpy as np

from .primitives import DEFAULT, DEFAULTED, same_value
from .tree import TreeNode, node_tree
from .versions import REFERENCE_VERSION

__all__ = [
    "NodeType",
    "LightingModel",
    "CullType",
    "ChannelType",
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
    "identity_matrix",
    "IDENTITY",
    "IDENTITY44",
    "DEFAULT",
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


class _Record:
    """What every record shares, most of it read from the record's schema (``__schema__``,
    set by :class:`~sodschema.format.primitives.Record`): a value assigned to a field becomes the
    format's type the same way in the constructor and afterwards (a list of numbers an array,
    a number a FLOAT); a field left at :data:`DEFAULT` takes the default the schema declares
    beside it; value equality (bitwise for arrays and floats) and a short repr."""

    __schema__: Any = None

    def __setattr__(self, name: str, value: Any) -> None:
        schema = type(self).__schema__
        if schema is not None and value is not DEFAULT:
            rule = schema.coercions.get(name)
            if rule is not None:
                value = rule(value, self)
        defaulted = self.__dict__.get(DEFAULTED)
        if defaulted:
            defaulted.pop(name, None)  # set by the user: no longer the default
        object.__setattr__(self, name, value)

    def __post_init__(self) -> None:
        type(self).__schema__.resolve(self, REFERENCE_VERSION)

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(same_value(self.__dict__[f.name], other.__dict__[f.name]) for f in _fields(self))

    __hash__ = None  # type: ignore[assignment]  # mutable

    def __repr__(self) -> str:
        parts = []
        for f in _fields(self):
            value = self.__dict__[f.name]
            if value is None:
                continue
            parts.append(f"{f.name}={_short(value)}")
        return f"{type(self).__name__}({', '.join(parts)})"


def _fields(record: Any) -> tuple[dataclasses.Field, ...]:
    return dataclasses.fields(record)


def _short(value: Any) -> str:
    if isinstance(value, np.ndarray):
        if value.size <= 6:
            return np.array2string(value, separator=", ").replace("\n", "")
        return f"<{value.dtype.name} array {'x'.join(map(str, value.shape))}>"
    if isinstance(value, np.floating):
        return repr(float(value))
    if isinstance(value, enum.Enum):
        return f"{type(value).__name__}.{value.name}"
    if isinstance(value, list):
        if len(value) <= 2:
            return "[" + ", ".join(_short(v) for v in value) + "]"
        kinds = {type(v).__name__ for v in value}
        return f"[<{len(value)} {'/'.join(sorted(kinds))}>]"
    return repr(value)


@dataclass(eq=False, repr=False, kw_only=True)
class LegacyEntry(_Record):
    """One entry of the table of old files: in 1.0 and 1.2 the texture table (entry *i* is the
    texture of the *i*-th mesh node in a post-order walk, see ``sodschema.format.tables``); in 1.4
    to 1.6 a legacy table of the same bytes whose meaning is unknown."""

    first: str
    second: str = DEFAULT
    data: bytes = DEFAULT


@dataclass(eq=False, repr=False, kw_only=True)
class LightingMaterial(_Record):
    """A named lighting material, referenced by vertex-lighting groups."""

    name: str
    ambient: np.ndarray = DEFAULT
    diffuse: np.ndarray = DEFAULT
    specular: np.ndarray = DEFAULT
    specular_power: np.float32 = DEFAULT
    lighting_model: Union[LightingModel, int] = DEFAULT
    extra: int | None = DEFAULT


@dataclass(eq=False, repr=False, kw_only=True)
class Texture(_Record):
    """One entry of a 1.93 mesh's texture list: the diffuse texture, then a bump map."""

    name: str
    flags: int = DEFAULT


@dataclass(eq=False, repr=False, kw_only=True)
class VertexLightingGroup(_Record):
    """Faces lit with one lighting material.

    ``faces`` has shape ``(n, 3, 2)``: per triangle, per corner, (vertex index, texcoord index).
    """

    lighting_material: str = DEFAULT
    faces: np.ndarray = DEFAULT


@dataclass(eq=False, repr=False, kw_only=True)
class Polygon(_Record):
    """A polygon of the oldest meshes, which store polygons instead of vertex-lighting groups.

    ``corners`` has shape ``(n, 2)``: per corner, in the stored order, (vertex index, texcoord
    index). Real files hold triangles and quads; :func:`sodschema.semantics.scene.polygon_fans` gives the
    triangles (a fan from the first corner, winding kept).
    """

    corners: np.ndarray = DEFAULT


@dataclass(eq=False, repr=False, kw_only=True)
class Mesh(_Record):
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


@dataclass(eq=False, repr=False, kw_only=True)
class Node(_Record):
    """One node of the hierarchy. ``parent`` names the parent node ("" for a root)."""

    node_type: Union[NodeType, int] = DEFAULT
    name: str
    parent: str = DEFAULT
    local_transform: np.ndarray = DEFAULT
    mesh: Mesh | None = None
    emitter: str | None = None
    mesh_name: str | None = DEFAULT


@dataclass(eq=False, repr=False, kw_only=True)
class AnimationChannel(_Record):
    """Keys for one node, spaced evenly over ``period`` seconds.

    ``keys`` has shape ``(n, 4, 3)`` for matrix channels and ``(n,)`` for scale channels.
    """

    node: str
    period: np.float32 = DEFAULT
    channel_type: Union[ChannelType, int] = DEFAULT
    keys: np.ndarray = DEFAULT


@dataclass(eq=False, repr=False, kw_only=True)
class AnimationReference(_Record):
    """A texture (flipbook) animation from the .spr files, applied to a mesh node."""

    reference_type: int = DEFAULT
    node: str
    anim: str
    playback_offset: np.float32 | None = DEFAULT


@dataclass(eq=False, repr=False, kw_only=True)
class Sod(_Record):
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

    def tree(self) -> list[TreeNode]:
        """The node hierarchy: see :func:`sodschema.format.tree.node_tree`."""
        return node_tree(self.nodes)
