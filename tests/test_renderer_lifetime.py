"""A Renderer's lifetime (close releases its memory at once, a closed one refuses work) and
the render arguments that used to be misread (a single output name, maps under Gouraud)."""

from __future__ import annotations

import dataclasses
import gc
import json
import subprocess
import sys

import numpy as np
import pytest

import wgraster as wr

RENDERERS = 12                 # created, used and closed after the warm-up ones
MAX_GROWTH = 2**20             # RSS bytes per renderer (an unreleased lavapipe device: ~20 MB)


def _rss_bytes() -> int:
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmRSS:"))


def _quad_scene(material: wr.Material | None = None) -> wr.Scene:
    """A unit-uv square in the plane z = 0 facing +z (node "tile"), lit from the front."""
    scene = wr.Scene()
    positions = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)]
    uvs = [(0, 0), (1, 0), (1, 1), (0, 1)]
    scene.add(wr.Mesh.from_arrays(positions, [(0, 1, 2), (0, 2, 3)], uvs=uvs), material or wr.Material(),
              name="tile")
    scene.add(wr.DirectionalLight(direction=(0, 0, -1)))
    return scene


CAMERA = wr.Camera.look_at((0.3, 0.2, 3), (0, 0, 0), width=32, height=24)


def _child() -> None:
    """Print the RSS growth per renderer over renderers made, used and closed one after
    another, with the cyclic garbage collector off (as between two of its runs)."""
    gc.disable()
    scene = _quad_scene()

    def one() -> None:
        with wr.Renderer() as r:
            r.render(scene, CAMERA)

    for _ in range(3):   # allocator and driver caches settle
        one()
    before = _rss_bytes()
    for _ in range(RENDERERS):
        one()
    print(json.dumps({"growth_per_renderer": (_rss_bytes() - before) / RENDERERS}))


@pytest.mark.slow
def test_closed_renderers_release_their_memory_without_the_garbage_collector() -> None:
    proc = subprocess.run([sys.executable, __file__], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    growth = json.loads(proc.stdout.strip().splitlines()[-1])["growth_per_renderer"]
    assert growth < MAX_GROWTH, f"RSS grew by {growth / 2**20:.2f} MiB per closed renderer"


def test_a_closed_renderer_refuses_work_and_closes_once() -> None:
    scene = _quad_scene()
    with wr.Renderer() as r:
        first = r.render(scene, CAMERA)
        assert r.gpu_bytes > 0
    assert r.gpu_bytes == 0
    r.close()                                    # again: nothing to do, no error
    for use in (lambda: r.render(scene, CAMERA), lambda: r.execute([]), lambda: r.read_buffer("status")):
        with pytest.raises(RuntimeError, match="Renderer is closed"):
            use()
    with wr.Renderer() as fresh:                 # what a new one is for
        assert fresh.render(scene, CAMERA).color.tobytes() == first.color.tobytes()


def test_one_output_name_as_a_string(renderer) -> None:
    scene = _quad_scene()
    frame = renderer.render(scene, CAMERA, outputs="depth")
    want = renderer.render(scene, CAMERA, outputs=("depth",))
    assert frame.color is None and frame.triangle_id is None
    assert np.isfinite(frame.depth).sum() > 100
    assert frame.depth.tobytes() == want.depth.tobytes()
    with pytest.raises(ValueError, match="unknown outputs \\['ids'\\]"):
        renderer.render(scene, CAMERA, outputs="ids")


def _texture() -> wr.Texture:
    return wr.Texture(np.random.default_rng(3).uniform(0.2, 1.0, (8, 8, 3)), srgb=False)


@pytest.mark.parametrize("maps", [{"texture": 1}, {"specular_map": 1}, {"bump_map": 1}, {"normal_map": 1},
                                  {"relief": 1}, {"texture": 1, "bump_map": 1}])
def test_gouraud_with_per_pixel_maps_is_refused_naming_the_node_and_maps(renderer, maps) -> None:
    kw = {name: wr.Relief(_texture()) if name == "relief" else _texture() for name in maps}
    scene = _quad_scene(wr.Material(shading="gouraud", **kw))
    with pytest.raises(ValueError, match=f"node tile: {', '.join(maps)} apply to flat and Phong shading, not Gouraud"):
        renderer.render(scene, CAMERA)
    for shading in ("flat", "phong"):            # the maps' own shading modes still render
        scene.nodes[0].material = dataclasses.replace(scene.nodes[0].material, shading=shading)
        assert (renderer.render(scene, CAMERA).color[..., 3] > 0).sum() > 100


def test_gouraud_with_geometric_displacement_renders_the_displaced_surface(renderer) -> None:
    """Displacement moves the vertices before visibility, so Gouraud (which lights the
    vertices) applies it: height 1 at scale 0.5 brings the square 0.5 towards the camera."""
    depth = {}
    for scale in (0.0, 0.5):
        flat = wr.Displacement(wr.Texture(np.ones((4, 4)), srgb=False), scale=scale, tessellation=2)
        scene = _quad_scene(wr.Material(shading="gouraud", displacement=flat))
        depth[scale] = renderer.render(scene, CAMERA, outputs=("depth", "color")).depth
    centre = (CAMERA.height // 2, CAMERA.width // 2)
    assert np.isfinite(depth[0.0]).sum() > 100
    assert depth[0.5][centre] < depth[0.0][centre] - 0.45


if __name__ == "__main__":
    _child()
