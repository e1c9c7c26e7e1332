"""Frame: the numpy outputs of one render, with one documented meaning each."""

from __future__ import annotations

import contextlib
import functools
import io
import json
import os
import secrets
import struct
import warnings
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import BinaryIO

import numpy as np

from .camera import Camera

CONVENTIONS = {
    "color": "uint8 (H, W, 4) sRGB-encoded RGBA, straight alpha, row 0 = top; background alpha "
             "from Scene.background; with samples=N the box filter of the N samples in linear "
             "radiance, alpha = covered share + background alpha x the rest",
    "color_linear": "float32 (H, W, 4) linear RGB radiance (unclamped) and alpha, resolved as color",
    "coverage": "float32 (H, W) fraction of the pixel's samples that hit geometry (0 or 1 with "
                "one sample)",
    "depth": "float32 (H, W) camera-space z distance along the viewing axis (positive, scene "
             "units); +inf where nothing was hit",
    "normal": "float32 (H, W, 3) world-space unit shading normal, facing the camera for "
              "double-sided back faces; 0 where nothing was hit",
    "triangle_id": "int32 (H, W) index into the hit mesh's faces; -1 background",
    "instance_id": "int32 (H, W) index of the hit node in Scene.nodes; -1 background",
    "pixel_centres": "(x + 0.5, y + 0.5); coverage by the top-left rule after snapping to 1/256 px",
    "samples": "depth, normal, triangle_id and instance_id are those of the pixel centre whatever "
               "samples=N; the N samples lie on samples.PATTERNS[N] (pixels from the pixel's corner)",
    "depth_mm.png": "uint16 round(depth / depth_scale), depth_scale (scene units per step) in "
                    "meta.json; 0 = background or a depth that does not fit",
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
    "coverage": ("out_coverage", np.float32, 1, None),
}
OUTPUTS = tuple(OUTPUT_BUFFERS)

DEPTH_STEPS = 65535         # largest value of depth_mm.png; 0 is background


def image_format(path: str | os.PathLike) -> tuple[str, bool]:
    """The image format that ``path``'s suffix names, as Pillow (imageio's writer) calls it,
    and whether that format keeps an alpha channel. Raises ``ValueError`` for a suffix no
    writer knows, so callers can refuse a path before they render or write anything."""
    ext = os.path.splitext(os.fspath(path))[1].lower()
    if not ext:
        raise ValueError(f"{os.fspath(path)!r} has no file extension to choose an image format by (e.g. .png)")
    found = _suffix_format(ext)
    if found is None:
        raise ValueError(f"cannot write images of type {ext!r}; use .png (or .jpg, .tif, .bmp, .webp)")
    return found


@functools.lru_cache
def _suffix_format(ext: str) -> tuple[str, bool] | None:
    from PIL import Image

    fmt = Image.registered_extensions().get(ext)
    if fmt in Image.SAVE:
        # Encoders tell which modes they take only by trying; some registered ones are stubs
        # (BUFR, GRIB, HDF5) that refuse every mode.
        for mode, alpha in (("RGBA", True), ("RGB", False)):
            with contextlib.suppress(Exception):
                Image.new(mode, (1, 1)).save(io.BytesIO(), format=fmt)
                return fmt, alpha
    return None


def _write_atomically(path: str, write: Callable[[BinaryIO], None]) -> None:
    """Write ``path`` through ``write`` into a temporary file beside it, then rename it over
    ``path``: a failure (a full disk, say) leaves the old file or none, never a truncated
    one, and removes the temporary file. OSErrors name ``path``."""
    directory, base = os.path.split(path)
    tmp = os.path.join(directory, f".{base}.{secrets.token_hex(4)}.tmp")
    try:
        with open(tmp, "xb") as fh:
            write(fh)
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.errno is not None:
            raise OSError(exc.errno, f"could not write {path}: {exc.strerror}") from exc
        raise


PNG_COLOUR_TYPES = {1: 0, 3: 2, 4: 6}     # channels -> PNG colour type: grey, RGB, RGBA
PNG_ZLIB_LEVEL = 1


def png_bytes(image: np.ndarray) -> bytes:
    """``image`` (uint8 with 1, 3 or 4 channels, or uint16 with 1) as a PNG file: 8 or 16
    bits per sample, every row with the "up" filter, zlib level ``PNG_ZLIB_LEVEL``: about
    2.5x faster than Pillow's encoder (which tries filters per row) for files about 10 %
    larger, so that saving a frame costs less than rendering it. Any PNG decoder reads the
    same pixels back. zlib releases the GIL: other threads run while it compresses."""
    channels = 1 if image.ndim == 2 else image.shape[2]
    if image.dtype not in (np.uint8, np.uint16) or channels not in PNG_COLOUR_TYPES or image.ndim not in (2, 3) \
            or (image.dtype == np.uint16 and channels != 1):
        raise ValueError(f"png_bytes takes uint8 images of 1, 3 or 4 channels or uint16 grey ones, got "
                         f"{image.dtype} {image.shape}")
    h, w = image.shape[:2]
    rows = np.ascontiguousarray(image, image.dtype.newbyteorder(">")).view(np.uint8).reshape(h, -1)
    raw = np.empty((h, rows.shape[1] + 1), np.uint8)
    raw[:, 0] = 2                                         # filter type 2, "up": the byte above subtracted
    raw[0, 1:] = rows[0]                                  # (zero above the first row)
    np.subtract(rows[1:], rows[:-1], out=raw[1:, 1:])     # uint8 arithmetic wraps modulo 256, as PNG's
    header = struct.pack(">IIBBBBB", w, h, 8 * image.dtype.itemsize, PNG_COLOUR_TYPES[channels], 0, 0, 0)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(raw.data, PNG_ZLIB_LEVEL)) + chunk(b"IEND", b""))


def _write_image(path: str, image: np.ndarray) -> None:
    """Write a uint8 / uint16 image in the format of ``path``'s suffix (alpha dropped where
    the format has none), atomically: PNG by ``png_bytes``, other formats by Pillow."""
    import imageio.v3 as iio

    fmt, alpha = image_format(path)
    if image.ndim == 3 and image.shape[2] == 4 and not alpha:
        image = image[..., :3]
    if fmt == "PNG":
        data = png_bytes(image)
        _write_atomically(path, lambda fh: fh.write(data))
        return
    ext = os.path.splitext(path)[1]
    _write_atomically(path, lambda fh: iio.imwrite(fh, image, extension=ext, plugin="pillow"))


def depth_steps(depth: np.ndarray, depth_scale: float | None = None) -> tuple[np.ndarray, float]:
    """``depth`` as the uint16 image of ``depth_mm.png`` and the scale it was written with
    (scene units per step). ``None``: millimetres (1e-3) unless the frame's farthest depth
    needs a coarser power of ten to fit. Finite depths that do not fit (0 steps or more than
    65,535) are written as 0, like the background, with a warning."""
    finite = np.isfinite(depth)
    if depth_scale is None:
        # float32 products, as for the image below, so that the farthest depth surely fits
        far = depth[finite].max() if finite.any() else np.float32(0)
        exponent = -3
        while np.round(far * (1 / 10.0 ** exponent)) > DEPTH_STEPS:
            exponent += 1
        depth_scale = 10.0 ** exponent
    elif not (np.isfinite(depth_scale) and depth_scale > 0):
        raise ValueError(f"depth_scale must be a positive number (scene units per step), got {depth_scale!r}")
    steps = np.round(depth * (1 / depth_scale))   # x * (1 / 0.001) == x * 1000: millimetres as before
    lost = finite & ((steps < 1) | (steps > DEPTH_STEPS))
    if lost.any():
        warnings.warn(f"{int(lost.sum())} depths (range {depth[lost].min():g}..{depth[lost].max():g}) do not fit "
                      f"depth_mm.png at depth_scale={depth_scale:g} (1..{DEPTH_STEPS} steps) and are written "
                      "as 0; pass another depth_scale", stacklevel=3)
    return np.where(finite & ~lost, steps, 0).astype(np.uint16), float(depth_scale)


def normal_image(normal: np.ndarray) -> np.ndarray:
    """The uint8 image of ``normal.png``: ``round((n + 1) * 127.5)`` per channel, 0 where the
    normal is 0 (background)."""
    scaled = normal + np.float32(1)
    scaled *= np.float32(127.5)
    image = np.rint(scaled, out=scaled).astype(np.uint8)
    # a product, not a masked assignment (which costs several times the rest together)
    image *= ((normal[..., 0] != 0) | (normal[..., 1] != 0) | (normal[..., 2] != 0))[..., None]
    return image


@dataclass(repr=False)
class Frame:
    """Outputs of ``Renderer.render``. Outputs not requested are ``None``."""

    camera: Camera
    color: np.ndarray | None = None
    color_linear: np.ndarray | None = None
    depth: np.ndarray | None = None
    normal: np.ndarray | None = None
    triangle_id: np.ndarray | None = None
    instance_id: np.ndarray | None = None
    coverage: np.ndarray | None = None
    timings: dict[str, float] = field(default_factory=dict)  # pass name -> milliseconds
    meta: dict = field(default_factory=dict)
    buffers: dict[str, np.ndarray] = field(default_factory=dict)  # render(read=...): buffer -> typed array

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

    @property
    def outputs(self) -> tuple[str, ...]:
        """The outputs this frame holds, in ``OUTPUTS`` order."""
        return tuple(o for o in OUTPUTS if getattr(self, o) is not None)

    def __repr__(self) -> str:
        parts = [f"{self.camera.width}x{self.camera.height}", f"outputs=[{', '.join(self.outputs)}]"]
        if "device" in self.meta:   # the adapter's name without its driver details in brackets
            parts.append(f"device={str(self.meta['device']).split(' (')[0]}")
        if "total" in self.timings:
            parts.append(f"total={self.timings['total']:.1f} ms")
        return f"Frame({', '.join(parts)})"

    def _repr_png_(self) -> bytes | None:
        """The colour image as PNG bytes, for notebooks (None without a colour output)."""
        import imageio.v3 as iio

        return None if self.color is None else iio.imwrite("<bytes>", self.color, extension=".png")

    def save(self, path: str | os.PathLike) -> None:
        """Write the colour image, in the format of ``path``'s suffix (PNG, or any format
        Pillow writes: .jpg, .tif, .bmp, .webp, ...). Formats without alpha (JPEG) get the
        RGB channels only: alpha is dropped, not composited. The format is checked before
        anything is written, and the file is written to a temporary name and renamed."""
        if self.color is None:
            raise ValueError("this frame was rendered without the 'color' output")
        _write_image(os.fspath(path), self.color)

    def save_outputs(self, directory: str | os.PathLike, depth_scale: float | None = None,
                     previews: bool = True) -> list[str]:
        """Write every output present: ``color.png``, ``color_linear.npy``, ``depth.npy``
        and ``depth_mm.png`` (uint16 ``round(depth / depth_scale)``, 0 = background; see
        ``depth_steps`` for the default scale), ``normal.npy`` and ``normal.png``
        ((n + 1) / 2), ``triangle_id.npy``, ``instance_id.npy``, ``coverage.npy``, ``camera.json`` and, last,
        ``meta.json`` (with the ``depth_scale`` used). ``previews=False`` leaves out the two
        images that only repeat an array (``depth_mm.png``, ``normal.png``; about half the
        time of saving). Each file is written to a temporary
        name and renamed when whole, so a failure leaves complete files or none, and a view
        whose ``meta.json`` exists is complete. Returns the paths written."""
        if depth_scale is not None and not previews:
            raise ValueError("depth_scale sets the steps of depth_mm.png, which previews=False leaves out")
        directory = os.fspath(directory)
        os.makedirs(directory, exist_ok=True)
        files: dict[str, Callable[[str], None]] = {}
        extra: dict = {}

        def npy(a: np.ndarray) -> Callable[[str], None]:
            return lambda p: _write_atomically(p, lambda fh: np.save(fh, a))

        def png(a: np.ndarray) -> Callable[[str], None]:
            return lambda p: _write_image(p, a)

        if self.color is not None:
            files["color.png"] = png(self.color)
        if self.color_linear is not None:
            files["color_linear.npy"] = npy(self.color_linear)
        if self.depth is not None:
            files["depth.npy"] = npy(self.depth)
            if previews:
                steps, extra["depth_scale"] = depth_steps(self.depth, depth_scale)
                files["depth_mm.png"] = png(steps)
        if self.normal is not None:
            files["normal.npy"] = npy(self.normal)
            if previews:
                files["normal.png"] = png(normal_image(self.normal))
        for name in ("triangle_id", "instance_id", "coverage"):
            a = getattr(self, name)
            if a is not None:
                files[f"{name}.npy"] = npy(a)
        meta = {**self.meta, **extra, "conventions": CONVENTIONS, "timings_ms": self.timings}
        for name, data in (("camera.json", self.camera.to_dict()), ("meta.json", meta)):
            text = json.dumps(data, indent=1).encode()
            files[name] = lambda p, text=text: _write_atomically(p, lambda fh: fh.write(text))
        paths = {name: os.path.join(directory, name) for name in files}
        blocked = [p for p in paths.values() if os.path.isdir(p)]
        if blocked:   # refused before any file is written
            raise IsADirectoryError(f"cannot save the frame's outputs: {', '.join(blocked)} is a directory")
        for name, write in files.items():
            write(paths[name])
        return list(paths.values())
