// Texture sampling in compute (no implicit derivatives here). All textures share one buffer
// of u32 words (the passes declare it array<vec4f>; words are read back by bitcast): first
// LUT_SRGB8, the float32 linear value of each sRGB byte as the host computes it, then each
// texture, on a 16-byte boundary, a chain of mip levels (level 0 first, each half the size,
// box-filtered on the host in linear space) whose texels are stored as its texel_format says.
// Texels are decoded to linear before they are filtered, 8-bit ones to exactly the host's
// float32 values (sRGB through the table, linear bytes as k / 255, which lavapipe divides
// exactly; WGSL allows 2.5 ULP). uv (0, 0) is the image's bottom-left corner (OpenGL and
// trimesh), so texel row = (1 - v) * height. Needs `textures` and `texels` declared by the
// including pass.

const TEXELS_RGBA32F: u32 = 0u;     // four float32 words, linear
const TEXELS_RGBA16F: u32 = 1u;     // two words of pack2x16float, linear
const TEXELS_UNORM8: u32 = 2u;      // one word of four bytes (r lowest), each k / 255
const TEXELS_SRGB8: u32 = 3u;       // one word; r, g, b bytes sRGB-encoded, alpha k / 255
const LUT_SRGB8: u32 = 0u;          // word of the sRGB table's entry 0

// The formats this pipeline decodes, bit f for texel_format f: the host may set it to the
// frame's formats (TEXEL_FORMATS=mask), leaving the others' code out; lavapipe would run the
// code of every format for every texel, masked, since neighbouring pixels may sample textures
// of different formats. All of them by default.
#ifdef TEXEL_FORMATS
override TEXEL_FORMATS: u32;
#else
const TEXEL_FORMATS: u32 = 15u;
#endif

const WRAP_REPEAT: u32 = 0u;
const WRAP_CLAMP: u32 = 1u;
const WRAP_MIRROR: u32 = 2u;
const FILTER_NEAREST: u32 = 0u;
const FILTER_BILINEAR: u32 = 1u;
const FILTER_TRILINEAR: u32 = 2u;

fn wrap_coord(i: i32, n: i32, mode: u32) -> i32 {
    if (mode == WRAP_CLAMP) {
        return clamp(i, 0, n - 1);
    }
    if (mode == WRAP_MIRROR) {
        let m = ((i % (2 * n)) + 2 * n) % (2 * n);
        return select(m, 2 * n - 1 - m, m >= n);
    }
    return ((i % n) + n) % n;
}

fn level_size(t: TextureInfo, level: u32) -> vec2i {
    return max(vec2i(i32(t.size.x >> level), i32(t.size.y >> level)), vec2i(1));
}

// Whether t's texels are stored as `format`: a constant where the pipeline decodes `format`
// only, or not at all.
fn stored_as(t: TextureInfo, format: u32) -> bool {
    return (TEXEL_FORMATS & (1u << format)) != 0u && (TEXEL_FORMATS == (1u << format) || t.texel_format == format);
}

fn texel_words(t: TextureInfo) -> u32 {
    return select(select(1u, 2u, stored_as(t, TEXELS_RGBA16F)), 4u, stored_as(t, TEXELS_RGBA32F));
}

// First word of a mip level.
fn level_offset(t: TextureInfo, level: u32) -> u32 {
    var off = t.offset;
    for (var k = 0u; k < level; k++) {
        let s = level_size(t, k);
        off += u32(s.x * s.y) * texel_words(t);
    }
    return off;
}

fn word(w: u32) -> u32 {
    return bitcast<u32>(texels[w >> 2u][w & 3u]);
}

fn srgb8(k: u32) -> f32 {
    return bitcast<f32>(word(LUT_SRGB8 + k));
}

// Linear RGBA of the texel stored at word w.
fn decode_texel(t: TextureInfo, w: u32) -> vec4f {
    var c = vec4f(0.0);
    if (stored_as(t, TEXELS_RGBA32F)) {
        c = texels[w >> 2u];
    }
    if (stored_as(t, TEXELS_RGBA16F)) {
        let v = bitcast<vec4u>(texels[w >> 2u]);
        let pair = select(v.xy, v.zw, (w & 2u) != 0u);
        c = vec4f(unpack2x16float(pair.x), unpack2x16float(pair.y));
    }
    if (stored_as(t, TEXELS_UNORM8) || stored_as(t, TEXELS_SRGB8)) {
        let b = word(w);
        c = vec4f((vec4u(b) >> vec4u(0u, 8u, 16u, 24u)) & vec4u(0xffu)) / 255.0;
        if (stored_as(t, TEXELS_SRGB8)) {
            c = vec4f(srgb8(b & 0xffu), srgb8((b >> 8u) & 0xffu), srgb8((b >> 16u) & 0xffu), c.a);
        }
    }
    return c;
}

fn fetch(t: TextureInfo, level: u32, off: u32, xy: vec2i) -> vec4f {
    let s = level_size(t, level);
    let x = wrap_coord(xy.x, s.x, t.mode.x);
    let y = wrap_coord(xy.y, s.y, t.mode.x);
    return decode_texel(t, off + u32(y * s.x + x) * texel_words(t));
}

// Texel-space position of uv in a level (texel centres at integer + 0.5).
fn texel_pos(t: TextureInfo, level: u32, uv: vec2f) -> vec2f {
    let s = vec2f(level_size(t, level));
    return vec2f(uv.x, 1.0 - uv.y) * s;
}

fn sample_nearest(t: TextureInfo, level: u32, uv: vec2f) -> vec4f {
    return fetch(t, level, level_offset(t, level), vec2i(floor(texel_pos(t, level, uv))));
}

fn sample_bilinear(t: TextureInfo, level: u32, uv: vec2f) -> vec4f {
    let off = level_offset(t, level);
    let p = texel_pos(t, level, uv) - 0.5;
    let i = vec2i(floor(p));
    let f = p - floor(p);
    let a = mix(fetch(t, level, off, i), fetch(t, level, off, i + vec2i(1, 0)), f.x);
    let b = mix(fetch(t, level, off, i + vec2i(0, 1)), fetch(t, level, off, i + vec2i(1, 1)), f.x);
    return mix(a, b, f.y);
}

// Mip level (fractional) for a pixel whose uv changes by duvdx, duvdy per pixel step.
fn mip_lod(t: TextureInfo, duvdx: vec2f, duvdy: vec2f) -> f32 {
    let s = vec2f(t.size);
    let rho = max(length(duvdx * s), length(duvdy * s));
    return clamp(log2(max(rho, 1e-8)), 0.0, f32(t.mode.z - 1u));
}

// Filtered sample of texture `index` at uv with screen-space derivatives duvdx, duvdy.
fn sample_texture(index: i32, uv: vec2f, duvdx: vec2f, duvdy: vec2f) -> vec4f {
    let t = textures[index];
    if (t.mode.y == FILTER_NEAREST) {
        return sample_nearest(t, 0u, uv);
    }
    if (t.mode.y == FILTER_BILINEAR) {
        return sample_bilinear(t, 0u, uv);
    }
    let lod = mip_lod(t, duvdx, duvdy);
    let l0 = min(u32(floor(lod)), t.mode.z - 1u);    // NaN-safe: level_offset loops l0 times
    let l1 = min(l0 + 1u, t.mode.z - 1u);
    return mix(sample_bilinear(t, l0, uv), sample_bilinear(t, l1, uv), lod - floor(lod));
}
