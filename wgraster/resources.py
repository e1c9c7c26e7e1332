"""BufferPool: every GPU buffer of a Renderer, declared once in ``BUFFERS`` (name -> usage,
size rule, exact or growable, read back or not) and allocated from a FrameConfig."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
import wgpu

from . import layouts as L
from .config import FrameConfig
from .layouts import (
    CLIP_ENTRY_BYTES,
    CLUSTER,
    COHERENT_BLOCK_BYTES,
    FEW_BLOCK_BYTES,
    RECORD_BYTES,
    STATUS_WORDS,
    TILE_REACH_BYTES,
)
from .plan import DISPATCH_BYTES, GRID_WORDS

STORAGE = wgpu.BufferUsage.STORAGE | wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.COPY_SRC
UNIFORM = wgpu.BufferUsage.UNIFORM | wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.COPY_SRC   # COPY_SRC: read_buffer
INDIRECT = STORAGE | wgpu.BufferUsage.INDIRECT
STAGING = wgpu.BufferUsage.MAP_READ | wgpu.BufferUsage.COPY_DST
TIMESTAMPS = wgpu.BufferUsage.QUERY_RESOLVE | wgpu.BufferUsage.COPY_SRC


@dataclass(frozen=True)
class BufferSpec:
    """How one buffer is made. ``size``: bytes for a frame, or None for a buffer sized by the
    array uploaded into it (``BufferPool.upload``). ``exact``: reallocated whenever its size
    changes (else only when it must grow). ``readback``: read by the host after frames, so
    mappable where the adapter allows (``DeviceInfo.direct_reads``). ``when``: the frames
    that use it; it is released in the others. ``dtype``: one element as the shaders declare
    it (a structured dtype of ``layouts`` for an array of structs), what ``read_buffer``
    returns; ``per_pixel``: one element per pixel of the camera's image, read back as
    ``(height, width)`` elements."""

    usage: int
    size: Callable[[FrameConfig], int] | None = None
    exact: bool = True
    readback: bool = False
    when: Callable[[FrameConfig], bool] | None = None
    dtype: np.dtype = L.U32
    per_pixel: bool = False


def _output(dtype: np.dtype, name: str, also: Callable[[FrameConfig], bool] = lambda c: False) -> BufferSpec:
    """An output buffer: in frames that request it, or (``also``) that need it themselves."""
    return BufferSpec(STORAGE, lambda c: c.pixels * dtype.itemsize, readback=True,
                      when=lambda c: name in c.outputs or also(c), dtype=dtype, per_pixel=True)


def _shadows(c: FrameConfig) -> bool:
    return bool(c.shadows)


def _many_samples(c: FrameConfig) -> bool:
    return c.samples > 1


def _layered(c: FrameConfig) -> bool:
    return bool(c.layered)


def _tiles(c: FrameConfig) -> int:
    return c.max_tiles * 4


U8 = np.dtype(np.uint8)
RGBA8 = np.dtype((U8, (4,)))
VEC2F = np.dtype((L.F32, (2,)))
VEC3F = np.dtype((L.F32, (3,)))
VEC3U = np.dtype((L.U32, (3,)))


BUFFERS: dict[str, BufferSpec] = {
    # geometry (encode.encode_geometry)
    "positions": BufferSpec(STORAGE, dtype=L.VEC4F),
    "normals": BufferSpec(STORAGE, dtype=L.VEC4F),
    "faces": BufferSpec(STORAGE, dtype=VEC3U),
    "vert_instance": BufferSpec(STORAGE),
    "uvs": BufferSpec(STORAGE, dtype=VEC2F),
    "colors": BufferSpec(STORAGE, dtype=L.VEC4F),    # one placeholder entry when no mesh has vertex colours
    "clusters": BufferSpec(STORAGE, dtype=L.Cluster),
    "tess_rows": BufferSpec(STORAGE, dtype=L.VEC4U),
    "tess_source": BufferSpec(STORAGE, dtype=L.TessVertex),
    "tess_params": BufferSpec(UNIFORM, dtype=L.TessParams),
    # per scene and per frame (encode.encode_frame, encode_instances, encode_textures)
    "frame": BufferSpec(UNIFORM, exact=False, dtype=L.FrameBuffer),
    "view_planes": BufferSpec(STORAGE, exact=False, dtype=L.F32),
    "chunk": BufferSpec(UNIFORM, exact=False, dtype=L.ChunkSlot),
    "instances": BufferSpec(STORAGE, exact=False, dtype=L.Instance),
    "materials": BufferSpec(STORAGE, exact=False, dtype=L.Material),
    "lights": BufferSpec(UNIFORM, exact=False, dtype=L.Light),
    "textures": BufferSpec(STORAGE, dtype=L.TextureInfo),
    "texels": BufferSpec(STORAGE),
    "shadow_frames": BufferSpec(UNIFORM, exact=False, when=_shadows, dtype=L.FrameBuffer),
    "shadow_views": BufferSpec(STORAGE, exact=False, when=_shadows, dtype=L.ShadowView),
    "sample_positions": BufferSpec(STORAGE, exact=False, when=_many_samples, dtype=VEC2F),
    # written by the passes
    "world_pos": BufferSpec(STORAGE, lambda c: c.num_vertices * 16, dtype=L.VEC4F),
    "world_normal": BufferSpec(STORAGE, lambda c: c.num_vertices * 16, dtype=L.VEC4F),
    "vertex_color": BufferSpec(STORAGE, lambda c: c.num_vertices * 32, when=lambda c: c.gouraud,
                               dtype=np.dtype((L.VEC4F, (2,)))),
    "shadow_maps": BufferSpec(STORAGE, lambda c: 4 * c.shadow_texels, when=_shadows),
    # one key per pixel; with several samples per pixel, a layer for the centres and one for each
    # sample, config.sample_layer keys apart
    "vis": BufferSpec(STORAGE, lambda c: 8 * (c.pixels if c.samples == 1 else c.sample_layer * (c.samples + 1)),
                      dtype=L.VEC2U, per_pixel=True),
    "out_color": _output(RGBA8, "out_color"),
    # also kept, not read back, with several samples per pixel (the centres' radiance for
    # resolve) and with layered materials (the opaque surface's, for composite)
    "out_linear": _output(L.VEC4F, "out_linear", also=lambda c: _many_samples(c) or _layered(c)),
    "out_depth": _output(L.F32, "out_depth"),
    "out_normal": _output(VEC3F, "out_normal"),
    "out_ids": _output(L.VEC2I, "out_ids"),
    "out_coverage": _output(L.F32, "out_coverage"),
    # several samples per pixel: the pixels background lists for resolve
    "edge_pixels": BufferSpec(STORAGE, lambda c: 4 * c.pixels, when=_many_samples),
    # layered materials (raster_layers, composite): per pixel LAYER_SLOTS keys of the round, the
    # count of fragments the round found, the limit of the next round (~key), C, A so far and
    # the fragments left behind the limit
    "layers": BufferSpec(STORAGE, lambda c: 8 * L.LAYER_SLOTS * c.pixels, when=_layered,
                         dtype=np.dtype((L.VEC2U, (L.LAYER_SLOTS,))), per_pixel=True),
    "layer_count": BufferSpec(STORAGE, lambda c: 4 * c.pixels, when=_layered, per_pixel=True),
    "layer_limit": BufferSpec(STORAGE, lambda c: 8 * c.pixels, when=_layered, dtype=L.VEC2U, per_pixel=True),
    "layer_accum": BufferSpec(STORAGE, lambda c: 16 * c.pixels, when=_layered, dtype=L.VEC4F, per_pixel=True),
    "layer_left": BufferSpec(STORAGE, lambda c: 4 * c.pixels, when=_layered, per_pixel=True),
    "tile_count": BufferSpec(STORAGE, _tiles),
    "tile_fill": BufferSpec(STORAGE, _tiles),
    "tile_wide": BufferSpec(STORAGE, _tiles),
    "tile_occluder": BufferSpec(STORAGE, _tiles),
    "tile_offset": BufferSpec(STORAGE, _tiles),
    "tile_queue": BufferSpec(STORAGE, _tiles),
    "records": BufferSpec(STORAGE, lambda c: c.record_capacity * RECORD_BYTES, exact=False, dtype=L.RasterTri),
    "tile_list": BufferSpec(STORAGE, lambda c: c.list_capacity * 4, exact=False),
    # layered materials (raster_layers): per list entry its nearest and farthest depth key in
    # its tile
    "tile_reach": BufferSpec(STORAGE, lambda c: c.list_capacity * TILE_REACH_BYTES, exact=False, when=_layered,
                             dtype=L.VEC2U),
    "clip_list": BufferSpec(STORAGE, lambda c: c.clip_capacity * CLIP_ENTRY_BYTES, exact=False,
                            dtype=L.ClipEntry),
    "cluster_list": BufferSpec(STORAGE, lambda c: (-(-c.chunk_triangles // CLUSTER) + 1) * 4),
    "cluster_grid": BufferSpec(INDIRECT, lambda c: 16, exact=False),
    "status": BufferSpec(STORAGE, lambda c: STATUS_WORDS * 4, exact=False, readback=True),
    "dispatch": BufferSpec(INDIRECT, lambda c: DISPATCH_BYTES, exact=False),
    "clip_grid": BufferSpec(INDIRECT, lambda c: 16, exact=False),
    "shade_grid": BufferSpec(INDIRECT, lambda c: 4 * GRID_WORDS, exact=False),
    # shade's lists of pixel blocks (it stops at their lengths in shade_grid): block indices,
    # and for coherent and pair blocks a CoherentBlock, for few blocks a FewBlock
    # (shared/blocks.wgsl)
    "pixel_blocks": BufferSpec(STORAGE, lambda c: c.shade_blocks * 4),
    "coherent_blocks": BufferSpec(STORAGE, lambda c: c.shade_blocks * COHERENT_BLOCK_BYTES,
                                  dtype=L.CoherentBlock),
    "few_blocks": BufferSpec(STORAGE, lambda c: c.shade_blocks * FEW_BLOCK_BYTES, dtype=L.FewBlock),
    # placeholders bound where a pass's variable has nothing to read or write this frame
    "unused": BufferSpec(STORAGE, lambda c: 16, exact=False, dtype=U8),
    "unused_read": BufferSpec(STORAGE, lambda c: 256, exact=False, dtype=U8),
    # the executor's
    "staging": BufferSpec(STAGING, exact=False, dtype=U8),
    "timestamps": BufferSpec(TIMESTAMPS, exact=False, dtype=np.dtype("<u8")),
}

# the frame-sized buffers checked against the binding limit before any is allocated, with what
# the error message calls each
_CHECKED = {"vis": "a {w}x{h} visibility buffer", "out_color": "the color output at {w}x{h}",
            "out_linear": "the linear output at {w}x{h}", "out_depth": "the depth output at {w}x{h}",
            "out_normal": "the normal output at {w}x{h}", "out_ids": "the ids output at {w}x{h}",
            "out_coverage": "the coverage output at {w}x{h}",
            "layers": "the transparent layers' slots at {w}x{h}",
            "vertex_color": "Gouraud vertex colours", "shadow_maps": "shadow maps"}

_LAYERS = "{n} samples per pixel at {w}x{h} (visibility layers of 8 bytes a pixel for the centres and each sample)"


class BufferPool:
    """The GPU buffers of one device, by name. ``generation`` counts (re)allocations and
    releases, so bind groups made for older buffers can be dropped."""

    def __init__(self, device: wgpu.GPUDevice, direct_reads: bool):
        self.device = device
        self.direct_reads = direct_reads
        self.max_binding = int(device.limits["max-storage-buffer-binding-size"])
        self._buffers: dict[str, wgpu.GPUBuffer] = {}
        self._declared: dict[str, BufferSpec] = {}   # buffers of custom passes (declare)
        self._used: dict[str, int] = {}     # bytes asked for (the rest of a buffer is rounding or spare room)
        self.generation = 0

    def spec(self, name: str) -> BufferSpec:
        """How buffer ``name`` is made: its ``BUFFERS`` entry or its ``declare``d spec."""
        spec = BUFFERS.get(name) or self._declared.get(name)
        if spec is None:
            raise KeyError(f"no buffer {name!r}: known are {sorted(BUFFERS.keys() | self._declared.keys())}")
        return spec

    def declare(self, name: str, spec: BufferSpec) -> None:
        """Add buffer ``name`` (a custom pass's own) to the buffers this pool can make; a
        declared buffer with another spec is released first."""
        if name in BUFFERS:
            raise ValueError(f"buffer {name!r} is one of wgraster's own (resources.BUFFERS); choose another name")
        if self._declared.get(name, spec) != spec:
            self.release(name)
        self._declared[name] = spec

    def undeclare(self, name: str) -> None:
        """Release declared buffer ``name`` and forget it."""
        self.release(name)
        self._declared.pop(name, None)

    def __getitem__(self, name: str) -> wgpu.GPUBuffer:
        try:
            return self._buffers[name]
        except KeyError:
            raise KeyError(f"no buffer {name!r} in the pool (have {sorted(self._buffers)})") from None

    def __contains__(self, name: str) -> bool:
        return name in self._buffers

    def __iter__(self) -> Iterator[str]:
        return iter(self._buffers)

    @property
    def nbytes(self) -> int:
        return sum(b.size for b in self._buffers.values())

    def check_binding(self, what: str, nbytes: int) -> None:
        """Refuse a binding larger than the adapter allows, saying what it was for."""
        if nbytes > self.max_binding:
            raise ValueError(f"{what} need {nbytes / 2**20:.0f} MiB in one buffer binding; this adapter "
                             f"allows {self.max_binding / 2**20:.0f} MiB (use a smaller image, fewer "
                             "samples per pixel, a lower shadow resolution or fewer textures)")

    def frame_bytes(self, config: FrameConfig) -> int:
        """Bytes of the largest buffer of ``config`` that grows with its image (the visibility
        layers, an output): what bounds the rows one pass of the pipeline can hold."""
        return max(spec.size(config) for spec in BUFFERS.values()
                   if spec.per_pixel and (spec.when is None or spec.when(config)))

    def ensure(self, name: str, size: int) -> wgpu.GPUBuffer:
        """Buffer ``name`` with at least ``size`` bytes (exactly, rounded to 16, for an exact
        one), made with its declared usage."""
        spec = self.spec(name)
        self._used[name] = int(size)
        size = max(16, -(-int(size) // 16) * 16)
        b = self._buffers.get(name)
        if b is None or b.size < size or (spec.exact and b.size != size):
            if b is not None:
                b.destroy()
            usage = spec.usage | (wgpu.BufferUsage.MAP_READ if spec.readback and self.direct_reads else 0)
            b = self.device.create_buffer(label=name, size=size, usage=usage)
            self._buffers[name] = b
            self.generation += 1
        return b

    def upload(self, name: str, data: np.ndarray) -> None:
        """Write ``data`` to buffer ``name`` (made or grown to hold it)."""
        data = np.ascontiguousarray(data)
        b = self.ensure(name, data.nbytes)
        if data.nbytes:
            self.device.queue.write_buffer(b, 0, data)

    def typed(self, name: str, raw: np.ndarray, image: tuple[int, int]) -> np.ndarray:
        """The bytes ``raw`` read from buffer ``name`` as its elements (``BufferSpec.dtype``),
        as many as it was last sized or filled for, shaped ``image`` (height, width) when it
        holds one element per pixel of the image."""
        spec = self.spec(name)
        n = min(self._used.get(name, raw.nbytes), raw.nbytes) // spec.dtype.itemsize
        a = np.frombuffer(raw, spec.dtype, n)
        if spec.per_pixel and len(a) == image[0] * image[1]:
            a = a.reshape(image + a.shape[1:])
        return a

    def release(self, *names: str) -> None:
        for name in names:
            if name in self._buffers:
                self._buffers.pop(name).destroy()
                self.generation += 1

    def allocate(self, config: FrameConfig) -> None:
        """Every buffer the frame needs, sized by ``config``; those it does not use are
        released. Buffers filled by uploads get a placeholder until their first upload."""
        for name, what in _CHECKED.items():
            spec = BUFFERS[name]
            if spec.when is None or spec.when(config):
                if name == "vis" and config.samples > 1:
                    what = _LAYERS
                self.check_binding(what.format(w=config.width, h=config.height, n=config.samples),
                                   spec.size(config))
        for name, spec in BUFFERS.items():
            if spec.usage in (STAGING, TIMESTAMPS):
                continue
            if spec.when is not None and not spec.when(config):
                self.release(name)
            elif spec.size is not None:
                self.ensure(name, spec.size(config))
            elif name not in self._buffers:
                self.ensure(name, 16)

    def close(self) -> None:
        """Release every buffer."""
        self.release(*list(self._buffers))
