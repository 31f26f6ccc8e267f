"""One texture for a model of many (``sod ready --atlas``): the textured meshes laid out anew
in one atlas by xatlas (charts cut and packed by the library Blender and game engines use for
lightmaps), and the old pictures baked into it.

Each atlas texel inside a triangle's new chart takes the colour its old picture has at the
point of the triangle it stands for (the old texture coordinates interpolated, the picture
wrapped, its nearest texel), so a texture that repeats across a face is baked as it repeats.
Texture coordinates are read as the renderer reads them: V from the picture's top row.
"""

from __future__ import annotations

import copy
import io

import numpy as np

from ..base.words import count
from ..format.model import Mesh, Sod, VertexLightingGroup
from ..semantics.scene import diffuse_colour, diffuse_texture, mesh_groups
from .pictures import colour_picture, open_picture

__all__ = ["ATLAS_ABOVE", "PADDING", "bake", "pack_atlas"]

ATLAS_ABOVE = 4
"""A model with more textures than this gets an atlas (stock ships use at most 4)."""
PADDING = 2
"""Texels between charts, so the distant copies do not mix neighbouring charts at once."""


def _set_texture(mesh: Mesh, name: str) -> None:
    if mesh.textures:
        mesh.textures[0].name = name
    else:
        mesh.texture = name


def bake(canvas: np.ndarray, corners: np.ndarray, old_uv: np.ndarray, picture: np.ndarray) -> None:
    """Fill the texels of ``canvas`` (H x W x 4) inside each triangle ``corners`` (pixels,
    ``(n, 3, 2)``) with ``picture`` (H' x W' x 4) at the interpolated ``old_uv`` (``(n, 3, 2)``)."""
    height, width = canvas.shape[:2]
    ph, pw = picture.shape[:2]
    for tri, uv in zip(corners, old_uv):
        lo = np.floor(tri.min(axis=0) - 1).astype(int).clip(0, [width - 1, height - 1])
        hi = np.ceil(tri.max(axis=0) + 1).astype(int).clip(0, [width - 1, height - 1])
        xs, ys = np.meshgrid(np.arange(lo[0], hi[0] + 1) + 0.5, np.arange(lo[1], hi[1] + 1) + 0.5)
        p = np.stack([xs.ravel(), ys.ravel()], axis=1)
        a, b, c = tri
        m = np.array([b - a, c - a]).T
        if abs(np.linalg.det(m)) < 1e-12:
            continue
        w = np.linalg.solve(m, (p - a).T).T
        bary = np.column_stack([1 - w.sum(axis=1), w])
        inside = (bary >= -0.75 / max(1.0, float(np.abs(m).max()))).all(axis=1)  # half a texel over the edge
        if not inside.any():
            continue
        bary = np.clip(bary[inside], 0, 1)
        bary /= bary.sum(axis=1, keepdims=True)
        at = bary @ uv
        u = np.floor(np.mod(at[:, 0], 1.0) * pw).astype(int).clip(0, pw - 1)
        v = np.floor(np.mod(at[:, 1], 1.0) * ph).astype(int).clip(0, ph - 1)
        x = np.floor(p[inside, 0]).astype(int)
        y = np.floor(p[inside, 1]).astype(int)
        canvas[y, x] = picture[v, u]


def pack_atlas(sod: Sod, images: dict[str, bytes], size: int, name: str) -> tuple[Sod, dict[str, bytes], list[str]]:
    """``sod`` with every textured mesh naming one texture ``NAME_atlas`` (``size`` square),
    new texture coordinates and the pictures baked, where it names more than
    :data:`ATLAS_ABOVE` textures; else as it is. The images with the atlas's picture added
    (PNG), and the notes."""
    import xatlas
    from PIL import Image

    textured = [(i, node.mesh) for i, node in enumerate(sod.nodes) if node.mesh is not None
                and diffuse_texture(node.mesh) and node.mesh.vertex_lighting_groups is not None]
    names = {diffuse_texture(m).lower() for _, m in textured}
    if len(names) <= ATLAS_ABOVE:
        return sod, images, [f"--atlas: {count(len(names), 'texture')}, at most {ATLAS_ABOVE}: no atlas made"]
    from .levels import unified_vertices  # the (position, texcoord, group) vertices the levels use

    pictures: dict[str, np.ndarray] = {}
    atlas = xatlas.Atlas()
    prepared = []
    for _, mesh in textured:
        texture = diffuse_texture(mesh)
        if texture.lower() not in pictures:
            data = images.get(texture)
            picture = open_picture(data) if data is not None else colour_picture(diffuse_colour(sod, mesh))
            pictures[texture.lower()] = np.asarray(picture.convert("RGBA"))
        positions, uv, pairs, owner, groups = unified_vertices(mesh)
        triangles = np.concatenate(groups).astype(np.uint32)
        faces_group = np.concatenate([np.full(len(g), k) for k, g in enumerate(groups)])
        atlas.add_mesh(np.ascontiguousarray(positions, np.float32), triangles)
        prepared.append((mesh, uv, pairs, triangles, faces_group, texture.lower()))
    options = xatlas.PackOptions()
    options.resolution = size
    options.padding = PADDING
    options.bilinear = True
    atlas.generate(pack_options=options)
    canvas = np.zeros((size, size, 4), np.uint8)
    atlas_name = f"{name}_atlas"
    out = copy.deepcopy(sod)
    meshes = {i: out.nodes[i].mesh for i, _ in textured}
    for k, ((index, _), (mesh, uv, pairs, triangles, faces_group, texture)) in enumerate(zip(textured, prepared)):
        mapping, indices, new_uv = atlas[k]
        indices = indices.reshape(-1, 3)
        old = uv[mapping[indices]]  # (n, 3, 2): the old texture coordinates of each new corner
        bake(canvas, new_uv[indices] * size, old, pictures[texture])
        target = meshes[index]
        assert target is not None
        target.texcoords = new_uv.astype(np.float32)
        positions_of = pairs[mapping, 0]
        new_groups: list[VertexLightingGroup] = []
        for g, old_group in enumerate(mesh_groups(mesh)):
            chosen = indices[faces_group == g]
            faces = np.stack([positions_of[chosen], chosen], axis=-1).astype("<u2")
            new_groups.append(VertexLightingGroup(lighting_material=old_group.lighting_material, faces=faces))
        target.vertex_lighting_groups = new_groups
        _set_texture(target, atlas_name)
    alpha = int(canvas[:, :, 3].min()) < 255 and any(p[:, :, 3].min() < 255 for p in pictures.values())
    picture = Image.fromarray(canvas, "RGBA")
    if not alpha:
        picture = Image.fromarray(canvas[:, :, :3], "RGB")
    buffer = io.BytesIO()
    picture.save(buffer, format="PNG")
    notes = [f"--atlas: {count(len(names), 'texture')} of {count(len(textured), 'mesh', 'meshes')} baked into "
             f"{atlas_name} ({size} x {size}, {atlas.utilization * 100 if isinstance(atlas.utilization, float) else 0:.0f}% used)"]
    return out, {**images, atlas_name: buffer.getvalue()}, notes
