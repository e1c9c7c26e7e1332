"""Frames whose frame-sized buffers would pass the storage-binding limit render as bands of
rows (wgraster/bands.py): the band cameras map their rows exactly, and a banded frame is the
unsplit frame's image (same ids but for snapping ties, colours within a level)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import wgraster as wr
from wgraster.bands import band_camera, band_rows, bands


def test_band_cameras_put_each_row_where_the_frame_has_it():
    cam = wr.Camera.look_at(eye=(1, 2, 5), width=64, height=100, fov_y=50)
    p = np.array([[0.3, -0.2, 0.1, 1.0], [-0.5, 0.4, -0.3, 1.0]]).T
    for y0, rows in bands(100, 32):
        c = band_camera(cam, y0, rows)
        full = cam.projection_matrix @ cam.view_matrix @ p
        band = c.projection_matrix @ c.view_matrix @ p
        row_full = (1 - full[1] / full[3]) / 2 * 100
        row_band = (1 - band[1] / band[3]) / 2 * rows
        np.testing.assert_allclose(row_band, row_full - y0, atol=1e-9)
        np.testing.assert_allclose(band[0] / band[3], full[0] / full[3])
    assert bands(100, 32) == [(0, 32), (32, 32), (64, 32), (96, 4)]
    assert band_rows(100, lambda rows: 10 * rows, 2000) == 100
    assert band_rows(100, lambda rows: 40 * rows, 1000) == 16
    # layers rounded up to 32 keys: the proportional guess for 1271 x 4000 at 4 samples (2640
    # rows) passes 128 MiB by 512 bytes, and one step less fits
    def layers(rows):
        return 8 * 5 * -(-(1271 * rows) // 32) * 32
    assert layers(2640) > 1 << 27 >= layers(2624) and band_rows(4000, layers, 1 << 27) == 2624
    with pytest.raises(ValueError, match="even 16 rows"):
        band_rows(100, lambda rows: 1000 * rows, 1000)


@pytest.fixture
def small_binding(renderer):
    """The shared renderer with a storage-binding limit small enough to split 96 x 80 frames."""
    limit = renderer.pool.max_binding
    renderer.pool.max_binding = 64 * 1024
    yield renderer
    renderer.pool.max_binding = limit


def scene_and_camera():
    scene = wr.Scene(background=(1, 1, 1, 1))
    scene.add(wr.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=3)), wr.Material(color=(0.8, 0.3, 0.2)))
    scene.add(wr.Mesh.from_trimesh(trimesh.creation.box()), wr.Material(color=(0.2, 0.5, 0.9)),
              wr.translate(0.8, -0.3, -1.2) @ wr.rotate_y(30))
    scene.add(wr.DirectionalLight(direction=(-0.4, -0.7, -0.6)))
    scene.add(wr.AmbientLight(intensity=0.2))
    return scene, wr.Camera.look_at(eye=(0, 0.6, 4.5), target=(0.3, 0, -0.5), width=96, height=80, fov_y=40)


@pytest.mark.parametrize("samples", [1, 4])
def test_a_banded_frame_is_the_unsplit_frame(renderer, small_binding, samples):
    scene, cam = scene_and_camera()
    outputs = ("color", "depth", "normal", "triangle_id", "instance_id", "coverage")
    limit = small_binding.pool.max_binding
    small_binding.pool.max_binding = 1 << 27
    whole = small_binding.render(scene, cam, outputs, samples=samples)
    small_binding.pool.max_binding = limit
    split = small_binding.render(scene, cam, outputs, samples=samples)
    assert split.meta["bands"] > 1 and "bands" not in whole.meta
    for name in outputs:
        assert getattr(split, name).shape == getattr(whole, name).shape, name
    same = split.triangle_id == whole.triangle_id
    assert same.mean() > 0.999
    np.testing.assert_array_equal(split.instance_id[same], whole.instance_id[same])
    assert np.abs(split.color[same].astype(int) - whole.color[same]).max() <= 1
    np.testing.assert_allclose(split.depth[same], whole.depth[same], rtol=1e-5)
    assert np.abs(split.coverage - whole.coverage).mean() < 0.01


def test_read_buffers_are_refused_for_a_banded_frame(small_binding):
    scene, cam = scene_and_camera()
    with pytest.raises(ValueError, match="bands"):
        small_binding.render(scene, cam, ("color", "color_linear"), read=["vis"])
