"""4x4 affine transforms for column vectors (``p' = M @ p``), right-handed, angles in degrees."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def translate(x: float, y: float, z: float) -> np.ndarray:
    """Translation by (x, y, z)."""
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def scale(x: float, y: float | None = None, z: float | None = None) -> np.ndarray:
    """Scaling; one argument scales uniformly."""
    y = x if y is None else y
    z = x if z is None else z
    return np.diag([x, y, z, 1.0])


def rotate(axis: ArrayLike, angle: float) -> np.ndarray:
    """Rotation by ``angle`` degrees about ``axis`` (counter-clockwise looking down the axis)."""
    a = np.asarray(axis, dtype=np.float64)
    n = np.linalg.norm(a)
    if not np.isfinite(n) or n == 0.0:
        raise ValueError(f"rotation axis must be a finite non-zero vector, got {axis!r}")
    x, y, z = a / n
    t = np.radians(angle)
    c, s = np.cos(t), np.sin(t)
    k = 1.0 - c
    m = np.eye(4)
    m[:3, :3] = [
        [c + x * x * k, x * y * k - z * s, x * z * k + y * s],
        [y * x * k + z * s, c + y * y * k, y * z * k - x * s],
        [z * x * k - y * s, z * y * k + x * s, c + z * z * k],
    ]
    return m


def rotate_x(angle: float) -> np.ndarray:
    """Rotation about +x by ``angle`` degrees."""
    return rotate((1, 0, 0), angle)


def rotate_y(angle: float) -> np.ndarray:
    """Rotation about +y by ``angle`` degrees."""
    return rotate((0, 1, 0), angle)


def rotate_z(angle: float) -> np.ndarray:
    """Rotation about +z by ``angle`` degrees."""
    return rotate((0, 0, 1), angle)
