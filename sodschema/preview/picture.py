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
from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from ..format.model import Sod
from ..semantics.scene import LodChoice
from ..base.errors import SodError
from ..base.outputs import PICTURE_FORMATS
from ..game.texturefiles import TextureFolder
from .previewscene import Scene, collect
from .raster import HULL, shade_triangles as _shade_triangles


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
EDGE = (40, 52, 70)
HARDPOINT = (220, 30, 30)
MARGIN = 0.06
"""Fraction of the picture's smaller side kept free around the model."""
MAX_SIDE = 8192

SPRITE = (235, 190, 20)
EMITTER = (240, 120, 20)
LABEL = (40, 40, 40)
"""The colour of the labels: hardpoint names and a level sheet's captions."""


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
