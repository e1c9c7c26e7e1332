"""Host-side images of the WGSL structs in ``wgsl/shared/types.wgsl`` (byte for byte)."""

from __future__ import annotations

import numpy as np

from .camera import Camera
from .clusters import cone_culling_applies
from .scene import (
    SHADING_MODES,
    AmbientLight,
    AreaLight,
    DirectionalLight,
    Light,
    Material,
    PointLight,
    SpotLight,
    direct_lights,
)
from .shadows import ShadowView

FRAME_BYTES = 512      # one frame: struct Frame (240 bytes), then at FRAME_RAYS_OFFSET struct ViewRays
FRAME_RAYS_OFFSET = 256
VIEW_RAYS_BYTES = 96
CHUNK_STRIDE = 256     # one struct Chunk per 256 bytes (uniform offset alignment)
INSTANCE_WORDS = 40
MATERIAL_WORDS = 32
TEXTURE_WORDS = 8
LIGHT_WORDS = 32
MAX_LIGHTS = 256       # non-ambient lights of a scene (the uniform array in types.wgsl)
SHADOW_VIEW_WORDS = 24
RECORD_BYTES = 64      # struct RasterTri
CLIP_ENTRY_BYTES = 64  # struct ClipEntry
COHERENT_BLOCK_BYTES = 16   # struct CoherentBlock (shared/outputs.wgsl)
FEW_BLOCK_BYTES = 32        # struct FewBlock (shared/outputs.wgsl)
STATUS_WORDS = 8
STATUS_FLAGS, STATUS_RECORDS, STATUS_RECORDS_MAX, STATUS_LIST_MAX = 0, 1, 2, 3
STATUS_TILES, STATUS_NONFINITE, STATUS_CLIP, STATUS_CLIP_MAX = 4, 5, 6, 7
TILE = 16              # must match TILE in types.wgsl
GUARD_PX = 16384.0     # guard band half-extent in pixels around the image centre


def mat_cols(m: np.ndarray) -> np.ndarray:
    """A 4x4 matrix as 16 float32 in WGSL's column-major order."""
    return np.asarray(m, dtype=np.float32).T.ravel()


def pack_rgba8(rgba) -> int:
    b = np.floor(np.clip(np.asarray(rgba, dtype=np.float64), 0, 1) * 255 + 0.5).astype(np.uint32)  # as pack4x8unorm
    return int(b[0] | (b[1] << 8) | (b[2] << 16) | (b[3] << 24))


def pack_frame(camera: Camera, lights: list[Light], background, small_dim: int,
               record_capacity: int, list_capacity: int, num_vertices: int, clip_capacity: int = 0) -> np.ndarray:
    """struct Frame, and struct ViewRays at FRAME_RAYS_OFFSET, as FRAME_BYTES / 4 uint32 words."""
    w = np.zeros(FRAME_BYTES // 4, dtype=np.uint32)
    f = w.view(np.float32)
    f[0:16] = mat_cols(camera.projection_matrix @ camera.view_matrix)
    f[16:32] = mat_cols(camera.view_matrix)
    f[32:35] = camera.eye
    f[35] = 0.0 if camera.orthographic else 1.0
    f[36:39] = camera.forward
    ambient = np.zeros(3)
    for light in lights:
        if isinstance(light, AmbientLight):
            ambient += np.asarray(light.color, dtype=np.float64) * light.intensity
    f[40:43] = ambient
    f[44] = 2.0 * GUARD_PX / camera.width
    f[45] = 2.0 * GUARD_PX / camera.height
    tiles_x = -(-camera.width // TILE)
    tiles_y = -(-camera.height // TILE)
    w[48:52] = (camera.width, camera.height, tiles_x, tiles_y)
    w[52] = len(direct_lights(lights))
    w[53] = small_dim
    w[54] = record_capacity
    w[55] = list_capacity
    w[56] = pack_rgba8(background)
    w[57] = tiles_x * tiles_y
    w[58] = num_vertices
    w[59] = clip_capacity
    if not np.all(np.isfinite(f[:48])):
        raise ValueError("camera or ambient light values must be finite")
    o, o_dx, o_dy, d, d_dx, d_dy = view_rays(camera)
    r = FRAME_RAYS_OFFSET // 4
    for k, v in enumerate((o, o_dx, o_dy, d, d_dx, d_dy)):
        f[r + 4 * k: r + 4 * k + 3] = v
    return w


def view_rays(camera: Camera) -> tuple[np.ndarray, ...]:
    """The view ray through NDC point (x, y) as origin + x origin_dx + y origin_dy and
    direction dir + x dir_dx + y dir_dy (not unit; its sign and length do not matter to shade),
    both affine in NDC: every ray passes through the camera centre, the point whose clip x, y
    and w are 0. A perspective camera has it at a finite point, the origin of every ray, and
    the direction towards the ray's near-plane point in homogeneous form is linear in NDC; a
    parallel camera has it at infinity, the common direction, and its near-plane points are
    affine in NDC. Returns (origin, origin_dx, origin_dy, dir, dir_dx, dir_dy)."""
    try:
        inv = np.linalg.inv(camera.projection_matrix @ camera.view_matrix)
    except np.linalg.LinAlgError:
        raise ValueError("the camera's view-projection matrix is singular") from None
    centre = inv[:, 2]                  # inv @ (0, 0, 1, 0)
    near = inv[:, [3, 0, 1]]            # homogeneous near-plane point: near @ (1, x, y)
    zero = np.zeros(3)
    if abs(centre[3]) > 1e-12 * np.abs(centre[:3]).max():
        eye = centre[:3] / centre[3]
        d = near[:3] - np.outer(eye, near[3])
        return eye, zero, zero, d[:, 0], d[:, 1], d[:, 2]
    if np.abs(near[3, 1:]).max() > 1e-12 * abs(near[3, 0]):
        raise ValueError("the camera's projection is neither perspective nor affine parallel: "
                         "its view rays are parallel but their near-plane points are not affine in NDC")
    o = near[:3] / near[3, 0]
    return o[:, 0], o[:, 1], o[:, 2], centre[:3], zero, zero


VIEW_PLANES_STRIDE = 256   # bytes per view in view_planes (a storage-binding offset step)
VIEW_PLANES_BYTES = 112    # what cull_clusters binds of one view: array<vec4f, 7>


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
    """One struct Chunk (start, count) per 256 bytes."""
    w = np.zeros((max(len(chunks), 1), CHUNK_STRIDE // 4), dtype=np.uint32)
    for i, (start, count) in enumerate(chunks):
        w[i, 0:2] = start, count
    return w.ravel()


def pack_instances(models: list[np.ndarray], material_index: list[int], tri_offsets: list[int],
                   node_index: list[int], cells: list[int], cone_scale: list[float] | None = None) -> np.ndarray:
    """struct Instance per node. ``cone_scale[i]``: the uniform scale of node i's transform
    when its clusters may be culled by their normal cones, else 0 (the default for all)."""
    w = np.zeros((max(len(models), 1), INSTANCE_WORDS), dtype=np.uint32)
    f = w.view(np.float32)
    for i, m in enumerate(models):
        with np.errstate(over="ignore"):
            f[i, 0:16] = mat_cols(m)
            f[i, 16:32] = mat_cols(np.linalg.inv(m).T)
        if not np.all(np.isfinite(f[i, :32])):
            raise ValueError(f"node transform {i} overflows float32 (NaN/inf after conversion)")
        w[i, 32:37] = material_index[i], tri_offsets[i], node_index[i], np.linalg.det(m[:3, :3]) < 0, cells[i]
        f[i, 37] = cone_scale[i] if cone_scale is not None else 0.0
    return w.ravel()


def pack_materials(materials: list[Material], texture_index: dict[int, int]) -> np.ndarray:
    """struct Material per material; ``texture_index`` maps id(Texture) to its slot."""
    w = np.zeros((max(len(materials), 1), MATERIAL_WORDS), dtype=np.uint32)
    f = w.view(np.float32)
    i32 = w.view(np.int32)

    def slot(t) -> int:
        return -1 if t is None else texture_index[id(t)]

    for i, m in enumerate(materials):
        f[i, 0:3] = m.color
        f[i, 4:7] = m.specular
        f[i, 8:11] = m.emission
        f[i, 12:16] = m.ka, m.kd, m.ks, m.shininess
        w[i, 16] = SHADING_MODES.index(m.shading)
        w[i, 17] = 0 if m.double_sided else 1
        w[i, 18] = 1 if m.double_sided else 0
        i32[i, 20:24] = [slot(t) for t in m.maps[:4]]
        displaced = slot(m.displacement_map)
        i32[i, 24] = displaced if m.displacement_mode == "relief" else -1
        i32[i, 19] = displaced if m.displacement_mode == "geometry" else -1
        w[i, 25:28] = m.relief_linear_steps, m.relief_binary_steps, 1 if m.relief_shadow_steps else 0
        f[i, 28:31] = m.bump_strength, m.displacement_scale, m.relief_shadow_steps
    return w.ravel()


def pack_textures(textures: list) -> tuple[np.ndarray, np.ndarray]:
    """struct TextureInfo per texture and all their texels (level 0 first, then the mips)."""
    from .texture import FILTERS, WRAPS

    info = np.zeros((max(len(textures), 1), TEXTURE_WORDS), dtype=np.uint32)
    chunks = [np.zeros((1, 4), np.float32)]
    offset = 1
    for i, t in enumerate(textures):
        width, height = t.size
        info[i, 0] = offset
        info[i, 2:7] = width, height, WRAPS.index(t.wrap), FILTERS.index(t.filter), len(t.levels)
        for level in t.levels:
            chunks.append(level.reshape(-1, 4))
            offset += len(chunks[-1])
    return info.ravel(), np.concatenate(chunks)


def pack_lights(lights: list[Light], views: list[ShadowView]) -> np.ndarray:
    """Every non-ambient light (ambient ones are summed into Frame.ambient), with the range
    of its shadow views, in MAX_LIGHTS rows (the rest zero)."""
    direct = direct_lights(lights)
    if len(direct) > MAX_LIGHTS:
        raise ValueError(f"the scene has {len(direct)} lights besides ambient ones; at most {MAX_LIGHTS} are supported")
    w = np.zeros((MAX_LIGHTS, LIGHT_WORDS), dtype=np.uint32)
    f = w.view(np.float32)
    for i, light in enumerate(direct):
        f[i, 0:3] = np.asarray(light.color, dtype=np.float64) * light.intensity
        mine = [k for k, v in enumerate(views) if v.light == i]
        if mine:
            w[i, 20:23] = mine[0], len(mine), light.shadow.pcf
            f[i, 24:26] = light.shadow.normal_offset, light.shadow.light_offset
        if isinstance(light, DirectionalLight):
            f[i, 8:11] = light.direction
            w[i, 28] = 0
            continue
        f[i, 4:7] = light.position
        if isinstance(light, AreaLight):
            f[i, 8:11] = light.direction
            half = np.asarray(light.size) / 2 if light.shape == "rect" else (light.size / 2,) * 2
            f[i, 12:16] = half[0], half[1], 0.0 if light.shape == "rect" else 1.0, light.samples
            f[i, 16:19] = light.tangent
            f[i, 19] = light.area
            w[i, 28] = 3
            continue
        f[i, 15] = 1.0 if light.falloff else 0.0
        if isinstance(light, PointLight):
            w[i, 28] = 1
        elif isinstance(light, SpotLight):
            f[i, 8:11] = light.direction
            f[i, 12] = np.cos(np.radians(light.inner_angle))
            f[i, 13] = np.cos(np.radians(light.outer_angle))
            f[i, 14] = light.exponent
            w[i, 28] = 2
    if not np.all(np.isfinite(f[:, :20])):
        raise ValueError("light parameters must be finite")
    return w.ravel()


def pack_shadow_views(views: list[ShadowView], offsets: list[int]) -> np.ndarray:
    """struct ShadowView per map; ``offsets`` are each map's first texel in shadow_maps."""
    w = np.zeros((max(len(views), 1), SHADOW_VIEW_WORDS), dtype=np.uint32)
    f = w.view(np.float32)
    for i, (v, off) in enumerate(zip(views, offsets, strict=True)):
        f[i, 0:16] = mat_cols(v.camera.projection_matrix @ v.camera.view_matrix)
        f[i, 16:20] = v.texel, 0.0 if v.camera.orthographic else 1.0, v.camera.near, v.camera.far
        w[i, 20:22] = off, v.camera.width
    return w.ravel()
