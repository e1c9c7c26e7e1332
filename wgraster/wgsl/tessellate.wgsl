// tessellate: geometric displacement (Bouatouch's course, Basic Computer Graphics: "the
// geometry must be displaced before visibility is determined"). One thread per generated
// vertex of a displaced mesh: its point on the parent triangle's barycentric grid, moved
// along the interpolated normal by displacement_scale * height(uv); its normal is that of
// the displaced surface (Blinn's formula with B = the displacement, in the parent face's
// tangent frame, so normals can differ slightly across parent edges). Points on a parent
// edge are interpolated from the edge's lower-indexed vertex in integer steps, so
// neighbouring parents that share the edge's vertices produce bit-identical points and the
// displaced surface stays watertight (faces split at uv seams or hard edges do not share
// them, and can open there). Runs before transform, in model space.
// Reads: params (the tess_params buffer: generated vertex count and first index), tess_rows,
//        tess_source, vert_instance, instances, materials, textures, texels.
// Writes: positions, normals, uvs (the generated range, from first_generated on).
#import types
#import dispatch
#import texture
#import scaled
#import surface

struct TessVertex {
    p: vec4f,               // model-space position, u
    n: vec4f,               // model-space normal, v
}

struct TessParams {
    first_generated: u32,   // vertex index of tess_rows[0]
    count: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: TessParams;
@group(0) @binding(1) var<storage, read> tess_rows: array<vec4u>;
@group(0) @binding(2) var<storage, read> tess_source: array<TessVertex>;
@group(0) @binding(3) var<storage, read> vert_instance: array<u32>;
@group(0) @binding(4) var<storage, read> instances: array<Instance>;
@group(0) @binding(5) var<storage, read> materials: array<Material>;
@group(0) @binding(6) var<storage, read> textures: array<TextureInfo>;
@group(0) @binding(7) var<storage, read> texels: array<vec4f>;
@group(0) @binding(8) var<storage, read_write> positions: array<vec4f>;
@group(0) @binding(9) var<storage, read_write> normals: array<vec4f>;
@group(0) @binding(10) var<storage, read_write> uvs: array<vec2f>;

// Grid point k of level segments along edge (a, b), counted from the lower source index in
// integers, so that both faces sharing the edge compute it bit for bit alike.
fn edge_point(a: u32, b: u32, k: u32, level: u32) -> TessVertex {
    var lo = a;
    var hi = b;
    var kk = k;
    if (b < a) {
        lo = b;
        hi = a;
        kk = level - k;
    }
    let s = f32(kk) / f32(level);
    let x = tess_source[lo];
    let y = tess_source[hi];
    return TessVertex(x.p + (y.p - x.p) * s, x.n + (y.n - x.n) * s);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(num_workgroups) nwg: vec3u) {
    let k = linear_index(gid, nwg);
    if (k >= params.count) {
        return;
    }
    let row = tess_rows[k];
    let i = row.w & 1023u;
    let j = (row.w >> 10u) & 1023u;
    let level = row.w >> 20u;
    let fl = f32(level);
    let w = vec3f(f32(level - i - j), f32(i), f32(j)) / fl;
    let a = tess_source[row.x];
    let b = tess_source[row.y];
    let c = tess_source[row.z];
    var v: TessVertex;
    if (i == 0u && j == 0u) {
        v = a;
    } else if (i == level) {
        v = b;
    } else if (j == level) {
        v = c;
    } else if (j == 0u) {
        v = edge_point(row.x, row.y, i, level);
    } else if (i == 0u) {
        v = edge_point(row.x, row.z, j, level);
    } else if (i + j == level) {
        v = edge_point(row.y, row.z, j, level);
    } else {
        v = TessVertex(a.p * w.x + b.p * w.y + c.p * w.z, a.n * w.x + b.n * w.y + c.n * w.z);
    }
    let out = params.first_generated + k;
    let m = materials[instances[vert_instance[out]].material];
    let uv = vec2f(v.p.w, v.n.w);
    // the face normal where the vertex normals cancel out (of prescaled edges, scaled.wgsl)
    let ke = prescale(max(abs(b.p.xyz - a.p.xyz), abs(c.p.xyz - a.p.xyz)));
    let face = normalize(cross((b.p.xyz - a.p.xyz) * ke, (c.p.xyz - a.p.xyz) * ke));
    let n = select(face, normalize(v.n.xyz), dot(v.n.xyz, v.n.xyz) > 1e-20);
    let frame = tangent_frame(a.p.xyz, b.p.xyz, c.p.xyz, vec2f(a.p.w, a.n.w), vec2f(b.p.w, b.n.w),
                              vec2f(c.p.w, c.n.w));
    positions[out] = vec4f(v.p.xyz + n * (m.detail.y * height(m.displace_map, uv)), 1.0);
    normals[out] = vec4f(select(n, bump_normal(m.displace_map, m.detail.y, uv, n, frame), frame.ok), 0.0);
    uvs[out] = uv;
}
