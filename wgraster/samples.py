"""Sample patterns of anti-aliasing: where, inside a pixel, the visibility of a frame rendered
with ``samples=N`` is evaluated. One table, read by the host (the raster views of the
samples, the resolve pass's constants) and by the tests.

Positions are in 1/256 pixel units from the pixel's top-left corner (y down), so that each
is a whole number of the rasterizer's subpixel steps: sample ``s`` of a frame is rasterized
exactly as the pixel centres of the frame whose snapped vertices are moved by
``CENTRE - position``, with the same fill rule (the raster passes' ``layer_shift``). 4 and 8 samples are Vulkan's
standard positions; 16 is the 4 x 4 grid of cell centres, which of the patterns measured
gives the smallest mean error of coverage against the exact covered area on random
triangles (0.023, against 0.033 for Vulkan's 16 positions and 0.036 to 0.057 for sheared
and rotated 4 x 4 grids; docs/antialiasing.md). Every pattern's mean is the pixel centre.
"""

from __future__ import annotations

import numpy as np

from .layouts import MAX_SAMPLES

CENTRE = 128                      # the pixel centre, in 1/256 px
SAMPLE_COUNTS = (1, 4, 8, 16)

_VULKAN_4 = [(6, 2), (14, 6), (2, 10), (10, 14)]                      # in 1/16 px
_VULKAN_8 = [(9, 5), (7, 11), (13, 9), (5, 3), (3, 13), (1, 7), (11, 15), (15, 1)]

PATTERNS: dict[int, tuple[tuple[int, int], ...]] = {
    1: ((CENTRE, CENTRE),),
    4: tuple((16 * x, 16 * y) for x, y in _VULKAN_4),
    8: tuple((16 * x, 16 * y) for x, y in _VULKAN_8),
    16: tuple((64 * i + 32, 64 * j + 32) for j in range(4) for i in range(4)),
}


assert max(PATTERNS) == MAX_SAMPLES and all(len(p) == n for n, p in PATTERNS.items())


def check_samples(samples: object) -> int:
    """``samples`` as an int, or a ValueError naming the supported counts."""
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or int(samples) not in PATTERNS:
        raise ValueError(f"samples must be one of {SAMPLE_COUNTS} (samples per pixel), not {samples!r}")
    return int(samples)


def offsets(samples: int) -> np.ndarray:
    """(samples, 2) float64: the pattern's positions in pixels from the pixel's corner."""
    return np.asarray(PATTERNS[check_samples(samples)], dtype=np.float64) / 256.0


def span(samples: int) -> tuple[int, int, int, int]:
    """The smallest and largest x and y of the pixel centre and the pattern's positions, in
    1/256 px (Frame.sample_span: which pixels a triangle's bounding box can reach)."""
    p = np.asarray(PATTERNS[check_samples(samples)] + ((CENTRE, CENTRE),))
    lo, hi = p.min(0), p.max(0)
    return int(lo[0]), int(lo[1]), int(hi[0]), int(hi[1])
