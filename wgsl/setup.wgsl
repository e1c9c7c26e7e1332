// setup: one thread per triangle of the chunk.
//   frustum reject -> clip against the near plane and the guard band (homogeneous space)
//   -> snap to 1/256 px -> cull back faces / zero area / no pixel centre -> route by size:
//   small triangles are rasterized right here into the visibility buffer (one per thread);
//   larger ones get a RasterTri record and are counted into the tiles they touch.
// Reads: frame, chunk, faces, vert_instance, instances, materials, clip.
// Writes: vis (small triangles), records, tile_count, status.
#import types
#import dispatch
#import fixed
#import vis
#import tiles

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<uniform> chunk: Chunk;
@group(0) @binding(2) var<storage, read> faces: array<u32>;
@group(0) @binding(3) var<storage, read> vert_instance: array<u32>;
@group(0) @binding(4) var<storage, read> instances: array<Instance>;
@group(0) @binding(5) var<storage, read> materials: array<Material>;
@group(0) @binding(6) var<storage, read> clip: array<vec4f>;
@group(0) @binding(7) var<storage, read_write> records: array<RasterTri>;
@group(0) @binding(8) var<storage, read_write> tile_count: array<atomic<u32>>;
@group(0) @binding(9) var<storage, read_write> status: array<atomic<u32>>;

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

fn needs_clip(v: vec4f) -> bool {
    for (var k = 0u; k < NUM_CLIP_PLANES; k++) {
        if (plane_dist(v, k) < 0.0) {
            return true;
        }
    }
    return false;
}

var<private> poly: array<vec4f, MAX_POLY>;
var<private> poly_tmp: array<vec4f, MAX_POLY>;

// Sutherland-Hodgman against plane k. A crossing point is always computed from the inside
// vertex towards the outside one, so two triangles sharing an edge get identical points.
fn clip_poly(n: u32, k: u32) -> u32 {
    var m = 0u;
    for (var i = 0u; i < n; i++) {
        let a = poly[i];
        let b = poly[(i + 1u) % n];
        let da = plane_dist(a, k);
        let db = plane_dist(b, k);
        if (da >= 0.0) {
            poly_tmp[m] = a;
            m++;
        }
        if ((da >= 0.0) != (db >= 0.0)) {
            if (da >= 0.0) {
                poly_tmp[m] = a + (da / (da - db)) * (b - a);
            } else {
                poly_tmp[m] = b + (db / (db - da)) * (a - b);
            }
            m++;
        }
    }
    for (var i = 0u; i < m; i++) {
        poly[i] = poly_tmp[i];
    }
    return m;
}

// One thread walks the pixel bbox of a small (narrow) triangle with 32-bit edge functions.
fn rasterize_small(v0: vec2i, v1: vec2i, v2: vec2i, z: vec4f, bb: vec4i, id: u32) {
    let b0 = i32(edge_bias(v1, v2));
    let b1 = i32(edge_bias(v2, v0));
    let b2 = i32(edge_bias(v0, v1));
    let ikey = ~id;
    let width = i32(frame.size.x);
    for (var y = bb.y; y <= bb.w; y++) {
        for (var x = bb.x; x <= bb.z; x++) {
            let p = pixel_centre(x, y);
            let e0 = edge32(v1, v2, p);
            let e1 = edge32(v2, v0, p);
            let e2 = edge32(v0, v1, p);
            if (e0 >= b0 && e1 >= b1 && e2 >= b2) {
                let d = depth_at(f32(e1), f32(e2), z);
                if (d <= 1.0) {
                    vis_write(u32(y * width + x), depth_key(d), ikey);
                }
            }
        }
    }
}

fn bin_large(t: RasterTri) {
    let r = atomicAdd(&status[STATUS_RECORDS], 1u);
    atomicMax(&status[STATUS_RECORDS_MAX], r + 1u);
    if (r >= frame.record_capacity) {
        atomicOr(&status[STATUS_FLAGS], FAIL_RECORDS);
        return;
    }
    records[r] = t;
    let tb = tile_range(t.bbox);
    for (var ty = tb.y; ty <= tb.w; ty++) {
        for (var tx = tb.x; tx <= tb.z; tx++) {
            if (tile_overlaps(t, tx, ty)) {
                atomicAdd(&tile_count[u32(ty) * frame.tiles.x + u32(tx)], 1u);
            }
        }
    }
}

// Snap, cull, bound and route one (possibly clipped) triangle.
fn emit(c0: vec4f, c1: vec4f, c2: vec4f, id: u32, cull_back: bool, mirrored: bool) {
    var v0 = snap(c0.xy / c0.w, frame.size);
    var v1 = snap(c1.xy / c1.w, frame.size);
    var v2 = snap(c2.xy / c2.w, frame.size);
    var z = vec3f(c0.z / c0.w, c1.z / c1.w, c2.z / c2.w);
    var area = edge(v0, v1, v2);
    if (area == 0li) {
        return;
    }
    // area < 0 is counter-clockwise in NDC: a front face (the other way round when the
    // instance's transform mirrors it).
    if ((area > 0li) != mirrored && cull_back) {
        return;
    }
    if (area < 0li) {
        let tv = v1;
        v1 = v2;
        v2 = tv;
        z = z.xzy;
        area = -area;
    }
    let lo = min(min(v0, v1), v2);
    let hi = max(max(v0, v1), v2);
    // Pixel centres inside [lo, hi]: x*256 + 128 in range.
    let pmin = max((lo + vec2i(127)) >> vec2u(8u), vec2i(0));
    let pmax = min((hi - vec2i(128)) >> vec2u(8u), vec2i(frame.size) - vec2i(1));
    if (pmin.x > pmax.x || pmin.y > pmax.y) {
        return;
    }
    let bb = vec4i(pmin, pmax);
    let zz = vec4f(z, 1.0 / f32(area));
    let ext = pmax - pmin;
    // The pixel bbox is clipped to the screen, so also require narrow vertices: edge32 must
    // be exact (a huge triangle poking into a corner has a small clipped bbox).
    let span = hi - lo;
    if (ext.x < frame.small_dim && ext.y < frame.small_dim && max(span.x, span.y) <= NARROW_EXTENT) {
        rasterize_small(v0, v1, v2, zz, bb, id);
    } else {
        bin_large(RasterTri(v0, v1, v2, id, 0u, zz, bb));
    }
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(num_workgroups) nwg: vec3u) {
    let i = linear_index(gid, nwg);
    if (i >= chunk.count) {
        return;
    }
    let t = chunk.start + i;
    let f = vec3u(faces[3u * t], faces[3u * t + 1u], faces[3u * t + 2u]);
    let inst = vert_instance[f.x];
    let mirrored = instances[inst].mirrored != 0u;
#ifdef DEPTH_ONLY
    // Shadow maps draw both sides: the surface nearest the light, front or back, occludes.
    let cull_back = false;
#else
    let cull_back = materials[instances[inst].material].cull_back != 0u;
#endif
    let c0 = clip[f.x];
    let c1 = clip[f.y];
    let c2 = clip[f.z];
    if (!(finite(c0) && finite(c1) && finite(c2))) {
        atomicAdd(&status[STATUS_NONFINITE], 1u);
        return;
    }
    if ((frustum_bits(c0) & frustum_bits(c1) & frustum_bits(c2)) != 0u) {
        return;
    }
    if (!(needs_clip(c0) || needs_clip(c1) || needs_clip(c2))) {
        emit(c0, c1, c2, t, cull_back, mirrored);
        return;
    }
    poly[0] = c0;
    poly[1] = c1;
    poly[2] = c2;
    var n = 3u;
    for (var k = 0u; k < NUM_CLIP_PLANES && n >= 3u; k++) {
        n = clip_poly(n, k);
    }
    for (var j = 2u; j < n; j++) {
        emit(poly[0], poly[j - 1u], poly[j], t, cull_back, mirrored);
    }
}
