// Fixed-point rules shared by the passes that snap or rasterize triangles (setup, clip,
// bin_count, bin_scatter, raster_tile) and mirrored by tests/reference.py: vertices snapped
// to 1/256 pixel, pixel centres at (x + 0.5, y + 0.5), integer edge functions in 64 bits
// (edge) or, for narrow triangles whose values fit, in 32 bits (edge32), top-left fill rule;
// and the depth keys of the visibility buffer and shadow maps (which the shadow lookups of
// shade and light_vertices compare against).

const SUBPIXEL: f32 = 256.0;

// Screen position in 1/256 pixel units (y down) of an NDC point.
fn snap(ndc: vec2f, size: vec2u) -> vec2i {
    let sx = (ndc.x * 0.5 + 0.5) * f32(size.x);
    let sy = (0.5 - ndc.y * 0.5) * f32(size.y);
    return vec2i(floor(vec2f(sx, sy) * SUBPIXEL + 0.5));
}

// Edge function of a -> b at p: > 0 on the interior side of a clockwise (y-down) triangle.
fn edge(a: vec2i, b: vec2i, p: vec2i) -> i64 {
    return i64(b.x - a.x) * i64(p.y - a.y) - i64(b.y - a.y) * i64(p.x - a.x);
}

// The same edge function in 32 bits: exact when |b - a| and |p - a| are below 2^15 in
// every coordinate (a triangle within NARROW_EXTENT, p at most 16 rows off its bbox).
fn edge32(a: vec2i, b: vec2i, p: vec2i) -> i32 {
    return (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
}

// Largest vertex extent, in 1/256 px, of a triangle whose edge functions use edge32: up to
// 16 pixel rows beyond the bbox (raster_tile evaluates a tile's whole column) still stay
// below 2^15.
const NARROW_EXTENT: i32 = 32767 - 16 * 256;

// 0 for a top or left edge, 1 otherwise: a pixel centre is inside when edge - bias >= 0.
fn edge_bias(a: vec2i, b: vec2i) -> i64 {
    let dx = b.x - a.x;
    let dy = b.y - a.y;
    if (dy < 0 || (dy == 0 && dx > 0)) {
        return 0li;
    }
    return 1li;
}

// Centre of pixel (x, y) in 1/256 pixel units.
fn pixel_centre(x: i32, y: i32) -> vec2i {
    return vec2i(x * 256 + 128, y * 256 + 128);
}

// NDC depth at a pixel from its unbiased edge values e1 = edge(v2, v0), e2 = edge(v0, v1).
// Exact for triangles of constant depth.
fn depth_at(e1: f32, e2: f32, z: vec4f) -> f32 {
    let d = z.x + (e1 * (z.y - z.x) + e2 * (z.z - z.x)) * z.w;
    return max(d, 0.0);
}

// Inverted depth bits for the visibility key: larger = nearer. 0 is reserved for background.
fn depth_key(z: f32) -> u32 {
    return ~select(bitcast<u32>(z), 0u, z <= 0.0);
}
