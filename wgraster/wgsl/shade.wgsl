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
// Reads: what shared/shading.wgsl declares (the triangles, materials, lights, shadow maps
//        and textures), vis (the pixel list's variant), blocks (the variant's list: with FEW
//        few_blocks, FewBlock entries; else with COHERENT coherent_blocks, CoherentBlock
//        entries, the pair list's (PAIRS) from the buffer's end; else pixel_blocks, block
//        indices), lists (shade_grid: the lists' lengths; the grid comes from there too,
//        filled by background). The host binds each buffer by these variable names
//        (wgraster/plan.py).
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
#import shading
#import outputs

@group(0) @binding(1) var<storage, read> vis: array<vec2u>;
@group(0) @binding(10) var<storage, read_write> out_color: array<u32>;
@group(0) @binding(11) var<storage, read_write> out_linear: array<vec4f>;
@group(0) @binding(12) var<storage, read_write> out_depth: array<f32>;
@group(0) @binding(13) var<storage, read_write> out_normal: array<f32>;
@group(0) @binding(14) var<storage, read_write> out_ids: array<vec2i>;
#ifdef FEW
@group(0) @binding(20) var<storage, read> blocks: array<FewBlock>;
#else
#ifdef COHERENT
@group(0) @binding(20) var<storage, read> blocks: array<CoherentBlock>;
#else
@group(0) @binding(20) var<storage, read> blocks: array<u32>;
#endif
#endif
@group(0) @binding(22) var<storage, read> lists: array<u32, GRID_WORDS>;

// Shade pixel p at gid, covered by triangle t (or write the background's outputs there where
// `covered` is false: the arithmetic runs either way on a SIMD backend).
fn shade_pixel(p: u32, gid: vec2u, t: Tri, covered: bool) {
    let s = shade_surface(t, pixel_ndc(vec2f(gid) + 0.5));
    write_pixel(p, covered, pack4x8unorm(vec4f(linear_to_srgb(s.radiance), 1.0)), vec4f(s.radiance, 1.0),
                view_depth(s.pos), s.n, t.ids);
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
