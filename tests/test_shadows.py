"""Shadow maps against analytic shadows.

Every expected shadow is computed here in float64 by ray casting: for the point of a receiver
seen through a pixel centre (the analytic ray-plane hit, ``tests/analytic.py`` conventions),
the point is in shadow when the segment from it towards the light (a ray for a directional
light) hits an occluder (an analytic sphere, box or parallelogram). Written from the documented behaviour of
``wgraster.Shadow`` and ``wgraster/shadows.py``, not from the shaders.

What is measured, per render, against the same scene rendered with ``shadow=False``:
* "shadowed": some colour channel is darker than in the unshadowed render; with pcf > 1
  (fractional visibility) "shadowed" means visibility < 1/2, the visibility being recovered
  from the linear outputs as (shadowed - ambient only) / (unshadowed - ambient only).
* lit pixels must be *byte-identical* to the unshadowed render and umbra pixels byte-identical
  to the render without the shadowing light (visibility exactly 1 or 0 scales the light's
  term by exactly 1 or 0), except in a band along the analytic shadow boundary.

Tolerances:
* the boundary band: points whose analytic shadow state changes within ``margin`` world
  units in the receiver's plane are not compared byte for byte. ``margin`` is
  (pcf // 2 + 1 + normal_offset + light_offset + 0.5) shadow-map texels (world size at the
  receiver): the PCF kernel's reach from the lookup point (the tent-weighted kernel of
  pcf > 1 reaches (pcf + 1) / 2 texels, hard shadows the lookup's texel, within a texel), the
  lateral shift of the lookup point by the two offsets, and the half texel of the map's
  sampling of the occluder's edge.
* IoU of the shadowed region against the analytic one: >= 0.98 (directional), >= 0.95 (spot,
  point). Boundary pixels go either way by up to about a texel, and the tessellated spheres
  are inscribed in the analytic ones (chord gap ~3e-4 of the radius).
* sphere pixels "facing the light": N.L > 0.05, with N the interpolated shading normal; near
  the terminator a facet's geometric normal (within 1.37 degrees of the smooth normal for 5
  subdivisions) can face away from the light, and such a facet is legitimately shadowed by
  the sphere's own front.
"""

from __future__ import annotations

import dataclasses

import analytic as an
import numpy as np
import pytest
from conftest import save_diff

import wgraster as wr

ALL = ("color", "color_linear", "instance_id", "normal")
AMBIENT = wr.AmbientLight((1.0, 1.0, 1.0), 0.3)
FLOOR = wr.Material(color=(0.75, 0.75, 0.7), ka=0.3, kd=0.8, ks=0.2, shininess=20.0)
BALL = wr.Material(color=(0.9, 0.45, 0.3), ka=0.3, kd=0.8, ks=0.3, shininess=30.0)
HARD = wr.Shadow(pcf=1)
DEFAULT = wr.Shadow()



# ---------------------------------------------------------------------------------------------
# geometry and analytic helpers
# ---------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def ball_mesh() -> wr.Mesh:
    """Unit icosphere, 5 subdivisions, exact sphere normals as vertex normals."""
    v, f = an.icosphere(5)
    return wr.Mesh.from_arrays(v, f, normals=v)


def quad(corner, u, v) -> wr.Mesh:
    """The parallelogram corner, corner + u, corner + u + v, corner + v; its front (counter-
    clockwise) faces along u x v."""
    c, u, v = (np.asarray(a, dtype=np.float64) for a in (corner, u, v))
    n = an.unit(np.cross(u, v))
    return wr.Mesh.from_arrays([c, c + u, c + u + v, c + v], [[0, 1, 2], [0, 2, 3]],
                               normals=np.tile(n, (4, 1)))


def floor_quad(half: float) -> wr.Mesh:
    """[-half, half]^2 of the plane z = 0, facing +z."""
    return quad((-half, -half, 0.0), (2 * half, 0, 0), (0, 2 * half, 0))


def box(lo, hi) -> wr.Mesh:
    """Axis-aligned box, 4 vertices per side with that side's normal; faces wound outwards."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    pos, nrm, faces = [], [], []
    for axis in range(3):
        for side in (0, 1):
            n = np.zeros(3)
            n[axis] = 1.0 if side else -1.0
            a, b = (axis + 1) % 3, (axis + 2) % 3
            quad_pts = []
            for ca, cb in ((0, 0), (1, 0), (1, 1), (0, 1)):
                p = np.empty(3)
                p[axis] = hi[axis] if side else lo[axis]
                p[a] = hi[a] if ca else lo[a]
                p[b] = hi[b] if cb else lo[b]
                quad_pts.append(p)
            k = len(pos)
            # (a, b, n) is right-handed: the order above winds counter-clockwise about +n[axis]
            order = [0, 1, 2, 3] if side else [0, 3, 2, 1]
            pos += [quad_pts[i] for i in order]
            nrm += [n] * 4
            faces += [[k, k + 1, k + 2], [k, k + 2, k + 3]]
    return wr.Mesh.from_arrays(pos, faces, normals=nrm)


def scene_of(objects, lights) -> wr.Scene:
    """objects: [(mesh, material, transform or None)]."""
    scene = wr.Scene()
    for mesh, mat, transform in objects:
        scene.add(mesh, mat, transform=transform)
    for light in lights:
        scene.add(light)
    return scene


def shadowed_copy(light, shadow):
    return dataclasses.replace(light, shadow=shadow)


def render_trio(renderer, objects, light, shadow, cam, ambient=AMBIENT, outputs=ALL):
    """(with shadows, without shadows, ambient only) renders of the same scene."""
    with_s = renderer.render(scene_of(objects, [ambient, shadowed_copy(light, shadow)]), cam, outputs)
    plain = renderer.render(scene_of(objects, [ambient, shadowed_copy(light, False)]), cam, outputs)
    amb = renderer.render(scene_of(objects, [ambient]), cam, outputs)
    return with_s, plain, amb


def plane_points(cam: wr.Camera, normal, offset: float) -> np.ndarray:
    """The point of the plane normal . x = offset seen through every pixel centre."""
    o, d = an.pixel_rays(cam)
    n = np.asarray(normal, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (offset - o @ n) / (d @ n)
    return o + t[..., None] * d


def ray_box(o: np.ndarray, d: np.ndarray, lo, hi) -> np.ndarray:
    """Entry parameter of rays o + t d (t > 0) into the box [lo, hi]; inf on a miss."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = (lo - o) / d, (hi - o) / d
    tmin = np.nanmax(np.minimum(t0, t1), axis=-1)
    tmax = np.nanmin(np.maximum(t0, t1), axis=-1)
    hit = (tmax >= np.maximum(tmin, 0.0)) & (tmax > 0)
    return np.where(hit, np.maximum(tmin, 0.0), np.inf)


def ray_quad(o: np.ndarray, d: np.ndarray, corner, u, v) -> np.ndarray:
    """Parameter t > 0 where rays o + t d cross the parallelogram corner + a u + b v,
    0 <= a, b <= 1; inf on a miss."""
    c, u, v = (np.asarray(x, dtype=np.float64) for x in (corner, u, v))
    n = np.cross(u, v)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((c - o) @ n) / (d @ n)
    q = o + t[..., None] * d - c
    # solve q = a u + b v in the plane (least squares with the 2x2 Gram matrix)
    g = np.array([[u @ u, u @ v], [u @ v, v @ v]])
    ab = np.stack([q @ u, q @ v], axis=-1) @ np.linalg.inv(g).T
    inside = np.all((ab >= 0) & (ab <= 1), axis=-1) & (t > 0)
    return np.where(inside, t, np.inf)


def occluded(p: np.ndarray, light, spheres=(), boxes=(), quads=()) -> np.ndarray:
    """The segment from each point p towards the light (to the light's position for point and
    spot lights) hits one of the spheres [(centre, radius)], boxes [(lo, hi)] or
    parallelograms [(corner, u, v)]."""
    if isinstance(light, wr.DirectionalLight):
        d = np.broadcast_to(-np.asarray(light.direction, dtype=np.float64), p.shape)
        reach = np.full(p.shape[:-1], np.inf)
    else:
        to = np.asarray(light.position, dtype=np.float64) - p
        reach = np.linalg.norm(to, axis=-1)
        d = to / reach[..., None]
    out = np.zeros(p.shape[:-1], bool)
    for c, r in spheres:
        t = an.ray_sphere(p, d, c, r)
        out |= np.isfinite(t) & (t < reach)
    for lo, hi in boxes:
        out |= ray_box(p, d, lo, hi) < reach
    for corner, u, v in quads:
        out |= ray_quad(p, d, corner, u, v) < reach
    return out


def stable_occlusion(p: np.ndarray, axes, margin: float, light, spheres=(), boxes=(), quads=()):
    """(occluded at p, mask of points whose occlusion is the same at every offset of up to
    ``margin`` along the two in-plane ``axes`` and their diagonals)."""
    ref = occluded(p, light, spheres, boxes, quads)
    same = np.ones(ref.shape, bool)
    u, v = (np.asarray(a, dtype=np.float64) for a in axes)
    for a, b in ((1, 0), (-1, 0), (0, 1), (0, -1), (0.7, 0.7), (-0.7, 0.7), (0.7, -0.7), (-0.7, -0.7),
                 (0.5, 0), (-0.5, 0), (0, 0.5), (0, -0.5)):
        same &= occluded(p + margin * (a * u + b * v), light, spheres, boxes, quads) == ref
    return ref, same


def margin_texels(s: wr.Shadow) -> float:
    return s.pcf // 2 + 1.0 + s.normal_offset + s.light_offset + 0.5


def ortho_texel(scene: wr.Scene, s: wr.Shadow) -> float:
    """World size of a directional light's texel: the map spans the scene's bounding sphere
    (diameter = the bounds' diagonal)."""
    lo, hi = scene.bounds()
    return float(np.linalg.norm(hi - lo)) / s.resolution


def darker(a: wr.Frame, b: wr.Frame) -> np.ndarray:
    return np.any(a.color[..., :3] < b.color[..., :3], axis=-1)


def brighter(a: wr.Frame, b: wr.Frame) -> np.ndarray:
    return np.any(a.color[..., :3] > b.color[..., :3], axis=-1)


def same_bytes(a: wr.Frame, b: wr.Frame) -> np.ndarray:
    return np.all(a.color == b.color, axis=-1)


def visibility(with_s: wr.Frame, plain: wr.Frame, amb: wr.Frame) -> np.ndarray:
    """The light's visibility per pixel from the linear outputs (one shadowing light): its
    term with shadows over its term without, in the channel where that term is largest."""
    direct = plain.color_linear[..., :3].astype(np.float64) - amb.color_linear[..., :3]
    k = np.argmax(direct, axis=-1)[..., None]
    num = np.take_along_axis(with_s.color_linear[..., :3] - amb.color_linear[..., :3], k, -1)[..., 0]
    den = np.take_along_axis(direct, k, -1)[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 1e-4, num / den, 1.0)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


def fail_image(name: str, receiver: np.ndarray, got: np.ndarray, want: np.ndarray) -> str:
    """Diff image of two boolean masks over the receiver's pixels (red: they differ)."""
    return save_diff(name, np.where(receiver, got.astype(np.int32), -1),
                     np.where(receiver, want.astype(np.int32), -1))


def check(ok: bool, name: str, receiver, got, want, message: str) -> None:
    """Assert ``ok``; on failure write test-artifacts/<name>.png first."""
    if not ok:
        path = fail_image(name, receiver, got, want)
        pytest.fail(f"{message} (diff image: {path})")


def components(mask: np.ndarray) -> int:
    """Number of 4-connected components of a boolean image (min-label propagation)."""
    big = np.iinfo(np.int64).max
    lab = np.where(mask, np.arange(mask.size).reshape(mask.shape), big)
    while True:
        prev = lab
        pad = np.pad(lab, 1, constant_values=big)
        nb = np.minimum.reduce([pad[1:-1, 1:-1], pad[:-2, 1:-1], pad[2:, 1:-1], pad[1:-1, :-2],
                                pad[1:-1, 2:]])
        lab = np.where(mask, nb, big)
        if np.array_equal(lab, prev):
            return len(np.unique(lab[mask]))


def floor_shadow_checks(with_s, plain, amb, cam, light, shadow, texel, name, min_iou=0.98, **occluders):
    """The checks of test 1 on the floor z = 0: IoU of "shadowed" (visibility < 1/2) with the
    analytic shadow, lit and umbra bytes away from the boundary. Returns the shadowed mask."""
    assert not brighter(with_s, plain).any(), "a shadowed render is brighter somewhere"
    floor = with_s.instance_id == 0
    p = plane_points(cam, (0, 0, 1), 0.0)
    want, stable = stable_occlusion(p, ((1, 0, 0), (0, 1, 0)), margin_texels(shadow) * texel, light, **occluders)
    want &= floor
    got = (visibility(with_s, plain, amb) < 0.5) & floor
    assert want.sum() > 3000, "the analytic shadow is too small to judge"
    score = iou(got, want)
    check(score >= min_iou, name, floor, got, want, f"shadow IoU {score:.4f} < {min_iou}")
    bad = floor & stable & ~want & ~same_bytes(with_s, plain)
    check(not bad.any(), name + "_lit", floor, bad, np.zeros_like(bad),
          f"{bad.sum()} lit floor pixels differ from the unshadowed render")
    bad = floor & stable & want & ~same_bytes(with_s, amb)
    check(not bad.any(), name + "_umbra", floor, bad, np.zeros_like(bad),
          f"{bad.sum()} umbra floor pixels are not the ambient-only bytes")
    return got


# ---------------------------------------------------------------------------------------------
# 1. A sphere over a floor under the sun
# ---------------------------------------------------------------------------------------------

SUN = wr.DirectionalLight((0.35, -0.25, -1.0), color=(1.0, 0.95, 0.9), intensity=1.0)
BALL_C, BALL_R = np.array([-0.3, 0.2, 1.0]), 0.6
SUN_CAM = wr.Camera.look_at((-1.0, -3.6, 4.2), (0.0, 0.0, 0.4), fov_y=42.0, width=512, height=512)


@pytest.fixture(scope="module")
def sun_renders(renderer, ball_mesh):
    cache = {}

    def get(shadow: wr.Shadow):
        key = repr(shadow)
        if key not in cache:
            objects = [(floor_quad(2.0), FLOOR, None),
                       (ball_mesh, BALL, wr.translate(*BALL_C) @ wr.scale(BALL_R))]
            scene = scene_of(objects, [AMBIENT, SUN])
            cache[key] = (render_trio(renderer, objects, SUN, shadow, SUN_CAM), ortho_texel(scene, shadow))
        return cache[key]
    return get


@pytest.mark.parametrize("shadow", [HARD, DEFAULT], ids=["pcf1", "default"])
def test_sun_shadow_of_sphere_on_floor(sun_renders, shadow):
    """A sphere (r 0.6, 0.4 above the floor) over a 4 x 4 floor under a directional light, 512 x
    512 perspective view. Shadowed floor pixels (darker than the unshadowed render for pcf=1,
    whose visibility must be exactly 0 or 1; visibility < 1/2 for the default pcf=3) against
    the analytic shadow: IoU >= 0.98. Away from the boundary band, every lit floor pixel has
    the unshadowed render's bytes and every umbra pixel the ambient-only render's bytes; no
    pixel anywhere is brighter with shadows on."""
    (with_s, plain, amb), texel = sun_renders(shadow)
    assert not brighter(with_s, plain).any(), "a shadowed render is brighter somewhere"
    floor = with_s.instance_id == 0
    assert np.array_equal(floor, plain.instance_id == 0)
    p = plane_points(SUN_CAM, (0, 0, 1), 0.0)
    spheres = [(BALL_C, BALL_R)]
    want, stable = stable_occlusion(p, ((1, 0, 0), (0, 1, 0)), margin_texels(shadow) * texel, SUN, spheres)
    if shadow.pcf == 1:
        got = darker(with_s, plain)
        vis = visibility(with_s, plain, amb)[floor]
        assert np.all((np.abs(vis) < 1e-6) | (np.abs(vis - 1) < 1e-6)), "pcf=1 gives partial shadow"
    else:
        got = visibility(with_s, plain, amb) < 0.5
    name = f"shadows_sun_{shadow.pcf}"
    assert (want & floor).sum() > 8000, "the analytic shadow is too small to judge"
    score = iou(got & floor, want & floor)
    check(score >= 0.98, name, floor, got, want, f"shadow IoU {score:.4f} < 0.98 "
          f"({(got & ~want & floor).sum()} extra, {(want & ~got & floor).sum()} missing pixels)")
    lit = floor & stable & ~want
    bad = lit & ~same_bytes(with_s, plain)
    check(not bad.any(), name + "_lit", floor, bad, np.zeros_like(bad),
          f"{bad.sum()} lit floor pixels differ from the unshadowed render, e.g. (row, col) "
          f"{np.argwhere(bad)[:5].tolist()}")
    umbra = floor & stable & want
    assert umbra.sum() > 5000
    bad = umbra & ~same_bytes(with_s, amb)
    check(not bad.any(), name + "_umbra", floor, bad, np.zeros_like(bad),
          f"{bad.sum()} umbra floor pixels are not exactly the ambient-only value, e.g. "
          f"{np.argwhere(bad)[:5].tolist()}")


@pytest.mark.parametrize("shadow", [HARD, DEFAULT], ids=["pcf1", "default"])
def test_sun_lit_side_of_sphere_is_not_self_shadowed(sun_renders, shadow):
    """The same renders: every sphere pixel facing the light (N.L > 0.05; nothing else can
    occlude it) has the unshadowed render's bytes."""
    (with_s, plain, _), _ = sun_renders(shadow)
    ball = with_s.instance_id == 1
    ndl = with_s.normal @ -np.asarray(SUN.direction)
    facing = ball & (ndl > 0.05)
    assert facing.sum() > 10000
    bad = facing & ~same_bytes(with_s, plain)
    check(not bad.any(), f"shadows_sun_ball_{shadow.pcf}", ball, bad, np.zeros_like(bad),
          f"{bad.sum()} light-facing sphere pixels are darker than without shadows (N.L of "
          f"those: {np.round(np.sort(ndl[bad])[[0, -1]], 3).tolist() if bad.any() else []})")


def test_sun_map_covers_the_whole_scene(renderer, ball_mesh):
    """The directional map is fitted to the scene's bounds, not to a part of it: four small
    spheres near the corners of the 4 x 4 floor cast their shadows near the floor's corners
    and edges. Orthographic top view; the test-1 criteria (IoU >= 0.98, lit and umbra bytes),
    and every stable umbra pixel of each sphere's own shadow is shadowed."""
    centres = [np.array([x, y, 0.6]) for x in (-1.5, 1.5) for y in (-1.5, 1.5)]
    spheres = [(c, 0.35) for c in centres]
    objects = [(floor_quad(2.0), FLOOR, None)]
    objects += [(ball_mesh, BALL, wr.translate(*c) @ wr.scale(r)) for c, r in spheres]
    cam = wr.Camera.orthographic_look_at((0.0, 0.0, 6.0), (0, 0, 0), (0, 1, 0), height_extent=4.1,
                                         width=384, height=384)
    texel = ortho_texel(scene_of(objects, []), DEFAULT)
    with_s, plain, amb = render_trio(renderer, objects, SUN, DEFAULT, cam)
    got = floor_shadow_checks(with_s, plain, amb, cam, SUN, DEFAULT, texel, "shadows_sun_corners",
                              spheres=spheres)
    p = plane_points(cam, (0, 0, 1), 0.0)
    for c, r in spheres:
        own, stable = stable_occlusion(p, ((1, 0, 0), (0, 1, 0)), margin_texels(DEFAULT) * texel, SUN, [(c, r)])
        own &= stable & (with_s.instance_id == 0)
        assert own.sum() > 300
        check(got[own].all(), "shadows_sun_corners_own", with_s.instance_id == 0, got, own | (got & ~own),
              f"{(own & ~got).sum()} pixels of the shadow of the sphere at {c} are missing")


# ---------------------------------------------------------------------------------------------
# 2. No acne on a plane lit at any angle
# ---------------------------------------------------------------------------------------------

ACNE_CAM = wr.Camera.orthographic_look_at((0.0, 0.0, 5.0), (0, 0, 0), (0, 1, 0), height_extent=3.96,
                                          width=192, height=192)
AZIMUTHS = tuple(range(0, 180, 15))     # the light's azimuth against the map's texel grid


@pytest.mark.parametrize("pcf, angle", [pytest.param(p, a, id=f"pcf{p}-{a}deg") for p in (1, 3, 5)
                                        for a in (10, 45, 80)])
def test_no_acne_on_a_lit_plane(renderer, pcf, angle):
    """A 4 x 4 plane alone (the light's map is fitted to it) under a directional light at
    ``angle`` degrees from its normal, at 12 azimuths: shadows on must change no pixel.
    pcf=3 is the default; the other offsets are the defaults."""
    shadow = wr.Shadow(pcf=pcf)
    plane = [(floor_quad(2.0), wr.Material(color=(0.8, 0.8, 0.8), ka=0.1, kd=0.9, ks=0.0), None)]
    counts = {}
    for az in AZIMUTHS:
        a, b = np.radians(angle), np.radians(az)
        sun = wr.DirectionalLight((-np.sin(a) * np.cos(b), -np.sin(a) * np.sin(b), -np.cos(a)))
        with_s = renderer.render(scene_of(plane, [shadowed_copy(sun, shadow)]), ACNE_CAM, ("color", "instance_id"))
        plain = renderer.render(scene_of(plane, [sun]), ACNE_CAM, ("color", "instance_id"))
        on = with_s.instance_id == 0
        assert on.all()
        bad = ~same_bytes(with_s, plain)
        counts[az] = int(bad.sum())
        if bad.any() and len([c for c in counts.values() if c]) == 1:
            fail_image(f"shadows_acne_pcf{pcf}_{angle}deg_az{az}", on, bad, np.zeros_like(bad))
    assert not any(counts.values()), (
        f"self-shadowed pixels (of {on.size}) per light azimuth: "
        f"{ {az: c for az, c in counts.items() if c} }")


# ---------------------------------------------------------------------------------------------
# 3. A cube on the floor: the shadow is attached to its base
# ---------------------------------------------------------------------------------------------

CUBE_LO, CUBE_HI = np.array([-0.5, -0.5, 0.0]), np.array([0.5, 0.5, 1.0])
TOP_CAM = wr.Camera.orthographic_look_at((0.0, 0.0, 5.0), (0, 0, 0), (0, 1, 0), height_extent=3.0,
                                         width=512, height=512)


def _run(line: np.ndarray) -> int:
    """Length of the leading run of True."""
    return int(np.argmin(np.append(line, False)))


@pytest.mark.parametrize("angle", [30, 55])
def test_cube_shadow_touches_its_base(renderer, angle):
    """Seen straight from above (orthographic, +y up, +x right) the cube's silhouette is its
    footprint [-0.5, 0.5]^2 and its walls are edge-on. The sun comes from -x, -y (azimuth
    35 degrees, ``angle`` from the vertical), so the shadow lies along the +x and +y base
    edges. Measurement, for every pixel row crossing the +x edge and every column crossing
    the +y edge, 4 px clear of the corners: walking outwards from the silhouette's last
    pixel, ``gap`` = the number of floor pixels before the first shadowed one. Every gap must
    be <= 1 px ("shadowed": visibility < 1/2, so a PCF fringe does not count), and the run
    of shadowed pixels from there must end where the analytic (ray-cast) shadow along that
    line ends (see below). The light side is checked by the next test."""
    a, b = np.radians(angle), np.radians(35.0)
    sun = wr.DirectionalLight((np.sin(a) * np.cos(b), np.sin(a) * np.sin(b), -np.cos(a)))
    objects = [(floor_quad(2.0), FLOOR, None), (box(CUBE_LO, CUBE_HI), BALL, None)]
    with_s, plain, amb = render_trio(renderer, objects, sun, DEFAULT, TOP_CAM,
                                     outputs=("color", "color_linear", "instance_id"))
    cube = with_s.instance_id == 1
    floor = with_s.instance_id == 0
    shadowed = (visibility(with_s, plain, amb) < 0.5) & floor
    want = occluded(plane_points(TOP_CAM, (0, 0, 1), 0.0), sun, boxes=[(CUBE_LO, CUBE_HI)]) & floor
    centres = (np.arange(512) + 0.5) * 3.0 / 512 - 1.5          # x of columns, -y of rows
    foot = np.nonzero(np.abs(centres) < 0.5)[0]
    assert np.array_equal(cube, np.isin(np.arange(512)[:, None], foot) & np.isin(np.arange(512), foot)), \
        "the cube's silhouette is not its footprint"
    gaps, ends = {}, {}
    last = foot.max()
    lines = foot[4:-4]
    for edge, (got_lines, want_lines) in {
            "+x": (shadowed[lines, last + 1:], want[lines, last + 1:]),
            "+y": (shadowed[foot.min() - 1::-1, lines].T, want[foot.min() - 1::-1, lines].T)}.items():
        for k, g, w in zip(lines, got_lines, want_lines, strict=True):
            assert w[0], "the analytic shadow does not touch the base"
            gap = _run(~g)
            gaps[(edge, int(k))] = gap
            ends[(edge, int(k))] = (gap + _run(g[gap:]), _run(w))
    bad = {k: v for k, v in gaps.items() if v > 1}
    check(not bad, f"shadows_cube_{angle}", floor | cube, shadowed, want,
          f"shadow detached from the cube's base by up to {max(gaps.values())} px on {len(bad)} of "
          f"{len(gaps)} edge lines, e.g. (edge, line): gap {dict(list(bad.items())[:5])}")
    # The far end of the shadow: where it is the (straight, perpendicular) shadow of the top's
    # far edge, within 3 px of the analytic end (the lookup's lateral shift of
    # normal_offset * sin(angle) texels, half the PCF kernel and a pixel of sampling; a texel
    # is ~1 px here); everywhere, no shorter than the analytic run by more than 3 px.
    full = {e: max(v[1] for k, v in ends.items() if k[0] == e) for e in ("+x", "+y")}
    off = {k: v for k, v in ends.items() if v[0] < v[1] - 3 or (v[1] >= full[k[0]] - 1 and v[0] > v[1] + 3)}
    check(not off, f"shadows_cube_{angle}_end", floor | cube, shadowed, want,
          f"shadow runs (got, analytic) end more than 3 px apart: {dict(list(off.items())[:5])}")


CONTACT_BUG = ("false shadow at a concave contact: the floor pixel next to the base of a wall that "
               "faces the light is darkened, because the lookup's texel (and, with PCF, its "
               "neighbours) store the wall, which is nearer the light than the offset lookup point; "
               "the offsets are constant in texels and not scaled by the occluder's depth slope")


def _contact_case(pcf: int, angle: int):
    marks = [pytest.mark.xfail(strict=True, reason=CONTACT_BUG)] if pcf > 1 else []
    return pytest.param(pcf, angle, marks=marks, id=f"pcf{pcf}-{angle}deg")


@pytest.mark.parametrize("pcf, angle", [_contact_case(p, a) for p in (1, 3) for a in (30, 55)])
def test_floor_next_to_the_lit_side_of_a_cube_is_lit(renderer, pcf, angle):
    """The same scene: along the two light-facing walls (-x, -y), 4 px clear of the corners, the
    floor pixel next to the silhouette (its centre within 1 px of the wall) is lit: its bytes
    are the unshadowed render's."""
    a, b = np.radians(angle), np.radians(35.0)
    sun = wr.DirectionalLight((np.sin(a) * np.cos(b), np.sin(a) * np.sin(b), -np.cos(a)))
    objects = [(floor_quad(2.0), FLOOR, None), (box(CUBE_LO, CUBE_HI), BALL, None)]
    with_s, plain, _ = render_trio(renderer, objects, sun, wr.Shadow(pcf=pcf), TOP_CAM,
                                   outputs=("color", "instance_id"))
    centres = (np.arange(512) + 0.5) * 3.0 / 512 - 1.5
    foot = np.nonzero(np.abs(centres) < 0.5)[0]
    lines = foot[4:-4]
    floor = with_s.instance_id == 0
    assert floor[lines, foot.min() - 1].all() and floor[foot.max() + 1, lines].all()
    changed = ~same_bytes(with_s, plain) & floor
    bad = np.zeros_like(changed)
    bad[lines, foot.min() - 1] = changed[lines, foot.min() - 1]
    bad[foot.max() + 1, lines] = changed[foot.max() + 1, lines]
    check(not bad.any(), f"shadows_cube_lit_side_pcf{pcf}_{angle}", floor, bad, np.zeros_like(bad),
          f"{bad.sum()} of {2 * len(lines)} floor pixels next to the lit walls are darkened, e.g. "
          f"(row, col) {np.argwhere(bad)[:4].tolist()}")


# ---------------------------------------------------------------------------------------------
# 4. A point light's cube map: a shadow in each of the six directions
# ---------------------------------------------------------------------------------------------

WALL = wr.Material(color=(0.8, 0.8, 0.8), ka=0.3, kd=0.8, ks=0.0, double_sided=True)
BEAD = wr.Material(color=(0.3, 0.5, 0.9), ka=0.3, kd=0.8, ks=0.2)
AXES = np.eye(3)


def room_walls(lo, hi) -> list[tuple[wr.Mesh, np.ndarray, float]]:
    """The six walls of the box [lo, hi] as inward-facing quads: (mesh, inward normal, n . x)."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    walls = []
    for axis in range(3):
        a, b = (axis + 1) % 3, (axis + 2) % 3
        for side, at in ((+1, lo[axis]), (-1, hi[axis])):
            n = side * AXES[axis]
            corner = np.empty(3)
            corner[axis], corner[a], corner[b] = at, lo[a], lo[b]
            u, v = (hi[a] - lo[a]) * AXES[a], (hi[b] - lo[b]) * AXES[b]
            mesh = quad(corner, u, v) if np.dot(np.cross(u, v), n) > 0 else quad(corner, v, u)
            walls.append((mesh, n, float(n @ corner)))
    return walls


def point_shadow_check(renderer, ball_mesh, room_lo, room_hi, light_pos, beads, cams, face_walls, name):
    """Render the room (walls first, then the beads) from each camera with and without the
    point light's shadows; on every visible wall pixel compare "shadowed" (visibility < 1/2)
    with the analytic point-light occlusion by the beads. Returns per camera (IoU, analytic
    shadow pixels on wall ``face_walls[k]``, lit-band mismatches, umbra mismatches) and a list
    of failure messages."""
    walls = room_walls(room_lo, room_hi)
    objects = [(m, WALL, None) for m, _, _ in walls]
    objects += [(ball_mesh, BEAD, wr.translate(*c) @ wr.scale(r)) for c, r in beads]
    light = wr.PointLight(tuple(light_pos), intensity=9.0)
    shadow = DEFAULT
    problems, stats = [], []
    for k, cam in enumerate(cams):
        faced = []
        with_s, plain, amb = render_trio(renderer, objects, light, shadow, cam)
        assert not brighter(with_s, plain).any()
        got_all = visibility(with_s, plain, amb) < 0.5
        got = np.zeros(got_all.shape, bool)
        want = np.zeros_like(got)
        on_wall = np.zeros_like(got)
        lit_bad = np.zeros_like(got)
        umbra_bad = np.zeros_like(got)
        for w, (_, n, off) in enumerate(walls):
            mine = with_s.instance_id == w
            if not mine.any():
                continue
            p = plane_points(cam, n, off)[mine]
            # a cube-map texel spans 2 w / res world units at clip w (<= the distance d from the
            # light) across the face axis; sqrt(3) more allows for oblique receivers
            texel = 2.0 * np.linalg.norm(p - light_pos, axis=-1).max() / shadow.resolution * np.sqrt(3.0)
            axes = [AXES[(np.argmax(np.abs(n)) + 1) % 3], AXES[(np.argmax(np.abs(n)) + 2) % 3]]
            occ, stable = stable_occlusion(p, axes, texel * margin_texels(shadow), light, spheres=beads)
            want[mine] = occ
            got[mine] = got_all[mine]
            on_wall |= mine
            lit_bad[mine] = stable & ~occ & ~same_bytes(with_s, plain)[mine]
            umbra_bad[mine] = stable & occ & ~same_bytes(with_s, amb)[mine]
            if k < len(face_walls) and w == face_walls[k]:
                faced.append(int(occ.sum()))
        score = iou(got, want)
        stats.append((round(score, 4), faced[0] if faced else 0, int(lit_bad.sum()), int(umbra_bad.sum())))
        if score < 0.95 or lit_bad.any() or umbra_bad.any():
            path = fail_image(f"{name}_cam{k}", on_wall, got, want)
            problems.append(f"camera {k}: IoU {score:.4f}, {lit_bad.sum()} lit and {umbra_bad.sum()} umbra "
                            f"pixels off (diff image {path})")
    return stats, problems


@pytest.mark.slow
def test_point_light_shadows_in_all_six_directions(renderer, ball_mesh):
    """A point light at the centre of a closed 6 x 6 x 6 room (inward double-sided walls, so
    there are receivers in every direction), a bead of radius 0.35 at distance 1.3 along each
    of +x, -x, +y, -y, +z, -z: each bead's shadow is a disc at the centre of one wall, i.e.
    the centre of one cube face. One camera per wall, inside the room, looking at it from an
    off-axis point (so the bead does not hide its own shadow). Per camera: shadowed wall
    pixels (visibility < 1/2) against the analytic occlusion, IoU >= 0.95; lit and umbra
    pixels away from the boundary byte-identical to the unshadowed / ambient-only renders;
    and each camera's analytic shadow covers > 1500 pixels of the wall it faces."""
    beads = [(1.3 * s * AXES[a], 0.35) for a in range(3) for s in (1, -1)]
    cams = []
    for a in range(3):
        for s in (1, -1):
            f = s * AXES[a]
            u, v = AXES[(a + 1) % 3], AXES[(a + 2) % 3]
            eye = -1.2 * f + 1.1 * u + 0.9 * v
            cams.append(wr.Camera.look_at(eye, 3.0 * f, up=v, fov_y=60.0, width=256, height=256,
                                          near=0.05, far=20.0))
    # room_walls order: -x side (normal +x), +x side, -y, +y, -z, +z; camera k looks at s * axis a
    faced = [2 * a + (1 if s > 0 else 0) for a in range(3) for s in (1, -1)]
    stats, problems = point_shadow_check(renderer, ball_mesh, (-3, -3, -3), (3, 3, 3), np.zeros(3), beads,
                                         cams, faced, "shadows_point")
    for k, (_, n_want, _, _) in enumerate(stats):
        assert n_want > 1500, f"camera {k} sees only {n_want} analytic shadow pixels"
    assert not problems, "; ".join(problems) + f"; stats {stats}"


@pytest.mark.slow
def test_point_light_shadows_across_cube_face_seams(renderer, ball_mesh):
    """The same room stretched to 6 x 12 x 12 around the light: on the walls x = +-3 the cube
    faces meet along the lines |y| = 3 and |z| = 3, in the middle of the wall. Beads towards
    (+-1, +-1, 0), (+-1, 0, +-1), (1, 1, 1) and (-1, -1, -1) cast shadows centred on those seams
    (and on the points where three faces meet), each shadow read from two or three cube faces. One
    camera per wall; the same criteria as the six-direction test: a lookup near a seam must use
    the face its point projects into, with no leak of light and no missing part along the seam."""
    dirs = [(1, 1, 0), (1, -1, 0), (1, 0, 1), (1, 0, -1), (1, 1, 1)]
    beads = [(1.5 * s * an.unit(d), 0.3) for d in dirs for s in (1, -1)]
    cams = [wr.Camera.look_at((-2.6 * s, 0.3, 0.2), (3.0 * s, 0.3, 0.2), up=(0, 0, 1), fov_y=95.0, width=320,
                              height=320, near=0.05, far=30.0) for s in (1, -1)]
    stats, problems = point_shadow_check(renderer, ball_mesh, (-3, -6, -6), (3, 6, 6), np.zeros(3), beads,
                                         cams, [1, 0], "shadows_point_seams")
    for k, (_, n_want, _, _) in enumerate(stats):
        assert n_want > 5 * 1500, f"camera {k} sees only {n_want} analytic shadow pixels"
    assert not problems, "; ".join(problems) + f"; stats {stats}"


# ---------------------------------------------------------------------------------------------
# 5. A spot light: shadow and cone
# ---------------------------------------------------------------------------------------------

def test_spot_light_shadow_and_cone(renderer, ball_mesh):
    """Two spheres under a spot light (inner 22, outer 32 degrees) above a floor: one near the
    axis, one whose shadow falls 22 to 30 degrees off the axis (between the inner and outer
    cones, near the edge of the map, whose field of view is the outer cone plus 2 degrees).
    Orthographic top view. Shadowed floor pixels (visibility < 1/2) against the analytic
    occlusion from the spot's position: IoU >= 0.95, and every stable pixel of each sphere's
    own shadow shadowed; lit and umbra pixels away from the boundary byte-identical to the
    unshadowed and ambient renders; outside the outer cone (cos < cos(outer) - 1e-5) every
    floor pixel is exactly the ambient value K_A I_AL (the sRGB encoding of it, and the
    ambient-only render's bytes)."""
    pos = np.array([0.2, -0.1, 3.0])
    axis = an.unit([0.1, 0.05, -1.0])
    spot = wr.SpotLight(tuple(pos), tuple(axis), intensity=6.0, inner_angle=22.0, outer_angle=32.0)
    side = an.unit(np.cross(axis, [0.0, 0.0, 1.0]))
    off26 = np.cos(np.radians(26)) * axis + np.sin(np.radians(26)) * side
    spheres = [(pos + 1.8 * axis + 0.1 * side, 0.4), (pos + 2.0 * off26, 0.15)]
    objects = [(floor_quad(3.0), FLOOR, None)]
    objects += [(ball_mesh, BALL, wr.translate(*c) @ wr.scale(r)) for c, r in spheres]
    cam = wr.Camera.orthographic_look_at((0.0, 0.0, 6.0), (0, 0, 0), (0, 1, 0), height_extent=6.0,
                                         width=384, height=384)
    with_s, plain, amb = render_trio(renderer, objects, spot, DEFAULT, cam)
    assert not brighter(with_s, plain).any()
    floor = with_s.instance_id == 0
    p = plane_points(cam, (0, 0, 1), 0.0)
    cos_axis = an.unit(p - pos) @ axis
    outside = floor & (cos_axis < np.cos(np.radians(32.0)) - 1e-5)
    lit_cone = floor & (cos_axis > np.cos(np.radians(22.0)) + 1e-5)
    assert outside.sum() > 20000 and lit_cone.sum() > 12000
    # texel of the spot's map at distance d: 2 tan(fov / 2) d / res with fov = 2 outer + 4
    dist = np.linalg.norm(p - pos, axis=-1)
    texel = 2 * np.tan(np.radians(34.0)) * float(dist[floor & ~outside].max()) / DEFAULT.resolution
    want, stable = stable_occlusion(p, ((1, 0, 0), (0, 1, 0)), texel * margin_texels(DEFAULT), spot, spheres)
    want &= floor & ~outside
    got = (visibility(with_s, plain, amb) < 0.5) & floor
    # each sphere's shadow is there
    for c, r in spheres:
        own = occluded(p, spot, spheres=[(c, r)]) & floor & ~outside & stable
        assert own.sum() > 300
        check(got[own].all(), "shadows_spot_own", floor, got, own | (got & ~own),
              f"{(own & ~got).sum()} pixels of the shadow of the sphere at {c} are missing")
    score = iou(got, want)
    check(score >= 0.95, "shadows_spot", floor, got, want, f"spot shadow IoU {score:.4f} < 0.95")
    lit = floor & stable & ~want & ~outside
    bad = lit & ~same_bytes(with_s, plain)
    check(not bad.any(), "shadows_spot_lit", floor, bad, np.zeros_like(bad),
          f"{bad.sum()} lit floor pixels differ from the unshadowed render")
    umbra = floor & stable & want
    bad = umbra & ~same_bytes(with_s, amb)
    check(not bad.any(), "shadows_spot_umbra", floor, bad, np.zeros_like(bad),
          f"{bad.sum()} umbra floor pixels are not the ambient-only bytes")
    ambient = FLOOR.ka * AMBIENT.intensity * np.asarray(FLOOR.color)
    bad = outside & ~(same_bytes(with_s, amb) & np.all(with_s.color[..., :3] == an.srgb_encode(ambient), -1))
    check(not bad.any(), "shadows_spot_outside", floor, bad, np.zeros_like(bad),
          f"{bad.sum()} floor pixels outside the outer cone are not exactly the ambient value")
    np.testing.assert_allclose(with_s.color_linear[..., :3][outside],
                               np.broadcast_to(ambient, (outside.sum(), 3)), rtol=1e-6)


# ---------------------------------------------------------------------------------------------
# 6. Determinism, and the 32-bit visibility path
# ---------------------------------------------------------------------------------------------

OUTPUTS = ("color", "color_linear", "depth", "normal", "triangle_id", "instance_id")


def _busy_scene(ball_mesh) -> wr.Scene:
    """Every light kind with shadows, and every shading mode (Gouraud lights its vertices with
    the shadow maps in a pass of its own)."""
    objects = [(floor_quad(2.5), FLOOR, None),
               (ball_mesh, BALL, wr.translate(-0.5, 0.3, 0.7) @ wr.scale(0.5)),
               (ball_mesh, dataclasses.replace(BALL, shading="gouraud"), wr.translate(0.8, 0.6, 0.5) @ wr.scale(0.4)),
               (box((0.2, -1.2, 0.0), (0.9, -0.5, 0.6)), dataclasses.replace(FLOOR, shading="flat"), None),
               (quad((-1.5, -1.0, 0.3), (0.8, 0.0, 0.2), (0.0, 0.7, 0.5)),
                dataclasses.replace(BALL, double_sided=True), None)]
    lights = [AMBIENT, wr.DirectionalLight((0.3, -0.4, -1.0), intensity=0.6, shadow=True),
              wr.SpotLight((1.5, 1.5, 2.5), (-0.5, -0.5, -1.0), intensity=4.0, outer_angle=40.0,
                           shadow=wr.Shadow(resolution=512, pcf=5)),
              wr.PointLight((-0.3, -0.3, 1.6), intensity=1.5, shadow=wr.Shadow(resolution=256, pcf=1))]
    return scene_of(objects, lights)


def test_shadows_are_deterministic_and_match_the_32_bit_path(renderer, renderer32, ball_mesh):
    """The same scene rendered twice (with a different scene in between, so the shadow maps
    and raster buffers are reused dirty) is byte-identical in every output; and the path
    without 64-bit atomics gives the same bytes."""
    cam = wr.Camera.look_at((2.5, -3.0, 2.8), (0.0, 0.0, 0.3), fov_y=50.0, width=320, height=240)
    scene = _busy_scene(ball_mesh)
    first = renderer.render(scene, cam, OUTPUTS)
    other = scene_of([(floor_quad(1.0), FLOOR, None)],
                     [wr.PointLight((0.0, 0.0, 1.0), shadow=wr.Shadow(resolution=1024))])
    renderer.render(other, wr.Camera.look_at((0, -2, 2), (0, 0, 0), width=400, height=300), OUTPUTS)
    second = renderer.render(scene, cam, OUTPUTS)
    narrow = renderer32.render(scene, cam, OUTPUTS)
    # the scene really has shadows from each light: turning on one light's shadow alone
    # changes a sizeable number of pixels
    objects = [(n.mesh, n.material, n.transform) for n in scene.nodes]
    off = [shadowed_copy(x, False) if hasattr(x, "shadow") else x for x in scene.lights]
    plain = renderer.render(scene_of(objects, off), cam, ("color",))
    for i, light in enumerate(scene.lights):
        if getattr(light, "shadow", None) is not None:
            only = renderer.render(scene_of(objects, off[:i] + [light] + off[i + 1:]), cam, ("color",))
            changed = int((~same_bytes(only, plain)).sum())
            assert changed > 2000, f"the shadow of {type(light).__name__} changes only {changed} pixels"
    hit = first.instance_id >= 0
    for name in OUTPUTS:
        a, b, c = getattr(first, name), getattr(second, name), getattr(narrow, name)
        for other, what in ((b, "two renders differ"), (c, "the 32-bit path differs")):
            if a.tobytes() != other.tobytes():
                h, w = a.shape[:2]
                diff = np.any(np.ascontiguousarray(a).view(np.uint8).reshape(h, w, -1) !=
                              np.ascontiguousarray(other).view(np.uint8).reshape(h, w, -1), axis=-1)
                path = fail_image(f"shadows_determinism_{name}", hit, diff, np.zeros_like(diff))
                pytest.fail(f"{name}: {what} in {diff.sum()} pixels (diff image: {path})")


# ---------------------------------------------------------------------------------------------
# 7. Closed meshes, open double-sided surfaces and back faces
# ---------------------------------------------------------------------------------------------

SUN7 = wr.DirectionalLight((0.45, 0.3, -1.0))
# looking straight down, the image rotated 25 degrees so that no box edge runs along a pixel row
TOP7 = wr.Camera.orthographic_look_at((0.0, 0.0, 6.0), (0, 0, 0), (np.sin(0.44), np.cos(0.44), 0.0),
                                      height_extent=4.0, width=384, height=384)


def test_closed_box_casts_one_shadow(renderer):
    """A closed, single-sided (back-culled) box floating above the floor: the shadow map draws
    both its near and far sides, and the nearest one occludes. The floor shows one shadow (one
    4-connected region of shadowed pixels, against the analytic one with the test-1 criteria),
    not a second one from the far side, and the box's light-facing faces are not shadowed by
    its own far side (bytes of the unshadowed render)."""
    lo, hi = np.array([-0.9, -0.7, 0.7]), np.array([0.5, 0.5, 1.2])
    objects = [(floor_quad(2.0), FLOOR, None), (box(lo, hi), BALL, None)]
    scene = scene_of(objects, [SUN7])
    texel = ortho_texel(scene, DEFAULT)
    with_s, plain, amb = render_trio(renderer, objects, SUN7, DEFAULT, TOP7)
    got = floor_shadow_checks(with_s, plain, amb, TOP7, SUN7, DEFAULT, texel, "shadows_box", boxes=[(lo, hi)])
    assert components(got) == 1, f"the box casts {components(got)} separate shadows"
    top = with_s.instance_id == 1                    # seen from above: the box's top face
    assert top.sum() > 5000
    bad = top & ~same_bytes(with_s, plain)
    check(not bad.any(), "shadows_box_top", top, bad, np.zeros_like(bad),
          f"{bad.sum()} pixels of the box's lit top face are self-shadowed")


@pytest.mark.parametrize("double_sided", [False, True], ids=["single", "double"])
@pytest.mark.parametrize("facing", ["up", "down"])
def test_open_quad_occludes_from_either_side(renderer, double_sided, facing):
    """An open quad (two triangles) above the floor, its front facing the light (up) or away
    from it (down), back-culled or double-sided: the shadow map draws both sides, so all four
    cast the same analytic shadow (test-1 criteria) and the floor bytes are identical for all
    four wherever the floor is visible in all of them."""
    corner, u, v = np.array([-0.7, -0.5, 0.9]), np.array([1.1, 0.3, 0.1]), np.array([-0.2, 0.8, -0.15])
    if facing == "down":
        corner, u, v = corner + v, u, -v                    # the same parallelogram, wound the other way
    mesh = quad(corner, u, v)
    assert (np.cross(u, v)[2] > 0) == (facing == "up")
    objects = [(floor_quad(2.0), FLOOR, None), (mesh, dataclasses.replace(BALL, double_sided=double_sided), None)]
    texel = ortho_texel(scene_of(objects, [SUN7]), DEFAULT)
    with_s, plain, amb = render_trio(renderer, objects, SUN7, DEFAULT, TOP7)
    floor_shadow_checks(with_s, plain, amb, TOP7, SUN7, DEFAULT, texel,
                        f"shadows_quad_{facing}_{'double' if double_sided else 'single'}",
                        quads=[(corner, u, v)])
    # the same bytes on the floor as the reference variant (up, single-sided)
    ref_corner, ref_u, ref_v = np.array([-0.7, -0.5, 0.9]), np.array([1.1, 0.3, 0.1]), np.array([-0.2, 0.8, -0.15])
    ref_objects = [(floor_quad(2.0), FLOOR, None), (quad(ref_corner, ref_u, ref_v), BALL, None)]
    ref = renderer.render(scene_of(ref_objects, [AMBIENT, shadowed_copy(SUN7, DEFAULT)]), TOP7, ALL)
    both = (with_s.instance_id == 0) & (ref.instance_id == 0)
    bad = both & ~same_bytes(with_s, ref)
    check(not bad.any(), f"shadows_quad_same_{facing}_{double_sided}", both, bad, np.zeros_like(bad),
          f"{bad.sum()} floor pixels differ from the up-facing single-sided quad's render")


def test_back_faces_do_not_shadow_lit_front_faces(renderer):
    """Surfaces lit on the side the camera sees must not be darkened by their own back side:
    (a) a double-sided quad lit from behind and seen from behind (its back face is the lit
    one, shaded with the flipped normal, and the lookup is offset to the light's side);
    (b) a thin closed slab (0.04 thick) whose far side lies just behind its lit top.
    Every pixel of the lit faces equals the unshadowed render."""
    sun = wr.DirectionalLight((0.3, -0.2, 1.0))            # shining upwards, onto back faces
    double = dataclasses.replace(FLOOR, double_sided=True)
    sheet = quad((-1.0, -1.0, 0.0), (2.0, 0.0, 0.0), (0.0, 2.0, 0.0))   # front faces +z
    below = wr.Camera.orthographic_look_at((0.0, 0.0, -4.0), (0, 0, 0), (0, 1, 0), height_extent=1.8,
                                           width=192, height=192)
    with_s, plain, _ = render_trio(renderer, [(sheet, double, None)], sun, DEFAULT, below)
    assert (with_s.instance_id == 0).all()
    assert np.allclose(with_s.normal, (0.0, 0.0, -1.0))    # the back face, lit from its side
    assert (plain.color_linear[..., 0] > FLOOR.ka * AMBIENT.intensity * FLOOR.color[0] + 0.1).all()
    bad = ~same_bytes(with_s, plain)
    check(not bad.any(), "shadows_back_lit_sheet", with_s.instance_id == 0, bad, np.zeros_like(bad),
          f"{bad.sum()} pixels of the back-lit double-sided sheet are self-shadowed")

    slab = box((-1.0, -1.0, -0.04), (1.0, 1.0, 0.0))
    sun_down = wr.DirectionalLight((0.3, -0.2, -1.0))
    above = wr.Camera.orthographic_look_at((0.0, 0.0, 4.0), (0, 0, 0), (0, 1, 0), height_extent=1.8,
                                           width=192, height=192)
    with_s, plain, _ = render_trio(renderer, [(slab, FLOOR, None)], sun_down, DEFAULT, above)
    assert (with_s.instance_id == 0).all()
    bad = ~same_bytes(with_s, plain)
    check(not bad.any(), "shadows_slab_top", with_s.instance_id == 0, bad, np.zeros_like(bad),
          f"{bad.sum()} pixels of the thin slab's lit top are self-shadowed by its bottom")


# ---------------------------------------------------------------------------------------------
# 8. Smooth PCF edges: the shadow term is continuous in the lookup position
# ---------------------------------------------------------------------------------------------

EDGE_DIR = np.array([np.cos(np.radians(20.0)), np.sin(np.radians(20.0)), 0.0])   # 20 deg off the texel rows
EDGE_NORMAL = np.array([-EDGE_DIR[1], EDGE_DIR[0], 0.0])                       # towards the occluder
EDGE_TEXELS = 36                # map texels across the image


@pytest.mark.parametrize("pcf", [2, 3, 5])
def test_pcf_shadow_edge_has_no_staircase(renderer, pcf):
    """A straight shadow edge at 20 degrees to the map's texel rows, texels larger than pixels:
    a quad at z = 0.5 over the half-plane EDGE_NORMAL . x > 0 of a 4 x 4 floor, the light
    straight down (so the offsets move the lookup along the light's axis only, and a pixel
    step moves it s = 36 / 192 texels along one axis of the map), an orthographic camera
    between the two looking down at the floor. The documented kernel is a box of ``pcf``
    texels whose comparisons are bilinearly weighted (a tent), so the shadow term is a
    continuous, piecewise-bilinear function of the lookup position whose slope along a map
    axis is at most 1 / pcf per texel. Measured on the visibility of every floor pixel:
    * monotone: it never decreases away from the occluder (along rows and along columns);
    * no step between row or column neighbours larger than s / pcf (+1e-4 for the float32
      colour arithmetic). A box filter of the lookup's texel and its neighbours is a
      staircase instead: constant within a texel, stepping by multiples of 1 / pcf^2 where
      the lookup crosses into the next texel (up to 1/2, 1/3 and 1/5 for pcf 2, 3 and 5);
    * centred on the lookup point: the mean over the pixels within 0.05 texel of the
      analytic edge is 1/2 within 0.03 (~100 pixels along 38 texels of edge);
    * as wide as the kernel: beyond its reach from the edge, (pcf + 1) / 2 texels along each
      map axis, i.e. (pcf + 1) / 2 (|cos 20| + |sin 20|) texels across the edge, the lit side
      has the unshadowed render's bytes and the shadowed side the ambient-only render's."""
    floor = [(floor_quad(2.0), FLOOR, None)]
    occluder = [(quad(-1.5 * EDGE_DIR + (0, 0, 0.5), 3.0 * EDGE_DIR, 1.5 * EDGE_NORMAL), FLOOR, None)]
    sun = wr.DirectionalLight((0.0, 0.0, -1.0))
    texel = ortho_texel(scene_of(floor + occluder, []), DEFAULT)
    size = 192
    cam = wr.Camera.orthographic_look_at((0.0, 0.0, 0.3), (0, 0, 0), (0, 1, 0), height_extent=EDGE_TEXELS * texel,
                                         width=size, height=size, near=0.01, far=1.0)
    with_s, plain, amb = render_trio(renderer, floor + occluder, sun, wr.Shadow(pcf=pcf), cam,
                                     outputs=("color", "color_linear", "instance_id"))
    assert (with_s.instance_id == 0).all()
    vis = visibility(with_s, plain, amb)
    d = plane_points(cam, (0, 0, 1), 0.0) @ EDGE_NORMAL / texel      # texels from the edge, + in shadow
    step = EDGE_TEXELS / size / pcf + 1e-4
    # image rows run along -y and columns along +x: both away from the occluder
    for axis, along in ((0, "columns"), (1, "rows")):
        diff = np.diff(vis, axis=axis)
        assert diff.min() >= -1e-5, f"the shadow term falls by {-diff.min():.4f} away from the occluder ({along})"
        bad = np.pad(np.abs(diff) > step, [(0, axis == 0), (0, axis == 1)])
        if bad.any():
            path = fail_image(f"shadows_pcf{pcf}_staircase", np.ones_like(bad), bad, np.zeros_like(bad))
            pytest.fail(f"{bad.sum()} neighbouring pixels along the {along} differ by up to "
                        f"{np.abs(diff).max():.4f} > s / pcf = {step:.4f}: a staircase (image: {path})")
    on_edge = np.abs(d) < 0.05
    assert on_edge.sum() > 100
    assert abs(vis[on_edge].mean() - 0.5) <= 0.03, f"mean shadow term on the edge {vis[on_edge].mean():.4f}"
    # a texel centre within (pcf + 1) / 2 texels of the lookup point along both map axes (the
    # world's x and y here) has a weight; the map samples the occluder at texel centres
    reach = (pcf + 1) / 2 * (abs(EDGE_NORMAL[0]) + abs(EDGE_NORMAL[1])) + 0.01
    assert (d < -reach).sum() > 1000 and (d > reach).sum() > 1000
    assert same_bytes(with_s, plain)[d < -reach].all(), "lit beyond the kernel's reach: not the unshadowed bytes"
    assert same_bytes(with_s, amb)[d > reach].all(), "shadowed beyond the kernel's reach: not the ambient bytes"
