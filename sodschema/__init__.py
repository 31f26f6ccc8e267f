"""sodschema: the Storm3D Object Definition (SOD) format of Star Trek: Armada I and II.

One construct schema (:mod:`sodschema.schema`) describes the whole layout; parse, build and
size are derived from it::

    import sodschema
    sod = sodschema.load("ship.sod")
    sod.nodes[0].name
    sodschema.save(sod, "copy.sod")      # byte for byte the same file
"""

from __future__ import annotations

from .codec import build, load, parse, save, sizeof
from .errors import SodBuildError, SodError, SodParseError, UnsupportedVersionError
from .model import (
    AnimationChannel,
    AnimationReference,
    ChannelType,
    CullType,
    LegacyEntry,
    LightingMaterial,
    LightingModel,
    Mesh,
    Node,
    NodeType,
    Sod,
    Texture,
    Polygon,
    VertexLightingGroup,
    identity_matrix,
)
from .tree import TreeNode, node_tree
from .versions import SUPPORTED, VERSIONS, Version

__version__ = "0.1.0"

__all__ = [
    "parse",
    "build",
    "sizeof",
    "load",
    "save",
    "SodError",
    "SodParseError",
    "SodBuildError",
    "UnsupportedVersionError",
    "Sod",
    "LegacyEntry",
    "LightingMaterial",
    "LightingModel",
    "Node",
    "NodeType",
    "Mesh",
    "CullType",
    "Texture",
    "Polygon",
    "VertexLightingGroup",
    "AnimationChannel",
    "ChannelType",
    "AnimationReference",
    "identity_matrix",
    "TreeNode",
    "node_tree",
    "Version",
    "VERSIONS",
    "SUPPORTED",
]
