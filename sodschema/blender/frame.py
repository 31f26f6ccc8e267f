"""The frame change between the game and Blender, both directions, without Blender (numpy,
and the scene layer's reading of a transform).

SOD is Y up and left-handed (rows right, up, front, position, for row vectors); Blender is Z up
and right-handed (4x4 matrices for column vectors). A SOD point ``(x, y, z)`` is the Blender
point ``(-x, -z, y)``: the mirror the glTF export makes, then glTF's Y up turned to Blender's
Z up, so a ship imported here stands as it does through the glTF path. The change only
permutes and negates, so positions go both ways bit for bit (a float32 negated twice is
itself, NaN payloads and ``-0.0`` included); corner order is kept, which turns the game's
clockwise fronts into Blender's counter-clockwise ones. A node's transform and a matrix key
as Blender holds them (:func:`blender_matrix`, :func:`key_values`) are here because the import
makes them and the export checks them.
"""

from __future__ import annotations

import numpy as np

from sodschema.semantics.scene import matrix4

__all__ = ["FRAME", "to_blender_points", "to_sod_points", "to_blender_matrix", "to_sod_matrix",
           "to_blender_uv", "to_sod_uv", "blender_matrix", "key_values", "decompose"]

FRAME = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""SOD to Blender, for column vectors: ``blender = FRAME @ sod``."""

_FRAME4 = np.eye(4)
_FRAME4[:3, :3] = FRAME


def to_blender_points(points: np.ndarray) -> np.ndarray:
    """SOD positions ``(n, 3)`` as Blender positions, float32, exactly."""
    p = np.asarray(points, dtype="<f4").reshape(-1, 3)
    return np.ascontiguousarray(np.stack([-p[:, 0], -p[:, 2], p[:, 1]], axis=1), dtype=np.float32)


def to_sod_points(points: np.ndarray) -> np.ndarray:
    """Blender positions ``(n, 3)`` as SOD positions, ``<f4``, exactly (the inverse of
    :func:`to_blender_points`)."""
    p = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    return np.ascontiguousarray(np.stack([-p[:, 0], p[:, 2], -p[:, 1]], axis=1), dtype="<f4")


def to_blender_matrix(rows: np.ndarray) -> np.ndarray:
    """A SOD row-vector 4x4 (``[x y z 1] @ rows``) as a Blender 4x4 for column vectors."""
    return _FRAME4 @ np.asarray(rows, dtype=np.float64).T @ _FRAME4.T


def to_sod_matrix(matrix: np.ndarray) -> np.ndarray:
    """A Blender 4x4 as the SOD MATRIX34 (rows right, up, front, position), float64."""
    rows = (_FRAME4.T @ np.asarray(matrix, dtype=np.float64) @ _FRAME4).T
    return rows[:, :3]


def to_blender_uv(texcoords: np.ndarray) -> np.ndarray:
    """SOD texture coordinates (v down, as the game's textures are stored) as Blender's (v up)."""
    t = np.asarray(texcoords, dtype=np.float32).reshape(-1, 2)
    return np.ascontiguousarray(np.stack([t[:, 0], np.float32(1.0) - t[:, 1]], axis=1), dtype=np.float32)


def to_sod_uv(uv: np.ndarray) -> np.ndarray:
    """Blender texture coordinates as SOD ones (the inverse of :func:`to_blender_uv`, exact up
    to float32 rounding of ``1 - v``)."""
    t = np.asarray(uv, dtype=np.float32).reshape(-1, 2)
    return np.ascontiguousarray(np.stack([t[:, 0], np.float32(1.0) - t[:, 1]], axis=1), dtype="<f4")


def blender_matrix(local_transform: np.ndarray) -> np.ndarray:
    """A node's transform (or a matrix key) as a Blender 4x4 for column vectors, float64: the
    scene layer's reading of it (:func:`~sodschema.semantics.scene.matrix4`) in Blender's frame."""
    return to_blender_matrix(matrix4(local_transform))


def decompose(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A Blender 4x4 as location, rotation quaternion ``(w, x, y, z)`` and scale, as Blender
    splits a matrix: the scale is the length of each axis (all three negated where the axes
    mirror), the rotation that of the axes over their lengths, its ``w`` not negative.

    >>> [v.tolist() for v in decompose(np.diag([2.0, 3.0, 4.0, 1.0]))]
    [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [2.0, 3.0, 4.0]]
    """
    m = np.asarray(matrix, dtype=np.float64)
    axes = m[:3, :3]
    size = np.linalg.norm(axes, axis=0)
    rot = np.divide(axes, size, out=np.zeros_like(axes), where=size > 0)
    if np.linalg.det(rot) < 0:
        rot, size = -rot, -size
    return m[:3, 3].copy(), _quaternion(rot), size


def _quaternion(r: np.ndarray) -> np.ndarray:
    """The unit quaternion ``(w, x, y, z)`` of a rotation matrix (the largest of its four
    candidates, for precision), ``w >= 0``; the identity for a matrix of no rotation at all."""
    trace = r[0, 0] + r[1, 1] + r[2, 2]
    candidates = (trace, r[0, 0], r[1, 1], r[2, 2])
    k = int(np.argmax(candidates))
    if k == 0:
        s = np.sqrt(max(trace + 1.0, 0.0)) * 2
        q = [s / 4, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s] if s else [1.0, 0, 0, 0]
    else:
        i, j, n = [(0, 1, 2), (1, 2, 0), (2, 0, 1)][k - 1]
        s = np.sqrt(max(1.0 + r[i, i] - r[j, j] - r[n, n], 0.0)) * 2
        if not s:
            return np.array([1.0, 0.0, 0.0, 0.0])
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (r[n, j] - r[j, n]) / s
        q[1 + i] = s / 4
        q[1 + j] = (r[j, i] + r[i, j]) / s
        q[1 + n] = (r[n, i] + r[i, n]) / s
    out = np.array(q, dtype=np.float64)
    length = np.linalg.norm(out)
    if not np.isfinite(length) or length == 0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    out /= length
    return -out if out[0] < 0 else out


def key_values(key: np.ndarray) -> np.ndarray:
    """A matrix key as Blender's keyframe values: location, quaternion rotation, scale (float32,
    as keyframes hold them). The import keys them; the export keeps a key whose keyframes still
    hold them.

    >>> key_values(np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 2, 3]], dtype="<f4")).tolist()
    [-1.0, -3.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0]
    """
    location, rotation, size = decompose(blender_matrix(key))
    return np.array([*location, *rotation, *size], dtype=np.float32)
