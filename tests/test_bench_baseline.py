"""The benchmark's lean render pipeline (benchmarks/baseline.py) draws what wgraster draws:
the same pixels, the same triangles in them, colours within a level or two (the rasterizer
interpolates normals and positions where wgraster intersects the view ray with the triangle,
and the sRGB target rounds its own way), shadows included, so that the ratios compare the
same image."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_benchmark

import wgraster as wr

baseline = load_benchmark("baseline")
scenes = load_benchmark("scenes")
SIZE = (160, 120)


@pytest.fixture(scope="module")
def lean(renderer):
    return baseline.RenderPipelineBaseline(baseline.baseline_device(renderer.device.adapter))


def _both(renderer, lean, scene, camera):
    """wgraster's frame and the baseline's images of one scene."""
    lean.load(scene)
    try:
        images = lean.render(scene, camera)
    finally:
        lean.release()
    return renderer.render(scene, camera, outputs=("color", "depth", "triangle_id", "instance_id")), images


def _agreement(lean, wg, images) -> dict[str, float]:
    """How far apart the two images are: ``mask`` (fraction of pixels covered by one only),
    over the pixels both cover ``mean`` (mean |RGB difference|), ``within3`` (fraction within
    3 levels) and ``ids`` (fraction showing different triangles), and ``same_max`` (the largest
    difference where both show the same triangle)."""
    covered = np.isfinite(wg.depth)
    both = covered & (images.depth < 1.0)
    diff = np.abs(wg.color[..., :3].astype(int) - images.color[..., :3])
    triangle, node = lean.split_ids(images.ids)
    assert np.array_equal(images.ids < 0, images.depth == 1.0)
    same = both & (triangle == wg.triangle_id) & (node == wg.instance_id)
    return {"covered": int(covered.sum()), "mask": float(np.mean(covered != (images.depth < 1.0))),
            "mean": float(diff[both].mean()), "within3": float(np.mean(diff[both].max(-1) <= 3)),
            "ids": 1.0 - same.sum() / both.sum(), "same_max": int(diff[same].max())}


def _assert_twins(a: dict[str, float]) -> None:
    """The thresholds the unshadowed scenes hold (measured at 160x120: no pixel covered by one
    renderer only, mean difference <= 0.1 level, all but <= 0.05 % of the pixels within 3
    levels and <= 0.06 % showing another triangle, all on silhouettes and shared edges; 1 level
    at most where both show the same triangle)."""
    assert a["mask"] <= 0.002
    assert a["mean"] < 0.25
    assert a["within3"] >= 0.998
    assert a["ids"] <= 0.002
    assert a["same_max"] <= 2


@pytest.mark.parametrize("name", ["ico2", "ico4", "grid8x8", "overdraw"])
def test_the_baseline_draws_the_bench_scenes_as_wgraster(renderer, lean, name):
    scene = scenes.SCENES[name]()
    a = _agreement(lean, *_both(renderer, lean, scene, scenes.framing_camera(scene, *SIZE)))
    assert a["covered"] > 0.15 * SIZE[0] * SIZE[1] * (0.2 if name == "grid8x8" else 1)
    _assert_twins(a)


def test_the_scanned_mesh_too(renderer, lean):
    if scenes.scan_path() is None:
        pytest.skip(f"the scan scene's mesh ships with {scenes.SCAN_PACKAGE}, not installed")
    scene = scenes.scan_scene()
    assert scenes.num_triangles(scene) >= 100_000
    _assert_twins(_agreement(lean, *_both(renderer, lean, scene, scenes.framing_camera(scene, *SIZE))))


def _bowls(double_sided: bool) -> wr.Scene:
    """Two bowls (an icosphere's lower half), the second mirrored (its transform's determinant
    is negative): seen from above, their insides are back faces."""
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=3)
    lower = sphere.faces[sphere.vertices[sphere.faces].mean(axis=1)[:, 1] < 0]
    bowl = wr.Mesh.from_arrays(sphere.vertices, lower, sphere.vertices)   # unit sphere: n = p
    material = wr.Material(color=(0.9, 0.6, 0.3), double_sided=double_sided)
    scene = wr.Scene()
    scene.add(bowl, material, wr.translate(-1.2, 0, 0))
    scene.add(bowl, material, wr.translate(1.2, 0, 0) @ wr.scale(-1, 1, 1))
    scene.add(wr.DirectionalLight(direction=(-0.3, -1.0, -0.5)))
    scene.add(wr.PointLight(position=(0, 0.3, 0.2), intensity=0.4))
    scene.add(wr.AmbientLight(intensity=0.2))
    return scene


def test_single_and_double_sided_materials(renderer, lean):
    """Back faces are culled in both renderers for single-sided materials and, for
    double-sided ones, drawn and lit from their own side (the normal flipped) in both, a
    mirroring node included."""
    camera = wr.Camera.look_at(eye=(0, 2.5, 4.0), target=(0, 0, 0), width=SIZE[0], height=SIZE[1])
    single = _both(renderer, lean, _bowls(False), camera)
    double = _both(renderer, lean, _bowls(True), camera)
    for frames in (single, double):
        _assert_twins(_agreement(lean, *frames))
    insides = np.isfinite(double[0].depth) & ~np.isfinite(single[0].depth)
    assert insides.sum() > 0.03 * SIZE[0] * SIZE[1]
    assert double[1].color[insides][:, :3].max() > 100      # lit from their own side, not black


def _shadowed_agreement(renderer, lean, scene, camera) -> tuple[float, float]:
    """The fraction of covered pixels more than 3 levels apart, and the fraction that the
    scene's shadows darken in the baseline's image (against wgraster's without shadow maps)."""
    wg, images = _both(renderer, lean, scene, camera)
    covered = np.isfinite(wg.depth)
    assert np.array_equal(covered, images.depth < 1.0)
    for light in scene.lights:
        if not isinstance(light, wr.AmbientLight):
            light.shadow = None
    plain = renderer.render(scene, camera, outputs=("color",)).color
    darker = (plain[..., :3].astype(int) - images.color[..., :3]).max(-1) > 20
    differ = np.abs(images.color[..., :3].astype(int) - wg.color[..., :3]).max(-1) > 3
    return differ.sum() / covered.sum(), darker.sum() / covered.sum()


def test_the_baseline_draws_the_shadows_wgraster_draws(renderer, lean):
    """The shadow scene (a directional and a spot light, both with maps): the baseline's
    depth-only passes and hardware comparisons give the shadows wgraster's lookup gives
    (measured: 0.07 % of the covered pixels more than 3 levels apart at 160x120, none at
    320x180)."""
    scene = scenes.shadow_scene(True)
    differ, darker = _shadowed_agreement(renderer, lean, scene, scenes.framing_camera(scene, *SIZE))
    assert darker > 0.02                    # the spheres' shadows on the floor
    assert differ <= 0.005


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


def test_open_surfaces_cast_the_same_shadows_in_both(renderer, lean):
    """Shadow maps draw both faces: each square, facing towards the lights or away from
    them, shadows the floor in wgraster's image and, the same, in the baseline's."""
    w, h = 320, 180
    camera = wr.Camera.look_at(eye=(0, 5, 6.5), target=(0, -1, 0), width=w, height=h)
    wg = renderer.render(_with_open_casters(scenes.shadow_scene(True)), camera, outputs=("color",))
    alone = renderer.render(scenes.shadow_scene(True), camera, outputs=("color",)).color
    theirs = (alone[..., :3].astype(int) - wg.color[..., :3]).max(-1) > 20
    assert theirs[:, : w // 2].sum() > 100 and theirs[:, w // 2:].sum() > 100   # both squares'
    differ, _ = _shadowed_agreement(renderer, lean, _with_open_casters(scenes.shadow_scene(True)), camera)
    assert differ <= 0.005


def _shadows_through(part: int, material: wr.Material | None) -> wr.Scene:
    """The shadow scene over an opaque background with node ``part`` (0 to 2: the spheres, 3:
    the floor) in ``material``, or without it (None). (Where a blended surface lies over a
    transparent background, the baseline's target holds premultiplied colour, wgraster's
    image straight colour; and the target clamps each fragment's radiance to 1 before
    blending, where wgraster composites the radiance: the materials here stay under 1.)"""
    scene = scenes.shadow_scene(True)
    scene.background = (0.2, 0.2, 0.25, 1.0)
    if material is None:
        del scene.nodes[part]
    else:
        scene.nodes[part].material = material
    return scene


def test_blended_surfaces_receive_shadows_and_cast_none_in_both(renderer, lean):
    """A blended floor shows the spheres' shadows, alike in both renderers; a blended middle
    sphere is drawn alike in both and casts no shadow: in the baseline's image its shadow on
    the floor is gone (the floor there is the image of the scene without that sphere)."""
    camera = scenes.framing_camera(scenes.shadow_scene(True), *SIZE)
    floor = wr.Material(color=(0.7, 0.7, 0.7), ks=0.05, opacity=0.7)
    differ, darker = _shadowed_agreement(renderer, lean, _shadows_through(3, floor), camera)
    assert darker > 0.02 and differ <= 0.005
    glass = wr.Material(color=(0.2, 0.3, 0.45), ks=0.0, opacity=0.4)
    differ, _ = _shadowed_agreement(renderer, lean, _shadows_through(1, glass), camera)
    assert differ <= 0.005
    colour, on_floor = {}, {}
    for name, middle in (("opaque", wr.Material()), ("glass", glass), ("none", None)):
        scene = _shadows_through(1, middle)
        lean.load(scene)
        try:
            images = lean.render(scene, camera)
            on_floor[name] = lean.split_ids(images.ids)[1] == len(scene.nodes) - 1    # the floor: the last node
        finally:
            lean.release()
        colour[name] = images.color[..., :3].astype(int)
    assert np.array_equal(on_floor["glass"], on_floor["none"])      # the blended sphere writes no ids
    shadow = on_floor["opaque"] & ((colour["none"] - colour["opaque"]).max(-1) > 20)   # the middle sphere's
    assert shadow.sum() > 40                                # (measured: 62 pixels at 160x120)
    assert np.abs(colour["glass"] - colour["none"])[shadow].max() <= 1


def test_the_baseline_wants_one_shadow_map_size(lean):
    scene = scenes.shadow_scene(False)
    scene.add(wr.DirectionalLight(direction=(0, -1, 0), shadow=wr.Shadow(resolution=512)))
    scene.add(wr.DirectionalLight(direction=(1, -1, 0), shadow=wr.Shadow(resolution=256)))
    with pytest.raises(ValueError, match="one resolution"):
        lean.load(scene)


def test_the_baseline_refuses_what_it_does_not_draw(renderer, lean):
    scene = scenes.icosphere_scene(1)
    scene.nodes[0].material = wr.Material(shading="flat")
    with pytest.raises(ValueError, match="Phong-shaded materials"):
        lean.load(scene)
    scene.nodes[0].material = wr.Material(opacity=0.5, alpha_mode="mask")
    with pytest.raises(ValueError, match="no alpha masks"):
        lean.load(scene)
    with pytest.raises(ValueError, match="'primitive-index' feature"):
        baseline.RenderPipelineBaseline(renderer.device)       # wgraster's device lacks it


def _white_ico2() -> wr.Scene:
    """ico2 in a reddish material (green and blue far from 255) over a white background."""
    scene = scenes.icosphere_scene(2)
    scene.background = (1.0, 1.0, 1.0, 1.0)
    scene.nodes[0].material = wr.Material(color=(0.8, 0.35, 0.2))
    return scene


def _neighbourhood(a: np.ndarray, reduce, pad=None) -> np.ndarray:
    """``reduce`` (np.minimum or np.maximum) of each pixel's 3x3 neighbourhood, outside the
    image ``pad`` (None: the border pixel repeated)."""
    p = np.pad(a, [(1, 1), (1, 1)] + [(0, 0)] * (a.ndim - 2),
               **({"mode": "edge"} if pad is None else {"constant_values": pad}))
    out = a.copy()
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            out = reduce(out, p[dy:dy + a.shape[0], dx:dx + a.shape[1]])
    return out


def test_the_msaa_baseline_is_the_one_sample_image_anti_aliased(lean):
    """4x MSAA: a pixel that one triangle covers whole (its 3x3 neighbours' centres all in
    that triangle) is the 1-sample frame's pixel; silhouette pixels take values between the
    object's and the white background's; the rest differs little. Depth and ids are those of
    each pixel's sample 0."""
    if 4 not in lean.supported_samples():
        pytest.skip("the device takes no 4-sample targets")
    assert lean.supported_samples()[0] == 1
    scene = _white_ico2()
    camera = scenes.framing_camera(scene, 96, 72)
    lean.load(scene)
    try:
        one = lean.render(scene, camera)
        four = lean.render(scene, camera, samples=4)
        with pytest.raises(ValueError, match="cannot draw samples=3"):
            lean.render(scene, camera, samples=3)
    finally:
        lean.release()
    c1, c4 = one.color[..., :3].astype(int), four.color[..., :3].astype(int)
    covered = one.ids >= 0
    # (none on the image's border, where the sphere runs out of the frame)
    whole = covered & (_neighbourhood(one.ids, np.minimum, -2) == _neighbourhood(one.ids, np.maximum, -2))
    assert whole.sum() > 0.3 * covered.sum()
    assert np.array_equal(c4[whole], c1[whole])
    assert np.array_equal(four.ids[whole], one.ids[whole])
    # depth is sample 0's, off the pixel's centre: within the triangle's slope over half a pixel
    slope = _neighbourhood(one.depth, np.maximum, 0.0) - _neighbourhood(one.depth, np.minimum, 1.0)
    assert np.all(np.abs(four.depth - one.depth)[whole] <= 0.5 * slope[whole] + 1e-6)
    assert np.array_equal(four.ids < 0, four.depth == 1.0)
    assert np.all(four.color[..., 3] == 255)

    # silhouette: pixels whose 3x3 neighbourhood holds both covered and uncovered centres
    edge = _neighbourhood(covered, np.minimum) != _neighbourhood(covered, np.maximum)
    # the object's colour there: the darkest and brightest covered neighbour (1-sample frame)
    dark = _neighbourhood(np.where(covered[..., None], c1, 255), np.minimum, 255)
    bright = _neighbourhood(np.where(covered[..., None], c1, 0), np.maximum, 0)
    tol = 3
    assert np.all(c4[edge] >= dark[edge] - tol)         # no darker than the object nearby
    assert np.all(c4[covered & edge] >= c1[covered & edge] - tol)   # white mixed in, not darker
    # the band is 3 pixels wide and the silhouette crosses about one of them (measured: 169 of
    # 553 changed, 162 of them strictly between the object's brightest and white)
    changed = edge & (np.abs(c4 - c1).max(-1) > tol)
    mixed = changed & np.any((c4 > bright + tol) & (c4 < 255 - tol), axis=-1)
    assert changed.sum() > 0.2 * edge.sum()
    assert mixed.sum() >= 0.9 * changed.sum()
    assert np.abs(c4 - c1)[~edge].mean() < 0.5           # off the silhouette: shared edges only
    assert np.abs(c4 - c1).mean() < 4.0                  # measured 0.07 and 1.6


_QUAD = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [1, 1, 0, 1], [-1, 1, 0, 1]], float)   # the glass layers'


def _layer_outlines(scene: wr.Scene, camera: wr.Camera) -> tuple[np.ndarray, np.ndarray]:
    """Per pixel, from the layers' corners projected in float64: whether its centre lies in
    some layer, and its distance (pixels) to the nearest layer outline."""
    w, h = camera.width, camera.height
    y, x = np.mgrid[0:h, 0:w] + 0.5
    vp = camera.projection_matrix @ camera.view_matrix
    inside = np.zeros((h, w), bool)
    nearest = np.full((h, w), np.inf)
    for node in scene.nodes:
        if node.material.resolved_alpha_mode != "blend":
            continue
        c = (vp @ node.world_transform() @ _QUAD.T).T
        px = np.column_stack([(c[:, 0] / c[:, 3] + 1) / 2 * w, (1 - c[:, 1] / c[:, 3]) / 2 * h])
        signed = []
        for a, b in zip(px, np.roll(px, -1, axis=0), strict=True):
            e = (b - a) / np.linalg.norm(b - a)
            signed.append((x - a[0]) * e[1] - (y - a[1]) * e[0])    # > 0 inside (the quad turns clockwise on screen)
        signed = np.stack(signed)
        inside |= np.all(signed > 0, axis=0)
        nearest = np.minimum(nearest, np.abs(signed).min(axis=0))   # (the lines through the edges)
    return inside, nearest


def test_the_baseline_blends_the_glass_layers_as_wgraster(renderer, lean):
    """The small glass scene (6 transparent layers over an opaque floor): the baseline's
    back-to-front blending gives wgraster's exact composite within 2 levels wherever no
    layer's outline passes within 0.02 px of the pixel's centre (there the two rasterizers'
    sub-pixel snapping may disagree on a layer: measured at 160x120, 1 such pixel off by up
    to 16 levels, mean difference 0.33 level), and keeps the floor's depth and ids under the
    layers, as wgraster's default AOVs."""
    scene = scenes.SCENES["glass6"]()
    camera = scenes.framing_camera(scene, *SIZE)
    assert scene.cameras and [n.material.resolved_alpha_mode for n in scene.nodes].count("blend") == 6
    wg, images = _both(renderer, lean, scene, camera)
    inside, outline = _layer_outlines(scene, camera)
    assert inside.mean() > 0.7                              # most of the view behind glass
    rgb = np.abs(wg.color[..., :3].astype(int) - images.color[..., :3])
    assert rgb.mean() < 0.5                                 # the bench's colour diff
    diff = rgb.max(-1)
    assert np.mean(diff <= 3) >= 0.998
    assert diff[outline > 0.02].max() <= 2
    assert np.all(wg.color[..., 3] == 255) and np.all(images.color[..., 3] == 255)

    floor = wr.Scene(background=scene.background)
    floor.add(scene.nodes[0].mesh, scene.nodes[0].material)
    floor.lights = scene.lights
    alone = _both(renderer, lean, floor, camera)[1]
    triangle, node = lean.split_ids(images.ids)
    assert np.all(node == 0)                                # the floor everywhere: ids not written by the layers
    assert np.array_equal(images.ids, alone.ids) and np.array_equal(images.depth, alone.depth)
    assert np.array_equal(triangle, wg.triangle_id) and np.array_equal(node, wg.instance_id)
    seen = np.abs(images.color[..., :3].astype(int) - alone.color[..., :3]).max(-1) > 10
    assert seen[inside].mean() > 0.95                       # the layers are drawn over it


def test_the_baseline_sorts_the_glass_layers_back_to_front(lean):
    """Every frame the blended triangles are sorted by centroid depth: the layers (nearest
    first in the scene) come farthest first, each as one run of its two triangles; the 4x
    MSAA frame blends the same (within a level off the layers' outlines), over the floor's
    ids."""
    scene = scenes.SCENES["glass6"]()
    camera = scenes.framing_camera(scene, *SIZE)
    lean.load(scene)
    try:
        runs = lean._sort_blended(camera)
        one = lean.render(scene, camera)
        four = lean.render(scene, camera, samples=4) if 4 in lean.supported_samples() else None
    finally:
        lean.release()
    assert [(j, count) for j, _, count in runs] == [(j, 2) for j in range(5, -1, -1)]
    assert [start for _, start, _ in runs] == list(range(0, 12, 2))
    if four is not None:
        _, outline = _layer_outlines(scene, camera)
        diff = np.abs(four.color[..., :3].astype(int) - one.color[..., :3]).max(-1)
        assert diff[outline > 1.0].max() <= 1
        assert np.all(lean.split_ids(four.ids)[1] == 0)     # the floor's (sample 0's triangle of it)
