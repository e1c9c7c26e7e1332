"""Textures: images (numpy arrays or files) turned into mip chains for the shade pass's own
sampler (wgsl/shared/texture.wgsl), stored compactly: 8-bit images as one u32 per texel (sRGB
bytes decoded in the shader through a table of the host's float32 values, linear bytes as
k / 255), others as linear half or single floats."""

from __future__ import annotations

import itertools
import os
from collections.abc import Iterator, Sequence
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

WRAPS = ("repeat", "clamp", "mirror")
FILTERS = ("nearest", "bilinear", "trilinear")
FORMATS = ("rgba8", "rgba16f", "rgba32f")
MAX_SIZE = 4096
# TextureInfo.texel_format: how each texel of a texture is stored in texels[] (as texture.wgsl)
TEXELS_RGBA32F = 0      # four float32 words, linear
TEXELS_RGBA16F = 1      # two words of pack2x16float, linear
TEXELS_UNORM8 = 2       # one word of four bytes, each k / 255
TEXELS_SRGB8 = 3        # one word; r, g, b bytes sRGB-encoded, alpha k / 255
# texels[] opens with the table of sRGB bytes' linear values (256 float32 words)
LUT_SRGB8 = 0
_FIRST_WORD = LUT_SRGB8 + 256
_STORED = {TEXELS_RGBA32F: np.dtype("<f4"), TEXELS_RGBA16F: np.dtype("<f2"), TEXELS_UNORM8: np.dtype(np.uint8),
           TEXELS_SRGB8: np.dtype(np.uint8)}
HALF_MAX = 65504.0      # the largest finite half float
_versions = itertools.count(1)


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


# float32 linear value of each byte, as earlier versions decoded k / 255 (linear: what the
# shader's correctly rounded division gives; sRGB: the shader's table)
UNORM8_TABLE = (np.arange(256) / 255).astype(np.float32)
SRGB8_TABLE = srgb_to_linear(np.arange(256) / 255).astype(np.float32)
# Encoding to the nearest sRGB byte (rounding in sRGB space): the linear values where it goes
# from k to k + 1 (then inf), and per bin of 1 / 4096 (narrower than the closest two edges,
# 1 / (255 * 12.92) apart, so a bin holds at most one) the byte at the bin's start.
_SRGB8_EDGES = np.append(srgb_to_linear((np.arange(255) + 0.5) / 255), np.inf)
_BINS = 4096
_SRGB8_BIN = np.searchsorted(_SRGB8_EDGES, np.arange(_BINS) / _BINS).astype(np.uint8)


def _halve(a: np.ndarray, axis: int, dtype: type) -> np.ndarray:
    """``a`` box-filtered along ``axis`` from n to m = n // 2 samples (n > 1), computed in
    ``dtype``: output i averages the input span [i n / m, (i + 1) n / m), partial texels by
    their overlap. That is texels 2i, 2i + 1 for even n; for odd n, 2i, 2i + 1, 2i + 2 weighted
    1 - i / m, 1, (i + 1) / m over n / m, so that every level covers the whole image."""
    n = a.shape[axis]
    m = n // 2
    a = np.moveaxis(a, axis, 0)
    if n % 2 == 0:
        out = np.add(a[0::2], a[1::2], dtype=dtype)
        out *= 0.5
    else:
        i = np.arange(m, dtype=dtype).reshape((m,) + (1,) * (a.ndim - 1))
        out = ((1 - i / m) * a[0:n - 1:2] + a[1::2] + ((i + 1) / m) * a[2::2]) / dtype(n / m)
    return np.moveaxis(out, 0, axis)


def _downsample(img: np.ndarray, dtype: type = np.float64) -> np.ndarray:
    """Next mip level of a float32 (H, W, 4) level, box-filtered in linear space; sizes halve
    with floor (as the shader's level_size), at least 1. In float64 each float32 output is the
    correctly rounded box filter of the level before; float32 (twice as fast) is as good for
    levels that are stored in 8 or 16 bits."""
    for axis in (0, 1):
        if img.shape[axis] > 1:
            img = _halve(img, axis, dtype)
    return img.astype(np.float32)


def _rgba(a: np.ndarray, one: float) -> np.ndarray:
    """(H, W, 1..4) as a new (H, W, 4) array: grey to rgb, alpha ``one`` where there is none."""
    out = np.empty(a.shape[:2] + (4,), a.dtype)
    out[..., :3] = a[..., :3] if a.shape[2] >= 3 else a[..., :1]
    out[..., 3] = a[..., a.shape[2] - 1] if a.shape[2] in (2, 4) else one
    return out


def _decode(stored: np.ndarray, code: int) -> np.ndarray:
    """Linear float32 RGBA of stored texels, as texture.wgsl decodes them."""
    if code == TEXELS_UNORM8:
        return UNORM8_TABLE[stored]
    if code == TEXELS_SRGB8:
        out = SRGB8_TABLE[stored]
        out[..., 3] = UNORM8_TABLE[stored[..., 3]]
        return out
    return stored.astype(np.float32)


def _encode(linear: np.ndarray, code: int) -> np.ndarray:
    """Linear float32 RGBA as stored texels: 8-bit ones rounded to the nearest byte (in sRGB
    space for sRGB colour)."""
    if code in (TEXELS_RGBA32F, TEXELS_RGBA16F):
        return linear.astype(_STORED[code])
    if code == TEXELS_UNORM8:
        return np.rint(np.clip(linear, 0, 1) * 255).astype(np.uint8)
    c = linear[..., :3]
    k = _SRGB8_BIN[np.clip(c * _BINS, 0, _BINS - 1).astype(np.intp)]
    out = np.empty(linear.shape, np.uint8)
    out[..., :3] = k + (c > _SRGB8_EDGES[k])
    out[..., 3] = np.rint(np.clip(linear[..., 3], 0, 1) * 255)
    return out


class Texture:
    """An image used by a material. ``srgb=True`` for colour images (decoded from sRGB to
    linear), ``False`` for data maps (heights, normals, specular strength). ``wrap``:
    repeat / clamp / mirror; ``filter``: nearest / bilinear / trilinear (mipmapped, level
    from the pixel's analytic uv derivatives). Row 0 of the image is the top, i.e. v = 1.

    ``format``: how texels are stored (4, 8 or 16 bytes each, plus a third for the mips of a
    trilinear texture). ``"rgba8"`` (the default for uint8 images): the bytes as given, sRGB
    colour decoded to linear per texel in the shader, so level 0 is lossless; mips computed in
    linear float and rounded to the nearest byte (in sRGB for colour). ``"rgba16f"`` (the
    default for float16): linear half floats, |values| <= 65504. ``"rgba32f"`` (the default
    for other images): linear float32. The scene's textures must fit one storage binding
    (128 MiB on lavapipe: a 4,096^2 rgba8 texture with mips takes 85 MiB).

    Sampling an sRGB rgba8 texel costs a table lookup per colour channel (on lavapipe, a frame
    that is all trilinear texture shades about a fifth slower than with rgba32f when the shade
    pass is compiled for the frame's formats, see ``texel_formats_define``).

    ``levels`` holds the stored mip chain: (h, w, 4) arrays, uint8 for rgba8 (sRGB-encoded
    colour when ``srgb``), float16 / float32 linear otherwise; ``linear(k)`` is level k as
    the shader reads it; ``texel_format`` the TextureInfo code of the format. Call ``touch()``
    after changing ``levels`` in place."""

    def __init__(self, image: ArrayLike | str | os.PathLike, srgb: bool = True,
                 wrap: Literal["repeat", "clamp", "mirror"] = "repeat",
                 filter: Literal["nearest", "bilinear", "trilinear"] = "trilinear",
                 format: Literal["rgba8", "rgba16f", "rgba32f"] | None = None):
        if isinstance(image, str | os.PathLike):
            import imageio.v3 as iio

            if not os.path.isfile(image):
                raise FileNotFoundError(f"texture file not found: {image}")
            image = iio.imread(image)
        a = np.asarray(image)
        if a.ndim == 2:
            a = a[..., None]
        if a.ndim != 3 or a.shape[2] not in (1, 2, 3, 4) or 0 in a.shape:
            raise ValueError(f"a texture must be (H, W) or (H, W, 1..4), got {a.shape}")
        if max(a.shape[:2]) > MAX_SIZE:
            raise ValueError(f"texture of {a.shape[1]} x {a.shape[0]} px: at most {MAX_SIZE} px per side")
        if wrap not in WRAPS or filter not in FILTERS:
            raise ValueError(f"wrap must be one of {WRAPS}, filter one of {FILTERS}")
        if format is None:
            format = "rgba8" if a.dtype == np.uint8 else "rgba16f" if a.dtype == np.float16 else "rgba32f"
        elif format not in FORMATS:
            raise ValueError(f"format must be one of {FORMATS}, got {format!r}")
        self.srgb, self.wrap, self.filter, self.format = srgb, wrap, filter, format
        self.texel_format = {"rgba16f": TEXELS_RGBA16F, "rgba32f": TEXELS_RGBA32F}.get(
            format, TEXELS_SRGB8 if srgb else TEXELS_UNORM8)
        if a.dtype == np.uint8 and format == "rgba8":
            top = _rgba(a, 255)
            linear = _decode(top, self.texel_format) if filter == "trilinear" else None
        else:
            linear = self._linear_source(a)
            top = _encode(linear, self.texel_format)
        self.levels = [top]
        while linear is not None and filter == "trilinear" and max(linear.shape[:2]) > 1:
            linear = _downsample(linear, np.float64 if format == "rgba32f" else np.float32)
            self.levels.append(_encode(linear, self.texel_format))
        self.version = next(_versions)

    def _linear_source(self, a: np.ndarray) -> np.ndarray:
        """Float32 linear RGBA of a source image (integers as k / max, sRGB decoded in float64),
        checked against what the format can hold."""
        f = _rgba(a / float(np.iinfo(a.dtype).max) if np.issubdtype(a.dtype, np.integer) else a, 1.0)
        with np.errstate(over="ignore"):            # refused just below
            linear = f.astype(np.float32)
        if not np.all(np.isfinite(linear)):
            raise ValueError("texture contains NaN or inf, or values beyond float32's range")
        if self.srgb:
            linear[..., :3] = srgb_to_linear(np.clip(f[..., :3], 0, 1).astype(np.float64))
        if self.format != "rgba32f":
            lo, hi = float(linear.min()), float(linear.max())
            if self.format == "rgba8" and (lo < 0 or hi > 1):
                raise ValueError(f"format='rgba8' stores values in 0..1; this texture has {lo:g}..{hi:g}")
            if self.format == "rgba16f" and max(-lo, hi) > HALF_MAX:
                raise ValueError(f"format='rgba16f' stores values up to {HALF_MAX:g} in magnitude; this "
                                 f"texture has {lo:g}..{hi:g} (use format='rgba32f')")
        return linear

    def touch(self) -> None:
        """Mark the texels as edited so the renderer uploads them again."""
        self.version = next(_versions)

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of level 0."""
        return self.levels[0].shape[1], self.levels[0].shape[0]

    @property
    def nbytes(self) -> int:
        """Bytes of the stored texels, all levels."""
        return sum(level.nbytes for level in self.levels)

    def linear(self, level: int = 0) -> np.ndarray:
        """Level ``level`` as the shader reads it: float32 (h, w, 4) linear RGBA."""
        return _decode(self.levels[level], self.texel_format)

    def words(self) -> Iterator[np.ndarray]:
        """Each level's texels as the u32 words texture.wgsl reads, row by row."""
        w, h = self.size
        for k, level in enumerate(self.levels):
            shape = (max(1, h >> k), max(1, w >> k), 4)
            if level.shape != shape or level.dtype != _STORED[self.texel_format]:
                raise ValueError(f"texture level {k} is {level.dtype} {level.shape}; a {self.format} texture "
                                 f"of {w} x {h} px needs {_STORED[self.texel_format]} {shape}")
            yield np.ascontiguousarray(level).view(np.uint32).ravel()


def texel_formats_define(textures: Sequence[Texture]) -> frozenset[str]:
    """The define that compiles texture.wgsl's decoding for the texel formats of ``textures``
    only (``TEXEL_FORMATS=`` their bit mask); none without textures (every format then)."""
    mask = sum({1 << t.texel_format for t in textures})
    return frozenset({f"TEXEL_FORMATS={mask}"}) if mask else frozenset()


def texel_layout(textures: Sequence[Texture]) -> tuple[list[int], int]:
    """Where pack_textures puts each texture in texels[]: its first u32 word (after the sRGB
    table, on a 16-byte boundary so that float32 texels are whole vec4f), and the
    words in all (a multiple of 4), known before any packing."""
    offsets, end = [], _FIRST_WORD
    for t in textures:
        offsets.append(end)
        end += -(-t.nbytes // 16) * 4
    return offsets, end
