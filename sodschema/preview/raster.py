"""The rasteriser of the preview (:mod:`sodschema.preview.picture`): the pixels each triangle
covers, the depth test, textures sampled the way the game samples them (nearest texel,
wrapping, V from the image's top), two-sided shading, and blended layers and glows composed
over the opaque picture.
"""

from __future__ import annotations

import numpy as np
from PIL import Image

from .previewscene import BLENDED as _BLEND, CUTOUT as _CUTOUT, GLOWING as _GLOW, OPAQUE as _OPAQUE, Scene

__all__ = ["HULL", "GLOW", "shade_triangles"]

HULL = np.array([150.0, 163.0, 184.0])
"""The colour of the untextured hull."""
GLOW = np.array([70.0, 80.0, 95.0])
"""What an untextured glow adds."""

_LAYERS = 32
"""Most blended layers composed in one pixel (the nearest; a made-up model may stack thousands)."""
_FRAGMENT_BUDGET = 1 << 20  # pixels per rasteriser batch (memory, not speed)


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


def shade_triangles(scene: Scene, image: "Image.Image", screen: np.ndarray, depth: np.ndarray,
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

