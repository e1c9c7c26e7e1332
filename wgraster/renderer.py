"""Renderer: the public verbs. It orchestrates one frame: encode the scene (encode.py),
upload what changed into the buffer pool (resources.py), build the plan (plan.py) from the
frame's configuration (config.py), execute it (executor.py), and on overflow grow the
capacities and run the frame again; then it reads the outputs back into a Frame."""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Iterable, Iterator

import numpy as np

from .bands import band_camera, band_rows, bands, stitch
from .camera import Camera
from .config import MAX_CHUNK, FrameConfig
from .device import DeviceInfo, open_device, select_adapter
from .encode import (
    MeshNodes,
    encode_frame,
    encode_geometry,
    encode_instances,
    instance_key,
    lighting_defines,
    material_defines,
    mesh_nodes,
    scene_textures,
    shadow_maps,
)
from .executor import TOTAL, Executor
from .frame import OUTPUT_BUFFERS, OUTPUTS, Frame
from .kernels import Comparison, Pass, apply_variants, insert_passes, prepare_buffers, release_buffers, shader_variants
from .layouts import (
    CLIP_ENTRY_BYTES,
    LAYER_SLOTS,
    RECORD_BYTES,
    STATUS_CLIP_MAX,
    STATUS_FLAGS,
    STATUS_LAYERS_MAX,
    STATUS_LIST_MAX,
    STATUS_NONFINITE,
    STATUS_RECORDS_MAX,
    TILE_REACH_BYTES,
)
from .packing import pack_textures
from .plan import Step, build_plan
from .resources import BufferPool
from .samples import check_samples
from .scene import Scene
from .shaders import PipelineCache, ShaderSource
from .shadows import ShadowView, shadow_views
from .texture import Texture, texel_formats_define

DEFAULT_OUTPUTS = ("color", "depth", "normal", "triangle_id", "instance_id")
AOV_SURFACES = ("opaque", "nearest")     # render(aovs=): which surface the AOVs describe

FORKED_MESSAGE = (
    "this process was forked from one that had opened a wgraster Renderer: the GPU device (and "
    "lavapipe's threads) cannot be used in a forked child, where it would hang. Start worker "
    "processes with the 'spawn' method (multiprocessing.get_context('spawn'), "
    "ProcessPoolExecutor(mp_context=...)) or fork before creating any Renderer")

# set in a process once it has opened a device, and left set in children it forks: wgpu-native's
# instance, its device threads and lavapipe's worker threads do not survive fork()
_opened_device = False
_forked_child = False


def _after_fork_in_child() -> None:
    global _forked_child
    _forked_child = _forked_child or _opened_device


os.register_at_fork(after_in_child=_after_fork_in_child)


class _ProcessLock:
    """The renderer's re-entrant lock, which first refuses use in a forked child (where a
    lock held by another thread at fork time would never be released either)."""

    def __init__(self) -> None:
        self._lock = threading.RLock()

    def __enter__(self) -> None:
        if _forked_child:
            raise RuntimeError(FORKED_MESSAGE)
        self._lock.acquire()

    def __exit__(self, *exc) -> None:
        self._lock.release()


def _layered(mn: MeshNodes) -> frozenset[str]:
    """The alpha modes other than opaque of the materials the scene draws."""
    return frozenset(m.resolved_alpha_mode for m in mn.materials) - {"opaque"}


class Renderer:
    """Renders ``Scene`` objects with the WGSL compute pipeline.

    ``device``: ``"cpu"`` (lavapipe), ``"gpu"``, a substring of the adapter name, or ``None``
    (environment variable ``WGRASTER_DEVICE``, else a GPU if present, else lavapipe).
    ``vis64``: force (True) or forbid (False) the 64-bit-atomic visibility buffer.
    ``small_dim``: triangles whose pixel bounding box is at most this many pixels wide and tall
    are rasterized one per thread; larger ones go through the tiles.
    ``chunk_triangles``: triangles per setup chunk (at most ``MAX_CHUNK``; halved by itself
    when a chunk's records or tile lists would pass the storage-binding limit).
    ``occlusion_culling``: leave large triangles that lie behind a tile's nearest covering
    triangle out of that tile's list (same pixels; the attribute can be changed between
    renders, for A/B timing).
    ``cluster_culling``: never set up clusters of 64 consecutive triangles that lie outside
    the view, or that all face away from the camera (back-face culled materials only); same
    pixels; also an attribute.

    A renderer is not usable in a child process made by ``fork`` (``multiprocessing``'s default
    on Linux before Python 3.14): every call there raises ``RuntimeError`` at once, as does
    creating a renderer in the child of a process that had one. Use the ``spawn`` start method.

    One renderer may be shared by threads: ``render``, ``execute``, ``read_buffer`` and
    ``close`` hold a lock, so calls from several threads run one after another (each frame
    as it would alone; for frames in parallel use one renderer per thread). ``close()`` (or
    leaving a ``with`` block) releases the device and everything made on it at once; a
    closed renderer raises ``RuntimeError`` when used again.
    """

    def __init__(self, device: str | None = None, *, vis64: bool | None = None,
                 small_dim: int = 16, chunk_triangles: int = MAX_CHUNK, occlusion_culling: bool = True,
                 cluster_culling: bool = True):
        if not 0 <= small_dim <= 120:
            raise ValueError("small_dim must be in 0..120 (one-thread triangles use 32-bit edge functions)")
        if not 1 <= chunk_triangles <= MAX_CHUNK:
            raise ValueError(f"chunk_triangles must be in 1..{MAX_CHUNK}")
        global _opened_device
        if _forked_child:
            raise RuntimeError(FORKED_MESSAGE)
        # serialises the public verbs: a frame's buffers, bind groups and mappings are shared
        # state, and wgpu-native aborts the process (not an exception) when one thread
        # reallocates or submits while another's output buffer is still mapped
        self._lock = _ProcessLock()
        self._closed = False
        _opened_device = True
        self.device, self.info = open_device(select_adapter(device), vis64)
        self.info: DeviceInfo
        self.pipelines = PipelineCache(self.device)
        self.pool = BufferPool(self.device, self.info.direct_reads)
        self.executor = Executor(self.device, self.info, self.pool, self.pipelines)
        self.small_dim = int(small_dim)
        self.occlusion_culling = bool(occlusion_culling)
        self.cluster_culling = bool(cluster_culling)
        # the growable capacities: triangles per setup chunk, large-triangle records, tile-list
        # entries and clip-list entries (raised after an overflow, kept for later frames)
        self.chunk_triangles = int(chunk_triangles)
        self.record_capacity = 1 << 12
        self.list_capacity = 1 << 14
        self.clip_capacity = 1 << 10
        self.layer_rounds = 1       # rounds of layered fragments the last frame with any needed
        self.retries = 0            # frames re-run after an overflow (tests read this)
        self.uploads = 0            # geometry uploads (tests read this)
        self._passes: list[Pass] = []                   # custom passes, in the order added
        self._variants: dict[str, ShaderSource] = {}    # replaced passes and shared modules
        self._image = (0, 0)        # (height, width) of the last frame: shapes read_buffer's pixels
        self._reset_keys()

    def _reset_keys(self) -> None:
        """Forget what the uploaded buffers hold (geometry, textures, instances)."""
        self._geometry_key: tuple | None = None
        self._geometry = None
        self._texture_key: tuple | None = None
        # what the instances buffer was packed from: most frames of a scene move only the
        # camera, and packing checks and inverts every node's matrix
        self._instance_key: tuple | None = None
        # world_pos / world_normal no longer match the uploaded vertices and instances:
        # transform runs in the next frame (frames that move only the camera skip it)
        self._world_stale = True

    # -- context manager -------------------------------------------------------------------
    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Release the GPU buffers, bind groups, query set, compiled pipelines and the device,
        now. Closing again does nothing; any other use afterwards raises ``RuntimeError``. In a
        forked child it only marks the renderer closed: the device belongs to the parent."""
        if _forked_child:
            self._closed = True
            return
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self.executor.close()
            self.pool.close()
            self.pipelines.close()
            self._reset_keys()
            self.device.destroy()
            # wgpu-py's GPUDevice refers to itself, so the __del__ that releases the native
            # device (lavapipe's: ~20 MB with the compiled passes) would wait for the cyclic
            # garbage collector; _release is what that __del__ calls
            self.device._release()

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("this Renderer is closed (close() released its device); create a new Renderer")

    def invalidate(self) -> None:
        """Make the next frame recompute the world-space vertices (the transform pass), as the
        first frame of a scene does. Frames skip it while the meshes and node transforms
        are those of the last frame; this is for timing a whole frame."""
        with self._lock:
            self._world_stale = True

    @property
    def gpu_bytes(self) -> int:
        """Bytes of GPU buffers wgraster holds right now."""
        with self._lock:
            return self.pool.nbytes

    # -- the executor's verbs ----------------------------------------------------------------
    def execute(self, plan: list[Step], reads: Iterable[str] = (),
                profile: bool = False) -> tuple[dict[str, np.ndarray], dict[str, float]]:
        """Run a plan (``plan.build_plan``, or steps of one's own) on this renderer's buffers;
        returns the ``reads`` buffers as uint8 arrays and the ms per pass."""
        with self._lock:
            self._check_open()
            return self.executor.execute(plan, reads, profile)

    def read_buffer(self, name: str, dtype: np.dtype | type | None = None) -> np.ndarray:
        """The current contents of buffer ``name`` (``resources.BUFFERS`` or a custom pass's):
        by default its elements with the dtype the shaders declare (structured where it
        holds structs), as many as the last frame used, per-pixel buffers shaped (height,
        width); with ``dtype``, all its bytes viewed as that."""
        with self._lock:
            self._check_open()
            raw = self.executor.read_buffer(name)
            return self.pool.typed(name, raw, self._image) if dtype is None else raw.view(dtype)

    # -- custom passes and shader variants (kernels.py) ---------------------------------------
    @property
    def passes(self) -> tuple[Pass, ...]:
        """The custom passes every frame runs, in the order they were added."""
        return tuple(self._passes)

    def add_pass(self, p: Pass) -> None:
        """Run custom pass ``p`` in every later frame (see ``Pass``); its buffers are made
        with the next frame."""
        if not isinstance(p, Pass):
            raise TypeError(f"add_pass takes a wgraster.Pass, not {type(p).__name__}")
        with self._lock:
            self._check_open()
            if any(q.name == p.name for q in self._passes):
                raise ValueError(f"a pass called {p.name!r} was already added (remove_pass it first)")
            taken = sorted({b for q in self._passes for b in q.buffers} & p.buffers.keys())
            if taken:
                raise ValueError(f"pass {p.name}: buffers {taken} belong to another pass")
            self._passes.append(p)

    def remove_pass(self, name: str) -> None:
        """Stop running custom pass ``name`` and release its buffers."""
        with self._lock:
            self._check_open()
            p = next((q for q in self._passes if q.name == name), None)
            if p is None:
                raise ValueError(f"no custom pass {name!r} (have {[q.name for q in self._passes]})")
            self._passes.remove(p)
            release_buffers(self.pool, p)

    @property
    def variants(self) -> dict[str, str]:
        """The replaced built-in passes and shared modules: name -> the variant's origin."""
        return {name: src.origin for name, src in self._variants.items()}

    def replace_shader(self, name: str, wgsl: str | os.PathLike | None) -> None:
        """Compile built-in pass ``name`` (``"raster_tile"``) or shared module ``name``
        (``"lighting"``, in every pass that imports it) from ``wgsl`` (a path or WGSL text)
        in every later frame; ``None`` goes back to the built-in one. The variant must declare
        the bindings of the built-in pass (checked when a frame is planned)."""
        with self._lock:
            self._check_open()
            self._variants.pop(name, None)
            self._variants.update(shader_variants({name: wgsl}))

    def compare(self, scene: Scene, camera: Camera, variants: dict[str, str | os.PathLike],
                outputs: str | Iterable[str] = DEFAULT_OUTPUTS, profile: bool = False) -> Comparison:
        """Render ``scene`` with the renderer's shaders and with ``variants`` (pass or module
        name -> WGSL path or text, over the renderer's own), and compare the two frames
        (``kernels.Comparison``: both frames, differing pixels per output, a mask)."""
        with self._lock:
            builtin = self.render(scene, camera, outputs, profile)
            return Comparison.of(builtin, self.render(scene, camera, outputs, profile, variants=variants))

    # -- a frame -----------------------------------------------------------------------------
    def _upload_scene(self, mn: MeshNodes) -> None:
        """Geometry, instances and textures, each only when it changed since the last frame."""
        key = mn.geometry_key
        if key != self._geometry_key:
            self._geometry, arrays = encode_geometry(mn, self.pool.max_binding)
            for name, data in arrays.items():
                self.pool.upload(name, data)
            self._geometry_key = key
            self._world_stale = True
            self.uploads += 1
        models = [n.world_transform() for n in mn.nodes]
        key = instance_key(mn, models)
        if key != self._instance_key:
            self.pool.upload("instances", encode_instances(mn, models))
            self._instance_key = key
            self._world_stale = True

    def _upload_textures(self, textures: list[Texture]) -> None:
        key = tuple(t.version for t in textures)
        if key != self._texture_key:
            info, texels = pack_textures(textures)
            self.pool.check_binding("the scene's textures", texels.nbytes)
            self.pool.upload("textures", info)
            self.pool.upload("texels", texels)
            self._texture_key = key

    def _config(self, scene: Scene, mn: MeshNodes, views: list[ShadowView], outputs: tuple[str, ...],
                camera: Camera, textures: list[Texture], samples: int, aovs: str,
                layered: frozenset[str]) -> FrameConfig:
        geo = self._geometry
        mats = mn.materials
        return FrameConfig(
            width=camera.width, height=camera.height, vis64=self.info.vis64, num_vertices=geo.num_vertices,
            num_triangles=geo.num_triangles,
            outputs=frozenset(["out_color"] + [OUTPUT_BUFFERS[o][0] for o in outputs]),
            gouraud=any(m.shading == "gouraud" for m in mats), shadows=shadow_maps(views),
            features=lighting_defines(scene.lights) | texel_formats_define(textures)
            | material_defines(mats, geo.colors),
            generated=geo.num_generated, occlusion_culling=self.occlusion_culling,
            cluster_culling=self.cluster_culling, single_instance=len(mn.nodes) == 1,
            transform=self._world_stale, samples=samples,
            layered=layered if geo.num_triangles else frozenset(), layer_rounds=self.layer_rounds,
            aovs_nearest=aovs == "nearest", chunk_triangles=self.chunk_triangles,
            record_capacity=self.record_capacity, list_capacity=self.list_capacity,
            clip_capacity=self.clip_capacity)

    def render(self, scene: Scene, camera: Camera, outputs: str | Iterable[str] = DEFAULT_OUTPUTS,
               profile: bool = False, *, samples: int = 1, aovs: str = "opaque", read: Iterable[str] = (),
               variants: dict[str, str | os.PathLike | None] | None = None) -> Frame:
        """Render ``scene`` through ``camera`` and read back ``outputs`` (any of
        ``OUTPUTS``, or one name as a string; all but ``color_linear`` and ``coverage`` by
        default). ``samples``: samples per pixel (1, 4, 8 or 16; ``samples.PATTERNS``): the
        colour is the box filter of the samples in linear radiance, each triangle a pixel's
        samples show shaded once; depth, normal and the ids stay those of the pixel centre.
        ``frame.timings`` holds ms per pass (GPU timestamps where trustworthy, or with
        ``profile=True`` wall clock per pass; custom passes by their names), plus ``total``.
        ``read``: buffers (``resources.BUFFERS`` names or custom passes' buffers) to read
        back into ``frame.buffers``, typed as ``read_buffer`` types them. ``variants``:
        shader replacements for this frame only, over those of ``replace_shader``."""
        with self._lock:
            self._check_open()
            return self._render(scene, camera, outputs, profile, read, variants, samples, aovs)

    def render_views(self, scene: Scene, cameras: Iterable[Camera],
                     outputs: str | Iterable[str] = DEFAULT_OUTPUTS, *, samples: int = 1,
                     aovs: str = "opaque") -> Iterator[Frame]:
        """Render ``scene`` through each of ``cameras`` in turn, yielding one ``Frame`` per
        camera, lazily (each frame's arrays are its own). The cameras are checked before the
        first frame (a ``TypeError`` names the first that is not a ``Camera``). The first frame
        uploads the scene and compiles what it needs; the others upload only per-frame
        constants and skip the vertex transform, so long as the scene is left unchanged
        between frames (a change is picked up, as by ``render``)."""
        cameras = list(cameras)
        for i, camera in enumerate(cameras):
            if not isinstance(camera, Camera):
                raise TypeError(f"render_views: cameras[{i}] is a {type(camera).__name__}, not a wgraster.Camera")
        for camera in cameras:
            yield self.render(scene, camera, outputs, samples=samples, aovs=aovs)

    def _render(self, scene: Scene, camera: Camera, outputs: str | Iterable[str], profile: bool,
                read: Iterable[str] = (), variants: dict | None = None, samples: int = 1,
                aovs: str = "opaque") -> Frame:
        t_start = time.perf_counter()
        samples = check_samples(samples)
        if not isinstance(aovs, str) or aovs not in AOV_SURFACES:
            raise ValueError(f"aovs must be one of {AOV_SURFACES}, got {aovs!r}")
        read = list(dict.fromkeys((read,) if isinstance(read, str) else read))
        shaders = dict(self._variants)
        for name, wgsl in (variants or {}).items():
            shaders.pop(name, None)
            shaders.update(shader_variants({name: wgsl}))
        outputs = tuple(dict.fromkeys((outputs,) if isinstance(outputs, str) else outputs))
        unknown = [o for o in outputs if o not in OUTPUTS]
        if unknown:
            raise ValueError(f"unknown outputs {unknown}; choose from {OUTPUTS}")
        if not isinstance(scene, Scene) or not isinstance(camera, Camera):
            raise TypeError("render(scene, camera) takes a wgraster.Scene and a wgraster.Camera")
        camera.validate()
        buffers = frozenset(["out_color"] + [OUTPUT_BUFFERS[o][0] for o in outputs])

        mn = mesh_nodes(scene)
        layered = _layered(mn)

        def frame_bytes(rows: int) -> int:
            return self.pool.frame_bytes(FrameConfig(width=camera.width, height=rows, vis64=self.info.vis64,
                                                     num_vertices=0, num_triangles=0, outputs=buffers,
                                                     samples=samples, layered=layered))

        rows = band_rows(camera.height, frame_bytes, self.pool.max_binding)
        if rows < camera.height:
            # the frame-sized buffers would pass the binding limit: bands of rows (bands.py)
            if read:
                raise ValueError("render(read=...): this frame is rendered in bands of rows (its frame-sized "
                                 "buffers pass the binding limit), which have no whole buffers to read")
            return stitch(camera, [self._render(scene, band_camera(camera, y0, n), outputs, profile, (), variants,
                                                samples, aovs) for y0, n in bands(camera.height, rows)])
        self._upload_scene(mn)
        views = shadow_views(scene) if self._geometry.num_triangles else []
        textures = scene_textures(mn)
        while True:
            config = self._config(scene, mn, views, outputs, camera, textures, samples, aovs, layered)
            self.pool.allocate(config)
            for name, data in encode_frame(scene, camera, mn, views, textures, config, self.small_dim).items():
                self.pool.upload(name, data)
            self._upload_textures(textures)
            prepare_buffers(self.pool, config, self._passes)
            plan = insert_passes(apply_variants(build_plan(config), shaders), config, self._passes, shaders)
            absent = [b for b in read if b not in self.pool]
            if absent:
                self.pool.spec(absent[0])       # an unknown name raises, naming the known ones
                raise ValueError(f"render(read=...): buffers {absent} are not part of this frame")
            reads = sorted(b for b in config.outputs if b != "out_color" or "color" in outputs) + ["status"]
            data, timings = self.execute(plan, reads + [b for b in read if b not in reads], profile)
            self._world_stale = False
            status = data["status"].view(np.uint32)
            if status[STATUS_NONFINITE]:
                raise ValueError(
                    f"{status[STATUS_NONFINITE]} triangles have NaN/inf clip-space "
                    "coordinates (check transforms and camera)")
            # layered fragments: as many rounds as the pixel with the most needs (kept for later frames)
            most = int(status[STATUS_LAYERS_MAX])
            rounds = max(1, -(-most // LAYER_SLOTS)) if config.layered else config.layer_rounds
            self.layer_rounds = rounds
            if status[STATUS_FLAGS] == 0 and rounds <= config.layer_rounds:
                break
            if status[STATUS_FLAGS]:
                self._grow(int(status[STATUS_RECORDS_MAX]), int(status[STATUS_LIST_MAX]),
                           int(status[STATUS_CLIP_MAX]), bool(config.layered))
        timings[TOTAL] = (time.perf_counter() - t_start) * 1e3
        self._image = (camera.height, camera.width)
        frame = Frame.from_buffers(camera, outputs, data, timings, meta={
            "device": self.info.name, "visibility_path": self.info.visibility_path,
            "width": camera.width, "height": camera.height, "samples": samples,
            "layer_rounds": config.layer_rounds if config.layered else 0})
        frame.buffers = {b: self.pool.typed(b, data[b], self._image) for b in read}
        return frame

    def _grow(self, records: int, entries: int, clipped: int, layered: bool) -> None:
        """After an overflow: enlarge the record / tile-list / clip-list buffers to what the
        frame needed, or split the triangles into smaller chunks when that would pass the
        binding limit (``layered``: the frame also has tile_reach, TILE_REACH_BYTES per
        tile-list entry)."""
        self.retries += 1
        max_binding = self.pool.max_binding
        max_records = max_binding // RECORD_BYTES
        max_entries = max_binding // (TILE_REACH_BYTES if layered else 4)
        max_clipped = max_binding // CLIP_ENTRY_BYTES
        self.clip_capacity = min(max_clipped, max(self.clip_capacity, int(clipped * 1.25) + 64))
        if records > max_records or entries > max_entries:
            if self.chunk_triangles == 1:
                raise RuntimeError("a single triangle overflows the tile lists")
            self.chunk_triangles = max(1, self.chunk_triangles // 2)
        self.record_capacity = min(max_records, max(self.record_capacity, int(records * 1.25) + 64))
        self.list_capacity = min(max_entries, max(self.list_capacity, int(entries * 1.25) + 256))
