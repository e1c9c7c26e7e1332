"""Binning of large triangles: tile occlusion culling (bin_count offers tile-covering
triangles as occluders, bin_scatter leaves hidden ones out of the tile lists) must drop list
entries without changing a single pixel."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import check_ids, ndc_camera, soup_scene

W, H = 320, 240


def big_triangles(rng: np.random.Generator, n: int, spread: float, radius: float) -> np.ndarray:
    """(n, 3, 2) screen xy of n equilateral triangles of circumradius ``radius`` (NDC), turned
    at random, centred uniformly in [-spread, spread]^2."""
    centre = rng.uniform(-spread, spread, (n, 1, 2))
    angle = rng.uniform(0, 2 * np.pi, (n, 1)) + np.array([0.0, 2.0, 4.0]) * np.pi / 3
    return centre + radius * np.stack([np.cos(angle), np.sin(angle)], -1)


def layers(rng: np.random.Generator, n: int) -> np.ndarray:
    """n large triangles (each covers a good part of the screen) at distinct constant depths
    in random order, plus an exact copy of the nearest one (same depth, higher id, so it
    loses every pixel: culling the original because of its copy would show) and a copy one
    float32 step behind it (culling the original because of that one would show too)."""
    xy = np.round(big_triangles(rng, n, 0.8, 1.3) * 1024) / 1024
    z = rng.permutation(n) / n * 0.8 + 0.1
    tris = np.concatenate([xy, np.repeat(z[:, None, None], 3, axis=1)], -1)
    front = tris[np.argmin(z)]
    behind = front.copy()
    behind[:, 2] = np.nextafter(np.float32(front[0, 2]), np.float32(1))
    return np.concatenate([tris, front[None], behind[None]])


def list_entries(renderer) -> tuple[int, int]:
    """Tile-list entries of the last chunk rendered: counted by bin_count, kept by bin_scatter
    (narrow ones at the front of each tile's list, wide ones at its back)."""
    def total(name: str) -> int:
        return int(renderer.read_buffer(name, np.uint32).sum())

    return total("tile_count"), total("tile_fill") + total("tile_wide")


@pytest.mark.parametrize("which", ["renderer", "renderer32"])
@pytest.mark.parametrize("seed", range(3))
def test_occlusion_culling_keeps_every_visible_pixel(request, which, seed):
    renderer = request.getfixturevalue(which)
    check_ids(renderer, layers(np.random.default_rng(seed), 60), f"occlusion_{which}_{seed}", W, H)
    count, kept = list_entries(renderer)
    # about 60 layers deep: most entries lie behind a tile's nearest covering triangle
    assert kept < 0.5 * count, (kept, count)


@pytest.mark.parametrize("which", ["renderer", "renderer32"])
def test_tilted_layers_are_culled_by_their_depth_over_each_tile(request, which):
    """Parallel tilted layers (depth 0.1 + 0.01 i + 0.06 x): each spans more depth across
    the screen than six layers' spacing, but little across one tile, so only per-tile depth
    bounds cull most of the entries. They never come within 0.01 of each other, so the
    nearest fragment is never a matter of rounding and must match the reference."""
    renderer = request.getfixturevalue(which)
    rng = np.random.default_rng(11)
    n = 40
    xy = np.round(big_triangles(rng, n, 0.6, 1.4) * 1024) / 1024
    z = 0.1 + 0.01 * rng.permutation(n)[:, None] + 0.06 * xy[..., 0]
    check_ids(renderer, np.concatenate([xy, z[..., None]], -1), f"tilted_{which}", W, H)
    count, kept = list_entries(renderer)
    assert kept < 0.25 * count, (kept, count)


@pytest.mark.parametrize("which", ["renderer", "renderer32"])
def test_culling_changes_no_pixel_of_intersecting_tilted_triangles(request, which):
    """Large triangles tilted every way, crossing each other inside tiles (so a triangle can
    be behind a tile's occluder at one corner and in front of it at another): the same
    renderer with occlusion culling off gives the reference answer with its own arithmetic,
    and culling must change no id and no depth."""
    renderer = request.getfixturevalue(which)
    rng = np.random.default_rng(12)
    n = 50
    xy = big_triangles(rng, n, 0.7, 1.2)
    z = rng.uniform(0.05, 0.95, (n, 3))
    scene = soup_scene(np.concatenate([xy, z[..., None]], -1))
    frames = []
    for cull in (False, True):
        renderer.occlusion_culling = cull
        try:
            frames.append(renderer.render(scene, ndc_camera(W, H), outputs=("triangle_id", "depth")))
        finally:
            renderer.occlusion_culling = True
        if cull:
            count, kept = list_entries(renderer)
            assert kept < 0.9 * count, (kept, count)
    assert np.array_equal(frames[0].triangle_id, frames[1].triangle_id)
    assert np.array_equal(frames[0].depth, frames[1].depth)


def test_nothing_is_culled_without_a_covering_triangle(renderer):
    """Thin slivers cover no tile whole: every counted entry is kept."""
    rng = np.random.default_rng(4)
    x0 = rng.uniform(-1, 1, 40)
    xy = np.stack([np.stack([x0, np.full(40, -1.2)], -1), np.stack([x0 + 0.03, np.full(40, 1.2)], -1),
                   np.stack([x0 + 0.05, np.full(40, -1.2)], -1)], 1)
    z = np.repeat((rng.permutation(40) / 40 * 0.8 + 0.1)[:, None, None], 3, axis=1)
    check_ids(renderer, np.concatenate([xy, z], -1), "slivers", W, H)
    count, kept = list_entries(renderer)
    assert count > 0 and kept == count
