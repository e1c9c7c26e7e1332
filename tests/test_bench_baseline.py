"""The benchmark's render-pipeline baseline draws what wgraster draws, shadows included, so
that the ratios compare the same image."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_benchmark

import wgraster as wr

baseline = load_benchmark("baseline")
scenes = load_benchmark("scenes")


def _rp(renderer, scene, camera):
    rp = baseline.RenderPipelineBaseline(renderer.device)
    rp.load(scene)
    try:
        return rp.render(scene, camera)
    finally:
        rp.release()


def test_the_baseline_draws_the_shadow_maps_wgraster_draws(renderer):
    """The shadow scene (a directional and a spot light, both with maps): the baseline's
    depth-only passes and texture lookups give the image wgraster gives to within a few
    pixels along the shadows' edges, and an image that its no-shadow version is not."""
    size = (320, 180)
    shadowed, plain = scenes.shadow_scene(True), scenes.shadow_scene(False)
    camera = scenes.framing_camera(shadowed, *size)
    rp_color, rp_depth = _rp(renderer, shadowed, camera)
    rp_plain, _ = _rp(renderer, plain, camera)
    wg = renderer.render(shadowed, camera, outputs=("color", "depth"))
    covered = np.isfinite(wg.depth)
    assert np.array_equal(covered, rp_depth < 1.0)
    darker = (rp_plain[..., :3].astype(int) - rp_color[..., :3]).max(-1) > 20
    assert darker.sum() > 0.02 * covered.sum()          # the spheres' shadows on the floor
    differ = np.abs(rp_color[..., :3].astype(int) - wg.color[..., :3]).max(-1) > 2
    assert differ.sum() < 0.002 * covered.sum()


def _with_open_casters(scene: wr.Scene) -> wr.Scene:
    """Two one-sided squares above the floor beside the spheres, one facing up (towards both
    lights), one facing down (away from them, and seen from behind by the camera, which
    therefore never draws it)."""
    corners = np.array([[0, 0, 0], [1, 0, 0], [0, 0, 1], [1, 0, 1]], float)
    down = wr.Mesh.from_arrays(corners, np.array([[0, 1, 2], [1, 3, 2]]))
    up = wr.Mesh.from_arrays(corners, np.array([[0, 2, 1], [1, 2, 3]]))
    scene.add(down, transform=wr.translate(3.4, 0.3, 0.6))
    scene.add(up, transform=wr.translate(-4.4, 0.3, 0.6))
    return scene


def test_open_surfaces_cast_the_same_shadows_in_both(renderer):
    """Shadow maps draw both faces: each square, facing towards the lights or away from
    them, shadows the floor in wgraster's image and, the same, in the baseline's."""
    w, h = 320, 180
    camera = wr.Camera.look_at(eye=(0, 5, 6.5), target=(0, -1, 0), width=w, height=h)
    scene = _with_open_casters(scenes.shadow_scene(True))
    rp_color, _ = _rp(renderer, scene, camera)
    wg = renderer.render(scene, camera, outputs=("color", "depth"))
    alone = renderer.render(scenes.shadow_scene(True), camera, outputs=("color",)).color
    theirs = (alone[..., :3].astype(int) - wg.color[..., :3]).max(-1) > 20
    assert theirs[:, : w // 2].sum() > 100 and theirs[:, w // 2:].sum() > 100   # both squares'
    differ = np.abs(rp_color[..., :3].astype(int) - wg.color[..., :3]).max(-1) > 2
    assert differ.sum() < 0.002 * np.isfinite(wg.depth).sum()


def test_the_baseline_wants_one_shadow_map_size(renderer):
    scene = scenes.shadow_scene(False)
    scene.add(wr.DirectionalLight(direction=(0, -1, 0), shadow=wr.Shadow(resolution=512)))
    scene.add(wr.DirectionalLight(direction=(1, -1, 0), shadow=wr.Shadow(resolution=256)))
    with pytest.raises(ValueError, match="one resolution"):
        baseline.RenderPipelineBaseline(renderer.device).load(scene)
