"""Transparency (Material opacity / alpha_mode / alpha_cutoff): blended surfaces against the
NumPy reference (tests/reference.py: every fragment by the raster's own rules, sorted per
pixel and composited front to back in float64), order independence, more layers per pixel
than one round holds, determinism, mask cut-outs in the image and in shadow maps, the AOVs
of render(aovs=...), multi-sample frames and bad input.

Scenes are self-lit (ka = kd = ks = 0, an emission colour, no light) so that each fragment's
linear radiance is a known constant, and drawn through the identity camera (conftest's
ndc_camera: mesh positions are clip-space x, y, z with w = 1), so that the reference sees
the very vertices the GPU does. Reference triangle ids are global: every part's triangles
in scene order, as the visibility key's."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest
from analytic import srgb_encode
from conftest import clip_of, ndc_camera
from reference import Composite, composite, fragments, key_triangle, nearest, rasterize
from test_shadows import box

import wgraster as wr
from wgraster import samples as S
from wgraster.layouts import LAYER_SLOTS as K

W = H = 128
FLOOR_Z = 0.9
FLOOR_RGB = (0.05, 0.09, 0.14)


# ---------------------------------------------------------------------------------------------
# scenes and their reference
# ---------------------------------------------------------------------------------------------

def unlit(rgb, opacity: float = 1.0, alpha_mode: str | None = None, **extra) -> wr.Material:
    """A self-lit material: its radiance is ``rgb`` whatever the lights."""
    return wr.Material(color=(0, 0, 0), ka=0, kd=0, ks=0, emission=tuple(rgb), opacity=opacity,
                       alpha_mode=alpha_mode, double_sided=True, **extra)


@dataclasses.dataclass
class Part:
    """One node: triangles (n, 3, 3) of NDC (x, y, z) vertices, self-lit with ``rgb``."""

    tris: np.ndarray
    rgb: tuple[float, float, float]
    opacity: float = 1.0
    alpha_mode: str | None = None

    @property
    def mode(self) -> str:
        return self.material().resolved_alpha_mode

    def material(self) -> wr.Material:
        return unlit(self.rgb, self.opacity, self.alpha_mode)


def quad_tris(x0: float, y0: float, x1: float, y1: float, z: float) -> np.ndarray:
    return np.array([[[x0, y0, z], [x1, y0, z], [x1, y1, z]], [[x0, y0, z], [x1, y1, z], [x0, y1, z]]])


def floor() -> Part:
    """An opaque quad behind everything, past the image's edges."""
    return Part(quad_tris(-1.5, -1.5, 1.5, 1.5, FLOOR_Z), FLOOR_RGB)


def scene_of(parts: list[Part], background=(0.0, 0.0, 0.0, 0.0)) -> wr.Scene:
    scene = wr.Scene(background=background)
    for part in parts:
        faces = np.arange(3 * len(part.tris)).reshape(-1, 3)
        scene.add(wr.Mesh.from_arrays(part.tris.reshape(-1, 3), faces), material=part.material())
    return scene


def srgb_decode(s: np.ndarray) -> np.ndarray:
    s = np.asarray(s, np.float64)
    return np.where(s <= 0.04045, s / 12.92, ((s + 0.055) / 1.055) ** 2.4)


def background_linear(background) -> np.ndarray:
    """Scene.background as the frame holds it (sRGB bytes, alpha k / 255): linear RGB, alpha."""
    stored = np.floor(np.clip(np.asarray(background, np.float64), 0, 1) * 255 + 0.5) / 255
    return np.append(srgb_decode(stored[:3]), stored[3])


def expected(parts: list[Part], width: int = W, height: int = H, background=(0.0, 0.0, 0.0, 0.0),
             max_layers: int | None = None) -> Composite:
    """The reference frame of ``parts``: the opaque (and mask, alpha 1 here) surfaces' nearest
    fragment, the blended fragments in front of it with alpha > 0 composited over it (or over
    the background) nearest first."""
    tris = np.concatenate([p.tris for p in parts])
    rgb = np.concatenate([np.tile(np.float32(p.rgb), (len(p.tris), 1)) for p in parts]).astype(np.float64)
    alpha = np.concatenate([np.full(len(p.tris), np.float32(p.opacity)) for p in parts]).astype(np.float64)
    blend = np.concatenate([np.full(len(p.tris), p.mode == "blend") for p in parts])
    frags = fragments(clip_of(tris), width, height)
    key = nearest(frags.of(~blend), width, height)
    ids = key_triangle(key)
    behind = np.tile(background_linear(background), (height, width, 1))
    behind[ids >= 0] = np.c_[rgb[ids[ids >= 0]], np.ones((ids >= 0).sum())]
    return composite(frags.of(blend & (alpha > 0)), rgb, alpha, behind, key, max_layers=max_layers)


def level_error(frame: wr.Frame, ref: Composite, where: np.ndarray | None = None) -> tuple[int, int]:
    """Largest difference, in levels of 255, of the frame's sRGB colour (where its alpha is
    not 0) and of its alpha from the reference's, over ``where`` (default everywhere)."""
    where = np.ones(ref.layers.shape, bool) if where is None else where
    want_rgb = srgb_encode(ref.color[..., :3])
    want_a = np.floor(ref.color[..., 3] * 255 + 0.5).astype(int)
    shown = where & (ref.color[..., 3] > 0)
    rgb = np.abs(frame.color[..., :3].astype(int) - want_rgb)[shown]
    a = np.abs(frame.color[..., 3].astype(int) - want_a)[where]
    return (int(rgb.max()) if rgb.size else 0), (int(a.max()) if a.size else 0)


def assert_matches(frame: wr.Frame, ref: Composite, what: str, where: np.ndarray | None = None) -> None:
    rgb, a = level_error(frame, ref, where)
    if rgb > 1 or a > 1:
        where = np.ones(ref.layers.shape, bool) if where is None else where
        bad = np.argwhere(where & (np.abs(frame.color[..., :3].astype(int) - srgb_encode(ref.color[..., :3]))
                                    .max(-1) > 1))
        pytest.fail(f"{what}: colour off the reference by up to {rgb} levels, alpha by {a}; "
                    f"{len(bad)} pixels, e.g. (row, col) {bad[:5].tolist()} with layers "
                    f"{[int(ref.layers[tuple(b)]) for b in bad[:5]]}")


def random_tri(rng, lo: float, hi: float) -> np.ndarray:
    """A triangle of random size (circumradius lo..hi in NDC) and shape around a random
    centre, each vertex at its own depth in 0.1..0.8 (so it is tilted in depth)."""
    centre = rng.uniform(-0.7, 0.7, 2)
    angles = rng.uniform(0, 2 * np.pi) + np.array([0, 2, 4]) * np.pi / 3 + rng.uniform(-0.5, 0.5, 3)
    xy = centre + rng.uniform(lo, hi) * np.stack([np.cos(angles), np.sin(angles)], -1)
    return np.c_[xy, rng.uniform(0.1, 0.8, 3)]


# two triangles that cross: the first's depth grows left to right, the second's falls
CROSSING = [np.array([[-0.8, -0.6, 0.2], [0.8, -0.6, 0.7], [0.0, 0.8, 0.45]]),
            np.array([[-0.8, 0.6, 0.7], [0.8, 0.6, 0.2], [0.0, -0.8, 0.45]])]


def transparent_parts(rng, n: int, lo: float = 0.3, hi: float = 1.4) -> list[Part]:
    """n blended triangles (the crossing pair first), random colours and alphas in 0.1..0.9."""
    tris = CROSSING[:n] + [random_tri(rng, lo, hi) for _ in range(n - len(CROSSING[:n]))]
    return [Part(t[None], tuple(rng.uniform(0, 1, 3)), float(rng.uniform(0.1, 0.9)), "blend") for t in tris]


def crossing_orders(parts: list[Part], first: int) -> tuple[int, int]:
    """Pixels where part ``first``'s triangle is nearer than part ``first + 1``'s, and where it
    is farther (both > 0 for triangles that cross)."""
    f = fragments(clip_of(np.concatenate([parts[first].tris, parts[first + 1].tris])), W, H)
    both = np.bincount(f.pixel, minlength=W * H) == 2
    f = f.where(both[f.pixel])              # sorted by pixel then key: pairs, nearest first
    near = f.triangle[0::2]
    return int((near == 0).sum()), int((near == 1).sum())


# ---------------------------------------------------------------------------------------------
# against the reference
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("n", [2, 8, 64])
def test_blended_triangles_over_an_opaque_floor_match_the_reference(renderer, n):
    """n overlapping blended triangles, tilted in depth so that some cross, over an opaque
    floor, with an opaque triangle among them (it hides what lies behind it): every pixel's
    colour within one level of the reference composite."""
    rng = np.random.default_rng(n)
    blended = transparent_parts(rng, n, 0.5 if n == 64 else 0.3, 1.6)
    occluder = Part(np.array([[[-0.3, -0.9, 0.3], [0.9, -0.2, 0.6], [0.2, 0.4, 0.5]]]), (0.8, 0.7, 0.1))
    parts = [floor(), occluder] + blended
    ref = expected(parts)
    before, after = crossing_orders(parts, 2)
    assert before > 100 and after > 100, "the first two blended triangles should cross"
    assert ref.layers.max() >= min(n, 2 * K) // 2
    frame = renderer.render(scene_of(parts), ndc_camera(W, H), ("color", "triangle_id"))
    assert_matches(frame, ref, f"{n} triangles")
    assert np.all(frame.color[..., 3] == 255)


@pytest.mark.parametrize("bg_alpha", [0.0, 0.5])
def test_blended_triangles_over_a_transparent_background(renderer, bg_alpha):
    """No floor: the frame's alpha is 1 - T (1 - a_bg) and its colour the straight colour
    (the premultiplied composite over the background divided by alpha)."""
    rng = np.random.default_rng(17)
    parts = transparent_parts(rng, 8)
    background = (0.2, 0.4, 0.6, bg_alpha)
    ref = expected(parts, background=background)
    frame = renderer.render(scene_of(parts, background), ndc_camera(W, H), ("color", "color_linear"))
    assert_matches(frame, ref, f"background alpha {bg_alpha}")
    assert len(np.unique(frame.color[..., 3])) > 20          # many alphas, not just coverage
    np.testing.assert_allclose(frame.color_linear[..., 3], ref.color[..., 3], atol=2e-6)
    empty = ref.layers == 0
    assert np.all(frame.color[empty][:, 3] == round(bg_alpha * 255))


# ---------------------------------------------------------------------------------------------
# order independence, determinism
# ---------------------------------------------------------------------------------------------

def layered_parts(rng, n: int) -> list[Part]:
    """n blended triangles at n distinct constant depths (no two fragments of a pixel tie)."""
    depths = 0.1 + 0.7 * (rng.permutation(n) + 0.5) / n
    parts = []
    for z in depths:
        t = random_tri(rng, 0.4, 1.4)
        t[:, 2] = z
        parts.append(Part(t[None], tuple(rng.uniform(0, 1, 3)), float(rng.uniform(0.1, 0.9)), "blend"))
    return parts


def test_shuffling_the_nodes_leaves_the_colour_bytes(renderer):
    rng = np.random.default_rng(3)
    parts = [floor()] + layered_parts(rng, 24)
    one = renderer.render(scene_of(parts), ndc_camera(W, H), "color")
    assert_matches(one, expected(parts), "in order")
    for seed in range(2):
        shuffled = [parts[i] for i in np.random.default_rng(seed).permutation(len(parts))]
        other = renderer.render(scene_of(shuffled), ndc_camera(W, H), "color")
        assert one.color.tobytes() == other.color.tobytes(), f"permutation {seed}"


def vertex_colour_scene(tris: np.ndarray, rgba: np.ndarray, faces: np.ndarray) -> wr.Scene:
    """One mesh, triangle i the three vertices tris[i] with the colour rgba[i] (linear RGB and
    alpha), drawn by ``faces`` (a permutation of its triangles); its material is lit by an
    ambient light of 1 only (ka = 1, color white: radiance = the vertex colour) and blended
    (alpha = 1 x the vertex colours' alpha)."""
    scene = wr.Scene()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")     # (a warning that vertex alpha is not rendered, from before blending)
        mesh = wr.Mesh.from_arrays(tris.reshape(-1, 3), faces, colors=np.repeat(rgba, 3, axis=0))
    scene.add(wr.Mesh.from_arrays(floor().tris.reshape(-1, 3), np.arange(6).reshape(-1, 3)), material=unlit(FLOOR_RGB))
    scene.add(mesh, material=wr.Material(color=(1, 1, 1), ka=1, kd=0, ks=0, alpha_mode="blend", double_sided=True))
    scene.add(wr.AmbientLight(intensity=1.0))
    return scene


def test_shuffling_a_meshs_faces_leaves_the_colour_bytes(renderer):
    """One blended mesh whose triangles (distinct constant depths) take their colour and
    alpha from vertex colours: the faces in any order give the same bytes, those of the
    reference composite (alpha = opacity x vertex alpha)."""
    rng = np.random.default_rng(4)
    parts = layered_parts(rng, 24)
    tris = np.concatenate([p.tris for p in parts])
    rgba = np.c_[rng.uniform(0, 1, (24, 3)), rng.uniform(0.1, 0.9, 24)].astype(np.float32)
    faces = np.arange(72).reshape(-1, 3)
    one = renderer.render(vertex_colour_scene(tris, rgba, faces), ndc_camera(W, H), "color")
    ref_parts = [floor()] + [Part(t[None], tuple(c[:3]), float(c[3]), "blend") for t, c in zip(tris, rgba, strict=True)]
    assert_matches(one, expected(ref_parts), "vertex colours")
    for seed in range(2):
        shuffled = faces[np.random.default_rng(seed).permutation(24)]
        other = renderer.render(vertex_colour_scene(tris, rgba, shuffled), ndc_camera(W, H), "color")
        assert one.color.tobytes() == other.color.tobytes(), f"permutation {seed}"


def deep_scene() -> list[Part]:
    rng = np.random.default_rng(64)
    return [floor()] + transparent_parts(rng, 64, 0.5, 1.6)


def test_the_same_bytes_every_time(renderer):
    parts = deep_scene()
    outputs = ("color", "color_linear", "depth", "triangle_id")
    a = renderer.render(scene_of(parts), ndc_camera(W, H), outputs)
    b = renderer.render(scene_of(parts), ndc_camera(W, H), outputs)
    for name in outputs:
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name


def test_the_32_bit_visibility_path_gives_the_same_bytes(renderer, renderer32):
    parts = deep_scene()
    outputs = ("color", "color_linear", "triangle_id")
    a = renderer.render(scene_of(parts), ndc_camera(W, H), outputs)
    c = renderer32.render(scene_of(parts), ndc_camera(W, H), outputs)
    for name in outputs:
        assert getattr(a, name).tobytes() == getattr(c, name).tobytes(), name


# ---------------------------------------------------------------------------------------------
# more layers than one round holds
# ---------------------------------------------------------------------------------------------

SW, SH = 64, 64


def stack(rng, n: int, x0: float, y0: float) -> list[Part]:
    """n blended copies of one triangle (the same pixels), at n distinct depths, bright, with
    alphas about 1 / n (0.5 / n .. 1.5 / n), so that about a third of the floor shows
    through and the farthest layers weigh about as much as the nearest."""
    tri = np.array([[x0, y0, 0], [x0 + 0.6, y0, 0], [x0 + 0.3, y0 + 0.6, 0]])
    parts = []
    for z in 0.1 + 0.7 * (rng.permutation(n) + 0.5) / n:
        t = tri.copy()
        t[:, 2] = z
        parts.append(Part(t[None], tuple(rng.uniform(0.4, 1, 3)), float(rng.uniform(0.5, 1.5) / n), "blend"))
    return parts


def level_error_of(a: Composite, b: Composite) -> int:
    return int(np.abs(srgb_encode(a.color[..., :3]) - srgb_encode(b.color[..., :3])).max())


@pytest.mark.parametrize("layers", ["K", "K+1", "10K"])
def test_every_layer_is_composited_however_many(renderer, layers):
    """A pixel with exactly K = LAYER_SLOTS blended layers (one round), K + 1 (two) and 10 K
    (ten): all of them composited, as the reference, in ceil(n / K) rounds; a composite of
    one round fewer (or, for K, of K - 1 layers) would be off by more than a level."""
    n = {"K": K, "K+1": K + 1, "10K": 10 * K}[layers]
    parts = [floor()] + stack(np.random.default_rng(n), n, -0.3, -0.3)
    ref = expected(parts, SW, SH)
    assert ref.layers.max() == n
    fewer = K - 1 if n == K else (math.ceil(n / K) - 1) * K
    assert level_error_of(ref, expected(parts, SW, SH, max_layers=fewer)) > 1, "the test cannot tell"
    check_rounds(renderer, scene_of(parts), ndc_camera(SW, SH), ref, math.ceil(n / K), f"{n} layers")


def test_chunked_rounds_give_the_same_bytes(renderer):
    """Triangles set up in chunks of 5 (each round's raster merges every chunk into the same
    slots, its binning redone per round): the three stacks of K, K + 1 and 10 K layers and
    the 64 random triangles as the reference, byte for byte as one chunk."""
    rng = np.random.default_rng(5)
    stacks = ([floor()] + stack(rng, K, -0.9, -0.9) + stack(rng, K + 1, 0.2, -0.9)
              + stack(rng, 10 * K, -0.3, 0.2))
    randoms = [floor()] + transparent_parts(np.random.default_rng(64), 64, 0.5, 1.6)
    with wr.Renderer(chunk_triangles=5) as chunked:
        for parts, size in ((stacks, SW), (randoms, W)):
            ref = expected(parts, size, size)
            frame = chunked.render(scene_of(parts), ndc_camera(size, size), ("color", "color_linear"))
            assert_matches(frame, ref, f"{len(parts)} parts in chunks of 5")
            one = renderer.render(scene_of(parts), ndc_camera(size, size), ("color", "color_linear"))
            assert frame.color.tobytes() == one.color.tobytes()
            assert frame.color_linear.tobytes() == one.color_linear.tobytes()


def test_odd_image_sizes_composite_every_pixel(renderer):
    """A 37 x 23 image (composite's blocks of 4 x 2 pixels stick out at the right and the
    bottom) with stacks of 3 and 2 K layers whose edges cross the image: every pixel as the
    reference, in two rounds."""
    rng = np.random.default_rng(37)
    parts = [floor()] + stack(rng, 3, -0.9, -1.1) + stack(rng, 2 * K, 0.5, 0.55)
    ref = expected(parts, 37, 23)
    assert ref.layers.max() == 2 * K
    check_rounds(renderer, scene_of(parts), ndc_camera(37, 23), ref, 2, "37 x 23")


def check_rounds(renderer, scene: wr.Scene, cam: wr.Camera, ref: Composite, rounds: int, what: str) -> None:
    """The frame matches the reference and ran at least ``rounds`` rounds (the renderer may
    start from the rounds an earlier frame needed, and reruns a frame that needs more); the
    same frame again runs exactly ``rounds`` (the last frame's need), with the same bytes."""
    first = renderer.render(scene, cam, ("color", "color_linear"))
    assert_matches(first, ref, what)
    assert first.meta["layer_rounds"] >= rounds
    again = renderer.render(scene, cam, ("color", "color_linear"))
    assert again.meta["layer_rounds"] == rounds
    assert again.color.tobytes() == first.color.tobytes()
    assert again.color_linear.tobytes() == first.color_linear.tobytes()


def test_a_frame_after_a_deeper_one_gives_the_same_bytes(renderer):
    """A frame that starts from more rounds than it needs (the rounds of a deeper frame
    before it) gives the bytes of every output it gives when it runs just its own rounds,
    over a clear background (alpha from the composite) too."""
    parts = transparent_parts(np.random.default_rng(17), 8)
    scene, cam = scene_of(parts, (0.2, 0.4, 0.6, 0.0)), ndc_camera(W, H)
    outputs = ("color", "color_linear", "depth", "triangle_id")
    renderer.render(scene, cam, outputs)
    own = renderer.render(scene, cam, outputs)
    deeper = renderer.render(scene_of(deep_scene()), cam, "color")
    after = renderer.render(scene, cam, outputs)
    assert after.meta["layer_rounds"] >= deeper.meta["layer_rounds"] > own.meta["layer_rounds"]
    for name in outputs:
        assert getattr(after, name).tobytes() == getattr(own, name).tobytes(), name


def test_pixels_of_one_frame_with_k_k_plus_one_and_ten_k_layers(renderer):
    rng = np.random.default_rng(5)
    parts = [floor()] + stack(rng, K, -0.9, -0.9) + stack(rng, K + 1, 0.1, -0.9) + stack(rng, 10 * K, -0.4, 0.2)
    ref = expected(parts, SW, SH)
    assert set(np.unique(ref.layers)) == {0, K, K + 1, 10 * K}
    check_rounds(renderer, scene_of(parts), ndc_camera(SW, SH), ref, 10, "three stacks")


# ---------------------------------------------------------------------------------------------
# opaque scenes, AOVs
# ---------------------------------------------------------------------------------------------

def test_an_opaque_scene_is_unchanged_by_a_hidden_blended_triangle(renderer):
    """A lit opaque scene (two spheres before a backdrop slab, a shadowed sun, ambient light)
    renders byte for byte the same with a blended triangle inside the slab (hidden at every
    pixel, and inside the scene's bounds: the shadow map's fit is unchanged)."""
    import trimesh

    sphere = wr.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=2))
    scene = wr.Scene(background=(1.0, 1.0, 1.0, 1.0))
    scene.add(box((-10, -10, -3.5), (10, 10, -3)), wr.Material(color=(0.7, 0.7, 0.6)))
    scene.add(sphere, wr.Material(color=(0.8, 0.3, 0.2)))
    scene.add(sphere, wr.Material(color=(0.2, 0.5, 0.9), shading="flat"), wr.translate(1.2, 0.4, -1.0))
    scene.add(wr.DirectionalLight(direction=(-0.4, -0.7, -0.6), shadow=True))
    scene.add(wr.AmbientLight(intensity=0.2))
    cam = wr.Camera.look_at(eye=(0, 0.5, 4.5), target=(0.3, 0.2, -0.4), width=96, height=64, fov_y=40)
    outputs = ("color", "color_linear", "depth", "normal", "triangle_id", "instance_id")
    plain = renderer.render(scene, cam, outputs)
    hidden = wr.Mesh.from_arrays([[-3, -2, -3.25], [3, -2, -3.25], [0, 3, -3.25]], [[0, 1, 2]])
    scene.add(hidden, wr.Material(color=(0.1, 0.9, 0.1), opacity=0.5, double_sided=True))
    with_hidden = renderer.render(scene, cam, outputs)
    for name in outputs:
        assert getattr(plain, name).tobytes() == getattr(with_hidden, name).tobytes(), name


def aov_parts() -> list[Part]:
    """The floor, a mask triangle (alpha 1: opaque surface), a blended triangle over both and
    a blended one of alpha 0 in front of part of it."""
    return [floor(),
            Part(np.array([[[-0.9, -0.9, 0.7], [0.2, -0.9, 0.7], [-0.9, 0.2, 0.7]]]), (0.2, 0.8, 0.2), 1.0, "mask"),
            Part(np.array([[[-0.8, -0.5, 0.5], [0.8, -0.6, 0.4], [0.0, 0.9, 0.6]]]), (0.9, 0.2, 0.1), 0.5, "blend"),
            Part(np.array([[[-0.2, -0.2, 0.2], [0.9, 0.0, 0.2], [0.3, 0.9, 0.2]]]), (0.1, 0.1, 0.9), 0.0, "blend")]


AOVS = ("depth", "normal", "triangle_id", "instance_id")


def test_default_aovs_are_the_nearest_opaque_surfaces(renderer):
    """Under blended triangles the AOVs are the floor's (or the mask triangle's, a mask
    surface being opaque): those of the frame without the blended triangles."""
    parts = aov_parts()
    frame = renderer.render(scene_of(parts), ndc_camera(W, H), ("color",) + AOVS)
    same = renderer.render(scene_of(parts), ndc_camera(W, H), ("color",) + AOVS, aovs="opaque")
    opaque = renderer.render(scene_of(parts[:2]), ndc_camera(W, H), AOVS)
    for name in AOVS:
        assert getattr(frame, name).tobytes() == getattr(opaque, name).tobytes(), name
        assert getattr(same, name).tobytes() == getattr(opaque, name).tobytes(), name
    assert_matches(frame, expected(parts), "aov scene")
    assert (frame.instance_id == 1).sum() > 500 and (frame.instance_id == 0).sum() > 500


def test_nearest_aovs_are_the_nearest_surface_with_alpha(renderer):
    """aovs="nearest": the AOVs of the nearest surface with alpha > 0 of any mode: those of
    the frame where the blended triangle is opaque and the alpha-0 one is left out; the
    colour is the same as with the default AOVs."""
    parts = aov_parts()
    frame = renderer.render(scene_of(parts), ndc_camera(W, H), ("color",) + AOVS, aovs="nearest")
    default = renderer.render(scene_of(parts), ndc_camera(W, H), ("color",) + AOVS)
    solid = parts[:2] + [dataclasses.replace(parts[2], opacity=1.0, alpha_mode="opaque")]
    want = renderer.render(scene_of(solid), ndc_camera(W, H), AOVS)
    for name in AOVS:
        assert getattr(frame, name).tobytes() == getattr(want, name).tobytes(), name
    assert frame.color.tobytes() == default.color.tobytes()
    assert (frame.instance_id == 2).sum() > 1000
    assert (frame.depth != default.depth).sum() > 1000


# ---------------------------------------------------------------------------------------------
# mask: cut-outs in the image and in the shadow map
# ---------------------------------------------------------------------------------------------

def alpha_pattern(kind: str, rows: int, cols: int) -> np.ndarray:
    """(rows, cols) uint8 texel alphas: a checker of 0 / 255, or a gradient through every
    byte (both sides of any cutoff)."""
    r, c = np.mgrid[0:rows, 0:cols]
    if kind == "checker":
        return np.where((r + c) % 2, 255, 0).astype(np.uint8)
    return np.round((r * cols + c) * 255 / (rows * cols - 1)).astype(np.uint8)


def rgba_texture(alpha: np.ndarray) -> wr.Texture:
    img = np.zeros(alpha.shape + (4,), np.uint8)
    img[..., :3] = 200
    img[..., 3] = alpha
    return wr.Texture(img, filter="nearest", wrap="clamp")


@pytest.mark.parametrize("kind, cutoff", [("checker", 0.5), ("gradient", 0.5), ("gradient", 0.25)])
def test_a_mask_quad_is_cut_out_by_its_texture_alpha(renderer, kind, cutoff):
    """A quad over the whole image with a 16 x 16 texel RGBA texture (nearest filtering, each
    texel 8 x 8 pixels: every pixel centre well inside one) and alpha_mode="mask": pixels
    whose texel alpha is >= the cutoff show the quad (its colour, its triangle ids, node 1),
    the others what lies behind (the floor)."""
    alpha = alpha_pattern(kind, 16, 16)
    quad = quad_tris(-1, -1, 1, 1, 0.5).reshape(-1, 3)
    uv = (quad[:, :2] + 1) / 2
    scene = scene_of([floor()])
    rgb = (0.9, 0.5, 0.1)
    scene.add(wr.Mesh.from_arrays(quad, np.arange(6).reshape(-1, 3), uvs=uv),
              material=unlit(rgb, alpha_mode="mask", alpha_cutoff=cutoff, texture=rgba_texture(alpha)))
    frame = renderer.render(scene, ndc_camera(W, H), ("color", "triangle_id", "instance_id"))
    yy, xx = np.mgrid[0:H, 0:W]
    keep = alpha[yy // 8, xx // 8].astype(np.float32) / np.float32(255) >= np.float32(cutoff)
    assert 0.2 < keep.mean() < 0.8
    floor_ids = rasterize(clip_of(floor().tris), W, H).ids
    quad_ids = rasterize(clip_of(quad.reshape(-1, 3, 3)), W, H).ids
    np.testing.assert_array_equal(frame.instance_id, np.where(keep, 1, 0))
    np.testing.assert_array_equal(frame.triangle_id, np.where(keep, quad_ids, floor_ids))
    want = np.where(keep[..., None], srgb_encode(np.float32(rgb)), srgb_encode(np.float32(FLOOR_RGB)))
    assert np.abs(frame.color[..., :3].astype(int) - want).max() <= 1
    assert np.all(frame.color[..., 3] == 255)


# World setup of the shadow tests: the floor z = 0 (facing +z, lit white, no ambient) seen
# from straight above (orthographic, +x right, +y up) over x in [-2, 2], y in [-1, 1] at 32
# px a unit; a quad at height 2 over x in [-2, -0.5] (pixel columns 0..47) with 6 x 8 texels
# of 8 x 8 pixels; the sun travelling along (1, 0, -1) moves its shadow by +2 in x (pixel
# columns 64..111, clear of the quad).
SHADOW_CAM = wr.Camera.orthographic_look_at((0.0, 0.0, 5.0), (0, 0, 0), (0, 1, 0), height_extent=2.0,
                                            width=128, height=64)
SUN = wr.DirectionalLight(direction=(1.0, 0.0, -1.0), shadow=wr.Shadow(resolution=1024, pcf=1))


def shadow_scene(material: wr.Material | None) -> wr.Scene:
    scene = wr.Scene(background=(0.0, 0.0, 0.0, 1.0))
    plane = np.array([[-3, -2, 0], [3, -2, 0], [3, 2, 0], [-3, 2, 0]], np.float64)
    scene.add(wr.Mesh.from_arrays(plane, [[0, 1, 2], [0, 2, 3]], normals=np.tile([0, 0, 1.0], (4, 1))),
              material=wr.Material(color=(1, 1, 1), ka=0, kd=0.5, ks=0, shading="flat"))
    if material is not None:
        quad = np.array([[-2, -1, 2], [-0.5, -1, 2], [-0.5, 1, 2], [-2, 1, 2]], np.float64)
        uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float64)
        scene.add(wr.Mesh.from_arrays(quad, [[0, 1, 2], [0, 2, 3]], uvs=uv), material=material)
    scene.add(SUN)
    return scene


def floor_lit(frame: wr.Frame, unshadowed: wr.Frame) -> np.ndarray:
    """(H, W) bool: the floor lit (more than half its unshadowed radiance) at each pixel."""
    return frame.color_linear[..., 0] > 0.5 * unshadowed.color_linear[..., 0]


def inner(width: int, height: int, cell: int = 8, margin: int = 2) -> np.ndarray:
    """Pixels at least ``margin`` px inside their ``cell`` x ``cell`` cell."""
    yy, xx = np.mgrid[0:height, 0:width]
    return ((xx % cell >= margin) & (xx % cell < cell - margin) & (yy % cell >= margin) & (yy % cell < cell - margin))


@pytest.mark.slow
def test_a_mask_quad_casts_a_cut_out_shadow(renderer):
    """The shadow of a checker-masked quad on the floor (pixel columns 64..111) follows its
    cut-out pattern, texel by texel (compared 2 px inside each 8 x 8 texel's image); an
    opaque quad's shadow is whole; the floor beyond the shadow stays lit."""
    alpha = alpha_pattern("checker", 8, 6)
    outputs = ("color_linear", "instance_id")
    bare = renderer.render(shadow_scene(None), SHADOW_CAM, outputs)
    assert bare.color_linear[..., 0].min() > 0.3          # lit all over: 0.5 cos 45 degrees
    masked = renderer.render(shadow_scene(unlit((0.9, 0.9, 0.9), alpha_mode="mask",
                                                texture=rgba_texture(alpha))), SHADOW_CAM, outputs)
    solid = renderer.render(shadow_scene(unlit((0.9, 0.9, 0.9))), SHADOW_CAM, outputs)
    yy, xx = np.mgrid[0:64, 0:128]
    shadow = (xx >= 64) & (xx < 112)
    check = inner(128, 64) & shadow
    holes = alpha[yy // 8, np.clip(xx - 64, 0, 47) // 8] < 128
    lit = floor_lit(masked, bare)
    assert np.all(masked.instance_id[shadow] == 0)
    bad = check & (lit != holes)
    assert not bad.any(), f"{bad.sum()} floor pixels off the cut-out shadow, e.g. {np.argwhere(bad)[:5].tolist()}"
    assert not floor_lit(solid, bare)[check].any(), "an opaque quad's shadow should be whole"
    beyond = inner(128, 64) & (((xx >= 48) & (xx < 64)) | (xx >= 112))
    assert lit[beyond].all() and floor_lit(solid, bare)[beyond].all()
    # the quad itself is cut out in the image too (its holes show the lit floor)
    quad_px = xx < 48
    cut = alpha[yy // 8, np.clip(xx, 0, 47) // 8] < 128
    assert np.array_equal(masked.instance_id[quad_px & inner(128, 64)], np.where(cut, 0, 1)[quad_px & inner(128, 64)])


def test_blended_surfaces_cast_no_shadow(renderer):
    """The same quad blended (opacity 0.5) leaves the floor as lit as without it (byte for
    byte where it does not cover it) and is itself composited over the lit floor."""
    outputs = ("color", "color_linear", "instance_id")
    bare = renderer.render(shadow_scene(None), SHADOW_CAM, outputs)
    glass = renderer.render(shadow_scene(unlit((0.9, 0.9, 0.9), opacity=0.5)), SHADOW_CAM, outputs)
    open_floor = np.zeros((64, 128), bool)
    open_floor[:, 48:] = True
    assert glass.color[open_floor].tobytes() == bare.color[open_floor].tobytes()
    # under the quad: half the quad's radiance plus half the (lit) floor's
    want = 0.5 * np.float32(0.9) + 0.5 * bare.color_linear[:, :48, :3].astype(np.float64)
    assert np.abs(glass.color[:, :48, :3].astype(int) - srgb_encode(want)).max() <= 1
    assert np.all(glass.instance_id == 0)


# ---------------------------------------------------------------------------------------------
# anti-aliasing
# ---------------------------------------------------------------------------------------------

def test_samples_4_composites_the_blended_layers_at_pixel_centres(renderer):
    """samples=4 with blended triangles over an opaque floor and an opaque triangle: at the
    pixels whose four samples all show the opaque surface of their centre (away from the
    opaque edges) the colour is the reference's, composited at the pixel centre."""
    rng = np.random.default_rng(9)
    occluder = Part(np.array([[[-0.6, -0.7, 0.55], [0.7, -0.3, 0.55], [-0.1, 0.6, 0.55]]]), (0.8, 0.7, 0.1))
    parts = [floor(), occluder] + transparent_parts(rng, 8)
    ref = expected(parts)
    frame = renderer.render(scene_of(parts), ndc_camera(W, H), ("color", "triangle_id"), samples=4)
    opaque_tris = np.concatenate([p.tris for p in parts[:2]])
    centre = rasterize(clip_of(opaque_tris), W, H).ids
    away = np.ones((H, W), bool)
    for shift in np.asarray(S.PATTERNS[4]) - S.CENTRE:
        away &= rasterize(clip_of(opaque_tris), W, H, shift=tuple(shift)).ids == centre
    assert (~away).sum() > 100 and away.sum() > 10000
    assert_matches(frame, ref, "samples=4", where=away)
    assert np.all(frame.color[..., 3] == 255)


# ---------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("field, value", [("opacity", 1.5), ("opacity", -0.1), ("opacity", float("nan")),
                                          ("alpha_mode", "glass"), ("alpha_mode", 1),
                                          ("alpha_cutoff", -0.1), ("alpha_cutoff", float("nan"))])
def test_bad_transparency_fields_are_refused_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        wr.Material(**{field: value})
    material = wr.Material()
    setattr(material, field, value)         # changed after construction: refused at validate
    with pytest.raises(ValueError, match=field):
        material.validate()


def test_alpha_mode_none_means_blend_below_opacity_one():
    assert wr.Material().resolved_alpha_mode == "opaque"
    assert wr.Material(opacity=0.5).resolved_alpha_mode == "blend"
    assert wr.Material(opacity=0.5, alpha_mode="opaque").resolved_alpha_mode == "opaque"
    assert wr.Material(alpha_mode="mask").resolved_alpha_mode == "mask"


@pytest.mark.parametrize("bad", ["bogus", "", None, 1])
def test_unknown_aovs_are_refused(renderer, bad):
    with pytest.raises(ValueError, match="aovs"):
        renderer.render(scene_of([floor()]), ndc_camera(16, 16), aovs=bad)
