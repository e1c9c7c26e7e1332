"""Cluster culling: clusters of 64 consecutive triangles whose normal cone and bounding sphere
say that every triangle faces away from the camera, or whose sphere lies outside the view,
are never set up. It must drop clusters and change no pixel; the back-face test keeps the
clusters it cannot reason about (mirrored, non-uniformly scaled or double-sided nodes), and
both tests keep clusters without bounds (tessellated meshes, clusters spanning two nodes)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import wgraster as wr
from wgraster.clusters import CLUSTER, NO_BOUNDS, NO_CONE, cluster_bounds


def sphere(subdivisions: int = 4) -> wr.Mesh:
    m = trimesh.creation.icosphere(subdivisions=subdivisions)
    return wr.Mesh.from_arrays(m.vertices, m.faces)


def bowl() -> wr.Mesh:
    """The lower half of a sphere, open at the top: from above, its inside (back faces of a
    single-sided material) shows through the opening."""
    m = trimesh.creation.icosphere(subdivisions=4)
    keep = m.vertices[m.faces].mean(axis=1)[:, 1] < 0.1
    return wr.Mesh.from_arrays(m.vertices, m.faces[keep])


def clusters_listed(renderer) -> int:
    grid = renderer.read_buffer("cluster_grid", np.uint32)
    return int(grid[3])


def render_both(renderer, scene, camera):
    """Frames with cluster culling off and on, and the clusters listed with it on."""
    frames = []
    for cull in (False, True):
        renderer.cluster_culling = cull
        try:
            frames.append(renderer.render(scene, camera, outputs=("color", "depth", "triangle_id")))
        finally:
            renderer.cluster_culling = True
    return frames, clusters_listed(renderer)


def assert_same(frames):
    off, on = frames
    assert np.array_equal(off.triangle_id, on.triangle_id)
    assert np.array_equal(off.color, on.color)
    assert np.array_equal(off.depth, on.depth)


CAMERAS = {
    "near": wr.Camera.look_at((0.4, 0.9, 2.2), (0, 0, 0), fov_y=60, width=160, height=120, near=0.05),
    "far": wr.Camera.look_at((-6, 3, 8), (0, 0, 0), fov_y=15, width=160, height=120),
    "ortho": wr.Camera.orthographic_look_at((3, 2, 4), (0, 0, 0), height_extent=3.0, width=160, height=120),
}


@pytest.mark.parametrize("which", ["renderer", "renderer32"])
@pytest.mark.parametrize("view", list(CAMERAS))
def test_culled_clusters_change_no_pixel(request, which, view):
    renderer = request.getfixturevalue(which)
    scene = wr.Scene()
    scene.add(sphere(), material=wr.Material(color=(0.8, 0.4, 0.2)), transform=wr.rotate((1, 2, 0.5), 0.7))
    scene.add(bowl(), material=wr.Material(color=(0.2, 0.5, 0.9)),
              transform=wr.translate(0, -0.2, 0) @ wr.rotate_z(0.3) @ wr.scale(1.6))
    scene.add(wr.DirectionalLight(direction=(-0.3, -1, -0.4)))
    frames, listed = render_both(renderer, scene, CAMERAS[view])
    assert_same(frames)
    total = -(-sum(n.mesh.num_triangles for n in scene.nodes if n.mesh is not None) // CLUSTER)
    assert listed < 0.75 * total, (listed, total)     # roughly half of each closed sphere faces away


@pytest.mark.parametrize("transform, material", [
    (wr.scale(1.0, 1.5, 0.7), wr.Material()),               # non-uniform scale: cones do not map to cones
    (wr.scale(-1.0, 1.0, 1.0), wr.Material()),              # mirrored: the front face is the other winding
    (np.eye(4), wr.Material(double_sided=True)),            # back faces are drawn
])
def test_clusters_are_kept_where_cones_say_nothing(renderer, transform, material):
    scene = wr.Scene()
    scene.add(sphere(), material=material, transform=transform)
    scene.add(wr.DirectionalLight(direction=(-0.3, -1, -0.4)))
    frames, listed = render_both(renderer, scene, CAMERAS["far"])
    assert_same(frames)
    assert listed == -(-scene.nodes[0].mesh.num_triangles // CLUSTER)


def test_clusters_outside_the_view_are_dropped(renderer):
    """A row of double-sided spheres (no back-face culling), most of them outside the view,
    above a floor: a low light from the side casts the shadows of spheres outside the view
    onto the floor in view, so the shadow maps (which cull clusters by their own view
    volumes) must keep those. Only clusters in view are set up, and no pixel changes."""
    scene = wr.Scene()
    mat = wr.Material(color=(0.7, 0.7, 0.6), double_sided=True)
    for k in range(-6, 7):
        scene.add(sphere(3), material=mat, transform=wr.translate(3.0 * k, 0, 0))
    floor = wr.Mesh.from_arrays([[-30, -1, -3], [30, -1, -3], [30, -1, 3], [-30, -1, 3]], [[0, 2, 1], [0, 3, 2]])
    scene.add(floor, material=wr.Material(color=(0.9, 0.9, 0.9)))
    scene.add(wr.DirectionalLight(direction=(1, -0.35, -0.1), shadow=True))
    camera = wr.Camera.look_at((0, 1.5, 5), (0, 0, 0), fov_y=40, width=160, height=120)
    frames, listed = render_both(renderer, scene, camera)
    assert_same(frames)
    total = -(-sum(n.mesh.num_triangles for n in scene.nodes if n.mesh is not None) // CLUSTER)
    assert listed < 0.4 * total, (listed, total)
    # the shadows of the spheres outside the view (left of it) reach the floor in view
    unlit = wr.Scene()
    unlit.add(floor, material=wr.Material(color=(0.9, 0.9, 0.9)))
    unlit.add(wr.DirectionalLight(direction=(1, -0.35, -0.1)))
    bare = renderer.render(unlit, camera, outputs=("color", "triangle_id"))
    floor_only = (frames[1].triangle_id >= 0) & (bare.triangle_id >= 0)
    shaded = frames[1].color[..., :3].astype(int).sum(-1) < bare.color[..., :3].astype(int).sum(-1) - 30
    assert (shaded & floor_only)[:, :20].any()


@pytest.mark.parametrize("mirror_view, flip_y", [(True, False), (False, True)])
def test_cameras_that_flip_the_winding_keep_back_facing_clusters(renderer, mirror_view, flip_y):
    """A camera built from matrices that mirror the view or flip y sees the other winding
    as front: clusters that back_facing would drop are drawn, so culling must switch off."""
    base = CAMERAS["near"]
    view = np.diag([-1.0, 1, 1, 1]) @ base.view_matrix if mirror_view else base.view_matrix
    proj = np.diag([1.0, -1, 1, 1]) @ base.projection_matrix if flip_y else base.projection_matrix
    camera = wr.Camera(view, proj, 160, 120, near=0.05, far=100.0)
    scene = wr.Scene()
    scene.add(sphere(), material=wr.Material(color=(0.8, 0.4, 0.2)))
    scene.add(wr.DirectionalLight(direction=(-0.3, -1, -0.4)))
    frames, listed = render_both(renderer, scene, camera)
    assert_same(frames)
    assert (frames[1].triangle_id >= 0).any()
    assert listed == -(-scene.nodes[0].mesh.num_triangles // CLUSTER)


def test_cluster_bounds_hold_every_vertex_and_normal():
    m = trimesh.creation.icosphere(subdivisions=3)
    pos, faces = m.vertices, m.faces
    split = 600                                    # a node boundary inside cluster 9
    node_of = np.where(np.arange(len(faces)) < split, 0, 1)
    node_of[1000:1100] = -1                        # a tessellated node
    b = cluster_bounds(pos, faces, node_of).reshape(-1, 8)
    assert len(b) == -(-len(faces) // CLUSTER)
    tri = pos[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    for c, (cx, cy, cz, r, ax, ay, az, cos) in enumerate(b):
        sel = slice(c * CLUSTER, (c + 1) * CLUSTER)
        assert np.linalg.norm(tri[sel].reshape(-1, 3) - (cx, cy, cz), axis=1).max() <= r
        span = set(node_of[sel])
        if len(span) > 1 or -1 in span:
            assert cos == NO_BOUNDS
        else:
            assert cos > 0.5 and (n[sel] @ (ax, ay, az)).min() >= cos
    assert b[split // CLUSTER, 7] == NO_BOUNDS and b[1000 // CLUSTER, 7] == NO_BOUNDS
    # a flat fan of degenerate triangles has a sphere but no cone
    flat = cluster_bounds(np.zeros((3, 3)), np.zeros((64, 3), np.int64), np.zeros(64, np.int64)).reshape(-1, 8)
    assert flat[0, 7] == NO_CONE
    # one collinear (zero-area, distinct vertices) triangle among good ones: no cone either
    bad = faces[:64].copy()
    line = np.vstack([pos, [[0, 0, 0], [1, 0, 0], [2, 0, 0]]])
    bad[5] = len(pos) + np.arange(3)
    assert cluster_bounds(line, bad, np.zeros(64, np.int64)).reshape(-1, 8)[0, 7] == NO_CONE
    assert cluster_bounds(pos, faces[:64], np.zeros(64, np.int64)).reshape(-1, 8)[0, 7] > 0.5


@pytest.mark.parametrize("seed", range(8))
def test_random_scenes_render_the_same_with_every_culling_off(renderer, seed):
    """Random rotated, scaled and translated spheres (some double-sided), lights with or
    without shadow maps, perspective and orthographic cameras anywhere, inside the scene
    too: cluster and tile occlusion culling together change no output."""
    rng = np.random.default_rng(seed)
    scene = wr.Scene()
    for _ in range(rng.integers(1, 6)):
        t = (wr.translate(*rng.uniform(-3, 3, 3)) @ wr.rotate(rng.normal(size=3), rng.uniform(0, 6)) @
             wr.scale(rng.uniform(0.3, 2)))
        scene.add(sphere(int(rng.integers(2, 5))), transform=t,
                  material=wr.Material(color=tuple(rng.uniform(0.2, 1, 3)), double_sided=bool(rng.random() < 0.2)))
    scene.add(wr.DirectionalLight(direction=tuple(rng.normal(size=3)), shadow=bool(seed % 3 == 0)))
    eye = rng.normal(size=3) * rng.uniform(0.5, 8)
    if seed % 4 == 1:
        camera = wr.Camera.orthographic_look_at(eye, (0, 0, 0), height_extent=rng.uniform(2, 8), width=96, height=64)
    else:
        camera = wr.Camera.look_at(eye, rng.uniform(-1, 1, 3), fov_y=rng.uniform(20, 100), width=96, height=64,
                                   near=0.05)
    outs = []
    for on in (False, True):
        renderer.cluster_culling = renderer.occlusion_culling = on
        try:
            outs.append(renderer.render(scene, camera, outputs=("color", "depth", "triangle_id", "instance_id")))
        finally:
            renderer.cluster_culling = renderer.occlusion_culling = True
    for name in ("color", "depth", "triangle_id", "instance_id"):
        assert np.array_equal(getattr(outs[0], name), getattr(outs[1], name)), name


@pytest.mark.parametrize("transform", [
    wr.scale(1e37) @ wr.translate(-30, 0, 0),          # far outside the view, clip coordinates overflow
    wr.scale(1e37) @ wr.translate(0, -40, 0),          # below the view, overflowing too
])
def test_overflowing_clusters_are_reported_not_culled(renderer, transform):
    """A cluster whose world bounds are not finite-and-sane is never dropped: setup must see
    its triangles to count the NaN/inf clip coordinates, with cluster culling on as off."""
    scene = wr.Scene()
    scene.add(sphere(3), transform=transform)
    camera = wr.Camera.look_at(eye=(0, 0, 3), width=32, height=32)
    for cull in (False, True):
        renderer.cluster_culling = cull
        try:
            with pytest.raises(ValueError, match="NaN/inf"):
                renderer.render(scene, camera)
        finally:
            renderer.cluster_culling = True
