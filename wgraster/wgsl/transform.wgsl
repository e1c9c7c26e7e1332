// transform: model -> world for every vertex of the scene. Nothing here depends on a view:
// setup computes clip coordinates from world_pos (to_clip, planes.wgsl) and shade meets
// view rays with the triangles' planes, so
// the renderer runs this pass only when the geometry or a node's transform changed (or
// tessellate rewrote the displaced vertices), not for frames that move only the camera, and
// shadow views need no pass of their own.
// Reads: frame (the vertex count), positions, normals (model space), vert_instance,
//        instances.
// Writes: world_pos (xyz, w = 1) and world_normal (unit xyz or 0, w = 0).
// SINGLE_INSTANCE: the scene has one mesh node.
#import types
#import dispatch
#import scaled

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> positions: array<vec4f>;
@group(0) @binding(2) var<storage, read> normals: array<vec4f>;
@group(0) @binding(3) var<storage, read> vert_instance: array<u32>;
@group(0) @binding(4) var<storage, read> instances: array<Instance>;
@group(0) @binding(5) var<storage, read_write> world_pos: array<vec4f>;
@group(0) @binding(6) var<storage, read_write> world_normal: array<vec4f>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(num_workgroups) nwg: vec3u) {
    let v = linear_index(gid, nwg);
    if (v >= frame.num_vertices) {
        return;
    }
#ifdef SINGLE_INSTANCE
    let inst = 0u;      // one mesh node: the matrix loads have one index for every lane
#else
    let inst = vert_instance[v];
#endif
    let mv = v - instances[inst].vertex_delta;     // the vertex in the node's mesh
    let w = instances[inst].model * vec4f(positions[mv].xyz, 1.0);
    // prescaled (scaled.wgsl): the normal matrix of a node scaled by s scales normals by 1 / s
    let m = (instances[inst].normal_matrix * vec4f(normals[mv].xyz, 0.0)).xyz;
    let n = m * prescale(m);
    let len = length(n);
    world_pos[v] = vec4f(w.xyz, 1.0);
    world_normal[v] = vec4f(select(vec3f(0.0), n / len, len > 0.0), 0.0);
}
