"""Analytic checks of the shading model against the GPU renderer's outputs.

Every expected value is computed here in float64 from the documented model
(``I = I_E + K_A I_AL + sum_i [K_D (N.L_i) + K_S (V.R_i)^n] I_i``, linear RGB, sRGB-encoded
bytes) and the camera's own matrices; see ``tests/analytic.py``.

Tolerances: sRGB bytes may differ by at most 1 (float32 on the device against float64 here
flips a rounding only for values within ~1e-6 of a half step), and most pixels must match
exactly; linear outputs use rtol ~1e-4, a few float32 ulps of the quantities involved
(1/d^2, pow(x, n)) while far below any modelling error (a wrong sign, a missing factor, a
wrong falloff exponent changes values by percent).
"""

from __future__ import annotations

import analytic as an
import numpy as np
import pytest

import wgraster as wr

ALL = ("color", "color_linear", "depth", "normal", "triangle_id", "instance_id")


@pytest.fixture(scope="module")
def renderer():
    r = wr.Renderer()
    yield r
    r.close()


@pytest.fixture(scope="module")
def fine_sphere():
    """Unit icosphere, 6 subdivisions (81920 faces, edges ~0.016: far below a pixel at the
    sizes used), with the exact sphere normals as vertex normals."""
    v, f = an.icosphere(6)
    return wr.Mesh.from_arrays(v, f, normals=v)


def _render(renderer, mesh_or_nodes, material, lights, cam, transform=None, outputs=ALL):
    scene = wr.Scene()
    scene.add(mesh_or_nodes, material, transform=transform)
    for light in lights:
        scene.add(light)
    return renderer.render(scene, cam, outputs=outputs)


def _quad(half: float, z: float = 0.0) -> wr.Mesh:
    """Two triangles spanning [-half, half]^2 in the plane at height z, facing +z."""
    v = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]])
    f = np.array([[0, 1, 2], [0, 2, 3]])
    return wr.Mesh.from_arrays(v, f, normals=np.tile([0.0, 0.0, 1.0], (4, 1)))


def _plane_points(cam: wr.Camera, z: float = 0.0) -> np.ndarray:
    """World point of the plane z = const seen through every pixel centre."""
    o, d = an.pixel_rays(cam)
    t = (z - o[..., 2]) / d[..., 2]
    return o + t[..., None] * d


def _assert_bytes_match(got_rgb: np.ndarray, want_linear: np.ndarray, mask: np.ndarray,
                        min_exact: float = 0.9) -> None:
    want = an.srgb_encode(want_linear)
    diff = np.abs(got_rgb.astype(np.int64) - want)[mask]
    assert mask.sum() > 0
    worst = np.unravel_index(np.argmax(np.where(mask[..., None], np.abs(got_rgb.astype(np.int64) - want),
                                                0)), want.shape)
    assert diff.max() <= 1, (
        f"sRGB byte off by {diff.max()} at pixel (row, col, ch) {worst}: got {got_rgb[worst]}, "
        f"want {want[worst]} (linear {want_linear[worst]:.5f})")
    exact = np.mean(np.all(diff == 0, axis=-1))
    assert exact >= min_exact, f"only {exact:.1%} of pixels match exactly"


# ---------------------------------------------------------------------------------------------
# 1. Lambert sphere, per pixel
# ---------------------------------------------------------------------------------------------

LAMBERT = wr.Material(color=(0.9, 0.55, 0.3), ka=0.4, kd=0.8, ks=0.0, shading="phong")


@pytest.mark.parametrize("projection", ["orthographic", "perspective"])
def test_lambert_sphere_matches_analytic(renderer, fine_sphere, projection):
    centre, radius = np.zeros(3), 1.0
    transform = None
    lights = [wr.AmbientLight((1.0, 1.0, 1.0), 0.2),
              wr.DirectionalLight((-0.45, -0.6, -0.65), color=(1.0, 0.9, 0.8), intensity=1.1)]
    if projection == "orthographic":
        cam = wr.Camera.orthographic_look_at((0.0, 0.0, 5.0), (0, 0, 0), height_extent=2.6,
                                             width=160, height=160)
    else:
        centre, radius = np.array([0.2, -0.1, 0.3]), 1.2
        transform = wr.translate(*centre) @ wr.scale(radius)
        # A second, point light (with 1/d^2) so that the sum over lights is exercised too.
        lights.append(wr.PointLight((2.5, 0.5, 3.0), color=(0.3, 0.5, 1.0), intensity=6.0))
        cam = wr.Camera.look_at((1.5, 1.0, 4.5), centre, fov_y=40.0, width=200, height=150)
    frame = _render(renderer, fine_sphere, LAMBERT, lights, cam, transform)

    hit, p, n = an.sphere_hit(cam, centre, radius)
    want = an.illuminate(LAMBERT, lights, p, n, an.view_dirs(cam, p))
    rendered_hit = frame.triangle_id >= 0
    # Excluded: a band ~1.5 px wide around the analytic silhouette, where the polygonal outline
    # and partial coverage of the pixel make hit/miss and the normal differ from the sphere.
    interior = an.sphere_interior(cam, centre, radius, 1.5)
    assert np.array_equal(rendered_hit[interior], hit[interior]), "hit mask differs from the sphere"
    assert np.mean(~interior & hit) < 0.1
    mask = interior & hit
    _assert_bytes_match(frame.color[..., :3], want, mask)
    assert np.all(frame.color[..., 3][mask] == 255)
    # The unlit side gets exactly the ambient term, and there is an unlit side in view.
    unlit = mask & (np.sum(n * lights[1].direction, axis=-1) > 0.05)
    if projection == "orthographic":
        assert unlit.sum() > 200
    np.testing.assert_allclose(frame.color_linear[..., :3][mask], want[mask], rtol=2e-4, atol=2e-5)
