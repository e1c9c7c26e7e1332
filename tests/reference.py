"""NumPy twin of the coverage rules of setup.wgsl / raster_tile.wgsl, for tests only.

Same rules as the kernels: snap to 1/256 px with floor(x * 256 + 0.5) in float32, pixel
centres at (x + 0.5, y + 0.5), 64-bit integer edge functions, top-left bias, depth from
the same float32 formula, nearest (depth bits, triangle id) wins. Triangles that would need
clipping (near plane or guard band) are clipped in float64 here, so only clipping-free
inputs are bit-exact. ``fragments`` lists every fragment, not only the nearest, and
``composite`` composites blended ones front to back, as transparency does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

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


def _candidates(v, z, area, tid, width: int, height: int):
    """Every covered fragment of prepared triangles (prepare's output), as parts of
    (px, py, depth float32, triangle id): triangles whose pixel bounds fit 16 x 16 together
    on a 16 x 16 grid of candidates each, larger ones one by one over their bounds."""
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
    return parts


NO_KEY = np.iinfo(np.uint64).max      # the key of a pixel that nothing covers


def depth_key(depth: np.ndarray, triangle: np.ndarray) -> np.ndarray:
    """The visibility key of fragments, uint64 (float32 depth bits << 32 | triangle id):
    a lower key is nearer (nearer depth, then the lower triangle id at equal depths)."""
    d = np.asarray(depth, F)
    bits = np.where(d <= 0, np.uint32(0), d.view(np.uint32)).astype(np.uint64)
    return (bits << np.uint64(32)) | np.asarray(triangle).astype(np.uint64)


def rasterize(clip: np.ndarray, width: int, height: int,
              cull_back: np.ndarray | None = None, shift: tuple[int, int] = (0, 0)) -> Coverage:
    """Reference visibility of triangles given as (T, 3, 4) clip-space vertices, at the pixel
    centres or, with ``shift`` (a sample position minus the pixel centre, samples.PATTERNS), at
    one anti-aliasing sample of each pixel."""
    v, z, area, tid = prepare(clip, width, height, cull_back, shift)
    best = np.full(width * height, NO_KEY, np.uint64)
    count = np.zeros(width * height, np.int64)
    for px, py, d, t in _candidates(v, z, area, tid, width, height):
        pix = py * width + px
        np.minimum.at(best, pix, depth_key(d, t))
        np.add.at(count, pix, 1)
    hit = best != NO_KEY
    ids = np.where(hit, (best & np.uint64(0xFFFFFFFF)).astype(np.int64), -1)
    depth = np.where(hit, (best >> np.uint64(32)).astype(np.uint32).view(F), np.inf)
    return Coverage(ids.reshape(height, width), count.reshape(height, width),
                    depth.astype(F).reshape(height, width))


# -- every fragment, and transparency ---------------------------------------------------------

class Fragments(NamedTuple):
    """Fragments at pixel centres: flat pixel index (y * width + x), triangle id (the index
    into the clip array given to ``fragments``) and float32 NDC depth, one entry each."""

    pixel: np.ndarray       # (N,) int64
    triangle: np.ndarray    # (N,) int64
    depth: np.ndarray       # (N,) float32

    @property
    def key(self) -> np.ndarray:
        """(N,) uint64 visibility keys (``depth_key``)."""
        return depth_key(self.depth, self.triangle)

    def where(self, keep: np.ndarray) -> Fragments:
        """The fragments for which the (N,) bool ``keep`` holds."""
        return Fragments(self.pixel[keep], self.triangle[keep], self.depth[keep])

    def of(self, triangles: np.ndarray) -> Fragments:
        """The fragments of the triangles for which the (T,) bool ``triangles`` holds."""
        return self.where(np.asarray(triangles, bool)[self.triangle])

    def count(self, width: int, height: int) -> np.ndarray:
        """(H, W) int64 fragments per pixel."""
        return np.bincount(self.pixel, minlength=width * height).reshape(height, width)


def _pixel_order(frags: Fragments) -> np.ndarray:
    """The permutation that sorts ``frags`` by pixel, then visibility key: one sort of a packed
    uint64 (pixel, depth bits, triangle) when it fits 64 bits (depths in [0, 1] take 30),
    else a lexsort."""
    n = len(frags.pixel)
    if n == 0:
        return np.zeros(0, np.int64)
    dbits = depth_key(frags.depth, 0) >> np.uint64(32)
    pbits = int(frags.pixel.max()).bit_length()
    tbits = int(frags.triangle.max()).bit_length()
    if pbits + 30 + tbits <= 64 and int(dbits.max()) < 1 << 30:
        packed = ((frags.pixel.astype(np.uint64) << np.uint64(30 + tbits)) | (dbits << np.uint64(tbits))
                  | frags.triangle.astype(np.uint64))
        if np.all(packed[1:] > packed[:-1]):
            return np.arange(n)
        return np.argsort(packed, kind="stable")
    return np.lexsort((frags.key, frags.pixel))


def fragments(clip: np.ndarray, width: int, height: int, cull_back: np.ndarray | None = None,
              shift: tuple[int, int] = (0, 0)) -> Fragments:
    """Every fragment of every triangle of (T, 3, 4) clip-space vertices (not only the nearest
    at each pixel), by ``rasterize``'s rules (``prepare``, then the same coverage and depth),
    ordered by pixel then visibility key (nearest first). Only clipping-free triangles are
    bit-exact (see the module's docstring)."""
    v, z, area, tid = prepare(clip, width, height, cull_back, shift)
    parts = _candidates(v, z, area, tid, width, height)
    if not parts:
        return Fragments(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, F))
    px, py, d, t = (np.concatenate(a) for a in zip(*parts, strict=True))
    frags = Fragments((py * width + px).astype(np.int64), t.astype(np.int64), d.astype(F))
    return frags.where(_pixel_order(frags))


def nearest(frags: Fragments, width: int, height: int) -> np.ndarray:
    """(H, W) uint64 key of the nearest of ``frags`` at each pixel, ``NO_KEY`` where none: with
    the fragments of all triangles, ``rasterize``'s winner (``key_triangle``, ``key_depth``)."""
    best = np.full(width * height, NO_KEY, np.uint64)
    np.minimum.at(best, frags.pixel, frags.key)
    return best.reshape(height, width)


def key_triangle(key: np.ndarray) -> np.ndarray:
    """Triangle ids of visibility keys, int64, -1 for ``NO_KEY``."""
    key = np.asarray(key, np.uint64)
    return np.where(key != NO_KEY, (key & np.uint64(0xFFFFFFFF)).astype(np.int64), -1)


def key_depth(key: np.ndarray) -> np.ndarray:
    """float32 NDC depths of visibility keys, inf for ``NO_KEY``."""
    key = np.asarray(key, np.uint64)
    return np.where(key != NO_KEY, (key >> np.uint64(32)).astype(np.uint32).view(F), F(np.inf)).astype(F)


@dataclass
class Composite:
    color: np.ndarray           # (H, W, 4) float64 straight linear RGB and alpha A
    premultiplied: np.ndarray   # (H, W, 3) float64 sum c_i a_i prod_{j<i}(1 - a_j) + T a_b c_b
    transmittance: np.ndarray   # (H, W) float64 T = prod (1 - a_i) over the composited layers
    layers: np.ndarray          # (H, W) int64 blended fragments composited at each pixel


def composite(frags: Fragments, radiance: np.ndarray, alpha: np.ndarray, behind: np.ndarray,
              opaque: np.ndarray | None = None, max_layers: int | None = None) -> Composite:
    """Front-to-back compositing of the blended fragments ``frags`` in float64.

    ``radiance`` (T, 3) linear RGB and ``alpha`` (T,) of each triangle id; ``behind`` (H, W, 3)
    or (H, W, 4) the straight linear colour (and alpha, 1 when left out) of what lies behind
    at each pixel: the nearest opaque surface's radiance (alpha 1) or the background's.
    ``opaque``: the nearest opaque surface at each pixel, as (H, W) uint64 visibility keys
    (``nearest``; ``NO_KEY`` none) or float depths (inf none), only fragments strictly nearer
    count (by key: depth, then the lower triangle id; by depth alone: strictly nearer depth);
    None: all of them. Each pixel's fragments are sorted nearest first (ties by lower
    triangle id), ``max_layers`` keeps the nearest that many (for checking that a test can
    tell a truncated composite). Then ``P = sum_i c_i a_i prod_{j<i}(1 - a_j) + T a_b c_b``
    and ``A = 1 - T (1 - a_b)`` with ``T = prod_i (1 - a_i)``; ``color`` is straight,
    ``P / A`` (where A = 0, nothing composited over a clear background: its limit, the
    background's own colour)."""
    behind = np.asarray(behind, np.float64)
    height, width = behind.shape[:2]
    if behind.shape[2] == 3:
        behind = np.concatenate([behind, np.ones((height, width, 1))], -1)
    radiance = np.asarray(radiance, np.float64).reshape(-1, 3)
    alpha = np.asarray(alpha, np.float64).reshape(-1)
    if opaque is not None:
        opaque = np.asarray(opaque).reshape(-1)
        if opaque.dtype == np.uint64:
            front = frags.key < opaque[frags.pixel]
        else:
            front = frags.depth.astype(np.float64) < opaque.astype(np.float64)[frags.pixel]
        frags = frags.where(front)
    order = _pixel_order(frags)
    pix, tri = frags.pixel[order], frags.triangle[order]
    # rank of each fragment among its pixel's, nearest 0: a dense (pixels, layers) table
    first = np.r_[True, pix[1:] != pix[:-1]] if len(pix) else np.zeros(0, bool)
    starts = np.flatnonzero(first)
    rank = np.arange(len(pix)) - np.repeat(starts, np.diff(np.r_[starts, len(pix)]))
    if max_layers is not None:
        keep = rank < max_layers
        pix, tri, rank = pix[keep], tri[keep], rank[keep]
    first = np.r_[True, pix[1:] != pix[:-1]] if len(pix) else np.zeros(0, bool)
    upix, row = pix[first], np.cumsum(first) - 1
    most = int(rank.max()) + 1 if len(rank) else 0
    a = np.zeros((len(upix), most))
    c = np.zeros((len(upix), most, 3))
    a[row, rank] = alpha[tri]
    c[row, rank] = radiance[tri]
    t = np.cumprod(1.0 - a, axis=1)
    before = np.concatenate([np.ones((len(upix), 1)), t[:, :-1]], 1)    # prod_{j<i} (1 - a_j)
    flat_b = behind.reshape(-1, 4)
    trans = np.ones(width * height)
    prem = flat_b[:, :3] * flat_b[:, 3:]
    if len(upix):
        trans[upix] = t[:, -1]
        prem[upix] = (c * (a * before)[..., None]).sum(1) + t[:, -1:] * prem[upix]
    a_out = 1.0 - trans * (1.0 - flat_b[:, 3])
    with np.errstate(invalid="ignore", divide="ignore"):
        straight = np.where(a_out[:, None] > 0, prem / a_out[:, None], flat_b[:, :3])
    layers = np.bincount(pix, minlength=width * height)
    return Composite(np.concatenate([straight, a_out[:, None]], -1).reshape(height, width, 4),
                     prem.reshape(height, width, 3), trans.reshape(height, width),
                     layers.reshape(height, width))
