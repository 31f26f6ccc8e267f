"""The frame change between the game and Blender, both directions, in numpy alone.

SOD is Y up and left-handed (rows right, up, front, position, for row vectors); Blender is Z up
and right-handed (4x4 matrices for column vectors). A SOD point ``(x, y, z)`` is the Blender
point ``(-x, -z, y)``: the mirror the glTF export makes, then glTF's Y up turned to Blender's
Z up, so a ship imported here stands as it does through the glTF path. The change only
permutes and negates, so positions go both ways bit for bit (a float32 negated twice is
itself, NaN payloads and ``-0.0`` included); corner order is kept, which turns the game's
clockwise fronts into Blender's counter-clockwise ones.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FRAME", "to_blender_points", "to_sod_points", "to_blender_matrix", "to_sod_matrix",
           "to_blender_uv", "to_sod_uv"]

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
