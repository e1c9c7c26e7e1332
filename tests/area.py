"""Exact area coverage of triangles over a pixel grid, in float64 (the reference of the
anti-aliasing tests): each pixel's covered fraction is the area of the triangle clipped
against the pixel's unit square. Pixel (x, y) is the square [x, x + 1] x [y, y + 1] in
pixel coordinates (x right, y down), whose centre is (x + 0.5, y + 0.5)."""

from __future__ import annotations

import numpy as np


def _clip(poly: list[tuple[float, float]], axis: int, bound: float, keep_below: bool) -> list[tuple[float, float]]:
    """Sutherland-Hodgman against the half-plane p[axis] <= bound (or >= bound)."""
    def inside(p):
        return p[axis] <= bound if keep_below else p[axis] >= bound

    out = []
    for i, p in enumerate(poly):
        q = poly[i - 1]
        if inside(p) != inside(q):
            t = (bound - q[axis]) / (p[axis] - q[axis])
            out.append((q[0] + t * (p[0] - q[0]), q[1] + t * (p[1] - q[1])))
        if inside(p):
            out.append(p)
    return out


def _area(poly: list[tuple[float, float]]) -> float:
    if len(poly) < 3:
        return 0.0
    a = np.asarray(poly)
    return 0.5 * abs(float(np.dot(a[:, 0], np.roll(a[:, 1], -1)) - np.dot(a[:, 1], np.roll(a[:, 0], -1))))


def polygon_coverage(polygon: np.ndarray, width: int, height: int) -> np.ndarray:
    """(height, width) float64: the fraction of each pixel a convex polygon ((K, 2) pixel
    coordinates, either winding) covers."""
    pts = [tuple(map(float, p)) for p in np.asarray(polygon, dtype=np.float64)]
    cov = np.zeros((height, width))
    lo = np.floor(np.min(polygon, axis=0)).astype(int)
    hi = np.ceil(np.max(polygon, axis=0)).astype(int)
    for y in range(max(lo[1], 0), min(hi[1], height)):
        row = _clip(_clip(pts, 1, y, False), 1, y + 1, True)
        if len(row) < 3:
            continue
        for x in range(max(lo[0], 0), min(hi[0], width)):
            cov[y, x] = _area(_clip(_clip(row, 0, x, False), 0, x + 1, True))
    return cov


def sample_coverage(polygon: np.ndarray, width: int, height: int, offsets: np.ndarray) -> np.ndarray:
    """(height, width) float64: the fraction of the sample points (pixel corner + each of the
    (N, 2) ``offsets`` in [0, 1)) inside a convex polygon, edges counting as inside: what a
    rasterizer with that sample pattern gives, up to its fill rule."""
    poly = np.asarray(polygon, dtype=np.float64)
    if _signed_area(poly) < 0:
        poly = poly[::-1]
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float64)
    hits = np.zeros((height, width))
    for ox, oy in np.asarray(offsets, dtype=np.float64):
        px, py = xs + ox, ys + oy
        inside = np.ones_like(px, dtype=bool)
        for i in range(len(poly)):
            (ax, ay), (bx, by) = poly[i], poly[(i + 1) % len(poly)]
            inside &= (bx - ax) * (py - ay) - (by - ay) * (px - ax) >= 0
        hits += inside
    return hits / len(offsets)


def _signed_area(poly: np.ndarray) -> float:
    return 0.5 * float(np.dot(poly[:, 0], np.roll(poly[:, 1], -1)) - np.dot(poly[:, 1], np.roll(poly[:, 0], -1)))
