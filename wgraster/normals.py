"""Vertex normals of triangle meshes: smooth (averaged face normals), faceted, or split at
creases, and the welding of per-corner attributes back into shared vertices. Pure NumPy."""

from __future__ import annotations

import numpy as np

# A vertex that only zero-area faces use covers no pixel: it gets this normal, so that every
# vertex of a mesh has a unit one.
FALLBACK_NORMAL = (0.0, 0.0, 1.0)


def face_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(M, 3) float64 unit normals of the faces (counter-clockwise = front), 0 for zero-area faces."""
    p = np.asarray(positions, dtype=np.float64)
    fn = np.cross(p[faces[:, 1]] - p[faces[:, 0]], p[faces[:, 2]] - p[faces[:, 0]])
    length = np.linalg.norm(fn, axis=1, keepdims=True)
    return np.divide(fn, length, out=np.zeros_like(fn), where=length > 0)


def _unit_rows(n: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def vertex_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(N, 3) float32 per-vertex normals: the average of the unit normals of the faces sharing
    each vertex (0 for a vertex no face with an area uses)."""
    fn = face_normals(positions, faces)
    n = np.zeros((len(positions), 3))
    for k in range(3):
        n += np.stack([np.bincount(faces[:, k], fn[:, j], len(positions)) for j in range(3)], axis=1)
    return _unit_rows(n).astype(np.float32)


def _with_fallback(n: np.ndarray) -> np.ndarray:
    """``n`` with its zero rows set to FALLBACK_NORMAL."""
    zero = ~np.any(n != 0, axis=1)
    if zero.any():
        n = n.copy()
        n[zero] = FALLBACK_NORMAL
    return n


def _components(num: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Connected components of the graph of ``num`` nodes and edges (a[i], b[i]): each node's
    label, the smallest node of its component. Hooking and pointer jumping, vectorised."""
    labels = np.arange(num)
    while True:
        la, lb = labels[a], labels[b]
        lo, hi = np.minimum(la, lb), np.maximum(la, lb)
        moved = lo != hi
        if not moved.any():
            return labels
        a, b = a[moved], b[moved]      # joined ends stay joined: only the others can move again
        np.minimum.at(labels, hi[moved], lo[moved])
        while True:
            jumped = labels[labels]
            if np.array_equal(jumped, labels):
                break
            labels = jumped


def crease_split(positions: np.ndarray, faces: np.ndarray, crease_angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Smooth normals split at creases, as common viewers do: around each vertex, faces that
    meet across an edge at most ``crease_angle`` degrees apart (zero-area faces join any)
    share one normal, the average of their unit normals; a sharper edge separates them (a
    vertex no sharp edge meets keeps one normal). 0 gives faceted normals (only coplanar
    neighbours, within 1e-6 in cosine, share), 180 the smooth ones of ``vertex_normals``.

    Returns each corner's group (row 3f + k: the corner of face f at ``faces[f, k]``; a group
    never spans two vertices) and each group's unit normal (FALLBACK_NORMAL for a group of
    zero-area faces only). Linear in the mesh size: the edges are matched by sorting and the
    groups around the vertices that sharp edges meet found as connected components of their
    corners."""
    if not 0 <= crease_angle <= 180:
        raise ValueError(f"crease_angle must be in [0, 180] degrees, got {crease_angle!r}")
    faces = np.asarray(faces, dtype=np.int64)
    m = len(faces)
    fn = face_normals(positions, faces)
    # edge k of face f runs from corner 3f + k to corner 3f + (k + 1) % 3
    ca = np.arange(3 * m)
    cb = (ca + 1 - 3 * (ca % 3 == 2))
    va, vb = faces.reshape(-1), faces[:, [1, 2, 0]].reshape(-1)
    key = np.minimum(va, vb) * (int(faces.max()) + 1) + np.maximum(va, vb)
    order = np.argsort(key)
    # faces that meet across an edge (chained along a non-manifold one)
    same = np.flatnonzero(key[order[1:]] == key[order[:-1]])
    e1, e2 = order[same], order[same + 1]
    f1, f2 = e1 // 3, e2 // 3
    fn32 = fn.astype(np.float32)      # (the cosine test needs no more; half the memory traffic)
    dot = np.einsum("ij,ij->i", fn32[f1], fn32[f2])
    zero = ~np.any(fn != 0, axis=1)
    smooth = (dot >= np.cos(np.radians(crease_angle)) - 1e-6) | zero[f1] | zero[f2]
    # only the vertices a sharp edge meets can split; the others keep one group (most of a scan)
    split = np.zeros(int(faces.max()) + 1, bool)
    split[va[e1[~smooth]]] = True
    split[vb[e1[~smooth]]] = True
    e1, e2 = e1[smooth], e2[smooth]
    near = split[va[e1]] | split[vb[e1]]
    e1, e2 = e1[near], e2[near]
    aligned = va[e1] == va[e2]                 # both edges run the same way (a flipped neighbour)
    a = np.concatenate([ca[e1], cb[e1]])
    b = np.concatenate([np.where(aligned, ca[e2], cb[e2]), np.where(aligned, cb[e2], ca[e2])])
    near = split[va[a]]
    labels = np.where(split[va], _components(3 * m, a[near], b[near]), 3 * m + va)
    present = np.zeros(3 * m + len(split), bool)
    present[labels] = True
    corner_group = (np.cumsum(present) - 1)[labels]        # the labels numbered densely, in order
    n = np.stack([np.bincount(corner_group, np.repeat(fn[:, j], 3)) for j in range(3)], axis=1)
    return corner_group, _with_fallback(_unit_rows(n))


def weld(faces: np.ndarray, num_vertices: int, *corner_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices for per-corner attributes given as integer ids ((3M,) arrays, row 3f + k for
    the corner of face f at ``faces[f, k]``): corners with the same vertex and the same ids
    share a vertex. Each of the ``num_vertices`` vertices keeps its index for the corners
    like its first one (an unused vertex keeps its index too); the other combinations are
    appended, in order of their first corner. Returns the new (M, 3) faces, each new vertex's
    source vertex (for per-vertex attributes) and a corner it came from (for per-corner ones;
    -1 for an unused vertex). Deterministic."""
    corner_vertex = np.asarray(faces).reshape(-1).astype(np.int64)
    key = corner_vertex
    for ids in corner_ids:
        span = int(ids.max()) + 1
        if int(key.max()) >= 2 ** 62 // span:      # renumber densely first, so that the product fits
            _, key = np.unique(key, return_inverse=True)
        key = key.reshape(-1) * span + ids
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    vertex_first = np.full(num_vertices, len(corner_vertex))
    np.minimum.at(vertex_first, corner_vertex, np.arange(len(corner_vertex)))
    group_vertex = corner_vertex[first]
    primary = vertex_first[group_vertex] == first
    extra = np.flatnonzero(~primary)
    extra = extra[np.argsort(first[extra], kind="stable")]
    index = group_vertex.copy()
    index[extra] = num_vertices + np.arange(len(extra))
    source = np.concatenate([np.arange(num_vertices), group_vertex[extra]])
    corner = np.concatenate([np.where(vertex_first < len(corner_vertex), vertex_first, -1), first[extra]])
    return index[inverse.reshape(-1)].reshape(-1, 3), source, corner
