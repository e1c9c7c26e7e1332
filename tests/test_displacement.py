"""Geometric displacement: tessellate, move vertices along the normal, then rasterize. True
silhouettes, a watertight surface, and shadows that follow the displaced shape."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import wgraster as wr

QUAD = wr.Mesh.from_arrays([[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]], [[0, 2, 1], [0, 3, 2]],
                           uvs=[[0, 1], [1, 1], [1, 0], [0, 0]])


def block_height(n: int = 256) -> wr.Texture:
    """Height 1 on the square |x|, |z| < 0.5 of the unit quad above, 0 elsewhere."""
    y, x = (np.indices((n, n)) + 0.5) / n
    return wr.Texture(((np.abs(x - 0.5) < 0.25) & (np.abs(y - 0.5) < 0.25)).astype(float), srgb=False,
                      filter="nearest")


def displaced_quad(scale: float = 0.4, **kw) -> wr.Material:
    return wr.Material(color=(0.8, 0.8, 0.8), ka=0.2, kd=0.8, ks=0,
                       displacement=wr.Displacement(block_height(), scale=scale, tessellation=64), **kw)


def test_silhouette_rises_by_the_displacement(renderer):
    """Side view (orthographic, along -z): the top of the silhouette is at y = scale over the
    block, within a pixel, and nothing rises above y = 0 beside it (the flat part is edge-on)."""
    scene = wr.Scene()
    scene.add(QUAD, material=displaced_quad(0.4, double_sided=True))
    cam = wr.Camera.orthographic_look_at(eye=(0, 0.2, 5), target=(0, 0.2, 0), height_extent=1.0,
                                         width=400, height=200, near=1, far=10)
    hit = renderer.render(scene, cam, outputs=("instance_id",)).instance_id == 0
    px = 1.0 / 200            # world units per pixel
    x = (np.arange(400) + 0.5) * px - 1.0
    top = np.array([np.argmax(col) if col.any() else -1 for col in hit.T])
    top_y = 0.7 - (top + 0.5) * px
    over = np.abs(x) < 0.45
    beside = (np.abs(x) > 0.55) & (np.abs(x) < 0.95)
    assert np.all(np.abs(top_y[over] - 0.4) <= 1.5 * px), top_y[over].min()
    assert np.all(((top < 0) | (top_y <= 1.5 * px))[beside]), top_y[beside].max()
    flat = wr.Scene()
    flat.add(QUAD, material=wr.Material(double_sided=True))
    flat_hit = renderer.render(flat, cam, outputs=("instance_id",)).instance_id == 0
    assert hit.sum() > 5 * flat_hit.sum()   # the flat quad is a sliver edge-on


@pytest.mark.parametrize("level", [5, 7])
def test_displaced_sphere_is_watertight_and_grows(renderer, level):
    """Uniform height 1 and scale 0.1 turn the unit sphere into one of radius 1.1: the hit mask
    is the analytic disc (away from its rim) with no holes."""
    ico = trimesh.creation.icosphere(subdivisions=3)
    v = ico.vertices
    uv = np.c_[np.arctan2(v[:, 2], v[:, 0]) / (2 * np.pi) + 0.5, np.arccos(np.clip(v[:, 1], -1, 1)) / np.pi]
    mesh = wr.Mesh.from_arrays(v, ico.faces, normals=v, uvs=uv)
    scene = wr.Scene()
    scene.add(mesh, material=wr.Material(displacement=wr.Displacement(wr.Texture(np.ones((4, 4)), srgb=False),
                                                                      scale=0.1, tessellation=level)))
    cam = wr.Camera.orthographic_look_at(eye=(0, 0, 5), height_extent=3.0, width=240, height=240, near=1, far=10)
    f = renderer.render(scene, cam, outputs=("instance_id", "triangle_id"))
    c = (np.arange(240) + 0.5) / 80 - 1.5
    r = np.hypot(*np.meshgrid(c, c))
    inside, outside = r < 1.1 * 0.985 - 1.5 / 80, r > 1.1 + 1.5 / 80
    hit = f.instance_id == 0
    assert hit[inside].all(), f"{(~hit[inside]).sum()} holes"
    assert not hit[outside].any()
    assert f.triangle_id.max() < len(ico.faces)   # ids name the parent faces


def test_shadow_follows_the_displaced_shape(renderer):
    """A light at 45 degrees from +x: the block (height 0.4) shadows the flat part of the quad
    for 0.4 units on its -x side, to within one tessellation segment (2 / 64: the block's
    edge falls on a grid vertex, raised or not by the nearest texel); the flat quad casts
    nothing."""
    scene = wr.Scene()
    scene.add(QUAD, material=displaced_quad(0.4))
    scene.add(wr.AmbientLight(intensity=0.2))
    scene.add(wr.DirectionalLight(direction=(-1, -1, 0), shadow=wr.Shadow(resolution=2048, pcf=1)))
    cam = wr.Camera.orthographic_look_at(eye=(0, 5, 0), up=(0, 0, -1), height_extent=2.0, width=200, height=200,
                                         near=1, far=10)
    lin = renderer.render(scene, cam, outputs=("color_linear",)).color_linear[..., 0]
    px = 2.0 / 200
    x = (np.arange(200) + 0.5) * px - 1.0
    row = lin[100]                                   # z = 0, through the block
    dark = row < 0.5 * row.max()
    seg = 2.0 / 64
    shadowed = (x > -0.9 + seg + px) & (x < -0.5 - seg)
    lit = (x < -0.9 - 3 * px) | ((x > 0.5 + 2 * px) & (x < 0.95))
    assert dark[shadowed].all() and not dark[lit].any(), np.round(row[::10], 2)


@pytest.mark.slow
def test_a_new_displacement_scale_shows_in_the_next_frame(renderer):
    """Displaced vertices are recomputed every frame (tessellate, then transform), even when
    the meshes and node transforms are the last frame's: a changed displacement scale
    shows at once, exactly as a fresh renderer draws it."""
    scene = wr.Scene()
    material = displaced_quad(0.4, double_sided=True)
    scene.add(QUAD, material=material)
    cam = wr.Camera.orthographic_look_at(eye=(0, 0.2, 5), target=(0, 0.2, 0), height_extent=1.0,
                                         width=160, height=80, near=1, far=10)
    tall = renderer.render(scene, cam, outputs=("instance_id", "depth"))
    material.displacement.scale = 0.1
    low = renderer.render(scene, cam, outputs=("instance_id", "depth"))
    with wr.Renderer() as fresh:
        want = fresh.render(scene, cam, outputs=("instance_id", "depth"))
    assert (low.instance_id == 0).sum() < 0.6 * (tall.instance_id == 0).sum()
    assert low.instance_id.tobytes() == want.instance_id.tobytes()
    assert low.depth.tobytes() == want.depth.tobytes()
