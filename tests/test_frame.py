"""Frame: its short repr, the notebook PNG, image formats with and without alpha, and the
scale of depth_mm.png (millimetres unless the frame's depths need a coarser step)."""

from __future__ import annotations

import io
import json
import warnings

import imageio.v3 as iio
import numpy as np
import pytest
import trimesh

import wgraster as wr
from wgraster.frame import depth_steps, image_format

W, H = 8, 6


def _frame(depth: np.ndarray | None = None, **outputs) -> wr.Frame:
    """A frame of made-up outputs (no render), with the meta and timings a render gives."""
    cam = wr.Camera.look_at(eye=(0, 0, 5), width=W, height=H)
    return wr.Frame(camera=cam, depth=depth, **outputs, timings={"shade": 1.0, "total": 12.34},
                    meta={"device": "llvmpipe (LLVM 15.0.6, 256 bits)", "width": W, "height": H})


def _color() -> np.ndarray:
    rgba = np.random.default_rng(1).integers(0, 256, (H, W, 4), dtype=np.uint8)
    rgba[0, 0, 3] = 0   # one transparent pixel
    return rgba


def test_repr_is_one_short_line():
    f = _frame(color=_color(), depth=np.full((H, W), 2.0, np.float32))
    assert repr(f) == "Frame(8x6, outputs=[color, depth], device=llvmpipe, total=12.3 ms)"
    bare = wr.Frame(camera=f.camera)
    assert repr(bare) == "Frame(8x6, outputs=[])"


def test_repr_of_a_rendered_frame(renderer):
    scene = wr.Scene()
    scene.add(wr.Mesh.from_trimesh(trimesh.creation.box()))
    f = renderer.render(scene, wr.Camera.look_at(eye=(2, 2, 3), width=32, height=24))
    text = repr(f)
    assert len(text) < 150 and "\n" not in text, text
    assert text.startswith("Frame(32x24, outputs=[color, depth, normal, triangle_id, instance_id], device=")
    assert text.endswith(f"total={f.timings['total']:.1f} ms)")


def test_repr_png_is_the_colour_image():
    color = _color()
    png = _frame(color=color)._repr_png_()
    assert png.startswith(b"\x89PNG\r\n\x1a\n")
    assert np.array_equal(iio.imread(io.BytesIO(png)), color)
    assert _frame(depth=np.ones((H, W), np.float32))._repr_png_() is None


def test_save_jpeg_drops_alpha(tmp_path):
    """JPEG has no alpha channel: the RGB channels are written and alpha dropped, not
    composited over anything (transparent pixels keep their colour)."""
    color = np.zeros((H, W, 4), np.uint8)
    color[..., :3] = (200, 100, 50)
    color[..., 3] = np.arange(H * W).reshape(H, W) % 3 * 127   # 0, 127, 254
    _frame(color=color).save(tmp_path / "x.jpg")
    img = iio.imread(tmp_path / "x.jpg")
    assert img.shape == (H, W, 3) and img.dtype == np.uint8
    assert np.abs(img.astype(int) - (200, 100, 50)).max() <= 3   # JPEG is lossy, a flat colour hardly
    assert image_format("a.JPG") == ("JPEG", False) and image_format("a.png") == ("PNG", True)


@pytest.mark.parametrize("ext", [".png", ".tif", ".webp"])
def test_save_formats_with_alpha_keep_it(tmp_path, ext):
    color = _color()
    path = tmp_path / f"x{ext}"
    _frame(color=color).save(path)
    if ext == ".webp":   # lossy by default; alpha survives
        assert iio.imread(path).shape == (H, W, 4)
    else:
        assert np.array_equal(iio.imread(path), color)


@pytest.mark.parametrize("name, message", [("noext", "no file extension"), ("x.exr", "cannot write images"),
                                           ("x.bufr", "cannot write images"), ("x.npy", "cannot write images")])
def test_save_checks_the_format_before_writing(tmp_path, name, message):
    with pytest.raises(ValueError, match=message):
        _frame(color=_color()).save(tmp_path / name)
    assert list(tmp_path.iterdir()) == []   # not even an empty file


def test_depth_png_stays_millimetres_for_near_scenes(tmp_path):
    depth = np.array([[0.25, 65.535, np.inf, 1.0005]], np.float32)
    steps, scale = depth_steps(depth)
    assert scale == 0.001 and steps.tolist() == [[250, 65535, 0, np.round(np.float32(1.0005) * 1000)]]


def test_depth_png_scale_fits_far_depths(tmp_path):
    """A scan in millimetres (depths of hundreds to thousands of units) used to give an
    all-zero depth_mm.png; now the step grows by powers of ten until the farthest depth fits,
    and meta.json says which."""
    depth = np.full((H, W), np.inf, np.float32)
    depth[1:4, 2:6] = np.linspace(300.0, 2500.0, 12, dtype=np.float32).reshape(3, 4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")   # nothing is clipped: no warning
        _frame(depth=depth).save_outputs(tmp_path)
    png = iio.imread(tmp_path / "depth_mm.png")
    scale = json.loads((tmp_path / "meta.json").read_text())["depth_scale"]
    assert scale == 0.1 and png.dtype == np.uint16
    hit = np.isfinite(depth)
    assert (png[~hit] == 0).all() and (png[hit] > 0).all()
    np.testing.assert_allclose(png[hit] * scale, depth[hit], atol=scale / 2 + 1e-6)
    assert png.max() == 25000


def test_depth_png_explicit_scale_and_clipping_warning(tmp_path):
    depth = np.full((H, W), 2.0, np.float32)
    depth[0, 0], depth[0, 1], depth[0, 2] = 70.0, 1e-5, np.inf
    with pytest.warns(UserWarning, match=r"2 depths .* do not fit depth_mm.png at depth_scale=0.001"):
        _frame(depth=depth).save_outputs(tmp_path, depth_scale=0.001)
    png = iio.imread(tmp_path / "depth_mm.png")
    assert png[0, 0] == 0 and png[0, 1] == 0 and png[0, 2] == 0 and (png[1:] == 2000).all()
    assert json.loads((tmp_path / "meta.json").read_text())["depth_scale"] == 0.001
    with pytest.warns(UserWarning, match="1 depths"):   # 1e-5 is still below half a step
        _frame(depth=depth).save_outputs(tmp_path / "half", depth_scale=0.5)
    assert iio.imread(tmp_path / "half" / "depth_mm.png")[0, 0] == 140
    for bad in (0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="depth_scale must be a positive number"):
            _frame(depth=depth).save_outputs(tmp_path / "bad", depth_scale=bad)
