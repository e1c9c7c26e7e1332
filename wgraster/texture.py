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


def _downsample(img: np.ndarray) -> np.ndarray:
    """Next mip level: the 2 x 2 box average (an odd last row or column is dropped)."""
    h, w = img.shape[:2]
    if h > 1:
        img = (img[0:h // 2 * 2:2] + img[1:h // 2 * 2:2]) / 2
    if w > 1:
        img = (img[:, 0:w // 2 * 2:2] + img[:, 1:w // 2 * 2:2]) / 2
    return img


class Texture:
    """An image used by a material. ``srgb=True`` for colour images (decoded from sRGB to
    linear), ``False`` for data maps (heights, normals, specular strength). ``wrap``:
    repeat / clamp / mirror; ``filter``: nearest / bilinear / trilinear (mipmapped, level
    from the pixel's analytic uv derivatives). Row 0 of the image is the top, i.e. v = 1."""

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

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of level 0."""
        return self.levels[0].shape[1], self.levels[0].shape[0]
