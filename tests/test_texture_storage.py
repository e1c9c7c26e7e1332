"""Texture storage (wgraster/texture.py, packing.pack_textures, wgsl/shared/texture.wgsl):

* the mip chain is the box filter it always was (the dense-matrix formula of earlier
  versions, kept here as the reference), built per axis from strided slices;
* 8-bit images are stored as 8-bit texels (one u32 each) whose level 0 decodes, on the host
  and in the shader, to exactly the linear float32 values earlier versions stored; their mips
  are the linear box filter rounded to the nearest byte (in sRGB space for colour);
* half and single floats decode to themselves; texels are filtered after decoding;
* sizes are checked up front; a 4,096^2 8-bit texture, and several 2,048^2 ones, render
  within lavapipe's 128 MiB storage binding.
"""

from __future__ import annotations

import numpy as np
import pytest

import wgraster as wr
from wgraster import layouts, packing
from wgraster import texture as tx
from wgraster.texture import SRGB8_TABLE, UNORM8_TABLE, srgb_to_linear, texel_layout

AMBIENT = wr.AmbientLight((1.0, 1.0, 1.0), 1.0)


# ---- references ---------------------------------------------------------------------------------

def dense_box_weights(n: int) -> np.ndarray:
    """The (m, n) matrix taking n texels to m = max(1, n // 2): output i averages the input
    span [i n / m, (i + 1) n / m), partial texels by their overlap (earlier versions' code)."""
    m = max(1, n // 2)
    edges = np.arange(m + 1) * (n / m)
    lo, hi = edges[:-1, None], edges[1:, None]
    k = np.arange(n)[None, :]
    overlap = np.clip(np.minimum(hi, k + 1) - np.maximum(lo, k), 0, None)
    return overlap / overlap.sum(1, keepdims=True)


def dense_mips(level0: np.ndarray) -> list[np.ndarray]:
    """float32 levels, each the dense box filter (float64) of the one before, down to 1 x 1."""
    levels = [level0.astype(np.float32)]
    while max(levels[-1].shape[:2]) > 1:
        img = levels[-1].astype(np.float64)
        if img.shape[0] > 1:
            img = np.tensordot(dense_box_weights(img.shape[0]), img, axes=(1, 0))
        if img.shape[1] > 1:
            img = np.moveaxis(np.tensordot(dense_box_weights(img.shape[1]), img, axes=(1, 1)), 0, 1)
        levels.append(img.astype(np.float32))
    return levels


def old_linear(a: np.ndarray, srgb: bool) -> np.ndarray:
    """What earlier versions stored as level 0: float32 linear RGBA of the image."""
    f = a.astype(np.float64) / 255 if a.dtype == np.uint8 else a.astype(np.float64)
    if f.ndim == 2:
        f = f[..., None]
    if f.shape[2] == 1:
        f = np.repeat(f, 3, axis=2)
    elif f.shape[2] == 2:
        f = np.concatenate([f[..., :1].repeat(3, 2), f[..., 1:]], 2)
    if f.shape[2] == 3:
        f = np.concatenate([f, np.ones(f.shape[:2] + (1,))], 2)
    if srgb:
        f[..., :3] = srgb_to_linear(np.clip(f[..., :3], 0, 1))
    return f.astype(np.float32)


def srgb_encode(x: np.ndarray) -> np.ndarray:
    x = np.clip(np.asarray(x, np.float64), 0, 1)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


# ---- rendering a texture texel for texel --------------------------------------------------------

def quad() -> wr.Mesh:
    """[-1, 1]^2 of the plane z = 0 facing +z, uv = ((x + 1) / 2, (y + 1) / 2)."""
    xy = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    return wr.Mesh.from_arrays(np.c_[xy, np.zeros(4)], [[0, 1, 2], [0, 2, 3]],
                               normals=np.tile([0.0, 0.0, 1.0], (4, 1)), uvs=(xy + 1) / 2)


def show(renderer, textures: list[wr.Texture], size: int) -> np.ndarray:
    """Linear rgb of ``textures[0]`` seen from above, filling a size^2 image (ka = 1 under
    ambient 1, so the linear colour is the texture's: pixel (y, x) at uv ((x + .5) / size,
    1 - (y + .5) / size)); the other textures ride along as the material's other maps."""
    maps = dict(zip(("texture", "specular_map", "bump_map", "normal_map")[:len(textures)], textures, strict=True))
    if "bump_map" in maps:
        maps["bump_strength"] = 0.0
    scene = wr.Scene()
    scene.add(quad(), wr.Material(color=(1.0, 1.0, 1.0), ka=1.0, kd=0.0, ks=0.0, **maps))
    scene.add(AMBIENT)
    cam = wr.Camera.orthographic_look_at((0.0, 0.0, 5.0), (0, 0, 0), (0, 1, 0), height_extent=2.0,
                                         width=size, height=size)
    frame = renderer.render(scene, cam, outputs=("color_linear", "triangle_id"))
    assert np.all(frame.triangle_id >= 0)
    return frame.color_linear[..., :3]


def texel_grid(img: np.ndarray, size: int) -> np.ndarray:
    """The image's texel at every pixel of ``show`` (size a multiple of its sides)."""
    h, w = img.shape[:2]
    return img.repeat(size // h, 0).repeat(size // w, 1)


# ---- the mip chain ------------------------------------------------------------------------------

@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (2, 3), (5, 7), (64, 64), (48, 20), (129, 66), (255, 256),
                                   pytest.param((2048, 2048), marks=pytest.mark.slow)], ids=lambda s: f"{s[0]}x{s[1]}")
def test_mip_chain_equals_the_dense_box_filter(shape):
    """Odd, even and non-square sizes: every level of a float texture equals the dense
    overlap-weighted box filter of the level before (float64, as earlier versions computed
    it) within 1e-6, level sizes halving with floor down to 1 x 1."""
    img = np.random.default_rng(shape[0] * 7 + shape[1]).random(shape + (4,), dtype=np.float32)
    t = wr.Texture(img, srgb=False)
    assert t.format == "rgba32f" and t.texel_format == tx.TEXELS_RGBA32F
    want = dense_mips(img)
    assert len(t.levels) == len(want)
    for k, (got, ref) in enumerate(zip(t.levels, want, strict=True)):
        assert got.dtype == np.float32 and got.shape == ref.shape == (max(1, shape[0] >> k), max(1, shape[1] >> k), 4)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-6, err_msg=f"level {k}")


@pytest.mark.parametrize("shape", [(6, 10), (37, 64), (129, 66)], ids=lambda s: f"{s[0]}x{s[1]}")
def test_8bit_mips_are_the_linear_box_filter_rounded_to_bytes(shape):
    """uint8 sRGB and linear images: every mip byte is the nearest byte (in sRGB space for
    colour, linear for alpha and data maps) to the dense box filter of the decoded level 0,
    so it is within half a step of it (1e-6 slack for float rounding)."""
    img = np.random.default_rng(shape[0]).integers(0, 256, shape + (4,), dtype=np.uint8)
    for srgb in (True, False):
        t = wr.Texture(img, srgb=srgb)
        assert t.format == "rgba8" and t.texel_format == (tx.TEXELS_SRGB8 if srgb else tx.TEXELS_UNORM8)
        want = dense_mips(old_linear(img, srgb))
        assert len(t.levels) == len(want)
        for k, (got, ref) in enumerate(zip(t.levels, want, strict=True)):
            assert got.dtype == np.uint8 and got.shape == ref.shape
            ref = ref.astype(np.float64)
            if srgb:
                ref[..., :3] = srgb_encode(ref[..., :3])
            assert np.abs(got - ref * 255).max() <= 0.5 + 1e-6 * 255, (srgb, k)


def test_8bit_level0_decodes_exactly_to_the_old_linear_values():
    """uint8 grey, grey + alpha, rgb and rgba images, sRGB or not: level 0 holds the bytes as
    given (grey copied to rgb, alpha 255 where there is none) and decodes to exactly the float32
    linear values earlier versions stored; the image is copied, not kept."""
    rng = np.random.default_rng(3)
    for channels in (None, 2, 3, 4):
        img = rng.integers(0, 256, (16, 20) if channels is None else (16, 20, channels), dtype=np.uint8)
        img.flat[:256] = np.arange(256)
        for srgb in (True, False):
            t = wr.Texture(img, srgb=srgb, filter="nearest")
            want = old_linear(img, srgb)
            np.testing.assert_array_equal(t.linear(0), want)
            assert t.linear(0).dtype == np.float32 and len(t.levels) == 1
            np.testing.assert_array_equal(t.levels[0], np.rint(old_linear(img, False) * 255).astype(np.uint8))
            assert not np.shares_memory(t.levels[0], img)
    assert SRGB8_TABLE[128] == np.float32(srgb_to_linear(128 / 255)) and UNORM8_TABLE[255] == 1.0


def test_formats_chosen_converted_and_refused():
    """float16 images are stored as half floats, other non-8-bit ones as float32 (both decode
    to the exact values given); format= converts: rgba16f rounds to half floats (refusing
    |values| > 65504), rgba8 rounds to the nearest byte (refusing values outside 0..1 that
    clipping would change, i.e. other than sRGB colour); unknown formats are refused."""
    rng = np.random.default_rng(5)
    half = (rng.standard_normal((4, 6, 4)) * 100).astype(np.float16)
    t = wr.Texture(half, srgb=False)
    assert (t.format, t.texel_format, t.levels[0].dtype) == ("rgba16f", tx.TEXELS_RGBA16F, np.float16)
    np.testing.assert_array_equal(t.linear(0), half.astype(np.float32))
    u16 = rng.integers(0, 65536, (4, 6), dtype=np.uint16)
    t = wr.Texture(u16, srgb=False)
    assert t.format == "rgba32f"
    np.testing.assert_array_equal(t.linear(0)[..., 0], (u16 / 65535).astype(np.float32))
    f = rng.random((8, 8, 3))
    t = wr.Texture(f, srgb=False, format="rgba16f")
    np.testing.assert_array_equal(t.levels[0][..., :3], f.astype(np.float32).astype(np.float16))
    assert t.nbytes == sum(8 * max(1, 8 >> k) ** 2 for k in range(4))
    t = wr.Texture(f, srgb=False, format="rgba8")
    np.testing.assert_array_equal(t.levels[0][..., :3], np.rint(f * 255))
    t = wr.Texture(f * 2 - 0.5, format="rgba8")              # sRGB colour is clipped to 0..1, as always
    want = SRGB8_TABLE[np.rint(np.clip(f * 2 - 0.5, 0, 1) * 255).astype(int)]
    np.testing.assert_array_equal(t.linear(0)[..., :3], want)
    with pytest.raises(ValueError, match=r"rgba8' stores values in 0\.\.1; this texture has -0\.5\.\.1"):
        wr.Texture(np.array([[-0.5, 0.25]]), srgb=False, format="rgba8")
    with pytest.raises(ValueError, match=r"rgba16f.*65504.*rgba32f"):
        wr.Texture(np.full((2, 2), 1e5), srgb=False, format="rgba16f")
    with pytest.raises(ValueError, match="format must be one of"):
        wr.Texture(f, format="rgb8")
    with pytest.raises(ValueError, match="NaN or inf"):
        wr.Texture(np.full((2, 2), 1e39), srgb=False)


def test_size_is_refused_up_front_with_the_size_and_the_limit():
    with pytest.raises(ValueError, match=r"5 x 4097 px: at most 4096 px per side"):
        wr.Texture(np.zeros((4097, 5), np.uint8))
    with pytest.raises(ValueError, match=r"4100 x 3 px"):
        wr.Texture(np.zeros((3, 4100, 3)))


# ---- packing ------------------------------------------------------------------------------------

def test_pack_textures_lays_out_words_by_format():
    """texels[] opens with the table of sRGB bytes, then each texture on a 16-byte boundary:
    rgba8 one word per texel (r in the low byte), rgba16f two (r | g << 16, b | a << 16),
    rgba32f four; TextureInfo records the first word, the format and the level count; levels
    edited to another dtype or shape are refused, not packed as garbage."""
    rng = np.random.default_rng(11)
    b8 = rng.integers(0, 256, (3, 5, 4), dtype=np.uint8)
    f16 = rng.random((3, 3, 4)).astype(np.float16)
    f32 = rng.random((2, 2, 4)).astype(np.float32)
    ts = [wr.Texture(b8, filter="nearest"), wr.Texture(f16, srgb=False), wr.Texture(f32, srgb=False, filter="bilinear")]
    words, texels = packing.pack_textures(ts)
    info = words.view(layouts.TextureInfo)
    offsets, total = texel_layout(ts)
    assert offsets == [256, 272, 292] and total == 308 == len(texels)   # 15 words padded to 16; 18 + 2; 16
    assert list(info["offset"]) == offsets
    assert list(info["texel_format"]) == [tx.TEXELS_SRGB8, tx.TEXELS_RGBA16F, tx.TEXELS_RGBA32F]
    assert info["mode"][:, 2].tolist() == [1, 2, 1] and info["size"].tolist() == [[5, 3], [3, 3], [2, 2]]
    np.testing.assert_array_equal(texels[tx.LUT_SRGB8:tx.LUT_SRGB8 + 256].view(np.float32), SRGB8_TABLE)
    b = b8.reshape(-1, 4).astype(np.uint32)
    np.testing.assert_array_equal(texels[256:271], b[:, 0] | b[:, 1] << 8 | b[:, 2] << 16 | b[:, 3] << 24)
    h = f16.reshape(-1, 4).view(np.uint16).astype(np.uint32)
    np.testing.assert_array_equal(texels[272:290].reshape(-1, 2),
                                  np.c_[h[:, 0] | h[:, 1] << 16, h[:, 2] | h[:, 3] << 16])
    np.testing.assert_array_equal(texels[290:292].view(np.float16), ts[1].levels[1].ravel())
    np.testing.assert_array_equal(texels[292:308].view(np.float32), f32.ravel())
    assert texels[271] == 0
    ts[0].levels[0] = ts[0].levels[0].astype(np.float64)
    with pytest.raises(ValueError, match=r"level 0 is float64 \(3, 5, 4\); a rgba8 texture of 5 x 3 px needs uint8"):
        packing.pack_textures(ts)


# ---- in the shader ------------------------------------------------------------------------------

# texel words that are NaN, infinite or subnormal as float32 (texels[] is array<vec4f> in WGSL):
# the shader must get their bits through unchanged
ODD_WORDS = [0xFFFFFFFF, 0x7FC00000, 0x7F800001, 0x7F800000, 0xFF800000, 0x00000001, 0x80000000, 0x007FFFFF]


def test_8bit_texels_decode_in_the_shader_to_the_host_values(renderer):
    """A 16 x 16 texture of every byte value in r, g and b (and texels whose words are NaN,
    infinite or subnormal as floats), nearest, 64^2 pixels: every pixel's linear colour is
    exactly its texel's value in the old float32 storage, sRGB or linear."""
    k = np.arange(256)
    img = np.stack([k, (k * 37 + 11) % 256, (k * 101 + 5) % 256, (k * 53) % 256], -1).astype(np.uint8)
    img[:len(ODD_WORDS)] = np.array(ODD_WORDS, "<u4").view(np.uint8).reshape(-1, 4)
    img = img.reshape(16, 16, 4)
    for srgb in (True, False):
        t = wr.Texture(img, srgb=srgb, filter="nearest")
        got = show(renderer, [t], 64)
        np.testing.assert_array_equal(got, texel_grid(old_linear(img, srgb)[..., :3], 64))


def test_half_and_float_texels_decode_in_the_shader_to_themselves(renderer):
    """rgba16f texels (normal, subnormal and the largest half values) and rgba32f texels,
    nearest, with maps of the other formats on the same material: the linear colour is exactly
    the stored value."""
    rng = np.random.default_rng(2)
    values = rng.random((8, 8, 3)) * np.array([1.0, 100.0, 1e-3])
    values[0, :4] = [[2.0 ** -24, 2.0 ** -15, 65504.0], [6.1e-5, 0.0, 1.0], [1e-7, 3e-6, 0.5], [1024.0, 2049.0, 7.0]]
    for fmt, dtype in (("rgba16f", np.float16), ("rgba32f", np.float32)):
        t = wr.Texture(values, srgb=False, filter="nearest", format=fmt)
        assert t.levels[0].dtype == dtype
        other = "rgba16f" if fmt == "rgba32f" else "rgba32f"
        others = [wr.Texture(np.full((4, 4), 200, np.uint8)), wr.Texture(values[..., 0], srgb=False, format=other)]
        got = show(renderer, [t, *others], 64)
        np.testing.assert_array_equal(got, texel_grid(values.astype(dtype).astype(np.float32), 64))


def test_8bit_srgb_texels_are_filtered_after_decoding(renderer):
    """Bilinear between sRGB bytes 0 and 255 (clamped 2 x 1 texture): the linear colour is the
    bilinear mix of the linear values 0 and 1 (within 1e-5), not the decoding of mixed bytes
    (which at the midpoint would be 0.21, not 0.5)."""
    img = np.array([[[0, 0, 0], [255, 255, 255]]], np.uint8)
    got = show(renderer, [wr.Texture(img, wrap="clamp", filter="bilinear")], 64)
    u = (np.arange(64) + 0.5) / 64
    want = np.clip(u * 2 - 0.5, 0, 1)                       # texel centres at u = 0.25, 0.75
    np.testing.assert_allclose(got, np.broadcast_to(want[None, :, None], got.shape), atol=1e-5)
    assert np.abs(got[:, 31:33] - 0.5).max() < 0.02


def quadrant_image(n: int) -> tuple[np.ndarray, np.ndarray]:
    """n^2 uint8 rgb whose four quadrants are four colours (and the colours, top-left,
    top-right, bottom-left, bottom-right)."""
    colours = np.array([[200, 30, 10], [10, 180, 40], [20, 60, 230], [250, 250, 120]], np.uint8)
    img = np.empty((n, n, 3), np.uint8)
    h = n // 2
    img[:h, :h], img[:h, h:], img[h:, :h], img[h:, h:] = colours
    return img, colours


@pytest.mark.parametrize("n", [1024, pytest.param(4096, marks=pytest.mark.slow)])
def test_large_8bit_texture_renders_trilinear(renderer, n):
    """An n^2 uint8 sRGB texture (4,096^2: 85 MiB with mips, which float32 storage (341 MiB)
    could not bind on lavapipe), trilinear on a 64^2 image (LOD log2(n / 64)): the linear
    colour away from the quadrant borders is each quadrant's decoded colour (relative 1e-6:
    the mips of a uniform region hold its byte)."""
    img, colours = quadrant_image(n)
    t = wr.Texture(img)
    assert t.nbytes == 4 * sum(max(1, n >> k) ** 2 for k in range(len(t.levels)))
    got = show(renderer, [t], 64)
    want = SRGB8_TABLE[colours]
    for (r, c), colour in zip(((0, 0), (0, 1), (1, 0), (1, 1)), want, strict=True):
        block = got[r * 32 + 2:r * 32 + 30, c * 32 + 2:c * 32 + 30]
        np.testing.assert_allclose(block, np.broadcast_to(colour, block.shape), rtol=1e-6)


@pytest.mark.slow
def test_several_2048_textures_fit_one_scene(renderer):
    """Four 2,048^2 uint8 maps on one material (64 MiB as 8-bit texels; 256 MiB as float32,
    over lavapipe's 128 MiB binding) render: the colour map, nearest, shows its texels exactly."""
    img, colours = quadrant_image(2048)
    data = np.full((2048, 2048, 3), 128, np.uint8)     # specular 0.5, flat bump, normal (0, 0, 1)
    data[..., 2] = 255
    maps = [wr.Texture(img, filter="nearest")] + [wr.Texture(data, srgb=False, filter="bilinear") for _ in range(3)]
    assert texel_layout(maps)[1] * 4 == 256 * 4 + 4 * 2048 ** 2 * 4
    got = show(renderer, maps, 32)
    np.testing.assert_array_equal(got, texel_grid(SRGB8_TABLE[colours].reshape(2, 2, 3), 32))
