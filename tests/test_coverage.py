"""Exact coverage against the NumPy reference (tests/reference.py) and watertightness."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import check_ids, clip_of, ndc_camera, soup_scene
from reference import rasterize

import wgraster as wr

W, H = 256, 192


def screen_to_ndc(sx, sy, width=W, height=H):
    """Inverse of the viewport map; exact in float32 for power-of-two-ish inputs."""
    return 2.0 * np.asarray(sx) / width - 1.0, 1.0 - 2.0 * np.asarray(sy) / height


def random_tris(rng, n, lo, hi, width=W, height=H, quantum=1 / 1024):
    """n triangles with screen coordinates on a 1/1024 px grid in [lo, hi] px, distinct
    constant depths (so the winner never depends on rounding)."""
    s = np.round(rng.uniform(lo, hi, size=(n, 3, 2)) / quantum) * quantum
    s[..., 0] = np.clip(s[..., 0], lo * width / max(width, height), None)
    x, y = screen_to_ndc(s[..., 0], s[..., 1], width, height)
    z = np.repeat(rng.permutation(n)[:, None] / (n + 1) * 0.9 + 0.05, 3, axis=1)
    return np.stack([x, y, z], -1)


def check(renderer, tris, name, width=W, height=H, double_sided=True):
    return check_ids(renderer, tris, name, width, height, double_sided)


@pytest.mark.parametrize("seed", range(6))
def test_random_triangles_match_reference(renderer, seed):
    rng = np.random.default_rng(seed)
    small = random_tris(rng, 400, -20, 270, quantum=1 / 1024)
    big = random_tris(rng, 40, -200, 450)
    on_centres = random_tris(rng, 200, -10, 260, quantum=0.5)  # edges through pixel centres
    ref = check(renderer, np.concatenate([small, big, on_centres]), f"random_{seed}")
    assert (ref.ids >= 0).mean() > 0.3


@pytest.mark.parametrize("seed", range(3))
def test_back_face_culling_matches_reference(renderer, seed):
    rng = np.random.default_rng(100 + seed)
    tris = random_tris(rng, 300, -10, 260)
    ref = check(renderer, tris, f"cull_{seed}", double_sided=False)
    both = rasterize(clip_of(tris), W, H)
    assert 0 < (ref.ids >= 0).sum() < (both.ids >= 0).sum()


def test_sub_pixel_triangles(renderer):
    rng = np.random.default_rng(7)
    base = rng.uniform(0, 250, size=(4000, 1, 2))
    s = np.round((base + rng.uniform(0, 1.5, size=(4000, 3, 2))) * 1024) / 1024
    x, y = screen_to_ndc(s[..., 0], s[..., 1])
    z = np.repeat(rng.permutation(4000)[:, None] / 4001 * 0.9 + 0.05, 3, axis=1)
    ref = check(renderer, np.stack([x, y, z], -1), "subpixel")
    assert 0 < (ref.ids >= 0).sum() < 4000


def test_huge_triangles_inside_guard_band(renderer):
    rng = np.random.default_rng(8)
    ref = check(renderer, random_tris(rng, 12, -6000, 6000), "huge")
    assert (ref.ids >= 0).mean() > 0.9


def test_grid_with_edges_through_pixel_centres(renderer):
    """Vertices exactly on pixel centres: every shared edge passes through centres, and the
    top-left rule must give each centre to exactly one triangle."""
    n = 12
    xs = np.linspace(0.5, 240.5, n + 1)
    ys = np.linspace(0.5, 180.5, n + 1)
    tris = []
    for i in range(n):
        for j in range(n):
            a, b = (xs[i], ys[j]), (xs[i + 1], ys[j])
            c, d = (xs[i + 1], ys[j + 1]), (xs[i], ys[j + 1])
            tris += [(a, b, c), (a, c, d)] if (i + j) % 2 else [(a, b, d), (b, c, d)]
    s = np.array(tris)
    x, y = screen_to_ndc(s[..., 0], s[..., 1])
    tris = np.stack([x, y, np.full_like(x, 0.5)], -1)
    ref = check(renderer, tris, "grid")
    inside = ref.count[1:180, 1:240]
    assert inside.min() == 1 and inside.max() == 1


def test_shared_edges_hit_exactly_once(renderer):
    """Direct GPU check: render a tessellated square's triangles in two interleaved halves;
    the halves' coverage must be disjoint and their union the full square."""
    rng = np.random.default_rng(3)
    n = 24
    g = np.stack(np.meshgrid(np.linspace(-0.8, 0.8, n + 1), np.linspace(-0.8, 0.8, n + 1)), -1)
    g[1:-1, 1:-1] += rng.uniform(-0.02, 0.02, size=(n - 1, n - 1, 2))
    tris = []
    for i in range(n):
        for j in range(n):
            tris += [(g[i, j], g[i, j + 1], g[i + 1, j + 1]), (g[i, j], g[i + 1, j + 1], g[i + 1, j])]
    t = np.array(tris)
    t = np.concatenate([t, np.full(t.shape[:2] + (1,), 0.5)], -1)
    cam = ndc_camera(W, H)
    masks = []
    for part in (t[0::2], t[1::2]):
        masks.append(renderer.render(soup_scene(part), cam, outputs=("triangle_id",)).triangle_id >= 0)
    full = renderer.render(soup_scene(t), cam, outputs=("triangle_id",)).triangle_id >= 0
    assert not np.any(masks[0] & masks[1]), "a pixel was covered by two neighbouring triangles"
    assert np.array_equal(masks[0] | masks[1], full)
    # the square spans NDC [-0.8, 0.8]: pixel centres strictly inside must all be covered
    assert full[int(H * 0.1) + 1:int(H * 0.9) - 1, int(W * 0.1) + 1:int(W * 0.9) - 1].all()


def test_degenerate_triangles_draw_nothing(renderer):
    p = np.array([[-0.5, -0.5, 0.5], [0.5, 0.5, 0.5], [0.0, 0.0, 0.5]])   # collinear
    q = np.array([[0.1, 0.1, 0.5], [0.1, 0.1, 0.5], [0.3, -0.2, 0.5]])   # repeated vertex
    r = np.array([[0.2, 0.2, 0.5], [0.2 + 1e-5, 0.2, 0.5], [0.2, 0.2 + 1e-5, 0.5]])  # snaps to a point
    frame = renderer.render(soup_scene(np.stack([p, q, r])), ndc_camera(W, H), outputs=("triangle_id",))
    assert (frame.triangle_id == -1).all()


def test_depth_nearest_wins_and_ties_go_to_lowest_id(renderer):
    quad = np.array([[-1, -1], [1, -1], [1, 1], [-1, -1], [1, 1], [-1, 1]], float) * 0.9
    layers = []
    for z in (0.6, 0.3, 0.3, 0.8):
        layers.append(np.concatenate([quad, np.full((6, 1), z)], 1).reshape(2, 3, 3))
    frame = renderer.render(soup_scene(np.concatenate(layers)), ndc_camera(W, H),
                            outputs=("triangle_id",))
    ids = frame.triangle_id[H // 2 - 40:H // 2 + 40, W // 2 - 40:W // 2 + 40]
    assert set(np.unique(ids)) <= {2, 3}   # layer 1 (ids 2, 3) beats the equal-depth layer 2


@pytest.mark.parametrize("small_dim", [0, 120])
def test_small_and_tile_routes_agree(renderer, small_dim):
    """All triangles through the tiles (0) or all up to 120 px one-per-thread: same image."""
    rng = np.random.default_rng(11)
    tris = np.concatenate([random_tris(rng, 300, -10, 260), random_tris(rng, 20, -100, 350)])
    scene, cam = soup_scene(tris), ndc_camera(W, H)
    want = renderer.render(scene, cam, outputs=("triangle_id",)).triangle_id
    with wr.Renderer(small_dim=small_dim) as r:
        got = r.render(scene, cam, outputs=("triangle_id",)).triangle_id
    assert np.array_equal(got, want)


def test_non_power_of_two_size(renderer):
    rng = np.random.default_rng(5)
    check(renderer, random_tris(rng, 300, -10, 210, 200, 150), "npot", 200, 150)
