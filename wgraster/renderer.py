"""Renderer: owns the device, buffers and pipelines; uploads a scene, runs the frame plan,
grows buffers and re-runs on overflow, and reads the outputs back."""

from __future__ import annotations

import time
from collections.abc import Iterable

import numpy as np
import wgpu

from . import packing as pk
from .camera import Camera
from .clusters import CLUSTER, cluster_bounds, similarity_scale
from .device import DeviceInfo, open_device, select_adapter
from .frame import Frame
from .plan import GRID_WORDS, Clear, Copy, Dispatch, ShadowMap, Step, build_plan, shade_blocks
from .scene import AreaLight, Light, Material, PointLight, Scene, SpotLight, direct_lights
from .shaders import PipelineCache
from .shadows import ShadowView, shadow_views
from .tessellation import tessellate

OUTPUTS = ("color", "color_linear", "depth", "normal", "triangle_id", "instance_id")
DEFAULT_OUTPUTS = ("color", "depth", "normal", "triangle_id", "instance_id")
# Frame.timings entries measured on the host rather than passes: the wait for the GPU and the
# readback (PROFILED_WAIT with profile=True, when every pass was already waited for on its
# own) and the whole render() call.
WAIT = "gpu+readback"
PROFILED_WAIT = "wait+readback"
TOTAL = "total"
HOST_TIMINGS = (WAIT, PROFILED_WAIT, TOTAL)


def first_use_order(faces: np.ndarray, num_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """A renumbering of a mesh's vertices in the order its faces first use them (vertices no
    face uses last): ``order`` lists the old index of each new vertex, ``renumber`` maps old
    indices to new ones. Meshes often number their vertices far from their faces' order
    (an icosphere's midpoint vertices come level by level); the passes that gather a
    triangle's vertices (setup, shade) then hit memory the previous triangle brought into
    the cache (1080p ico7: setup 26.5 -> 21.1 ms, shade 54.0 -> 52.3). Outputs do not change:
    the same vertices, in another place."""
    idx = faces.reshape(-1).astype(np.int64)
    slots = np.arange(len(idx))
    first = np.full(num_vertices, len(idx), np.int64)
    np.minimum.at(first, idx, slots)                        # each vertex's first slot in the faces
    order = np.concatenate([idx[first[idx] == slots], np.flatnonzero(first == len(idx))])
    renumber = np.empty(num_vertices, np.int64)
    renumber[order] = np.arange(num_vertices)
    return order, renumber


# Light counts (besides ambient lights) for which the lighting code is compiled with a fixed
# count (LIGHT_COUNT): one pipeline per count, a loop of unknown length above it.
FIXED_LIGHT_COUNTS = 4


def lighting_defines(lights: Iterable[Light]) -> frozenset[str]:
    """Defines of the lighting code (lighting.wgsl) for a frame with these lights: the code of
    point, spot and area lights compiled in only when the frame has them (a CPU backend would
    run it for every light), and the number of lights fixed when it is small."""
    lights = list(lights)
    count = len(direct_lights(lights))
    return frozenset(
        ({"AREA_LIGHTS"} if any(isinstance(li, AreaLight) for li in lights) else set()) |
        ({"LOCAL_LIGHTS"} if any(isinstance(li, PointLight | SpotLight) for li in lights) else set()) |
        ({"SPOT_LIGHTS"} if any(isinstance(li, SpotLight) for li in lights) else set()) |
        ({f"LIGHT_COUNT={count}"} if count <= FIXED_LIGHT_COUNTS else set()))


# output name -> (buffer, bytes per pixel)
_OUT_BUFFERS = {
    "color": ("out_color", 4), "color_linear": ("out_linear", 16), "depth": ("out_depth", 4),
    "normal": ("out_normal", 12), "triangle_id": ("out_ids", 8), "instance_id": ("out_ids", 8),
}
MAX_CHUNK = 1 << 22    # triangles per setup chunk
_STORAGE = wgpu.BufferUsage.STORAGE | wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.COPY_SRC
_UNIFORM = wgpu.BufferUsage.UNIFORM | wgpu.BufferUsage.COPY_DST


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
    """

    def __init__(self, device: str | None = None, *, vis64: bool | None = None,
                 small_dim: int = 16, chunk_triangles: int = MAX_CHUNK, occlusion_culling: bool = True,
                 cluster_culling: bool = True):
        if not 0 <= small_dim <= 120:
            raise ValueError("small_dim must be in 0..120 (one-thread triangles use 32-bit edge functions)")
        if not 1 <= chunk_triangles <= MAX_CHUNK:
            raise ValueError(f"chunk_triangles must be in 1..{MAX_CHUNK}")
        self.device, self.info = open_device(select_adapter(device), vis64)
        self.info: DeviceInfo
        self.pipelines = PipelineCache(self.device)
        self.small_dim = int(small_dim)
        self.occlusion_culling = bool(occlusion_culling)
        self.cluster_culling = bool(cluster_culling)
        self.chunk_triangles = int(chunk_triangles)
        self.record_capacity = 1 << 12
        self.list_capacity = 1 << 14
        self.clip_capacity = 1 << 10
        self.max_binding = int(self.device.limits["max-storage-buffer-binding-size"])
        self.retries = 0            # frames re-run after an overflow (tests read this)
        self.uploads = 0            # geometry uploads (tests read this)
        self._buffers: dict[str, wgpu.GPUBuffer] = {}
        self._bind_groups: dict = {}
        self._geometry_key: tuple | None = None
        self._texture_key: tuple | None = None
        # what the instances buffer was packed from: most frames of a scene move only the
        # camera, and packing checks and inverts every node's matrix (ms for 64 nodes)
        self._instance_key: tuple | None = None
        # world_pos / world_normal no longer match the uploaded vertices and instances:
        # transform runs in the next frame (frames that move only the camera skip it)
        self._world_stale = True
        self._num_vertices = 0
        self._num_triangles = 0
        self._num_generated = 0
        self._query_set = None

    # -- context manager -------------------------------------------------------------------
    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Release every GPU buffer (the device goes with the object)."""
        for b in self._buffers.values():
            b.destroy()
        self._buffers.clear()
        if self._query_set is not None:
            self._query_set.destroy()
            self._query_set = None
        self._bind_groups.clear()
        self._geometry_key = None
        self._texture_key = None
        self._instance_key = None
        self._world_stale = True

    def invalidate(self) -> None:
        """Make the next frame recompute the world-space vertices (the transform pass), as the
        first frame of a scene does. Frames skip it while the meshes and node transforms
        are those of the last frame; this is for timing a whole frame."""
        self._world_stale = True

    @property
    def gpu_bytes(self) -> int:
        """Bytes of GPU buffers wgraster holds right now."""
        return sum(b.size for b in self._buffers.values())

    # -- buffers -----------------------------------------------------------------------------
    def _buffer(self, name: str, size: int, usage: int = _STORAGE, exact: bool = False) -> wgpu.GPUBuffer:
        size = max(16, -(-int(size) // 16) * 16)
        b = self._buffers.get(name)
        if b is None or b.size < size or (exact and b.size != size):
            if b is not None:
                b.destroy()
            b = self.device.create_buffer(label=name, size=size, usage=usage)
            self._buffers[name] = b
            self._bind_groups.clear()
        return b

    def _upload(self, name: str, data: np.ndarray, exact: bool = False) -> None:
        data = np.ascontiguousarray(data)
        usage = _UNIFORM if name in ("frame", "chunk", "shadow_frames", "tess_params", "lights") else _STORAGE
        b = self._buffer(name, data.nbytes, usage, exact=exact)
        if data.nbytes:
            self.device.queue.write_buffer(b, 0, data)

    @staticmethod
    def _tess_level(node) -> int:
        """Segments per edge of a geometrically displaced node, 0 for an ordinary one."""
        m = node.material
        if m.displacement_mode == "geometry" and m.displacement_map is not None:
            return m.tessellation
        return 0

    def _upload_geometry(self, scene: Scene) -> list[int]:
        """Upload positions, normals, uvs, faces and vertex->instance of every mesh node, only
        when the set of meshes (or a tessellation level) changed; each mesh's vertices in the
        order its faces first use them (first_use_order). Geometrically displaced
        nodes get their tessellation pattern instead: their vertices are computed by the
        tessellate pass, after every other node's. Returns each node's first triangle."""
        nodes = [n for n in scene.nodes if n.mesh is not None]
        levels = [self._tess_level(n) for n in nodes]
        counts = [n.mesh.num_triangles * max(lv, 1) ** 2 for n, lv in zip(nodes, levels, strict=True)]
        offsets = np.cumsum([0] + counts).tolist()
        key = tuple((n.mesh.version, lv) for n, lv in zip(nodes, levels, strict=True))
        if key == self._geometry_key:
            return offsets[:-1]
        plain_v = sum(len(n.mesh.positions) for n, lv in zip(nodes, levels, strict=True) if not lv)
        gen_v = sum(n.mesh.num_triangles * (lv + 1) * (lv + 2) // 2
                    for n, lv in zip(nodes, levels, strict=True) if lv)
        nv, nt = plain_v + gen_v, offsets[-1]
        if nt * 12 > self.max_binding or nv * 16 > self.max_binding:
            raise ValueError(
                f"scene too large: {nt} triangles / {nv} vertices; this adapter binds at most "
                f"{self.max_binding // 12} triangles and {self.max_binding // 16} vertices")
        pos = np.zeros((nv, 4), np.float32)
        nrm = np.zeros((nv, 4), np.float32)
        faces = np.zeros((nt, 3), np.uint32)
        vinst = np.zeros(nv, np.uint32)
        uvs = np.zeros((nv, 2), np.float32)
        rows, sources = [np.zeros((0, 4), np.uint32)], [np.zeros((0, 8), np.float32)]
        v, g, src = 0, plain_v, 0
        for i, (n, lv) in enumerate(zip(nodes, levels, strict=True)):
            m = n.mesh
            k = len(m.positions)
            if lv:
                if m.uvs is None:
                    raise ValueError(f"node {n.name or '?'}: geometric displacement needs the mesh's uvs")
                r, f = tessellate(m.faces, lv, src, g)
                rows.append(r)
                sources.append(np.concatenate([m.positions, m.uvs[:, :1], m.normals, m.uvs[:, 1:]], 1))
                faces[offsets[i]:offsets[i + 1]] = f
                vinst[g:g + len(r)] = i
                g += len(r)
                src += k
                continue
            order, renumber = first_use_order(m.faces, k)
            pos[v:v + k, :3] = m.positions[order]
            nrm[v:v + k, :3] = m.normals[order]
            faces[offsets[i]:offsets[i + 1]] = renumber[m.faces] + v
            vinst[v:v + k] = i
            if m.uvs is not None:
                uvs[v:v + k] = m.uvs[order]
            v += k
        for name, data in (("positions", pos), ("normals", nrm), ("faces", faces),
                           ("vert_instance", vinst), ("uvs", uvs), ("tess_rows", np.concatenate(rows)),
                           ("tess_source", np.concatenate(sources).astype(np.float32))):
            self._upload(name, data, exact=True)
        self._upload("tess_params", np.array([plain_v, gen_v, 0, 0], np.uint32))
        for name in ("world_pos", "world_normal"):
            self._buffer(name, nv * 16, exact=True)
        self._world_stale = True
        node_of = np.repeat([-1 if lv else i for i, lv in enumerate(levels)], counts)
        self._upload("clusters", cluster_bounds(pos[:, :3], faces, node_of), exact=True)
        self._geometry_key = key
        self._num_vertices, self._num_triangles, self._num_generated = nv, nt, gen_v
        self.uploads += 1
        return offsets[:-1]

    def _upload_frame(self, scene: Scene, camera: Camera, tri_offsets: list[int],
                      chunks: list[tuple[int, int]], views: list[ShadowView]) -> list[ShadowMap]:
        """Per-frame data: camera and capacities, chunks, instances, materials, lights, shadow
        views. Returns where each shadow map lives."""
        nodes = [(i, n) for i, n in enumerate(scene.nodes) if n.mesh is not None]
        materials: list[Material] = []
        mat_index: dict[int, int] = {}
        models, mats = [], []
        for _, n in nodes:
            if id(n.material) not in mat_index:
                mat_index[id(n.material)] = len(materials)
                materials.append(n.material)
            mats.append(mat_index[id(n.material)])
            if n.mesh.uvs is None and n.material.uses_textures:
                raise ValueError(f"node {n.name or '?'}: its material has texture maps but the mesh has no uvs")
            models.append(n.world_transform())
        def frame_words(cam: Camera) -> np.ndarray:
            return pk.pack_frame(cam, scene.lights, scene.background, self.small_dim,
                                 self.record_capacity, self.list_capacity, self._num_vertices,
                                 self.clip_capacity)

        self._upload("frame", frame_words(camera))
        # view volumes of the camera and each shadow view, for cull_clusters
        self._upload("view_planes", np.concatenate(
            [pk.pack_view_planes(c) for c in [camera] + [v.camera for v in views]]))
        self._upload("chunk", pk.pack_chunks(chunks))
        levels = [self._tess_level(n) for _, n in nodes]
        # (the instances buffer is written only here; close() forgets the key)
        instance_key = (tuple(np.asarray(m, np.float64).tobytes() for m in models), tuple(mats), tuple(tri_offsets),
                        tuple(i for i, _ in nodes), tuple(levels), tuple(n.material.double_sided for _, n in nodes))
        if instance_key != self._instance_key:
            for (_, n), m in zip(nodes, models, strict=True):
                if not np.all(np.isfinite(m)) or abs(np.linalg.det(m[:3, :3])) < 1e-300:
                    raise ValueError(f"node {n.name or '?'} has a non-finite or singular transform")
                if not np.allclose(m[3], (0, 0, 0, 1)):
                    raise ValueError(f"node {n.name or '?'} has a projective transform; only affine ones are supported")
            cells = [max(lv, 1) ** 2 for lv in levels]
            cone = [0.0 if lv or n.material.double_sided else similarity_scale(m)
                    for (_, n), m, lv in zip(nodes, models, levels, strict=True)]
            self._upload("instances", pk.pack_instances(models, mats, tri_offsets, [i for i, _ in nodes], cells, cone))
            self._instance_key = instance_key
            self._world_stale = True
        textures = list({id(t): t for m in materials for t in m.maps if t is not None}.values())
        key = tuple(t.version for t in textures)
        if key != self._texture_key:
            info, texels = pk.pack_textures(textures)
            self._check_binding("the scene's textures", texels.nbytes)
            self._upload("textures", info, exact=True)
            self._upload("texels", texels, exact=True)
            self._texture_key = key
        self._upload("materials", pk.pack_materials(materials, {id(t): i for i, t in enumerate(textures)}))
        self._upload("lights", pk.pack_lights(scene.lights, views))
        maps = []
        offset = 0
        for v in views:
            maps.append(ShadowMap(v.camera.width, offset))
            offset += v.camera.width ** 2
        if views:
            self._check_binding("shadow maps", 4 * offset)
            self._upload("shadow_frames", np.concatenate([frame_words(v.camera) for v in views]))
            self._upload("shadow_views", pk.pack_shadow_views(views, [m.offset for m in maps]))
            self._buffer("shadow_maps", 4 * offset, exact=True)
        else:
            self._release("shadow_frames", "shadow_views", "shadow_maps")
        return maps

    def _check_binding(self, what: str, nbytes: int) -> None:
        if nbytes > self.max_binding:
            raise ValueError(f"{what} need {nbytes / 2**20:.0f} MiB in one buffer binding; this adapter "
                             f"allows {self.max_binding / 2**20:.0f} MiB (use a smaller image, shadow "
                             "resolution or fewer textures)")

    def _release(self, *names: str) -> None:
        for name in names:
            if name in self._buffers:
                self._buffers.pop(name).destroy()
                self._bind_groups.clear()

    def _frame_buffers(self, width: int, height: int, outputs: set[str], views: list[ShadowView]) -> None:
        """Frame-sized buffers, the requested output buffers (others are released) and the
        growable raster buffers (tile arrays sized for the largest view, shadow maps too)."""
        n = width * height
        ntiles = max([-(-width // pk.TILE) * -(-height // pk.TILE)] +
                     [(v.camera.width // pk.TILE) ** 2 for v in views])
        self._check_binding(f"a {width}x{height} visibility buffer", n * 8)
        self._buffer("vis", n * 8, exact=True)
        readable = _STORAGE | (wgpu.BufferUsage.MAP_READ if self.info.direct_reads else 0)
        for name, bpp in set(_OUT_BUFFERS.values()):
            if name in outputs:
                self._check_binding(f"the {name[4:]} output at {width}x{height}", n * bpp)
                self._buffer(name, n * bpp, readable, exact=True)
            else:
                self._release(name)
        self._buffer("unused", 16)
        self._buffer("unused_read", 256)
        for name in ("tile_count", "tile_fill", "tile_wide", "tile_occluder", "tile_offset", "tile_queue"):
            self._buffer(name, ntiles * 4, exact=True)
        self._buffer("records", self.record_capacity * pk.RECORD_BYTES)
        self._buffer("tile_list", self.list_capacity * 4)
        self._buffer("clip_list", self.clip_capacity * pk.CLIP_ENTRY_BYTES)
        self._buffer("cluster_list", (-(-self.chunk_triangles // CLUSTER) + 1) * 4, exact=True)
        self._buffer("cluster_grid", 16, _STORAGE | wgpu.BufferUsage.INDIRECT)
        self._buffer("status", pk.STATUS_WORDS * 4, readable)
        self._buffer("dispatch", 48, _STORAGE | wgpu.BufferUsage.INDIRECT)
        self._buffer("clip_grid", 16, _STORAGE | wgpu.BufferUsage.INDIRECT)
        self._buffer("shade_grid", 4 * GRID_WORDS, _STORAGE | wgpu.BufferUsage.INDIRECT)
        # shade's lists of pixel blocks (it stops at their lengths in shade_grid): block indices,
        # and for coherent and pair blocks a CoherentBlock, for few blocks a FewBlock
        # (shared/outputs.wgsl)
        self._buffer("pixel_blocks", shade_blocks(width, height) * 4, exact=True)
        self._buffer("coherent_blocks", shade_blocks(width, height) * pk.COHERENT_BLOCK_BYTES, exact=True)
        self._buffer("few_blocks", shade_blocks(width, height) * pk.FEW_BLOCK_BYTES, exact=True)
        for name in ("positions", "normals", "faces", "vert_instance", "world_pos", "clusters",
                     "world_normal", "uvs", "textures", "texels", "tess_rows",
                     "tess_source"):
            self._buffer(name, 16)

    # -- execution ---------------------------------------------------------------------------
    def _bind_group(self, pipeline, step: Dispatch, index: int) -> wgpu.GPUBindGroup:
        key = (step.name, step.defines, index, step.groups[index])
        bg = self._bind_groups.get(key)
        if bg is None:
            entries = []
            for slot, bind in enumerate(step.groups[index]):
                buf = self._buffers[bind.buffer]
                size = buf.size - bind.offset if bind.size is None else bind.size
                entries.append({"binding": slot, "resource": {
                    "buffer": buf, "offset": bind.offset, "size": size}})
            bg = self.device.create_bind_group(
                layout=pipeline.get_bind_group_layout(index), entries=entries)
            self._bind_groups[key] = bg
        return bg

    def _record(self, enc: wgpu.GPUCommandEncoder, step: Step, timestamp: int | None) -> None:
        """Record one clear, copy or dispatch (with timestamp queries 2k, 2k + 1 when given)."""
        if isinstance(step, Clear):
            enc.clear_buffer(self._buffers[step.buffer], step.offset, step.size)
            return
        if isinstance(step, Copy):
            enc.copy_buffer_to_buffer(self._buffers[step.src], step.src_offset, self._buffers[step.dst],
                                      step.dst_offset, step.size)
            return
        pipeline = self.pipelines.get(step.name, step.defines)
        tw = None
        if timestamp is not None:
            tw = {"query_set": self._query_set, "beginning_of_pass_write_index": 2 * timestamp,
                  "end_of_pass_write_index": 2 * timestamp + 1}
        cp = enc.begin_compute_pass(timestamp_writes=tw)
        cp.set_pipeline(pipeline)
        for gi in range(len(step.groups)):
            cp.set_bind_group(gi, self._bind_group(pipeline, step, gi))
        if step.indirect is not None:
            cp.dispatch_workgroups_indirect(self._buffers[step.indirect[0]], step.indirect[1])
        else:
            cp.dispatch_workgroups(*step.grid)
        cp.end()

    def _execute(self, steps: list[Step], reads: list[str],
                 profile: bool) -> tuple[dict[str, bytes], dict[str, float]]:
        """Record and submit the plan, then copy ``reads`` (buffer names) back to the host:
        mapped in place where ``info.direct_reads`` made them mappable, else through one
        staging buffer.

        Per-pass times come from timestamp queries on GPUs. On CPU adapters (lavapipe)
        timestamps do not bracket the work, so ``profile=True`` instead submits every pass on
        its own and waits for it (wall clock; slower overall, honest per pass)."""
        dev = self.device
        timings: dict[str, float] = {}
        dispatches = [s for s in steps if isinstance(s, Dispatch)]
        use_ts = self.info.timestamps and self.info.adapter_type != "CPU" and not profile
        if use_ts:
            count = 2 * len(dispatches)
            if self._query_set is None or self._query_set.count < count:
                if self._query_set is not None:
                    self._query_set.destroy()
                self._query_set = dev.create_query_set(type=wgpu.QueryType.timestamp, count=count)
                self._buffer("timestamps", 8 * count,
                             wgpu.BufferUsage.QUERY_RESOLVE | wgpu.BufferUsage.COPY_SRC)
        enc = dev.create_command_encoder()
        k = 0
        for step in steps:
            if profile and isinstance(step, Dispatch):
                dev.queue.submit([enc.finish()])
                dev.queue.read_buffer(self._buffers["unused"])   # wait for what came before
                t0 = time.perf_counter()
                enc = dev.create_command_encoder()
                self._record(enc, step, None)
                dev.queue.submit([enc.finish()])
                dev.queue.read_buffer(self._buffers["unused"])
                name = step.timing_name
                timings[name] = timings.get(name, 0.0) + (time.perf_counter() - t0) * 1e3
                enc = dev.create_command_encoder()
                continue
            self._record(enc, step, k if use_ts and isinstance(step, Dispatch) else None)
            k += isinstance(step, Dispatch)
        if use_ts:
            reads = reads + ["timestamps"]
            enc.resolve_query_set(self._query_set, 0, 2 * k, self._buffers["timestamps"], 0)
        # buffers created mappable (direct_reads) are read in place, the others through staging
        direct = [n for n in reads if self._buffers[n].usage & wgpu.BufferUsage.MAP_READ]
        staged = [n for n in reads if n not in direct]
        offsets, total = [], 0
        for name in staged:
            offsets.append(total)
            total += self._buffers[name].size
        if staged:
            staging = self._buffer("staging", total, wgpu.BufferUsage.MAP_READ | wgpu.BufferUsage.COPY_DST)
            for name, off in zip(staged, offsets, strict=True):
                enc.copy_buffer_to_buffer(self._buffers[name], 0, staging, off, self._buffers[name].size)
        dev.queue.submit([enc.finish()])
        t0 = time.perf_counter()
        data: dict[str, np.ndarray] = {}
        if staged:
            staging.map_sync(wgpu.MapMode.READ, 0, total)
            try:
                raw = staging.read_mapped(0, total, copy=False)
                data = {name: np.frombuffer(raw, np.uint8, self._buffers[name].size, off).copy()
                        for name, off in zip(staged, offsets, strict=True)}
            finally:
                staging.unmap()     # a buffer left mapped would fail every later submit
        for name in direct:
            b = self._buffers[name]
            b.map_sync(wgpu.MapMode.READ)
            try:
                data[name] = np.frombuffer(b.read_mapped(copy=False), np.uint8).copy()
            finally:
                b.unmap()
        timings[PROFILED_WAIT if profile else WAIT] = (time.perf_counter() - t0) * 1e3
        if use_ts:
            ts = data.pop("timestamps").view(np.uint64)[: 2 * k].astype(np.int64)
            for step, (a, b) in zip(dispatches, ts.reshape(-1, 2), strict=True):
                timings[step.timing_name] = timings.get(step.timing_name, 0.0) + max(0, b - a) / 1e6
        return data, timings

    # -- public ------------------------------------------------------------------------------
    def render(self, scene: Scene, camera: Camera, outputs: Iterable[str] = DEFAULT_OUTPUTS,
               profile: bool = False) -> Frame:
        """Render ``scene`` through ``camera`` and read back ``outputs`` (any of
        ``OUTPUTS``; all but ``color_linear`` by default). ``frame.timings`` holds ms per pass
        (GPU timestamps where trustworthy, or with ``profile=True`` wall clock per pass),
        plus ``total``."""
        t_start = time.perf_counter()
        outputs = tuple(dict.fromkeys(outputs))
        unknown = [o for o in outputs if o not in OUTPUTS]
        if unknown:
            raise ValueError(f"unknown outputs {unknown}; choose from {OUTPUTS}")
        if not isinstance(scene, Scene) or not isinstance(camera, Camera):
            raise TypeError("render(scene, camera) takes a wgraster.Scene and a wgraster.Camera")
        w, h = camera.width, camera.height
        tri_offsets = self._upload_geometry(scene)
        nt = self._num_triangles
        views = shadow_views(scene) if nt else []
        out_buffers = list(dict.fromkeys(["out_color"] + [_OUT_BUFFERS[o][0] for o in outputs]))
        reads = [b for b in out_buffers if b != "out_color" or "color" in outputs] + ["status"]
        while True:
            chunks = [(s, min(self.chunk_triangles, nt - s)) for s in range(0, nt, self.chunk_triangles)]
            self._frame_buffers(w, h, set(out_buffers), views)
            maps = self._upload_frame(scene, camera, tri_offsets, chunks, views)
            mats = [n.material for n in scene.nodes if n.mesh is not None]
            gouraud = any(m.shading == "gouraud" for m in mats)
            if gouraud:
                self._check_binding("Gouraud vertex colours", self._num_vertices * 32)
                self._buffer("vertex_color", self._num_vertices * 32, exact=True)
            else:
                self._release("vertex_color")
            features = lighting_defines(scene.lights) | (
                {"DETAIL"} if any(m.uses_textures for m in mats) else set())
            steps = build_plan(self._num_vertices, chunks, w, h, self.info.vis64, frozenset(out_buffers),
                               gouraud, maps, features, self._num_generated, self.occlusion_culling,
                               self.cluster_culling, single_instance=len(mats) == 1,
                               transform=self._world_stale)
            data, timings = self._execute(steps, reads, profile)
            self._world_stale = False
            status = data["status"].view(np.uint32)
            if status[pk.STATUS_NONFINITE]:
                raise ValueError(
                    f"{status[pk.STATUS_NONFINITE]} triangles have NaN/inf clip-space "
                    "coordinates (check transforms and camera)")
            if status[pk.STATUS_FLAGS] == 0:
                break
            self._grow(int(status[pk.STATUS_RECORDS_MAX]), int(status[pk.STATUS_LIST_MAX]),
                       int(status[pk.STATUS_CLIP_MAX]))
        timings[TOTAL] = (time.perf_counter() - t_start) * 1e3
        return self._frame(camera, outputs, data, timings)

    def _grow(self, records: int, entries: int, clipped: int) -> None:
        """After an overflow: enlarge the record / tile-list / clip-list buffers to what the
        frame needed, or split the triangles into smaller chunks when that would pass the
        binding limit."""
        self.retries += 1
        max_records = self.max_binding // pk.RECORD_BYTES
        max_entries = self.max_binding // 4
        max_clipped = self.max_binding // pk.CLIP_ENTRY_BYTES
        self.clip_capacity = min(max_clipped, max(self.clip_capacity, int(clipped * 1.25) + 64))
        if records > max_records or entries > max_entries:
            if self.chunk_triangles == 1:
                raise RuntimeError("a single triangle overflows the tile lists")
            self.chunk_triangles = max(1, self.chunk_triangles // 2)
        self.record_capacity = min(max_records, max(self.record_capacity, int(records * 1.25) + 64))
        self.list_capacity = min(max_entries, max(self.list_capacity, int(entries * 1.25) + 256))

    def _frame(self, camera: Camera, outputs: tuple[str, ...], data: dict[str, bytes],
               timings: dict[str, float]) -> Frame:
        # data holds this frame's own copies of the buffers: the outputs are views of them
        h, w = camera.height, camera.width
        f = Frame(camera=camera, timings=timings, meta={
            "device": self.info.name, "visibility_path": self.info.visibility_path,
            "width": w, "height": h})
        if "color" in outputs:
            f.color = np.frombuffer(data["out_color"], np.uint8)[: h * w * 4].reshape(h, w, 4)
        if "color_linear" in outputs:
            f.color_linear = np.frombuffer(data["out_linear"], np.float32)[: h * w * 4].reshape(h, w, 4)
        if "depth" in outputs:
            f.depth = np.frombuffer(data["out_depth"], np.float32)[: h * w].reshape(h, w)
        if "normal" in outputs:
            f.normal = np.frombuffer(data["out_normal"], np.float32)[: h * w * 3].reshape(h, w, 3)
        if "triangle_id" in outputs or "instance_id" in outputs:
            ids = np.frombuffer(data["out_ids"], np.int32)[: h * w * 2].reshape(h, w, 2)
            if "triangle_id" in outputs:
                f.triangle_id = ids[..., 0].copy()
            if "instance_id" in outputs:
                f.instance_id = ids[..., 1].copy()
        return f
