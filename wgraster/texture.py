"""Textures: images (numpy arrays or files) turned into linear float mip chains for the
shade pass's own sampler (wgsl/shared/texture.wgsl)."""

from __future__ import annotations

import itertools
import os
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

WRAPS = ("repeat", "clamp", "mirror")
FILTERS = ("nearest", "bilinear", "trilinear")
MAX_SIZE = 4096
_versions = itertools.count(1)


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _box_weights(n: int) -> np.ndarray:
    """(m, n) weights taking n texels to m = max(1, n // 2): output i averages the input span
    [i n / m, (i + 1) n / m), partial texels by their overlap (2 x 2 boxes for even sizes, a
    3-texel footprint for odd ones), so every level covers the whole image."""
    m = max(1, n // 2)
    edges = np.arange(m + 1) * (n / m)
    lo, hi = edges[:-1, None], edges[1:, None]
    k = np.arange(n)[None, :]
    overlap = np.clip(np.minimum(hi, k + 1) - np.maximum(lo, k), 0, None)
    return overlap / overlap.sum(1, keepdims=True)


def _downsample(img: np.ndarray) -> np.ndarray:
    """Next mip level, box-filtered in linear space; sizes halve with floor (as the shader's
    level_size), at least 1."""
    h, w = img.shape[:2]
    img = np.einsum("ih,hwc->iwc", _box_weights(h), img) if h > 1 else img
    return np.einsum("jw,hwc->hjc", _box_weights(w), img) if w > 1 else img


class Texture:
    """An image used by a material. ``srgb=True`` for colour images (decoded from sRGB to
    linear), ``False`` for data maps (heights, normals, specular strength). ``wrap``:
    repeat / clamp / mirror; ``filter``: nearest / bilinear / trilinear (mipmapped, level
    from the pixel's analytic uv derivatives). Row 0 of the image is the top, i.e. v = 1.
    Texels are stored as linear RGBA float32 (16 bytes each, plus a third for the mips): the
    scene's textures must fit one storage binding (128 MiB on lavapipe, about 2,400^2 texels
    with mips). Call ``touch()`` after changing ``levels`` in place."""

    def __init__(self, image: ArrayLike | str | os.PathLike, srgb: bool = True,
                 wrap: Literal["repeat", "clamp", "mirror"] = "repeat",
                 filter: Literal["nearest", "bilinear", "trilinear"] = "trilinear"):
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
            raise ValueError(f"texture larger than {MAX_SIZE} px")
        if wrap not in WRAPS or filter not in FILTERS:
            raise ValueError(f"wrap must be one of {WRAPS}, filter one of {FILTERS}")
        if np.issubdtype(a.dtype, np.integer):
            f = a.astype(np.float64) / np.iinfo(a.dtype).max
        else:
            f = a.astype(np.float64)
            if not np.all(np.isfinite(f)):
                raise ValueError("texture contains NaN or inf")
        if f.shape[2] == 1:
            f = np.repeat(f, 3, axis=2)
        elif f.shape[2] == 2:
            f = np.concatenate([f[..., :1].repeat(3, 2), f[..., 1:]], 2)
        if f.shape[2] == 3:
            f = np.concatenate([f, np.ones(f.shape[:2] + (1,))], 2)
        if srgb:
            f[..., :3] = srgb_to_linear(np.clip(f[..., :3], 0, 1))
        self.srgb, self.wrap, self.filter = srgb, wrap, filter
        self.levels = [f.astype(np.float32)]
        if filter == "trilinear":
            while max(self.levels[-1].shape[:2]) > 1:
                self.levels.append(_downsample(self.levels[-1].astype(np.float64)).astype(np.float32))
        self.version = next(_versions)

    def touch(self) -> None:
        """Mark the texels as edited so the renderer uploads them again."""
        self.version = next(_versions)

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of level 0."""
        return self.levels[0].shape[1], self.levels[0].shape[0]
