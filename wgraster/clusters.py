"""Clusters of 64 consecutive triangles with the bounds the cull_clusters pass tests: a
bounding sphere and a cone that holds every triangle's normal (model space). Meshes whose
triangle order is spatially coherent (most are: scans, subdivided and generated meshes)
give tight cones, so clusters that face away from the camera are never set up. Also when
that back-face test holds at all: for a node (``similarity_scale``) and a camera
(``cone_culling_applies``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .layouts import CLUSTER, CLUSTER_BYTES, NO_BOUNDS, NO_CONE

if TYPE_CHECKING:
    from .camera import Camera

CLUSTER_WORDS = CLUSTER_BYTES // 4   # struct Cluster: sphere (centre, radius), cone (axis, cos of half-angle)
MIN_CONE_COS = 0.05     # wider cones (half-angle above ~87 degrees) are not worth testing


def cluster_bounds(positions: np.ndarray, faces: np.ndarray, node_of: np.ndarray) -> np.ndarray:
    """struct Cluster (8 floats) per 64 consecutive triangles of ``faces`` (global vertex
    indices into ``positions``, (V, 3)). ``node_of[t]`` is triangle t's node, or -1 where
    the node's clusters can never be culled (tessellated meshes, whose vertices the GPU
    computes). A cluster that spans two nodes or touches such a node gets NO_BOUNDS; one
    with no triangle of non-zero area, a zero-area triangle with distinct (collinear)
    vertices, or a cone wider than ~87 degrees gets NO_CONE (its sphere still holds every
    vertex)."""
    nt = len(faces)
    nc = -(-nt // CLUSTER)
    out = np.zeros((max(nc, 1), CLUSTER_WORDS), np.float32)
    if nt == 0:
        out[:, 7] = NO_BOUNDS
        return out.ravel()
    cid = np.arange(nt) // CLUSTER
    tri = positions[faces].astype(np.float64)                    # (T, 3 corners, xyz)
    corners = tri.reshape(-1, 3)
    ccid = np.repeat(cid, 3)
    count = np.bincount(ccid, minlength=nc)[:, None]
    centre = np.stack([np.bincount(ccid, corners[:, k], nc) for k in range(3)], 1) / count
    radius = np.zeros(nc)
    np.maximum.at(radius, ccid, np.linalg.norm(corners - centre[ccid], axis=1))
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(n, axis=1)
    ok = length > 0
    # collinear but distinct vertices: zero area here, but snapping may give it some
    sliver = ~ok & (np.ptp(tri, axis=1).max(axis=1) > 0)
    unit = np.where(ok[:, None], n / np.where(ok, length, 1.0)[:, None], 0.0)
    axis = np.stack([np.bincount(cid, unit[:, k], nc) for k in range(3)], 1)
    alen = np.linalg.norm(axis, axis=1)
    axis = axis / np.where(alen > 0, alen, 1.0)[:, None]
    cos = np.full(nc, 1.0)
    np.minimum.at(cos, cid[ok], np.einsum("ij,ij->i", unit[ok], axis[cid[ok]]))
    # bounds need one node per cluster, a cullable one; a cone needs some non-degenerate
    # triangle and must be narrow enough
    node_lo = np.full(nc, np.iinfo(np.int64).max)
    node_hi = np.full(nc, np.iinfo(np.int64).min)
    np.minimum.at(node_lo, cid, node_of)
    np.maximum.at(node_hi, cid, node_of)
    bounded = (node_lo == node_hi) & (node_lo >= 0)
    coned = (np.bincount(cid, ok, nc) > 0) & (np.bincount(cid, sliver, nc) == 0) & (alen > 0) & (cos >= MIN_CONE_COS)
    cos = np.where(bounded, np.where(coned, cos - 1e-5, NO_CONE), NO_BOUNDS)   # - float32 rounding
    out[:nc, 0:3] = centre
    out[:nc, 3] = radius * (1 + 1e-6) + 1e-7 * np.abs(centre).max(axis=1)   # float32 rounding
    out[:nc, 4:7] = axis
    out[:nc, 7] = cos
    return out.ravel()


def similarity_scale(m: np.ndarray) -> float:
    """The uniform scale of an affine transform that is a rotation times a scale (not
    mirrored), else 0: only then do normal cones transform to normal cones."""
    a = m[:3, :3]
    g = a.T @ a
    s2 = np.trace(g) / 3
    if np.linalg.det(a) <= 0 or np.abs(g - s2 * np.eye(3)).max() > 1e-6 * s2:
        return 0.0
    return float(np.sqrt(s2))


def cone_culling_applies(camera: Camera) -> bool:
    """Whether cull_clusters' back-face test, which looks from ``camera.eye`` (perspective) or
    along ``camera.forward`` (orthographic) and takes counter-clockwise triangles seen from
    outside as front faces, matches the winding setup sees through this camera's matrices.
    Screen x, y and w are Q (p, 1) with Q the matrix's rows 0, 1, 3: its null vector is the
    centre of projection, and the winding flips with the sign of det(Q[:, :3]) (perspective)
    or of (row 0 x row 1) . forward (orthographic)."""
    m = (camera.projection_matrix @ camera.view_matrix).astype(np.float64)
    q = m[[0, 1, 3]]
    scale = np.abs(q).max()
    if camera.orthographic:
        a = np.cross(q[0, :3], q[1, :3])
        forward = camera.forward
        return bool(np.allclose(q[2], (0, 0, 0, q[2, 3]), atol=1e-9 * scale) and q[2, 3] > 0 and
                    np.linalg.norm(np.cross(a, forward)) <= 1e-6 * np.linalg.norm(a) and a @ forward < 0)
    centre = np.append(camera.eye, 1.0)
    return bool(np.abs(q @ centre).max() <= 1e-6 * scale * np.abs(centre).max() and np.linalg.det(q[:, :3]) < 0)
