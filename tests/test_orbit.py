"""Dataset cameras: Camera.orbit (a turntable), Camera.hemisphere (a Fibonacci lattice or seeded
samples) and Camera.from_dict, against the geometry they promise."""

from __future__ import annotations

import numpy as np
import pytest

import wgraster as wr
from wgraster.batch import resolve_camera
from wgraster.camera import hemisphere_angles

CENTRE, RADIUS = np.array([1.0, -2.0, 0.5]), 0.75


def _offsets(cameras: list[wr.Camera]) -> np.ndarray:
    """Unit directions from the sphere's centre to each eye."""
    d = np.array([c.eye for c in cameras]) - CENTRE
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _fits(camera: wr.Camera) -> bool:
    """Every point of the sphere's surface (a dense sample) projects inside the image."""
    rng = np.random.default_rng(0)
    p = rng.normal(size=(4000, 3))
    p = CENTRE + RADIUS * p / np.linalg.norm(p, axis=1, keepdims=True)
    clip = camera.projection_matrix @ camera.view_matrix @ np.c_[p, np.ones(len(p))].T
    ndc = clip[:3] / clip[3]
    return bool(np.all(np.abs(ndc[:2]) <= 1) and np.all((ndc[2] >= 0) & (ndc[2] <= 1)))


def test_orbit_is_a_turntable_around_the_sphere():
    cams = wr.Camera.orbit((CENTRE, RADIUS), 8, elevation=30, width=64, height=48)
    assert len(cams) == 8 and all((c.width, c.height) == (64, 48) for c in cams)
    d = _offsets(cams)
    np.testing.assert_allclose(d[:, 1], np.sin(np.radians(30)), atol=1e-12)       # one elevation
    dist = np.linalg.norm(np.array([c.eye for c in cams]) - CENTRE, axis=1)
    np.testing.assert_allclose(dist, dist[0], rtol=1e-12)                           # one circle
    azimuth = np.degrees(np.arctan2(d[:, 0], d[:, 2])) % 360
    np.testing.assert_allclose(azimuth, np.arange(8) * 45.0, atol=1e-9)             # 0 = front (+z), 90 = +x
    for c in cams:
        np.testing.assert_allclose(c.forward, -(c.eye - CENTRE) / np.linalg.norm(c.eye - CENTRE), atol=1e-12)
        assert _fits(c)


def test_orbit_follows_up_and_start():
    cams = wr.Camera.orbit((CENTRE, RADIUS), 4, elevation=0, start=90, up=(0, 0, 1))
    d = _offsets(cams)
    # z-up: the frame turns +y to +z, so front is -y and right is +x, as Camera.framing's default
    np.testing.assert_allclose(d, [[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], atol=1e-12)
    for c in cams:
        np.testing.assert_allclose(c.view_matrix[1, :3], [0, 0, 1], atol=1e-12)    # camera up = world up


def test_orbit_of_a_scene_frames_its_bounding_sphere():
    import trimesh

    scene = wr.Scene()
    scene.add(wr.Mesh.from_trimesh(trimesh.creation.box((2, 1, 0.5))), transform=wr.translate(*CENTRE))
    cams = wr.Camera.orbit(scene, 3)
    want = wr.Camera.orbit(scene.bounding_sphere(), 3)
    for a, b in zip(cams, want, strict=True):
        np.testing.assert_array_equal(a.view_matrix, b.view_matrix)


def test_hemisphere_lattice_is_even_by_area():
    n = 400
    cams = wr.Camera.hemisphere((CENTRE, RADIUS), n, min_elevation=0, max_elevation=80)
    z = _offsets(cams)[:, 1]
    assert z.min() > 0 and z.max() < np.sin(np.radians(80))
    # the lattice puts one view in each of n equal-area bands: the sorted heights step evenly
    np.testing.assert_allclose(np.sort(z), (np.arange(n) + 0.5) / n * np.sin(np.radians(80)), atol=1e-12)
    assert all(_fits(c) for c in cams[::40])


def test_hemisphere_seed_is_deterministic_and_uniform():
    a = hemisphere_angles(3000, seed=7, min_elevation=10, max_elevation=60)
    assert a == hemisphere_angles(3000, seed=7, min_elevation=10, max_elevation=60)
    assert a != hemisphere_angles(3000, seed=8, min_elevation=10, max_elevation=60)
    az, el = np.array(a).T
    assert el.min() >= 10 and el.max() <= 60 and az.min() >= 0 and az.max() < 360
    # uniform by area: sin(elevation) is uniform over the band (10 equal bins, within 5 sigma)
    z = np.sin(np.radians(el))
    counts = np.histogram(z, bins=10, range=(np.sin(np.radians(10)), np.sin(np.radians(60))))[0]
    assert np.all(np.abs(counts - 300) < 5 * np.sqrt(300 * 0.9)), counts
    cams = wr.Camera.hemisphere((CENTRE, RADIUS), 5, seed=7)
    again = wr.Camera.hemisphere((CENTRE, RADIUS), 5, seed=7)
    assert all(np.array_equal(x.view_matrix, y.view_matrix) for x, y in zip(cams, again, strict=True))


@pytest.mark.parametrize("call, match", [
    (lambda: wr.Camera.orbit((CENTRE, RADIUS), 0), "n must be a positive whole number"),
    (lambda: wr.Camera.orbit((CENTRE, RADIUS), 2.5), "n must be a positive whole number"),
    (lambda: wr.Camera.orbit((CENTRE, RADIUS), 4, elevation=90), r"elevation must be in \(-90, 90\)"),
    (lambda: wr.Camera.hemisphere((CENTRE, RADIUS), 4, min_elevation=50, max_elevation=40), "is above"),
    (lambda: wr.Camera.orbit((CENTRE, -1.0), 4), "positive radius"),
    (lambda: wr.Camera.orbit("scene.ply", 4), "expected a Scene or a"),
])
def test_bad_arguments_are_named(call, match):
    with pytest.raises((ValueError, TypeError), match=match):
        call()


@pytest.mark.parametrize("camera", [
    wr.Camera.look_at((1, 2, 3), (0, 0.5, 0), width=33, height=17, near=0.25, far=40),
    wr.Camera.orthographic_look_at((0, 0, 5), height_extent=3, width=20, height=10),
    wr.Camera.from_intrinsics([[50, 0.5, 10], [0, 60, 7], [0, 0, 1]], 21, 15),
])
def test_from_dict_inverts_to_dict(camera):
    import json

    back = wr.Camera.from_dict(json.loads(json.dumps(camera.to_dict())))
    for name in ("view_matrix", "projection_matrix"):
        np.testing.assert_array_equal(getattr(back, name), getattr(camera, name))
    assert (back.width, back.height, back.near, back.far, back.orthographic) == \
        (camera.width, camera.height, camera.near, camera.far, camera.orthographic)
    with pytest.raises(ValueError, match="needs projection_matrix"):
        wr.Camera.from_dict({k: v for k, v in camera.to_dict().items() if k != "projection_matrix"})


def test_an_orbit_spec_is_the_orbit_camera():
    """A job file's {"azimuth", "elevation"} camera is exactly Camera.orbit's camera."""
    import trimesh

    scene = wr.Scene()
    scene.add(wr.Mesh.from_trimesh(trimesh.creation.icosphere(2)), transform=wr.translate(*CENTRE))
    for i, cam in enumerate(wr.Camera.orbit(scene, 6, elevation=25, width=40, height=30, fov_y=50)):
        spec = {"azimuth": 60.0 * i, "elevation": 25, "width": 40, "height": 30, "fov_y": 50}
        got = resolve_camera(spec, scene)
        np.testing.assert_array_equal(got.view_matrix, cam.view_matrix)
        np.testing.assert_array_equal(got.projection_matrix, cam.projection_matrix)
