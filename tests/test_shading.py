"""Analytic checks of the shading model against the renderer's outputs.

Every expected value is computed here in float64 from the documented model
(``I = I_E + K_A I_AL + sum_i [K_D (N.L_i) + K_S (V.R_i)^n] I_i`` in linear RGB, sRGB-encoded
bytes) and the camera's own matrices, with rays through the pixel centres (x + 0.5, y + 0.5);
see ``tests/analytic.py`` (imported as a top-level module: pytest puts ``tests/`` on sys.path
because it has no ``__init__.py``).

Tolerances:
* sRGB bytes: at most 1 apart (float32 on the device against float64 here flips a rounding
  only for values within a hair of a half step), and most pixels must match exactly.
* linear outputs of flat geometry (planes, flat shading): rtol 2e-5 for pure Lambert, 1e-4
  where pow(x, n) is involved (float32 pow amplifies relative error by ~n); measured errors
  are ~1e-6, and any modelling error (a wrong sign, a missing factor, a wrong falloff
  exponent, a linear ramp for the smoothstep) changes values by percent.
* linear outputs on the tessellated sphere: the mesh is inscribed in the sphere, so the shading
  point and normal differ from the analytic ones by a first-order amount bounded by the
  largest chord gap (7.1e-5 of the radius for 6 subdivisions) times tan(angle to the viewer);
  the tolerance is twice that bound per pixel, plus 1e-5.
"""

from __future__ import annotations

import analytic as an
import numpy as np
import pytest

import wgraster as wr

ALL = wr.OUTPUTS
SUBDIV = 6


@pytest.fixture(scope="module")
def fine_sphere():
    """Unit icosphere, 6 subdivisions (81920 faces, edges ~0.02: well below a pixel at the
    sizes used), with the exact sphere normals as vertex normals; and its chord gap."""
    v, f = an.icosphere(SUBDIV)
    return wr.Mesh.from_arrays(v, f, normals=v), an.chord_gap(v, f)


def _render(renderer, mesh, material, lights, cam, transform=None, outputs=ALL):
    return an.render_mesh(renderer, mesh, material, lights, cam, transform, outputs)


def _quad(half: float) -> wr.Mesh:
    """Two triangles spanning [-half, half]^2 of the plane z = 0, facing +z."""
    v = np.array([[-half, -half, 0.0], [half, -half, 0.0], [half, half, 0.0], [-half, half, 0.0]])
    return wr.Mesh.from_arrays(v, [[0, 1, 2], [0, 2, 3]], normals=np.tile([0.0, 0.0, 1.0], (4, 1)))


def _top_camera(extent: float, size: int) -> wr.Camera:
    """Orthographic camera looking straight down -z at the plane z = 0 (+y up in the image)."""
    return wr.Camera.orthographic_look_at((0.0, 0.0, 5.0), (0, 0, 0), (0, 1, 0),
                                          height_extent=extent, width=size, height=size)


def _plane_points(cam: wr.Camera) -> np.ndarray:
    """The point of the plane z = 0 seen through every pixel centre."""
    o, d = an.pixel_rays(cam)
    return o + (-o[..., 2] / d[..., 2])[..., None] * d


def _assert_bytes_match(got: np.ndarray, want_linear: np.ndarray, mask: np.ndarray,
                        min_exact: float = 0.9) -> None:
    """sRGB bytes of ``got`` (H, W, 3) within 1 of the encoded float64 ``want_linear`` on
    ``mask``, and equal on at least ``min_exact`` of those pixels."""
    assert mask.sum() > 0
    want = an.srgb_encode(want_linear)
    diff = np.where(mask[..., None], np.abs(got.astype(np.int64) - want), 0)
    worst = np.unravel_index(np.argmax(diff), diff.shape)
    assert diff.max() <= 1, (
        f"sRGB byte off by {diff.max()} at (row, col, channel) {worst}: got {got[worst]}, "
        f"want {want[worst]} (linear {want_linear[worst]:.6f})")
    exact = np.mean(np.all(diff == 0, axis=-1)[mask])
    assert exact >= min_exact, f"only {exact:.1%} of the pixels match exactly"


def _sphere_tolerance(mat: wr.Material, lights, p, n, v, gap: float) -> np.ndarray:
    """Per-pixel linear tolerance on the tessellated sphere: twice the first-order change of
    the shading for a normal error of gap * tan(angle between N and V), plus 1e-5."""
    cos_v = np.clip(np.sum(n * v, axis=-1), 1e-3, 1.0)
    eps = gap * np.sqrt(1.0 - cos_v ** 2) / cos_v
    slope = np.zeros(p.shape[:-1])
    for light in lights:
        if isinstance(light, wr.AmbientLight):
            continue
        ldir, inten = an.incident(light, p)
        ndl = np.sum(n * ldir, axis=-1, keepdims=True)
        rv = np.clip(np.sum(v * (2 * ndl * n - ldir), axis=-1), 0.0, 1.0)
        d_spec = 2 * mat.ks * max(mat.specular) * mat.shininess * rv ** max(mat.shininess - 1, 0)
        slope += inten.max(-1) * (mat.kd * max(mat.color) + d_spec)
    return 1e-5 + 2.0 * eps * slope


# ---------------------------------------------------------------------------------------------
# 1. A Lambert sphere, per pixel
# ---------------------------------------------------------------------------------------------

LAMBERT = wr.Material(color=(0.9, 0.55, 0.3), ka=0.4, kd=0.8, ks=0.0, shading="phong")


@pytest.mark.parametrize("projection", ["orthographic", "perspective"])
def test_lambert_sphere_matches_analytic(renderer, fine_sphere, projection):
    mesh, gap = fine_sphere
    sun = wr.DirectionalLight((-0.45, -0.6, -0.65), color=(1.0, 0.9, 0.8), intensity=1.1)
    lights = [wr.AmbientLight((1.0, 1.0, 1.0), 0.2), sun]
    if projection == "orthographic":
        centre, radius, transform = np.zeros(3), 1.0, None
        cam = wr.Camera.orthographic_look_at((0.0, 0.0, 5.0), (0, 0, 0), height_extent=2.6,
                                             width=160, height=160)
    else:
        centre, radius = np.array([0.2, -0.1, 0.3]), 1.2
        transform = wr.translate(*centre) @ wr.scale(radius)
        # A second, point light with 1/d^2 so that the sum over lights is exercised too.
        lights.append(wr.PointLight((2.5, 0.5, 3.0), color=(0.3, 0.5, 1.0), intensity=6.0))
        cam = wr.Camera.look_at((1.5, 1.0, 4.5), centre, fov_y=40.0, width=200, height=150)
    frame = _render(renderer, mesh, LAMBERT, lights, cam, transform)

    hit, p, n = an.sphere_hit(cam, centre, radius)
    v = an.view_dirs(cam, p)
    want = an.illuminate(LAMBERT, lights, p, n, v)
    # Excluded: a band ~1.5 px wide around the analytic silhouette (pixels whose hit/miss
    # changes within +-1.5 px), where the polygonal outline, the top-left rule and grazing
    # normals make the render legitimately differ from the ideal sphere.
    interior = an.sphere_interior(cam, centre, radius, 1.5)
    assert np.array_equal((frame.triangle_id >= 0)[interior], hit[interior]), \
        "the rendered hit mask differs from the analytic sphere away from its silhouette"
    mask = interior & hit
    assert mask.sum() > 0.85 * hit.sum()
    _assert_bytes_match(frame.color[..., :3], want, mask)
    assert np.all(frame.color[..., 3][mask] == 255)
    tol = _sphere_tolerance(LAMBERT, lights, p, n, v, gap)
    err = np.abs(frame.color_linear[..., :3] - want).max(-1)
    assert np.all(err[mask] <= tol[mask]), f"linear error {np.max(err[mask]):.2e}"
    if projection == "orthographic":
        # The side facing away from the light is in view and gets exactly K_A I_AL.
        unlit = mask & (np.sum(n * np.asarray(sun.direction), axis=-1) > 0.05)
        assert unlit.sum() > 200
        ambient = 0.2 * LAMBERT.ka * np.asarray(LAMBERT.color)
        np.testing.assert_allclose(frame.color_linear[..., :3][unlit], np.broadcast_to(
            ambient, (unlit.sum(), 3)), rtol=1e-6)


# ---------------------------------------------------------------------------------------------
# 2. The Phong highlight sits where the reflection formula puts it
# ---------------------------------------------------------------------------------------------

SHINY = wr.Material(color=(0.2, 0.4, 0.9), ka=0.0, kd=0.05, ks=0.9, shininess=150.0)


@pytest.mark.parametrize("projection", ["orthographic", "perspective"])
def test_phong_highlight_position(renderer, fine_sphere, projection):
    mesh, gap = fine_sphere
    centre = np.zeros(3)
    sun = wr.DirectionalLight((-0.55, -0.35, -0.6))
    to_light = -np.asarray(sun.direction)
    if projection == "orthographic":
        cam = wr.Camera.orthographic_look_at((0.0, 0.0, 5.0), (0, 0, 0), height_extent=2.6,
                                             width=160, height=160)
        peak = an.unit(to_light + np.array([0.0, 0.0, 1.0]))  # N = H maximises R.V = 1
    else:
        cam = wr.Camera.look_at((0.4, -0.3, 3.5), (0, 0, 0), fov_y=45.0, width=176, height=144)
        # V depends on the point: iterate p = normalize(L + V(p)) (a contraction, |p| << |eye|).
        peak = an.unit(to_light + an.unit(cam.eye))
        for _ in range(50):
            peak = an.unit(to_light + an.unit(cam.eye - peak))
    frame = _render(renderer, mesh, SHINY, [sun], cam)

    lum = frame.color_linear[..., :3].sum(-1)
    row, col = np.unravel_index(np.argmax(lum), lum.shape)
    want_xy = an.project(cam, peak)
    dist = np.hypot(col + 0.5 - want_xy[0], row + 0.5 - want_xy[1])
    assert dist <= 1.5, f"brightest pixel ({col}, {row}) is {dist:.2f} px from {want_xy}"
    # Not where the diffuse peak (N = L) is: the check could tell them apart.
    assert np.hypot(*(an.project(cam, an.unit(to_light)) - want_xy)) > 15
    # ... and the whole highlight has the Phong (V.R)^n shape (not, say, Blinn's (N.H)^n).
    hit, p, n = an.sphere_hit(cam, centre, 1.0)
    v = an.view_dirs(cam, p)
    want = an.illuminate(SHINY, [sun], p, n, v)
    mask = hit & an.sphere_interior(cam, centre, 1.0, 1.5)
    tol = _sphere_tolerance(SHINY, [sun], p, n, v, gap)
    err = np.abs(frame.color_linear[..., :3] - want).max(-1)
    assert np.all(err[mask] <= tol[mask]), f"linear error {np.max(err[mask]):.2e}"
    _assert_bytes_match(frame.color[..., :3], want, mask)
    assert want[mask].max() > 0.8


# ---------------------------------------------------------------------------------------------
# 3. Gouraud misses a highlight inside a large face; Phong shows it
# ---------------------------------------------------------------------------------------------

def test_gouraud_misses_interior_highlight(renderer):
    cam = _top_camera(2.2, 128)
    quad = _quad(1.0)
    # A point light just above the centroid of face 0 (vertices 0, 1, 2): with V = N = +z,
    # R.V = N.L = h / d, so the highlight peaks at the centroid and is ~0 at every vertex.
    centroid = np.array([1 / 3, -1 / 3, 0.0])
    light = wr.PointLight(tuple(centroid + [0, 0, 0.25]), falloff=False)
    frames = {}
    for mode in ("gouraud", "phong"):
        mat = wr.Material(color=(1.0, 1.0, 1.0), ka=0.0, kd=0.3, ks=0.7, shininess=40.0, shading=mode)
        frames[mode] = _render(renderer, quad, mat, [light], cam,
                               outputs=("color", "color_linear", "triangle_id"))
    mat = wr.Material(color=(1.0, 1.0, 1.0), ka=0.0, kd=0.3, ks=0.7, shininess=40.0)
    p = _plane_points(cam)
    face0 = frames["phong"].triangle_id == 0
    assert np.array_equal(face0, frames["gouraud"].triangle_id == 0) and face0.sum() > 3000
    up = np.broadcast_to([0.0, 0.0, 1.0], p.shape)
    v = an.view_dirs(cam, p)

    phong_want = an.illuminate(mat, [light], p, up, v)
    # Gouraud: the model at the three vertices, interpolated with the point's barycentrics.
    verts = quad.positions.astype(np.float64)[[0, 1, 2]]
    at_verts = an.illuminate(mat, [light], verts, np.tile([0.0, 0.0, 1.0], (3, 1)),
                            an.view_dirs(cam, verts))
    bary = np.linalg.solve(np.vstack([verts[:, :2].T, np.ones(3)]),
                           np.stack([p[..., 0], p[..., 1], np.ones(p.shape[:2])]).reshape(3, -1))
    gouraud_want = (bary.T @ at_verts).reshape(p.shape)

    got = {m: frames[m].color_linear[..., :3] for m in frames}
    np.testing.assert_allclose(got["phong"][face0], phong_want[face0], rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(got["gouraud"][face0], gouraud_want[face0], rtol=1e-4, atol=1e-5)
    phong_max, gouraud_max = got["phong"][face0].max(), got["gouraud"][face0].max()
    assert phong_max > 0.95, phong_max                      # kd + ks = 1 at the centroid
    assert gouraud_max < 0.2, gouraud_max                   # only the faint diffuse at the vertices
    # The Phong peak is at the centroid; the Gouraud maximum is at a vertex of the face.
    row, col = np.unravel_index(np.argmax(np.where(face0, got["phong"][..., 0], -1)), face0.shape)
    assert np.hypot(*(an.project(cam, centroid) - (col + 0.5, row + 0.5))) <= 1.0
    for mode in frames:
        _assert_bytes_match(frames[mode].color[..., :3], phong_want if mode == "phong" else gouraud_want,
                            face0)


# ---------------------------------------------------------------------------------------------
# 4. Point light: 1/d^2 falloff, and none with falloff=False
# ---------------------------------------------------------------------------------------------

def test_point_light_inverse_square(renderer):
    cam = _top_camera(3.0, 128)
    plane = _quad(2.0)
    mat = wr.Material(color=(0.7, 0.75, 0.9), ka=0.0, kd=0.9, ks=0.0)
    pos = np.array([0.3, -0.2, 0.8])
    rgb = np.array([1.0, 0.8, 0.6]) * 0.6
    p = _plane_points(cam)
    d = np.linalg.norm(pos - p, axis=-1)[..., None]
    cos = pos[2] / d                                        # N = +z
    got = {}
    for falloff in (True, False):
        light = wr.PointLight(tuple(pos), color=(1.0, 0.8, 0.6), intensity=0.6, falloff=falloff)
        frame = _render(renderer, plane, mat, [light], cam, outputs=("color", "color_linear", "triangle_id"))
        assert np.all(frame.triangle_id >= 0)
        want = 0.9 * np.asarray(mat.color) * rgb * cos / (d ** 2 if falloff else 1.0)
        got[falloff] = frame.color_linear[..., :3].astype(np.float64)
        np.testing.assert_allclose(got[falloff], want, rtol=2e-5)
        _assert_bytes_match(frame.color[..., :3], want, np.ones(p.shape[:2], bool))
    # The two differ by exactly 1/d^2 per pixel (d from 0.8 to ~2.7 here, so 0.14..1.56).
    np.testing.assert_allclose(got[True] / got[False], np.broadcast_to(1 / d ** 2, p.shape), rtol=2e-5)
    assert (1 / d ** 2).max() / (1 / d ** 2).min() > 8


# ---------------------------------------------------------------------------------------------
# 5. Spot light cone
# ---------------------------------------------------------------------------------------------

def test_spot_light_cone(renderer):
    cam = _top_camera(4.0, 160)
    plane = _quad(3.0)
    mat = wr.Material(color=(0.8, 0.7, 0.6), ka=0.5, kd=0.8, ks=0.3, shininess=10.0)
    spot = wr.SpotLight((0.2, 0.1, 1.5), direction=(0.3, -0.2, -1.0), color=(1.0, 0.9, 0.7),
                        intensity=2.0, inner_angle=15.0, outer_angle=30.0, exponent=3.0)
    ambient = wr.AmbientLight((1.0, 1.0, 1.0), 0.3)
    frame = _render(renderer, plane, mat, [ambient, spot], cam, outputs=("color", "color_linear"))
    got = frame.color_linear[..., :3].astype(np.float64)

    p = _plane_points(cam)
    up = np.broadcast_to([0.0, 0.0, 1.0], p.shape)
    v = an.view_dirs(cam, p)
    axis = np.asarray(spot.direction)
    c = np.sum(an.unit(p - np.asarray(spot.position)) * axis, axis=-1)  # cos(angle from axis)
    co, ci = np.cos(np.radians(30.0)), np.cos(np.radians(15.0))
    outside, inside = c < co - 1e-5, c > ci + 1e-5
    between = ~outside & ~inside
    assert min(outside.sum(), inside.sum(), between.sum()) > 300

    ambient_value = mat.ka * 0.3 * np.asarray(mat.color)
    # Outside the outer cone: the ambient term only, identical bytes everywhere.
    np.testing.assert_allclose(got[outside], np.broadcast_to(ambient_value, got[outside].shape), rtol=1e-6)
    assert np.all(frame.color[..., :3][outside] == an.srgb_encode(ambient_value))
    # Inside the inner cone: the full point-light value times cos^exponent.
    point = wr.PointLight(spot.position, spot.color, spot.intensity)
    full = an.illuminate(mat, [ambient, point], p, up, v)
    full_spot = ambient_value + (full - ambient_value) * c[..., None] ** 3
    np.testing.assert_allclose(got[inside], full_spot[inside], rtol=1e-4, atol=1e-6)
    # Between: the smoothstep from cos(outer) to cos(inner).
    s = an.smoothstep(co, ci, c)[..., None]
    want = ambient_value + (full_spot - ambient_value) * s
    np.testing.assert_allclose(got[between], want[between], rtol=1e-4, atol=2e-5)
    # A linear ramp instead of the smoothstep would be caught by that tolerance.
    t = np.clip((c - co) / (ci - co), 0, 1)[..., None]
    ramp = ambient_value + (full_spot - ambient_value) * t
    assert np.abs(ramp - want)[between].max() > 100 * 2e-5
    _assert_bytes_match(frame.color[..., :3], want, np.ones(c.shape, bool))


# ---------------------------------------------------------------------------------------------
# 6. Flat shading: one colour per face, the model at the centroid with the face normal
# ---------------------------------------------------------------------------------------------

def test_flat_shading_per_face(renderer):
    v, f = an.icosphere(1)                                  # 80 faces
    mesh = wr.Mesh.from_arrays(v, f, normals=v)
    model = wr.translate(0.1, -0.2, 0.0) @ wr.rotate((1.0, 2.0, 0.5), 35.0) @ wr.scale(1.3)
    mat = wr.Material(color=(0.6, 0.8, 0.4), ka=0.3, kd=0.6, ks=0.4, shininess=8.0, shading="flat")
    lights = [wr.AmbientLight((1.0, 1.0, 1.0), 0.25), wr.DirectionalLight((-0.3, -0.8, -0.5)),
              wr.PointLight((1.5, 1.0, 3.0), color=(0.4, 0.6, 1.0), intensity=5.0)]
    cam = wr.Camera.look_at((0.5, 0.8, 4.5), (0.1, -0.2, 0.0), fov_y=40.0, width=192, height=160)
    frame = _render(renderer, mesh, mat, lights, cam, transform=model)

    world = v @ model[:3, :3].T + model[:3, 3]
    tri = frame.triangle_id
    ids = np.unique(tri[tri >= 0])
    assert len(ids) >= 25
    a, b, c = (world[f[ids, k]] for k in range(3))
    centroid = (a + b + c) / 3
    face_n = an.unit(np.cross(b - a, c - a))
    want = an.illuminate(mat, lights, centroid, face_n, an.view_dirs(cam, centroid))
    lin, rgb = frame.color_linear[..., :3], frame.color[..., :3]
    for k, t in enumerate(ids):
        sel = tri == t
        assert np.all(rgb[sel] == rgb[sel][0]), f"face {t} is not one colour"
        assert np.all(lin[sel] == lin[sel][0]), f"face {t} is not one linear value"
        np.testing.assert_allclose(lin[sel][0], want[k], rtol=1e-4, atol=1e-6, err_msg=f"face {t}")
        assert np.all(np.abs(rgb[sel][0].astype(int) - an.srgb_encode(want[k])) <= 1)
        np.testing.assert_allclose(frame.normal[sel], np.broadcast_to(face_n[k], (sel.sum(), 3)),
                                   atol=1e-5)
    # The faces really differ from each other (a constant image would not pass by accident).
    assert np.ptp(want, axis=0).max() > 0.3


# ---------------------------------------------------------------------------------------------
# 6b. Light counts: few lights are compiled for their count, more loop; both as the model
# ---------------------------------------------------------------------------------------------

def _lights(count: int) -> list:
    """Ambient plus ``count`` lights, directional and point by turns, of different colours."""
    lights = [wr.AmbientLight((1.0, 1.0, 1.0), 0.2)]
    for i in range(count):
        color = (0.3 + 0.1 * i, 0.9 - 0.1 * i, 0.5)
        if i % 2:
            lights.append(wr.PointLight((0.4 * i - 1.0, 0.3, 1.2), color=color, intensity=0.8))
        else:
            lights.append(wr.DirectionalLight((0.2 * i - 0.5, 0.3, -1.0), color=color, intensity=0.4))
    return lights


@pytest.mark.parametrize("count", [0, 1, 2, 4, 5, 7])
def test_every_light_count_shades_as_the_model(renderer, count):
    """Counts up to FIXED_LIGHT_COUNTS compile the lighting code for that count (a loop of
    known length), more use the loop over the frame's count: each lights the plane as the
    model says, Phong per pixel (a specular lobe from every light)."""
    from wgraster.encode import FIXED_LIGHT_COUNTS, lighting_defines
    lights = _lights(count)
    fixed = {d for d in lighting_defines(lights) if d.startswith("LIGHT_COUNT=")}
    assert fixed == ({f"LIGHT_COUNT={count}"} if count <= FIXED_LIGHT_COUNTS else set())
    cam = _top_camera(3.0, 64)
    mat = wr.Material(color=(0.7, 0.6, 0.9), ka=0.5, kd=0.7, ks=0.3, shininess=12.0)
    frame = _render(renderer, _quad(2.0), mat, lights, cam, outputs=("color", "color_linear"))
    p = _plane_points(cam)
    n = np.broadcast_to([0.0, 0.0, 1.0], p.shape)
    want = an.illuminate(mat, lights, p.reshape(-1, 3), n.reshape(-1, 3),
                         an.view_dirs(cam, p.reshape(-1, 3))).reshape(p.shape)
    np.testing.assert_allclose(frame.color_linear[..., :3], want, rtol=1e-4, atol=1e-6)
    _assert_bytes_match(frame.color[..., :3], want, np.ones(p.shape[:2], bool))


@pytest.mark.parametrize("shading", ["phong", "gouraud", "flat"])
def test_fixed_light_counts_give_the_loops_bytes(renderer, monkeypatch, shading):
    """A frame compiled for its light count and the same frame through the loop (the fixed
    counts switched off) give the same bytes, in shade and in Gouraud's light_vertices."""
    import wgraster.encode as encode_module
    v, f = an.icosphere(3)
    scene = wr.Scene()
    scene.add(wr.Mesh.from_arrays(v, f, normals=v),
              wr.Material(color=(0.8, 0.5, 0.3), ks=0.5, shininess=20.0, shading=shading))
    for light in _lights(3):
        scene.add(light)
    cam = wr.Camera.look_at((0.4, 0.5, 3.0), (0, 0, 0), fov_y=45.0, width=96, height=80)
    fixed = renderer.render(scene, cam, outputs=("color", "color_linear"))
    monkeypatch.setattr(encode_module, "FIXED_LIGHT_COUNTS", -1)
    looped = renderer.render(scene, cam, outputs=("color", "color_linear"))
    assert np.ptp(fixed.color[..., :3]) > 100
    np.testing.assert_array_equal(fixed.color, looped.color)
    np.testing.assert_array_equal(fixed.color_linear, looped.color_linear)


# ---------------------------------------------------------------------------------------------
# 7. Normal, depth and id buffers
# ---------------------------------------------------------------------------------------------

def test_geometry_buffers(renderer, fine_sphere):
    mesh, gap = fine_sphere
    spheres = [(np.array([-0.7, 0.0, 0.0]), 0.6), (np.array([0.6, 0.1, -0.5]), 0.8)]
    scene = wr.Scene(np.array([30, 60, 90, 128]) / 255)
    for centre, radius in spheres:
        scene.add(mesh, LAMBERT, transform=wr.translate(*centre) @ wr.scale(radius))
    scene.add(wr.DirectionalLight((0.0, 0.0, -1.0)))
    cam = wr.Camera.look_at((0.3, 0.8, 4.0), (0.0, 0.0, -0.2), fov_y=50.0, width=192, height=144)
    frame = renderer.render(scene, cam, outputs=ALL)

    tri, inst = frame.triangle_id, frame.instance_id
    bg = tri == -1
    # Background: -1 ids, +inf depth, zero normal, the scene's background bytes; and only there.
    assert np.array_equal(bg, inst == -1)
    assert np.array_equal(bg, ~np.isfinite(frame.depth))
    assert np.array_equal(bg, np.all(frame.normal == 0, axis=-1))
    assert np.all(np.isposinf(frame.depth[bg]))
    assert np.all(frame.color[bg] == [30, 60, 90, 128])
    assert np.all((tri[~bg] >= 0) & (tri[~bg] < mesh.num_triangles))
    norm = np.linalg.norm(frame.normal[~bg], axis=-1)
    assert np.all(np.abs(norm - 1) < 1e-5), np.abs(norm - 1).max()

    label, t = an.labels(cam, spheres)
    stable = an.stable(cam, spheres, 1.5)                   # no silhouette/occlusion edge within 1.5 px
    assert stable.mean() > 0.9 and np.all(np.isin([-1, 0, 1], label[stable]))
    assert np.array_equal(inst[stable], label[stable]), "instance_id differs from the nearest sphere"
    hit = stable & (label >= 0)
    o, d = an.pixel_rays(cam)
    p = o + np.where(np.isfinite(t), t, 0)[..., None] * d
    centres = np.array([s[0] for s in spheres])[np.maximum(label, 0)]
    radii = np.array([s[1] for s in spheres])[np.maximum(label, 0)]
    n = (p - centres) / radii[..., None]
    np.testing.assert_allclose(frame.normal[hit], n[hit], atol=5e-4)
    # Depth: z along the viewing axis, not the distance along the ray. The inscribed mesh lies
    # inside the sphere, so it is never nearer, and farther by at most gap * r / cos(N, V).
    z = an.camera_z(cam, p)
    cos_v = np.sum(n * an.unit(cam.eye - p), axis=-1)
    excess = (frame.depth - z)[hit]
    assert np.all(excess >= -1e-5 * z[hit]), excess.min()
    assert np.all(excess <= (1.5 * gap * radii / cos_v + 1e-5 * z)[hit]), excess.max()
    ray_distance = np.linalg.norm(p - cam.eye, axis=-1)[hit]
    assert np.abs(ray_distance - z[hit]).max() > 0.05      # the two conventions differ here

    # triangle_id: the pixel centre lies inside that face's projection (up to the 1/256 px
    # vertex snapping of the rasterizer).
    ys, xs = np.nonzero(~bg)
    k = inst[ys, xs]
    faces = mesh.faces.astype(np.int64)[tri[ys, xs]]
    cen = np.array([s[0] for s in spheres])[k][:, None, :]
    rad = np.array([s[1] for s in spheres])[k][:, None, None]
    corners = an.project(cam, mesh.positions.astype(np.float64)[faces] * rad + cen)  # (M, 3, 2)
    q = np.stack([xs + 0.5, ys + 0.5], axis=-1)
    e = np.roll(corners, -1, axis=1) - corners
    rel = q[:, None, :] - corners
    edge = (e[..., 0] * rel[..., 1] - e[..., 1] * rel[..., 0]) / np.linalg.norm(e, axis=-1)
    area = np.sign(e[:, 0, 0] * e[:, 1, 1] - e[:, 0, 1] * e[:, 1, 0])[:, None]
    assert np.all(edge * area >= -1 / 64), (edge * area).min()
