"""Host-side images of the WGSL structs: each pack_* fills records of a structured dtype of
``layouts`` (one per struct of ``shared/types.wgsl``) by field name and returns their bytes
as uint32 words."""

from __future__ import annotations

import numpy as np

from . import layouts
from .camera import Camera
from .clusters import cone_culling_applies
from .layouts import (
    CHUNK_STRIDE,
    CLIP_ENTRY_BYTES,
    COHERENT_BLOCK_BYTES,
    FEW_BLOCK_BYTES,
    FRAME_BYTES,
    FRAME_RAYS_OFFSET,
    LIGHT_AREA,
    LIGHT_DIRECTIONAL,
    LIGHT_POINT,
    LIGHT_SPOT,
    MAX_LIGHTS,
    RECORD_BYTES,
    STATUS_CLIP,
    STATUS_CLIP_MAX,
    STATUS_FLAGS,
    STATUS_LIST_MAX,
    STATUS_NONFINITE,
    STATUS_RECORDS,
    STATUS_RECORDS_MAX,
    STATUS_TILES,
    STATUS_WORDS,
    TILE,
    VIEW_RAYS_BYTES,
    columns,
)
from .samples import span as sample_span
from .scene import (
    ALPHA_MODES,
    SHADING_MODES,
    AmbientLight,
    AreaLight,
    DirectionalLight,
    Light,
    Material,
    PointLight,
    Relief,
    SpotLight,
    direct_lights,
)
from .shadows import ShadowView

# the layouts' constants that other modules import from here
__all__ = [
    "CHUNK_STRIDE", "CLIP_ENTRY_BYTES", "COHERENT_BLOCK_BYTES", "FEW_BLOCK_BYTES", "FRAME_BYTES",
    "FRAME_RAYS_OFFSET", "GUARD_PX", "MAX_LIGHTS", "RECORD_BYTES", "STATUS_CLIP", "STATUS_CLIP_MAX",
    "STATUS_FLAGS", "STATUS_LIST_MAX", "STATUS_NONFINITE", "STATUS_RECORDS", "STATUS_RECORDS_MAX",
    "STATUS_TILES", "STATUS_WORDS", "TILE", "VIEW_PLANES_BYTES", "VIEW_PLANES_STRIDE", "VIEW_RAYS_BYTES",
    "mat_cols", "pack_chunks", "pack_frame", "pack_instances", "pack_lights", "pack_materials",
    "pack_rgba8", "pack_shadow_views", "pack_textures", "pack_view_planes", "view_rays",
]

GUARD_PX = 16384.0     # guard band half-extent in pixels around the image centre
VIEW_PLANES_STRIDE = 256   # bytes per view in view_planes (a storage-binding offset step)
VIEW_PLANES_BYTES = 112    # what cull_clusters binds of one view: array<vec4f, 7>


def _words(records: np.ndarray) -> np.ndarray:
    """Records of a layouts dtype as their uint32 words (a view)."""
    return records.view(np.uint32)


def _records(n: int, dtype: np.dtype) -> np.ndarray:
    """n zeroed records (at least one: a binding is never empty)."""
    return np.zeros(max(n, 1), dtype)


def mat_cols(m: np.ndarray) -> np.ndarray:
    """A 4x4 matrix as 16 float32 in WGSL's column-major order."""
    return columns(m).ravel()


def pack_rgba8(rgba) -> int:
    b = np.floor(np.clip(np.asarray(rgba, dtype=np.float64), 0, 1) * 255 + 0.5).astype(np.uint32)  # as pack4x8unorm
    return int(b[0] | (b[1] << 8) | (b[2] << 16) | (b[3] << 24))


def pack_frame(camera: Camera, lights: list[Light], background, small_dim: int,
               record_capacity: int, list_capacity: int, num_vertices: int, clip_capacity: int = 0,
               samples: int = 1) -> np.ndarray:
    """struct Frame, and struct ViewRays at FRAME_RAYS_OFFSET, as FRAME_BYTES / 4 uint32 words.
    ``samples``: samples per pixel rasterized in this view (samples.span)."""
    buf = np.zeros(1, layouts.FrameBuffer)
    f, rays = buf["frame"], buf["rays"]
    f["view_proj"] = columns(camera.projection_matrix @ camera.view_matrix)
    f["view"] = columns(camera.view_matrix)
    f["eye"][:, :3] = camera.eye
    f["eye"][:, 3] = 0.0 if camera.orthographic else 1.0
    f["forward"][:, :3] = camera.forward
    ambient = np.zeros(3)
    for light in lights:
        if isinstance(light, AmbientLight):
            ambient += np.asarray(light.color, dtype=np.float64) * light.intensity
    f["ambient"][:, :3] = ambient
    f["guard"][:, :2] = 2.0 * GUARD_PX / camera.width, 2.0 * GUARD_PX / camera.height
    tiles_x = -(-camera.width // TILE)
    tiles_y = -(-camera.height // TILE)
    f["size"] = camera.width, camera.height
    f["tiles"] = tiles_x, tiles_y
    f["num_lights"] = len(direct_lights(lights))
    f["small_dim"] = small_dim
    f["record_capacity"] = record_capacity
    f["list_capacity"] = list_capacity
    f["background"] = pack_rgba8(background)
    f["num_tiles"] = tiles_x * tiles_y
    f["num_vertices"] = num_vertices
    f["clip_capacity"] = clip_capacity
    f["sample_span"] = sample_span(samples)
    if not all(np.all(np.isfinite(f[k])) for k in ("view_proj", "view", "eye", "forward", "ambient", "guard")):
        raise ValueError("camera or ambient light values must be finite")
    for name, v in zip(layouts.ViewRays.names, view_rays(camera), strict=True):
        rays[name][:, :3] = v
    return _words(buf)


def view_rays(camera: Camera) -> tuple[np.ndarray, ...]:
    """The view ray through NDC point (x, y) as origin + x origin_dx + y origin_dy and
    direction dir + x dir_dx + y dir_dy (not unit; its sign and length do not matter to shade),
    both affine in NDC: every ray passes through the camera centre, the point whose clip x, y
    and w are 0. A perspective camera has it at a finite point, the origin of every ray, and
    the direction towards the ray's near-plane point in homogeneous form is linear in NDC; a
    parallel camera has it at infinity, the common direction, and its near-plane points are
    affine in NDC. Returns (origin, origin_dx, origin_dy, dir, dir_dx, dir_dy)."""
    m = camera.projection_matrix @ camera.view_matrix
    try:
        inv = np.linalg.inv(m)
    except np.linalg.LinAlgError:
        raise ValueError("the camera's view-projection matrix is singular") from None
    centre = inv[:, 2]                  # inv @ (0, 0, 1, 0)
    near = inv[:, [3, 0, 1]]            # homogeneous near-plane point: near @ (1, x, y)
    zero = np.zeros(3)
    # The camera centre (clip x = y = w = 0) is a finite point when the linear part of those
    # rows is invertible: a test of the matrix alone, whatever the scene's scale and wherever
    # the camera is (centre[3] shrinks as 1 / the eye's distance from the world origin).
    lin = m[[0, 1, 3], :3]
    if abs(np.linalg.det(lin)) > 1e-12 * np.prod(np.linalg.norm(lin, axis=1)):
        eye = centre[:3] / centre[3]
        d = near[:3] - np.outer(eye, near[3])
        return eye, zero, zero, d[:, 0], d[:, 1], d[:, 2]
    if np.abs(near[3, 1:]).max() > 1e-12 * abs(near[3, 0]):
        raise ValueError("the camera's projection is neither perspective nor affine parallel: "
                         "its view rays are parallel but their near-plane points are not affine in NDC")
    o = near[:3] / near[3, 0]
    return o[:, 0], o[:, 1], o[:, 2], centre[:3], zero, zero


def pack_view_planes(camera: Camera) -> np.ndarray:
    """What cull_clusters needs of a view, in VIEW_PLANES_STRIDE bytes: the six planes of
    its view volume in world space, (a, b, c, d) with a x + b y + c z + d >= 0 inside
    (rows of the view-projection matrix: w + x, w - x, w + y, w - y, z, w - z), then a word
    that is 1 when back-facing clusters may be culled."""
    m = (camera.projection_matrix @ camera.view_matrix).astype(np.float64)
    planes = np.stack([m[3] + m[0], m[3] - m[0], m[3] + m[1], m[3] - m[1], m[2], m[3] - m[2]])
    out = np.zeros(VIEW_PLANES_STRIDE // 4, np.float32)
    out[:24] = planes.ravel()
    out[24] = 1.0 if cone_culling_applies(camera) else 0.0
    return out


def pack_chunks(chunks: list[tuple[int, int]]) -> np.ndarray:
    """One struct Chunk (start, count) per CHUNK_STRIDE bytes."""
    slots = _records(len(chunks), layouts.ChunkSlot)
    rec = slots["chunk"]
    for i, (start, count) in enumerate(chunks):
        rec["start"][i], rec["count"][i] = start, count
    return _words(slots)


def pack_instances(models: list[np.ndarray], material_index: list[int], tri_offsets: list[int],
                   node_index: list[int], cells: list[int], cone_scale: list[float] | None = None,
                   vertex_delta: list[int] | None = None) -> np.ndarray:
    """struct Instance per node. ``cone_scale[i]``: the uniform scale of node i's transform
    when its clusters may be culled by their normal cones, else 0 (the default for all).
    ``vertex_delta[i]``: node i's first world vertex minus its mesh's first model vertex
    (0 for all by default)."""
    rec = _records(len(models), layouts.Instance)
    for i, m in enumerate(models):
        with np.errstate(over="ignore"):
            rec["model"][i] = columns(m)
            rec["normal_matrix"][i] = columns(np.linalg.inv(m).T)
        if not (np.all(np.isfinite(rec["model"][i])) and np.all(np.isfinite(rec["normal_matrix"][i]))):
            raise ValueError(f"node transform {i} overflows float32 (NaN/inf after conversion)")
        rec["material"][i] = material_index[i]
        rec["tri_offset"][i] = tri_offsets[i]
        rec["node"][i] = node_index[i]
        rec["mirrored"][i] = np.linalg.det(m[:3, :3]) < 0
        rec["cells"][i] = cells[i]
        rec["cone_scale"][i] = cone_scale[i] if cone_scale is not None else 0.0
        rec["vertex_delta"][i] = vertex_delta[i] if vertex_delta is not None else 0
    return _words(rec)


def pack_materials(materials: list[Material], texture_index: dict[int, int]) -> np.ndarray:
    """struct Material per material; ``texture_index`` maps id(Texture) to its slot. The
    relief fields of a material without relief hold Relief's defaults, and detail.y (relief
    depth or displacement scale) its displacement's scale. A metallic-roughness map is
    packed for PBR materials only (the others do not read metallic and roughness)."""
    rec = _records(len(materials), layouts.Material)
    lit = rec["lit"]

    def slot(t) -> int:
        return -1 if t is None else texture_index[id(t)]

    for i, m in enumerate(materials):
        if m.relief is not None and m.displacement is not None:
            raise ValueError(f"material {i} has both relief and displacement; it takes one of them")
        pbr = m.shading == "pbr"
        lit["color"][i, :3] = m.color
        lit["specular"][i, :3] = m.specular
        lit["emission"][i, :3] = m.emission
        lit["ka"][i], lit["kd"][i], lit["ks"][i], lit["shininess"][i] = m.ka, m.kd, m.ks, m.shininess
        lit["metallic"][i], lit["roughness"][i], lit["occlusion"][i] = m.metallic, m.roughness, 1.0
        lit["pbr"][i] = 1 if pbr else 0
        rec["shading"][i] = SHADING_MODES.index(m.shading)
        rec["cull_back"][i] = 0 if m.double_sided else 1
        rec["double_sided"][i] = 1 if m.double_sided else 0
        maps = [slot(t) for t in m.maps[:7]]
        rec["maps"][i] = maps[:4]
        rec["maps2"][i] = maps[4] if pbr else -1, maps[5], maps[6], -1
        rec["occlusion_strength"][i] = m.occlusion_strength
        rec["alpha_mode"][i] = ALPHA_MODES.index(m.resolved_alpha_mode)
        rec["alpha_cutoff"][i] = m.alpha_cutoff
        lit["color"][i, 3] = m.opacity
        relief = m.relief if m.relief is not None else Relief   # the class: its defaults
        rec["relief_map"][i] = slot(m.relief.map) if m.relief is not None else -1
        rec["displace_map"][i] = slot(m.displacement.map) if m.displacement is not None else -1
        rec["relief_linear"][i] = relief.linear_steps
        rec["relief_binary"][i] = relief.binary_steps
        rec["relief_shadow"][i] = 1 if relief.shadow_steps else 0
        depth = m.displacement.scale if m.displacement is not None else relief.depth
        rec["detail"][i] = m.bump_strength, depth, relief.shadow_steps, m.normal_scale
    return _words(rec)


def pack_textures(textures: list) -> tuple[np.ndarray, np.ndarray]:
    """struct TextureInfo per texture, and texels[] as u32 words: texture.wgsl's table of sRGB
    bytes, then every texture where texture.texel_layout puts it, level 0 first, then the
    mips, in its storage format."""
    from .texture import FILTERS, LUT_SRGB8, SRGB8_TABLE, WRAPS, texel_layout

    offsets, total = texel_layout(textures)
    info = _records(len(textures), layouts.TextureInfo)
    texels = np.zeros(total, np.uint32)
    texels[LUT_SRGB8:LUT_SRGB8 + 256] = SRGB8_TABLE.view(np.uint32)
    for i, (t, offset) in enumerate(zip(textures, offsets, strict=True)):
        info["offset"][i], info["texel_format"][i] = offset, t.texel_format
        info["size"][i] = t.size
        info["mode"][i, :3] = WRAPS.index(t.wrap), FILTERS.index(t.filter), len(t.levels)
        for words in t.words():
            texels[offset:offset + len(words)] = words
            offset += len(words)
    return _words(info), texels


def pack_lights(lights: list[Light], views: list[ShadowView]) -> np.ndarray:
    """Every non-ambient light (ambient ones are summed into Frame.ambient), with the range
    of its shadow views, in MAX_LIGHTS rows (the rest zero)."""
    direct = direct_lights(lights)
    if len(direct) > MAX_LIGHTS:
        raise ValueError(f"the scene has {len(direct)} lights besides ambient ones; at most {MAX_LIGHTS} are supported")
    rec = np.zeros(MAX_LIGHTS, layouts.Light)
    for i, light in enumerate(direct):
        rec["color"][i, :3] = np.asarray(light.color, dtype=np.float64) * light.intensity
        mine = [k for k, v in enumerate(views) if v.light == i]
        if mine:
            rec["shadow"][i, :3] = mine[0], len(mine), light.shadow.pcf
            rec["shadow_bias"][i, :2] = light.shadow.normal_offset, light.shadow.light_offset
        if isinstance(light, DirectionalLight):
            rec["direction"][i, :3] = light.direction
            rec["kind"][i] = LIGHT_DIRECTIONAL
            continue
        rec["position"][i, :3] = light.position
        if isinstance(light, AreaLight):
            rec["direction"][i, :3] = light.direction
            half = np.asarray(light.size) / 2 if light.shape == "rect" else (light.size / 2,) * 2
            rec["params"][i] = half[0], half[1], 0.0 if light.shape == "rect" else 1.0, light.samples
            rec["axis"][i, :3] = light.tangent
            rec["axis"][i, 3] = light.area
            rec["kind"][i] = LIGHT_AREA
            continue
        rec["params"][i, 3] = 1.0 if light.falloff else 0.0
        if isinstance(light, PointLight):
            rec["kind"][i] = LIGHT_POINT
        elif isinstance(light, SpotLight):
            rec["direction"][i, :3] = light.direction
            rec["params"][i, :3] = (np.cos(np.radians(light.inner_angle)), np.cos(np.radians(light.outer_angle)),
                                    light.exponent)
            rec["kind"][i] = LIGHT_SPOT
    if not all(np.all(np.isfinite(rec[k])) for k in ("color", "position", "direction", "params", "axis")):
        raise ValueError("light parameters must be finite")
    return _words(rec)


def pack_shadow_views(views: list[ShadowView], offsets: list[int]) -> np.ndarray:
    """struct ShadowView per map; ``offsets`` are each map's first texel in shadow_maps."""
    rec = _records(len(views), layouts.ShadowView)
    for i, (v, off) in enumerate(zip(views, offsets, strict=True)):
        rec["view_proj"][i] = columns(v.camera.projection_matrix @ v.camera.view_matrix)
        rec["texel"][i] = v.texel, 0.0 if v.camera.orthographic else 1.0, v.camera.near, v.camera.far
        rec["map"][i, :2] = off, v.camera.width
    return _words(rec)
