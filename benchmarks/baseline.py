"""The benchmark's baseline: the scene drawn the way a speed-minded wgpu user would draw it.

A lean render pipeline for wgraster's Phong image: position and normal as vertex attributes,
per-draw constants (model and normal matrices, the material's premultiplied terms) in a small
uniform bound at a dynamic offset per node, the frame's constants (camera, ambient light, the
scene's lights) in another, and the Phong terms inline in a fragment shader generated for the
scene's set of lights (one unrolled block per light, as wgraster compiles its passes for
``LIGHT_COUNT``). sRGB is encoded by the ``rgba8unorm-srgb`` target, depth tested by a
depth32float ``less`` attachment, back faces culled per material, and a third attachment
(r32sint) gets each fragment's triangle (``@builtin(primitive_index)``, offset by the node's
first triangle). Shadow maps are drawn by a depth-only pass per map into the layers of one
depth texture and filtered in the fragment shader by hardware comparisons
(``textureSampleCompareLevel`` with a linear-filtering comparison sampler: each of the k x k
taps bilinearly weighted, wgraster's tent-weighted PCF; one tap at the texel's centre for hard
shadows), with wgraster's light cameras (``wgraster.shadows``) and its lookup offsets. Not a
script of its own: ``benchmarks/bench.py`` and ``benchmarks/floor.py`` measure it.

Anti-aliasing: ``render(..., samples=4)`` draws the main pass with 4x MSAA, as a speed-minded
user would: a multisampled colour target resolved by the pass itself (``resolve_target``) into
the single-sample image that is read back, the multisampled colour discarded, a multisampled
depth32float attachment, and the triangle ids as a multisampled r32sint attachment (4 samples of
r32sint need the adapter feature ``MSAA_FEATURE``, which ``baseline_device`` asks for where the
adapter has it). Integer ids and depth do not resolve by averaging, and a multisampled texture
cannot be copied to a buffer, so one small full-screen pass picks each pixel's sample 0 of depth
and ids into single-sample targets: the frame reads back the same three images as the 1-sample
frame, at the cost of that pass and no second geometry pass. (Sample 0 of the standard 4x pattern
is not the pixel's centre, so along silhouettes and shared edges its depth, coverage and ids may
differ from the 1-sample frame's.) The shadow maps stay single-sample. ``supported_samples``
says which counts the device takes (lavapipe: 1 and 4).

Transparency (materials whose ``resolved_alpha_mode`` is ``"blend"``), as a speed-minded user
draws it: after every opaque draw, with a pipeline variant whose colour target blends
``src-alpha, one-minus-src-alpha`` (alpha: ``one, one-minus-src-alpha``) in linear (the target
is ``rgba8unorm-srgb``), depth tested ``less`` against the opaque depth with depth writes off
and the ids' attachment masked (write mask 0: depth and ids stay the opaque surface's, as
wgraster's default AOVs); the fragment's alpha is the material's opacity. Every frame the
blended triangles of all blended nodes are sorted back to front by the view-space depth of
their centroids (world-space centroids computed once in ``load``), written into an index
buffer (``queue.write_buffer``) and drawn as runs of consecutive triangles of one node (a
``draw_indexed`` per run, at that node's dynamic offset and base vertex); the sort is part of
the frame. That is exact only while sorting whole triangles orders every pixel's fragments:
not for intersecting triangles (wgraster sorts per pixel). Blended materials cast no shadow
(they are left out of the shadow passes), as in wgraster; ``"mask"`` materials are refused.
Two more differences from wgraster's composite, both of the 8-bit target: each blended
fragment's radiance is clamped to 1 before it is blended (wgraster composites the radiance
and clamps the pixel), and where blended surfaces lie over a background of alpha < 1 the
colour is premultiplied (wgraster's is straight). The glass scenes have neither.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import wgpu

from wgraster.camera import Camera
from wgraster.packing import columns
from wgraster.scene import (
    AmbientLight,
    DirectionalLight,
    Light,
    Material,
    PointLight,
    Scene,
    SpotLight,
    direct_lights,
)
from wgraster.shadows import ShadowView, shadow_views

FEATURE = "primitive-index"        # the fragment's triangle: @builtin(primitive_index)
MSAA_FEATURE = "texture-adapter-specific-format-features"   # r32sint with 4 samples (the ids)
SAMPLE_COUNTS = (1, 2, 4, 8, 16)   # what render(samples=...) may ask for; supported_samples() tries each
TARGET_FORMATS = ("rgba8unorm-srgb", "depth32float", "r32sint")    # colour, depth, triangle ids
DRAW_STRIDE = 256                  # bytes per node's draw constants (the dynamic-offset alignment)
DRAW_BYTES = 176                   # struct Draw
LIGHT_BYTES = 144                  # struct Light
FRAME_HEAD_BYTES = 96              # struct FrameConstants up to its lights
_MAP_READ = wgpu.BufferUsage.MAP_READ | wgpu.BufferUsage.COPY_DST

_STRUCTS = """
struct Draw {
    model: mat4x4f,
    normal_matrix: mat3x3f,
    k_a: vec3f,             // ka * color
    first_triangle: u32,    // the node's first triangle among all nodes' (the id attachment's)
    k_d: vec3f,             // kd * color
    shininess: f32,
    k_s: vec3f,             // ks * specular
    emission: vec3f,
    opacity: f32,           // the fragment's alpha: a blended material's opacity, else 1
}

struct Light {
    position: vec4f,        // point and spot lights
    direction: vec4f,       // towards the light for a directional one; a spot light's axis
    color: vec4f,           // colour * intensity
    cone: vec4f,            // spot: cos(inner angle), cos(outer angle), exponent
    shadow: vec4f,          // texel size (per unit of clip w for a perspective map), normal
                            // offset, light offset (texels)
    shadow_view_proj: mat4x4f,
}
"""

# The shadow maps' pass: depth only (no fragment shader), both faces, a map per layer.
_SHADOW_WGSL = _STRUCTS + """
@group(0) @binding(0) var<uniform> light_view_proj: mat4x4f;
@group(0) @binding(1) var<uniform> draw: Draw;

@vertex
fn vs_shadow(@location(0) pos: vec3f) -> @builtin(position) vec4f {
    return light_view_proj * vec4f((draw.model * vec4f(pos, 1.0)).xyz, 1.0);
}
"""

# The MSAA frame's second pass: sample 0 of the multisampled depth and ids of each pixel into
# single-sample targets that can be copied out (a full-screen triangle, no vertex buffers).
_PICK_WGSL = """
@group(0) @binding(0) var depth_ms: texture_depth_multisampled_2d;
@group(0) @binding(1) var ids_ms: texture_multisampled_2d<i32>;

@vertex
fn vs_full(@builtin(vertex_index) i: u32) -> @builtin(position) vec4f {
    let uv = vec2f(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4f(uv * 2.0 - 1.0, 0.0, 1.0);
}

struct Picked {
    @location(0) depth: f32,
    @location(1) triangle: i32,
}

@fragment
fn fs_pick(@builtin(position) p: vec4f) -> Picked {
    let xy = vec2i(p.xy);
    return Picked(textureLoad(depth_ms, xy, 0), textureLoad(ids_ms, xy, 0).x);
}
"""

_VERTEX_BUFFERS = [   # positions, normals (model space)
    {"array_stride": 12, "attributes": [{"format": "float32x3", "offset": 0, "shader_location": 0}]},
    {"array_stride": 12, "attributes": [{"format": "float32x3", "offset": 0, "shader_location": 1}]},
]


class _Targets(NamedTuple):
    """One sample count's targets at the current size: ``read`` the three single-sample
    textures copied out (colour, depth, ids), ``textures`` every texture (to free), the main
    pass's attachments (``resolve``: the colour's resolve target; None with one sample) and,
    with several samples, the full-screen pass's bind group (``pick``) and attachments
    (``picked``: depth and ids of sample 0)."""

    read: list[wgpu.GPUTexture]
    textures: list[wgpu.GPUTexture]
    color: wgpu.GPUTextureView
    resolve: wgpu.GPUTextureView | None
    depth: wgpu.GPUTextureView
    ids: wgpu.GPUTextureView
    pick: wgpu.GPUBindGroup | None
    picked: list[wgpu.GPUTextureView] = []


class Images(NamedTuple):
    """One baseline frame: sRGB colour (H, W, 4) uint8, NDC depth (H, W) float32 (1.0 where
    nothing was drawn) and the triangle (H, W) int32, an index over every node's triangles in
    scene order (-1 where nothing was drawn; ``RenderPipelineBaseline.split_ids`` maps it to
    wgraster's triangle and instance ids). Depth and triangles are the opaque surfaces':
    blended ones write neither."""

    color: np.ndarray
    depth: np.ndarray
    ids: np.ndarray


def baseline_device(adapter: wgpu.GPUAdapter) -> wgpu.GPUDevice:
    """A device of ``adapter`` with what the baseline needs (``FEATURE``), and ``MSAA_FEATURE``
    where the adapter has it (the ids' attachment of an MSAA frame): wgraster's own device
    asks for neither."""
    if FEATURE not in adapter.features:
        raise ValueError(f"the render-pipeline baseline needs the adapter feature {FEATURE!r}")
    features = [FEATURE] + ([MSAA_FEATURE] if MSAA_FEATURE in adapter.features else [])
    return adapter.request_device_sync(label="lean render pipeline", required_features=features)


def _align(n: int, a: int) -> int:
    return -(-n // a) * a


def _light_block(k: int, light: Light, layer: int | None) -> str:
    """The fragment shader's term of direct light k (``frame.lights[k]``), for its kind; a
    light with a shadow map (``layer``) is scaled by ``shadow_k``."""
    f = f"frame.lights[{k}]"
    if isinstance(light, DirectionalLight):
        incident = f"        let l = {f}.direction.xyz;\n        var intensity = {f}.color.rgb;\n"
    else:
        incident = (f"        let to_light = {f}.position.xyz - p;\n"
                    "        let dist = length(to_light);\n"
                    "        let l = to_light / dist;\n"
                    f"        var intensity = {f}.color.rgb;\n")
        if light.falloff:
            incident += "        intensity = intensity / (dist * dist);\n"
    if isinstance(light, SpotLight):
        incident += f"        let axis_cos = dot(-l, {f}.direction.xyz);\n"
        if light.inner_angle == light.outer_angle:       # a hard cone (smoothstep needs distinct edges)
            incident += f"        intensity = intensity * select(0.0, 1.0, axis_cos >= {f}.cone.y);\n"
        else:
            incident += f"        intensity = intensity * smoothstep({f}.cone.y, {f}.cone.x, axis_cos);\n"
        if light.exponent != 0:
            incident += f"        intensity = intensity * pow(max(axis_cos, 0.0), {f}.cone.z);\n"
    vis = "" if layer is None else f" * shadow_{k}(p, n, l, ndl)"
    return ("    {\n" + incident +
            "        let ndl = dot(n, l);\n"
            "        if (ndl > 0.0) {\n"
            "            let r = 2.0 * ndl * n - l;\n"
            "            let spec = select(pow(max(dot(v, r), 0.0), draw.shininess), 1.0, draw.shininess == 0.0);\n"
            f"            c += (draw.k_d * ndl + draw.k_s * spec) * intensity{vis};\n"
            "        }\n"
            "    }\n")


def _shadow_function(k: int, light: Light, view: ShadowView, layer: int) -> str:
    """``shadow_k``: the fraction of light k reaching p, as wgraster's shadow lookup computes
    it (shared/shadow.wgsl): p moved off the surface along its normal by the normal offset plus
    half the PCF width times the slope, and towards the light by the light offset (texels), then
    the average of ``pcf`` x ``pcf`` linearly filtered hardware comparisons of a box of ``pcf``
    texels centred on it (wgraster's ``tent_pcf``: every texel of the (pcf + 1)^2 around it
    weighted by the box convolved with a one-texel tent; for an even ``pcf`` the box's taps sit
    half a texel off the integer offsets, so the point moves by half a texel), or with
    ``pcf`` = 1 the comparison of the one texel it falls in (filtered at that texel's centre)."""
    f = f"frame.lights[{k}]"
    pcf = light.shadow.pcf
    half = (pcf - 1) // 2
    res = float(view.camera.width)
    if pcf == 1:
        at = f"(floor(st * {res}) + 0.5) / {res}"
    else:
        at = "st" if pcf % 2 else f"st - vec2f({0.5 / res})"
    taps = " +\n        ".join(
        f"textureSampleCompareLevel(shadow_maps, shadow_sampler, uv, {layer}, z, vec2i({dx}, {dy}))"
        for dy in range(-half, pcf - half) for dx in range(-half, pcf - half))
    perspective = not view.camera.orthographic
    texel = f"{f}.shadow.x * (vp * vec4f(p, 1.0)).w" if perspective else f"{f}.shadow.x"
    behind = "    if (c.w <= 0.0) {\n        return 1.0;\n    }\n" if perspective else ""
    # Only lights on the normal's side (ndl > 0) are looked up, so n is the geometric normal
    # turned to the light that wgraster offsets along.
    return (f"fn shadow_{k}(p: vec3f, n: vec3f, l: vec3f, ndl: f32) -> f32 {{\n"
            f"    let vp = {f}.shadow_view_proj;\n"
            f"    let texel = {texel};\n"
            "    let slope = sqrt(max(0.0, 1.0 - ndl * ndl));\n"
            f"    let q = p + n * (texel * ({f}.shadow.y + {0.5 * pcf} * slope)) + l * (texel * {f}.shadow.z);\n"
            "    let c = vp * vec4f(q, 1.0);\n" + behind +
            "    let ndc = c.xyz / c.w;\n"
            "    if (any(abs(ndc.xy) > vec2f(1.0)) || ndc.z > 1.0) {\n"
            "        return 1.0;   // outside the light's view: nothing there casts a shadow\n"
            "    }\n"
            "    let st = vec2f(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);\n"
            "    let z = max(ndc.z, 0.0);\n"
            f"    let uv = {at};\n"
            f"    return ({taps}) / {float(pcf * pcf)};\n"
            "}\n")


def render_source(lights: list[Light], views: list[ShadowView]) -> str:
    """The WGSL of the main pass for the scene's direct lights (``direct_lights``) and their
    shadow views (one each at most, in light order; view j in layer j of the maps)."""
    layer = {v.light: j for j, v in enumerate(views)}
    lights_field = f"    lights: array<Light, {len(lights)}>,\n" if lights else ""
    shadows = ""
    if views:
        shadows = ("@group(0) @binding(2) var shadow_maps: texture_depth_2d_array;\n"
                   "@group(0) @binding(3) var shadow_sampler: sampler_comparison;\n\n")
        shadows += "\n".join(_shadow_function(k, lights[k], views[j], j) for k, j in layer.items())
    blocks = "".join(_light_block(k, light, layer.get(k)) for k, light in enumerate(lights))
    return ("enable primitive_index;\n" + _STRUCTS + f"""
struct FrameConstants {{
    view_proj: mat4x4f,
    eye: vec4f,             // (eye, 1), or (-forward, 0) for a parallel camera
    ambient: vec4f,
{lights_field}}}

@group(0) @binding(0) var<uniform> frame: FrameConstants;
@group(0) @binding(1) var<uniform> draw: Draw;
{shadows}
struct Varyings {{
    @builtin(position) clip: vec4f,
    @location(0) world: vec3f,
    @location(1) normal: vec3f,
}}

@vertex
fn vs_main(@location(0) pos: vec3f, @location(1) nrm: vec3f) -> Varyings {{
    let w = (draw.model * vec4f(pos, 1.0)).xyz;
    var out: Varyings;
    out.clip = frame.view_proj * vec4f(w, 1.0);
    out.world = w;
    out.normal = normalize(draw.normal_matrix * nrm);
    return out;
}}

struct Fragment {{
    @location(0) color: vec4f,
    @location(1) triangle: i32,
}}

// I = I_E + K_A I_AL + sum_i [K_D (N.L_i) + K_S (V.R_i)^n] I_i vis_i, as wgraster's Phong
// shading. Back faces reach this stage only for double-sided materials (the others cull
// them), and are lit from their own side.
@fragment
fn fs_main(in: Varyings, @builtin(front_facing) front: bool,
           @builtin(primitive_index) prim: u32) -> Fragment {{
    let n = normalize(in.normal) * select(-1.0, 1.0, front);
    let p = in.world;
    let v = normalize(frame.eye.xyz - frame.eye.w * p);
    var c = draw.emission + draw.k_a * frame.ambient.rgb;
{blocks}    return Fragment(vec4f(c, draw.opacity), i32(draw.first_triangle + prim));
}}
""")


def _check(scene: Scene, views: list[ShadowView]) -> None:
    """What the baseline draws: wgraster's Phong shading without surface detail, opaque or
    blended (no alpha masks), directional, point and spot lights, shadow maps of one
    resolution and not of point lights."""
    for m in (n.material for n in scene.nodes if n.mesh is not None):
        if m.shading != "phong" or m.uses_textures or m.displacement is not None:
            raise ValueError("the render-pipeline baseline draws Phong-shaded materials without "
                             "textures, relief or displacement only")
        if m.resolved_alpha_mode == "mask":
            raise ValueError("the render-pipeline baseline has no alpha masks (alpha_mode 'mask'): "
                             "it draws opaque and blended materials only")
    for light in direct_lights(scene.lights):
        if not isinstance(light, DirectionalLight | PointLight | SpotLight):
            raise ValueError(f"the render-pipeline baseline has no {type(light).__name__}")
        if isinstance(light, PointLight) and light.shadow is not None:
            raise ValueError("the render-pipeline baseline has no point-light shadows")
    if len({v.camera.width for v in views}) > 1:
        raise ValueError("the render-pipeline baseline needs every shadow map at one resolution")


def pack_draw(model: np.ndarray, material: Material, first_triangle: int) -> np.ndarray:
    """struct Draw of one node, in ``DRAW_STRIDE`` bytes (float32 words)."""
    words = np.zeros(DRAW_STRIDE // 4, np.float32)
    words[0:16] = columns(model).ravel()
    normal = np.linalg.inv(model[:3, :3]).T
    for col in range(3):                              # mat3x3f: three vec4-aligned columns
        words[16 + 4 * col: 19 + 4 * col] = normal[:, col]
    color = np.asarray(material.color)
    words[28:31] = material.ka * color
    words[31:32] = np.array([first_triangle], np.uint32).view(np.float32)
    words[32:35] = material.kd * color
    words[35] = material.shininess
    words[36:39] = material.ks * np.asarray(material.specular)
    words[40:43] = material.emission           # then the opacity, in the vec3's padding
    words[43] = material.opacity if material.resolved_alpha_mode == "blend" else 1.0
    return words


def frame_words(num_lights: int) -> int:
    """The size of struct FrameConstants in 32-bit words (room for one light at least)."""
    return (FRAME_HEAD_BYTES + LIGHT_BYTES * max(num_lights, 1)) // 4


def pack_frame_constants(camera: Camera, lights: list[Light], views: list[ShadowView]) -> np.ndarray:
    """struct FrameConstants (float32 words): the camera, the ambient light and the direct
    lights of ``lights`` (every light of the scene) with their shadow views."""
    direct = direct_lights(lights)
    words = np.zeros(frame_words(len(direct)), np.float32)
    words[0:16] = columns(camera.projection_matrix @ camera.view_matrix).ravel()
    words[16:20] = (*(-camera.forward if camera.orthographic else camera.eye),
                    0.0 if camera.orthographic else 1.0)
    for a in lights:
        if isinstance(a, AmbientLight):
            words[20:23] += np.asarray(a.color) * a.intensity
    view_of = {v.light: v for v in views}
    for k, light in enumerate(direct):
        rec = words[(FRAME_HEAD_BYTES + k * LIGHT_BYTES) // 4:][:LIGHT_BYTES // 4]
        rec[8:11] = np.asarray(light.color) * light.intensity
        if isinstance(light, DirectionalLight):
            rec[4:7] = -np.asarray(light.direction)
        else:
            rec[0:3] = light.position
        if isinstance(light, SpotLight):
            rec[4:7] = light.direction
            rec[12:15] = np.cos(np.radians(light.inner_angle)), np.cos(np.radians(light.outer_angle)), light.exponent
        if k in view_of:
            v = view_of[k]
            rec[16:19] = v.texel, light.shadow.normal_offset, light.shadow.light_offset
            rec[20:36] = columns(v.camera.projection_matrix @ v.camera.view_matrix).ravel()
    return words


class RenderPipelineBaseline:
    """The scene drawn by a lean wgpu render pipeline (see the module's docstring); colour,
    depth and triangle ids read back each frame.

    ``device`` must have ``FEATURE`` (``baseline_device`` opens one). ``load`` uploads a
    scene's geometry, materials and shadow views and compiles the pipeline for its lights;
    ``render`` draws it through a camera.
    """

    def __init__(self, device: wgpu.GPUDevice):
        if FEATURE not in device.features:
            raise ValueError(f"the render-pipeline baseline needs a device with the {FEATURE!r} "
                             "feature: open one with baseline_device(adapter)")
        self.device = device
        vertex, fragment = wgpu.ShaderStage.VERTEX, wgpu.ShaderStage.FRAGMENT
        draw_entry = {"binding": 1, "visibility": vertex | fragment,
                      "buffer": {"type": "uniform", "has_dynamic_offset": True, "min_binding_size": DRAW_BYTES}}
        self.shadow_layout = device.create_bind_group_layout(entries=[
            {"binding": 0, "visibility": vertex,
             "buffer": {"type": "uniform", "has_dynamic_offset": True, "min_binding_size": 64}},
            {**draw_entry, "visibility": vertex}])
        module = device.create_shader_module(label="baseline_shadow", code=_SHADOW_WGSL)
        self.shadow_pipeline = device.create_render_pipeline(
            layout=device.create_pipeline_layout(bind_group_layouts=[self.shadow_layout]),
            vertex={"module": module, "entry_point": "vs_shadow", "buffers": _VERTEX_BUFFERS[:1]},
            primitive={"topology": "triangle-list", "cull_mode": "none"},
            depth_stencil={"format": "depth32float", "depth_write_enabled": True, "depth_compare": "less"})
        self._frame_entry = {"binding": 0, "visibility": vertex | fragment, "buffer": {"type": "uniform"}}
        self._draw_entry = draw_entry
        self.sampler = device.create_sampler(compare="less-equal", mag_filter="linear", min_filter="linear")
        self._modules: dict[str, tuple] = {}
        self._pipelines: dict[tuple[str, str, str, bool, int], wgpu.GPURenderPipeline] = {}
        self._buffers: list[wgpu.GPUBuffer] = []
        self._size: tuple[int, int] | None = None
        self._frames: dict[int, _Targets] = {}             # per sample count, at self._size
        self._samples: tuple[int, ...] | None = None
        self._pick: tuple[wgpu.GPUBindGroupLayout, wgpu.GPURenderPipeline] | None = None
        self.shadow_texture: wgpu.GPUTexture | None = None
        self.shadow_layers: list[wgpu.GPUTextureView] = []
        self.tri_offsets = np.zeros(0, np.int64)
        self.node_index = np.zeros(0, np.int64)
        self.draws: list[tuple] = []          # opaque nodes: (pipeline key, offset, first index, count, base)
        self.blended: list[tuple] = []        # blended nodes: (pipeline key, offset, base vertex)
        self.blend_faces = np.zeros((0, 3), np.uint32)     # every blended triangle: its mesh's indices,
        self.blend_node = np.zeros(0, np.int64)            # its node (in self.blended)
        self.blend_centroids = np.zeros((0, 3))            # and its world-space centroid
        self.blend_index_buffer: wgpu.GPUBuffer | None = None   # the frame's sorted blended triangles

    def _compile(self, source: str, shadows: bool) -> tuple[wgpu.GPUBindGroupLayout, wgpu.GPUPipelineLayout,
                                                          wgpu.GPUShaderModule]:
        """The bind group layout, pipeline layout and module of one main-pass source."""
        if source not in self._modules:
            fragment = wgpu.ShaderStage.FRAGMENT
            entries = [self._frame_entry, self._draw_entry]
            if shadows:
                entries += [{"binding": 2, "visibility": fragment,
                             "texture": {"sample_type": "depth", "view_dimension": "2d-array"}},
                            {"binding": 3, "visibility": fragment, "sampler": {"type": "comparison"}}]
            layout = self.device.create_bind_group_layout(entries=entries)
            self._modules[source] = (layout, self.device.create_pipeline_layout(bind_group_layouts=[layout]),
                                     self.device.create_shader_module(label="baseline_render", code=source))
        return self._modules[source]

    def _pipeline(self, source: str, cull: str, face: str, blend: bool = False,
                  samples: int = 1) -> wgpu.GPURenderPipeline:
        """The main pass's pipeline of one source for a cull mode, front face, blending (the
        blended materials' variant: source-over blending, no depth writes, ids masked) and
        sample count."""
        key = source, cull, face, blend, samples
        if key not in self._pipelines:
            _, layout, module = self._modules[source]
            color: dict = {"format": "rgba8unorm-srgb"}
            ids: dict = {"format": "r32sint"}
            if blend:
                color["blend"] = {
                    "color": {"src_factor": "src-alpha", "dst_factor": "one-minus-src-alpha", "operation": "add"},
                    "alpha": {"src_factor": "one", "dst_factor": "one-minus-src-alpha", "operation": "add"}}
                ids["write_mask"] = 0
            self._pipelines[key] = self.device.create_render_pipeline(
                layout=layout,
                vertex={"module": module, "entry_point": "vs_main", "buffers": _VERTEX_BUFFERS},
                primitive={"topology": "triangle-list", "front_face": face, "cull_mode": cull},
                depth_stencil={"format": "depth32float", "depth_write_enabled": not blend,
                               "depth_compare": "less"},
                multisample={"count": samples},
                fragment={"module": module, "entry_point": "fs_main", "targets": [color, ids]})
        return self._pipelines[key]

    def supported_samples(self) -> tuple[int, ...]:
        """The sample counts of ``SAMPLE_COUNTS`` that ``render`` can draw on this device: those
        of which a texture of each target format can be made (wgpu guarantees 1 and 4 for the
        colour and depth formats; 4 for r32sint with ``MSAA_FEATURE``). Lavapipe: 1 and 4."""
        if self._samples is None:
            ok = []
            for n in SAMPLE_COUNTS:
                try:
                    for f in TARGET_FORMATS:
                        self.device.create_texture(size=(1, 1, 1), format=f, sample_count=n,
                                                   usage=wgpu.TextureUsage.RENDER_ATTACHMENT).destroy()
                except wgpu.GPUError:
                    continue
                ok.append(n)
            self._samples = tuple(ok)
        return self._samples

    def _upload(self, data: np.ndarray, usage: int) -> wgpu.GPUBuffer:
        buf = self.device.create_buffer_with_data(data=np.ascontiguousarray(data), usage=usage)
        self._buffers.append(buf)
        return buf

    def load(self, scene: Scene) -> None:
        """Upload the scene's meshes (each once, however many nodes draw it), every node's
        draw constants and its shadow views (once per scene: the light cameras depend on the
        scene's bounds only), compile the pipeline for its lights, and keep the world-space
        centroids of the blended nodes' triangles (the scene is static here) for the
        frames' sorts."""
        self.release()
        scene.validate()
        self.views = shadow_views(scene)
        _check(scene, self.views)
        self.lights = list(scene.lights)
        source = render_source(direct_lights(scene.lights), self.views)
        layout = self._compile(source, bool(self.views))[0]
        pairs = [(i, n) for i, n in enumerate(scene.nodes) if n.mesh is not None]
        meshes: dict[int, tuple[int, int]] = {}             # id(mesh) -> first index, base vertex
        positions, normals, faces = [], [], []
        vertices = indices = 0
        for _, n in pairs:
            if id(n.mesh) not in meshes:
                meshes[id(n.mesh)] = indices, vertices
                positions.append(n.mesh.positions)
                normals.append(n.mesh.normals)
                faces.append(n.mesh.faces.ravel())
                vertices += len(n.mesh.positions)
                indices += n.mesh.faces.size
        counts = [n.mesh.num_triangles for _, n in pairs]
        self.tri_offsets = np.cumsum([0] + counts)
        self.node_index = np.array([i for i, _ in pairs], np.int64)
        draws = np.zeros((max(len(pairs), 1), DRAW_STRIDE // 4), np.float32)
        self.draws, self.blended = [], []
        blend_faces, blend_node, centroids = [], [], []
        for k, (_, n) in enumerate(pairs):
            model = n.world_transform()
            draws[k] = pack_draw(model, n.material, int(self.tri_offsets[k]))
            face = "cw" if np.linalg.det(model[:3, :3]) < 0 else "ccw"   # a mirroring transform
            cull = "none" if n.material.double_sided else "back"
            blend = n.material.resolved_alpha_mode == "blend"
            first, base = meshes[id(n.mesh)]
            self._pipeline(source, cull, face, blend)    # compiled here; other sample counts on first use
            if not blend:
                self.draws.append(((source, cull, face, False), k * DRAW_STRIDE, first, 3 * counts[k], base))
                continue
            blend_node.append(np.full(counts[k], len(self.blended), np.int64))
            self.blended.append(((source, cull, face, True), k * DRAW_STRIDE, base))
            blend_faces.append(n.mesh.faces.astype(np.uint32))
            corners = n.mesh.positions.astype(np.float64)[n.mesh.faces]          # (T, 3, 3)
            centroids.append(corners.mean(axis=1) @ model[:3, :3].T + model[:3, 3])
        if self.blended:
            self.blend_faces = np.concatenate(blend_faces)
            self.blend_node = np.concatenate(blend_node)
            self.blend_centroids = np.concatenate(centroids)
            self.blend_index_buffer = self.device.create_buffer(
                size=self.blend_faces.nbytes, usage=wgpu.BufferUsage.INDEX | wgpu.BufferUsage.COPY_DST)
            self._buffers.append(self.blend_index_buffer)
        if pairs:
            vertex = wgpu.BufferUsage.VERTEX
            self.vertex_buffers = [self._upload(np.concatenate(positions).astype(np.float32), vertex),
                                   self._upload(np.concatenate(normals).astype(np.float32), vertex)]
            self.index_buffer = self._upload(np.concatenate(faces).astype(np.uint32), wgpu.BufferUsage.INDEX)
        uniform = wgpu.BufferUsage.UNIFORM
        draw_buffer = self._upload(draws, uniform)
        self.frame_buffer = self._upload(np.zeros(frame_words(len(direct_lights(self.lights))), np.float32),
                                         uniform | wgpu.BufferUsage.COPY_DST)
        entries = [{"binding": 0, "resource": {"buffer": self.frame_buffer, "offset": 0,
                                               "size": self.frame_buffer.size}},
                   {"binding": 1, "resource": {"buffer": draw_buffer, "offset": 0, "size": DRAW_BYTES}}]
        if self.views:
            entries += self._shadow_maps(draw_buffer)
        self.bind_group = self.device.create_bind_group(layout=layout, entries=entries)

    def _shadow_maps(self, draw_buffer: wgpu.GPUBuffer) -> list[dict]:
        """The depth texture with a layer per shadow view and each view's group for its pass;
        returns the main pass's entries for the maps."""
        r = self.views[0].camera.width
        self.shadow_texture = self.device.create_texture(
            size=(r, r, len(self.views)), format="depth32float",
            usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.TEXTURE_BINDING)
        matrices = np.zeros((len(self.views), DRAW_STRIDE // 4), np.float32)
        for j, v in enumerate(self.views):
            matrices[j, :16] = columns(v.camera.projection_matrix @ v.camera.view_matrix).ravel()
            self.shadow_layers.append(self.shadow_texture.create_view(
                dimension="2d", base_array_layer=j, array_layer_count=1))
        matrix_buffer = self._upload(matrices, wgpu.BufferUsage.UNIFORM)
        self.shadow_group = self.device.create_bind_group(layout=self.shadow_layout, entries=[
            {"binding": 0, "resource": {"buffer": matrix_buffer, "offset": 0, "size": 64}},
            {"binding": 1, "resource": {"buffer": draw_buffer, "offset": 0, "size": DRAW_BYTES}}])
        return [{"binding": 2, "resource": self.shadow_texture.create_view(dimension="2d-array")},
                {"binding": 3, "resource": self.sampler}]

    def _targets(self, width: int, height: int, samples: int) -> _Targets:
        """The frame's targets of one sample count (kept per count: a run that alternates
        counts makes each once per size), and the staging buffer they share."""
        if self._size != (width, height):
            for t in (t for f in self._frames.values() for t in f.textures):
                t.destroy()
            if self._size is not None:
                self.staging.destroy()
            self._frames.clear()
            self._size = (width, height)
            self.row_bytes = _align(width * 4, 256)
            self.staging = self.device.create_buffer(size=3 * self.row_bytes * height, usage=_MAP_READ)
        if samples not in self._frames:
            self._frames[samples] = self._make_targets(width, height, samples)
        return self._frames[samples]

    def _make_targets(self, width: int, height: int, samples: int) -> _Targets:
        if samples not in self.supported_samples():
            raise ValueError(f"the render-pipeline baseline cannot draw samples={samples} on this device "
                             f"(it takes {', '.join(map(str, self.supported_samples()))})")
        size, out = (width, height, 1), wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC
        read = [self.device.create_texture(size=size, format=f, usage=out)   # what is copied out
                for f in ("rgba8unorm-srgb", "depth32float" if samples == 1 else "r32float", "r32sint")]
        if samples == 1:
            views = [t.create_view() for t in read]
            return _Targets(read, read, views[0], None, views[1], views[2], None)
        ms = wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.TEXTURE_BINDING
        color, depth, ids = (self.device.create_texture(size=size, format=f, sample_count=samples, usage=ms)
                             for f in TARGET_FORMATS)
        if self._pick is None:
            module = self.device.create_shader_module(label="baseline_pick", code=_PICK_WGSL)
            fragment = wgpu.ShaderStage.FRAGMENT
            layout = self.device.create_bind_group_layout(entries=[
                {"binding": 0, "visibility": fragment,
                 "texture": {"sample_type": "depth", "multisampled": True}},
                {"binding": 1, "visibility": fragment,
                 "texture": {"sample_type": "sint", "multisampled": True}}])
            self._pick = layout, self.device.create_render_pipeline(
                layout=self.device.create_pipeline_layout(bind_group_layouts=[layout]),
                vertex={"module": module, "entry_point": "vs_full", "buffers": []},
                primitive={"topology": "triangle-list"},
                fragment={"module": module, "entry_point": "fs_pick",
                          "targets": [{"format": "r32float"}, {"format": "r32sint"}]})
        group = self.device.create_bind_group(layout=self._pick[0], entries=[
            {"binding": 0, "resource": depth.create_view()}, {"binding": 1, "resource": ids.create_view()}])
        return _Targets(read, [*read, color, depth, ids], color.create_view(), read[0].create_view(),
                        depth.create_view(), ids.create_view(), group,
                        [read[1].create_view(), read[2].create_view()])

    def _draw(self, rp: wgpu.GPURenderPassEncoder, main: bool, group: wgpu.GPUBindGroup,
              offsets: list[int], samples: int = 1) -> None:
        """Every opaque node's draw: with its own pipeline (of ``samples``) in the main pass,
        else (the shadow pass: one pipeline, set already) positions only."""
        rp.set_vertex_buffer(0, self.vertex_buffers[0])
        if main:
            rp.set_vertex_buffer(1, self.vertex_buffers[1])
        rp.set_index_buffer(self.index_buffer, "uint32")
        current = None
        for key, offset, first, count, base in self.draws:
            if main:
                pipeline = self._pipeline(*key, samples)
                if pipeline is not current:
                    rp.set_pipeline(pipeline)
                    current = pipeline
            rp.set_bind_group(0, group, [*offsets, offset])
            rp.draw_indexed(count, 1, first, base)

    def _sort_blended(self, camera: Camera) -> list[tuple[int, int, int]]:
        """The blended triangles back to front by the view-space depth of their centroids,
        written into the frame's index buffer; returns its runs of one node's triangles as
        (node in ``blended``, first triangle in the buffer, triangles)."""
        depth = self.blend_centroids @ np.asarray(camera.forward, np.float64)   # + a constant
        order = np.argsort(-depth, kind="stable")           # farthest first
        self.device.queue.write_buffer(self.blend_index_buffer, 0, self.blend_faces[order])
        nodes = self.blend_node[order]
        starts = np.flatnonzero(np.diff(nodes, prepend=-1))
        ends = np.append(starts[1:], len(nodes))
        return list(zip(nodes[starts].tolist(), starts.tolist(), (ends - starts).tolist(), strict=True))

    def _draw_blended(self, rp: wgpu.GPURenderPassEncoder, runs: list[tuple[int, int, int]],
                      samples: int) -> None:
        """The sorted blended triangles (after the opaque draws, vertex buffers set): one
        draw per run, each with its node's pipeline, dynamic offset and base vertex."""
        rp.set_index_buffer(self.blend_index_buffer, "uint32")
        current = None
        for j, start, count in runs:
            key, offset, base = self.blended[j]
            pipeline = self._pipeline(*key, samples)
            if pipeline is not current:
                rp.set_pipeline(pipeline)
                current = pipeline
            rp.set_bind_group(0, self.bind_group, [offset])
            rp.draw_indexed(3 * count, 1, 3 * start, base)

    def render(self, scene: Scene, camera: Camera, samples: int = 1) -> Images:
        """Draw the loaded scene (``scene`` supplies the background; its shadow maps first)
        through ``camera`` and read back its images; ``samples`` > 1: the main pass with that
        many samples per pixel (MSAA, see the module's docstring; ``supported_samples``), the
        colour resolved, depth and ids those of each pixel's sample 0. Blended triangles are
        sorted for ``camera`` first (part of the frame)."""
        w, h = camera.width, camera.height
        t = self._targets(w, h, samples)
        dev = self.device
        dev.queue.write_buffer(self.frame_buffer, 0, pack_frame_constants(camera, self.lights, self.views))
        runs = self._sort_blended(camera) if self.blended else []
        drawn = bool(self.draws or self.blended)
        enc = dev.create_command_encoder()
        if drawn:       # (the opaque nodes only: blended ones cast no shadow)
            for j, layer in enumerate(self.shadow_layers):
                sp = enc.begin_render_pass(color_attachments=[], depth_stencil_attachment={
                    "view": layer, "depth_clear_value": 1.0, "depth_load_op": "clear", "depth_store_op": "store"})
                sp.set_pipeline(self.shadow_pipeline)
                self._draw(sp, False, self.shadow_group, [j * DRAW_STRIDE])
                sp.end()
        bg = np.asarray(scene.background, dtype=np.float64)
        linear = np.where(bg[:3] <= 0.04045, bg[:3] / 12.92, ((bg[:3] + 0.055) / 1.055) ** 2.4)  # the target encodes
        rp = enc.begin_render_pass(
            color_attachments=[{"view": t.color, "resolve_target": t.resolve, "clear_value": (*linear, bg[3]),
                                "load_op": "clear", "store_op": "store" if t.resolve is None else "discard"},
                               {"view": t.ids, "clear_value": (-1, 0, 0, 0),
                                "load_op": "clear", "store_op": "store"}],
            depth_stencil_attachment={"view": t.depth, "depth_clear_value": 1.0,
                                      "depth_load_op": "clear", "depth_store_op": "store"})
        if drawn:
            self._draw(rp, True, self.bind_group, [], samples)
        if runs:
            self._draw_blended(rp, runs, samples)
        rp.end()
        if t.pick is not None:      # sample 0 of depth and ids into the single-sample targets
            pp = enc.begin_render_pass(color_attachments=[
                {"view": v, "load_op": "clear", "store_op": "store", "clear_value": (0, 0, 0, 0)}
                for v in t.picked])
            pp.set_pipeline(self._pick[1])
            pp.set_bind_group(0, t.pick)
            pp.draw(3)
            pp.end()
        size = self.row_bytes * h
        for k, tex in enumerate(t.read):
            enc.copy_texture_to_buffer(
                {"texture": tex, "mip_level": 0, "origin": (0, 0, 0)},
                {"buffer": self.staging, "offset": k * size, "bytes_per_row": self.row_bytes,
                 "rows_per_image": h}, (w, h, 1))
        dev.queue.submit([enc.finish()])
        self.staging.map_sync(wgpu.MapMode.READ)
        try:    # one copy per output out of the mapped staging buffer, as wgraster's reads
            raw = np.frombuffer(self.staging.read_mapped(copy=False), np.uint8)
            rows = raw.reshape(3, h, self.row_bytes)[:, :, : 4 * w]
            color = rows[0].reshape(h, w, 4).copy()
            depth = rows[1].copy().view(np.float32).reshape(h, w)
            ids = rows[2].copy().view(np.int32).reshape(h, w)
        finally:
            self.staging.unmap()
        return Images(color, depth, ids)

    def split_ids(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """wgraster's ``triangle_id`` (index into the node's mesh faces) and ``instance_id``
        (index of the node in ``Scene.nodes``) of the loaded scene's global triangle ids
        (-1 for both where ``ids`` is -1)."""
        hit = ids >= 0
        k = np.searchsorted(self.tri_offsets, np.where(hit, ids, 0), side="right") - 1
        triangle = np.where(hit, ids - self.tri_offsets[k], -1).astype(np.int32)
        node = np.where(hit, self.node_index[np.minimum(k, len(self.node_index) - 1)], -1).astype(np.int32)
        return triangle, node

    def release(self) -> None:
        """Free the scene's buffers and shadow maps (targets are kept for the next scene of the
        same size)."""
        for b in self._buffers:
            b.destroy()
        self._buffers.clear()
        if self.shadow_texture is not None:
            self.shadow_texture.destroy()
        self.shadow_texture, self.shadow_layers, self.draws, self.blended = None, [], [], []
        self.blend_index_buffer = None
        self.blend_faces, self.blend_node = np.zeros((0, 3), np.uint32), np.zeros(0, np.int64)
        self.blend_centroids = np.zeros((0, 3))
