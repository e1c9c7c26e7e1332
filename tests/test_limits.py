"""Limits: ten million triangles at 1080p render completely (several setup chunks, buffers
close to the storage-binding limit), checked against the grid's analytic coverage; an
indirect grid past 65,535 workgroups (two rows) shades every block."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ndc_camera

import wgraster as wr
from wgraster.layouts import TILE_REACH_BYTES
from wgraster.packing import CHUNK_STRIDE
from wgraster.plan import Dispatch

W, H = 1920, 1080


@pytest.mark.slow
def test_ten_million_triangles_at_1080p(renderer, monkeypatch):
    nx, ny = 2500, 2000                      # 2 * nx * ny = 10,000,000 triangles
    x0, x1, y0, y1 = 20.3, 1900.7, 10.6, 1070.2   # screen rectangle, edges off pixel centres
    xs = np.linspace(x0, x1, nx + 1)
    ys = np.linspace(y0, y1, ny + 1)
    gx, gy = np.meshgrid(2 * xs / W - 1, 1 - 2 * ys / H)
    pos = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, 0.5)], 1)
    idx = np.arange((nx + 1) * (ny + 1), dtype=np.int64).reshape(ny + 1, nx + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
    faces = np.stack([np.stack([a, d, c], -1), np.stack([a, c, b], -1)], 2).reshape(-1, 3)
    assert len(faces) == 10_000_000
    scene = wr.Scene()
    scene.add(wr.Mesh.from_arrays(pos, faces, normals=np.tile([0.0, 0.0, 1.0], (len(pos), 1))),
              material=wr.Material(double_sided=True))
    plans = []                                # the steps of every frame submitted (retries too)
    execute = renderer.execute

    def recording_execute(steps, *args):
        plans.append(steps)
        return execute(steps, *args)

    monkeypatch.setattr(renderer, "execute", recording_execute)
    ids = renderer.render(scene, ndc_camera(W, H), outputs=("triangle_id",)).triangle_id
    # the frame that was kept ran one main-view setup pass per chunk (per phase without 64-bit
    # atomics), each bound to its own chunk uniform
    setups = [s for s in plans[-1] if isinstance(s, Dispatch) and s.name == "setup" and s.label == "setup"]
    chunk_offsets = sorted({s.bound("chunk").offset for s in setups})
    chunks = len(chunk_offsets)
    assert chunk_offsets == [i * CHUNK_STRIDE for i in range(chunks)]
    assert len(setups) == chunks * (1 if renderer.info.vis64 else 2)
    assert chunks == -(-len(faces) // renderer.chunk_triangles)   # the chunks cover every triangle
    assert chunks == 3                                            # as README says
    px, py = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    inside = (px > x0 + 0.01) & (px < x1 - 0.01) & (py > y0 + 0.01) & (py < y1 - 0.01)
    outside = (px < x0 - 0.01) | (px > x1 + 0.01) | (py < y0 - 0.01) | (py > y1 + 0.01)
    assert (ids[inside] >= 0).all(), "holes: triangles were dropped"
    assert (ids[outside] == -1).all()
    # the analytic owner of each pixel centre: its grid cell, then the half across the diagonal
    fx = (px - x0) / (x1 - x0) * nx
    fy = (py - y0) / (y1 - y0) * ny
    i, j = np.floor(fx).astype(np.int64), np.floor(fy).astype(np.int64)
    upper = (fx - i) > (fy - j)               # above the a-c diagonal: triangle (a, c, b)
    want = 2 * (j * nx + i) + upper
    # away from the cell's edges and diagonal, where snapping to 1/256 px may move the owner
    u, v = fx - i, fy - j
    margin = 0.02
    sure = inside & (np.abs(u - v) > margin) & (np.minimum(u, 1 - u) > margin) & (np.minimum(v, 1 - v) > margin)
    assert sure.sum() > 1_000_000 and np.array_equal(ids[sure], want[sure])


@pytest.mark.slow
def test_shade_grid_with_two_rows_of_workgroups(renderer):
    """3840 x 1152 covered by 1-pixel-wide slivers cut into 2-pixel-tall pieces: every
    4 x 2 block shows eight triangles (more than the four of a few block), so all
    552,960 blocks go on shade's
    pixel list, whose grid (8 blocks per workgroup) needs a
    second row of workgroups past 65,535. Every pixel is shaded: the second row's workgroups
    find their blocks (and the rest of that row stops at the list's length)."""
    w, h = 3840, 1152
    # cell (i, j) spans pixels x in [i, i + 1], y in [2j, 2j + 2] (y down), cut along its
    # diagonal from (i, 2j): its top pixel shows triangle 2 (j w + i), its bottom one the next
    px, py = np.meshgrid(np.arange(w + 1), np.arange(0, h + 1, 2))
    verts = np.stack([2 * px / w - 1, 1 - 2 * py / h, np.full(px.shape, 0.5)], -1).reshape(-1, 3)
    c = (np.arange(h // 2)[:, None] * (w + 1) + np.arange(w)[None, :]).ravel()
    faces = np.stack([np.stack([c, c + 1, c + w + 2], -1), np.stack([c, c + w + 2, c + w + 1], -1)], 1)
    scene = wr.Scene()
    scene.add(wr.Mesh.from_arrays(verts, faces.reshape(-1, 3)),
              material=wr.Material(double_sided=True, shading="flat"))
    scene.background = (0.0, 0.0, 0.0, 0.0)
    scene.add(wr.DirectionalLight(direction=(0, 0, -1)))
    f = renderer.render(scene, ndc_camera(w, h), outputs=("color", "triangle_id"))
    grid = renderer.read_buffer("shade_grid", np.uint32)
    assert grid[3] == w * h // 8 and grid[7] == grid[11] == grid[15] == 0      # all on the pixel list
    assert grid[1] == 2                                     # two rows of workgroups
    assert (f.triangle_id >= 0).all()
    y, x = np.mgrid[0:h, 0:w]
    np.testing.assert_array_equal(f.triangle_id, 2 * ((y // 2) * w + x) + y % 2)
    assert (f.color[..., 3] == 255).all() and (f.color[..., :3].sum(-1) > 0).all()


@pytest.mark.parametrize("layered", [False, True])
def test_grown_tile_lists_stay_within_the_binding_limit(layered):
    """After an overflow the tile lists grow up to the binding limit, and with mask or blend
    materials so that tile_reach (TILE_REACH_BYTES per entry) fits too; past it, the
    triangles are split into smaller chunks instead."""
    with wr.Renderer() as r:
        r.pool.max_binding = 1 << 16
        chunk = r.chunk_triangles
        r._grow(0, 10_000, 0, layered)
        entry = TILE_REACH_BYTES if layered else 4
        assert r.list_capacity * entry <= r.pool.max_binding
        assert (r.chunk_triangles < chunk) == (10_000 > r.pool.max_binding // entry)
