"""The benchmark's baseline: the scene drawn by a plain wgpu render pipeline.

A vertex + fragment shader with a hardware depth test (depth32float) and the Phong model of
wgraster's shared ``lighting.wgsl`` (the very same WGSL, included verbatim), with the same
matrices, lights and materials packed by ``wgraster.packing``; shadow maps drawn by
depth-only passes into the layers of a depth texture, read by wgraster's own shadow lookup
(``shared/shadow.wgsl``) through this file's ``shadow_texel``. Not a script of its own:
``benchmarks/bench.py`` and ``benchmarks/floor.py`` measure it.
"""

from __future__ import annotations

import numpy as np
import wgpu

from wgraster import packing as pk
from wgraster.camera import Camera
from wgraster.encode import lighting_defines
from wgraster.scene import Material, Scene
from wgraster.shaders import override_constants, preprocess_source
from wgraster.shadows import ShadowView, shadow_views

_MAP_READ = wgpu.BufferUsage.MAP_READ | wgpu.BufferUsage.COPY_DST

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
// declared for the shared lighting code; with SHADOWS the shadow views and the shadow maps
// as layers of a depth texture are bound, the others never are
@group(1) @binding(0) var<storage, read> shadow_views: array<ShadowView>;
@group(1) @binding(1) var shadow_depth: texture_depth_2d_array;
@group(1) @binding(2) var<storage, read> textures: array<TextureInfo>;
@group(1) @binding(3) var<storage, read> texels: array<vec4f>;

// The stored key of shadow-map texel t (clamped by shared/shadow.wgsl) of view v: the maps
// are the layers of a depth texture (1.0 where nothing was drawn, which no receiver in the
// light's view is behind), all of one size, and map.x is the view's layer.
fn shadow_texel(v: ShadowView, t: vec2i) -> u32 {
    return depth_key(textureLoad(shadow_depth, t, i32(v.map.x), 0));
}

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
    shadow lookup as wgraster's reads (shared/shadow.wgsl, through this module's
    ``shadow_texel``); all maps must then have one resolution.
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
            {"binding": 1, "visibility": fragment,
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
        self._size: tuple[int, int] | None = None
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
        self.pipelines = self._compile(defines | {"SHADOWS"} if views else defines)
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
        # here a view's map word holds its layer rather than its first texel (shadow_texel)
        packed = self._upload(pk.pack_shadow_views(views, list(range(len(views)))), wgpu.BufferUsage.STORAGE)
        self.shadow_group = self.device.create_bind_group(layout=self.shadow_group_layout, entries=[
            {"binding": 0, "resource": {"buffer": packed, "offset": 0, "size": packed.size}},
            {"binding": 1, "resource": self.shadow_texture.create_view(dimension="2d-array")}])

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

