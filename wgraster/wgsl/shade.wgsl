// shade: deferred material evaluation from the visibility buffer, over the pixel blocks that
// background listed (those holding any geometry): the COHERENT variant runs one thread per
// block whose covered pixels show one triangle (gathered once for the block), with PAIRS
// one thread per block that shows two (each gathered once, each pixel picking its own),
// with FEW the same for blocks that show three or four,
// the other one thread per pixel of the remaining blocks.
//   key -> triangle -> perspective-correct barycentrics (where the pixel's view ray meets
//   the triangle's plane, so near-clipped triangles interpolate correctly too) -> position
//   and normal -> lights.
//   Lighting is evaluated once per pixel whatever the mode (a CPU SIMD backend runs every
//   branch a lane takes, so the modes only choose the inputs): flat lights the face
//   centroid with the face normal, Phong the pixel with the interpolated normal, and Gouraud
//   interpolates the vertex colours of light_vertices.
// Reads: frame_uniform (the frame buffer), rays_uniform (its second half), vis (the pixel
//        list's variant), faces, vert_instance, instances, materials, lights, world_pos,
//        world_normal, vertex_color (Gouraud), shadow_views and shadow_maps (SHADOWS), uvs,
//        textures and texels (DETAIL), colors (VERTEX_COLORS: per-vertex linear RGBA that
//        multiplies the material's colour; flat shading takes the mean of the face's three,
//        its colour at the centroid where it is lit), blocks (the variant's list: with FEW
//        few_blocks, FewBlock entries; else with COHERENT coherent_blocks, CoherentBlock
//        entries, the pair list's (PAIRS) from the buffer's end; else pixel_blocks, block
//        indices),
//        lists (shade_grid: the lists' lengths; the grid comes from there too, filled by
//        background). The host binds each buffer by these variable names (wgraster/plan.py).
//   Surface detail (diffuse / specular textures, bump and normal maps, relief mapping, and
//   the glTF metallic-roughness, emission and occlusion maps, whose data channels are
//   clamped to [0, 1]) applies to flat, Phong and PBR shading; uv derivatives for mip
//   selection come from the exact barycentrics at the neighbouring pixel centres.
// Writes: out_color (sRGB rgba8) always; with OUT_LINEAR out_linear (linear rgba f32),
//         OUT_DEPTH out_depth (camera-space z, +inf background), OUT_NORMAL out_normal
//         (world-space unit normal, 0 background), OUT_IDS out_ids (triangle id within its
//         mesh, node index; -1 background), for every pixel of the listed blocks (the
//         background's outputs where uncovered; background writes the empty blocks).
//         Unrequested outputs are bound but not written.
#import types
#import dispatch
#import color
#import fixed
#import scaled
#import shadow
#import shadow_buffer
#import texture
#import surface
#import lighting
#import outputs

@group(0) @binding(0) var<uniform> frame_uniform: Frame;
@group(0) @binding(1) var<storage, read> vis: array<vec2u>;
@group(0) @binding(2) var<storage, read> faces: array<u32>;
@group(0) @binding(3) var<storage, read> vert_instance: array<u32>;
@group(0) @binding(4) var<storage, read> instances: array<Instance>;
@group(0) @binding(5) var<storage, read> materials: array<Material>;
@group(0) @binding(6) var<uniform> lights: array<Light, MAX_LIGHTS>;
@group(0) @binding(7) var<storage, read> world_pos: array<vec4f>;
@group(0) @binding(8) var<storage, read> world_normal: array<vec4f>;
@group(0) @binding(9) var<storage, read> vertex_color: array<vec4f>;
@group(0) @binding(10) var<storage, read_write> out_color: array<u32>;
@group(0) @binding(11) var<storage, read_write> out_linear: array<vec4f>;
@group(0) @binding(12) var<storage, read_write> out_depth: array<f32>;
@group(0) @binding(13) var<storage, read_write> out_normal: array<f32>;
@group(0) @binding(14) var<storage, read_write> out_ids: array<vec2i>;
@group(0) @binding(15) var<storage, read> shadow_views: array<ShadowView>;
@group(0) @binding(16) var<storage, read> shadow_maps: array<u32>;
@group(0) @binding(17) var<storage, read> uvs: array<vec2f>;
@group(0) @binding(18) var<storage, read> textures: array<TextureInfo>;
@group(0) @binding(19) var<storage, read> texels: array<vec4f>;
#ifdef FEW
@group(0) @binding(20) var<storage, read> blocks: array<FewBlock>;
#else
#ifdef COHERENT
@group(0) @binding(20) var<storage, read> blocks: array<CoherentBlock>;
#else
@group(0) @binding(20) var<storage, read> blocks: array<u32>;
#endif
#endif
// The camera's view rays, a uniform binding of their own (the frame buffer's second half)
// rather than fields of `frame`: lavapipe (Mesa 22.3) can inline a uniform buffer's values
// into a pass and then recompiles the pass at every dispatch after they were rewritten,
// keeping each copy; camera matrices read from `frame` in shade set that off (test_memory
// catches the memory the copies keep).
@group(0) @binding(21) var<uniform> rays_uniform: ViewRays;
@group(0) @binding(22) var<storage, read> lists: array<u32, GRID_WORDS>;
@group(0) @binding(23) var<storage, read> colors: array<vec4f>;

// Private copies of both, made once per thread (load_constants): lavapipe reloads a uniform
// at every use, and the pixel loop uses the frame's fields (image size, view, eye, ambient,
// lights' count) and the rays for every pixel; a private copy stays in registers.
var<private> frame: Frame;
var<private> rays: ViewRays;

fn load_constants() {
    frame = frame_uniform;
    rays = rays_uniform;
}

// Where the view ray through NDC point ndc meets triangle t's plane, and the barycentrics
// there (in the dual basis m1, m2 of the triangle's edges): perspective-correct
// interpolation, solved in world space.
struct Hit {
    b: vec3f,
    pos: vec3f,
}

fn ray_hit(t: Tri, ndc: vec2f) -> Hit {
    let o = rays.origin.xyz + ndc.x * rays.origin_dx.xyz + ndc.y * rays.origin_dy.xyz;
    let d = rays.dir.xyz + ndc.x * rays.dir_dx.xyz + ndc.y * rays.dir_dy.xyz;
    let po = t.p0 - o;      // relative to the ray's origin first: exact far from the world origin
    let q = dot(t.face_n, po) / dot(t.face_n, d) * d - po;
    let b1 = dot(q, t.m1);
    let b2 = dot(q, t.m2);
    return Hit(vec3f(1.0 - b1 - b2, b1, b2), t.p0 + q);
}

// What shading reads of a triangle: gathered once per pixel, or once per coherent block.
struct Tri {
    f: vec3u,               // world vertex indices (world_pos, world_normal, vertex_color)
    fm: vec3u,              // the same vertices in the node's mesh (uvs, colors)
    mi: u32,
    shading: u32,
    p0: vec3f,
    p1: vec3f,
    p2: vec3f,
    m1: vec3f,              // dual basis of the edges p1 - p0, p2 - p0 in the triangle's plane:
    m2: vec3f,              // the barycentrics of p0 + q are dot(q, m1), dot(q, m2)
    n0: vec3f,              // world vertex normals (zero for flat shading)
    n1: vec3f,
    n2: vec3f,
    face_n: vec3f,          // unit geometric normal (flipped for mirroring instances)
    double_sided: bool,
    lit: Lit,
    ids: vec2i,             // triangle id within its mesh, node index
}

fn load_triangle(tri: u32) -> Tri {
    var t: Tri;
    t.f = vec3u(faces[3u * tri], faces[3u * tri + 1u], faces[3u * tri + 2u]);
#ifdef SINGLE_INSTANCE
    let inst = 0u;      // the same for every lane: its loads below are made once per SIMD group
#else
    let inst = vert_instance[t.f.x];
#endif
    t.fm = t.f - vec3u(instances[inst].vertex_delta);
    t.mi = instances[inst].material;
    t.shading = materials[t.mi].shading;
    // two vec4 loads per vertex: position, normal
    let a0 = world_pos[t.f.x];
    let a1 = world_pos[t.f.y];
    let a2 = world_pos[t.f.z];
    let b0 = world_normal[t.f.x];
    let b1 = world_normal[t.f.y];
    let b2 = world_normal[t.f.z];
    t.p0 = a0.xyz;
    t.p1 = a1.xyz;
    t.p2 = a2.xyz;
    if (t.shading != SHADING_FLAT) {
        t.n0 = b0.xyz;
        t.n1 = b1.xyz;
        t.n2 = b2.xyz;
    }
    // The edges prescaled by k (scaled.wgsl): g and gg grow as the scene's scale squared and
    // to the fourth; the dual basis, proportional to 1 / scale, is scaled back by k.
    let k = prescale(max(abs(t.p1 - t.p0), abs(t.p2 - t.p0)));
    let e1 = (t.p1 - t.p0) * k;
    let e2 = (t.p2 - t.p0) * k;
    let g = cross(e1, e2);
    let gg = dot(g, g);
    t.m1 = cross(e2, g) / gg * k;
    t.m2 = cross(g, e1) / gg * k;
    t.face_n = g * (inverseSqrt(gg) * select(1.0, -1.0, instances[inst].mirrored != 0u));
    t.double_sided = materials[t.mi].double_sided != 0u;
    t.lit = materials[t.mi].lit;
    t.ids = vec2i(i32((tri - instances[inst].tri_offset) / instances[inst].cells), i32(instances[inst].node));
    return t;
}

// Shade pixel p at gid, covered by triangle t (or write the background's outputs there where
// `covered` is false: the arithmetic runs either way on a SIMD backend).
fn shade_pixel(p: u32, gid: vec2u, t: Tri, covered: bool) {
#ifdef DETAIL
    relief.enabled = 0u;    // a relief hit of the block's previous pixel is not this one's
#endif
    let f = t.f;
    let p0 = t.p0;
    let p1 = t.p1;
    let p2 = t.p2;
    let ndc = vec2f((f32(gid.x) + 0.5) / f32(frame.size.x) * 2.0 - 1.0,
                    1.0 - (f32(gid.y) + 0.5) / f32(frame.size.y) * 2.0);
    let hit = ray_hit(t, ndc);
    let b = hit.b;
    let pos = hit.pos;

    // A visible back face of a double-sided material is lit from its own side.
    let flip = t.double_sided && dot(t.face_n, view_dir(pos)) < 0.0;
    let sgn = select(1.0, -1.0, flip);
    let face_n = t.face_n * sgn;

    var n = face_n;
    var at = (p0 + p1 + p2) / 3.0;
    if (t.shading != SHADING_FLAT) {
        let ni = b.x * t.n0 + b.y * t.n1 + b.z * t.n2;
        n = select(face_n, normalize(ni) * sgn, dot(ni, ni) > 1e-20);
        at = pos;
    }
    var lit = t.lit;
#ifdef VERTEX_COLORS
    let w = select(b, vec3f(1.0 / 3.0), t.shading == SHADING_FLAT);
    let vc = w.x * colors[t.fm.x].rgb + w.y * colors[t.fm.y].rgb + w.z * colors[t.fm.z].rgb;
    lit.color = vec4f(lit.color.rgb * vc, lit.color.a);
#endif
#ifdef DETAIL
    let m = materials[t.mi];
    if (any(m.maps >= vec4i(0)) || m.relief_map >= 0 || any(m.maps2 >= vec4i(0))) {
        let t0 = uvs[t.fm.x];
        let t1 = uvs[t.fm.y];
        let t2 = uvs[t.fm.z];
        let uv0 = b.x * t0 + b.y * t1 + b.z * t2;
        let bx = ray_hit(t, ndc + vec2f(2.0 / f32(frame.size.x), 0.0)).b;
        let by = ray_hit(t, ndc - vec2f(0.0, 2.0 / f32(frame.size.y))).b;
        let duvdx = bx.x * t0 + bx.y * t1 + bx.z * t2 - uv0;
        let duvdy = by.x * t0 + by.y * t1 + by.z * t2 - uv0;
        let tf = tangent_frame(p0, p1, p2, t0, t1, t2);
        var uv = uv0;
        if (m.relief_map >= 0 && tf.ok) {
            relief = relief_intersect(m, uv0, n, view_dir(pos), tf);
            uv = relief.uv;
            n = bump_normal(m.relief_map, m.detail.y, uv, n, tf);
        }
        if (m.maps.x >= 0) {
            lit.color = vec4f(lit.color.rgb * sample_texture(m.maps.x, uv, duvdx, duvdy).rgb, 1.0);
        }
        if (m.maps.y >= 0) {
            lit.ks = lit.ks * sample_texture(m.maps.y, uv, duvdx, duvdy).r;
        }
        if (m.maps.z >= 0 && tf.ok) {
            n = bump_normal(m.maps.z, m.detail.x, uv, n, tf);
        }
        if (m.maps.w >= 0 && tf.ok) {
            n = mapped_normal(m.maps.w, uv, duvdx, duvdy, n, tf, m.detail.w);
        }
        if (m.maps2.x >= 0) {       // glTF's channels: green roughness, blue metallic
            let mr = clamp(sample_texture(m.maps2.x, uv, duvdx, duvdy), vec4f(0.0), vec4f(1.0));
            lit.roughness = lit.roughness * mr.g;
            lit.metallic = lit.metallic * mr.b;
        }
        if (m.maps2.y >= 0) {
            lit.emission = vec4f(lit.emission.rgb * sample_texture(m.maps2.y, uv, duvdx, duvdy).rgb, lit.emission.a);
        }
        if (m.maps2.z >= 0) {
            let ao = clamp(sample_texture(m.maps2.z, uv, duvdx, duvdy).r, 0.0, 1.0);
            lit.occlusion = 1.0 + m.occlusion_strength * (ao - 1.0);
        }
    }
#endif
    var radiance = illuminate(lit, at, n, pos, face_n);
    if (t.shading == SHADING_GOURAUD) {
        let side = select(0u, 1u, flip);
        radiance = b.x * vertex_color[2u * f.x + side].rgb + b.y * vertex_color[2u * f.y + side].rgb +
                   b.z * vertex_color[2u * f.z + side].rgb;
    }
    write_pixel(p, covered, pack4x8unorm(vec4f(linear_to_srgb(radiance), 1.0)), vec4f(radiance, 1.0),
                -(frame.view * vec4f(pos, 1.0)).z, n, t.ids);
}

// thread -> its place in background's list (the grid covers whole workgroups, and whole
// rows of them once it has more than one row: places past the list's length have no block)
fn list_index(lid: u32, wid: vec3u, nwg: vec3u, threads_per_block: u32) -> u32 {
    return workgroup_index(wid, nwg) * (SHADE_WG / threads_per_block) + lid / threads_per_block;
}

#ifdef COHERENT
// t1 where b, else t0, field by field (the per-pixel choice of a two-triangle block:
// selects cost a CPU SIMD backend far less than gathering the triangle per pixel).
fn pick(t0: Tri, t1: Tri, b: bool) -> Tri {
    return Tri(select(t0.f, t1.f, b), select(t0.fm, t1.fm, b), select(t0.mi, t1.mi, b), select(t0.shading, t1.shading, b),
               select(t0.p0, t1.p0, b), select(t0.p1, t1.p1, b), select(t0.p2, t1.p2, b),
               select(t0.m1, t1.m1, b), select(t0.m2, t1.m2, b),
               select(t0.n0, t1.n0, b), select(t0.n1, t1.n1, b), select(t0.n2, t1.n2, b),
               select(t0.face_n, t1.face_n, b), select(t0.double_sided, t1.double_sided, b),
               Lit(select(t0.lit.color, t1.lit.color, b), select(t0.lit.specular, t1.lit.specular, b),
                   select(t0.lit.emission, t1.lit.emission, b), select(t0.lit.ka, t1.lit.ka, b),
                   select(t0.lit.kd, t1.lit.kd, b), select(t0.lit.ks, t1.lit.ks, b),
                   select(t0.lit.shininess, t1.lit.shininess, b), select(t0.lit.metallic, t1.lit.metallic, b),
                   select(t0.lit.roughness, t1.lit.roughness, b), select(t0.lit.occlusion, t1.lit.occlusion, b),
                   select(t0.lit.pbr, t1.lit.pbr, b)),
               select(t0.ids, t1.ids, b));
}
#endif

#ifdef COHERENT
// Coherent blocks (covered pixels show one triangle), with PAIRS pair blocks (two) and
// with FEW few blocks (three or four): one thread per block, which gathers each triangle
// once and writes each pixel of the block (shaded where covered, the background's outputs
// elsewhere). Which pixel shows which triangle comes with the list entry (background found
// it), so the block's keys are not read again. The lists are apart because picking a
// triangle per pixel costs a CPU SIMD backend its selects in every lane, and most blocks
// show one triangle; a few block's three picks per pixel still cost far less than shading
// its pixels one thread each, each gathering its triangle.
@compute @workgroup_size(SHADE_WG)
fn main(@builtin(local_invocation_index) lid: u32, @builtin(workgroup_id) wid: vec3u,
        @builtin(num_workgroups) nwg: vec3u) {
    load_constants();
    let i = list_index(lid, wid, nwg, 1u);
#ifdef FEW
    if (i >= lists[GRID_FEW + 3u]) {
        return;
    }
    let block = blocks[i];
    let t0 = load_triangle(block.tris.x);
    let t1 = load_triangle(block.tris.y);
    let t2 = load_triangle(block.tris.z);
    var t3 = t0;
    if (block.tris.w != block.tris.x) {
        t3 = load_triangle(block.tris.w);   // its loads are skipped where no lane has a fourth
    }
#else
#ifdef PAIRS
    if (i >= lists[GRID_PAIRS + 3u]) {
        return;
    }
    let block = blocks[arrayLength(&blocks) - 1u - i];      // the pair list fills from the end
    let t0 = load_triangle(block.first);
    let t1 = load_triangle(block.second);
#else
    if (i >= lists[GRID_COHERENT + 3u]) {
        return;
    }
    let block = blocks[i];
    let t0 = load_triangle(block.first);
#endif
#endif
    let origin = block_origin(block.block);
    for (var k = 0u; k < SHADE_BLOCK; k++) {
        let q = block_pixel(origin, k);
        if (in_image(q)) {
#ifdef FEW
            let s = shown_triangle(block.pixels, k);
            let t = pick(pick(t0, t1, (s & 1u) != 0u), pick(t2, t3, (s & 1u) != 0u), s >= 2u);
#else
#ifdef PAIRS
            let t = pick(t0, t1, shown_triangle(block.pixels, k) != 0u);
#else
            let t = t0;
#endif
#endif
            shade_pixel(q.y * frame.size.x + q.x, q, t, (block.pixels & (1u << k)) != 0u);
        }
    }
}
#else
// Other blocks: one thread per pixel.
@compute @workgroup_size(SHADE_WG)
fn main(@builtin(local_invocation_index) lid: u32, @builtin(workgroup_id) wid: vec3u,
        @builtin(num_workgroups) nwg: vec3u) {
    load_constants();
    let i = list_index(lid, wid, nwg, SHADE_BLOCK);
    if (i >= lists[GRID_PIXELS + 3u]) {
        return;
    }
    let gid = block_pixel(block_origin(blocks[i]), lid % SHADE_BLOCK);
    if (!in_image(gid)) {
        return;
    }
    let p = gid.y * frame.size.x + gid.x;
    let key = vis[p];
    if (key.y == 0u) {
        write_background_pixel(p);
        return;
    }
    shade_pixel(p, gid, load_triangle(~key.x), true);
}
#endif
