"""Made-up models of the oldest versions (reference 14), for the glTF and preview tests: what
the 7 real files of 1.0 and 1.2 do not show (they hold triangles only, and no 1.0 mesh is
shared, unnamed or missing)."""

from __future__ import annotations

import numpy as np

from sodschema.format.model import LegacyEntry, LightingMaterial, LightingModel, Mesh, Node, NodeType, Polygon, Sod

BOX = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], "<f4")
"""The corners of a cube."""

BOX_QUADS = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (2, 3, 7, 6), (1, 2, 6, 5), (0, 4, 7, 3)]
"""Its faces, clockwise seen from outside (the SOD front, reference 9.5)."""

UV = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]], "<f4")


def _polygon(vertices: tuple, texcoords: tuple | None = None) -> Polygon:
    t = texcoords if texcoords is not None else tuple(k % 4 for k in range(len(vertices)))
    return Polygon(corners=np.array(list(zip(vertices, t)), "<u2").reshape(-1, 2))


def box_mesh(*, name: str | None = None, texture: str = "hull", lighting: str | None = "hull_mat",
             offset: float = 0.0, extra: bool = True) -> Mesh:
    """A cube of quads; with ``extra`` also a triangle, a pentagon and a polygon of two corners
    (which no triangle holds), on vertices of their own."""
    vertices = BOX + np.float32(offset)
    polygons = [_polygon(q) for q in BOX_QUADS]
    if extra:
        more = np.array([[3, 0, 0], [4, 0, 0], [3, 1, 0], [5, 0, 0], [6, 0, 0], [6, 1, 0], [5.5, 2, 0], [5, 1, 0],
                         [9, 9, 9]], "<f4")
        vertices = np.concatenate([vertices, more])
        polygons += [_polygon((8, 9, 10)), _polygon((11, 12, 13, 14, 15), (0, 1, 2, 4, 3)), _polygon((16, 0), (4, 4))]
    mesh = Mesh(texture=texture, vertices=vertices, texcoords=UV, polygons=polygons)
    if name is not None:
        mesh.name = name
    if lighting is not None:
        mesh.lighting_material = lighting
    return mesh


def polygon_model() -> Sod:
    """A 1.2 file: two mesh nodes (the child comes first in post-order) with tables that go with
    them, a trailing ``Default`` material, bytes one higher than the model (14.4)."""
    root = Node(node_type=NodeType.MESH, name="hull", local_transform=np.eye(4, 3, dtype="<f4"),
                mesh=box_mesh())
    child_matrix = np.eye(4, 3, dtype="<f4")
    child_matrix[3] = (0.0, 3.0, 0.5)
    child = Node(node_type=NodeType.MESH, name="tower", parent="hull", local_transform=child_matrix,
                 mesh=box_mesh(texture="tower", lighting="glow_white", offset=0.25, extra=False))
    materials = [
        LightingMaterial(name="glow_white", diffuse=(1.0, 1.0, 1.0), lighting_model=1),  # constant
        LightingMaterial(name="hull_mat", diffuse=(0.5, 0.6, 0.7), specular=(1.0, 1.0, 1.0),
                         specular_power=np.float32(12.0), lighting_model=3),  # phong
        LightingMaterial(name="Default", diffuse=(1.0, 1.0, 1.0), specular=(0.0, 1.0, 0.0),
                         specular_power=np.float32(2.0), lighting_model=2),  # lambert
    ]
    table = [LegacyEntry(first="tower", second="tower", data=bytes.fromhex("0000803f020201")),
             LegacyEntry(first="hull", second="hull", data=bytes.fromhex("00000000020102"))]
    sod = Sod(version="1.2", legacy_table=table, lighting_materials=materials, nodes=[root, child])
    assert sod.lighting_materials[1].lighting_model == LightingModel.PHONG + 1
    return sod


def oldest_model() -> Sod:
    """A 1.0 file: a mesh shown by two nodes, one no node names, a node naming no mesh, and a
    transform whose fourth column is not 0 0 0 1."""
    shared = box_mesh(name="shared", texture="viral", lighting=None, extra=False)
    spare = box_mesh(name="spare", texture="viral", lighting=None, offset=2.0)
    matrix = np.eye(4, dtype="<f4")
    matrix[3, :3] = (0.0, 2.0, 0.0)
    odd = np.eye(4, dtype="<f4")
    odd[0, 3] = 0.5
    nodes = [Node(name="top", mesh_name="shared"),
             Node(name="again", parent="top", local_transform=matrix, mesh_name="shared"),
             Node(name="ghost", parent="top", local_transform=odd, mesh_name="nothing"),
             Node(name="plain", parent="top")]
    return Sod(version="1.0", meshes=[shared, spare], nodes=nodes)
