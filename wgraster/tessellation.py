"""Topology of geometric displacement: each triangle of a displaced mesh becomes level^2
sub-triangles on a barycentric grid. The host builds this fixed pattern once; the
``tessellate`` pass computes the grid vertices and moves them along the normal."""

from __future__ import annotations

from functools import cache

import numpy as np

MAX_LEVEL = 64


@cache
def pattern(level: int) -> tuple[np.ndarray, np.ndarray]:
    """Grid points (i, j) (barycentric weights ((L-i-j)/L, i/L, j/L)) and the sub-triangles,
    wound like their parent, as indices into the points."""
    ij = np.array([(i, j) for j in range(level + 1) for i in range(level + 1 - j)], np.int64)
    index = {tuple(p): k for k, p in enumerate(ij)}
    faces = []
    for j in range(level):
        for i in range(level - j):
            faces.append((index[i, j], index[i + 1, j], index[i, j + 1]))
            if i + j + 1 < level:
                faces.append((index[i + 1, j], index[i + 1, j + 1], index[i, j + 1]))
    return ij, np.array(faces, np.int64)


def tessellate(faces: np.ndarray, level: int, source_base: int, vertex_base: int) -> tuple[np.ndarray, np.ndarray]:
    """For parent triangles ``faces`` (indices into the tessellation source vertices, offset by
    ``source_base``): one row (a, b, c, i | j << 10 | level << 20) per generated vertex, and
    the generated faces (offset by ``vertex_base``)."""
    ij, sub = pattern(level)
    t = len(faces)
    k = len(ij)
    rows = np.zeros((t, k, 4), np.uint32)
    rows[..., :3] = (faces.astype(np.int64) + source_base)[:, None, :]
    rows[..., 3] = (ij[:, 0] | (ij[:, 1] << 10) | (level << 20))[None, :]
    out = (np.arange(t)[:, None, None] * k + sub[None]) + vertex_base
    return rows.reshape(-1, 4), out.reshape(-1, 3).astype(np.uint32)
