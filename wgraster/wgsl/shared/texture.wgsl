// Texture sampling in compute (no implicit derivatives here): texels are linear RGBA float32
// in one buffer, each texture a chain of mip levels (level 0 first, each half the size,
// box-filtered on the host). uv (0, 0) is the image's bottom-left corner (OpenGL and
// trimesh), so texel row = (1 - v) * height. Needs `textures` and `texels` declared by the
// including pass.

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

// First texel of a mip level.
fn level_offset(t: TextureInfo, level: u32) -> u32 {
    var off = t.offset;
    for (var k = 0u; k < level; k++) {
        let s = level_size(t, k);
        off += u32(s.x * s.y);
    }
    return off;
}

fn fetch(t: TextureInfo, level: u32, off: u32, xy: vec2i) -> vec4f {
    let s = level_size(t, level);
    let x = wrap_coord(xy.x, s.x, t.mode.x);
    let y = wrap_coord(xy.y, s.y, t.mode.x);
    return texels[off + u32(y * s.x + x)];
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
