// Structs shared by every pass. Their host images are the numpy dtypes of the same names in
// wgraster/layouts.py (with the constants the host mirrors), which wgraster/packing.py
// fills by field name; tests/test_layouts.py lays these declarations out by WGSL's rules
// and compares every field with them.

// Per-frame constants (one uniform buffer).
struct Frame {
    view_proj: mat4x4f,     // world -> clip (WebGPU clip space, z in [0, 1])
    view: mat4x4f,          // world -> camera (camera looks down -z)
    eye: vec4f,             // xyz: camera position; w: 1 perspective, 0 orthographic
    forward: vec4f,         // xyz: camera viewing direction (unit)
    ambient: vec4f,         // rgb: summed ambient light I_AL (linear)
    guard: vec4f,           // xy: guard band half-extent in NDC units
    size: vec2u,            // image width, height in pixels
    tiles: vec2u,           // tile grid width, height
    num_lights: u32,
    small_dim: i32,         // triangles whose pixel bbox is at most this wide and tall
                            // are rasterized one per thread in setup
    record_capacity: u32,   // capacity of the large-triangle record buffer
    list_capacity: u32,     // capacity of the tile list buffer
    background: u32,        // packed sRGB rgba8 of the background
    num_tiles: u32,
    num_vertices: u32,
    clip_capacity: u32,     // capacity of the clip list (triangles that need clipping)
    sample_span: vec4i,     // xy, zw: the smallest and largest sample offsets in a pixel, in
                            // 1/256 px from its corner (128 everywhere: the pixel centres alone)
}

// A triangle on setup's clip list, with the clip coordinates setup computed for it: the clip
// pass clips exactly those, so a vertex shared with an unclipped neighbour has the same bits
// in both passes whatever the compiler does with to_clip in each (CLIP_ENTRY_BYTES).
struct ClipEntry {
    c0: vec4f,
    c1: vec4f,
    c2: vec4f,
    triangle: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// Per-chunk constants: setup runs over triangles [start, start + count).
struct Chunk {
    start: u32,
    count: u32,
    _pad0: u32,
    _pad1: u32,
}

// One scene node that draws a mesh.
struct Instance {
    model: mat4x4f,
    normal_matrix: mat4x4f, // inverse-transpose of the model matrix (upper 3x3 used)
    material: u32,
    tri_offset: u32,        // first global triangle index of this instance
    node: u32,              // index of the node in Scene.nodes (the instance_id output)
    mirrored: u32,          // 1 when the model matrix has a negative determinant (flips winding)
    cells: u32,             // sub-triangles per face of a tessellated (displaced) mesh, else 1
    cone_scale: f32,        // > 0: uniform scale of the model matrix, whose clusters may be
                            // culled by their normal cones (cull_clusters); 0: never
    vertex_delta: u32,      // world vertex index - model vertex index: the node's vertices in
                            // world_pos / world_normal, its mesh's (shared by every node that
                            // draws it) in positions / normals / uvs / colors
    _pad2: u32,
}

const SHADING_FLAT: u32 = 0u;
const SHADING_GOURAUD: u32 = 1u;
const SHADING_PHONG: u32 = 2u;
const SHADING_PBR: u32 = 3u;        // lit per pixel as Phong, by the glTF BRDF (pbr.wgsl)

// The reflection model's coefficients: all that lighting reads of a material (kept apart
// so that a pixel loads these 80 bytes, not the whole material). Shade scales them by the
// material's maps and the vertex colours per pixel.
struct Lit {
    color: vec4f,           // linear base colour (K_D = kd * color, K_A = ka * color; PBR:
                            // the base colour)
    specular: vec4f,        // linear specular colour (K_S = ks * specular)
    emission: vec4f,        // linear emitted intensity I_E
    ka: f32,
    kd: f32,
    ks: f32,
    shininess: f32,
    metallic: f32,          // PBR: metalness, 0..1
    roughness: f32,         // PBR: perceptual roughness, 0..1 (alpha = roughness^2)
    occlusion: f32,         // ambient occlusion factor of the ambient term (1: none)
    pbr: u32,               // 1: the glTF BRDF (SHADING_PBR), 0: the course's model
}

struct Material {
    lit: Lit,
    shading: u32,
    cull_back: u32,         // 1: back faces are culled in setup
    double_sided: u32,      // 1: back faces are lit with the flipped normal
    displace_map: i32,      // height map of geometric displacement (tessellate), or -1
    maps: vec4i,            // textures (index or -1): diffuse colour, specular, bump, normal
    relief_map: i32,        // height map ray-marched for relief mapping, or -1
    relief_linear: u32,     // linear search steps (1 = binary search alone)
    relief_binary: u32,     // binary search steps
    relief_shadow: u32,     // 1: march towards each light for self-shadowing
    detail: vec4f,          // x: bump strength (world height of B = 1), y: relief depth
                            // (world units), z: relief shadow steps, w: normal-map scale
    maps2: vec4i,           // textures (index or -1): metallic-roughness (PBR), emission,
                            // occlusion; w: -1
    occlusion_strength: f32,    // ao = 1 + occlusion_strength * (red - 1)
    alpha_mode: u32,        // ALPHA_OPAQUE, ALPHA_MASK, ALPHA_BLEND (lit.color.a: opacity)
    alpha_cutoff: f32,      // ALPHA_MASK: alpha >= cutoff is opaque, the rest is dropped
    _pad0: u32,
}

const ALPHA_OPAQUE: u32 = 0u;
const ALPHA_MASK: u32 = 1u;
const ALPHA_BLEND: u32 = 2u;

// One texture: a mip chain of texels stored as texel_format says (texture.wgsl).
struct TextureInfo {
    offset: u32,            // first u32 word of level 0 in texels[]
    texel_format: u32,      // TEXELS_RGBA32F / TEXELS_RGBA16F / TEXELS_UNORM8 / TEXELS_SRGB8
    size: vec2u,            // level 0 width, height
    mode: vec4u,            // x: wrap, y: filter, z: mip levels
}

const LIGHT_DIRECTIONAL: u32 = 0u;
const LIGHT_POINT: u32 = 1u;
const LIGHT_SPOT: u32 = 2u;
const LIGHT_AREA: u32 = 3u;

// Lights live in a uniform array of MAX_LIGHTS (layouts.LIGHTS_BYTES: 32 KiB): a pass reads
// every light's fields for every pixel, and on lavapipe uniform loads cost far less than the
// same loads from a storage buffer.
const MAX_LIGHTS: u32 = 256u;

struct Light {
    color: vec4f,           // rgb: colour * intensity (linear)
    position: vec4f,        // point / spot
    direction: vec4f,       // unit direction the light travels (directional / spot)
    params: vec4f,          // spot: x: cos(inner cone), y: cos(outer cone), z: exponent;
                            // point / spot: w: 1 for 1/d^2 falloff;
                            // area: x, y: half extents (rect) or radius (disc, x),
                            //       z: 0 rect / 1 disc, w: samples per side
    axis: vec4f,            // area: xyz: unit tangent (the rect's width axis), w: area
    shadow: vec4u,          // x: first ShadowView, y: views (0 none, 1, or 6 for a point
                            // light's cube), z: PCF kernel width in texels
    shadow_bias: vec4f,     // x: normal offset, y: offset towards the light (both in texels)
    kind: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// The camera's view rays (second half of the frame buffer, FRAME_RAYS_OFFSET): the ray
// through NDC point (x, y) starts at origin + x origin_dx + y origin_dy (the camera centre
// of a perspective camera, a near-plane point of a parallel one) and runs along
// dir + x dir_dx + y dir_dy (not unit). Packed by the host (packing.view_rays).
struct ViewRays {
    origin: vec4f,
    origin_dx: vec4f,
    origin_dy: vec4f,
    dir: vec4f,
    dir_dx: vec4f,
    dir_dy: vec4f,
}

// One shadow map: the light's camera and where its texels live in shadow_maps.
struct ShadowView {
    view_proj: mat4x4f,     // world -> the light's clip space
    texel: vec4f,           // x: world size of a texel (orthographic) or per unit of clip w
                            // (perspective); y: 1 perspective, 0 orthographic; z, w: near, far
    map: vec4u,             // x: first texel in shadow_maps, y: resolution (square)
}

// Bounds of CLUSTER consecutive triangles in model space (wgraster/clusters.py).
struct Cluster {
    sphere: vec4f,          // xyz: centre, w: radius of a sphere holding every vertex
    cone: vec4f,            // xyz: unit axis, w: cosine of the half-angle of a cone holding
                            // every triangle's normal; NO_CONE: no such cone (the sphere
                            // holds); NO_BOUNDS: neither (two nodes, or a tessellated one)
}

const NO_CONE: f32 = -2.0;
const NO_BOUNDS: f32 = -3.0;

const CLUSTER: u32 = 64u;            // triangles per cluster (setup's workgroup size)

// A snapped triangle that is too large for the one-thread path; raster_tile reads it.
struct RasterTri {
    v0: vec2i,              // vertices in 1/256 pixel units, y down, wound so area > 0
    v1: vec2i,
    v2: vec2i,
    id: u32,                // global triangle index
    wide: u32,              // 1: too wide for exact 32-bit edge functions (NARROW_EXTENT)
    z: vec4f,               // xyz: NDC depth at v0, v1, v2; w: 1 / area
    bbox: vec4i,            // inclusive pixel bbox: xmin, ymin, xmax, ymax
}

// status[] words written by setup / bin_scan and read back by the host.
const STATUS_FLAGS: u32 = 0u;        // bits: records, tile lists, clip list overflowed
const STATUS_RECORDS: u32 = 1u;      // records allocated in this chunk (reset per chunk)
const STATUS_RECORDS_MAX: u32 = 2u;  // most records any chunk needed
const STATUS_LIST_MAX: u32 = 3u;     // most tile-list entries any chunk needed
const STATUS_TILES: u32 = 4u;        // non-empty tiles in this chunk (raster_tile workgroups)
const STATUS_NONFINITE: u32 = 5u;    // triangles skipped for NaN / inf clip coordinates
const STATUS_CLIP: u32 = 6u;         // triangles on the clip list in this chunk (reset per chunk)
const STATUS_CLIP_MAX: u32 = 7u;     // most clip-list entries any chunk needed
const STATUS_LAYERS_MAX: u32 = 8u;   // most layered fragments in front of the opaque surface
                                     // at any pixel (composite's first round)
const STATUS_WORDS: u32 = 9u;
const FAIL_RECORDS: u32 = 1u;
const FAIL_LIST: u32 = 2u;
const FAIL_CLIP: u32 = 4u;

const LAYER_SLOTS: u32 = 8u;         // layered fragments per pixel and round (raster_layers)
const MAX_SAMPLES: u32 = 16u;       // samples per pixel at most (wgraster/samples.py)
const TILE: u32 = 16u;               // tile edge in pixels (raster_tile: one thread per column)
