"""Make the example SOD files that sodschema ships: a small shuttle, in versions 1.8 and 1.93.

These models are made here from scratch (no game asset is used). Run from anywhere:

    python examples/make_examples.py            # writes examples/shuttle.sod, shuttle_193.sod

The test suite checks that the committed files are exactly what this script makes.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from sodschema import (
    CullType,
    LightingMaterial,
    LightingModel,
    Mesh,
    Node,
    NodeType,
    Sod,
    Texture,
    VertexLightingGroup,
    identity_matrix,
    save,
)

HERE = Path(__file__).resolve().parent


def box(centre, size, first_vertex=0):
    """Vertices, texcoords and triangles of an axis-aligned box."""
    cx, cy, cz = centre
    sx, sy, sz = (s / 2 for s in size)
    corners = np.array(
        [[cx + dx * sx, cy + dy * sy, cz + dz * sz] for dx in (-1, 1) for dy in (-1, 1) for dz in (-1, 1)],
        dtype="<f4",
    )
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype="<f4")
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = []
    for a, b, c, d in quads:
        for tri, uvs in (((a, b, c), (0, 1, 2)), ((a, c, d), (0, 2, 3))):
            faces.append([[first_vertex + v, t] for v, t in zip(tri, uvs)])
    return corners, uv, np.array(faces, dtype="<u2")


def hull_mesh(version: str) -> Mesh:
    """The shuttle body: a long box with two nacelles."""
    parts = [box((0, 0, 0), (2, 1, 6)), box((-1.8, 0.2, -1), (0.6, 0.6, 4)), box((1.8, 0.2, -1), (0.6, 0.6, 4))]
    vertices, faces = [], []
    for corners, _, tris in parts:
        tris = tris.copy()
        tris[:, :, 0] += sum(len(v) for v in vertices)
        vertices.append(corners)
        faces.append(tris)
    texcoords = parts[0][1]
    group = VertexLightingGroup(lighting_material="shuttle_hull", faces=np.concatenate(faces))
    mesh = Mesh(
        vertices=np.concatenate(vertices),
        texcoords=texcoords,
        vertex_lighting_groups=[group],
        cull_type=CullType.BACKFACE,
        texture="shuttle",
    )
    if version == "1.93":
        mesh.texture_material = "opaque"
        mesh.texture = None
        mesh.mesh_flags = 4
        mesh.textures = [Texture(name="shuttle", flags=0)]
        mesh.assimilation_texture = ""
        mesh.texture_trailer = 0
    return mesh


def at(x, y, z):
    m = identity_matrix()
    m[3] = (x, y, z)
    return m


def shuttle(version: str) -> Sod:
    """A shuttle with hardpoints, damage points, running lights, an engine emitter and 1 LOD."""
    material = LightingMaterial(
        name="shuttle_hull",
        ambient=[0.25, 0.25, 0.3],
        diffuse=[0.7, 0.7, 0.75],
        specular=[0.9, 0.9, 0.9],
        specular_power=12.0,
        lighting_model=LightingModel.PHONG,
        extra=1 if version == "1.93" else None,
    )
    nodes = [
        Node(name="root"),
        Node(name="hardpoints", parent="root"),
        Node(name="hp01", parent="hardpoints", local_transform=at(0, 0.6, 2.5)),
        Node(name="hp02", parent="hardpoints", local_transform=at(0, -0.6, 2.5)),
        Node(name="damage", parent="root"),
        Node(name="engines", parent="damage", local_transform=at(0, 0, -3)),
        Node(node_type=NodeType.EMITTER, name="e_exhaust", parent="engines", emitter="exhaust"),
        Node(name="life", parent="damage"),
        Node(name="lights", parent="root"),
        Node(node_type=NodeType.SPRITE, name="redlight", parent="lights", local_transform=at(-2.1, 0.5, 1)),
        Node(node_type=NodeType.SPRITE, name="greenlight", parent="lights", local_transform=at(2.1, 0.5, 1)),
        Node(name="geometry", parent="root"),
        Node(name="Lod0", parent="geometry"),
        Node(node_type=NodeType.MESH, name="m_hull", parent="Lod0", mesh=hull_mesh(version)),
    ]
    return Sod(version=version, lighting_materials=[material], nodes=nodes)


EXAMPLES = {"shuttle.sod": "1.8", "shuttle_193.sod": "1.93"}


def main(folder: Path = HERE) -> None:
    for name, version in EXAMPLES.items():
        size = save(shuttle(version), folder / name)
        print(f"{folder / name}: {size} bytes, version {version}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
