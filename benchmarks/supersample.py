"""The two designs of anti-aliasing side by side, both wgraster: ``render(samples=N)`` (one
raster of every sample into layers of the visibility buffer, each triangle of an edge pixel
shaded once) against what a user without it would write, N whole frames through cameras
jittered onto the sample positions, averaged in linear radiance. Frames interleaved in one
process, median of the timed ones, each frame = render + readback of the colour (the
averaged frames: of the linear colour, averaged and encoded in numpy).

    python benchmarks/supersample.py [--scenes ico4 grid8x8 ico7] [--size 1920x1080] [--samples 4]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np

from wgraster.camera import Camera
from wgraster.cli import parse_size
from wgraster.renderer import Renderer
from wgraster.samples import SAMPLE_COUNTS, offsets

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from scenes import SCENES, framing_camera  # noqa: E402


def jittered(camera: Camera, dx: float, dy: float) -> Camera:
    """``camera`` with its image moved by (dx, dy) pixels (y down): pixel centres land where
    the sample at (0.5 + dx, 0.5 + dy) of the unmoved camera's pixels lies."""
    shift = np.eye(4)
    shift[0, 3] = -2.0 * dx / camera.width
    shift[1, 3] = 2.0 * dy / camera.height
    return Camera(camera.view_matrix, shift @ camera.projection_matrix, camera.width, camera.height,
                  camera.near, camera.far, orthographic=camera.orthographic)


def averaged(renderer: Renderer, scene, cameras: list[Camera]) -> np.ndarray:
    """The colour of the frames of ``cameras`` averaged in linear radiance, as sRGB bytes."""
    total = None
    for cam in cameras:
        lin = renderer.render(scene, cam, "color_linear").color_linear
        if total is None:
            total = lin.copy()
        else:
            total += lin
    mean = np.clip(total * np.float32(1 / len(cameras)), 0, 1)
    srgb = np.where(mean[..., :3] <= 0.0031308, 12.92 * mean[..., :3], 1.055 * mean[..., :3] ** (1 / 2.4) - 0.055)
    return np.concatenate([np.floor(srgb * 255 + 0.5), np.floor(mean[..., 3:] * 255 + 0.5)], -1).astype(np.uint8)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenes", nargs="+", default=["ico4", "grid8x8", "ico7"], choices=sorted(SCENES))
    p.add_argument("--size", type=parse_size, default=(1920, 1080))
    p.add_argument("--samples", type=int, default=4, choices=[n for n in SAMPLE_COUNTS if n > 1])
    p.add_argument("--frames", type=int, default=5)
    args = p.parse_args(argv)
    w, h = args.size
    n = args.samples
    print(f"| scene | 1 sample ms | samples={n} ms | ÷ 1 | {n} jittered frames averaged ms | ÷ 1 | "
          "mean colour difference |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    with Renderer() as r:
        for name in args.scenes:
            scene = SCENES[name]()
            cam = framing_camera(scene, w, h)
            cams = [jittered(cam, dx - 0.5, dy - 0.5) for dx, dy in offsets(n)]
            runs = {"one": lambda s=scene, c=cam: r.render(s, c, "color").color,
                    "samples": lambda s=scene, c=cam: r.render(s, c, "color", samples=n).color,
                    "frames": lambda s=scene, c=cams: averaged(r, s, c)}
            times: dict[str, list[float]] = {k: [] for k in runs}
            images = {}
            for i in range(args.frames + 1):
                for k, run in runs.items():
                    t = time.perf_counter()
                    images[k] = run()
                    if i:           # the first round compiles and uploads
                        times[k].append((time.perf_counter() - t) * 1e3)
            med = {k: statistics.median(v) for k, v in times.items()}
            diff = np.abs(images["samples"][..., :3].astype(int) - images["frames"][..., :3]).mean()
            print(f"| {name} | {med['one']:.1f} | {med['samples']:.1f} | {med['samples'] / med['one']:.2f} | "
                  f"{med['frames']:.1f} | {med['frames'] / med['one']:.2f} | {diff:.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
