// cull_clusters: one thread per cluster of CLUSTER consecutive triangles that overlaps the
// chunk. A cluster whose triangles all face away from the camera (its normal cone and
// bounding sphere, wgraster/clusters.py, say so with a margin) is dropped; the others are
// listed for setup, whose workgroup is one cluster, and setup's grid grows to cover them.
// (A CPU backend runs setup's code for every lane whether or not the triangle is culled
// there, so back faces cost as much as front ones unless they are never launched.)
// Culled only for instances with a similarity transform that are not mirrored, drawn with
// back-face culling (Instance.cone_scale > 0); DEPTH_ONLY (shadow maps draw both sides) and
// NO_CLUSTER_CULLING (Renderer(cluster_culling=False)) keep every cluster.
// Reads: frame, chunk, clusters, faces, vert_instance, instances.
// Writes: cluster_list (1 + cluster index; cleared to 0 beforehand), dispatch (setup's grid
//         at 0..2, the list's length at 3).
#import types
#import dispatch
#import grids

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<uniform> chunk: Chunk;
@group(0) @binding(2) var<storage, read> clusters: array<Cluster>;
@group(0) @binding(3) var<storage, read> faces: array<u32>;
@group(0) @binding(4) var<storage, read> vert_instance: array<u32>;
@group(0) @binding(5) var<storage, read> instances: array<Instance>;
@group(0) @binding(6) var<storage, read_write> cluster_list: array<u32>;
@group(0) @binding(7) var<storage, read_write> dispatch: array<atomic<u32>>;

// Smallest angle, as a cosine margin, between the view rays and any triangle plane of a
// culled cluster: near edge-on triangles are left to setup, whose snapped winding decides.
const CONE_MARGIN: f32 = 0.02;

// Every triangle of cluster c faces away from the camera.
fn back_facing(c: Cluster, inst: u32) -> bool {
    let scale = instances[inst].cone_scale;
    if (c.cone.w < -1.0 || scale <= 0.0) {
        return false;
    }
    let model = instances[inst].model;
    let centre = (model * vec4f(c.sphere.xyz, 1.0)).xyz;
    let radius = c.sphere.w * scale;
    let axis = normalize((model * vec4f(c.cone.xyz, 0.0)).xyz);
    // direction from the eye to the cluster: through its centre (perspective) or the view
    // direction (orthographic), and the sphere's angular radius seen along it
    var dir = frame.forward.xyz;
    var spread = 0.0;
    if (frame.eye.w > 0.5) {
        let v = centre - frame.eye.xyz;
        let dist = length(v);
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
#ifdef DEPTH_ONLY
    let keep = true;
#else
#ifdef NO_CLUSTER_CULLING
    let keep = true;
#else
    let keep = !back_facing(clusters[c], vert_instance[faces[3u * c * CLUSTER]]);
#endif
#endif
    if (keep) {
        let k = atomicAdd(&dispatch[3], 1u);
        cluster_list[k] = c + 1u;
        grow_grid(0u, k + 1u);
    }
}
