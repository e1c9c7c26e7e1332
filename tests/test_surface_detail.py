"""Surface detail (textures, mipmaps, bump / normal maps, relief mapping, sRGB, wrap modes)
against float64 references written from the documented conventions, not from the shaders:

* ``wgraster.Texture``: row 0 of an image is v = 1; ``srgb=True`` decodes to linear; mips are
  2 x 2 box averages in linear space.
* ``wgsl/shared/texture.wgsl``: uv (0, 0) is the image's bottom-left, texel row = (1 - v) * H,
  column = u * W, texel centres at + 0.5; trilinear LOD = log2(max(|duv/dx * size|,
  |duv/dy * size|)), uv derivatives between neighbouring pixel centres.
* ``wgsl/shared/surface.wgsl``: Blinn's bump normal of P + B n; tangent-space normal maps
  (x along P_u, y along P_v, z along n); relief mapping of the height field whose depth below
  the base surface is (1 - red) * Relief.depth (red bilinear on level 0), and
  self-shadowing of relief hits.

Every per-pixel reference starts from the exact (float64) ray through the pixel centre and its
intersection with the textured plane z = 0 (``tests/analytic.py`` conventions). Wherever a
discrete classification (checker square, texel, relief region, shadow) is compared, pixels
with a differently classified 8-neighbour are left out: a band about 1 px wide along every
analytic boundary. Tolerances are stated next to each test.
"""

from __future__ import annotations

import analytic as an
import numpy as np
import pytest
from conftest import save_diff

import wgraster as wr

UNLIT_LIGHTS = (wr.AmbientLight((1.0, 1.0, 1.0), 1.0),)
IDENTITY_UV = (np.eye(2) * 0.5, np.array([0.5, 0.5]))   # uv = ((x + 1) / 2, (y + 1) / 2)


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------

def quad(uv_map=IDENTITY_UV, half: float = 1.0) -> wr.Mesh:
    """Two triangles spanning [-half, half]^2 of the plane z = 0, facing +z, with the affine
    uvs uv = A @ (x, y) + c of ``uv_map = (A, c)``."""
    a, c = uv_map
    xy = np.array([[-half, -half], [half, -half], [half, half], [-half, half]], dtype=np.float64)
    v = np.c_[xy, np.zeros(4)]
    return wr.Mesh.from_arrays(v, [[0, 1, 2], [0, 2, 3]], normals=np.tile([0.0, 0.0, 1.0], (4, 1)),
                               uvs=xy @ np.asarray(a).T + c)


def plane_hit(cam: wr.Camera, uv_map=IDENTITY_UV, half: float = 1.0):
    """Per pixel centre: (point of z = 0, unit ray direction, uv, inside-the-quad mask)."""
    o, d = an.pixel_rays(cam)
    p = o + (-o[..., 2] / d[..., 2])[..., None] * d
    a, c = uv_map
    uv = p[..., :2] @ np.asarray(a).T + c
    inside = np.all(np.abs(p[..., :2]) < half, axis=-1) & (-o[..., 2] / d[..., 2] > 0)
    return p, d, uv, inside


def unlit(texture: wr.Texture | None = None, **kw) -> wr.Material:
    """ka = 1, kd = ks = 0 under ambient 1: the linear colour is exactly the texture's."""
    return wr.Material(color=(1.0, 1.0, 1.0), ka=1.0, kd=0.0, ks=0.0, texture=texture, **kw)


def render(renderer, mesh, material, cam, lights=UNLIT_LIGHTS, outputs=("color",)):
    scene = wr.Scene()
    scene.add(mesh, material)
    for light in lights:
        scene.add(light)
    return renderer.render(scene, cam, outputs=outputs)


def stable(label: np.ndarray) -> np.ndarray:
    """Pixels whose label is >= 0 and equal to all 8 neighbours' (image-border pixels excluded)."""
    h, w = label.shape
    pad = np.pad(label, 1, constant_values=-2)
    ok = label >= 0
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            ok &= pad[1 + dy:1 + dy + h, 1 + dx:1 + dx + w] == label
    return ok


def wrap_index(i: np.ndarray, n: int, mode: str) -> np.ndarray:
    """The documented wrap modes on integer texel indices."""
    if mode == "clamp":
        return np.clip(i, 0, n - 1)
    if mode == "mirror":
        m = np.mod(i, 2 * n)
        return np.where(m >= n, 2 * n - 1 - m, m)
    return np.mod(i, n)


def texel_of(uv: np.ndarray, width: int, height: int, mode: str = "repeat") -> tuple[np.ndarray, np.ndarray]:
    """(row, column) of the texel nearest-sampled at uv."""
    col = np.floor(uv[..., 0] * width).astype(np.int64)
    row = np.floor((1.0 - uv[..., 1]) * height).astype(np.int64)
    return wrap_index(row, height, mode), wrap_index(col, width, mode)


def bilinear(img: np.ndarray, uv: np.ndarray, wrap: str = "repeat") -> np.ndarray:
    """Bilinear sample (texel centres at +0.5; each of the 4 texels wrapped) of a (H, W) or
    (H, W, C) image."""
    h, w = img.shape[:2]
    px = uv[..., 0] * w - 0.5
    py = (1.0 - uv[..., 1]) * h - 0.5
    i, j = np.floor(px), np.floor(py)
    fx, fy = px - i, py - j
    i, j = i.astype(np.int64), j.astype(np.int64)
    i0, i1 = wrap_index(i, w, wrap), wrap_index(i + 1, w, wrap)
    j0, j1 = wrap_index(j, h, wrap), wrap_index(j + 1, h, wrap)
    if img.ndim == 3:
        fx, fy = fx[..., None], fy[..., None]
    top = img[j0, i0] * (1 - fx) + img[j0, i1] * fx
    bottom = img[j1, i0] * (1 - fx) + img[j1, i1] * fx
    return top * (1 - fy) + bottom * fy


# ---------------------------------------------------------------------------------------------
# 1. perspective-correct texturing of a checkerboard
# ---------------------------------------------------------------------------------------------

CHECKER_COLOURS = np.array([[230, 120, 30], [20, 90, 200]], dtype=np.uint8)


def checker_label(uv: np.ndarray, n: int, inside: np.ndarray) -> np.ndarray:
    row, col = texel_of(uv, n, n)
    return np.where(inside, (row + col) % 2, -1)


def screen_affine_uv(cam: wr.Camera, verts: np.ndarray, uvs: np.ndarray, faces) -> np.ndarray:
    """uv interpolated linearly in screen space (no perspective division) between the
    projected vertices, per pixel centre; NaN outside every triangle."""
    s = an.project(cam, verts)
    ys, xs = np.mgrid[0:cam.height, 0:cam.width] + 0.5
    q = np.stack([xs, ys], axis=-1)
    out = np.full(q.shape, np.nan)
    for f in faces:
        a, b, c = s[f[0]], s[f[1]], s[f[2]]
        m = np.array([b - a, c - a]).T
        lam = (q - a) @ np.linalg.inv(m).T
        l1, l2 = lam[..., 0], lam[..., 1]
        inside = (l1 >= 0) & (l2 >= 0) & (l1 + l2 <= 1)
        uv = (1 - l1 - l2)[..., None] * uvs[f[0]] + l1[..., None] * uvs[f[1]] + l2[..., None] * uvs[f[2]]
        out[inside] = uv[inside]
    return out


def test_checkerboard_perspective_correct(renderer):
    """Checker texture (8 x 8 squares, nearest) on the quad seen at a grazing angle: the sRGB
    bytes equal the checker colour at the analytic uv of the pixel centre (ray-plane hit in
    float64) on >= 99.5 % of the pixels more than ~1 px from a checker edge (measured: all of
    them). The same comparison with screen-space affine uvs fails on > 20 % of those pixels."""
    n = 8
    img = CHECKER_COLOURS[(np.add.outer(np.arange(n), np.arange(n))) % 2]
    mesh = quad()
    cam = wr.Camera.look_at((0.0, -1.7, 0.55), (0.0, 0.3, 0.0), (0, 0, 1), fov_y=60.0,
                            width=128, height=128)
    frame = render(renderer, mesh, unlit(wr.Texture(img, filter="nearest")), cam)
    _, _, uv, inside = plane_hit(cam)
    label = checker_label(uv, n, inside)
    mask = stable(label)
    assert mask.sum() > 4000
    want = CHECKER_COLOURS[np.clip(label, 0, 1)]
    got = frame.color[..., :3]
    match = np.all(got == want, axis=-1)
    frac = match[mask].mean()
    if frac < 0.995:
        save_diff("surface_checker", np.where(match, 0, 1) * mask, np.zeros(label.shape, int))
    assert frac >= 0.995, f"only {frac:.2%} of the interior pixels show the analytic checker colour"

    # Affine (screen-linear) uvs predict something else on a large part of the image.
    aff = screen_affine_uv(cam, mesh.positions.astype(np.float64), mesh.uvs.astype(np.float64), mesh.faces)
    aff_ok = np.all(np.isfinite(aff), axis=-1)
    aff_label = checker_label(np.nan_to_num(aff), n, aff_ok)
    disagree = (aff_label != label)[mask].mean()
    assert disagree > 0.2, f"affine uvs differ from perspective-correct ones on only {disagree:.1%}"
    aff_match = np.all(got == CHECKER_COLOURS[np.clip(aff_label, 0, 1)], axis=-1)[mask].mean()
    assert aff_match < 0.8, f"the render also matches the affine prediction on {aff_match:.1%}"


# ---------------------------------------------------------------------------------------------
# 2. mipmapping
# ---------------------------------------------------------------------------------------------

def test_trilinear_far_plane_averages_checker(renderer):
    """A 1-texel checker (256^2, bytes 0 / 255, sRGB: linear 0 / 1) on a distant tilted quad
    (>= 4 texels per pixel): every mip level >= 1 is the linear mean 0.5 stored as the nearest
    sRGB byte, 188 (linear 0.50289), so with trilinear filtering the per-pixel RMS of (linear
    value - 0.5) over the covered pixels is < 3e-3 (that byte's rounding); nearest (level 0)
    aliases: RMS > 0.3 (it is 0.5)."""
    n = 256
    img = ((np.add.outer(np.arange(n), np.arange(n)) % 2) * 255).astype(np.uint8)
    cam = wr.Camera.look_at((0.0, -5.0, 9.0), (0, 0, 0), (0, 1, 0), fov_y=40.0, width=96, height=96)
    _, _, uv, inside = plane_hit(cam)
    # texels per pixel step (analytic) along both screen axes, for the precondition lod >= 2
    o1, d1 = an.pixel_rays(cam, 1.0, 0.0)
    p1 = o1 + (-o1[..., 2] / d1[..., 2])[..., None] * d1
    rho = np.linalg.norm((p1[..., :2] * 0.5 + 0.5 - uv) * n, axis=-1)[inside]
    assert rho.min() >= 4.0
    rms = {}
    for filt in ("trilinear", "nearest"):
        frame = render(renderer, quad(), unlit(wr.Texture(img, filter=filt)), cam,
                       outputs=("color_linear", "triangle_id"))
        covered = frame.triangle_id >= 0
        assert covered.sum() > 400
        rms[filt] = float(np.sqrt(np.mean((frame.color_linear[..., :3][covered] - 0.5) ** 2)))
    assert rms["trilinear"] < 3e-3, rms
    assert rms["nearest"] > 0.3, rms


def box_mips(img: np.ndarray) -> list[np.ndarray]:
    """The documented mip chain: 2 x 2 box averages (an odd last row / column dropped) down to
    1 x 1."""
    levels = [img.astype(np.float64)]
    while max(levels[-1].shape[:2]) > 1:
        a = levels[-1]
        h, w = a.shape[:2]
        if h > 1:
            a = (a[0:h // 2 * 2:2] + a[1:h // 2 * 2:2]) / 2
        if w > 1:
            a = (a[:, 0:w // 2 * 2:2] + a[:, 1:w // 2 * 2:2]) / 2
        levels.append(a)
    return levels


def trilinear_reference(levels: list[np.ndarray], uv: np.ndarray, duvdx: np.ndarray, duvdy: np.ndarray):
    """texture.wgsl's documented trilinear filter with one LOD for the whole image."""
    size = np.array([levels[0].shape[1], levels[0].shape[0]], dtype=np.float64)
    lod = np.clip(np.log2(max(np.linalg.norm(duvdx * size), np.linalg.norm(duvdy * size))), 0, len(levels) - 1)
    l0 = int(np.floor(lod))
    l1 = min(l0 + 1, len(levels) - 1)
    return (1 - (lod - l0)) * bilinear(levels[l0], uv) + (lod - l0) * bilinear(levels[l1], uv), lod


@pytest.mark.parametrize("size", [(256, 256), (240, 144)])
def test_trilinear_lod_matches_reference(renderer, size):
    """Random linear noise (W x H = 256^2, and 240 x 144 whose mips have odd sizes) on a quad
    under a tilted orthographic camera (uv derivatives constant; |duv/dy| = 2 |duv/dx|): the
    linear output equals a float64 trilinear reference (own box mips, LOD = log2(max(|duv/dx *
    size|, |duv/dy * size|)), bilinear levels floor(lod) and floor(lod) + 1 mixed by frac(lod))
    within 2e-4 absolute (float32 uv and texel arithmetic). The reference discriminates: the
    LOD of the smaller derivative, or of (W, W) instead of (W, H), changes values by > 1e-2."""
    rng = np.random.default_rng(7)
    w, h = size
    noise = rng.random((h, w)).astype(np.float32)
    levels = box_mips(noise)
    tilt = np.radians(60.0)
    cam = wr.Camera.orthographic_look_at(5 * np.array([0.0, -np.sin(tilt), np.cos(tilt)]), (0, 0, 0),
                                         (0, 1, 0), height_extent=0.9, width=48, height=48)
    frame = render(renderer, quad(), unlit(wr.Texture(noise, srgb=False, filter="trilinear")), cam,
                   outputs=("color_linear", "triangle_id"))
    assert np.all(frame.triangle_id >= 0)
    _, _, uv, _ = plane_hit(cam)
    duvdx = (uv[:, 1:] - uv[:, :-1]).mean(axis=(0, 1))
    duvdy = (uv[1:] - uv[:-1]).mean(axis=(0, 1))
    ref, lod = trilinear_reference(levels, uv, duvdx, duvdy)
    assert 0.1 < lod % 1 < 0.9, lod                       # both levels contribute
    got = frame.color_linear[..., 0].astype(np.float64)
    err = np.abs(got - ref)
    assert err.max() < 2e-4, f"max |trilinear - reference| = {err.max():.2e} (lod {lod:.3f})"
    small = duvdx if np.linalg.norm(duvdx * size) < np.linalg.norm(duvdy * size) else duvdy
    alt_min, _ = trilinear_reference(levels, uv, small, small)
    assert np.abs(got - alt_min).max() > 1e-2
    if w != h:
        alt_square = trilinear_reference(levels, uv, duvdx * [1, w / h], duvdy * [1, w / h])[0]
        assert np.abs(got - alt_square).max() > 1e-2


# ---------------------------------------------------------------------------------------------
# 3. bump mapping
# ---------------------------------------------------------------------------------------------

def _rot(deg: float) -> np.ndarray:
    t = np.radians(deg)
    return np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])


UV_LAYOUTS = {
    "aligned": IDENTITY_UV,
    # rotated by 30 degrees and mirrored (P_u x P_v points along -n)
    "rotated_mirrored": (0.5 * _rot(30.0) @ np.diag([-1.0, 1.0]), np.array([0.5, 0.5])),
    # non-orthogonal P_u, P_v (u also grows along y)
    "sheared": (np.array([[0.5, 0.2], [0.0, 0.5]]), np.array([0.4, 0.5])),
}
ORTHOGONAL_LAYOUTS = ("aligned", "rotated_mirrored")
# the relief tests' sheared case (their longest) runs with the slow tests
# the default run takes one uv layout of the relief parallax test; the slow run all three (and
# every layout of the self-shadowing test)
RELIEF_LAYOUTS = ["rotated_mirrored", pytest.param("aligned", marks=pytest.mark.slow),
                  pytest.param("sheared", marks=pytest.mark.slow)]


@pytest.mark.parametrize("shading", ["phong", "flat"])
@pytest.mark.parametrize("layout", list(UV_LAYOUTS))
def test_bump_sinusoid_matches_analytic_normal(renderer, layout, shading):
    """Height B = s (0.5 + 0.5 sin(2 pi k u)) (s = 0.1, k = 2; a float32 256 x 4 map) on the
    flat quad (uv layouts aligned / rotated + mirrored / sheared; Phong and flat shading):
    frame.normal equals the analytic normal of the displaced surface z = B(x, y),
    normalize(-dB/dx, -dB/dy, 1) with dB/d(x, y) = s pi k cos(2 pi k u) du/d(x, y), within
    5e-4 per component (measured 1.9e-4). Error budget: central differences one texel apart
    of the bilinear map under-estimate the slope by a relative (2 pi k / 256)^2 / 6 +
    interpolation ~ 1e-3, times the largest slope ~0.34: ~3e-4. The normals tilt by up to
    0.3 rad, so a missing or sign-flipped perturbation fails by ~0.3."""
    s, k, w = 0.1, 2, 256
    u_c = (np.arange(w) + 0.5) / w
    hmap = np.tile(0.5 + 0.5 * np.sin(2 * np.pi * k * u_c), (4, 1)).astype(np.float32)
    uv_map = UV_LAYOUTS[layout]
    mat = wr.Material(ka=0.2, kd=0.8, ks=0.3, shading=shading, bump_map=wr.Texture(hmap, srgb=False),
                      bump_strength=s)
    cam = wr.Camera.look_at((0.4, -1.6, 1.9), (0, 0, 0), (0, 0, 1), fov_y=50.0, width=96, height=96)
    frame = render(renderer, quad(uv_map), mat, cam, lights=[wr.DirectionalLight((0.3, 0.5, -1.0))],
                   outputs=("normal", "triangle_id"))
    _, _, uv, inside = plane_hit(cam, uv_map)
    mask = inside & (frame.triangle_id >= 0)
    assert mask.sum() > 3000
    grad = (s * np.pi * k * np.cos(2 * np.pi * k * uv[..., 0]))[..., None] * np.asarray(uv_map[0])[0]
    want = an.unit(np.concatenate([-grad, np.ones(grad.shape[:-1] + (1,))], axis=-1))
    err = np.abs(frame.normal - want).max(axis=-1)[mask]
    tilt = np.arccos(np.clip(want[..., 2][mask], -1, 1))
    assert tilt.max() > 0.25
    assert err.max() < 5e-4, f"max normal error {err.max():.2e}"


def test_bump_strength_zero_is_no_bump(renderer):
    """bump_strength = 0 renders the same sRGB bytes as no bump map at all (normals within
    1e-6), under ambient + a directional light with a specular term."""
    rng = np.random.default_rng(3)
    hmap = rng.random((32, 32)).astype(np.float32)
    cam = wr.Camera.look_at((0.4, -1.6, 1.9), (0, 0, 0), (0, 0, 1), fov_y=50.0, width=64, height=64)
    lights = [wr.AmbientLight(intensity=0.3), wr.DirectionalLight((0.2, 0.6, -1.0))]
    frames = [render(renderer, quad(), wr.Material(ka=0.3, kd=0.7, ks=0.5, shininess=20.0, **extra), cam,
                     lights=lights, outputs=("color", "normal", "triangle_id"))
              for extra in ({}, {"bump_map": wr.Texture(hmap, srgb=False), "bump_strength": 0.0})]
    assert (frames[0].triangle_id >= 0).sum() > 1000
    assert np.array_equal(frames[0].color, frames[1].color)
    assert np.abs(frames[0].normal - frames[1].normal).max() < 1e-6


# ---------------------------------------------------------------------------------------------
# 4. normal maps
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("layout", ORTHOGONAL_LAYOUTS)
@pytest.mark.parametrize("tangent_normal", [(0.3, 0.0, 1.0), (0.0, 0.3, 1.0)])
def test_constant_normal_map_tilt(renderer, layout, tangent_normal):
    """A constant tangent-space normal m = normalize(0.3, 0, 1) (or (0, 0.3, 1)), stored as
    rgb = (m + 1) / 2 in a float32 map: frame.normal is tilted from n = +z by atan(0.3) =
    16.7 degrees towards P_u (or towards P_v), P_u, P_v = d(x, y)/du, d(x, y)/dv of the uv
    layout (also rotated and mirrored). Tolerance 1e-5 per component (float32)."""
    m = an.unit(np.asarray(tangent_normal))
    uv_map = UV_LAYOUTS[layout]
    tex = wr.Texture(np.tile((m + 1) / 2, (4, 4, 1)).astype(np.float32), srgb=False)
    cam = wr.Camera.look_at((0.4, -1.6, 1.9), (0, 0, 0), (0, 0, 1), fov_y=50.0, width=64, height=64)
    frame = render(renderer, quad(uv_map), wr.Material(normal_map=tex), cam,
                   lights=[wr.DirectionalLight((0.3, 0.5, -1.0))], outputs=("normal", "triangle_id"))
    mask = frame.triangle_id >= 0
    assert mask.sum() > 1000
    inv = np.linalg.inv(np.asarray(uv_map[0]))
    pu, pv = np.r_[inv[:, 0], 0.0], np.r_[inv[:, 1], 0.0]
    towards = an.unit(pu if m[0] else pv)
    want = an.unit(np.cos(np.arctan(0.3)) * np.array([0.0, 0.0, 1.0]) + np.sin(np.arctan(0.3)) * towards)
    got = frame.normal[mask]
    err = np.abs(got - want).max()
    assert err < 1e-5, f"normal {got[0]} want {want} (err {err:.2e})"


# ---------------------------------------------------------------------------------------------
# 5. relief mapping
# ---------------------------------------------------------------------------------------------

RELIEF_CAM = dict(eye=(0.0, -2.2, 1.6), target=(0.0, 0.0, 0.0), up=(0, 0, 1), fov_y=40.0,
                  width=128, height=128)
FLOOR_RGB, WALL_RGB, TOP_RGB = (40, 90, 200), (240, 200, 40), (200, 40, 40)


def relief_camera() -> wr.Camera:
    return wr.Camera.look_at(**RELIEF_CAM)


def relief_hit(hmap: np.ndarray, uv0: np.ndarray, duv: np.ndarray, steps: int = 1024) -> np.ndarray:
    """The analytic first intersection of the ray uv0 + duv s (s: normalized depth 0..1) with
    the height field whose depth is 1 - bilinear(hmap): the smallest s with
    s >= 1 - h(uv0 + duv s), by a dense scan (spacing 1/steps, far below every feature used
    here) refined by 40 bisections. Returns s per ray."""
    hi = np.ones(uv0.shape[:-1])
    found = np.zeros(uv0.shape[:-1], bool)
    for k in range(1, steps + 1):
        s = k / steps
        hit = ~found & (s >= 1.0 - bilinear(hmap, uv0 + duv * s))
        hi[hit] = s
        found |= hit
        if found.all():
            break
    lo = np.maximum(hi - 1.0 / steps, 0.0)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        inside = mid >= 1.0 - bilinear(hmap, uv0 + duv * mid[..., None])
        hi = np.where(inside, mid, hi)
        lo = np.where(inside, lo, mid)
    return hi


def colour_classes(hmap: np.ndarray, rgb: list) -> tuple[np.ndarray, np.ndarray]:
    """A colour map at twice the height map's resolution, classed by the bilinear height at
    each colour texel's centre: 0 (floor, h = 0) -> rgb[0], 0 < h < 1 (the one-texel ramps,
    i.e. walls) -> rgb[1], h = 1 (top) -> rgb[2]. Returns (class map, sRGB image)."""
    h2, w2 = 2 * hmap.shape[0], 2 * hmap.shape[1]
    ys, xs = np.mgrid[0:h2, 0:w2]
    uv = np.stack([(xs + 0.5) / w2, 1.0 - (ys + 0.5) / h2], axis=-1)
    h = bilinear(hmap.astype(np.float64), uv)
    cls = np.where(h <= 0.0, 0, np.where(h >= 1.0, 2, 1))
    return cls, np.asarray(rgb, dtype=np.uint8)[cls]


def height_normal(hmap: np.ndarray, uv: np.ndarray, strength: float, uv_map) -> np.ndarray:
    """The documented bump normal of height B = strength * h on the plane z = 0: B_u, B_v by
    central differences one texel apart of the bilinear map, then the normal of z = B(x, y),
    normalize(-dB/dx, -dB/dy, 1) with dB/d(x, y) = (B_u, B_v) @ A (equal to Blinn's formula on
    a flat surface, see the bump tests)."""
    h, w = hmap.shape
    du, dv = np.array([1.0 / w, 0.0]), np.array([0.0, 1.0 / h])
    g = np.stack([(bilinear(hmap, uv + du) - bilinear(hmap, uv - du)) * w / 2,
                  (bilinear(hmap, uv + dv) - bilinear(hmap, uv - dv)) * h / 2], axis=-1) * strength
    grad = g @ np.asarray(uv_map[0])
    return an.unit(np.concatenate([-grad, np.ones(grad.shape[:-1] + (1,))], axis=-1))


def relief_reference(cam: wr.Camera, hmap: np.ndarray, cls_map: np.ndarray, depth: float,
                     uv_map=IDENTITY_UV):
    """Per pixel: inside mask, uv0 (base surface), duv (uv change from depth 0 to 1: the ray's
    tangential travel per unit depth, d_xy / |d_z|, times D, in uv), the analytic hit s and
    uv, and the colour class there (-1 off the quad)."""
    _, d, uv0, inside = plane_hit(cam, uv_map)
    duv = (d[..., :2] / np.abs(d[..., 2:3]) * depth) @ np.asarray(uv_map[0]).T
    s = relief_hit(hmap.astype(np.float64), uv0, duv)
    uv = uv0 + duv * s[..., None]
    row, col = texel_of(uv, cls_map.shape[1], cls_map.shape[0])
    cls = np.where(inside, cls_map[row, col], -1)
    return inside, uv0, duv, s, uv, cls


@pytest.mark.parametrize("layout", RELIEF_LAYOUTS)
def test_relief_parallax_of_raised_square(renderer, layout):
    """Height map 128^2: a raised square (h = 1, texels 48..79 both ways, i.e. |x|, |y| <
    0.25) on a floor h = 0, relief depth D = 0.3, seen from -y at ~54 degrees from the
    normal; colours from a map at twice the resolution: floor / wall (the one-texel ramps of
    the bilinear height field) / top. uv layouts: aligned, rotated + mirrored, sheared (the
    square then is a rotated square / parallelogram in the world, repeating at the corners).

    * per pixel, the colour is the one at the analytic ray / height-field intersection on
      >= 99 % of the pixels ~1 px away from a region boundary (measured: all), and on >= 99 %
      of those (>= 150; measured ~450-550, the wall band) where the colour at the base-surface
      uv (no parallax) would be another one;
    * in the centre column, the near edge of the visible floor is where the ray reaches the
      foot of the wall at depth D: the rendered edge row is within 1 px of the (interpolated)
      row where P0.y = y_foot - D tan(theta) (theta: the ray's angle from the normal), and the
      edge moved by >= 5 px from where it is without relief (P0.y = y_foot; measured 15 px);
    * depth is the base plane's (relative 1e-5): relief does not move the visible surface;
    * frame.normal is the bump normal of B = D * h (central differences one texel apart) at
      the analytic hit, within 1e-3, where that normal is insensitive to the hit's exact
      position (>= 50 of those pixels are on walls, tilted > 0.5 rad)."""
    n, depth = 128, 0.3
    hmap = np.zeros((n, n), np.float32)
    hmap[48:80, 48:80] = 1.0
    cls_map, colour = colour_classes(hmap, [FLOOR_RGB, WALL_RGB, TOP_RGB])
    cam = relief_camera()
    uv_map = UV_LAYOUTS[layout]
    mat = unlit(wr.Texture(colour, filter="nearest"), relief=wr.Relief(wr.Texture(hmap, srgb=False), depth=depth))
    frame = render(renderer, quad(uv_map), mat, cam, outputs=("color", "depth", "normal"))
    inside, uv0, duv, s, uv, cls = relief_reference(cam, hmap, cls_map, depth, uv_map)
    # relief changes what is shaded, not the visible surface: depth is the base plane's
    p, d, _, _ = plane_hit(cam, uv_map)
    z = an.camera_z(cam, p)
    assert np.abs(frame.depth[inside] / z[inside] - 1).max() < 1e-5
    mask = stable(cls)
    assert mask.sum() > 4000
    rgb = np.array([FLOOR_RGB, WALL_RGB, TOP_RGB], np.uint8)
    got = frame.color[..., :3]
    match = np.all(got == rgb[np.clip(cls, 0, 2)], axis=-1)
    frac = match[mask].mean()
    if frac < 0.99:
        save_diff("surface_relief_square", np.where(match, 0, 1) * mask, np.zeros(cls.shape, int))
    assert frac >= 0.99, f"only {frac:.2%} of the pixels show the analytic relief colour"
    # discrimination: where the colour at the base-surface uv (no parallax) is another class
    r0, c0 = texel_of(uv0, cls_map.shape[1], cls_map.shape[0])
    moved = mask & (cls_map[r0, c0] != cls)
    assert moved.sum() >= 150, moved.sum()
    assert match[moved].mean() >= 0.99, f"parallax band: only {match[moved].mean():.1%} match"

    # shading normal: the bump normal of B = D h at the relief hit, where that is insensitive
    # to the hit's position (changes < 1e-4 within 1e-4 in uv, ~3x the search's resolution)
    hm = hmap.astype(np.float64)
    want_n = height_normal(hm, uv, depth, uv_map)
    steady = mask.copy()
    for off in ([1e-4, 0], [-1e-4, 0], [0, 1e-4], [0, -1e-4]):
        steady &= np.abs(height_normal(hm, uv + np.asarray(off), depth, uv_map) - want_n).max(axis=-1) < 1e-4
    wall_n = steady & (want_n[..., 2] < np.cos(0.5))
    assert steady.sum() > 4000 and wall_n.sum() >= 50, (steady.sum(), wall_n.sum())
    n_err = np.abs(frame.normal - want_n).max(axis=-1)[steady]
    assert n_err.max() < 1e-3, f"relief shading normal off by {n_err.max():.2e}"

    if layout != "aligned":
        return
    # the near edge of the floor region in the centre column (viewer at -y: near = bottom rows)
    col = n // 2
    rows = np.flatnonzero(inside[:, col])[::-1]          # bottom (near) to top (far)
    y_foot = 2.0 * (1.0 - (80 + 0.5) / n) - 1.0          # centre of height texel row 80: the ramp starts
    is_floor = np.all(got[rows, col] == FLOOR_RGB, axis=-1)
    assert is_floor[0] and not is_floor.all()
    edge = rows[np.argmax(~is_floor)]                    # first row, from the bottom, that is not floor
    # predicted edge: the (interpolated) row where the ray from P0 reaches the foot of the wall
    # at depth D, i.e. P0.y + D tan(theta) = y_foot (theta: the ray's angle from the normal)
    reach = p[rows, col, 1] + depth * d[rows, col, 1] / -d[rows, col, 2] - y_foot   # increasing
    k = np.argmax(reach >= 0)
    predicted_row = rows[k] + reach[k] / (reach[k] - reach[k - 1]) * (rows[k - 1] - rows[k])
    assert abs(edge - predicted_row) <= 1.0, f"floor edge at row {edge}, predicted {predicted_row:.2f}"
    no_relief_edge = rows[p[rows, col, 1] >= y_foot][0]   # the same edge without parallax
    assert edge - no_relief_edge >= 5, (edge, no_relief_edge)


@pytest.mark.slow
def test_relief_linear_search_finds_thin_ridge(renderer):
    """Height map 128^2 with a thin ridge (h = 1 on texel rows 60..65: 0.047 wide in v) across
    the floor, D = 0.6: the ray's full-depth uv travel L ~ 0.4, so the ridge spans ~0.1 L and the
    midpoint sample uv0 + L / 2 of binary search alone lies beyond it for pixels whose analytic
    hit is on the ridge at depth s in [0.05, 0.33]. On those pixels (>= 150 of them) the
    default linear (24) + binary (8) search shows the ridge colour on >= 99 %, and binary search
    alone (linear_steps=1) shows the floor colour on >= 99 %."""
    n, depth = 128, 0.6
    hmap = np.zeros((n, n), np.float32)
    hmap[60:66, :] = 1.0
    cls_map, colour = colour_classes(hmap, [FLOOR_RGB, TOP_RGB, TOP_RGB])
    cam = relief_camera()
    inside, uv0, duv, s, uv, cls = relief_reference(cam, hmap, cls_map, depth)
    mid_uv = uv0 + 0.5 * duv
    ridge_v_max = 1.0 - 59.5 / n                         # where the ridge's upper ramp reaches 0
    mid_past = (bilinear(hmap.astype(np.float64), mid_uv) == 0.0) & (mid_uv[..., 1] > ridge_v_max)
    sel = inside & (cls > 0) & (s >= 0.05) & (s <= 0.33) & mid_past
    assert sel.sum() >= 150, sel.sum()
    got = {}
    for linear in (24, 1):
        mat = unlit(wr.Texture(colour, filter="nearest"),
                    relief=wr.Relief(wr.Texture(hmap, srgb=False), depth=depth, linear_steps=linear, binary_steps=8))
        got[linear] = render(renderer, quad(), mat, cam).color[..., :3]
    ridge = np.all(got[24] == TOP_RGB, axis=-1)[sel].mean()
    floor = np.all(got[1] == FLOOR_RGB, axis=-1)[sel].mean()
    assert ridge >= 0.99, f"linear + binary search shows the ridge on only {ridge:.1%}"
    assert floor >= 0.99, f"binary search alone shows the floor on only {floor:.1%} (it should miss)"


@pytest.mark.slow     # relief is in the default run through the parallax tests
@pytest.mark.parametrize("layout", RELIEF_LAYOUTS)
def test_relief_self_shadowing(renderer, layout):
    """A raised block (h = 1, |texel cols 38..69, rows 44..83|) on a floor, D = 0.2, lit by a
    directional light 20 degrees above the horizon from -x (shadow length D / tan 20 = 0.55)
    plus ambient; colour_linear with Relief.shadow_steps = 16 against 0. Analytic shadow of a
    floor hit: the segment from the hit towards the light up to the base surface passes under
    the height field somewhere. Pixels (8-neighbourhood stable) whose segment is blocked over
    >= 0.2 of its normalized rise (within the first 0.85, so 16 samples must catch it) and
    whose floor is flat (zero bump gradient): lit by ambient only with shadows (ka * colour
    within 1e-5), ka * colour + kd * colour * sin 20 without (within 1e-4). Pixels analytically
    unshadowed (floor or top): identical floats. uv layouts: aligned, rotated + mirrored, sheared."""
    n, depth, alpha = 128, 0.2, np.radians(20.0)
    hmap = np.zeros((n, n), np.float32)
    hmap[44:84, 38:70] = 1.0
    hm = hmap.astype(np.float64)
    cam = wr.Camera.look_at((0.3, -2.0, 1.8), (0.25, 0.0, 0.0), (0, 0, 1), fov_y=45.0, width=128, height=128)
    light = wr.DirectionalLight((np.cos(alpha), 0.0, -np.sin(alpha)))
    lights = [wr.AmbientLight(intensity=1.0), light]
    ka, kd, c = 0.25, 0.75, 0.8
    uv_map = UV_LAYOUTS[layout]
    out = {}
    for steps in (16, 0):
        mat = wr.Material(color=(c, c, c), ka=ka, kd=kd, ks=0.0,
                          relief=wr.Relief(wr.Texture(hmap, srgb=False), depth=depth, shadow_steps=steps))
        out[steps] = render(renderer, quad(uv_map), mat, cam, lights=lights,
                            outputs=("color_linear",)).color_linear[..., :3]

    cls_map = np.zeros((1, 1), int)
    inside, uv0, duv, s, uv, _ = relief_reference(cam, hmap, cls_map, depth, uv_map)
    h_hit = bilinear(hm, uv)
    floor = inside & (h_hit == 0.0)
    top = inside & (h_hit == 1.0)
    to_light = -np.asarray(light.direction)
    duv_l = (to_light[:2] / to_light[2] * depth) @ np.asarray(uv_map[0]).T   # uv per unit normalized rise
    rises = np.arange(1, 512) / 512
    blocked = np.stack([s - r > 1.0 - bilinear(hm, uv + duv_l * r) for r in rises], axis=-1)
    any_blocked = blocked.any(axis=-1) & floor
    # longest run of blocked samples within rise < 0.85
    early = blocked[..., rises < 0.85]
    run = np.zeros(early.shape[:-1], int)
    best = np.zeros_like(run)
    for k in range(early.shape[-1]):
        run = np.where(early[..., k], run + 1, 0)
        best = np.maximum(best, run)
    core = floor & (best >= 0.2 * 512)
    texel = 1.0 / n
    flat = np.ones(floor.shape, bool)
    for off in ([texel, 0], [-texel, 0], [0, texel], [0, -texel]):
        flat &= bilinear(hm, uv + np.asarray(off)) == 0.0
    label = np.select([~inside, top | (floor & ~any_blocked), core & flat], [-1, 0, 1], 2)
    m_lit, m_shadow = stable(label) & (label == 0), stable(label) & (label == 1)
    assert m_lit.sum() > 2000 and m_shadow.sum() > 150, (m_lit.sum(), m_shadow.sum())

    on, off = out[16], out[0]
    lit_diff = np.abs(on - off).max(axis=-1)[m_lit]
    assert lit_diff.max() == 0.0, f"unshadowed pixels changed by up to {lit_diff.max():.2e}"
    darker = (off - on)[m_shadow].min()
    assert darker > 0.1, f"self-shadowed floor pixels darker by only {darker:.3f}"
    err_on = np.abs(on[m_shadow] - ka * c).max()
    err_off = np.abs(off[m_shadow] - (ka * c + kd * c * np.sin(alpha))).max()
    assert err_off < 1e-4, f"unshadowed floor off by {err_off:.2e}"
    assert err_on < 1e-5, f"self-shadowed floor pixels are not ambient-only: off by {err_on:.2e}"


# ---------------------------------------------------------------------------------------------
# 6. sRGB decoding, specular maps, wrap modes and bilinear filtering
# ---------------------------------------------------------------------------------------------

def _top_camera(size: int) -> wr.Camera:
    return wr.Camera.orthographic_look_at((0.0, 0.0, 5.0), (0, 0, 0), (0, 1, 0), height_extent=2.0,
                                          width=size, height=size)


@pytest.mark.slow
def test_srgb_texture_roundtrip(renderer):
    """A mid-grey sRGB texture (byte 128) shown with colour = texture (ka = 1 under ambient 1):
    byte 128 back on every pixel; with srgb=False the same bytes are taken as linear 128/255
    and come back as the sRGB encoding of that, 188 (not 128)."""
    img = np.full((8, 8, 3), 128, np.uint8)
    cam = _top_camera(32)
    want = {True: 128, False: int(an.srgb_encode(128 / 255))}
    assert want[False] == 188
    for srgb in (True, False):
        frame = render(renderer, quad(), unlit(wr.Texture(img, srgb=srgb, filter="nearest")), cam)
        values = np.unique(frame.color[..., :3])
        assert values.tolist() == [want[srgb]], (srgb, values)


def test_specular_map_scales_ks_by_red(renderer):
    """specular_map with rgb (0.5, 1, 0) everywhere (srgb=False) and ks = 0.8 renders the same
    linear colour as ks = 0.4 without the map (within 1e-6 relative + 1e-7): it is the red
    channel that scales ks. The highlight makes the difference visible (> 0.05 somewhere)."""
    spec = wr.Texture(np.tile(np.array([0.5, 1.0, 0.0], np.float32), (4, 4, 1)), srgb=False)
    cam = wr.Camera.look_at((0.0, -1.2, 1.6), (0, 0, 0), (0, 0, 1), fov_y=60.0, width=64, height=64)
    lights = [wr.AmbientLight(intensity=0.2), wr.DirectionalLight((0.0, -0.8, -1.0))]
    base = dict(color=(0.6, 0.5, 0.4), ka=0.2, kd=0.5, shininess=10.0)
    got, want, none = (render(renderer, quad(), wr.Material(**base, **extra), cam, lights=lights,
                              outputs=("color_linear", "triangle_id"))
                       for extra in ({"ks": 0.8, "specular_map": spec}, {"ks": 0.4}, {"ks": 0.0}))
    mask = want.triangle_id >= 0
    assert mask.sum() > 1000
    a, b = got.color_linear[mask], want.color_linear[mask]
    assert np.all(np.abs(a - b) <= 1e-6 * np.abs(b) + 1e-7), np.abs(a - b).max()
    assert np.abs(b - none.color_linear[mask]).max() > 0.05


WRAP_IMG = np.array([[[255, 0, 0], [0, 255, 0], [0, 0, 255]],
                     [[255, 255, 0], [0, 255, 255], [255, 0, 255]]], dtype=np.uint8)   # 3 wide, 2 tall


def test_wrap_modes(renderer):
    """A 3 x 2 texture of six colours, nearest, on the quad with uvs from -1 to 2 (top-down
    orthographic, 96^2): every pixel ~1 px away from a texel boundary shows texel
    (wrap(floor((1 - v) H)), wrap(floor(u W))) for repeat / clamp / mirror as defined (exact
    bytes); the three predictions differ pairwise on >= 20 % of those pixels."""
    uv_map = (np.eye(2) * 1.5, np.array([0.5, 0.5]))        # x in [-1, 1] -> u in [-1, 2]
    cam = _top_camera(96)
    _, _, uv, inside = plane_hit(cam, uv_map)
    h, w = WRAP_IMG.shape[:2]
    col = np.floor(uv[..., 0] * w).astype(np.int64)
    row = np.floor((1 - uv[..., 1]) * h).astype(np.int64)
    mask = stable(np.where(inside, (row + 10) * 100 + col + 10, -1))
    assert mask.sum() > 5000
    want = {}
    for mode in ("repeat", "clamp", "mirror"):
        r, c = texel_of(uv, w, h, mode)
        want[mode] = WRAP_IMG[r, c]
        frame = render(renderer, quad(uv_map), unlit(wr.Texture(WRAP_IMG, wrap=mode, filter="nearest")), cam)
        match = np.all(frame.color[..., :3] == want[mode], axis=-1)[mask].mean()
        assert match == 1.0, f"{mode}: only {match:.2%} of the pixels show the predicted texel"
    for a, b in (("repeat", "clamp"), ("repeat", "mirror"), ("clamp", "mirror")):
        assert np.any(want[a] != want[b], axis=-1)[mask].mean() >= 0.2, (a, b)


@pytest.mark.parametrize("mode", ["repeat", "clamp", "mirror"])
def test_bilinear_wrap_matches_reference(renderer, mode):
    """filter="bilinear" (level 0, no mips) of the same six-colour 3 x 2 texture as linear
    floats (srgb=False), uvs from -1 to 2: the linear output equals the float64 bilinear
    reference with each of the four texels wrapped by the mode, within 1e-5 (float32)."""
    img = WRAP_IMG.astype(np.float32) / 255
    uv_map = (np.eye(2) * 1.5, np.array([0.5, 0.5]))
    cam = _top_camera(96)
    frame = render(renderer, quad(uv_map), unlit(wr.Texture(img, srgb=False, wrap=mode, filter="bilinear")),
                   cam, outputs=("color_linear",))
    _, _, uv, inside = plane_hit(cam, uv_map)
    want = bilinear(img.astype(np.float64), uv, mode)
    err = np.abs(frame.color_linear[..., :3] - want).max(axis=-1)[inside]
    assert err.max() < 1e-5, f"{mode}: bilinear off by {err.max():.2e}"
