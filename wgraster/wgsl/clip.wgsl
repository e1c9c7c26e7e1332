// clip: one thread per triangle on setup's clip list, the triangles crossing the near plane
// or the guard band (setup sizes this grid): Sutherland-Hodgman against those planes in
// homogeneous space, then the resulting fan of triangles is emitted like setup's (same id
// for every piece).
// Reads: frame, faces, vert_instance, instances, materials, clip_list (each triangle with
//        the clip coordinates setup computed), status.
// Writes: vis (small pieces), records, status, dispatch (bin_count grid).
#import types
#import dispatch
#import fixed
#import vis
#import planes
#import grids
#import emit

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> faces: array<u32>;
@group(0) @binding(2) var<storage, read> vert_instance: array<u32>;
@group(0) @binding(3) var<storage, read> instances: array<Instance>;
@group(0) @binding(4) var<storage, read> materials: array<Material>;
@group(0) @binding(5) var<storage, read_write> records: array<RasterTri>;
@group(0) @binding(6) var<storage, read_write> status: array<atomic<u32>>;
@group(0) @binding(7) var<storage, read> clip_list: array<ClipEntry>;
@group(0) @binding(8) var<storage, read_write> dispatch: array<atomic<u32>>;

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

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(num_workgroups) nwg: vec3u) {
    let i = linear_index(gid, nwg);
    if (i >= min(atomicLoad(&status[STATUS_CLIP]), frame.clip_capacity)) {
        return;
    }
    let entry = clip_list[i];
    let t = entry.triangle;
    let tri = triangle_input(t);
    poly[0] = entry.c0;
    poly[1] = entry.c1;
    poly[2] = entry.c2;
    var n = 3u;
    for (var k = 0u; k < NUM_CLIP_PLANES && n >= 3u; k++) {
        n = clip_poly(n, k);
    }
    for (var j = 2u; j < n; j++) {
        emit(poly[0], poly[j - 1u], poly[j], t, tri.cull_back, tri.mirrored);
    }
}
