"""A preview picture of a SOD model: a small software rasteriser (numpy and Pillow, no GPU).

Needs Pillow, a regular dependency (the README's ``python3 -m pip install .`` installs it).

What is drawn: the game's normal view (:func:`~sodschema.semantics.scene.game_view`: of each group of
levels of detail the one with the most triangles, no Borg or damage overlays; ``lod`` and
``overlays`` choose otherwise), placed by the world matrices, with a depth buffer and two-sided
Lambert shading (or, with ``wireframe``, every triangle edge). With a :class:`TextureFolder`
the meshes are textured the way the game samples them: texture coordinates as stored, V from
the image's top (as the glTF export), wrapping, nearest texel; the texture material decides the
rest: ``alphathreshold`` is alpha-tested (texels under half alpha are holes), ``alpha`` and
``translucent`` are blended far to near, ``additive`` meshes and those whose lighting material
is named ``*glow*`` (the game's naming convention) are glows, added to what lies behind them
and hidden by what lies in front; a constant lighting model (what the stored byte means in the
file's version: :func:`~sodschema.semantics.scene.lighting_model`) is unlit. A texture that is not
found is a note (:attr:`Scene.notes`) and its mesh is drawn untextured. Without textures the
hull is one grey-blue and glows a dim light.

Hardpoints are marked with small red dots drawn on top, as rings where the hull hides them;
with ``labels`` each gets its name and a short arrow along its facing (+Z of its matrix), and
sprites (yellow diamonds) and emitters (orange squares, with their emitter's name) get markers.
The picture is fitted to the frame with a margin, on a plain background, and rendered at
``supersample`` times the size and then box-filtered down, so edges are smooth and the result
depends on nothing but the model, its textures and the options (the same input gives the same
bytes). A model whose triangles would cost the depth buffer more than :data:`_ZBUFFER_WORK`
picture-fulls of pixel tests (no real one comes near) is painted far to near, untextured,
instead, so hostile input cannot take hours.

The view: an orthographic camera looking at the centre of the model's bounding box from a
direction given by azimuth and elevation in the model's own frame. Ships face +Z (their front;
reference 9.5) with Y up and +X to their right in the left-handed SOD frame; the picture is
drawn as a right-handed viewer sees that frame (X mirrored, as in :mod:`sodschema.gltf`), so
it is not a mirror image. Azimuth 0 looks at the front, 90 at the right side (starboard), 180
at the back; elevation 90 looks straight down with the front at the top of the picture. The
default, :data:`DEFAULT_VIEW`, is a three-quarter view from the front right, above.
"""

from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass, field

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from ..format.model import LightingModel, NodeType, Sod
from ..semantics.scene import (LodChoice, Role, blending, diffuse_texture, game_view, group_triangles, lighting_model, mesh_groups,
                    node_mesh, node_role, world_matrices)
from ..base.errors import SodError
from ..base.outputs import PICTURE_FORMATS
from ..game.texturefiles import TextureFolder


__all__ = ["View", "VIEWS", "DEFAULT_VIEW", "PICTURE_FORMATS", "parse_view", "parse_size", "Scene", "collect",
           "render", "render_png", "encode", "TextureFolder", "levels_sheet"]


@dataclass(frozen=True)
class View:
    """Where the camera looks from: degrees around the model from its front, and above it."""

    azimuth: float
    """0 = front, 90 = right side, 180 = back, -90 = left side."""
    elevation: float
    """0 = level, 90 = from straight above, -90 = from below."""


VIEWS: dict[str, View] = {
    "three-quarter": View(-35.0, 25.0),
    "front": View(0.0, 0.0),
    "back": View(180.0, 0.0),
    "left": View(-90.0, 0.0),
    "right": View(90.0, 0.0),
    "top": View(0.0, 90.0),
    "bottom": View(0.0, -90.0),
}
"""Named views for ``--view``."""

DEFAULT_VIEW = VIEWS["three-quarter"]

BACKGROUND = (246, 247, 249)
HULL = np.array([150.0, 163.0, 184.0])
EDGE = (40, 52, 70)
HARDPOINT = (220, 30, 30)
MARGIN = 0.06
"""Fraction of the picture's smaller side kept free around the model."""
MAX_SIDE = 8192

GLOW = np.array([70.0, 80.0, 95.0])
"""What an untextured glow adds."""
SPRITE = (235, 190, 20)
EMITTER = (240, 120, 20)
LABEL = (30, 30, 30)


_OPAQUE, _CUTOUT, _BLEND, _GLOW = 0, 1, 2, 3
_LAYERS = 32
"""Most blended layers composed in one pixel (the nearest; a made-up model may stack thousands)."""
_FRAGMENT_BUDGET = 1 << 20  # pixels per rasteriser batch (memory, not speed)
_ZBUFFER_WORK = 200
"""Most bounding-box pixels, as a multiple of the picture's, the depth buffer tests; beyond
that (only made-up models get there) triangles are painted far to near, which bounds the time."""


def parse_view(text: str) -> View:
    """A :class:`View` from a name in :data:`VIEWS` or ``AZIMUTH,ELEVATION`` in degrees."""
    key = text.strip().lower()
    if key in VIEWS:
        return VIEWS[key]
    match = re.fullmatch(r"\s*(-?\d+(?:\.\d*)?)\s*,\s*(-?\d+(?:\.\d*)?)\s*", text)
    if not match:
        raise SodError(f"view {text!r}: use one of {', '.join(VIEWS)} or AZIMUTH,ELEVATION in degrees")
    azimuth, elevation = float(match.group(1)), float(match.group(2))
    if not -90.0 <= elevation <= 90.0:
        raise SodError(f"view {text!r}: the elevation must be between -90 and 90 degrees")
    return View(azimuth, elevation)


def parse_size(text: str) -> tuple[int, int]:
    """``(width, height)`` from ``WxH`` (each 16 to :data:`MAX_SIDE` pixels)."""
    match = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", text)
    if not match:
        raise SodError(f"size {text!r}: use WIDTHxHEIGHT, for example 800x600")
    width, height = int(match.group(1)), int(match.group(2))
    if not (16 <= width <= MAX_SIDE and 16 <= height <= MAX_SIDE):
        raise SodError(f"size {text!r}: each side must be 16 to {MAX_SIDE} pixels")
    return width, height


@dataclass
class Scene:
    """What a preview draws, in the right-handed viewing frame (SOD X mirrored)."""

    triangles: np.ndarray
    """``(n, 3, 3)`` float64 world-space corners."""
    hardpoints: np.ndarray
    """``(m, 3)`` float64 world-space hardpoint positions."""
    meshes: int = 0
    """Mesh nodes drawn."""
    texcoords: np.ndarray = field(default_factory=lambda: np.zeros((0, 3, 2)))
    """``(n, 3, 2)`` float64 texture coordinates of the corners (0 where a mesh has none)."""
    kinds: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int8))
    """``(n,)`` how each triangle is drawn: opaque, alpha-tested, blended or a glow."""
    images: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    """``(n,)`` index into :attr:`textures` of each triangle's texture, -1 for none."""
    unlit: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    """``(n,)`` true where the lighting model is constant (no shading)."""
    textures: list[np.ndarray] = field(default_factory=list)
    """``(h, w, 4)`` uint8 RGBA texture images (row 0 the image's top)."""
    hardpoint_names: list[str] = field(default_factory=list)
    facings: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    """``(m, 3)`` each hardpoint's +Z axis in world space."""
    sprites: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    emitters: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    emitter_names: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    """What could not be drawn as asked (a texture not found or unreadable)."""

    def __post_init__(self) -> None:  # a scene given triangles alone: opaque, untextured, lit
        n = len(self.triangles)
        if len(self.texcoords) != n:
            self.texcoords = np.zeros((n, 3, 2))
        if len(self.kinds) != n:
            self.kinds = np.zeros(n, np.int8)
        if len(self.images) != n:
            self.images = np.full(n, -1, np.int64)
        if len(self.unlit) != n:
            self.unlit = np.zeros(n, bool)


def _kind(drawn: str, lighting_name: str) -> int:
    """How a group is composed, from how its texture material is drawn (:func:`scene.blending`)."""
    if drawn == "additive" or "glow" in lighting_name.lower():
        return _GLOW
    return {"cutout": _CUTOUT, "blended": _BLEND}.get(drawn, _OPAQUE)


class _Images:
    """Texture images by lower-case name, loaded once; notes for those not found."""

    def __init__(self, folder: TextureFolder | None) -> None:
        self.folder = folder
        self.index: dict[str, int] = {}
        self.arrays: list[np.ndarray] = []
        self.notes: list[str] = []

    def __call__(self, name: str) -> int:
        if self.folder is None or not name:
            return -1
        key = name.lower()
        if key not in self.index:
            image = self.folder.image(name)
            if isinstance(image, str):
                self.notes.append(image + ": drawn untextured")
                self.index[key] = -1
            else:
                self.arrays.append(np.asarray(image.convert("RGBA")))
                self.index[key] = len(self.arrays) - 1
        return self.index[key]


def collect(sod: Sod, *, lod: LodChoice = "best", overlays: bool = False,
            textures: TextureFolder | None = None) -> Scene:
    """What is drawn, in world space: the triangles of the game's view (see
    :func:`~sodschema.semantics.scene.game_view` for ``lod`` and ``overlays``) with how each is drawn,
    the hardpoints with their names and facings, the sprites and the emitters.

    Faces that :func:`~sodschema.semantics.scene.group_triangles` leaves out (indices out of range,
    non-finite vertices) are not drawn, nor triangles a transform sends to infinity.
    """
    kept = set(game_view(sod, lod=lod, overlays=overlays))
    world = world_matrices(sod)
    models: dict[str, LightingModel | None] = {}
    for lm in sod.lighting_materials:  # the first of a name wins; the byte's meaning depends on the version
        models.setdefault(lm.name, lighting_model(lm, sod.version))
    mirror = np.array([-1.0, 1.0, 1.0])
    images = _Images(textures)
    parts: list[np.ndarray] = []
    uvs: list[np.ndarray] = []
    looks: list[tuple[int, int, bool, int]] = []  # (kind, image, unlit, triangles) per part
    hardpoints, names, facings, sprites, emitters, emitter_names = [], [], [], [], [], []
    meshes = 0
    for root in sod.tree():
        for _, tree_node in root.walk():
            index, node = tree_node.index, tree_node.node
            if index not in kept:
                continue
            m = world[index]
            mesh = node_mesh(sod, node)  # its own, or the one of the list that it names (1.0)
            if mesh is not None:
                drawn = False
                image = images(diffuse_texture(mesh))
                for group in mesh_groups(mesh):  # vertex-lighting groups, or the polygons' fans
                    tris = group_triangles(mesh, group)
                    if not len(tris.indices):
                        continue
                    corners = tris.indices.astype(np.int64)
                    points = tris.positions.astype(np.float64) @ m[:3, :3] + m[3, :3]
                    parts.append(points[corners] * mirror)
                    uv = tris.texcoords if tris.texcoords is not None else np.zeros((len(points), 2))
                    uvs.append(uv.astype(np.float64)[corners])
                    constant = models.get(group.lighting_material) == LightingModel.CONSTANT
                    looks.append((_kind(blending(mesh), group.lighting_material), image, constant,
                                  len(corners)))
                    drawn = True
                meshes += drawn
            elif node_role(tree_node) == Role.HARDPOINT:
                hardpoints.append(m[3, :3] * mirror)
                facings.append(m[2, :3] * mirror)
                names.append(node.name)
            elif node.node_type == NodeType.SPRITE:
                sprites.append(m[3, :3] * mirror)
            elif node.node_type == NodeType.EMITTER:
                emitters.append(m[3, :3] * mirror)
                emitter_names.append(node.emitter or node.name)
    triangles = np.concatenate(parts) if parts else np.zeros((0, 3, 3))
    texcoords = np.concatenate(uvs) if uvs else np.zeros((0, 3, 2))
    counts = [n for *_, n in looks]
    kinds = np.repeat(np.array([k for k, *_ in looks], np.int8), counts)
    which = np.repeat(np.array([i for _, i, *_ in looks], np.int64), counts)
    unlit = np.repeat(np.array([u for _, _, u, _ in looks], bool), counts)
    with np.errstate(invalid="ignore"):
        good = np.all(np.isfinite(triangles), axis=(1, 2))
    spots = np.array(hardpoints).reshape(-1, 3)
    faces = np.array(facings).reshape(-1, 3)
    seen = np.all(np.isfinite(spots), axis=1)
    sprite_at = np.array(sprites).reshape(-1, 3)
    emitter_at = np.array(emitters).reshape(-1, 3)
    emitter_seen = np.all(np.isfinite(emitter_at), axis=1)
    return Scene(triangles[good], spots[seen], meshes, texcoords=texcoords[good], kinds=kinds[good],
                 images=which[good], unlit=unlit[good], textures=images.arrays,
                 hardpoint_names=[n for n, ok in zip(names, seen) if ok], facings=faces[seen],
                 sprites=sprite_at[np.all(np.isfinite(sprite_at), axis=1)], emitters=emitter_at[emitter_seen],
                 emitter_names=[n for n, ok in zip(emitter_names, emitter_seen) if ok], notes=images.notes)


def _camera(view: View) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vectors (screen right, screen up, viewing direction) in the viewing frame.

    Front is +Z, up +Y, and the model's right is -X once X is mirrored.
    """
    az, el = math.radians(view.azimuth), math.radians(view.elevation)
    front, up, right = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0]), np.array([-1.0, 0.0, 0.0])
    towards_camera = math.cos(el) * (math.cos(az) * front + math.sin(az) * right) + math.sin(el) * up
    forward = -towards_camera / np.linalg.norm(towards_camera)
    # from (nearly) straight above or below, the picture's top is the way the camera faces
    hint = up if abs(view.elevation) < 89.0 else math.cos(az) * front + math.sin(az) * right
    screen_right = np.cross(forward, hint)
    screen_right /= np.linalg.norm(screen_right)
    screen_up = np.cross(screen_right, forward)
    return screen_right, screen_up, forward


def _fragments(screen: np.ndarray, depth: np.ndarray, width: int, height: int, chosen: np.ndarray):
    """The pixels whose centres the triangles of ``chosen`` cover: batches of
    ``(pixel, z, triangle, w1, w2)`` (``w1``, ``w2`` the barycentric weights of corners 1 and 2).

    ``screen`` is ``(n, 3, 2)`` pixel coordinates, ``depth`` ``(n, 3)`` (smaller is nearer).
    Each triangle is cut into one span of pixels per row (where the row's centre line enters
    and leaves it), and the spans are expanded into pixels, so the work follows the pixels
    covered; batches hold about :data:`_FRAGMENT_BUDGET` pixels. All of it is numpy.
    """
    if not len(chosen):
        return
    sub, d_all = screen[chosen], depth[chosen]
    a, b, c = sub[:, 0], sub[:, 1], sub[:, 2]
    area = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    low, high = sub.min(axis=1), sub.max(axis=1)
    first_row = np.maximum(np.ceil(low[:, 1] - 0.5), 0)
    last_row = np.minimum(np.floor(high[:, 1] - 0.5), height - 1)
    rows = np.maximum(last_row - first_row + 1, 0)
    ok = (np.abs(area) > 1e-12) & (rows > 0) & (high[:, 0] >= 0) & (low[:, 0] < width)
    rows = np.where(ok, rows, 0).astype(np.int64)
    first_row = np.where(ok, first_row, 0).astype(np.int64)
    estimate = rows * (np.minimum(high[:, 0], width) - np.maximum(low[:, 0], 0) + 2).clip(1)
    batch = np.cumsum(estimate) // _FRAGMENT_BUDGET
    edges = ((b, c), (c, a), (a, b))  # opposite corners 0, 1, 2
    for n in np.unique(batch[ok]) if ok.any() else []:
        tris = np.flatnonzero(ok & (batch == n))
        counts = rows[tris]
        row_tri = np.repeat(tris, counts)
        row_start = np.cumsum(counts) - counts
        y = first_row[row_tri] + np.arange(len(row_tri)) - np.repeat(row_start, counts)
        yc = y + 0.5
        inv = 1.0 / area[row_tri]
        left, right = np.full(len(row_tri), -np.inf), np.full(len(row_tri), np.inf)
        lines = []  # per row, each weight as slope * x + offset
        for p, q in edges:
            # the weight across edge p-q at (x, yc) is (slope * x + offset), in units of the area
            pp, qq = p[row_tri], q[row_tri]
            slope = -(qq[:, 1] - pp[:, 1]) * inv
            offset = ((qq[:, 0] - pp[:, 0]) * (yc - pp[:, 1]) + (qq[:, 1] - pp[:, 1]) * pp[:, 0]) * inv
            with np.errstate(divide="ignore", invalid="ignore"):
                bound = -offset / slope
            left = np.where(slope > 0, np.maximum(left, bound), left)
            right = np.where(slope < 0, np.minimum(right, bound), right)
            right = np.where((slope == 0) & (offset < 0), -np.inf, right)
            lines.append((slope, offset))
        first_col = np.maximum(np.ceil(left - 0.5), 0)
        last_col = np.minimum(np.floor(right - 0.5), width - 1)
        span = np.where(last_col >= first_col, last_col - first_col + 1, 0).astype(np.int64)
        if not span.sum():
            continue
        frag_row = np.repeat(np.arange(len(row_tri)), span)
        col = (first_col.astype(np.int64)[frag_row] + np.arange(len(frag_row))
               - np.repeat(np.cumsum(span) - span, span))
        px = col + 0.5
        (s1, o1), (s2, o2) = lines[1], lines[2]
        d = d_all[row_tri]
        dz1, dz2 = d[:, 1] - d[:, 0], d[:, 2] - d[:, 0]
        z_slope, z_offset = s1 * dz1 + s2 * dz2, d[:, 0] + o1 * dz1 + o2 * dz2  # z is linear along a row too
        w1 = s1[frag_row] * px + o1[frag_row]
        w2 = s2[frag_row] * px + o2[frag_row]
        z = z_slope[frag_row] * px + z_offset[frag_row]
        yield y[frag_row] * width + col, z, chosen[row_tri[frag_row]], w1, w2


def _nearest_into(zbuffer: np.ndarray, owner: np.ndarray, bary: np.ndarray, pixel: np.ndarray, z: np.ndarray,
                  tri: np.ndarray, w1: np.ndarray, w2: np.ndarray) -> None:
    """Depth-test fragments into the buffers: each pixel keeps its nearest fragment."""
    np.minimum.at(zbuffer, pixel, z)
    won = z <= zbuffer[pixel]
    pixel = pixel[won]
    owner[pixel], bary[pixel, 0], bary[pixel, 1] = tri[won], w1[won], w2[won]


def _sample(scene: Scene, tri: np.ndarray, w1: np.ndarray, w2: np.ndarray) -> np.ndarray:
    """``(k, 4)`` float RGBA texels at the fragments (nearest texel, wrapping; V from the top)."""
    out = np.full((len(tri), 4), 255.0)
    images = scene.images[tri]
    for image in np.unique(images):
        if image < 0:
            continue
        sel = images == image
        t, a1, a2 = tri[sel], w1[sel], w2[sel]
        uv = scene.texcoords[t]
        u = uv[:, 0, 0] + a1 * (uv[:, 1, 0] - uv[:, 0, 0]) + a2 * (uv[:, 2, 0] - uv[:, 0, 0])
        v = uv[:, 0, 1] + a1 * (uv[:, 1, 1] - uv[:, 0, 1]) + a2 * (uv[:, 2, 1] - uv[:, 0, 1])
        texture = scene.textures[image]
        h, w = texture.shape[:2]
        col = np.floor(u * w).astype(np.int64) % w
        row = np.floor(v * h).astype(np.int64) % h
        out[sel] = texture[row, col]
    return out


def _colours(scene: Scene, shade: np.ndarray, tri: np.ndarray, texels: np.ndarray) -> np.ndarray:
    """Shaded RGB of fragments: the texel (or the hull colour) times the triangle's light."""
    light = np.where(scene.unlit[tri], 1.0, shade[tri] * 1.2)[:, None]
    textured = (scene.images[tri] >= 0)[:, None]
    return np.where(textured, texels[:, :3], HULL[None, :]) * light


def _shade_triangles(scene: Scene, image: "Image.Image", screen: np.ndarray, depth: np.ndarray,
                     shade: np.ndarray) -> tuple["Image.Image", np.ndarray]:
    """Opaque and alpha-tested triangles with a depth buffer, then blended ones far to near,
    then glows added; the picture and its depth buffer."""
    width, height = image.size
    zbuffer = np.full(width * height, np.inf)
    owner = np.full(width * height, -1, dtype=np.int64)
    bary = np.zeros((width * height, 2))
    kinds = scene.kinds
    for kind in (_OPAQUE, _CUTOUT):
        for pixel, z, tri, w1, w2 in _fragments(screen, depth, width, height, np.flatnonzero(kinds == kind)):
            if kind == _CUTOUT:
                texels = _sample(scene, tri, w1, w2)
                solid = texels[:, 3] >= 128
                pixel, z, tri, w1, w2 = pixel[solid], z[solid], tri[solid], w1[solid], w2[solid]
            _nearest_into(zbuffer, owner, bary, pixel, z, tri, w1, w2)
    pixels = np.asarray(image).reshape(-1, 3).copy()  # uint8; only touched pixels go through floats
    covered = np.flatnonzero(owner >= 0)
    if len(covered):
        tri = owner[covered]
        texels = _sample(scene, tri, bary[covered, 0], bary[covered, 1])
        pixels[covered] = np.clip(_colours(scene, shade, tri, texels), 0, 255).astype(np.uint8)
    blended = np.flatnonzero(kinds == _BLEND)
    blended = blended[np.argsort(-depth[blended].mean(axis=1), kind="stable")]  # batches far to near
    for kind, chosen in ((_BLEND, blended), (_GLOW, np.flatnonzero(kinds == _GLOW))):
        for pixel, z, tri, w1, w2 in _fragments(screen, depth, width, height, chosen):
            seen = z < zbuffer[pixel]
            pixel, z, tri, w1, w2 = pixel[seen], z[seen], tri[seen], w1[seen], w2[seen]
            if len(pixel):
                _mix(scene, shade, pixels, kind, pixel, z, tri, _sample(scene, tri, w1, w2))
    return Image.fromarray(pixels.reshape(height, width, 3), "RGB"), zbuffer.reshape(height, width)


def _mix(scene: Scene, shade: np.ndarray, pixels: np.ndarray, kind: int, pixel: np.ndarray, z: np.ndarray,
         tri: np.ndarray, texels: np.ndarray) -> None:
    """Blend (far to near within each pixel) or add (glows) one batch of visible fragments."""
    if kind == _GLOW:
        textured = (scene.images[tri] >= 0)[:, None]
        glow = np.where(textured, texels[:, :3] * (texels[:, 3:] / 255.0), GLOW[None, :])
        touched, slot = np.unique(pixel, return_inverse=True)
        total = pixels[touched].astype(np.float64)
        np.add.at(total, slot, glow)
        pixels[touched] = np.clip(total, 0, 255).astype(np.uint8)
        return
    colour = _colours(scene, shade, tri, texels)
    alpha = np.where(scene.images[tri] >= 0, texels[:, 3] / 255.0, 0.5)[:, None]
    order = np.lexsort((-z, pixel))  # far to near within each pixel
    pixel, colour, alpha = pixel[order], colour[order], alpha[order]
    starts = np.ones(len(pixel), bool)
    starts[1:] = pixel[1:] != pixel[:-1]
    touched = pixel[starts]
    slot = np.cumsum(starts) - 1
    first = np.flatnonzero(starts)
    layers = np.diff(np.append(first, len(pixel)))
    rank = np.arange(len(pixel)) - first[slot] - np.maximum(layers - _LAYERS, 0)[slot]  # nearest _LAYERS kept
    kept = rank >= 0
    rank, slot, colour, alpha = rank[kept], slot[kept], colour[kept], alpha[kept]
    mixed = pixels[touched].astype(np.float64)
    for r in range(int(rank.max()) + 1 if len(rank) else 0):
        sel = rank == r
        at = slot[sel]
        mixed[at] = mixed[at] * (1 - alpha[sel]) + colour[sel] * alpha[sel]
    pixels[touched] = np.clip(mixed, 0, 255).astype(np.uint8)


def render(sod: Sod, *, size: tuple[int, int] = (800, 600), view: View = DEFAULT_VIEW, wireframe: bool = False,
           hardpoints: bool = True, supersample: int = 2, textures: TextureFolder | None = None,
           lod: LodChoice = "best", overlays: bool = False, labels: bool = False,
           scene: Scene | None = None) -> "Image.Image":
    """A preview of ``sod`` as an RGB Pillow image of ``size`` (width, height).

    ``textures`` draws the meshes textured; ``lod`` and ``overlays`` choose what is drawn
    (:func:`collect`); ``labels`` names the hardpoints and marks sprites and emitters. A
    ``scene`` made by :func:`collect` is drawn instead of collecting one (to read its notes).
    A model with nothing to draw gives the plain background (with its hardpoints, if any).
    """
    width, height = size
    if not (1 <= width <= MAX_SIDE and 1 <= height <= MAX_SIDE):
        raise SodError(f"size {width}x{height}: each side must be 1 to {MAX_SIDE} pixels")
    ss = max(1, int(supersample))
    big_w, big_h = width * ss, height * ss
    if scene is None:
        scene = collect(sod, lod=lod, overlays=overlays, textures=textures)
    right, up, forward = _camera(view)
    corners = scene.triangles.reshape(-1, 3)
    marks = [scene.hardpoints] if hardpoints or labels else []
    if labels:
        marks += [scene.sprites, scene.emitters]
    everything = np.concatenate([corners, *marks])
    image = Image.new("RGB", (big_w, big_h), BACKGROUND)
    zbuffer = None
    if not len(everything):
        return image.reduce(ss) if ss > 1 else image
    centre = (everything.min(axis=0) + everything.max(axis=0)) / 2
    sx, sy = (everything - centre) @ right, (everything - centre) @ up
    mid_x, mid_y = (sx.min() + sx.max()) / 2, (sy.min() + sy.max()) / 2  # centre of the picture
    half_w = max(float(sx.max() - sx.min()) / 2, 1e-9)
    half_h = max(float(sy.max() - sy.min()) / 2, 1e-9)
    scale = min(big_w * (1 - 2 * MARGIN) / (2 * half_w), big_h * (1 - 2 * MARGIN) / (2 * half_h))

    def to_screen(points: np.ndarray) -> np.ndarray:
        rel = points - centre
        return np.stack([big_w / 2 + (rel @ right - mid_x) * scale,
                         big_h / 2 - (rel @ up - mid_y) * scale], axis=-1)

    tris = scene.triangles
    if len(tris):
        screen = to_screen(tris)
        if wireframe:
            draw = ImageDraw.Draw(image)
            line = max(1, ss)
            for tri in screen:
                draw.line([tuple(p) for p in tri] + [tuple(tri[0])], fill=EDGE, width=line)
        else:
            depth = (tris - centre) @ forward
            normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
            length = np.linalg.norm(normals, axis=1, keepdims=True)
            normals = np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)
            light = -forward + 0.7 * up - 0.35 * right  # from behind the viewer's left shoulder
            light /= np.linalg.norm(light)
            shade = 0.4 + 0.6 * np.abs(normals @ light)  # two-sided: winding is not trusted here
            span = screen.max(axis=1) - screen.min(axis=1) + 1
            if float(np.prod(span, axis=1).sum()) <= _ZBUFFER_WORK * big_w * big_h:
                image, zbuffer = _shade_triangles(scene, image, screen, depth, shade)
            else:  # thousands of frame-sized triangles (no real model): far to near instead
                colours = np.clip(HULL[None, :] * shade[:, None] * 1.2, 0, 255).astype(np.uint8)
                draw = ImageDraw.Draw(image)
                for t in np.argsort(-depth.mean(axis=1), kind="stable"):
                    draw.polygon([tuple(p) for p in screen[t]], fill=tuple(int(c) for c in colours[t]))
    picture = image.reduce(ss) if ss > 1 else image

    def hidden(points: np.ndarray) -> np.ndarray:
        """Which points lie behind the drawn surface (a point set into it counts as seen)."""
        if zbuffer is None or not len(points):
            return np.zeros(len(points), bool)
        spots = np.floor(to_screen(points)).astype(np.int64)
        depths = (points - centre) @ forward
        slack = 0.02 * float(np.ptp(everything @ forward)) + 1e-9
        inside = (spots[:, 0] >= 0) & (spots[:, 0] < big_w) & (spots[:, 1] >= 0) & (spots[:, 1] < big_h)
        col, row = np.clip(spots[:, 0], 0, big_w - 1), np.clip(spots[:, 1], 0, big_h - 1)
        return inside & (depths > zbuffer[row, col] + slack)

    def at(points: np.ndarray) -> np.ndarray:
        return to_screen(points) / ss

    draw = ImageDraw.Draw(picture)
    if labels:
        for (x, y), behind in zip(at(scene.sprites), hidden(scene.sprites)):
            r = 3
            shape = [(x, y - r), (x + r, y), (x, y + r), (x - r, y)]
            draw.polygon(shape, outline=SPRITE) if behind else draw.polygon(shape, fill=SPRITE, outline=(120, 90, 0))
        font = _font()
        for (x, y), behind, name in zip(at(scene.emitters), hidden(scene.emitters), scene.emitter_names):
            box = [x - 3, y - 3, x + 3, y + 3]
            draw.rectangle(box, outline=EMITTER) if behind else draw.rectangle(box, fill=EMITTER, outline=(110, 50, 0))
            draw.text((x + 6, y - 5), name, fill=EMITTER, font=font)
    if hardpoints or labels:
        spots = at(scene.hardpoints)
        if labels and len(spots):
            ends = at(scene.hardpoints + _arrow_lengths(scene, scale / ss) * scene.facings)
            for (x, y), (ex, ey) in zip(spots, ends):
                _arrow(draw, x, y, ex, ey)
        for (x, y), behind in zip(spots, hidden(scene.hardpoints)):
            box = [x - 3, y - 3, x + 3, y + 3]
            if behind:  # behind the hull: a ring, so it is not mistaken for a point in front
                draw.ellipse(box, outline=HARDPOINT, width=1)
            else:
                draw.ellipse(box, fill=HARDPOINT, outline=(90, 0, 0))
        if labels:
            font = _font()
            for (x, y), name in zip(spots, scene.hardpoint_names):
                draw.text((x + 6, y - 5), name, fill=LABEL, font=font)
    return picture


ARROW = 18.0
"""Length in pixels of a hardpoint's facing arrow when the facing lies in the picture plane."""


def _arrow_lengths(scene: Scene, pixels_per_unit: float) -> np.ndarray:
    """World lengths that make each facing arrow :data:`ARROW` pixels at most."""
    norms = np.linalg.norm(scene.facings, axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        length = np.where(norms > 0, ARROW / (pixels_per_unit * norms), 0.0)
    return np.nan_to_num(length)


def _arrow(draw: "ImageDraw.ImageDraw", x: float, y: float, ex: float, ey: float) -> None:
    draw.line([(x, y), (ex, ey)], fill=HARDPOINT, width=1)
    dx, dy = ex - x, ey - y
    length = math.hypot(dx, dy)
    if length < 4:
        return
    ux, uy = dx / length, dy / length
    head = 4.0
    left = (ex - head * ux + head * 0.6 * uy, ey - head * uy - head * 0.6 * ux)
    right = (ex - head * ux - head * 0.6 * uy, ey - head * uy + head * 0.6 * ux)
    draw.polygon([(ex, ey), left, right], fill=HARDPOINT)


def _font():
    """Pillow's built-in font (one font per Pillow build, no system font looked up)."""
    return ImageFont.load_default()


def encode(image: "Image.Image", suffix: str = ".png") -> bytes:
    """The picture in the format a file suffix names (:data:`PICTURE_FORMATS`)."""
    try:
        kind = PICTURE_FORMATS[suffix.lower()]
    except KeyError:
        raise SodError(f"cannot write {suffix or 'suffix-less'} pictures: use one of "
                         f"{', '.join(PICTURE_FORMATS)}") from None
    out = io.BytesIO()
    options = {"optimize": False} if kind == "PNG" else {"quality": 92} if kind == "JPEG" else {}
    image.save(out, format=kind, **options)
    return out.getvalue()


def render_png(sod: Sod, **options) -> bytes:
    """:func:`render` as PNG bytes (the same model and options give the same bytes)."""
    return encode(render(sod, **options), ".png")


LABEL = (40, 40, 40)
"""The colour of a level sheet's labels."""


def levels_sheet(sod: Sod, *, source: Sod | None = None, size: tuple[int, int] = (400, 300),
                 view: View = DEFAULT_VIEW, textures: TextureFolder | None = None,
                 hardpoints: bool = False) -> "Image.Image":
    """One picture of a model's levels of detail side by side, most detailed first, each
    ``size`` and labelled with its name and triangles; ``source`` (the model they were made
    from) first, where given. A model without levels is one panel."""
    from ..semantics.scene import lod_levels

    numbers = sorted(lod_levels(sod), reverse=True)
    panels: list[tuple[str, Sod, LodChoice]] = [("source", source, "best")] if source is not None else []
    panels += [(f"lod{n}", sod, n) for n in numbers] or [("model", sod, "best")]
    pictures = []
    for label, model, lod in panels:
        scene = collect(model, lod=lod, textures=textures)
        picture = render(model, size=size, view=view, hardpoints=hardpoints, scene=scene)
        ImageDraw.Draw(picture).text((8, 6), f"{label}: {len(scene.triangles)} triangles", fill=LABEL, font=_font())
        pictures.append(picture)
    sheet = Image.new("RGB", (size[0] * len(pictures), size[1]), BACKGROUND)
    for k, picture in enumerate(pictures):
        sheet.paste(picture, (k * size[0], 0))
    return sheet
