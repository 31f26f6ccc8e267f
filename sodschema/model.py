"""The objects a SOD file parses into: plain dataclasses, one per record of the format.

Their fields are exactly the schema's fields (``sodschema.schema`` checks this when it is
built), in the order of the bytes; counts are not fields, since build derives them. A field
that a version or node type does not have is ``None``.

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
from dataclasses import dataclass, field
from typing import Any, Union

import numpy as np

from .primitives import COLOUR, FACE, INDEX, MATRIX34, SCALAR, VEC2, VEC3, ArraySpec

__all__ = [
    "NodeType",
    "LightingModel",
    "CullType",
    "ChannelType",
    "LegacyEntry",
    "LightingMaterial",
    "Texture",
    "VertexLightingGroup",
    "Mesh",
    "Node",
    "AnimationChannel",
    "AnimationReference",
    "Sod",
    "identity_matrix",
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
    """Lighting models of a lighting material (UINT8). 3 occurs in stock files, meaning unknown."""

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


I = INDEX  # noqa: E741  (shorter names for the coercions below)


def identity_matrix() -> np.ndarray:
    """A MATRIX34 (RIGHT, UP, FRONT, POSITION rows) with no rotation and no offset."""
    return np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 0]], dtype="<f4")


def _f32(value: Any) -> Any:
    if value is None or isinstance(value, np.float32):
        return value
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return np.float32(value)
    return value  # checked, with its field path, when built


class _Record:
    """Value equality (bitwise for arrays and floats) and a short repr for every record."""

    _COERCE: dict[str, ArraySpec] = {}
    _FLOATS: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name, spec in self._COERCE.items():
            value = getattr(self, name)
            coerced = spec.coerce(value, count=1 if spec in (COLOUR, MATRIX34) else None)
            if coerced is not value:
                object.__setattr__(self, name, coerced)
        for name in self._FLOATS:
            object.__setattr__(self, name, _f32(getattr(self, name)))

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(_same(self.__dict__[f.name], other.__dict__[f.name]) for f in _fields(self))

    __hash__ = None  # type: ignore[assignment]  # mutable

    def __repr__(self) -> str:
        parts = []
        for f in _fields(self):
            value = self.__dict__[f.name]
            if value is None and f.default is None:
                continue
            parts.append(f"{f.name}={_short(value)}")
        return f"{type(self).__name__}({', '.join(parts)})"


def _fields(record: Any) -> tuple[dataclasses.Field, ...]:
    return dataclasses.fields(record)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray)
            and isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and a.tobytes() == b.tobytes()
        )
    if isinstance(a, np.floating) or isinstance(b, np.floating):
        if isinstance(a, np.floating) and isinstance(b, np.floating):
            return a.dtype == b.dtype and a.tobytes() == b.tobytes()
        return bool(a == b)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return bool(a == b)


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
    """One entry of the legacy table of 1.4 to 1.6 files (meaning unknown)."""

    first: str
    second: str = ""
    data: bytes = b"\0" * 7


@dataclass(eq=False, repr=False, kw_only=True)
class LightingMaterial(_Record):
    """A named lighting material, referenced by vertex-lighting groups."""

    name: str
    ambient: np.ndarray = field(default_factory=lambda: np.zeros(3, "<f4"))
    diffuse: np.ndarray = field(default_factory=lambda: np.ones(3, "<f4"))
    specular: np.ndarray = field(default_factory=lambda: np.zeros(3, "<f4"))
    specular_power: np.float32 = np.float32(0.0)
    lighting_model: Union[LightingModel, int] = LightingModel.LAMBERT
    extra: int | None = None

    _COERCE = {"ambient": COLOUR, "diffuse": COLOUR, "specular": COLOUR}
    _FLOATS = ("specular_power",)


@dataclass(eq=False, repr=False, kw_only=True)
class Texture(_Record):
    """One entry of a 1.93 mesh's texture list: the diffuse texture, then a bump map."""

    name: str
    flags: int = 0


@dataclass(eq=False, repr=False, kw_only=True)
class VertexLightingGroup(_Record):
    """Faces lit with one lighting material.

    ``faces`` has shape ``(n, 3, 2)``: per triangle, per corner, (vertex index, texcoord index).
    """

    lighting_material: str = ""
    faces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3, 2), "<u2"))

    _COERCE = {"faces": FACE}


@dataclass(eq=False, repr=False, kw_only=True)
class Mesh(_Record):
    """The payload of a mesh node. Defaults make a 1.8 mesh."""

    texture_material: str | None = "default"
    texture: str | None = ""
    mesh_flags: int | None = None
    textures: list[Texture] | None = None
    assimilation_texture: str | None = None
    texture_trailer: int | None = None
    vertices: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), "<f4"))
    texcoords: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), "<f4"))
    vertex_lighting_groups: list[VertexLightingGroup] = field(default_factory=list)
    cull_type: Union[CullType, int] = CullType.NONE
    end_indices: np.ndarray = field(default_factory=lambda: np.zeros(0, "<u2"))

    _COERCE = {"vertices": VEC3, "texcoords": VEC2, "end_indices": I}


@dataclass(eq=False, repr=False, kw_only=True)
class Node(_Record):
    """One node of the hierarchy. ``parent`` names the parent node ("" for a root)."""

    node_type: Union[NodeType, int] = NodeType.NULL
    name: str
    parent: str = ""
    local_transform: np.ndarray = field(default_factory=identity_matrix)
    mesh: Mesh | None = None
    emitter: str | None = None

    _COERCE = {"local_transform": MATRIX34}


@dataclass(eq=False, repr=False, kw_only=True)
class AnimationChannel(_Record):
    """Keys for one node, spaced evenly over ``period`` seconds.

    ``keys`` has shape ``(n, 4, 3)`` for matrix channels and ``(n,)`` for scale channels.
    """

    node: str
    period: np.float32 = np.float32(0.0)
    channel_type: Union[ChannelType, int] = ChannelType.MATRIX
    keys: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 3), "<f4"))

    _FLOATS = ("period",)

    def __post_init__(self) -> None:
        super().__post_init__()
        spec = SCALAR if self.channel_type == ChannelType.SCALE else MATRIX34
        self.keys = spec.coerce(self.keys)


@dataclass(eq=False, repr=False, kw_only=True)
class AnimationReference(_Record):
    """A texture (flipbook) animation from the .spr files, applied to a mesh node."""

    reference_type: int = 4
    node: str
    anim: str
    playback_offset: np.float32 | None = np.float32(0.0)

    _FLOATS = ("playback_offset",)


@dataclass(eq=False, repr=False, kw_only=True)
class Sod(_Record):
    """A whole SOD file. Defaults make an empty version 1.8 file.

    ``nodes`` is the flat node list in file order (the order build writes); ``tree()`` gives
    the hierarchy.
    """

    magic: str = "Storm3D_SW"
    version: str = "1.8"
    legacy_table: list[LegacyEntry] | None = None
    lighting_materials: list[LightingMaterial] = field(default_factory=list)
    nodes: list[Node] = field(default_factory=list)
    animation_channels: list[AnimationChannel] = field(default_factory=list)
    animation_references: list[AnimationReference] | None = field(default_factory=list)
    trailing: bytes | None = None
    """Bytes after the last section: ``None`` unless parsed with ``trailing="keep"``."""

    def tree(self):
        """The node hierarchy: see :func:`sodschema.tree.node_tree`."""
        from .tree import node_tree

        return node_tree(self.nodes)
