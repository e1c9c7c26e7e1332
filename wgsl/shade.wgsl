// shade: one thread per pixel; deferred material evaluation from the visibility buffer.
//   key -> triangle -> perspective-correct barycentrics (from the clip-space vertices, so
//   near-clipped triangles interpolate correctly) -> position and normal -> lights.
// Reads: frame, vis, faces, vert_instance, instances, materials, lights, world_pos,
//        world_normal, clip.
// Writes: out_color (sRGB rgba8), out_linear (linear rgba f32), out_depth (camera-space z,
//         +inf background), out_normal (world-space unit normal, 0 background),
//         out_ids (triangle id within its mesh, node index; -1 background).
#import types
#import color
#import lighting

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> vis: array<vec2u>;
@group(0) @binding(2) var<storage, read> faces: array<u32>;
@group(0) @binding(3) var<storage, read> vert_instance: array<u32>;
@group(0) @binding(4) var<storage, read> instances: array<Instance>;
@group(0) @binding(5) var<storage, read> materials: array<Material>;
@group(0) @binding(6) var<storage, read> lights: array<Light>;
@group(0) @binding(7) var<storage, read> world_pos: array<vec4f>;
@group(0) @binding(8) var<storage, read> world_normal: array<vec4f>;
@group(0) @binding(9) var<storage, read> clip: array<vec4f>;
@group(0) @binding(10) var<storage, read_write> out_color: array<u32>;
@group(0) @binding(11) var<storage, read_write> out_linear: array<vec4f>;
@group(0) @binding(12) var<storage, read_write> out_depth: array<f32>;
@group(0) @binding(13) var<storage, read_write> out_normal: array<f32>;
@group(0) @binding(14) var<storage, read_write> out_ids: array<vec2i>;

fn write_background(p: u32) {
    out_color[p] = frame.background;
    out_linear[p] = vec4f(srgb_to_linear(unpack4x8unorm(frame.background).rgb),
                          unpack4x8unorm(frame.background).a);
    out_depth[p] = bitcast<f32>(0x7f800000u);  // +inf
    out_normal[3u * p] = 0.0;
    out_normal[3u * p + 1u] = 0.0;
    out_normal[3u * p + 2u] = 0.0;
    out_ids[p] = vec2i(-1, -1);
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    if (gid.x >= frame.size.x || gid.y >= frame.size.y) {
        return;
    }
    let p = gid.y * frame.size.x + gid.x;
    let key = vis[p];
    if (key.y == 0u) {
        write_background(p);
        return;
    }
    let tri = ~key.x;
    let f = vec3u(faces[3u * tri], faces[3u * tri + 1u], faces[3u * tri + 2u]);
    let inst_index = vert_instance[f.x];
    let inst = instances[inst_index];
    let m = materials[inst.material];

    // Perspective-correct barycentrics of the pixel centre: the point sum(b_i V_i) of the
    // triangle's plane that projects onto the pixel (solved in homogeneous coordinates).
    let ndc = vec2f((f32(gid.x) + 0.5) / f32(frame.size.x) * 2.0 - 1.0,
                    1.0 - (f32(gid.y) + 0.5) / f32(frame.size.y) * 2.0);
    let c0 = clip[f.x];
    let c1 = clip[f.y];
    let c2 = clip[f.z];
    let ex = vec3f(c0.x - ndc.x * c0.w, c1.x - ndc.x * c1.w, c2.x - ndc.x * c2.w);
    let ey = vec3f(c0.y - ndc.y * c0.w, c1.y - ndc.y * c1.w, c2.y - ndc.y * c2.w);
    var b = cross(ex, ey);
    b = b / (b.x + b.y + b.z);

    let p0 = world_pos[f.x].xyz;
    let p1 = world_pos[f.y].xyz;
    let p2 = world_pos[f.z].xyz;
    let pos = b.x * p0 + b.y * p1 + b.z * p2;
    var face_n = normalize(cross(p1 - p0, p2 - p0));
    let n0 = world_normal[f.x].xyz;
    let n1 = world_normal[f.y].xyz;
    let n2 = world_normal[f.z].xyz;
    // A visible back face of a double-sided material is lit from its own side.
    let flip = m.double_sided != 0u && dot(face_n, view_dir(pos)) < 0.0;
    let sgn = select(1.0, -1.0, flip);
    face_n = face_n * sgn;

    var n: vec3f;
    var radiance: vec3f;
    if (m.shading == SHADING_FLAT) {
        n = face_n;
        radiance = illuminate(m, (p0 + p1 + p2) / 3.0, n);
    } else if (m.shading == SHADING_GOURAUD) {
        n = normalize(b.x * n0 + b.y * n1 + b.z * n2) * sgn;
        radiance = b.x * illuminate(m, p0, n0 * sgn) + b.y * illuminate(m, p1, n1 * sgn) +
                   b.z * illuminate(m, p2, n2 * sgn);
    } else {
        n = normalize(b.x * n0 + b.y * n1 + b.z * n2) * sgn;
        radiance = illuminate(m, pos, n);
    }

    out_color[p] = pack4x8unorm(vec4f(linear_to_srgb(radiance), 1.0));
    out_linear[p] = vec4f(radiance, 1.0);
    out_depth[p] = -(frame.view * vec4f(pos, 1.0)).z;
    out_normal[3u * p] = n.x;
    out_normal[3u * p + 1u] = n.y;
    out_normal[3u * p + 2u] = n.z;
    out_ids[p] = vec2i(i32(tri - inst.tri_offset), i32(inst.node));
}
