"""shading="pbr": the glTF metallic-roughness BRDF against a float64 NumPy copy of the
specification's formulas (Appendix B), per pixel, with every kind of light; the furnace and
normal-incidence values; the glTF maps (metallic-roughness, emission, occlusion, normal
scale); the Phong stand-in (phong_from_pbr); bad input."""

from __future__ import annotations

import warnings

import analytic as an
import numpy as np
import pytest

import wgraster as wr
from wgraster.materials import MIN_ROUGHNESS, phong_from_pbr
from wgraster.shaders import preprocess
from wgraster.texture import SRGB8_TABLE

ALL = ("color", "color_linear", "depth", "normal", "triangle_id")


def brdf(base, metallic, roughness, n, light, v) -> np.ndarray:
    """The glTF BRDF f(light, v), float64, for (..., 3) unit vectors: written from the
    specification (Appendix B, "Implementation") and the documented roughness clamp."""
    base = np.asarray(base, dtype=np.float64)
    alpha = max(roughness, MIN_ROUGHNESS) ** 2
    a2 = alpha * alpha
    c_diff = base * (1 - metallic)
    f0 = 0.04 + (base - 0.04) * metallic
    h = an.unit(light + v)
    dot = lambda a, b: np.sum(a * b, axis=-1, keepdims=True)  # noqa: E731
    nl, nv, nh, vh = np.abs(dot(n, light)), np.abs(dot(n, v)), dot(n, h), np.abs(dot(v, h))
    f = f0 + (1 - f0) * (1 - vh) ** 5
    d = np.where(nh > 0, a2 / (np.pi * (nh * nh * (a2 - 1) + 1) ** 2), 0.0)
    vis = 1 / ((nl + np.sqrt(a2 + (1 - a2) * nl * nl)) * (nv + np.sqrt(a2 + (1 - a2) * nv * nv)))
    return (1 - f) * c_diff / np.pi + f * d * vis


def area_incident(light: wr.AreaLight, p: np.ndarray):
    """The n x n stratified samples of a rectangular area light as (direction, intensity)
    pairs per point p: radiance * cos(emitter) * (area / n^2) / d^2 (the midpoint rule)."""
    n = light.samples
    t = np.asarray(light.tangent)
    d = np.asarray(light.direction)
    b = np.cross(d, t)
    half = np.asarray(light.size) / 2
    rgb = np.asarray(light.color) * light.intensity
    for j in range(n):
        for i in range(n):
            u = (np.array([i, j]) + 0.5) / n * 2 - 1
            s = np.asarray(light.position) + u[0] * half[0] * t + u[1] * half[1] * b
            to = s - p
            dist2 = np.sum(to * to, axis=-1, keepdims=True)
            ldir = to / np.sqrt(dist2)
            emit = np.sum(-ldir * d, axis=-1, keepdims=True)
            yield ldir, np.where(emit > 0, rgb * emit * light.area / n ** 2 / dist2, 0.0)


def shade_pbr(mat: wr.Material, lights, p, n, v) -> np.ndarray:
    """I = I_E + c_diff I_AL + sum over lights of f(l, v) (N.L) I, as docs/materials.md puts it."""
    ambient = sum((np.asarray(li.color) * li.intensity for li in lights if isinstance(li, wr.AmbientLight)),
                  np.zeros(3))
    out = np.asarray(mat.emission) + np.asarray(mat.color) * (1 - mat.metallic) * ambient + np.zeros(p.shape)
    for light in lights:
        if isinstance(light, wr.AmbientLight):
            continue
        samples = area_incident(light, p) if isinstance(light, wr.AreaLight) else [an.incident(light, p)]
        for ldir, inten in samples:
            ndl = np.sum(n * ldir, axis=-1, keepdims=True)
            term = brdf(mat.color, mat.metallic, mat.roughness, n, ldir, v) * ndl * inten
            out += np.where(ndl > 0, term, 0.0)
    return out


def render(renderer, mesh, material, lights, cam, transform=None, outputs=ALL):
    return an.render_mesh(renderer, mesh, material, lights, cam, transform, outputs)


@pytest.fixture(scope="module")
def sphere():
    v, f = an.icosphere(4)
    return wr.Mesh.from_arrays(v, f, normals=v)


def quad(half: float = 1.0, uvs: bool = False) -> wr.Mesh:
    """Two triangles spanning [-half, half]^2 of z = 0, facing +z, uv (0, 0) at (-half, -half)."""
    v = np.array([[-half, -half, 0.0], [half, -half, 0.0], [half, half, 0.0], [-half, half, 0.0]])
    uv = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]) if uvs else None
    return wr.Mesh.from_arrays(v, [[0, 1, 2], [0, 2, 3]], normals=np.tile([0.0, 0.0, 1.0], (4, 1)), uvs=uv)


FRONT = wr.Camera.orthographic_look_at((0.0, 0.0, 5.0), (0, 0, 0), height_extent=2.0, width=32, height=32)


def positions(cam: wr.Camera, depth: np.ndarray) -> np.ndarray:
    """World positions of the pixels from the depth output (camera-space z)."""
    o, d = an.pixel_rays(cam)
    t = (depth[..., None] - an.camera_z(cam, o)[..., None]) / np.sum(d * cam.forward, axis=-1, keepdims=True)
    return o + d * np.where(np.isfinite(t), t, 0.0)


def _random_direction(rng) -> np.ndarray:
    return an.unit(rng.normal(size=3))


# ---------------------------------------------------------------------------------------------
# The BRDF per pixel against NumPy
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("seed", range(4))
def test_brdf_matches_numpy_per_pixel(renderer, sphere, seed):
    """Random view and light directions, base colour, metallic and roughness: every covered
    pixel's linear radiance is the formulas' value for the rendered normal (which spans the
    visible hemisphere). (Below roughness 0.1 the lobe is too sharp for a 5e-4 comparison
    with float32 half vectors; the clamp is checked at normal incidence.)"""
    rng = np.random.default_rng(seed)
    mat = wr.Material(shading="pbr", color=tuple(rng.uniform(0.05, 1, 3)), metallic=float(rng.uniform()),
                      roughness=float(rng.uniform(0.1, 1)),
                      emission=tuple(rng.uniform(0, 0.05, 3)))
    lights = [wr.AmbientLight(color=tuple(rng.uniform(0.5, 1, 3)), intensity=0.1)]
    lights += [wr.DirectionalLight(_random_direction(rng), color=tuple(rng.uniform(0.5, 1, 3)),
                                   intensity=float(rng.uniform(0.5, 3))) for _ in range(3)]
    eye = 5 * _random_direction(rng)
    cam = wr.Camera.orthographic_look_at(eye, (0, 0, 0), up=an.unit(np.cross(eye, rng.normal(size=3))),
                                         height_extent=2.2, width=96, height=96)
    frame = render(renderer, sphere, mat, lights, cam)
    hit = frame.triangle_id >= 0
    assert hit.sum() > 4000
    n = frame.normal.astype(np.float64)
    v = np.broadcast_to(-np.asarray(cam.forward), n.shape)
    want = shade_pbr(mat, lights, np.zeros(n.shape), n, v)
    got = frame.color_linear[..., :3]
    err = np.abs(got - want) / (np.abs(want) + 1e-4)
    assert err[hit].max() < 5e-4, f"relative error {err[hit].max():.2e}"
    # the lobe matters: it is not the Lambert term alone
    lambert = shade_pbr(wr.Material(shading="pbr", color=mat.color, metallic=mat.metallic, roughness=1.0,
                                    emission=mat.emission), lights, np.zeros(n.shape), n, v)
    assert np.abs(lambert - want)[hit].max() > 0.01


def test_local_and_area_lights_match_numpy(renderer, sphere):
    """Point (1/d^2), spot (cone and exponent) and rectangular area lights through a
    perspective camera: the view and light directions vary per pixel."""
    mat = wr.Material(shading="pbr", color=(0.9, 0.6, 0.3), metallic=0.4, roughness=0.35)
    lights = [wr.PointLight((2.0, 1.5, 2.5), color=(1.0, 0.9, 0.8), intensity=8.0),
              wr.SpotLight((-2.0, 2.0, 2.0), direction=(1.0, -1.0, -1.0), intensity=10.0, inner_angle=10,
                           outer_angle=25, exponent=2),
              wr.AreaLight((0.0, -2.5, 1.5), direction=(0.0, 1.0, -0.6), size=(1.0, 0.5), samples=3,
                           intensity=4.0, tangent=(1.0, 0.0, 0.0))]
    cam = wr.Camera.look_at((0.5, 0.8, 4.0), (0, 0, 0), fov_y=40.0, width=96, height=80)
    frame = render(renderer, sphere, mat, lights, cam)
    hit = frame.triangle_id >= 0
    n = frame.normal.astype(np.float64)
    p = positions(cam, frame.depth)
    want = shade_pbr(mat, lights, p, n, an.view_dirs(cam, p))
    got = frame.color_linear[..., :3]
    err = np.abs(got - want) / (np.abs(want) + 1e-3)
    assert err[hit].max() < 2e-3, f"relative error {err[hit].max():.2e}"
    assert want[hit].max() > 0.3


def test_shadows_darken_pbr_as_phong(renderer):
    """The shadow term is the lights' own: a sphere's shadow on a floor covers the same pixels
    under PBR as under Phong (those showing the ambient term alone: K_A I_AL, or c_diff I_AL)."""
    floor = quad(3.0)
    ball = wr.Mesh.from_arrays(*an.icosphere(3))
    masks = {}
    for shading in ("phong", "pbr"):
        scene = wr.Scene()
        mat = wr.Material(shading=shading, color=(0.8, 0.7, 0.6), roughness=0.6)
        scene.add(floor, mat)
        scene.add(ball, mat, transform=wr.translate(0, 0, 1.2) @ wr.scale(0.5))
        scene.add(wr.DirectionalLight((0.8, 0.3, -1.0), shadow=wr.Shadow(resolution=512)))
        scene.add(wr.AmbientLight(intensity=0.25))
        cam = wr.Camera.look_at((0, -0.5, 6), (0, 0, 0), fov_y=50, width=96, height=96)
        f = renderer.render(scene, cam, outputs=("color_linear", "instance_id"))
        ambient = 0.25 * np.array(mat.color) * (mat.ka if shading == "phong" else 1.0)
        shadowed = np.all(np.isclose(f.color_linear[..., :3], ambient, rtol=1e-5, atol=0), axis=-1)
        masks[shading] = shadowed & (f.instance_id == 0)
    assert masks["pbr"].sum() > 100
    assert np.array_equal(masks["pbr"], masks["phong"])


# ---------------------------------------------------------------------------------------------
# Analytic values
# ---------------------------------------------------------------------------------------------

def test_furnace_white_sphere_shows_the_ambient_radiance(renderer, sphere):
    """A white diffuse sphere (metallic 0, roughness 1) in ambient light alone shows exactly
    the ambient radiance everywhere; a metal shows none (no specular ambient term)."""
    cam = wr.Camera.look_at((0, 0, 4), (0, 0, 0), width=64, height=64)
    for metallic, want in ((0.0, 0.7), (1.0, 0.0)):
        mat = wr.Material(shading="pbr", color=(1, 1, 1), metallic=metallic, roughness=1.0)
        f = render(renderer, sphere, mat, [wr.AmbientLight(intensity=0.7)], cam)
        hit = f.triangle_id >= 0
        assert hit.sum() > 1000
        np.testing.assert_allclose(f.color_linear[..., :3][hit], want, rtol=1e-6, atol=0)


@pytest.mark.parametrize("roughness,metallic", [(1.0, 0.0), (0.5, 0.0), (0.3, 1.0), (0.7, 0.5), (0.0, 0.2)])
def test_directional_light_at_normal_incidence(renderer, roughness, metallic):
    """V = L = N: F = F0, D = 1 / (pi alpha^2), Vis = 1 / 4, so the radiance is
    E [(1 - F0) c_diff / pi + F0 / (4 pi alpha^2)], alpha = max(roughness, MIN_ROUGHNESS)^2."""
    base = np.array([0.9, 0.5, 0.2])
    mat = wr.Material(shading="pbr", color=tuple(base), metallic=metallic, roughness=roughness)
    f = render(renderer, quad(), mat, [wr.DirectionalLight((0, 0, -1), intensity=2.5)], FRONT)
    alpha = max(roughness, MIN_ROUGHNESS) ** 2
    f0 = 0.04 + (base - 0.04) * metallic
    want = 2.5 * ((1 - f0) * base * (1 - metallic) / np.pi + f0 / (4 * np.pi * alpha ** 2))
    np.testing.assert_allclose(f.color_linear[..., :3].reshape(-1, 3), np.broadcast_to(want, (32 * 32, 3)),
                               rtol=2e-6)


# ---------------------------------------------------------------------------------------------
# glTF maps
# ---------------------------------------------------------------------------------------------

def _map(rgb, srgb: bool = False) -> wr.Texture:
    """A texture whose left half is rgb[0] and right half rgb[1] (bytes), nearest, clamped."""
    img = np.zeros((1, 2, 3), np.uint8)
    img[0, 0], img[0, 1] = rgb
    return wr.Texture(img, srgb=srgb, wrap="clamp", filter="nearest")


def _halves(frame) -> tuple[np.ndarray, np.ndarray]:
    """Linear colour of the left and right halves' pixels (away from the middle column)."""
    c = frame.color_linear[..., :3]
    return c[:, :14].reshape(-1, 3), c[:, 18:].reshape(-1, 3)


@pytest.mark.slow
def test_metallic_roughness_map_channels(renderer):
    """Green scales roughness, blue metallic (linear bytes k / 255); red is ignored."""
    mr = _map([(255, 255, 0), (0, 51, 255)])
    mat = wr.Material(shading="pbr", color=(0.8, 0.4, 0.2), metallic=0.5, roughness=0.8, metallic_roughness_map=mr)
    light = wr.DirectionalLight((0.3, 0.0, -1.0), intensity=2.0)
    f = render(renderer, quad(uvs=True), mat, [light], FRONT)
    n = np.array([0.0, 0.0, 1.0])
    v = np.array([0.0, 0.0, 1.0])
    ldir = -np.asarray(light.direction)
    for half, (rough, metal) in zip(_halves(f), [(0.8, 0.0), (0.8 * 51 / 255, 0.5)], strict=True):
        want = brdf(mat.color, metal, rough, n, ldir, v) * ldir[2] * 2.0
        np.testing.assert_allclose(half, np.broadcast_to(want, half.shape), rtol=1e-5)
    left, right = _halves(f)
    assert np.abs(left - right).max() > 0.05
    # a Phong material does not read it (packed as no map)
    phong = wr.Material(color=mat.color, metallic_roughness_map=mr)
    left, right = _halves(render(renderer, quad(uvs=True), phong, [light], FRONT))
    np.testing.assert_array_equal(left, right)


@pytest.mark.slow
def test_metallic_roughness_map_is_clamped_to_one(renderer):
    """Float texels beyond [0, 1] are clamped: metallic and roughness never pass their factors."""
    light = [wr.DirectionalLight((0.3, 0.0, -1.0), intensity=2.0), wr.AmbientLight(intensity=0.2)]
    frames = []
    for texel in ((0.0, -1.0, 3.0), (0.0, 0.0, 1.0)):
        mr = wr.Texture(np.tile(np.array(texel, np.float32), (2, 2, 1)), srgb=False, filter="nearest")
        mat = wr.Material(shading="pbr", color=(0.8, 0.4, 0.2), metallic=0.5, roughness=0.8, metallic_roughness_map=mr)
        frames.append(render(renderer, quad(uvs=True), mat, light, FRONT, outputs=("color_linear",)).color_linear)
    np.testing.assert_array_equal(frames[0], frames[1])


# the Phong cases of the map tests compile variants of their own: run with the slow tests
PHONG_SLOW = pytest.param("phong", marks=pytest.mark.slow)


@pytest.mark.parametrize("shading", [PHONG_SLOW, pytest.param("pbr", marks=pytest.mark.slow), "flat"])
def test_emission_map_scales_emission(renderer, shading):
    em = _map([(255, 255, 255), (128, 64, 0)], srgb=True)
    mat = wr.Material(shading=shading, color=(0, 0, 0), ks=0, emission=(1.0, 0.5, 0.25), emission_map=em)
    left, right = _halves(render(renderer, quad(uvs=True), mat, [wr.AmbientLight()], FRONT))
    decoded = SRGB8_TABLE[[128, 64, 0]]         # the sRGB bytes as sRGB textures decode them
    np.testing.assert_allclose(left, np.broadcast_to([1.0, 0.5, 0.25], left.shape), rtol=1e-6)
    np.testing.assert_allclose(right, np.broadcast_to(np.array([1.0, 0.5, 0.25]) * decoded, right.shape), rtol=1e-5)


@pytest.mark.parametrize("shading", [PHONG_SLOW, pytest.param("pbr", marks=pytest.mark.slow)])
def test_occlusion_map_scales_the_ambient_term_by_strength(renderer, shading):
    """ao = 1 + strength (red - 1) on the ambient term; direct light is not occluded."""
    occ = _map([(255, 0, 0), (64, 255, 255)])
    base = np.array([0.6, 0.5, 0.4])
    for strength in (1.0, 0.5, 0.0):
        mat = wr.Material(shading=shading, color=tuple(base), ka=0.5, ks=0, metallic=0.25,
                          occlusion_map=occ, occlusion_strength=strength)
        left, right = _halves(render(renderer, quad(uvs=True), mat, [wr.AmbientLight(intensity=0.8)], FRONT))
        k = base * (0.75 if shading == "pbr" else 0.5) * 0.8
        ao = 1 + strength * (64 / 255 - 1)
        np.testing.assert_allclose(left, np.broadcast_to(k, left.shape), rtol=1e-6)
        np.testing.assert_allclose(right, np.broadcast_to(k * ao, right.shape), rtol=1e-5)
    lit = wr.Material(shading=shading, color=tuple(base), ka=0.0, ks=0, occlusion_map=occ)
    left, right = _halves(render(renderer, quad(uvs=True), lit, [wr.DirectionalLight((0, 0, -1))], FRONT))
    np.testing.assert_array_equal(left, right)


def _bumpy_normal_map() -> wr.Texture:
    rng = np.random.default_rng(3)
    n = an.unit(np.concatenate([rng.uniform(-0.6, 0.6, (8, 8, 2)), np.ones((8, 8, 1))], -1))
    return wr.Texture(((n + 1) / 2 * 255).round().astype(np.uint8), srgb=False, filter="bilinear")


@pytest.mark.parametrize("shading", [PHONG_SLOW, pytest.param("pbr", marks=pytest.mark.slow)])
def test_normal_scale(renderer, shading):
    """normal_scale multiplies the tangent-space x and y before normalising: 0 gives the
    unmapped surface, and a constant texel gives normalize(s x, s y, z) (x along u, y along v)."""
    light = [wr.DirectionalLight((0.4, 0.3, -1.0)), wr.AmbientLight(intensity=0.1)]
    kw = dict(shading=shading, roughness=0.4, color=(0.7, 0.7, 0.7))
    plain = render(renderer, quad(uvs=True), wr.Material(**kw), light, FRONT)
    bumpy = _bumpy_normal_map()
    zero = render(renderer, quad(uvs=True), wr.Material(normal_map=bumpy, normal_scale=0.0, **kw), light, FRONT)
    full = render(renderer, quad(uvs=True), wr.Material(normal_map=bumpy, **kw), light, FRONT)
    np.testing.assert_allclose(zero.color_linear, plain.color_linear, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(zero.normal, plain.normal, atol=1e-7)
    assert np.abs(full.normal - plain.normal).max() > 0.1
    stored = np.array([166, 102, 242], np.uint8)        # about (0.3, -0.2, 0.9)
    texel = stored / 255 * 2 - 1
    const = wr.Texture(np.tile(stored, (2, 2, 1)), srgb=False, filter="nearest")
    for s in (0.5, 2.0):
        f = render(renderer, quad(uvs=True), wr.Material(normal_map=const, normal_scale=s, **kw), light, FRONT,
                   outputs=("normal",))
        want = an.unit(texel * [s, s, 1])
        np.testing.assert_allclose(f.normal.reshape(-1, 3), np.broadcast_to(want, (32 * 32, 3)), atol=2e-6)


# ---------------------------------------------------------------------------------------------
# The Phong stand-in, the compiled variants, bad input
# ---------------------------------------------------------------------------------------------

def test_phong_from_pbr_mapping(renderer):
    pbr = wr.Material(shading="pbr", color=(0.8, 0.3, 0.2), metallic=0.25, roughness=0.5, emission=(0.1, 0, 0),
                      double_sided=True)
    ph = phong_from_pbr(pbr)
    alpha = 0.25
    assert ph.shading == "phong" and ph.double_sided and ph.emission == pbr.emission and ph.color == pbr.color
    assert ph.ka == pytest.approx(0.75) and ph.kd == pytest.approx(0.75 / np.pi)
    assert ph.ks == pytest.approx(1 / (4 * np.pi * alpha ** 2))
    assert ph.shininess == pytest.approx((2 / alpha ** 2 - 2) / 4)
    np.testing.assert_allclose(ph.specular, 0.04 + (np.array(pbr.color) - 0.04) * 0.25)
    # The same lights give a similar image: at normal incidence a metal's exactly (the lobe's
    # peak), a dielectric's within the Fresnel factor 1 - F0 = 0.96 of its diffuse term.
    lights = [wr.DirectionalLight((0, 0, -1), intensity=2.0), wr.AmbientLight(intensity=0.2)]
    for metallic, rtol in ((1.0, 1e-5), (0.0, 0.045)):
        m = wr.Material(shading="pbr", color=(0.8, 0.3, 0.2), metallic=metallic, roughness=0.5)
        a = render(renderer, quad(), m, lights, FRONT).color_linear[16, 16, :3]
        b = render(renderer, quad(), phong_from_pbr(m), lights, FRONT).color_linear[16, 16, :3]
        np.testing.assert_allclose(b, a, rtol=rtol)
    assert pbr.shading == "pbr"         # the original is unchanged
    with pytest.warns(UserWarning, match="metallic_roughness_map"):
        dropped = phong_from_pbr(wr.Material(shading="pbr", metallic_roughness_map=_map([(0, 0, 0)] * 2)))
    assert dropped.metallic_roughness_map is None
    with pytest.raises(ValueError, match="pbr"):
        phong_from_pbr(pbr, shading="pbr")


def test_pbr_code_is_compiled_only_for_pbr_frames():
    """A frame without PBR materials compiles the shading passes without the BRDF."""
    for name in ("shade", "light_vertices"):
        assert "pbr_brdf" not in preprocess(name, frozenset({"DETAIL"}))
    assert "pbr_brdf" in preprocess("shade", frozenset({"PBR"}))


def test_phong_scene_is_unchanged_by_the_pbr_fields(renderer, sphere):
    """metallic and roughness do nothing to a Phong material (bytes equal)."""
    lights = [wr.DirectionalLight((0.3, -0.5, -1.0)), wr.AmbientLight(intensity=0.2)]
    cam = wr.Camera.look_at((0, 0, 4), (0, 0, 0), width=48, height=48)
    a = render(renderer, sphere, wr.Material(), lights, cam, outputs=("color",))
    b = render(renderer, sphere, wr.Material(metallic=1.0, roughness=0.1), lights, cam, outputs=("color",))
    c = render(renderer, sphere, wr.Material(shading="pbr"), lights, cam, outputs=("color",))
    assert np.array_equal(a.color, b.color)
    assert not np.array_equal(a.color, c.color)


@pytest.mark.parametrize("field,value,match", [
    ("roughness", 2.0, "roughness must be in"), ("roughness", -0.1, "roughness must be in"),
    ("metallic", float("nan"), "metallic"), ("metallic", 1.5, "metallic must be in"),
    ("occlusion_strength", -1, "occlusion_strength"), ("normal_scale", float("inf"), "normal_scale"),
    ("metallic", "shiny", "metallic must be a number"),
])
def test_bad_pbr_fields(field, value, match):
    with pytest.raises((ValueError, TypeError), match=match):
        wr.Material(shading="pbr", **{field: value})
    m = wr.Material(shading="pbr")
    setattr(m, field, value)                    # changed later: refused at the next validation
    with pytest.raises((ValueError, TypeError), match=match):
        m.validate()


def test_bad_map_type():
    with pytest.raises(TypeError, match="emission_map"):
        wr.Material(emission_map=np.zeros((2, 2, 3)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        wr.Material(shading="pbr", metallic=1, roughness=0)       # bounds are allowed, silently


@pytest.mark.parametrize("name", ["emission_map", "occlusion_map"])
def test_gouraud_refuses_the_per_pixel_glTF_maps(renderer, name):
    scene = wr.Scene()
    scene.add(quad(uvs=True), wr.Material(shading="gouraud", **{name: _map([(255, 255, 255)] * 2)}), name="tile")
    with pytest.raises(ValueError, match=f"node tile: {name} apply to flat and Phong shading, not Gouraud"):
        renderer.render(scene, FRONT)


def test_pack_materials_fills_the_pbr_fields_by_name():
    from wgraster import layouts, packing

    t = [_map([(0, 0, 0)] * 2) for _ in range(4)]
    slot = {id(x): i for i, x in enumerate(t)}
    mats = [wr.Material(shading="pbr", metallic=0.25, roughness=0.75, metallic_roughness_map=t[0], emission_map=t[1],
                        occlusion_map=t[2], occlusion_strength=0.5, normal_map=t[3], normal_scale=-2.0),
            wr.Material(metallic_roughness_map=t[0], emission_map=t[1])]
    rec = packing.pack_materials(mats, slot).view(layouts.Material)
    np.testing.assert_array_equal(rec["maps2"], [[0, 1, 2, -1], [-1, 1, -1, -1]])     # phong: no metallic-roughness
    np.testing.assert_array_equal(rec["maps"][0], [-1, -1, -1, 3])
    assert list(rec["detail"][:, 3]) == [-2.0, 1.0] and list(rec["occlusion_strength"]) == [0.5, 1.0]
    assert list(rec["lit"]["pbr"]) == [1, 0] and list(rec["shading"]) == [layouts.SHADING_PBR, layouts.SHADING_PHONG]
    assert list(rec["lit"]["metallic"]) == [0.25, 0.0] and list(rec["lit"]["roughness"]) == [0.75, 0.5]
    assert list(rec["lit"]["occlusion"]) == [1.0, 1.0]
