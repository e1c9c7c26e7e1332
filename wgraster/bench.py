"""Benchmark: wgraster's compute pipeline against a plain wgpu render pipeline.

Both draw the same scene on the same device in the same run: the render pipeline is a vertex
+ fragment shader with a hardware depth test (depth32float) and the Phong model of
``wgsl/shared/lighting.wgsl`` (the very same WGSL, included verbatim), with the same matrices,
lights and materials packed by ``wgraster.packing``. Each frame of either renderer includes the
readback of colour and depth into numpy arrays. Warm-up frames are excluded; the frames of the
two renderers are interleaved so that load from other processes hits both alike.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import wgpu

from . import packing as pk
from .camera import Camera
from .cli import parse_size
from .plan import SHADOW_LABEL
from .renderer import HOST_TIMINGS, Renderer, lighting_defines
from .scene import AmbientLight, DirectionalLight, Material, Mesh, Scene
from .shaders import override_constants, preprocess_source
from .shadows import ShadowView, shadow_views
from .transforms import translate

Size = tuple[int, int]
DEFAULT_SIZES: list[Size] = [(512, 512), (1920, 1080)]
QUICK_SIZES: list[Size] = [(256, 256)]
QUICK_SCENES = ["ico2", "ico4", "overdraw"]
SWEEP_SUBDIVISIONS = (2, 4, 5, 6, 7, 8)
SWEEP_SIZES: list[Size] = [(256, 256), (512, 512), (1024, 1024), (1920, 1080)]
FOV_Y = 45.0
LEGEND = ("ratio = wgraster / render pipeline; Mtri/s and Mpix/s are wgraster's; mask diff = pixels "
          "covered by exactly one renderer; colour diff = mean |RGB difference| (0..255) where both "
          "cover.")
_MAP_READ = wgpu.BufferUsage.MAP_READ | wgpu.BufferUsage.COPY_DST

# -- scenes ------------------------------------------------------------------------------------


def _lit(scene: Scene) -> Scene:
    scene.add(DirectionalLight(direction=(-0.4, -0.7, -0.6)))
    scene.add(AmbientLight(intensity=0.25))
    return scene


def _icosphere(subdivisions: int) -> Mesh:
    import trimesh

    return Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=subdivisions))


def icosphere_scene(subdivisions: int) -> Scene:
    """One unit icosphere (20 * 4**subdivisions triangles)."""
    scene = Scene()
    scene.add(_icosphere(subdivisions))
    return _lit(scene)


def sphere_grid_scene(n: int = 8, subdivisions: int = 4) -> Scene:
    """An n x n grid of unit icospheres in the xy plane, 2.5 apart, sharing one mesh."""
    scene = Scene()
    mesh = _icosphere(subdivisions)
    colors = [(0.8, 0.3, 0.3), (0.3, 0.8, 0.3), (0.3, 0.4, 0.9), (0.8, 0.8, 0.3)]
    materials = [Material(color=c) for c in colors]
    for i in range(n):
        for j in range(n):
            offset = 2.5 * (np.array([i, j, 0.0]) - (n - 1) / 2)
            scene.add(mesh, materials[(i + j) % len(materials)], translate(*offset))
    return _lit(scene)


def overdraw_scene(count: int = 2000, seed: int = 5) -> Scene:
    """``count`` large double-sided triangles (circumradius 0.45, slightly tilted) facing the
    camera at random depths over a 2 x 2 square: about 60 layers deep on average over the
    pixels they cover (intersecting, so no drawing order is right)."""
    rng = np.random.default_rng(seed)
    centre = np.column_stack([rng.uniform(-1, 1, (count, 2)), rng.uniform(-0.5, 0.5, count)])
    angle = rng.uniform(0, 2 * np.pi, (count, 1)) + np.array([0.0, 2 / 3, 4 / 3]) * np.pi
    tilt = rng.uniform(-0.3, 0.3, angle.shape)
    corners = np.stack([np.cos(angle), np.sin(angle), tilt], axis=-1) * 0.45
    positions = (centre[:, None, :] + corners).reshape(-1, 3)
    faces = np.arange(3 * count).reshape(count, 3)
    scene = Scene()
    scene.add(Mesh.from_arrays(positions, faces), Material(color=(0.9, 0.55, 0.2), double_sided=True))
    return _lit(scene)


SCENES: dict[str, Callable[[], Scene]] = {
    "ico2": lambda: icosphere_scene(2),
    "ico4": lambda: icosphere_scene(4),
    "ico6": lambda: icosphere_scene(6),
    "ico7": lambda: icosphere_scene(7),
    "ico8": lambda: icosphere_scene(8),
    "grid8x8": sphere_grid_scene,
    "overdraw": overdraw_scene,
    "shadows": lambda: shadow_scene(True),
}


def framing_camera(scene: Scene, width: int, height: int) -> Camera:
    """The benchmark's camera: 45 degrees vertical, holding the scene's bounding sphere,
    seen from the front, a little from the right and above."""
    centre, radius = scene.bounding_sphere()
    return Camera.framing(centre, radius, width, height, fov_y=FOV_Y)


def num_triangles(scene: Scene) -> int:
    """Triangles of every mesh node, before culling."""
    return sum(n.mesh.num_triangles for n in scene.nodes if n.mesh is not None)


# -- the plain render pipeline -----------------------------------------------------------------

_RENDER_WGSL = """
#import types
#import color
#import fixed
#import shadow
#import texture
#import surface
#import lighting

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> instances: array<Instance>;
@group(0) @binding(2) var<storage, read> materials: array<Material>;
@group(0) @binding(3) var<uniform> lights: array<Light, MAX_LIGHTS>;
// declared for the shared lighting code; with SHADOWS (and SHADOW_TEXTURE) the shadow views
// and the shadow maps as layers of a depth texture are bound, the others never are
@group(1) @binding(0) var<storage, read> shadow_views: array<ShadowView>;
@group(1) @binding(1) var<storage, read> shadow_maps: array<u32>;
@group(1) @binding(2) var<storage, read> textures: array<TextureInfo>;
@group(1) @binding(3) var<storage, read> texels: array<vec4f>;
@group(1) @binding(4) var shadow_depth: texture_depth_2d_array;

struct Varyings {
    @builtin(position) clip: vec4f,
    @location(0) world: vec3f,
    @location(1) normal: vec3f,
    @location(2) @interpolate(flat) material: u32,
}

// As transform.wgsl (model -> world, normal matrix, unit world normal) and setup (world -> clip).
@vertex
fn vs_main(@location(0) pos: vec3f, @location(1) nrm: vec3f, @location(2) inst_index: u32) -> Varyings {
    let inst = instances[inst_index];
    let w = inst.model * vec4f(pos, 1.0);
    let n = (inst.normal_matrix * vec4f(nrm, 0.0)).xyz;
    let len = length(n);
    var out: Varyings;
    out.clip = frame.view_proj * vec4f(w.xyz, 1.0);
    out.world = w.xyz;
    out.normal = select(vec3f(0.0), n / len, len > 0.0);
    out.material = inst.material;
    return out;
}

// As shade.wgsl's Phong branch: interpolated normal, renormalized, flipped on the visible back
// face of a double-sided material, lit by illuminate(), encoded to sRGB.
@fragment
fn fs_main(v: Varyings, @builtin(front_facing) front: bool) -> @location(0) vec4f {
    let m = materials[v.material];
    let sgn = select(1.0, -1.0, m.double_sided != 0u && !front);
    let n = normalize(v.normal) * sgn;
    return vec4f(linear_to_srgb(illuminate(m.lit, v.world, n, v.world, n)), 1.0);
}
"""

# The shadow maps' pass: depth only (no fragment shader), both faces, into one layer each.
_SHADOW_WGSL = """
#import types

@group(0) @binding(0) var<uniform> light_view_proj: mat4x4f;
@group(0) @binding(1) var<storage, read> instances: array<Instance>;

@vertex
fn vs_shadow(@location(0) pos: vec3f, @location(2) inst_index: u32) -> @builtin(position) vec4f {
    return light_view_proj * vec4f((instances[inst_index].model * vec4f(pos, 1.0)).xyz, 1.0);
}
"""


# positions, normals (float32x3) and the instance index (uint32) per vertex
_VERTEX_BUFFERS = [
    {"array_stride": 12, "attributes": [{"format": "float32x3", "offset": 0, "shader_location": 0}]},
    {"array_stride": 12, "attributes": [{"format": "float32x3", "offset": 0, "shader_location": 1}]},
    {"array_stride": 4, "attributes": [{"format": "uint32", "offset": 0, "shader_location": 2}]},
]


def _align(n: int, a: int) -> int:
    return -(-n // a) * a


class RenderPipelineBaseline:
    """The scene drawn by a plain wgpu render pipeline (rgba8unorm colour with the sRGB encode
    of color.wgsl, depth32float with ``less``), colour and depth read back each frame.

    Implements the Phong shading mode only (the benchmark's scenes use nothing else); culling
    follows each material's ``double_sided`` as in wgraster. Shadow maps, where the scene's
    lights ask for them, are drawn first by a depth-only pass per map (both faces, the light
    cameras of ``wgraster.shadows``) into the layers of one depth texture, which the same
    shadow lookup as wgraster's reads (``SHADOW_TEXTURE`` in shared/shadow.wgsl); all maps
    must then have one resolution.
    """

    def __init__(self, device: wgpu.GPUDevice):
        self.device = device
        vertex, fragment = wgpu.ShaderStage.VERTEX, wgpu.ShaderStage.FRAGMENT
        stages = vertex | fragment
        entries = [{"binding": 0, "visibility": stages, "buffer": {"type": "uniform"}}]
        entries += [{"binding": b, "visibility": stages, "buffer": {"type": "read-only-storage"}}
                    for b in (1, 2)]
        entries.append({"binding": 3, "visibility": stages, "buffer": {"type": "uniform"}})  # lights
        self.group_layout = device.create_bind_group_layout(entries=entries)
        self.shadow_group_layout = device.create_bind_group_layout(entries=[
            {"binding": 0, "visibility": fragment, "buffer": {"type": "read-only-storage"}},
            {"binding": 4, "visibility": fragment,
             "texture": {"sample_type": "depth", "view_dimension": "2d-array"}}])
        self.layouts = {False: device.create_pipeline_layout(bind_group_layouts=[self.group_layout]),
                        True: device.create_pipeline_layout(
                            bind_group_layouts=[self.group_layout, self.shadow_group_layout])}
        self.view_group_layout = device.create_bind_group_layout(entries=[
            {"binding": 0, "visibility": vertex, "buffer": {"type": "uniform"}},
            {"binding": 1, "visibility": vertex, "buffer": {"type": "read-only-storage"}}])
        module = device.create_shader_module(label="bench_shadow", code=preprocess_source(_SHADOW_WGSL))
        self.shadow_pipeline = device.create_render_pipeline(
            layout=device.create_pipeline_layout(bind_group_layouts=[self.view_group_layout]),
            vertex={"module": module, "entry_point": "vs_shadow",
                    "buffers": [_VERTEX_BUFFERS[0], _VERTEX_BUFFERS[2]]},   # no normals
            primitive={"topology": "triangle-list", "cull_mode": "none"},
            depth_stencil={"format": "depth32float", "depth_write_enabled": True, "depth_compare": "less"})
        # per set of lighting defines, as wgraster's own (light kinds, their count fixed when
        # small, SHADOWS): pipeline per cull mode
        self._variants: dict[frozenset[str], dict[str, wgpu.GPURenderPipeline]] = {}
        self.pipelines: dict[str, wgpu.GPURenderPipeline] = {}
        self._buffers: list[wgpu.GPUBuffer] = []
        self._size: Size | None = None
        self.shadow_texture: wgpu.GPUTexture | None = None
        self.shadow_passes: list[tuple[wgpu.GPUTextureView, wgpu.GPUBindGroup]] = []
        self.shadow_group: wgpu.GPUBindGroup | None = None

    def _compile(self, defines: frozenset[str]) -> dict[str, wgpu.GPURenderPipeline]:
        if defines not in self._variants:
            module = self.device.create_shader_module(
                label="bench_render", code=preprocess_source(_RENDER_WGSL, defines))
            self._variants[defines] = {cull: self._pipeline(module, cull, override_constants(defines),
                                                            "SHADOWS" in defines)
                                       for cull in ("back", "none")}
        return self._variants[defines]

    def _pipeline(self, module, cull: str, constants: dict[str, float], shadows: bool) -> wgpu.GPURenderPipeline:
        return self.device.create_render_pipeline(
            layout=self.layouts[shadows],
            vertex={"module": module, "entry_point": "vs_main", "buffers": _VERTEX_BUFFERS},
            primitive={"topology": "triangle-list", "front_face": "ccw", "cull_mode": cull},
            depth_stencil={"format": "depth32float", "depth_write_enabled": True,
                           "depth_compare": "less"},
            fragment={"module": module, "entry_point": "fs_main", "constants": constants,
                      "targets": [{"format": "rgba8unorm"}]},
        )

    def _upload(self, data: np.ndarray, usage: int) -> wgpu.GPUBuffer:
        buf = self.device.create_buffer_with_data(data=np.ascontiguousarray(data), usage=usage)
        self._buffers.append(buf)
        return buf

    def load(self, scene: Scene) -> None:
        """Upload the scene's geometry, instances, materials, lights and shadow views (once
        per scene: the light cameras depend on the scene's bounds only)."""
        self.release()
        views = shadow_views(scene)
        if len({v.camera.width for v in views}) > 1:
            raise ValueError("the benchmark's render pipeline needs every shadow map at one resolution")
        defines = lighting_defines(scene.lights)
        self.pipelines = self._compile(defines | {"SHADOWS", "SHADOW_TEXTURE"} if views else defines)
        nodes = [n for n in scene.nodes if n.mesh is not None]
        materials: list[Material] = []
        mat_index: dict[int, int] = {}
        for n in nodes:
            if id(n.material) not in mat_index:
                mat_index[id(n.material)] = len(materials)
                materials.append(n.material)
        starts = np.cumsum([0] + [len(n.mesh.positions) for n in nodes])
        vertex = wgpu.BufferUsage.VERTEX
        storage = wgpu.BufferUsage.STORAGE
        self.vertex_buffers = [
            self._upload(np.concatenate([n.mesh.positions for n in nodes]).astype(np.float32), vertex),
            self._upload(np.concatenate([n.mesh.normals for n in nodes]).astype(np.float32), vertex),
            self._upload(np.repeat(np.arange(len(nodes), dtype=np.uint32), np.diff(starts)), vertex),
        ]
        faces = [n.mesh.faces.astype(np.uint32) + np.uint32(s)
                 for n, s in zip(nodes, starts[:-1], strict=True)]
        indices = np.concatenate(faces)
        self.index_buffer = self._upload(indices, wgpu.BufferUsage.INDEX)
        self.index_count = indices.size
        # Consecutive nodes with the same cull mode share one draw call.
        self.draws: list[list] = []
        first = 0
        for n in nodes:
            cull = "none" if n.material.double_sided else "back"
            count = 3 * n.mesh.num_triangles
            if self.draws and self.draws[-1][0] == cull:
                self.draws[-1][2] += count
            else:
                self.draws.append([cull, first, count])
            first += count
        tri_offsets = np.cumsum([0] + [n.mesh.num_triangles for n in nodes])[:-1].tolist()
        instances = self._upload(pk.pack_instances(
            [n.world_transform() for n in nodes], [mat_index[id(n.material)] for n in nodes], tri_offsets,
            list(range(len(nodes))), [1] * len(nodes)), storage)
        self.frame_buffer = self._upload(np.zeros(pk.FRAME_BYTES // 4, np.uint32),
                                         wgpu.BufferUsage.UNIFORM | wgpu.BufferUsage.COPY_DST)
        resources = [self.frame_buffer, instances,
                     self._upload(pk.pack_materials(materials, {}), storage),
                     self._upload(pk.pack_lights(scene.lights, views),
                                  wgpu.BufferUsage.UNIFORM | wgpu.BufferUsage.COPY_DST)]
        self.bind_group = self.device.create_bind_group(layout=self.group_layout, entries=[
            {"binding": i, "resource": {"buffer": b, "offset": 0, "size": b.size}}
            for i, b in enumerate(resources)])
        self._shadow_maps(views, instances)

    def _shadow_maps(self, views: list[ShadowView], instances: wgpu.GPUBuffer) -> None:
        """The depth texture with one layer per shadow view, a bind group per view for its
        pass, and the main pass's group 1 (the views and the texture)."""
        if not views:
            return
        r = views[0].camera.width
        self.shadow_texture = self.device.create_texture(
            size=(r, r, len(views)), format="depth32float",
            usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.TEXTURE_BINDING)
        for k, v in enumerate(views):
            view_proj = pk.mat_cols(v.camera.projection_matrix @ v.camera.view_matrix)
            matrix = self._upload(view_proj.astype(np.float32), wgpu.BufferUsage.UNIFORM)
            group = self.device.create_bind_group(layout=self.view_group_layout, entries=[
                {"binding": 0, "resource": {"buffer": matrix, "offset": 0, "size": matrix.size}},
                {"binding": 1, "resource": {"buffer": instances, "offset": 0, "size": instances.size}}])
            layer = self.shadow_texture.create_view(dimension="2d", base_array_layer=k, array_layer_count=1)
            self.shadow_passes.append((layer, group))
        # under SHADOW_TEXTURE a view's map word holds its layer rather than its first texel
        packed = self._upload(pk.pack_shadow_views(views, list(range(len(views)))), wgpu.BufferUsage.STORAGE)
        self.shadow_group = self.device.create_bind_group(layout=self.shadow_group_layout, entries=[
            {"binding": 0, "resource": {"buffer": packed, "offset": 0, "size": packed.size}},
            {"binding": 4, "resource": self.shadow_texture.create_view(dimension="2d-array")}])

    def _targets(self, width: int, height: int) -> None:
        if self._size == (width, height):
            return
        self._size = (width, height)
        usage = wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC
        self.color = self.device.create_texture(size=(width, height, 1), format="rgba8unorm", usage=usage)
        self.depth = self.device.create_texture(size=(width, height, 1), format="depth32float", usage=usage)
        self.views = (self.color.create_view(), self.depth.create_view())
        self.row_bytes = _align(width * 4, 256)
        self.staging = self.device.create_buffer(size=2 * self.row_bytes * height, usage=_MAP_READ)

    def _bind_geometry(self, rp: wgpu.GPURenderPassEncoder, buffers: list[wgpu.GPUBuffer]) -> None:
        for slot, buf in enumerate(buffers):
            rp.set_vertex_buffer(slot, buf)
        rp.set_index_buffer(self.index_buffer, "uint32")

    def render(self, scene: Scene, camera: Camera) -> tuple[np.ndarray, np.ndarray]:
        """Draw the loaded scene (its shadow maps first); returns colour (H, W, 4) uint8 and
        NDC depth (H, W) float32 (1.0 where nothing was drawn)."""
        w, h = camera.width, camera.height
        self._targets(w, h)
        dev = self.device
        dev.queue.write_buffer(self.frame_buffer, 0, pk.pack_frame(camera, scene.lights,
                                                                   scene.background, 0, 0, 0, 0))
        enc = dev.create_command_encoder()
        for layer, group in self.shadow_passes:
            sp = enc.begin_render_pass(color_attachments=[], depth_stencil_attachment={
                "view": layer, "depth_clear_value": 1.0, "depth_load_op": "clear", "depth_store_op": "store"})
            sp.set_pipeline(self.shadow_pipeline)
            sp.set_bind_group(0, group)
            self._bind_geometry(sp, [self.vertex_buffers[0], self.vertex_buffers[2]])
            sp.draw_indexed(self.index_count)
            sp.end()
        rp = enc.begin_render_pass(
            color_attachments=[{"view": self.views[0], "clear_value": scene.background,
                                "load_op": "clear", "store_op": "store"}],
            depth_stencil_attachment={"view": self.views[1], "depth_clear_value": 1.0,
                                      "depth_load_op": "clear", "depth_store_op": "store"})
        rp.set_bind_group(0, self.bind_group)
        if self.shadow_group is not None:
            rp.set_bind_group(1, self.shadow_group)
        self._bind_geometry(rp, self.vertex_buffers)
        for cull, first, count in self.draws:
            rp.set_pipeline(self.pipelines[cull])
            rp.draw_indexed(count, 1, first)
        rp.end()
        half = self.row_bytes * h
        for k, tex in enumerate((self.color, self.depth)):
            enc.copy_texture_to_buffer(
                {"texture": tex, "mip_level": 0, "origin": (0, 0, 0)},
                {"buffer": self.staging, "offset": k * half, "bytes_per_row": self.row_bytes,
                 "rows_per_image": h}, (w, h, 1))
        dev.queue.submit([enc.finish()])
        self.staging.map_sync(wgpu.MapMode.READ)
        try:    # one copy per output out of the mapped staging buffer, as wgraster's reads
            raw = np.frombuffer(self.staging.read_mapped(copy=False), np.uint8)
            rows = raw.reshape(2, h, self.row_bytes)[:, :, : 4 * w]
            color = rows[0].reshape(h, w, 4).copy()
            depth = rows[1].copy().view(np.float32).reshape(h, w)
        finally:
            self.staging.unmap()
        return color, depth

    def release(self) -> None:
        """Free the scene's buffers and shadow maps (targets are kept for the next scene of the
        same size)."""
        for b in self._buffers:
            b.destroy()
        self._buffers.clear()
        if self.shadow_texture is not None:
            self.shadow_texture.destroy()
        self.shadow_texture, self.shadow_passes, self.shadow_group = None, [], None


# -- measuring ---------------------------------------------------------------------------------


def rss_bytes() -> int | None:
    """Resident set size of this process (VmRSS of /proc/self/status), None off Linux."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


@dataclass
class Row:
    """One (scene, size) measurement."""

    scene: str
    size: Size
    triangles: int
    wg_ms: float
    rp_ms: float
    passes: dict[str, float]        # median ms per entry of Frame.timings
    coverage: float                 # fraction of pixels wgraster hit
    mask_diff: float                # fraction of pixels hit by exactly one renderer
    color_diff: float               # mean |RGB difference| (0..255) where both hit
    gpu_bytes: int                  # Renderer.gpu_bytes after the frames
    rss: list[int] = field(default_factory=list)  # RSS after each wgraster frame

    @property
    def ratio(self) -> float:
        return self.wg_ms / self.rp_ms


TRANSFORM_AFTER_CHANGE = "transform (scene changed)"    # per-pass column: not in the timed frames


def measure(renderer: Renderer, baseline: RenderPipelineBaseline, name: str, scene: Scene,
            size: Size, frames: int, warmup: int) -> Row:
    """Median frame times of both renderers on one scene and size, and their agreement."""
    camera = framing_camera(scene, *size)
    wg_times, rp_times, rss = [], [], []
    timings: list[dict[str, float]] = []
    for i in range(warmup + frames):
        t0 = time.perf_counter()
        frame = renderer.render(scene, camera, outputs=("color", "depth"))
        t1 = time.perf_counter()
        color, ndc_depth = baseline.render(scene, camera)
        t2 = time.perf_counter()
        if i >= warmup:
            wg_times.append((t1 - t0) * 1e3)
            rp_times.append((t2 - t1) * 1e3)
            timings.append(frame.timings)
            rss.append(rss_bytes() or 0)
    hit_wg = np.isfinite(frame.depth)
    hit_rp = ndc_depth < 1.0
    both = hit_wg & hit_rp
    diff = np.abs(frame.color[..., :3].astype(np.int16) - color[..., :3].astype(np.int16))
    if renderer.info.adapter_type == "CPU":
        # timestamps do not bracket the work on lavapipe: one extra frame with every pass
        # submitted and waited for on its own gives the breakdown
        timings = [renderer.render(scene, camera, outputs=("color", "depth"), profile=True).timings]
    names = dict.fromkeys(name for t in timings for name in t)
    passes = {k: statistics.median(float(t.get(k, 0.0)) for t in timings) for k in names}
    # the frames above move nothing, so they skip transform; what it costs when a node moves
    renderer.invalidate()
    moved = renderer.render(scene, camera, outputs=("color", "depth"), profile=True).timings
    passes[TRANSFORM_AFTER_CHANGE] = moved.get("transform", 0.0)
    return Row(name, size, num_triangles(scene), statistics.median(wg_times),
               statistics.median(rp_times), passes, float(hit_wg.mean()), float(np.mean(hit_wg != hit_rp)),
               float(diff[both].mean()) if both.any() else 0.0, renderer.gpu_bytes, rss)


def shadow_scene(shadows: bool) -> Scene:
    """Three icospheres (subdivision 5) on a floor under a directional and a spot light, with
    or without (default, 1024^2) shadow maps on both."""
    from .demo import floor_mesh
    from .scene import Shadow, SpotLight

    scene = Scene()
    sphere = _icosphere(5)
    for x in (-2.2, 0.0, 2.2):
        scene.add(sphere, transform=translate(x, 0, 0))
    scene.add(floor_mesh(5, 16, -1.0), material=Material(color=(0.7, 0.7, 0.7), ks=0.05))
    shadow = Shadow() if shadows else False
    scene.add(DirectionalLight(direction=(-0.4, -1.0, -0.5), shadow=shadow))
    scene.add(SpotLight(position=(0, 4, 2), direction=(0, -1, -0.4), intensity=15, shadow=shadow))
    scene.add(AmbientLight(intensity=0.2))
    return scene


def shadow_cost_table(renderer: Renderer, sizes: list[Size], frames: int, warmup: int) -> str:
    """What the shadow maps cost wgraster: the same scene with and without them (the main
    table's ``shadows`` rows hold the scene with its maps against the render pipeline's)."""
    body = []
    for size in sizes:
        ms = {}
        for shadows in (False, True):
            scene = shadow_scene(shadows)
            camera = framing_camera(scene, *size)
            times = []
            for i in range(warmup + frames):
                t0 = time.perf_counter()
                renderer.render(scene, camera, outputs=("color", "depth"))
                if i >= warmup:
                    times.append((time.perf_counter() - t0) * 1e3)
            ms[shadows] = statistics.median(times)
            if shadows:
                prof = renderer.render(scene, camera, outputs=("color", "depth"), profile=True).timings
                shadow_ms = sum(v for k, v in prof.items() if k.startswith(SHADOW_LABEL))
        body.append([_size(size), f"{ms[False]:.1f}", f"{ms[True]:.1f}", f"{ms[True] - ms[False]:.1f}",
                     f"{ms[True] / ms[False]:.2f}", f"{shadow_ms:.1f}"])
    return markdown_table(["size", "no shadows ms", "2 shadow maps ms", "cost ms", "ratio",
                           "shadow passes ms (profiled)"], body)


def run_rows(renderer: Renderer, scenes: dict[str, Callable[[], Scene]], sizes: list[Size],
             frames: int, warmup: int) -> list[Row]:
    """Measure every scene at every size with one wgraster renderer and one baseline."""
    baseline = RenderPipelineBaseline(renderer.device)
    rows = []
    for name, build in scenes.items():
        scene = build()
        baseline.load(scene)
        for size in sizes:
            row = measure(renderer, baseline, name, scene, size, frames, warmup)
            print(f"  {name} {size[0]}x{size[1]}: wgraster {row.wg_ms:.1f} ms, "
                  f"render pipeline {row.rp_ms:.1f} ms", file=sys.stderr, flush=True)
            rows.append(row)
    baseline.release()
    return rows


# -- reports -----------------------------------------------------------------------------------


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _size(s: Size) -> str:
    return f"{s[0]}x{s[1]}"


def results_table(rows: list[Row]) -> str:
    """The main table: frame times, ratio, throughput and agreement."""
    return markdown_table(
        ["scene", "size", "triangles", "wgraster ms", "render-pipeline ms", "ratio", "Mtri/s",
         "Mpix/s", "coverage %", "mask diff %", "colour diff"],
        [[r.scene, _size(r.size), f"{r.triangles:,}", f"{r.wg_ms:.1f}", f"{r.rp_ms:.1f}",
          f"{r.ratio:.2f}", f"{r.triangles / r.wg_ms / 1e3:.2f}",
          f"{r.size[0] * r.size[1] / r.wg_ms / 1e3:.1f}", f"{100 * r.coverage:.1f}",
          f"{100 * r.mask_diff:.3f}",
          f"{r.color_diff:.2f}"] for r in rows])


SHADOW_PASSES = "shadow maps"     # per-pass column: every pass of every shadow view, summed


def passes_table(rows: list[Row]) -> str:
    """Per-pass medians of ``Frame.timings`` (ms) for every row (the shadow views' passes in
    one column), and the sum of the GPU passes (every entry but the host-side
    ``HOST_TIMINGS`` and the scene-change transform, which the timed frames skip) to hold
    against the host's wait."""
    shadows = any(k.startswith(SHADOW_LABEL) for r in rows for k in r.passes)

    def cells(r: Row) -> dict[str, float]:
        out = {SHADOW_PASSES: 0.0} if shadows else {}
        for k, v in r.passes.items():
            key = SHADOW_PASSES if k.startswith(SHADOW_LABEL) else k
            out[key] = out.get(key, 0.0) + v
        return out
    table = [cells(r) for r in rows]
    keys = list(dict.fromkeys(k for t in table for k in t))
    gpu = [k for k in keys if k not in HOST_TIMINGS and k != TRANSFORM_AFTER_CHANGE]
    return markdown_table(
        ["scene", "size"] + keys + ["sum of passes"],
        [[r.scene, _size(r.size)] + [f"{t.get(k, 0.0):.2f}" for k in keys]
         + [f"{sum(t.get(k, 0.0) for k in gpu):.2f}"] for r, t in zip(rows, table, strict=True)])


def memory_table(rows: list[Row]) -> str:
    """Peak ``Renderer.gpu_bytes`` and process RSS over each scene's rows."""
    out = []
    for name in dict.fromkeys(r.scene for r in rows):
        mine = [r for r in rows if r.scene == name]
        rss = [x for r in mine for x in r.rss]
        out.append([name, f"{mine[0].triangles:,}", f"{max(r.gpu_bytes for r in mine) / 2**20:.1f}",
                    f"{max(rss) / 2**20:.0f}" if rss and max(rss) else "n/a"])
    return markdown_table(["scene", "triangles", "peak wgraster GPU MiB", "peak RSS MiB"], out)


def machine_line(renderer: Renderer) -> str:
    """Adapter, driver and host in one line."""
    i = renderer.info
    return (f"device: {i.name} ({i.adapter_type}, {i.backend}, {i.driver}); "
            f"visibility: {i.visibility_path}; wgpu-py {wgpu.__version__}; "
            f"{os.cpu_count()} CPUs, LP_NUM_THREADS={os.environ.get('LP_NUM_THREADS', 'unset')}; "
            f"Python {platform.python_version()} on {platform.machine()}")


def plot_sweep(rows: list[Row], path: str) -> bool:
    """Frame time against triangles per size, both renderers; False without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    fig, ax = plt.subplots(figsize=(7, 5))
    for k, size in enumerate(dict.fromkeys(r.size for r in rows)):
        mine = [r for r in rows if r.size == size]
        tris = [r.triangles for r in mine]
        ax.plot(tris, [r.wg_ms for r in mine], "o-", color=f"C{k}", label=f"wgraster {_size(size)}")
        ax.plot(tris, [r.rp_ms for r in mine], "s--", color=f"C{k}",
                label=f"render pipeline {_size(size)}")
    ax.set(xscale="log", yscale="log", xlabel="triangles", ylabel="median frame ms",
           title="icosphere sweep")
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return True


def cold_start(runs: int = 3) -> str:
    """Seconds from starting ``python -m wgraster render -o tmp.png`` to the image on disk."""
    env = dict(os.environ)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(runs):
            out = os.path.join(tmp, f"cold{k}.png")
            cmd = [sys.executable, "-m", "wgraster", "render", "-o", out]
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
            dt = time.perf_counter() - t0
            if proc.returncode != 0 or not os.path.isfile(out):
                tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
                return (f"cold start: `{' '.join(cmd[1:])}` failed (exit {proc.returncode}): "
                        + " / ".join(tail))
            times.append(dt)
    return (f"cold start (`python -m wgraster render -o tmp.png`, process start to image on disk): "
            f"median {statistics.median(times):.2f} s over {runs} runs "
            f"({', '.join(f'{t:.2f}' for t in times)})")


# -- command line ------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    """The ``wgraster bench`` arguments."""
    p = argparse.ArgumentParser(prog="wgraster bench", description=__doc__.splitlines()[0])
    p.add_argument("--sizes", nargs="+", type=parse_size, metavar="WxH",
                   help="image sizes (default 512x512 1920x1080)")
    p.add_argument("--scenes", nargs="+", choices=list(SCENES), metavar="NAME",
                   help=f"subset of scenes: {', '.join(SCENES)} (default all)")
    p.add_argument("--frames", type=int, help="measured frames per row (default 5)")
    p.add_argument("--warmup", type=int, help="warm-up frames per row, not measured (default 2)")
    p.add_argument("--quick", action="store_true",
                   help=f"CI smoke: scenes {' '.join(QUICK_SCENES)} at 256x256, 2 frames, 1 warm-up")
    p.add_argument("--no-table", action="store_true", help="skip the main scene table")
    p.add_argument("--sweep", action="store_true",
                   help=f"sweep icosphere subdivisions ({', '.join(map(str, SWEEP_SUBDIVISIONS))}; the "
                   "first three with --quick) and resolutions (--sizes, else 256x256 to 1920x1080); "
                   "PNG plot if matplotlib is installed")
    p.add_argument("--plot", default="bench_sweep.png", help="where --sweep writes its plot")
    p.add_argument("--cold-start", action="store_true",
                   help="time `python -m wgraster render` from process start to image written")
    p.add_argument("--memory", action="store_true",
                   help="peak Renderer.gpu_bytes and process RSS per scene")
    p.add_argument("--shadows", action="store_true",
                   help="cost of two (default 1024^2) shadow maps on a sphere-and-floor scene")
    p.add_argument("--device", help="adapter for Renderer(device=...): cpu, gpu or a name substring")
    return p


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; prints markdown tables to stdout, progress to stderr."""
    args = build_parser().parse_args(argv)
    frames = args.frames if args.frames is not None else (2 if args.quick else 5)
    warmup = args.warmup if args.warmup is not None else (1 if args.quick else 2)
    sizes = args.sizes or (QUICK_SIZES if args.quick else DEFAULT_SIZES)
    names = args.scenes or (QUICK_SCENES if args.quick else list(SCENES))
    if frames < 1 or warmup < 0:
        print("wgraster bench: need --frames >= 1 and --warmup >= 0", file=sys.stderr)
        return 2
    renderer = Renderer(args.device)
    print(machine_line(renderer))
    print(f"frames: median of {frames} after {warmup} warm-up; each frame = render + readback of "
          "colour and depth\n")
    if not args.no_table:
        rows = run_rows(renderer, {n: SCENES[n] for n in names}, sizes, frames, warmup)
        print(results_table(rows))
        print(f"\n{LEGEND}")
        print("\nPer-pass medians from Frame.timings (ms; GPU timestamps where available):\n")
        print(passes_table(rows))
        if args.memory:
            print("\nMemory (RSS includes the render-pipeline baseline's resources):\n")
            print(memory_table(rows))
    if args.shadows:
        print("\nCost of shadows (3 spheres + floor, directional + spot light, default 1024^2 maps):\n")
        print(shadow_cost_table(renderer, sizes, frames, warmup))
    if args.sweep:
        subdivisions = SWEEP_SUBDIVISIONS[:3] if args.quick else SWEEP_SUBDIVISIONS
        sweep = {f"ico{s}": (lambda s=s: icosphere_scene(s)) for s in subdivisions}
        rows = run_rows(renderer, sweep, args.sizes or SWEEP_SIZES, frames, warmup)
        print("\nSweep over icosphere subdivisions and resolutions:\n")
        print(results_table(rows))
        print(f"\n{LEGEND}")
        if plot_sweep(rows, args.plot):
            print(f"\nplot written to {args.plot}")
        else:
            print("\n(matplotlib not importable: no plot)")
    if args.cold_start:
        print("\n" + cold_start())
    renderer.close()
    return 0
