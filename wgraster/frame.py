"""Frame: the numpy outputs of one render, with one documented meaning each."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

import numpy as np

from .camera import Camera

CONVENTIONS = {
    "color": "uint8 (H, W, 4) sRGB-encoded RGBA, straight alpha, row 0 = top; background alpha "
             "from Scene.background",
    "color_linear": "float32 (H, W, 4) linear RGB radiance (unclamped) and alpha",
    "depth": "float32 (H, W) camera-space z distance along the viewing axis (positive, scene "
             "units); +inf where nothing was hit",
    "normal": "float32 (H, W, 3) world-space unit shading normal, facing the camera for "
              "double-sided back faces; 0 where nothing was hit",
    "triangle_id": "int32 (H, W) index into the hit mesh's faces; -1 background",
    "instance_id": "int32 (H, W) index of the hit node in Scene.nodes; -1 background",
    "pixel_centres": "(x + 0.5, y + 0.5); coverage by the top-left rule after snapping to 1/256 px",
}


# output -> (buffer shade writes it into, dtype, channels per pixel in that buffer, the
# output's channel or None for all of them)
OUTPUT_BUFFERS = {
    "color": ("out_color", np.uint8, 4, None),
    "color_linear": ("out_linear", np.float32, 4, None),
    "depth": ("out_depth", np.float32, 1, None),
    "normal": ("out_normal", np.float32, 3, None),
    "triangle_id": ("out_ids", np.int32, 2, 0),
    "instance_id": ("out_ids", np.int32, 2, 1),
}
OUTPUTS = tuple(OUTPUT_BUFFERS)


@dataclass
class Frame:
    """Outputs of ``Renderer.render``. Outputs not requested are ``None``."""

    camera: Camera
    color: np.ndarray | None = None
    color_linear: np.ndarray | None = None
    depth: np.ndarray | None = None
    normal: np.ndarray | None = None
    triangle_id: np.ndarray | None = None
    instance_id: np.ndarray | None = None
    timings: dict[str, float] = field(default_factory=dict)  # pass name -> milliseconds
    meta: dict = field(default_factory=dict)

    @classmethod
    def from_buffers(cls, camera: Camera, outputs: tuple[str, ...], data: dict[str, np.ndarray],
                     timings: dict[str, float], meta: dict) -> Frame:
        """The frame of ``outputs`` read back as the bytes of their buffers (``data``: this
        frame's own copies, so most outputs are views of them)."""
        h, w = camera.height, camera.width
        frame = cls(camera=camera, timings=timings, meta=meta)
        for name in outputs:
            buffer, dtype, channels, channel = OUTPUT_BUFFERS[name]
            a = np.frombuffer(data[buffer], dtype)[: h * w * channels]
            a = a.reshape((h, w, channels) if channels > 1 else (h, w))
            setattr(frame, name, a if channel is None else a[..., channel].copy())
        return frame

    def save(self, path: str | os.PathLike) -> None:
        """Write the colour image (PNG, or any format imageio knows by the suffix)."""
        import imageio.v3 as iio

        if self.color is None:
            raise ValueError("this frame was rendered without the 'color' output")
        iio.imwrite(path, self.color)

    def save_outputs(self, directory: str | os.PathLike) -> list[str]:
        """Write every output present: ``color.png``, ``color_linear.npy``, ``depth.npy``
        and ``depth_mm.png`` (uint16 millimetres, 0 = background or beyond 65.535 m),
        ``normal.npy`` and ``normal.png`` ((n + 1) / 2), ``triangle_id.npy``,
        ``instance_id.npy``, ``camera.json`` and ``meta.json``. Returns the paths written."""
        import imageio.v3 as iio

        os.makedirs(directory, exist_ok=True)
        written: list[str] = []

        def out(name: str) -> str:
            p = os.path.join(directory, name)
            written.append(p)
            return p

        if self.color is not None:
            iio.imwrite(out("color.png"), self.color)
        if self.color_linear is not None:
            np.save(out("color_linear.npy"), self.color_linear)
        if self.depth is not None:
            np.save(out("depth.npy"), self.depth)
            mm = np.where(np.isfinite(self.depth), np.round(self.depth * 1000), 0)
            iio.imwrite(out("depth_mm.png"), np.where(mm > 65535, 0, mm).astype(np.uint16))
        if self.normal is not None:
            np.save(out("normal.npy"), self.normal)
            hit = np.any(self.normal != 0, axis=-1, keepdims=True)
            rgb = np.where(hit, np.round((self.normal + 1) * 127.5), 0)
            iio.imwrite(out("normal.png"), rgb.astype(np.uint8))
        for name in ("triangle_id", "instance_id"):
            a = getattr(self, name)
            if a is not None:
                np.save(out(f"{name}.npy"), a)
        with open(out("camera.json"), "w") as fh:
            json.dump(self.camera.to_dict(), fh, indent=1)
        with open(out("meta.json"), "w") as fh:
            json.dump({**self.meta, "conventions": CONVENTIONS, "timings_ms": self.timings},
                      fh, indent=1)
        return written
