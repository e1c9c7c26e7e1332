"""Many renders of one scene in one process must not leak GPU buffers or host memory."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from conftest import load_benchmark

import wgraster as wg

rss_bytes = load_benchmark("bench").rss_bytes

FRAMES = 500
RSS_MARGIN = 40 * 2**20  # bytes of RSS growth tolerated after the warm-up frames
WARMUP = 10              # frames before the RSS reference (allocator and driver caches settle)


def test_a_few_orbiting_frames_keep_their_buffers_pipelines_and_geometry(renderer) -> None:
    """The fast variant of the two tests below (their RSS checks need hundreds of frames):
    after the first frame of a scene with a shadow-casting light, frames from a camera that
    moves every frame allocate no GPU buffer, compile no pipeline and upload no geometry."""
    scene = wg.Scene()
    scene.add(wg.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=3)))
    scene.add(wg.Mesh.from_trimesh(trimesh.creation.box((4, 0.1, 4))), transform=wg.translate(0, -1.2, 0))
    scene.add(wg.DirectionalLight(direction=(-0.4, -1, -0.3), shadow=wg.Shadow(resolution=128)))
    frames = 24
    for i in range(frames):
        a = 2 * np.pi * i / frames
        camera = wg.Camera.look_at((3 * np.sin(a), 1.0, 3 * np.cos(a)), width=64, height=64)
        frame = renderer.render(scene, camera, outputs=("color", "depth"))
        if i == 0:
            gpu_bytes, compiled, uploads = renderer.gpu_bytes, renderer.pipelines.compiled, renderer.uploads
        assert (renderer.gpu_bytes, renderer.pipelines.compiled, renderer.uploads) == (gpu_bytes, compiled, uploads), i
        assert (frame.color[..., 3] > 0).any()


@pytest.mark.slow
def test_repeated_renders_do_not_grow_memory() -> None:
    if rss_bytes() is None:
        pytest.skip("no /proc/self/status on this platform")
    renderer = wg.Renderer()  # without an adapter NoAdapterError fails the test: no skip
    scene = wg.Scene()
    scene.add(wg.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=3)))
    scene.add(wg.DirectionalLight(direction=(-0.4, -0.7, -0.6)))
    scene.add(wg.AmbientLight(intensity=0.25))
    camera = wg.Camera.look_at((0, 0, 3), width=128, height=128)
    with renderer:
        frame = renderer.render(scene, camera, outputs=("color", "depth"))
        assert frame.color is not None and (frame.color[..., 3] > 0).any()
        gpu_bytes = renderer.gpu_bytes
        rss_ref = 0
        for i in range(1, FRAMES):
            renderer.render(scene, camera, outputs=("color", "depth"))
            assert renderer.gpu_bytes == gpu_bytes, f"GPU buffers changed at frame {i}"
            if i == WARMUP:
                rss_ref = rss_bytes()
        growth = rss_bytes() - rss_ref
        assert growth < RSS_MARGIN, f"RSS grew by {growth / 2**20:.1f} MiB over {FRAMES} frames"
        assert renderer.uploads == 1


@pytest.mark.slow
def test_an_orbiting_camera_with_shadows_does_not_grow_memory() -> None:
    """Every frame a new camera (so new uniform values in every pass) and a shadow map: the
    driver must not compile (and keep) a new copy of any pass per frame. Lavapipe does that
    for a pass whose uniforms it decides to inline: shade, reading camera matrices from its
    frame uniform, grew RSS by 0.4 MB per dispatch."""
    if rss_bytes() is None:
        pytest.skip("no /proc/self/status on this platform")
    scene = wg.Scene()
    scene.add(wg.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=3)))
    scene.add(wg.Mesh.from_trimesh(trimesh.creation.box((4, 0.1, 4))), transform=wg.translate(0, -1.2, 0))
    scene.add(wg.DirectionalLight(direction=(-0.4, -1, -0.3), shadow=wg.Shadow(resolution=128)))
    frames = 300
    with wg.Renderer() as renderer:
        rss_ref = 0
        for i in range(frames):
            a = 2 * np.pi * i / frames
            camera = wg.Camera.look_at((3 * np.sin(a), 1.0, 3 * np.cos(a)), width=64, height=64)
            renderer.render(scene, camera, outputs=("color", "depth"))
            if i == WARMUP:
                rss_ref = rss_bytes()
        growth = rss_bytes() - rss_ref
        assert growth < RSS_MARGIN, f"RSS grew by {growth / 2**20:.1f} MiB over {frames} frames"
