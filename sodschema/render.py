"""A preview picture of a SOD model: a small software rasteriser (numpy and Pillow, no GPU).

Needs the ``render`` extra (``pip install sodschema[render]``: Pillow).

What is drawn: the meshes of the most detailed level of detail (:func:`~sodschema.scene.most_detailed`),
placed by their world matrices, with a depth buffer and two-sided Lambert shading (or, with
``wireframe``, every triangle edge); meshes whose texture material is ``additive`` are glows
and are left out. Hardpoints are marked with small red dots drawn on top, as rings where the
hull hides them. The picture is fitted
to the frame with a margin, on a plain background, and rendered at ``supersample`` times the
size and then box-filtered down, so edges are smooth and the result depends on nothing but the
model and the options (the same input gives the same PNG bytes). A model whose triangles
would cost the depth buffer more than :data:`_ZBUFFER_WORK` picture-fulls of pixel tests (no
real one comes near) is painted far to near instead, so hostile input cannot take hours.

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
from dataclasses import dataclass

import numpy as np

from .model import Sod
from .scene import Role, blending, group_triangles, most_detailed, node_role, world_matrices

try:
    from PIL import Image, ImageDraw
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError("sodschema.render needs Pillow: pip install 'sodschema[render]'") from exc

__all__ = ["View", "VIEWS", "DEFAULT_VIEW", "parse_view", "parse_size", "Scene", "collect", "render", "render_png"]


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

_FRAGMENT_BUDGET = 1 << 20  # pixels tested per rasteriser batch (memory, not speed)
_SMALL = 32  # bounding boxes up to this many pixels a side are rasterised in batches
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
        raise ValueError(f"view {text!r}: use one of {', '.join(VIEWS)} or AZIMUTH,ELEVATION in degrees")
    azimuth, elevation = float(match.group(1)), float(match.group(2))
    if not -90.0 <= elevation <= 90.0:
        raise ValueError(f"view {text!r}: the elevation must be between -90 and 90 degrees")
    return View(azimuth, elevation)


def parse_size(text: str) -> tuple[int, int]:
    """``(width, height)`` from ``WxH`` (each 16 to :data:`MAX_SIDE` pixels)."""
    match = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", text)
    if not match:
        raise ValueError(f"size {text!r}: use WIDTHxHEIGHT, for example 800x600")
    width, height = int(match.group(1)), int(match.group(2))
    if not (16 <= width <= MAX_SIDE and 16 <= height <= MAX_SIDE):
        raise ValueError(f"size {text!r}: each side must be 16 to {MAX_SIDE} pixels")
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


def collect(sod: Sod) -> Scene:
    """The triangles of the most detailed LOD and the hardpoints, in world space.

    Faces that :func:`~sodschema.scene.group_triangles` leaves out (indices out of range,
    non-finite vertices) are not drawn, nor triangles a transform sends to infinity.
    """
    kept = set(most_detailed(sod))
    world = world_matrices(sod)
    mirror = np.array([-1.0, 1.0, 1.0])
    parts: list[np.ndarray] = []
    hardpoints: list[np.ndarray] = []
    meshes = 0
    for root in sod.tree():
        for _, tree_node in root.walk():
            index, node = tree_node.index, tree_node.node
            if index not in kept:
                continue
            m = world[index]
            if node.mesh is not None and blending(node.mesh) != "additive":
                drawn = False
                for group in node.mesh.vertex_lighting_groups:
                    tris = group_triangles(node.mesh, group)
                    if not len(tris.indices):
                        continue
                    points = tris.positions.astype(np.float64) @ m[:3, :3] + m[3, :3]
                    parts.append(points[tris.indices.astype(np.int64)] * mirror)
                    drawn = True
                meshes += drawn
            elif node_role(tree_node) == Role.HARDPOINT:
                hardpoints.append(m[3, :3] * mirror)
    triangles = np.concatenate(parts) if parts else np.zeros((0, 3, 3))
    with np.errstate(invalid="ignore"):
        triangles = triangles[np.all(np.isfinite(triangles), axis=(1, 2))]
    spots = np.array(hardpoints).reshape(-1, 3)
    spots = spots[np.all(np.isfinite(spots), axis=1)]
    return Scene(triangles, spots, meshes)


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


def _rasterise(screen: np.ndarray, depth: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """For each pixel, the index of the nearest triangle covering its centre (or -1), and its depth.

    ``screen`` is ``(n, 3, 2)`` pixel coordinates, ``depth`` ``(n, 3)`` (smaller is nearer).
    Small triangles are grouped by the power-of-two width and height of their bounding box
    and tested in batches against a stencil of that size; large ones one at a time against
    their own bounding box. All the per-pixel work is numpy.
    """
    zbuffer = np.full(width * height, np.inf)
    owner = np.full(width * height, -1, dtype=np.int64)
    a, b, c = screen[:, 0], screen[:, 1], screen[:, 2]
    area = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    lo = np.floor(screen.min(axis=1)).astype(np.int64)
    hi = np.floor(screen.max(axis=1)).astype(np.int64)
    visible = (np.abs(area) > 1e-12) & (hi[:, 0] >= 0) & (hi[:, 1] >= 0) & (lo[:, 0] < width) & (lo[:, 1] < height)
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, [width - 1, height - 1])
    extent = np.maximum(hi - lo + 1, 1)
    stencil = (1 << np.ceil(np.log2(extent)).astype(np.int64))
    small = visible & (extent.max(axis=1) <= _SMALL)

    def draw(t: np.ndarray, sw: int, sh: int) -> None:
        px = lo[t, 0, None, None] + np.arange(sw)[None, None, :] + 0.5
        py = lo[t, 1, None, None] + np.arange(sh)[None, :, None] + 0.5

        def edge(p: np.ndarray, q: np.ndarray) -> np.ndarray:
            return ((q[:, 0, None, None] - p[:, 0, None, None]) * (py - p[:, 1, None, None])
                    - (q[:, 1, None, None] - p[:, 1, None, None]) * (px - p[:, 0, None, None]))

        inv = 1.0 / area[t, None, None]
        w0, w1, w2 = edge(b[t], c[t]) * inv, edge(c[t], a[t]) * inv, edge(a[t], b[t]) * inv
        inside = (w0 >= 0) & (w1 >= 0) & (w2 >= 0) & (px < width) & (py < height)
        which, row, col = np.nonzero(inside)
        if not len(which):
            return
        d = depth[t]
        z = (w0 * d[:, 0, None, None] + w1 * d[:, 1, None, None] + w2 * d[:, 2, None, None])[which, row, col]
        pixel = (lo[t[which], 1] + row) * width + lo[t[which], 0] + col
        order = np.lexsort((z, pixel))  # nearest first within each pixel
        pixel, z, tri = pixel[order], z[order], t[which][order]
        first = np.ones(len(pixel), bool)
        first[1:] = pixel[1:] != pixel[:-1]
        pixel, z, tri = pixel[first], z[first], tri[first]
        nearer = z < zbuffer[pixel]
        zbuffer[pixel[nearer]] = z[nearer]
        owner[pixel[nearer]] = tri[nearer]

    for sw, sh in np.unique(stencil[small], axis=0) if small.any() else []:
        chosen = np.flatnonzero(small & (stencil[:, 0] == sw) & (stencil[:, 1] == sh))
        batch = max(1, _FRAGMENT_BUDGET // int(sw * sh))
        for start in range(0, len(chosen), batch):
            draw(chosen[start:start + batch], int(sw), int(sh))
    for t in np.flatnonzero(visible & ~small):
        draw(np.array([t]), int(extent[t, 0]), int(extent[t, 1]))
    return owner.reshape(height, width), zbuffer.reshape(height, width)


def render(sod: Sod, *, size: tuple[int, int] = (800, 600), view: View = DEFAULT_VIEW, wireframe: bool = False,
           hardpoints: bool = True, supersample: int = 2) -> "Image.Image":
    """A preview of ``sod`` as an RGB Pillow image of ``size`` (width, height).

    A model with nothing to draw gives the plain background (with its hardpoints, if any).
    """
    width, height = size
    if not (1 <= width <= MAX_SIDE and 1 <= height <= MAX_SIDE):
        raise ValueError(f"size {width}x{height}: each side must be 1 to {MAX_SIDE} pixels")
    ss = max(1, int(supersample))
    big_w, big_h = width * ss, height * ss
    scene = collect(sod)
    right, up, forward = _camera(view)
    corners = scene.triangles.reshape(-1, 3)
    everything = np.concatenate([corners, scene.hardpoints]) if hardpoints else corners
    image = Image.new("RGB", (big_w, big_h), BACKGROUND)
    zbuffer = None
    if len(everything):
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
                colours = np.clip(HULL[None, :] * shade[:, None] * 1.2, 0, 255).astype(np.uint8)
                span = screen.max(axis=1) - screen.min(axis=1) + 1
                if float(np.prod(span, axis=1).sum()) <= _ZBUFFER_WORK * big_w * big_h:
                    owner, zbuffer = _rasterise(screen, depth, big_w, big_h)
                    pixels = np.asarray(image).copy()
                    covered = owner >= 0
                    pixels[covered] = colours[owner[covered]]
                    image = Image.fromarray(pixels, "RGB")
                else:  # thousands of frame-sized triangles (no real model): far to near instead
                    draw = ImageDraw.Draw(image)
                    for t in np.argsort(-depth.mean(axis=1), kind="stable"):
                        draw.polygon([tuple(p) for p in screen[t]], fill=tuple(int(c) for c in colours[t]))
        if hardpoints and len(scene.hardpoints):
            draw = ImageDraw.Draw(image)
            radius = 3 * ss
            spots = to_screen(scene.hardpoints)
            depths = (scene.hardpoints - centre) @ forward
            slack = 0.02 * float(np.ptp(everything @ forward)) + 1e-9  # points set into the surface count as seen
            for (x, y), d in zip(spots, depths):
                col, row = int(math.floor(x)), int(math.floor(y))
                hidden = (zbuffer is not None and 0 <= row < big_h and 0 <= col < big_w
                          and d > zbuffer[row, col] + slack)
                box = [x - radius, y - radius, x + radius, y + radius]
                if hidden:  # behind the hull: a ring, so it is not mistaken for a point in front
                    draw.ellipse(box, outline=HARDPOINT, width=max(1, ss))
                else:
                    draw.ellipse(box, fill=HARDPOINT, outline=(90, 0, 0))
    return image.reduce(ss) if ss > 1 else image


def render_png(sod: Sod, **options) -> bytes:
    """:func:`render` as PNG bytes (the same model and options give the same bytes)."""
    out = io.BytesIO()
    render(sod, **options).save(out, format="PNG", optimize=False)
    return out.getvalue()
