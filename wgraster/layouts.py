"""One source for the host side of the shaders' data: a numpy structured dtype per WGSL struct
of ``shared/types.wgsl``, ``shared/blocks.wgsl`` and ``tessellate.wgsl`` (named as in WGSL, fields in WGSL order
with their WGSL byte offsets, itemsize the WGSL struct size), the byte sizes derived from
them, and host copies of the WGSL constants the host reads or writes.

Offsets follow WGSL's layout rules (f32 / u32 / i32: 4 bytes, align 4; vec2: 8, align 8;
vec4: 16, align 16; vec3: 12 bytes, align 16; mat4x4f: 64, align 16; a struct's alignment
is its largest member's and its size is rounded up to it). A ``mat4x4f`` field is (4, 4)
float32 indexed [column][row]: assign ``columns(m)`` (``m.T``) for a row-major matrix ``m``.
tests/test_layouts.py parses the WGSL structs, lays them out itself and compares every
field's name, order, type, offset and size and every struct's size with these dtypes;
tests/test_constants.py compares the constants. Fill records by field name:
``rec = np.zeros(n, Light); rec["kind"] = LIGHT_AREA; rec["params"][:, :2] = half``.
"""

from __future__ import annotations

import numpy as np

F32 = np.dtype("<f4")
U32 = np.dtype("<u4")
I32 = np.dtype("<i4")
VEC2U = np.dtype((U32, (2,)))
VEC2I = np.dtype((I32, (2,)))
VEC4F = np.dtype((F32, (4,)))
VEC4U = np.dtype((U32, (4,)))
VEC4I = np.dtype((I32, (4,)))
MAT4X4F = np.dtype((F32, (4, 4)))   # [column][row]

UNIFORM_OFFSET_ALIGNMENT = 256      # WebGPU's minUniformBufferOffsetAlignment (a binding's offset step)


def struct(size: int, *fields: tuple[str, np.dtype, int]) -> np.dtype:
    """A structured dtype of ``(name, dtype, byte offset)`` fields, ``size`` bytes a record."""
    names, formats, offsets = zip(*fields, strict=True)
    return np.dtype({"names": list(names), "formats": list(formats), "offsets": list(offsets), "itemsize": size})


def columns(m) -> np.ndarray:
    """A 4x4 matrix as a mat4x4f field's value: float32, [column][row]."""
    return np.asarray(m, dtype=np.float32).T


def _round_up(n: int, k: int) -> int:
    return -(-n // k) * k


# ---- shared/types.wgsl ----------------------------------------------------------------------

Frame = struct(
    256,
    ("view_proj", MAT4X4F, 0),
    ("view", MAT4X4F, 64),
    ("eye", VEC4F, 128),
    ("forward", VEC4F, 144),
    ("ambient", VEC4F, 160),
    ("guard", VEC4F, 176),
    ("size", VEC2U, 192),
    ("tiles", VEC2U, 200),
    ("num_lights", U32, 208),
    ("small_dim", I32, 212),
    ("record_capacity", U32, 216),
    ("list_capacity", U32, 220),
    ("background", U32, 224),
    ("num_tiles", U32, 228),
    ("num_vertices", U32, 232),
    ("clip_capacity", U32, 236),
    ("sample_span", VEC4I, 240),
)

ClipEntry = struct(
    64,
    ("c0", VEC4F, 0),
    ("c1", VEC4F, 16),
    ("c2", VEC4F, 32),
    ("triangle", U32, 48),
    ("_pad0", U32, 52),
    ("_pad1", U32, 56),
    ("_pad2", U32, 60),
)

Chunk = struct(
    16,
    ("start", U32, 0),
    ("count", U32, 4),
    ("_pad0", U32, 8),
    ("_pad1", U32, 12),
)

Instance = struct(
    160,
    ("model", MAT4X4F, 0),
    ("normal_matrix", MAT4X4F, 64),
    ("material", U32, 128),
    ("tri_offset", U32, 132),
    ("node", U32, 136),
    ("mirrored", U32, 140),
    ("cells", U32, 144),
    ("cone_scale", F32, 148),
    ("vertex_delta", U32, 152),
    ("_pad2", U32, 156),
)

Lit = struct(
    80,
    ("color", VEC4F, 0),
    ("specular", VEC4F, 16),
    ("emission", VEC4F, 32),
    ("ka", F32, 48),
    ("kd", F32, 52),
    ("ks", F32, 56),
    ("shininess", F32, 60),
    ("metallic", F32, 64),
    ("roughness", F32, 68),
    ("occlusion", F32, 72),
    ("pbr", U32, 76),
)

Material = struct(
    176,
    ("lit", Lit, 0),
    ("shading", U32, 80),
    ("cull_back", U32, 84),
    ("double_sided", U32, 88),
    ("displace_map", I32, 92),
    ("maps", VEC4I, 96),
    ("relief_map", I32, 112),
    ("relief_linear", U32, 116),
    ("relief_binary", U32, 120),
    ("relief_shadow", U32, 124),
    ("detail", VEC4F, 128),
    ("maps2", VEC4I, 144),
    ("occlusion_strength", F32, 160),
    ("alpha_mode", U32, 164),
    ("alpha_cutoff", F32, 168),
    ("_pad0", U32, 172),
)

TextureInfo = struct(
    32,
    ("offset", U32, 0),
    ("texel_format", U32, 4),
    ("size", VEC2U, 8),
    ("mode", VEC4U, 16),
)

Light = struct(
    128,
    ("color", VEC4F, 0),
    ("position", VEC4F, 16),
    ("direction", VEC4F, 32),
    ("params", VEC4F, 48),
    ("axis", VEC4F, 64),
    ("shadow", VEC4U, 80),
    ("shadow_bias", VEC4F, 96),
    ("kind", U32, 112),
    ("_pad0", U32, 116),
    ("_pad1", U32, 120),
    ("_pad2", U32, 124),
)

ViewRays = struct(
    96,
    ("origin", VEC4F, 0),
    ("origin_dx", VEC4F, 16),
    ("origin_dy", VEC4F, 32),
    ("dir", VEC4F, 48),
    ("dir_dx", VEC4F, 64),
    ("dir_dy", VEC4F, 80),
)

ShadowView = struct(
    96,
    ("view_proj", MAT4X4F, 0),
    ("texel", VEC4F, 64),
    ("map", VEC4U, 80),
)

Cluster = struct(
    32,
    ("sphere", VEC4F, 0),
    ("cone", VEC4F, 16),
)

RasterTri = struct(
    64,
    ("v0", VEC2I, 0),
    ("v1", VEC2I, 8),
    ("v2", VEC2I, 16),
    ("id", U32, 24),
    ("wide", U32, 28),
    ("z", VEC4F, 32),
    ("bbox", VEC4I, 48),
)

# ---- shared/blocks.wgsl --------------------------------------------------------------------

CoherentBlock = struct(
    16,
    ("block", U32, 0),
    ("first", U32, 4),
    ("second", U32, 8),
    ("pixels", U32, 12),
)

FewBlock = struct(
    32,
    ("tris", VEC4U, 0),
    ("block", U32, 16),
    ("pixels", U32, 20),
)

# ---- tessellate.wgsl ------------------------------------------------------------------------

TessVertex = struct(
    32,
    ("p", VEC4F, 0),
    ("n", VEC4F, 16),
)

TessParams = struct(
    16,
    ("first_generated", U32, 0),
    ("count", U32, 4),
    ("_pad0", U32, 8),
    ("_pad1", U32, 12),
)

# Every struct above by its WGSL name, and the file that declares it.
STRUCTS: dict[str, tuple[str, np.dtype]] = {
    **{name: ("shared/types.wgsl", globals()[name])
       for name in ("Frame", "ClipEntry", "Chunk", "Instance", "Lit", "Material", "TextureInfo", "Light",
                    "ViewRays", "ShadowView", "Cluster", "RasterTri")},
    **{name: ("shared/blocks.wgsl", globals()[name]) for name in ("CoherentBlock", "FewBlock")},
    **{name: ("tessellate.wgsl", globals()[name]) for name in ("TessVertex", "TessParams")},
}

# ---- host copies of WGSL constants (shared/types.wgsl) --------------------------------------

LIGHT_DIRECTIONAL, LIGHT_POINT, LIGHT_SPOT, LIGHT_AREA = 0, 1, 2, 3      # Light.kind
SHADING_FLAT, SHADING_GOURAUD, SHADING_PHONG, SHADING_PBR = 0, 1, 2, 3    # Material.shading (scene.SHADING_MODES)
ALPHA_OPAQUE, ALPHA_MASK, ALPHA_BLEND = 0, 1, 2                           # Material.alpha_mode (scene.ALPHA_MODES)
MAX_LIGHTS = 256       # non-ambient lights of a scene: the uniform array<Light, MAX_LIGHTS>
LAYER_SLOTS = 8        # layered fragments per pixel and round (raster_layers, composite)
MAX_SAMPLES = 16       # samples per pixel at most (samples.PATTERNS)
TILE = 16              # tile edge in pixels
CLUSTER = 64           # triangles per cluster (setup's workgroup size)
NO_CONE = -2.0         # Cluster.cone.w of a cluster without a useful cone (its sphere holds)
NO_BOUNDS = -3.0       # ... of a cluster without bounds (spans two nodes, or a tessellated one)
# words of the status buffer, and the bits of its STATUS_FLAGS word
STATUS_FLAGS, STATUS_RECORDS, STATUS_RECORDS_MAX, STATUS_LIST_MAX = 0, 1, 2, 3
STATUS_TILES, STATUS_NONFINITE, STATUS_CLIP, STATUS_CLIP_MAX = 4, 5, 6, 7
STATUS_LAYERS_MAX = 8
STATUS_WORDS = 9
FAIL_RECORDS, FAIL_LIST, FAIL_CLIP = 1, 2, 4

# ---- byte sizes of the buffers' elements ----------------------------------------------------

# The frame buffer: struct Frame, then struct ViewRays at FRAME_RAYS_OFFSET (each bound on its own).
FRAME_RAYS_OFFSET = _round_up(Frame.itemsize, UNIFORM_OFFSET_ALIGNMENT)
VIEW_RAYS_BYTES = ViewRays.itemsize
FRAME_BYTES = FRAME_RAYS_OFFSET + _round_up(VIEW_RAYS_BYTES, UNIFORM_OFFSET_ALIGNMENT)
FrameBuffer = struct(FRAME_BYTES, ("frame", Frame, 0), ("rays", ViewRays, FRAME_RAYS_OFFSET))
CHUNK_STRIDE = _round_up(Chunk.itemsize, UNIFORM_OFFSET_ALIGNMENT)   # one struct Chunk per binding offset
ChunkSlot = struct(CHUNK_STRIDE, ("chunk", Chunk, 0))
LIGHTS_BYTES = MAX_LIGHTS * Light.itemsize     # the lights uniform (a multiple of 16 bytes a Light)
RECORD_BYTES = RasterTri.itemsize
CLIP_ENTRY_BYTES = ClipEntry.itemsize
TILE_REACH_BYTES = VEC2U.itemsize     # per tile-list entry: its depth keys in the tile (raster_layers)
CLUSTER_BYTES = Cluster.itemsize
COHERENT_BLOCK_BYTES = CoherentBlock.itemsize
FEW_BLOCK_BYTES = FewBlock.itemsize
