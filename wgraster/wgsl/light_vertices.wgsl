// light_vertices: Gouraud shading's per-vertex lighting (Bouatouch's course, Basic Computer
// Graphics: "compute RGB colour at each vertex"), for vertices of Gouraud materials only.
// Double-sided materials also get the colour of the back side (normal flipped), which shade
// uses on visible back faces.
// Shadows are looked up at the vertices too (lighting at vertices includes vis(i)).
// Reads: frame, vert_instance, instances, materials, lights, world_pos, world_normal,
//        shadow_views, shadow_maps, textures and texels (relief self-shadowing, DETAIL),
//        colors (VERTEX_COLORS: the vertex's colour multiplies the material's).
// Writes: vertex_color[2v] (front), vertex_color[2v + 1] (back), linear rgb.
#import types
#import dispatch
#import fixed
#import shadow
#import shadow_buffer
#import texture
#import surface
#import lighting

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> vert_instance: array<u32>;
@group(0) @binding(2) var<storage, read> instances: array<Instance>;
@group(0) @binding(3) var<storage, read> materials: array<Material>;
@group(0) @binding(4) var<uniform> lights: array<Light, MAX_LIGHTS>;
@group(0) @binding(5) var<storage, read> world_pos: array<vec4f>;
@group(0) @binding(6) var<storage, read> world_normal: array<vec4f>;
@group(0) @binding(7) var<storage, read_write> vertex_color: array<vec4f>;
@group(0) @binding(8) var<storage, read> shadow_views: array<ShadowView>;
@group(0) @binding(9) var<storage, read> shadow_maps: array<u32>;
@group(0) @binding(10) var<storage, read> textures: array<TextureInfo>;
@group(0) @binding(11) var<storage, read> texels: array<vec4f>;
@group(0) @binding(12) var<storage, read> colors: array<vec4f>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(num_workgroups) nwg: vec3u) {
    let v = linear_index(gid, nwg);
    if (v >= frame.num_vertices) {
        return;
    }
    let inst = vert_instance[v];
    let mi = instances[inst].material;
    if (materials[mi].shading != SHADING_GOURAUD) {
        return;
    }
    let p = world_pos[v].xyz;
    let n = world_normal[v].xyz;
    var lit = materials[mi].lit;
#ifdef VERTEX_COLORS
    lit.color = vec4f(lit.color.rgb * colors[v - instances[inst].vertex_delta].rgb, lit.color.a);
#endif
    vertex_color[2u * v] = vec4f(illuminate(lit, p, n, p, n), 1.0);
    if (materials[mi].double_sided != 0u) {
        vertex_color[2u * v + 1u] = vec4f(illuminate(lit, p, -n, p, -n), 1.0);
    }
}
