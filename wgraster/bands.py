"""Frames larger than one pass of the pipeline can hold, rendered as horizontal bands.

A frame-sized buffer (the visibility layers of an anti-aliased frame, an output) must fit
in one storage binding (128 MiB on lavapipe). When the whole image's would not, the
renderer renders bands of rows, each through a camera whose projection maps just those
rows onto its image (``band_camera``: the same view, the same rays through the same pixel
centres), and stacks their outputs (``stitch``). Snapped vertex positions are computed
from each band's own projection, so an exact tie at a pixel centre can fall differently
than in an unsplit frame; everything else is the frame's own.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .camera import Camera
from .frame import OUTPUTS, Frame

BAND_STEP = 16      # band heights are multiples of the tile size (but the last band's)


def band_camera(camera: Camera, y0: int, rows: int) -> Camera:
    """The camera whose ``rows``-row image is rows ``y0 .. y0 + rows - 1`` of ``camera``'s:
    clip y is rescaled and shifted (y' = a y + b w), so NDC y in the band's [-1, 1] covers
    those rows."""
    a = camera.height / rows
    b = 1.0 - a + 2.0 * y0 / rows
    crop = np.eye(4)
    crop[1, 1], crop[1, 3] = a, b
    return Camera(camera.view_matrix, crop @ camera.projection_matrix, camera.width, rows,
                  camera.near, camera.far, orthographic=camera.orthographic)


def band_rows(height: int, frame_bytes: Callable[[int], int], limit: int) -> int:
    """Rows per band so that the largest frame-sized buffer of a band (``frame_bytes(rows)``,
    which grows with the rows, not always in proportion: layers are rounded up) stays within
    ``limit``: a multiple of BAND_STEP, or the whole height when it already fits. Raises
    ValueError when not even BAND_STEP rows fit."""
    whole = frame_bytes(height)
    if whole <= limit:
        return height
    rows = int(height * limit / whole) // BAND_STEP * BAND_STEP
    while rows >= BAND_STEP and frame_bytes(rows) > limit:
        rows -= BAND_STEP
    if rows < BAND_STEP:
        raise ValueError(f"even {BAND_STEP} rows of this image need more than {limit / 2**20:.0f} MiB in one "
                         "buffer binding; use a narrower image or fewer samples per pixel")
    return rows


def bands(height: int, rows: int) -> list[tuple[int, int]]:
    """(first row, rows) of each band of at most ``rows`` rows, top to bottom."""
    return [(y, min(rows, height - y)) for y in range(0, height, rows)]


def stitch(camera: Camera, frames: list[Frame]) -> Frame:
    """One frame of ``camera`` from its bands' frames, top to bottom: each output stacked
    by rows, timings summed, the first band's meta with the band count."""
    frame = Frame(camera=camera, meta={**frames[0].meta, "width": camera.width, "height": camera.height,
                                       "bands": len(frames)})
    for name in OUTPUTS:
        parts = [getattr(f, name) for f in frames]
        if parts[0] is not None:
            setattr(frame, name, np.concatenate(parts, axis=0))
    for f in frames:
        for k, v in f.timings.items():
            frame.timings[k] = frame.timings.get(k, 0.0) + v
    return frame
