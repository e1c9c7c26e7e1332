// Clip space: the coordinates themselves (setup) and the homogeneous tests shared by setup
// and clip. Needs `frame`.

// Clip coordinates of world-space point w in the frame's view (the camera's or a shadow
// view's). Only setup computes them, from the world positions that transform wrote, and it
// hands the clip pass those of the triangles it puts on the clip list (ClipEntry), so a
// vertex has the same bits in both (shared edges cannot crack); no per-view vertex pass or
// clip buffer is needed.
fn to_clip(w: vec3f) -> vec4f {
    return frame.view_proj * vec4f(w, 1.0);
}

const MAX_POLY: u32 = 9u;   // a triangle clipped by 5 planes has at most 8 vertices
const NUM_CLIP_PLANES: u32 = 5u;

// Signed distance to clip plane k (>= 0 inside): near, then the four guard-band planes.
fn plane_dist(v: vec4f, k: u32) -> f32 {
    switch k {
        case 0u: { return v.z; }
        case 1u: { return frame.guard.x * v.w - v.x; }
        case 2u: { return frame.guard.x * v.w + v.x; }
        case 3u: { return frame.guard.y * v.w - v.y; }
        default: { return frame.guard.y * v.w + v.y; }
    }
}

// Outcode against the view volume (6 bits) and whether clipping is needed.
fn frustum_bits(v: vec4f) -> u32 {
    var b = 0u;
    b |= select(0u, 1u, v.x > v.w);
    b |= select(0u, 2u, v.x < -v.w);
    b |= select(0u, 4u, v.y > v.w);
    b |= select(0u, 8u, v.y < -v.w);
    b |= select(0u, 16u, v.z < 0.0);
    b |= select(0u, 32u, v.z > v.w);
    return b;
}

fn finite(v: vec4f) -> bool {
    let e = bitcast<vec4u>(v) & vec4u(0x7f800000u);
    return all(e != vec4u(0x7f800000u));
}

// Whether v is outside any clip plane (plane_dist < 0 for some k), written out flat.
fn needs_clip(v: vec4f) -> bool {
    let g = frame.guard.xy * v.w;
    return v.z < 0.0 || any(abs(v.xy) > g);
}

