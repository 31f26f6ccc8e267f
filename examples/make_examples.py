"""Make the example SOD files that sodschema ships: a small shuttle, in versions 1.8 and 1.93,
and a cruiser (saucer, hull, two nacelles on pylons, hardpoints, two LODs) in 1.8, and the
cruiser's texture (hull plating, panel lines, windows, a stripe, the deflector) as a TGA file.

These models and the texture are made here from scratch (no game asset is used). Run from anywhere:

    python examples/make_examples.py            # writes examples/shuttle.sod, shuttle_193.sod, cruiser.sod
                                                # and examples/textures/cruiser.tga
    sod render examples/cruiser.sod --textures examples/textures -o examples/cruiser.png --force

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
        # (a, b, c, d) runs counter-clockwise seen from outside; real files wind the other way
        # (clockwise fronts, as Direct3D draws them), so each triangle is written a, c, b
        for tri, uvs in (((a, c, b), (0, 2, 1)), ((a, d, c), (0, 3, 2))):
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


# -- the cruiser ----------------------------------------------------------------------------
#
# SOD frame: Y up, the ship faces +Z, +X is its right (starboard). Real files wind their
# triangles so that, computed as numbers, (b - a) x (c - a) points into the shape (clockwise
# fronts in the left-handed frame, reference 9.5); ``sod_winding`` makes every closed part
# here follow them, whatever order a part was built in.


def sod_winding(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``faces`` of a closed part, corner order reversed where needed so the signed volume is
    negative, as in the real files."""
    v = vertices.astype(np.float64)[faces[:, :, 0].astype(np.int64)]
    v -= v.reshape(-1, 3).mean(axis=0)
    volume = np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum()
    return faces[:, ::-1].copy() if volume > 0 else faces


def lathe(profile, segments: int, axis: str):
    """A surface of revolution: ``profile`` is ``(radius, height)`` from one end to the other,
    radius 0 at a closed end. ``axis`` is ``"y"`` or ``"z"``. Returns vertices, texcoords and
    faces; the seam has its own texture column (u = 1), so positions and texture coordinates
    have different indices there."""
    angles = np.arange(segments) * 2 * np.pi / segments
    vertices, rings = [], []
    for radius, height in profile:
        if radius == 0:
            rings.append([len(vertices)] * segments)
            vertices.append((0.0, height, 0.0) if axis == "y" else (0.0, 0.0, height))
            continue
        ring = []
        for a in angles:
            c, s = radius * np.cos(a), radius * np.sin(a)
            ring.append(len(vertices))
            vertices.append((c, height, s) if axis == "y" else (c, s, height))
        rings.append(ring)
    columns = segments + 1
    texcoords = [(j / segments, i / (len(profile) - 1)) for i in range(len(profile)) for j in range(columns)]
    faces = []
    for i in range(len(profile) - 1):
        for j in range(segments):
            k = (j + 1) % segments
            a, b, c, d = rings[i][j], rings[i][k], rings[i + 1][k], rings[i + 1][j]
            ta, tb, tc, td = i * columns + j, i * columns + j + 1, (i + 1) * columns + j + 1, (i + 1) * columns + j
            if a != b:
                faces.append([[a, ta], [b, tb], [c, tc]])
            if c != d:
                faces.append([[a, ta], [c, tc], [d, td]])
    vertices = np.array(vertices, dtype="<f4")
    return vertices, np.array(texcoords, dtype="<f4"), sod_winding(vertices, np.array(faces, dtype="<u2"))


def merge(parts, offsets):
    """One vertex and texcoord list from several ``(vertices, texcoords, faces)`` parts."""
    vertices, texcoords, faces = [], [], []
    nv = nt = 0
    for (v, t, f), offset in zip(parts, offsets):
        f = f.astype(np.int64)
        f[:, :, 0] += nv
        f[:, :, 1] += nt
        vertices.append(v + np.asarray(offset, dtype="<f4"))
        texcoords.append(t)
        faces.append(f)
        nv, nt = nv + len(v), nt + len(t)
    return np.concatenate(vertices), np.concatenate(texcoords), np.concatenate(faces).astype("<u2")


def cruiser_mesh(parts, offsets=None) -> Mesh:
    vertices, texcoords, faces = merge(parts, offsets or [(0, 0, 0)] * len(parts))
    return Mesh(texture="cruiser", vertices=vertices, texcoords=texcoords, cull_type=CullType.BACKFACE,
                vertex_lighting_groups=[VertexLightingGroup(lighting_material="cruiser_hull", faces=faces)])


def saucer(segments: int):
    """The primary hull: a wide disc, thick at the rim's inside, with a bridge dome on top."""
    profile = [(0, -0.55), (1.2, -0.5), (2.6, -0.3), (3.4, -0.08), (3.5, 0.05), (3.2, 0.2),
               (2.2, 0.38), (0.9, 0.5), (0.55, 0.72), (0, 0.78)]
    return lathe(profile, segments, "y")


def engineering_hull(segments: int):
    """The secondary hull along Z: a rounded aft end, a long body, the deflector at the front."""
    profile = [(0, -3.6), (0.45, -3.5), (0.8, -3.0), (0.95, -1.5), (0.95, 0.4), (0.85, 1.1),
               (0.7, 1.3), (0.4, 1.25), (0, 1.2)]
    return lathe(profile, segments, "z")


def nacelle(segments: int):
    """A warp nacelle along Z, with a blunt front (the bussard collector) and a tapered back."""
    profile = [(0, -2.4), (0.18, -2.35), (0.34, -1.9), (0.36, 1.2), (0.33, 1.55), (0.2, 1.75), (0, 1.8)]
    return lathe(profile, segments, "z")


def slab(length: float, height: float, depth: float):
    """A box centred on the origin, ``length`` along X (a pylon or the neck)."""
    vertices, texcoords, faces = box((0, 0, 0), (length, height, depth))
    return vertices, texcoords, sod_winding(vertices, faces)


def frame(right, up, front, position):
    """A MATRIX34 from its rows."""
    return np.array([right, up, front, position], dtype="<f4")


def pylon_transform(start, end):
    """A frame whose X axis runs from ``start`` to ``end`` (in the YZ-upright plane), at their middle."""
    start, end = np.asarray(start, np.float64), np.asarray(end, np.float64)
    direction = (end - start) / np.linalg.norm(end - start)
    front = np.array([0.0, 0.0, 1.0])
    up = np.cross(front, direction)  # right x up = front in the ship's frame: a proper rotation
    return frame(direction, up, front, (start + end) / 2), float(np.linalg.norm(end - start))


def cruiser() -> Sod:
    """A cruiser: saucer at the front, engineering hull below and behind it, two nacelles on
    pylons, hardpoints, damage points, running lights, warp-trail emitters and two LODs."""
    material = LightingMaterial(name="cruiser_hull", ambient=[0.3, 0.3, 0.32], diffuse=[0.75, 0.76, 0.8],
                                specular=[0.8, 0.8, 0.8], specular_power=20.0, lighting_model=LightingModel.PHONG)
    nacelle_x, nacelle_y, nacelle_z = 2.3, 1.1, -3.9
    hull_y, hull_z = -1.25, -2.0
    nodes = [
        Node(name="root"),
        Node(name="hardpoints", parent="root"),
        Node(name="hp01", parent="hardpoints", local_transform=at(0, 0.8, 2.2)),   # saucer top, forward
        Node(name="hp02", parent="hardpoints", local_transform=at(0, -0.6, 2.6)),  # saucer belly
        Node(name="hp03", parent="hardpoints", local_transform=at(-2.9, 0.3, 1.6)),  # saucer rim, port
        Node(name="hp04", parent="hardpoints", local_transform=at(2.9, 0.3, 1.6)),  # saucer rim, starboard
        Node(name="hp05", parent="hardpoints", local_transform=at(0, hull_y, hull_z + 1.3)),  # torpedo, deflector
        Node(name="hp06", parent="hardpoints", local_transform=at(0, hull_y + 0.5, hull_z - 3.5)),  # aft
        Node(name="damage", parent="root"),
        Node(name="engines", parent="damage", local_transform=at(0, nacelle_y, nacelle_z)),
        Node(node_type=NodeType.EMITTER, name="e_warp_port", parent="engines",
             local_transform=at(-nacelle_x, 0, -2.4), emitter="warptrail"),
        Node(node_type=NodeType.EMITTER, name="e_warp_starboard", parent="engines",
             local_transform=at(nacelle_x, 0, -2.4), emitter="warptrail"),
        Node(name="life", parent="damage", local_transform=at(0, 0.5, 1.5)),
        Node(name="sensors", parent="damage", local_transform=at(0, hull_y, hull_z + 1.2)),
        Node(name="shield", parent="damage"),
        Node(name="lights", parent="root"),
        Node(node_type=NodeType.SPRITE, name="redlight", parent="lights", local_transform=at(-3.5, 0.05, 0)),
        Node(node_type=NodeType.SPRITE, name="greenlight", parent="lights", local_transform=at(3.5, 0.05, 0)),
        Node(name="geometry", parent="root"),
    ]
    for lod, segments in (("Lod0", 32), ("Lod1", 10)):
        nodes.append(Node(name=lod, parent="geometry"))
        suffix = "" if lod == "Lod0" else "_lod1"
        nodes.append(Node(node_type=NodeType.MESH, name="m_saucer" + suffix, parent=lod,
                          local_transform=at(0, 0, 1.6), mesh=cruiser_mesh([saucer(segments)])))
        nodes.append(Node(node_type=NodeType.MESH, name="m_hull" + suffix, parent=lod,
                          local_transform=at(0, hull_y, hull_z), mesh=cruiser_mesh([
                              engineering_hull(segments // 2 * 2),
                              slab(0.7, 1.1, 1.6)], [(0, 0, 0), (0, 0.75, 0.4)])))  # with the neck
        for side, sign in (("port", -1), ("starboard", 1)):
            nodes.append(Node(node_type=NodeType.MESH, name=f"m_nacelle_{side}{suffix}", parent=lod,
                              local_transform=at(sign * nacelle_x, nacelle_y, nacelle_z),
                              mesh=cruiser_mesh([nacelle(max(8, segments // 2))])))
            transform, length = pylon_transform((sign * 0.5, hull_y + 0.3, 0), (sign * nacelle_x, nacelle_y, 0))
            transform[3, 2] = hull_z - 1.9
            nodes.append(Node(node_type=NodeType.MESH, name=f"m_pylon_{side}{suffix}", parent=lod,
                              local_transform=transform, mesh=cruiser_mesh([slab(length, 0.12, 0.9)])))
    return Sod(version="1.8", lighting_materials=[material], nodes=nodes)


# -- the cruiser's texture --------------------------------------------------------------------
#
# The cruiser's meshes are lathed: U runs around a part, V along its profile from the first
# point to the last (the saucer from its belly to the bridge dome, the hull and the nacelles
# from aft to front). V = 0 is the image's top row, as the game reads texture coordinates.


def cruiser_texture(size: int = 256) -> np.ndarray:
    """``(size, size, 3)`` uint8 RGB: grey plating in panels with darker panel lines, rows of
    lit windows, a red stripe and, at the front ends (V near 1), the blue deflector glow."""
    v, u = np.mgrid[0:size, 0:size] / size
    panel = 32
    rows, cols = np.mgrid[0:size, 0:size] // (size // 8)
    tone = ((rows * 7 + cols * 13) % 5 - 2) * 4.0  # a fixed patchwork, no randomness
    image = np.empty((size, size, 3))
    image[:] = (196.0, 200.0, 208.0)
    image += tone[..., None]
    line = (np.arange(size) % panel < 2)
    image[line[:, None] | line[None, :]] = (140.0, 146.0, 158.0)
    windows = (np.abs(v - 0.40) < 0.012) | (np.abs(v - 0.62) < 0.012)
    windows &= (np.arange(size)[None, :] % 8 < 3)
    image[windows] = (255.0, 226.0, 140.0)
    image[np.abs(v - 0.52) < 0.018] = (168.0, 36.0, 40.0)
    image[v > 0.9] = (70.0, 150.0, 255.0)
    return np.clip(image, 0, 255).astype(np.uint8)


def tga(pixels: np.ndarray) -> bytes:
    """An uncompressed 24-bit TGA file, rows stored from the top (image descriptor 0x20)."""
    height, width = pixels.shape[:2]
    header = bytes([0, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0]) + width.to_bytes(2, "little") \
        + height.to_bytes(2, "little") + bytes([24, 0x20])
    return header + np.ascontiguousarray(pixels[..., ::-1]).tobytes()  # BGR


EXAMPLES = {"shuttle.sod": "1.8", "shuttle_193.sod": "1.93", "cruiser.sod": "1.8"}
TEXTURES = {"textures/cruiser.tga": cruiser_texture}
"""Texture files, by path below the examples folder, and what makes each."""


def make(name: str) -> Sod:
    """The model written to ``name`` (one of :data:`EXAMPLES`)."""
    return cruiser() if name == "cruiser.sod" else shuttle(EXAMPLES[name])


def main(folder: Path = HERE) -> None:
    for name, version in EXAMPLES.items():
        size = save(make(name), folder / name)
        print(f"{folder / name}: {size} bytes, version {version}")
    for name, make_pixels in TEXTURES.items():
        target = folder / name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(tga(make_pixels()))
        print(f"{target}: {target.stat().st_size} bytes")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
