"""The objects a SOD file parses into: plain dataclasses, one per record of the format.

Their fields are exactly the schema's fields (``sodschema.format.schema`` checks this when it is
built), in the order of the bytes; counts are not fields, since build derives them. A field
that a version or node type does not have is ``None``.

The classes are defined in :mod:`sodschema.format.schema`, each right before the record of its
layout, so a class never exists without its schema, whatever is imported first; this module
is where users take them from. What a record does with its values is read from the schema: a field left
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

from .records import DEFAULT
from .schema import (
    IDENTITY,
    IDENTITY44,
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
    Polygon,
    Sod,
    Texture,
    VertexLightingGroup,
    identity_matrix,
)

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
