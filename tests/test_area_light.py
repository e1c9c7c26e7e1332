"""Area lights: irradiance from sampling the emitter against the analytic integral, and soft
shadows whose penumbra widens with the occluder's height (PCSS)."""

from __future__ import annotations

import numpy as np
import pytest

import wgraster as wr

W = H = 96


def floor_scene(light: wr.AreaLight, half: float = 3.0) -> wr.Scene:
    scene = wr.Scene(background=(0, 0, 0, 1))
    quad = wr.Mesh.from_arrays([[-half, 0, -half], [half, 0, -half], [half, 0, half], [-half, 0, half]],
                               [[0, 2, 1], [0, 3, 2]])
    scene.add(quad, material=wr.Material(color=(1, 1, 1), ka=0, kd=1, ks=0))
    scene.add(light)
    return scene


def top_camera(extent: float = 6.0) -> wr.Camera:
    return wr.Camera.orthographic_look_at(eye=(0, 10, 0), target=(0, 0, 0), up=(0, 0, -1),
                                          height_extent=extent, width=W, height=H, near=1, far=20)


def floor_points(extent: float = 6.0) -> np.ndarray:
    """World (x, 0, z) of each pixel centre of top_camera."""
    s = (np.arange(W) + 0.5) / W * extent - extent / 2
    x, z = np.meshgrid(s, s)
    return np.stack([x, np.zeros_like(x), z], -1)


def disc_irradiance(points: np.ndarray, centre, radius: float, n: int = 120) -> np.ndarray:
    """E = sum L cos(theta) cos(theta') dA / d^2 for a downward-facing disc of radiance 1,
    by a fine polar midpoint rule (reference)."""
    r = (np.arange(n) + 0.5) / n * radius
    phi = (np.arange(n) + 0.5) / n * 2 * np.pi
    rr, pp = np.meshgrid(r, phi)
    da = (rr * (radius / n) * (2 * np.pi / n)).ravel()
    src = np.stack([rr.ravel() * np.cos(pp.ravel()), np.zeros(da.size), rr.ravel() * np.sin(pp.ravel())], 1)
    src += np.asarray(centre, float)
    e = np.zeros(points.shape[:-1])
    for k in range(0, len(src), 4000):
        d = src[None, k:k + 4000] - points.reshape(-1, 1, 3)
        d2 = np.sum(d * d, -1)
        cos_r = d[..., 1] / np.sqrt(d2)         # receiver normal +y
        cos_e = d[..., 1] / np.sqrt(d2)         # emitter normal -y, towards the receiver
        e += np.sum(np.clip(cos_r, 0, None) * cos_e * da[None, k:k + 4000] / d2, -1).reshape(e.shape)
    return e


# every 4th pixel of every 4th row: the fast variants' reference (the NumPy integrals over
# all 96 x 96 pixels take most of the slow tests' time)
SUB = (slice(1, None, 4), slice(2, None, 4))


def test_unoccluded_irradiance_matches_the_integral_on_a_pixel_grid(renderer):
    """The fast variant of the next test: the same renders, checked against the same
    integral on a 24 x 24 grid of the pixels, and on the axis against the closed form."""
    a, h = 0.8, 1.5
    light = wr.AreaLight(position=(0, h, 0), shape="disc", size=2 * a, intensity=1.0, samples=8)
    got = renderer.render(floor_scene(light), top_camera(), outputs=("color_linear",)).color_linear[..., 0]
    want = disc_irradiance(floor_points()[SUB], (0, h, 0), a)
    assert want.shape == (24, 24)
    np.testing.assert_allclose(got[SUB], want, rtol=0.015)
    centre = got[H // 2 - 1:H // 2 + 1, W // 2 - 1:W // 2 + 1].mean()
    assert abs(centre / (np.pi * a * a / (h * h + a * a)) - 1) < 0.01
    light.samples = 16
    fine = renderer.render(floor_scene(light), top_camera(), outputs=("color_linear",)).color_linear[..., 0]
    assert np.abs(fine[SUB] - want).max() < np.abs(got[SUB] - want).max()


@pytest.mark.slow
def test_unoccluded_irradiance_matches_the_integral(renderer):
    """Tolerance: 1.5 % relative over the floor (8 x 8 stratified samples of the disc, the
    midpoint rule's error), and 1 % on the axis, where the closed form is pi a^2/(h^2+a^2)."""
    a, h = 0.8, 1.5
    light = wr.AreaLight(position=(0, h, 0), shape="disc", size=2 * a, intensity=1.0, samples=8)
    f = renderer.render(floor_scene(light), top_camera(), outputs=("color_linear",))
    got = f.color_linear[..., 0].astype(np.float64)
    want = disc_irradiance(floor_points(), (0, h, 0), a)
    np.testing.assert_allclose(got, want, rtol=0.015)
    centre = got[H // 2 - 1:H // 2 + 1, W // 2 - 1:W // 2 + 1].mean()
    assert abs(centre / (np.pi * a * a / (h * h + a * a)) - 1) < 0.01
    # more samples converge further
    light.samples = 16
    fine = renderer.render(floor_scene(light), top_camera(), outputs=("color_linear",)).color_linear[..., 0]
    assert np.abs(fine - want).max() < np.abs(got - want).max()


def test_rect_light_matches_the_integral_on_a_pixel_grid(renderer):
    """The fast variant of the next test: the same render against the same integral on a
    24 x 24 grid of the pixels."""
    light = wr.AreaLight(position=(0.3, 1.2, -0.2), shape="rect", size=(1.0, 0.5), intensity=2.0, samples=8)
    got = renderer.render(floor_scene(light), top_camera(), outputs=("color_linear",)).color_linear[..., 0]
    pts = floor_points()[SUB]
    u = (np.arange(100) + 0.5) / 100 - 0.5
    ux, uz = np.meshgrid(u * 1.0, u * 0.5)
    src = np.stack([ux.ravel() + 0.3, np.full(ux.size, 1.2), uz.ravel() - 0.2], 1)
    d = src[None] - pts.reshape(-1, 1, 3)
    d2 = np.sum(d * d, -1)
    c = d[..., 1] / np.sqrt(d2)
    want = np.sum(c * c * (0.5 / ux.size) / d2, -1).reshape(pts.shape[:2])
    assert want.shape == (24, 24)
    np.testing.assert_allclose(got[SUB], 2.0 * want, rtol=0.015)


@pytest.mark.slow
def test_rect_light_matches_the_integral(renderer):
    light = wr.AreaLight(position=(0.3, 1.2, -0.2), shape="rect", size=(1.0, 0.5), intensity=2.0, samples=8)
    f = renderer.render(floor_scene(light), top_camera(), outputs=("color_linear",))
    pts = floor_points()
    u = (np.arange(100) + 0.5) / 100 - 0.5
    ux, uz = np.meshgrid(u * 1.0, u * 0.5)
    src = np.stack([ux.ravel() + 0.3, np.full(ux.size, 1.2), uz.ravel() - 0.2], 1)
    da = 0.5 / ux.size
    want = np.zeros(pts.shape[:2])
    for k in range(0, len(src), 4000):
        d = src[None, k:k + 4000] - pts.reshape(-1, 1, 3)
        d2 = np.sum(d * d, -1)
        c = d[..., 1] / np.sqrt(d2)
        want += np.sum(c * c * da / d2, -1).reshape(want.shape)
    np.testing.assert_allclose(f.color_linear[..., 0], 2.0 * want, rtol=0.015)


def penumbra_width(renderer, occluder_height: float) -> float:
    """Width (world units) of the band where a half-plane occluder's shadow goes from 5 % to
    95 % of the unshadowed value, measured along x on the floor."""
    light = wr.AreaLight(position=(0, 3, 0), shape="disc", size=1.0, intensity=1.0, samples=8,
                         shadow=wr.Shadow(resolution=1024))
    scene = floor_scene(light, half=6)
    # faces down: culled for the camera above (so the floor under it stays visible), still
    # drawn into the shadow map, which takes both sides
    edge = wr.Mesh.from_arrays([[-6, 0, -6], [0, 0, -6], [0, 0, 6], [-6, 0, 6]], [[0, 1, 2], [0, 2, 3]])
    scene.add(edge, transform=wr.translate(0, occluder_height, 0))
    cam = top_camera(1.2)
    lit = renderer.render(floor_scene(wr.AreaLight(position=(0, 3, 0), shape="disc", size=1.0, samples=8),
                                      half=6), cam, outputs=("color_linear",)).color_linear[..., 0]
    f = renderer.render(scene, cam, outputs=("color_linear", "instance_id"))
    floor = f.instance_id == 0
    ratio = np.where(floor, f.color_linear[..., 0] / np.maximum(lit, 1e-9), np.nan)
    row = ratio[H // 2]
    band = np.sum((row > 0.05) & (row < 0.95))
    return band * 1.2 / W


def test_penumbra_widens_with_occluder_height(renderer):
    """The half-plane x < 0 at height h under a disc of diameter D at height 3 casts a penumbra
    of full width D h / (3 - h) (similar triangles); the 5 %-95 % part of a disc's occlusion
    curve is 0.82 of it. PCSS estimates the width from the blocker depth: we require growth
    with h and each width within 35 % of the analytic one."""
    widths = {h: penumbra_width(renderer, h) for h in (0.3, 0.8, 1.4)}
    ws = [widths[h] for h in sorted(widths)]
    assert ws[0] < ws[1] < ws[2], widths
    for h, w in widths.items():
        analytic = 0.82 * 1.0 * h / (3 - h)
        assert w == pytest.approx(analytic, rel=0.35), (h, w, analytic)


def test_area_light_shadows_are_deterministic(renderer):
    light = wr.AreaLight(position=(0, 3, 0), shape="rect", size=(1, 1), samples=4, shadow=True)
    scene = floor_scene(light)
    scene.add(wr.Mesh.from_arrays([[-0.5, 0, -0.5], [0.5, 0, -0.5], [0.5, 0, 0.5]], [[0, 2, 1]]),
              transform=wr.translate(0, 1, 0), material=wr.Material(double_sided=True))
    a = renderer.render(scene, top_camera())
    b = renderer.render(scene, top_camera())
    assert a.color.tobytes() == b.color.tobytes()
