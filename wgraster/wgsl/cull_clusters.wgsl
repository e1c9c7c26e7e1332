// cull_clusters: one thread per cluster of CLUSTER consecutive triangles that overlaps the
// chunk. A cluster whose bounding sphere lies outside the view volume, or whose triangles
// all face away from the camera (its normal cone and bounding sphere, wgraster/clusters.py,
// say so with a margin) is dropped; the others are listed for setup, whose workgroup is one
// cluster, and setup's grid grows to cover them.
// (A CPU backend runs setup's code for every lane whether or not the triangle is culled
// there, so back faces cost as much as front ones unless they are never launched.)
// Back faces are culled only for instances with a similarity transform that are not
// mirrored, drawn with back-face culling (Instance.cone_scale > 0), and not for DEPTH_ONLY
// (shadow maps draw both sides); NO_CLUSTER_CULLING (Renderer(cluster_culling=False)) keeps
// every cluster.
// Reads: frame, chunk, clusters, faces, vert_instance, instances, view_planes (the view
//        volume's six world-space planes, computed on the host, and whether the camera's
//        matrices see triangles the way back_facing assumes: packing.cone_culling_applies).
// Writes: cluster_list (1 + cluster index; cleared to 0 beforehand), dispatch (the
//         cluster_grid buffer, named for grow_grid: setup's grid at 0..2, the list's length
//         at 3).
#import types
#import dispatch
#import grids
#import planes
#import scaled

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<uniform> chunk: Chunk;
@group(0) @binding(2) var<storage, read> clusters: array<Cluster>;
@group(0) @binding(3) var<storage, read> faces: array<u32>;
@group(0) @binding(4) var<storage, read> vert_instance: array<u32>;
@group(0) @binding(5) var<storage, read> instances: array<Instance>;
@group(0) @binding(6) var<storage, read_write> cluster_list: array<u32>;
@group(0) @binding(7) var<storage, read_write> dispatch: array<atomic<u32>>;
@group(0) @binding(8) var<storage, read> view_planes: array<vec4f, 7>;   // 6 planes, flags

const CLUSTER_GRID: u32 = 0u;   // setup's grid (x, y, z) and the list's length in cluster_grid

// Smallest angle, as a cosine margin, between the view rays and any triangle plane of a
// culled cluster: near edge-on triangles are left to setup, whose snapped winding decides.
const CONE_MARGIN: f32 = 0.02;

// The sphere (world space) lies wholly outside one plane of the view volume, so every
// vertex does and setup's frustum test would reject every triangle.
fn outside_view(centre: vec3f, radius: f32) -> bool {
    var out = false;
    for (var k = 0u; k < 6u; k++) {
        out = out | outside_plane(view_planes[k], centre, radius);
    }
    return out;
}

// The sphere lies wholly on the negative side of clip-space plane p (p . (x, 1) >= 0 inside).
fn outside_plane(p: vec4f, centre: vec3f, radius: f32) -> bool {
    let d = dot(p.xyz, centre) + p.w;
    let reach = radius * length(p.xyz) * 1.0001 + 1e-6 * (length(p.xyz) * (vector_length(centre) + radius) + abs(p.w));
    return d < -reach;
}

// Every triangle of cluster c faces away from the camera (back-face culled instances whose
// transform maps cones to cones only: Instance.cone_scale > 0).
fn back_facing(c: Cluster, centre: vec3f, radius: f32, model: mat4x4f) -> bool {
    if (c.cone.w < NO_CONE + 0.5) {
        return false;
    }
    let axis = unit_vector((model * vec4f(c.cone.xyz, 0.0)).xyz);
    // direction from the eye to the cluster: through its centre (perspective) or the view
    // direction (orthographic), and the sphere's angular radius seen along it
    var dir = frame.forward.xyz;
    var spread = 0.0;
    if (frame.eye.w > 0.5) {
        let v = centre - frame.eye.xyz;
        let dist = vector_length(v);
        if (dist <= radius) {
            return false;
        }
        dir = v / dist;
        spread = radius / dist;
    }
    // n . (p - eye) > 0 for every normal n within the cone and point p within the sphere
    // when cos(angle(axis, dir) + cone half-angle) exceeds the sphere's spread
    let cos_t = dot(axis, dir);
    let sin_t = sqrt(max(1.0 - cos_t * cos_t, 0.0));
    let sin_a = sqrt(max(1.0 - c.cone.w * c.cone.w, 0.0));
    return cos_t * c.cone.w - sin_t * sin_a > spread + CONE_MARGIN;
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(num_workgroups) nwg: vec3u) {
    let c = chunk.start / CLUSTER + linear_index(gid, nwg);
    if (chunk.count == 0u || c > (chunk.start + chunk.count - 1u) / CLUSTER) {
        return;
    }
#ifdef NO_CLUSTER_CULLING
    let keep = true;
#else
    let cl = clusters[c];
    let inst = vert_instance[faces[3u * c * CLUSTER]];
    let model = instances[inst].model;
    let scale = instances[inst].cone_scale;
    let centre = (model * vec4f(cl.sphere.xyz, 1.0)).xyz;
    // the sphere's radius in world space: times the uniform scale, or a bound on the largest
    // stretch of a general affine map (its Frobenius norm)
    // (lengths of prescaled vectors, scaled.wgsl: the squares leave float32 range for scales
    // far from 1 that float32 holds, and a radius of 0 would cull visible clusters)
    let frobenius = vector_length(vec3f(vector_length(model[0].xyz), vector_length(model[1].xyz),
                                        vector_length(model[2].xyz)));
    let radius = cl.sphere.w * select(frobenius, scale, scale > 0.0);
    // only finite bounds decide: setup must still see, and report, non-finite vertices
    var keep = cl.cone.w < NO_BOUNDS + 0.5 || !finite(vec4f(centre, radius)) || radius > 1e30 ||
               !outside_view(centre, radius);
#ifndef DEPTH_ONLY
    keep = keep && !(scale > 0.0 && view_planes[6].x > 0.5 && back_facing(cl, centre, radius, model));
#endif
#endif
    if (keep) {
        let k = atomicAdd(&dispatch[CLUSTER_GRID + 3u], 1u);
        cluster_list[k] = c + 1u;
        grow_for_entry(CLUSTER_GRID, k, 1u);    // setup: a workgroup per cluster
    }
}
