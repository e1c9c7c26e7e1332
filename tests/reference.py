"""NumPy twin of the coverage rules of setup.wgsl / raster_tile.wgsl, for tests only.

Same rules as the kernels: snap to 1/256 px with floor(x * 256 + 0.5) in float32, pixel
centres at (x + 0.5, y + 0.5), 64-bit integer edge functions, top-left bias, depth from
the same float32 formula, nearest (depth bits, triangle id) wins. Triangles that would need
clipping (near plane or guard band) are clipped in float64 here, so only clipping-free
inputs are bit-exact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

F = np.float32
GUARD_PX = 16384.0


@dataclass
class Coverage:
    ids: np.ndarray     # (H, W) int64 winning triangle index, -1 background
    count: np.ndarray   # (H, W) how many triangles cover each pixel centre
    depth: np.ndarray   # (H, W) float32 NDC depth of the winner, inf background


def snap(ndc: np.ndarray, width: int, height: int) -> np.ndarray:
    ndc = ndc.astype(F)
    sx = (ndc[..., 0] * F(0.5) + F(0.5)) * F(width)
    sy = (F(0.5) - ndc[..., 1] * F(0.5)) * F(height)
    return np.floor(np.stack([sx, sy], -1) * F(256) + F(0.5)).astype(np.int64)


def edge(a: np.ndarray, b: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    return (b[..., 0] - a[..., 0]) * (py - a[..., 1]) - (b[..., 1] - a[..., 1]) * (px - a[..., 0])


def bias(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    return np.where((dy < 0) | ((dy == 0) & (dx > 0)), 0, 1)


def _plane_dists(v: np.ndarray, gx: float, gy: float) -> np.ndarray:
    x, y, z, w = v[..., 0], v[..., 1], v[..., 2], v[..., 3]
    return np.stack([z, gx * w - x, gx * w + x, gy * w - y, gy * w + y], -1)


def _clip_polygon(tri: np.ndarray, gx: float, gy: float) -> list[np.ndarray]:
    poly = [p.astype(np.float64) for p in tri]
    for k in range(5):
        out = []
        for i in range(len(poly)):
            a, b = poly[i], poly[(i + 1) % len(poly)]
            da, db = _plane_dists(a, gx, gy)[k], _plane_dists(b, gx, gy)[k]
            if da >= 0:
                out.append(a)
            if (da >= 0) != (db >= 0):
                out.append(a + da / (da - db) * (b - a) if da >= 0 else b + db / (db - da) * (a - b))
        poly = out
        if len(poly) < 3:
            return []
    return [np.stack([poly[0], poly[j - 1], poly[j]]) for j in range(2, len(poly))]


def prepare(clip: np.ndarray, width: int, height: int, cull_back: np.ndarray | None = None,
            shift: tuple[int, int] = (0, 0)):
    """Frustum reject, clip, snap (then subtract ``shift``, in 1/256 px: the raster view of an
    anti-aliasing sample), cull. Returns (v (K,3,2) int64 wound area > 0, z (K,3) float32,
    area (K,) int64, id (K,))."""
    clip = np.asarray(clip, dtype=F)
    n = len(clip)
    cull = np.zeros(n, bool) if cull_back is None else np.asarray(cull_back, bool)
    x, y, z, w = (clip[..., i] for i in range(4))
    bits = ((x > w) * 1 | (x < -w) * 2 | (y > w) * 4 | (y < -w) * 8 | (z < 0) * 16 | (z > w) * 32)
    keep = (bits[:, 0] & bits[:, 1] & bits[:, 2]) == 0
    gx, gy = 2 * GUARD_PX / width, 2 * GUARD_PX / height
    needs = np.any(_plane_dists(clip, gx, gy) < 0, axis=(1, 2)) & keep
    tris, ids = [clip[keep & ~needs]], [np.flatnonzero(keep & ~needs)]
    for t in np.flatnonzero(needs):
        pieces = _clip_polygon(clip[t], gx, gy)
        if pieces:
            tris.append(np.stack(pieces).astype(F))
            ids.append(np.full(len(pieces), t))
    tri = np.concatenate(tris) if tris else np.zeros((0, 3, 4), F)
    tid = np.concatenate(ids)
    v = snap(tri[..., :2] / tri[..., 3:4], width, height) - np.asarray(shift, np.int64)
    zz = (tri[..., 2] / tri[..., 3]).astype(F)
    area = edge(v[:, 0], v[:, 1], v[:, 2, 0], v[:, 2, 1])
    ok = (area != 0) & ~((area > 0) & cull[tid])
    v, zz, area, tid = v[ok], zz[ok], area[ok], tid[ok]
    flip = area < 0
    v[flip] = v[flip][:, [0, 2, 1]]
    zz[flip] = zz[flip][:, [0, 2, 1]]
    return v, zz, np.abs(area), tid


def _fragments(v, z, area, tid, px, py, valid):
    """Covered fragments among candidate pixels (px, py) per triangle (broadcast)."""
    cx, cy = px * 256 + 128, py * 256 + 128
    v0, v1, v2 = (v[:, k][:, None, :] for k in range(3))
    e0 = edge(v1, v2, cx, cy) - bias(v1, v2)
    e1u = edge(v2, v0, cx, cy)
    e2u = edge(v0, v1, cx, cy)
    inside = valid & (e0 >= 0) & (e1u - bias(v2, v0) >= 0) & (e2u - bias(v0, v1) >= 0)
    inv = (F(1) / area.astype(F))[:, None]
    z0, z1, z2 = (z[:, k][:, None] for k in range(3))
    d = z0 + (e1u.astype(F) * (z1 - z0) + e2u.astype(F) * (z2 - z0)) * inv
    d = np.maximum(d, F(0))
    inside &= d <= F(1)
    t = np.broadcast_to(tid[:, None], inside.shape)
    return px[inside], py[inside], d[inside], t[inside]


def rasterize(clip: np.ndarray, width: int, height: int,
              cull_back: np.ndarray | None = None, shift: tuple[int, int] = (0, 0)) -> Coverage:
    """Reference visibility of triangles given as (T, 3, 4) clip-space vertices, at the pixel
    centres or, with ``shift`` (a sample position minus the pixel centre, samples.PATTERNS), at
    one anti-aliasing sample of each pixel."""
    v, z, area, tid = prepare(clip, width, height, cull_back, shift)
    lo, hi = v.min(1), v.max(1)
    pmin = np.maximum((lo + 127) >> 8, 0)
    pmax = np.minimum((hi - 128) >> 8, np.array([width - 1, height - 1]))
    ok = np.all(pmin <= pmax, axis=1)
    v, z, area, tid, pmin, pmax = v[ok], z[ok], area[ok], tid[ok], pmin[ok], pmax[ok]
    ext = pmax - pmin + 1
    small = np.all(ext <= 16, axis=1)
    parts = []
    if small.any():
        s = small
        oy, ox = np.mgrid[0:16, 0:16]
        ox, oy = ox.ravel()[None, :], oy.ravel()[None, :]
        px = pmin[s, 0:1] + ox
        py = pmin[s, 1:2] + oy
        valid = (px <= pmax[s, 0:1]) & (py <= pmax[s, 1:2])
        parts.append(_fragments(v[s], z[s], area[s], tid[s], px, py, valid))
    for i in np.flatnonzero(~small):
        yy, xx = np.mgrid[pmin[i, 1]:pmax[i, 1] + 1, pmin[i, 0]:pmax[i, 0] + 1]
        px, py = xx.ravel()[None, :], yy.ravel()[None, :]
        parts.append(_fragments(v[i:i + 1], z[i:i + 1], area[i:i + 1], tid[i:i + 1], px, py,
                                np.ones_like(px, bool)))
    best = np.full(width * height, np.iinfo(np.uint64).max, np.uint64)
    count = np.zeros(width * height, np.int64)
    for px, py, d, t in parts:
        pix = py * width + px
        bits = np.where(d <= 0, np.uint32(0), d.view(np.uint32)).astype(np.uint64)
        key = (bits << np.uint64(32)) | t.astype(np.uint64)
        np.minimum.at(best, pix, key)
        np.add.at(count, pix, 1)
    hit = best != np.iinfo(np.uint64).max
    ids = np.where(hit, (best & np.uint64(0xFFFFFFFF)).astype(np.int64), -1)
    depth = np.where(hit, (best >> np.uint64(32)).astype(np.uint32).view(F), np.inf)
    return Coverage(ids.reshape(height, width), count.reshape(height, width),
                    depth.astype(F).reshape(height, width))
