"""Vertex normals (wgraster.normals): the crease split that makes a box a box and keeps a
sphere smooth, faceted normals, and the welding that keeps a mesh's own vertex numbering."""

from __future__ import annotations

import time

import numpy as np
import pytest
import trimesh

import wgraster as wr
from wgraster.normals import crease_split, face_normals, vertex_normals, weld


def corner_normals(mesh: wr.Mesh) -> np.ndarray:
    """(M, 3, 3) normals of each face's three corners."""
    return mesh.normals[mesh.faces]


def test_a_box_gets_24_corner_normals_each_its_face_normal():
    box = trimesh.creation.box()
    mesh = wr.Mesh.from_trimesh(box)
    assert len(mesh.positions) == 24
    assert len(np.unique(np.hstack([mesh.positions, mesh.normals]), axis=0)) == 24
    np.testing.assert_array_equal(corner_normals(mesh), np.repeat(box.face_normals[:, None], 3, axis=1))
    # the first 8 vertices keep their index and position; faces keep their order
    np.testing.assert_array_equal(mesh.positions[:8], box.vertices)
    np.testing.assert_array_equal(mesh.positions[mesh.faces], np.asarray(box.vertices)[box.faces])


def test_an_icosphere_stays_smooth_and_keeps_its_vertices():
    sphere = trimesh.creation.icosphere(subdivisions=3)
    mesh = wr.Mesh.from_trimesh(sphere)
    np.testing.assert_array_equal(mesh.faces, sphere.faces)
    np.testing.assert_array_equal(mesh.positions, np.asarray(sphere.vertices, np.float32))
    np.testing.assert_allclose(mesh.normals, vertex_normals(sphere.vertices, sphere.faces), atol=1e-6)
    # and those are close to the true sphere normals
    np.testing.assert_allclose(mesh.normals, sphere.vertices / np.linalg.norm(sphere.vertices, axis=1)[:, None],
                               atol=2e-2)


def test_a_cylinder_gets_flat_caps_and_a_smooth_side():
    cylinder = trimesh.creation.cylinder(radius=1, height=2, sections=32)
    mesh = wr.Mesh.from_trimesh(cylinder)
    n = corner_normals(mesh)
    caps = np.abs(cylinder.face_normals[:, 2]) > 0.99
    np.testing.assert_allclose(n[caps], np.repeat(cylinder.face_normals[caps][:, None], 3, axis=1), atol=1e-6)
    side = n[~caps]
    assert np.abs(side[..., 2]).max() < 1e-6                              # horizontal on the side
    # smooth: one normal per point of the side, within half a facet (5.6 degrees) of the radius
    # (the average of the unit normals of the three side faces at each vertex)
    points = mesh.positions[mesh.faces[~caps]].reshape(-1, 3)
    _, first, which = np.unique(points, axis=0, return_index=True, return_inverse=True)
    np.testing.assert_array_equal(side.reshape(-1, 3), side.reshape(-1, 3)[first][which.reshape(-1)])
    radial = points[:, :2] / np.linalg.norm(points[:, :2], axis=1, keepdims=True)
    assert np.degrees(np.arccos(np.clip((side.reshape(-1, 3)[:, :2] * radial).sum(1), -1, 1))).max() < 360 / 64


def test_smooth_false_is_faceted_and_differs_from_smooth():
    sphere = trimesh.creation.icosphere(subdivisions=2)
    flat = wr.Mesh.from_trimesh(sphere, smooth=False)
    smooth = wr.Mesh.from_trimesh(sphere)
    np.testing.assert_allclose(corner_normals(flat), np.repeat(sphere.face_normals[:, None], 3, axis=1), atol=1e-6)
    assert len(flat.positions) == 3 * len(sphere.faces)       # no two faces of an icosphere are coplanar
    assert not np.allclose(corner_normals(flat), corner_normals(smooth), atol=1e-2)
    box = trimesh.creation.box()
    # coplanar neighbours share: a faceted box is the same 24 vertices
    assert len(wr.Mesh.from_trimesh(box, smooth=False).positions) == 24


def test_the_crease_angle_decides():
    # two quads meeting at 45 degrees along the x axis
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [1, -1, 1], [0, -1, 1]], float)
    faces = np.array([[0, 1, 2], [0, 2, 3], [1, 0, 5], [1, 5, 4]])
    for angle, split in ((30, True), (44, True), (46, False), (180, False)):
        groups, normals = crease_split(p, faces, angle)
        new_faces, source, corner = weld(faces, len(p), groups)
        assert (len(source) == 8) == split, angle
        if not split:   # one normal per vertex on the shared edge: the mean of all its faces' normals
            np.testing.assert_allclose(normals[groups[corner[:2]]], vertex_normals(p, faces)[:2], atol=1e-6)


def test_zero_area_faces_do_not_split_a_smooth_surface():
    sphere = trimesh.creation.icosphere(subdivisions=2)
    a, b = sphere.faces[0, :2]
    faces = np.vstack([sphere.faces, [[b, a, a]]])          # a zero-area sliver along an edge
    groups, normals = crease_split(sphere.vertices, faces, 60)
    _, source, _ = weld(faces, len(sphere.vertices), groups)
    assert len(source) == len(sphere.vertices)
    assert np.all(np.isfinite(normals)) and np.allclose(np.linalg.norm(normals, axis=1), 1)


def test_face_normals_of_degenerate_faces_are_zero():
    n = face_normals(np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]], float), np.array([[0, 1, 2], [0, 1, 3]]))
    np.testing.assert_array_equal(n, [[0, 0, 0], [0, 0, 1]])


def test_weld_keeps_unused_vertices_and_appends_splits():
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    ids = np.array([0, 0, 0, 1, 1, 1])          # the two faces differ: vertices 0 and 2 split
    new_faces, source, corner = weld(faces, 5, ids)
    np.testing.assert_array_equal(source, [0, 1, 2, 3, 4, 0, 2])
    np.testing.assert_array_equal(new_faces, [[0, 1, 2], [5, 6, 3]])
    assert corner[4] == -1 and corner.tolist()[:4] == [0, 1, 2, 5]


def test_crease_angle_out_of_range_is_refused():
    with pytest.raises(ValueError, match="crease_angle"):
        wr.Mesh.from_trimesh(trimesh.creation.box(), crease_angle=200)


@pytest.mark.slow
def test_a_million_triangle_scan_splits_in_seconds():
    sphere = trimesh.creation.icosphere(subdivisions=8)     # 1.3 M triangles
    rng = np.random.default_rng(1)
    v = np.asarray(sphere.vertices) * (1 + 2e-4 * rng.standard_normal((len(sphere.vertices), 1)))   # a rough scan
    start = time.perf_counter()
    groups, _ = crease_split(v, sphere.faces, 60)
    _, source, _ = weld(sphere.faces, len(v), groups)
    elapsed = time.perf_counter() - start
    assert len(source) == len(v)
    assert elapsed < 30, elapsed        # about 3 s on a loaded 2-core machine
