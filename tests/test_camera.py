"""Camera conventions: OpenCV intrinsics and pose, the COP/VRP form of Bouatouch's course,
K round trip."""

from __future__ import annotations

import numpy as np
import pytest

import wgraster as wr
from wgraster.camera import look_at_matrix


def project_cv(K, cam_to_world_cv, p):
    """OpenCV projection: pixel (u, v) with the top-left pixel's centre at (0, 0)."""
    x = np.linalg.inv(cam_to_world_cv) @ np.append(p, 1.0)
    uvw = K @ x[:3]
    return uvw[:2] / uvw[2]


@pytest.mark.parametrize("skew", [0.0, 3.0])
def test_from_intrinsics_puts_points_where_opencv_does(renderer, skew):
    K = np.array([[180.0, skew, 70.3], [0.0, 200.0, 41.7], [0, 0, 1]])
    R = wr.rotate((0.3, 1.0, 0.2), 25)[:3, :3]
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = R, (0.4, -0.2, -1.0)
    cam = wr.Camera.from_intrinsics(K, 160, 96, pose, near=0.1, far=20)
    np.testing.assert_allclose(cam.intrinsics, K, atol=1e-9)
    # a point 3 m in front of the camera, along a ray that is not the optical axis
    target = pose[:3, :3] @ np.array([0.2, -0.1, 3.0]) + pose[:3, 3]
    u, v = project_cv(K, pose, target)
    # a tiny camera-facing square around the point: its pixels are around (u, v)
    right, down = pose[:3, 0], pose[:3, 1]
    h = 0.02
    quad = [target + h * (sx * right + sy * down) for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    scene = wr.Scene()
    scene.add(wr.Mesh.from_arrays(quad, [[0, 1, 2], [0, 2, 3]]), material=wr.Material(double_sided=True))
    ids = renderer.render(scene, cam, outputs=("triangle_id",)).triangle_id
    ys, xs = np.nonzero(ids >= 0)
    assert len(xs) > 4
    # OpenCV pixel u has its centre at u; wgraster's pixel x has its centre at x + 0.5
    assert abs(xs.mean() - u) < 0.6 and abs(ys.mean() - v) < 0.6


def test_cop_vrp_camera_equals_look_at():
    a = wr.Camera.from_cop_vrp(cop=(1, 2, 5), vrp=(0, 0, 0), vup=(0, 1, 0), d=2.0, h=0.8, width=64, height=48)
    fov = np.degrees(2 * np.arctan(0.8 / 2.0))
    b = wr.Camera.look_at(eye=(1, 2, 5), target=(0, 0, 0), fov_y=fov, width=64, height=48)
    np.testing.assert_allclose(a.view_matrix, b.view_matrix)
    np.testing.assert_allclose(a.projection_matrix, b.projection_matrix)
    d = a.to_dict()
    np.testing.assert_allclose(np.array(d["cam_to_world_opencv"])[:3, 3], (1, 2, 5), atol=1e-12)


def _sphere_points(centre, radius, n=4000):
    rng = np.random.default_rng(3)
    d = rng.normal(size=(n, 3))
    return centre + radius * d / np.linalg.norm(d, axis=1, keepdims=True)


@pytest.mark.parametrize("size", [(400, 200), (200, 400), (300, 300)])
def test_framing_holds_the_sphere_in_the_narrower_field_of_view(size):
    """Camera.framing: every point of the sphere projects inside the image and between the
    near and far planes, and the sphere nearly touches the narrower side (portrait sizes
    included, where the horizontal field of view is the narrower)."""
    centre, radius = np.array([1.0, -2.0, 0.5]), 0.7
    cam = wr.Camera.framing(centre, radius, *size, fov_y=40)
    p = _sphere_points(centre, radius)
    clip = (cam.projection_matrix @ cam.view_matrix @ np.c_[p, np.ones(len(p))].T).T
    ndc = clip[:, :3] / clip[:, 3:]
    assert (np.abs(ndc[:, :2]) <= 1).all() and (ndc[:, 2] > 0).all() and (ndc[:, 2] < 1).all()
    narrow = 0 if size[0] < size[1] else 1
    assert np.abs(ndc[:, narrow]).max() > 0.95
    assert np.allclose(cam.view_matrix[:3, :3] @ (centre - cam.eye), [0, 0, -np.linalg.norm(centre - cam.eye)])


def test_framing_keeps_the_sphere_between_near_and_far_for_any_eye():
    """With an explicit eye and target (the CLI's --eye / --target), near and far still
    bracket the whole sphere, also from inside it and with the target away from it."""
    centre, radius = np.zeros(3), 2.0
    p = _sphere_points(centre, radius)
    for eye, target in (((0, 0, 9), (5, 0, 0)), ((0, 0.5, 0.5), (0, 0, -1)), ((30, 1, 0), None)):
        cam = wr.Camera.framing(centre, radius, 64, 48, eye=eye, target=target)
        z = -(cam.view_matrix @ np.c_[p, np.ones(len(p))].T)[2]
        front = z > 0
        assert (z[front] > cam.near).all() and (z < cam.far).all()
    with pytest.raises(ValueError, match="positive radius"):
        wr.Camera.framing(centre, 0.0, 64, 48)


def test_bounding_sphere_holds_every_vertex_and_touches_one():
    scene = wr.Scene()
    rng = np.random.default_rng(5)
    for k in range(3):
        pos = rng.uniform(-1, 1, (50, 3))
        scene.add(wr.Mesh.from_arrays(pos, rng.integers(0, 50, (20, 3))),
                  transform=wr.translate(3 * k, 0, 0) @ wr.scale(1 + k))
    centre, radius = scene.bounding_sphere()
    lo, hi = scene.bounds()
    assert np.allclose(centre, (lo + hi) / 2)
    world = np.concatenate([n.mesh.positions @ n.world_transform()[:3, :3].T + n.world_transform()[:3, 3]
                            for n in scene.nodes])
    dist = np.linalg.norm(world - centre, axis=1)
    assert dist.max() == pytest.approx(radius) and (dist <= radius * (1 + 1e-9)).all()
    with pytest.raises(ValueError, match="no mesh"):
        wr.Scene().bounding_sphere()


def _oblique_parallel() -> wr.Camera:
    """A parallel projection whose rays are not along the view axis (a cabinet-style shear)."""
    proj = wr.Camera.orthographic_look_at((0, 0, 5), height_extent=4, width=60, height=40).projection_matrix.copy()
    proj[0, 2] = 0.3    # x shifts with depth: the rays lean
    return wr.Camera(look_at_matrix((1, 2, 5), (0, 0, 0), (0, 1, 0)), proj, 60, 40, 0.1, 100.0, orthographic=True)


@pytest.mark.parametrize("camera", [
    wr.Camera.look_at((2, 1.5, 4), width=64, height=48),
    wr.Camera.orthographic_look_at((0.5, 3, 2), height_extent=3, width=50, height=70),
    wr.Camera.from_intrinsics(np.array([[180.0, 3.0, 70.3], [0.0, 200.0, 41.7], [0, 0, 1]]), 160, 90,
                              pose=wr.translate(0.3, -0.2, -4)),
    _oblique_parallel(),
], ids=["perspective", "orthographic", "intrinsics", "oblique-parallel"])
def test_view_rays_pass_through_every_point_that_projects_onto_the_pixel(camera):
    """shade intersects each pixel's view ray with the triangle's plane: the ray through NDC
    (x, y) (affine in x and y, packing.view_rays) must hold every point of clip depth z in
    [0, 1] at (x, y), for perspective, orthographic, OpenCV and oblique parallel cameras."""
    from wgraster.packing import view_rays
    o, o_dx, o_dy, d, d_dx, d_dy = view_rays(camera)
    inv = np.linalg.inv(camera.projection_matrix @ camera.view_matrix)
    rng = np.random.default_rng(3)
    for x, y, z in rng.uniform([-1, -1, 0], [1, 1, 1], (50, 3)):
        p = inv @ (x, y, z, 1.0)
        p = p[:3] / p[3]
        origin, direction = o + x * o_dx + y * o_dy, d + x * d_dx + y * d_dy
        off = p - origin
        sine = np.linalg.norm(np.cross(off, direction)) / (np.linalg.norm(off) * np.linalg.norm(direction))
        assert sine < 1e-9


def test_a_projection_that_is_neither_perspective_nor_affine_parallel_is_refused(renderer):
    """Clip w growing with x: the rays are parallel (all along z) but their near-plane points
    are projective, not affine, in NDC, which shade's view rays cannot express."""
    proj = np.eye(4)
    proj[3, 0] = 0.1
    camera = wr.Camera(np.eye(4), proj, 32, 32, 0.1, 10.0)
    scene = wr.Scene()
    scene.add(wr.Mesh.from_arrays(np.array([[0, 0, 0.5], [0.5, 0, 0.5], [0, 0.5, 0.5]]), np.array([[0, 1, 2]])))
    with pytest.raises(ValueError, match="neither perspective nor affine parallel"):
        renderer.render(scene, camera)
    with pytest.raises(ValueError, match="singular"):
        renderer.render(scene, wr.Camera(np.eye(4), np.diag([1.0, 1.0, 0.0, 1.0]), 32, 32, 0.1, 10.0))
