"""Anti-aliasing (render(samples=N)): each sample layer against the NumPy reference rasterizer,
the coverage output against the exact covered area (tests/area.py), the resolved colour as
the box filter of the samples in linear radiance, alpha as coverage, AOVs of the pixel
centre, determinism and bad input."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest
from analytic import srgb_encode
from area import polygon_coverage, sample_coverage
from conftest import clip_of, ndc_camera, soup_scene
from reference import rasterize, snap
from test_coverage import random_tris

import wgraster as wr
from wgraster import samples as S

W, H = 96, 64


def layer_ids(frame: wr.Frame, n: int) -> np.ndarray:
    """(n + 1, H, W) int64: the triangle that each layer of the frame's visibility buffer
    (render(read=["vis"])) shows, -1 background: the pixel centres, then each sample."""
    keys = frame.buffers["vis"]
    h, w = frame.camera.height, frame.camera.width
    layer = len(keys) // (n + 1)
    keys = np.stack([keys[s * layer: s * layer + h * w].reshape(h, w, 2) for s in range(n + 1)])
    return np.where(keys[..., 1] != 0, (~keys[..., 0]).astype(np.int64), -1)


def sample_ids(frame: wr.Frame, n: int) -> np.ndarray:
    """(n, H, W) int64: the triangle each sample shows, -1 background."""
    return layer_ids(frame, n)[1:]


def emissive_scene(tris: np.ndarray, colours: np.ndarray, background=(0.0, 0.0, 0.0, 0.0)) -> wr.Scene:
    """Triangle i self-lit with linear colour colours[i] (no light: shading cannot depend on
    where in the pixel it is evaluated)."""
    scene = wr.Scene(background=background)
    for t, c in zip(tris, colours, strict=True):
        scene.add(wr.Mesh.from_arrays(np.asarray(t, np.float64), np.array([[0, 1, 2]])),
                  material=wr.Material(color=(0, 0, 0), ka=0, kd=0, ks=0, emission=tuple(c), double_sided=True))
    return scene


def pixel_tris(rng, count: int, cell: int, cells_x: int, width: int, height: int) -> tuple[np.ndarray, list]:
    """One random triangle in each of ``count`` cells of ``cell`` px (so they never overlap),
    as NDC (x, y, z) vertices, and each one's snapped vertices in pixels."""
    tris, pix = [], []
    for k in range(count):
        ox, oy = (k % cells_x) * cell, (k // cells_x) * cell
        s = np.round((rng.uniform(1, cell - 1, (3, 2)) + (ox, oy)) * 1024) / 1024
        x, y = 2 * s[:, 0] / width - 1, 1 - 2 * s[:, 1] / height
        tri = np.stack([x, y, np.full(3, 0.5)], -1)
        tris.append(tri)
        pix.append(snap(tri[:, :2], width, height) / 256.0)
    return np.array(tris), pix


@pytest.mark.parametrize("n", [4, 16])
def test_every_sample_layer_is_the_reference_raster_at_that_sample(renderer, n):
    rng = np.random.default_rng(n)
    tris = np.concatenate([random_tris(rng, 300, -10, 110, W, H), random_tris(rng, 30, -60, 160, W, H),
                           random_tris(rng, 60, -5, 100, W, H, quantum=1 / 16)])   # edges through samples
    frame = renderer.render(soup_scene(tris), ndc_camera(W, H), "triangle_id", samples=n, read=["vis"])
    got = sample_ids(frame, n)
    # layer 1 + s is the raster of vertices moved by (sample position - pixel centre)
    for s, shift in enumerate(np.asarray(S.PATTERNS[n]) - S.CENTRE):
        ref = rasterize(clip_of(tris), W, H, shift=tuple(shift)).ids
        assert np.array_equal(got[s], ref), f"sample {s}: {(got[s] != ref).sum()} pixels differ"
    assert np.array_equal(frame.triangle_id, rasterize(clip_of(tris), W, H).ids)


@pytest.mark.parametrize("n, bound", [(1, 0.2), (4, 0.075), (8, 0.05), (16, 0.025)])
def test_coverage_against_the_exact_area(renderer, n, bound):
    """Random triangles, and a 40-gon drawn as a fan: the coverage output's mean error over
    edge pixels is the sample pattern's (evaluated in NumPy on the same snapped vertices)
    and within the standard patterns' (0.19 one sample, 0.07 Vulkan's 4, 0.02 a 4 x 4 grid);
    pixels the shape covers whole have coverage 1, and the fan's inner edges leave no gap."""
    size, cell = 128, 32
    rng = np.random.default_rng(11)
    tris, pix = pixel_tris(rng, 16, cell, size // cell, size, size)
    exact = sum(polygon_coverage(p, size, size) for p in pix)
    pattern = sum(sample_coverage(p, size, size, S.offsets(n)) for p in pix)
    got = renderer.render(soup_scene(tris), ndc_camera(size, size), "coverage", samples=n).coverage
    edge = (exact > 1e-9) & (exact < 1 - 1e-9)
    err = np.abs(got - exact)[edge].mean()
    assert abs(err - np.abs(pattern - exact)[edge].mean()) < 0.01
    assert err < bound
    assert np.all(got[exact >= 1 - 1e-12] == 1) and np.all(got[exact == 0] == 0)

    angles = np.linspace(0, 2 * np.pi, 41)[:-1] + 0.1
    ring = np.stack([64 + 50 * np.cos(angles), 64 + 47 * np.sin(angles)], -1)
    ring = np.round(ring * 1024) / 1024
    ndc = np.stack([2 * ring[:, 0] / size - 1, 1 - 2 * ring[:, 1] / size, np.full(40, 0.5)], -1)
    fan = np.array([[ndc[0], ndc[i], ndc[i + 1]] for i in range(1, 39)])
    cov = renderer.render(soup_scene(fan), ndc_camera(size, size), "coverage", samples=n).coverage
    poly = snap(ndc[:, :2], size, size) / 256.0
    exact = polygon_coverage(poly, size, size)
    edge = (exact > 1e-9) & (exact < 1 - 1e-9)
    assert np.abs(cov - exact)[edge].mean() < bound
    assert np.all(cov[exact >= 1 - 1e-12] == 1)


@pytest.mark.parametrize("n", [4, 8])
def test_colour_is_the_box_filter_of_the_samples_in_linear_radiance(renderer, n):
    """Overlapping self-lit triangles over an opaque grey background: each pixel's linear
    colour is the mean of its samples' colours (background's included), within float
    rounding, and the sRGB colour is its encoding to the level."""
    rng = np.random.default_rng(5)
    tris = random_tris(rng, 40, -10, 110, W, H)
    colours = rng.uniform(0.05, 1.0, (40, 3))
    bg = np.array([0.5, 0.5, 0.5, 1.0])
    scene = emissive_scene(tris, colours, tuple(bg))
    frame = renderer.render(scene, ndc_camera(W, H), ("color", "color_linear", "triangle_id"), samples=n,
                            read=["vis"])
    ids = sample_ids(frame, n)
    stored = np.round(bg[:3] * 255) / 255                # the background is stored as sRGB bytes
    bg_linear = ((stored + 0.055) / 1.055) ** 2.4
    per_sample = np.where(ids[..., None] >= 0, colours[np.maximum(ids, 0)], bg_linear)
    want = per_sample.mean(0)
    np.testing.assert_allclose(frame.color_linear[..., :3], want, atol=2e-6)
    assert np.all(frame.color_linear[..., 3] == 1) and np.all(frame.color[..., 3] == 255)
    assert np.abs(frame.color[..., :3].astype(int) - srgb_encode(want)).max() <= 1
    assert ((ids != ids[:1]).any(0)).sum() > 500       # many edge pixels were resolved


def test_alpha_is_the_coverage_over_a_transparent_background(renderer):
    rng = np.random.default_rng(2)
    tris, _ = pixel_tris(rng, 6, 32, 3, W, H)
    scene = emissive_scene(tris, np.full((6, 3), 0.6))
    frame = renderer.render(scene, ndc_camera(W, H), ("color", "color_linear", "coverage"), samples=4)
    cov = frame.coverage
    assert set(np.unique(cov)) == {0, 0.25, 0.5, 0.75, 1}
    np.testing.assert_array_equal(frame.color[..., 3], np.round(255 * cov).astype(np.uint8))
    np.testing.assert_array_equal(frame.color_linear[..., 3], cov)
    # straight colour: every covered pixel shows the triangle's own colour, however little it covers
    covered = cov > 0
    np.testing.assert_allclose(frame.color_linear[covered][:, :3], 0.6, rtol=1e-6)
    assert np.all(frame.color[~covered] == 0)


def lit_scene() -> tuple[wr.Scene, wr.Camera]:
    import trimesh

    scene = wr.Scene(background=(1.0, 1.0, 1.0, 1.0))
    sphere = wr.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=2))
    scene.add(sphere, wr.Material(color=(0.8, 0.3, 0.2)))
    scene.add(sphere, wr.Material(color=(0.2, 0.5, 0.9), shading="flat"), wr.translate(1.2, 0.4, -1.0))
    scene.add(wr.DirectionalLight(direction=(-0.4, -0.7, -0.6)))
    scene.add(wr.AmbientLight(intensity=0.2))
    cam = wr.Camera.look_at(eye=(0, 0.5, 4.5), target=(0.5, 0.2, -0.4), width=W, height=H, fov_y=40)
    return scene, cam


@pytest.mark.parametrize("n", [4, 16])
def test_aovs_are_the_pixel_centres_and_interior_pixels_unchanged(renderer, n):
    """Depth, normal and ids equal the one-sample frame's; pixels whose samples all show the
    triangle of their centre keep the one-sample colour byte for byte; silhouette pixels of
    the red sphere over white lie between the sphere's colour and white."""
    scene, cam = lit_scene()
    outputs = ("color", "depth", "normal", "triangle_id", "instance_id")
    one = renderer.render(scene, cam, outputs)
    many = renderer.render(scene, cam, outputs, samples=n, read=["vis"])
    for name in outputs[1:]:
        np.testing.assert_array_equal(getattr(many, name), getattr(one, name), err_msg=name)
    ids = sample_ids(many, n)
    centre = layer_ids(many, n)[0]
    interior = (ids == centre).all(0)
    np.testing.assert_array_equal(many.color[interior], one.color[interior])
    assert (~interior).sum() > 100
    silhouette = ~interior & (one.instance_id == 0) & (ids == -1).any(0) & (ids >= 0).any(0)
    got, sphere = many.color[silhouette].astype(int), one.color[silhouette].astype(int)
    assert silhouette.sum() > 20
    assert np.all(got[:, :3] >= sphere[:, :3] - 1)      # lighter than the sphere: white mixed in


def test_samples_one_is_the_one_sample_frame_and_runs_no_sample_pass(renderer):
    scene, cam = lit_scene()
    default = renderer.render(scene, cam)
    one = renderer.render(scene, cam, samples=1)
    for name in default.outputs:
        np.testing.assert_array_equal(getattr(one, name), getattr(default, name))
    assert not [k for k in one.timings if k.startswith(("sample ", "edges", "resolve"))]


def test_the_same_bytes_every_time_and_on_the_32_bit_path(renderer, renderer32):
    scene, cam = lit_scene()
    outputs = ("color", "color_linear", "coverage", "triangle_id")
    a = renderer.render(scene, cam, outputs, samples=8)
    b = renderer.render(scene, cam, outputs, samples=8)
    c = renderer32.render(scene, cam, outputs, samples=8)
    for name in outputs:
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes() == getattr(c, name).tobytes(), name


@pytest.mark.parametrize("bad", [0, 2, 3, 32, 4.0, True, "4", None])
def test_unsupported_sample_counts_are_refused_naming_the_supported(renderer, bad):
    scene, cam = lit_scene()
    with pytest.raises(ValueError, match=r"samples must be one of \(1, 4, 8, 16\)"):
        renderer.render(scene, cam, samples=bad)


def test_sample_layers_past_the_binding_limit_render_in_bands(renderer):
    """16 samples of a frame whose visibility layers pass the binding limit (made small here)
    render as bands of rows (wgraster/bands.py), with the unsplit frame's coverage."""
    scene, cam = lit_scene()
    whole = renderer.render(scene, cam, ("color", "coverage"), samples=16)
    limit = renderer.pool.max_binding
    renderer.pool.max_binding = 8 * 17 * W * 24          # 24 rows of 17 layers
    try:
        split = renderer.render(scene, cam, ("color", "coverage"), samples=16)
    finally:
        renderer.pool.max_binding = limit
    assert split.meta["bands"] == 4 and split.coverage.shape == (H, W)
    assert np.abs(split.coverage - whole.coverage).mean() < 0.01
    assert np.abs(split.color.astype(int) - whole.color).mean() < 0.5


def test_batch_jobs_take_samples(renderer, tmp_path):
    """A job's ``samples`` (Job, job file, orbit --samples) renders its colour anti-aliased,
    its ids exactly as with one sample, and is part of the job's hash."""
    import json

    import trimesh

    from wgraster import batch
    from wgraster.cli import main

    mesh = tmp_path / "box.ply"
    trimesh.creation.box().export(mesh)
    spec = {"azimuth": 30, "elevation": 20, "width": 48, "height": 40}
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text("\n".join(json.dumps({"id": f"s{n}", "scene": str(mesh), "camera": spec, "samples": n,
                                          "outputs": ["color", "triangle_id"]}) for n in (1, 4))
                    + "\n" + json.dumps({"id": "bad", "scene": str(mesh), "camera": spec, "samples": 3}) + "\n")
    read, errors = batch.read_jobs(jobs)
    assert [j.samples for j in read] == [1, 4]
    assert len(errors) == 1 and "job bad: samples must be one of (1, 4, 8, 16)" in errors[0].error
    assert batch.job_hash(read[0], "x", ("color",), False) != batch.job_hash(read[1], "x", ("color",), False)
    result = wr.render_many(read, tmp_path / "out", workers=0, progress=False)
    assert result.done == ["s1", "s4"]
    one, four = (iio.imread(tmp_path / "out" / f"s{n}" / "color.png") for n in (1, 4))
    assert np.array_equal(np.load(tmp_path / "out" / "s1" / "triangle_id.npy"),
                          np.load(tmp_path / "out" / "s4" / "triangle_id.npy"))
    assert (one != four).any(-1).sum() > 20 and len(np.unique(four[..., :3].reshape(-1, 3), axis=0)) > \
        len(np.unique(one[..., :3].reshape(-1, 3), axis=0))
    assert main(["orbit", str(mesh), "--out", str(tmp_path / "orbit"), "--views", "2", "--size", "48x40",
                 "--samples", "4", "--workers", "0", "--outputs", "color"]) == 0
    assert main(["orbit", str(mesh), "--out", str(tmp_path / "orbit2"), "--samples", "2"]) == 2
