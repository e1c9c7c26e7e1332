// background: one thread per block of BLOCK_W x BLOCK_H pixels (outputs.wgsl). A block that
// holds any geometry goes on one of shade's four lists, growing that list's indirect grid
// (the coherent list when its covered pixels show one triangle, the pair list when they
// show two, the few list when they show three or four, else the pixel list), and shade
// writes all of its pixels; an empty block gets the background outputs here.
// With ALIGNED_BLOCKS (image width a multiple of BLOCK_W, so each of a block's rows starts
// on a multiple of 4 pixels) a block row is read as 2 vec4 loads and written as one vec4
// store per 32-bit output: on a CPU backend each load or store instruction costs about the
// same whatever its width, and this pass touches every pixel.
// With several samples per pixel (SAMPLES=N), it also compares each pixel's samples with its
// centre: a pixel whose samples all show the centre's triangle (or all the background, as the
// centre does) has its colour from shade or from here; every other pixel goes on the edge
// list, whose colours resolve computes from the samples.
// Reads: frame, vis (the pixel centres), vis_samples (SAMPLES: N layers of arrayLength / N
//        keys). Writes: out_color and the requested AOVs out_linear, out_depth,
//        out_normal, out_ids (empty blocks), out_coverage (COVERAGE: every pixel's fraction
//        of covered samples), edge_pixels (SAMPLES: pixel indices), pixel_blocks (block
//        indices), coherent_blocks
//        (CoherentBlock: the block's index, its triangles and which pixels show which; the
//        coherent list from the start, the pair list from the end), few_blocks (FewBlock
//        entries: the same for three or four triangles), dispatch (the shade_grid buffer,
//        cleared beforehand and named for grow_grid: the five grids and list lengths at
//        GRID_PIXELS, GRID_COHERENT, GRID_PAIRS, GRID_FEW and GRID_EDGES).
#import types
#import dispatch
#import color
#import grids
#import outputs

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(2) var<storage, read_write> pixel_blocks: array<u32>;
@group(0) @binding(3) var<storage, read_write> dispatch: array<atomic<u32>>;
@group(0) @binding(9) var<storage, read_write> coherent_blocks: array<CoherentBlock>;
@group(0) @binding(10) var<storage, read_write> few_blocks: array<FewBlock>;
#ifdef COVERAGE
#ifdef ALIGNED_BLOCKS
@group(0) @binding(11) var<storage, read_write> out_coverage: array<vec4f>;
#else
@group(0) @binding(11) var<storage, read_write> out_coverage: array<f32>;
#endif
#endif
#ifdef SAMPLES
override SAMPLES: u32;
#ifdef ALIGNED_BLOCKS
@group(0) @binding(12) var<storage, read> vis_samples: array<vec4u>;        // two keys each
#else
@group(0) @binding(12) var<storage, read> vis_samples: array<vec2u>;
#endif
@group(0) @binding(13) var<storage, read_write> edge_pixels: array<u32>;
#endif
#ifdef ALIGNED_BLOCKS
@group(0) @binding(1) var<storage, read> vis: array<vec4u>;             // two keys each
@group(0) @binding(4) var<storage, read_write> out_color: array<vec4u>;
@group(0) @binding(5) var<storage, read_write> out_linear: array<vec4f>;
@group(0) @binding(6) var<storage, read_write> out_depth: array<vec4f>;
@group(0) @binding(7) var<storage, read_write> out_normal: array<vec4f>;
@group(0) @binding(8) var<storage, read_write> out_ids: array<vec4i>;
#else
@group(0) @binding(1) var<storage, read> vis: array<vec2u>;
@group(0) @binding(4) var<storage, read_write> out_color: array<u32>;
@group(0) @binding(5) var<storage, read_write> out_linear: array<vec4f>;
@group(0) @binding(6) var<storage, read_write> out_depth: array<f32>;
@group(0) @binding(7) var<storage, read_write> out_normal: array<f32>;
@group(0) @binding(8) var<storage, read_write> out_ids: array<vec2i>;
#endif

#ifdef ALIGNED_BLOCKS
// A block's two rows are written out (a loop over them with a bound test costs more),
// the second behind a test for the image's last row (memory operations behind a branch
// that no lane takes are skipped).
const_assert BLOCK_W == 4u && BLOCK_H == 2u;

// The background outputs of the block row of 4 pixels from pixel p (a multiple of 4).
fn write_background_row(p: u32) {
    out_color[p / 4u] = vec4u(frame.background);
#ifdef OUT_DEPTH
    out_depth[p / 4u] = vec4f(bitcast<f32>(0x7f800000u));
#endif
#ifdef OUT_IDS
    out_ids[p / 2u] = vec4i(-1);
    out_ids[p / 2u + 1u] = vec4i(-1);
#endif
#ifdef OUT_NORMAL
    for (var k = 0u; k < 3u; k++) {
        out_normal[3u * p / 4u + k] = vec4f(0.0);
    }
#endif
#ifdef OUT_LINEAR
    let bg = unpack4x8unorm(frame.background);
    for (var k = 0u; k < 4u; k++) {
        out_linear[p + k] = vec4f(srgb_to_linear(bg.rgb), bg.a);
    }
#endif
}
#endif

// The background outputs: colour, infinite depth, zero normal, ids -1, written to the
// pixels of the block at origin that lie in the image.
fn write_background(origin: vec2u) {
#ifdef ALIGNED_BLOCKS
    let p = origin.y * frame.size.x + origin.x;
    write_background_row(p);
    if (origin.y + 1u < frame.size.y) {
        write_background_row(p + frame.size.x);
    }
#else
    for (var k = 0u; k < SHADE_BLOCK; k++) {
        let q = block_pixel(origin, k);
        if (in_image(q)) {
            write_background_pixel(q.y * frame.size.x + q.x);
        }
    }
#endif
}

// What a block shows so far: which pixels are covered (bit k: pixel k of the block), how
// many triangles (FEW_MAX + 1 once there are more), their id keys in the order the pixels
// first show them, and per pixel which of them it shows (2 bits at bit 2k).
struct Seen {
    covered: u32,
    count: u32,
    tris: vec4u,
    index: u32,
}

fn see(seen: ptr<function, Seen>, key: vec2u, k: u32) {
    if (key.y != 0u) {
        let n = (*seen).count;
        let t = (*seen).tris;
        let hit = (vec4u(key.x) == t) & (vec4u(0u, 1u, 2u, 3u) < vec4u(n));
        // the slot of key.x among the first n, else n (a new triangle; FEW_MAX: too many)
        let slot = select(select(select(select(min(n, FEW_MAX), 3u, hit.w), 2u, hit.z), 1u, hit.y), 0u, hit.x);
        (*seen).tris = select(t, vec4u(key.x), (vec4u(0u, 1u, 2u, 3u) == vec4u(slot)) & vec4<bool>(slot == n));
        (*seen).count = select(n, n + 1u, slot == n);
        (*seen).index |= (slot & 3u) << (2u * k);
        (*seen).covered |= 1u << k;
    }
}

#ifdef ALIGNED_BLOCKS
// The keys of the block row of 4 pixels from pixel p (a multiple of 4), pixel k0 of the
// block first: two vec4 loads.
fn see_row(seen: ptr<function, Seen>, p: u32, k0: u32) {
    let a = vis[p / 2u];
    let b = vis[p / 2u + 1u];
    see(seen, a.xy, k0);
    see(seen, a.zw, k0 + 1u);
    see(seen, b.xy, k0 + 2u);
    see(seen, b.zw, k0 + 3u);
}
#endif

// Append block b to the coherent, the pair or the few list (with what shade needs of it,
// so that shade does not read its keys again) or the pixel list, growing that list's grid.
fn list_block(b: u32, seen: Seen) {
    let n = seen.count;
    let grid = select(select(select(GRID_PIXELS, GRID_FEW, n <= FEW_MAX), GRID_PAIRS, n == 2u), GRID_COHERENT, n == 1u);
    let k = atomicAdd(&dispatch[grid + 3u], 1u);
    let t = ~seen.tris;
    if (n <= 2u) {
        coherent_blocks[select(k, arrayLength(&coherent_blocks) - 1u - k, n == 2u)] =
            CoherentBlock(b, t.x, select(t.x, t.y, n == 2u), seen.covered | (seen.index << SHADE_BLOCK));
    } else if (n <= FEW_MAX) {
        few_blocks[k] = FewBlock(vec4u(t.xyz, select(t.w, t.x, n == 3u)), b, seen.covered | (seen.index << SHADE_BLOCK));
    } else {
        pixel_blocks[k] = b;
    }
    grow_for_entry(grid, k, select(SHADE_WG / SHADE_BLOCK, SHADE_WG, n <= FEW_MAX));
}

// The samples of a block row of 4 pixels from pixel p: how many of each pixel's samples are
// covered, and whether they all show what the pixel's centre shows (the triangle, or the
// background). With ALIGNED_BLOCKS a layer's row is two vec4 loads (p a multiple of 4).
struct RowSamples {
    covered: vec4u,
    same: vec4<bool>,
}

#ifdef ALIGNED_BLOCKS
fn row_keys(a: vec4u, b: vec4u) -> array<vec4u, 2> {
    return array<vec4u, 2>(vec4u(a.x, a.z, b.x, b.z), vec4u(a.y, a.w, b.y, b.w));    // ids, depths
}
#endif

fn row_samples(p: u32) -> RowSamples {
#ifdef ALIGNED_BLOCKS
    let centre = row_keys(vis[p / 2u], vis[p / 2u + 1u]);
#else
    var centre: array<vec4u, 2>;
    for (var k = 0u; k < 4u; k++) {
        let key = vis[min(p + k, frame.size.x * frame.size.y - 1u)];
        centre[0][k] = key.x;
        centre[1][k] = key.y;
    }
#endif
    let hit = centre[1] != vec4u(0u);
#ifdef SAMPLES
#ifdef ALIGNED_BLOCKS
    let layer = 2u * arrayLength(&vis_samples) / SAMPLES;      // in keys
#else
    let layer = arrayLength(&vis_samples) / SAMPLES;
#endif
    var r = RowSamples(vec4u(0u), vec4<bool>(true));
    for (var s = 0u; s < SAMPLES; s++) {
#ifdef ALIGNED_BLOCKS
        let q = (s * layer + p) / 2u;       // layer is a multiple of 32 keys
        let keys = row_keys(vis_samples[q], vis_samples[q + 1u]);
#else
        var keys: array<vec4u, 2>;
        for (var k = 0u; k < 4u; k++) {
            let key = vis_samples[s * layer + min(p + k, frame.size.x * frame.size.y - 1u)];
            keys[0][k] = key.x;
            keys[1][k] = key.y;
        }
#endif
        let h = keys[1] != vec4u(0u);
        r.covered += select(vec4u(0u), vec4u(1u), h);
        r.same = r.same & (h == hit) & (!h | (keys[0] == centre[0]));
    }
    return r;
#else
    return RowSamples(select(vec4u(0u), vec4u(1u), hit), vec4<bool>(true));
#endif
}

// The coverage output of the block row of 4 pixels from pixel p (COVERAGE) and, with SAMPLES,
// its edge pixels as bits k0.. of the returned mask.
fn sample_row(p: u32, k0: u32, x0: u32) -> u32 {
    let r = row_samples(p);
#ifdef SAMPLES
    let coverage = vec4f(r.covered) / f32(SAMPLES);
#else
    let coverage = vec4f(r.covered);
#endif
#ifdef COVERAGE
#ifdef ALIGNED_BLOCKS
    out_coverage[p / 4u] = coverage;
#else
    for (var k = 0u; k < 4u; k++) {
        if (x0 + k < frame.size.x) {
            out_coverage[p + k] = coverage[k];
        }
    }
#endif
#endif
    let inside = vec4u(x0) + vec4u(0u, 1u, 2u, 3u) < vec4u(frame.size.x);
    let edge = select(vec4u(0u), vec4u(1u, 2u, 4u, 8u), !r.same & inside);
    return (edge.x | edge.y | edge.z | edge.w) << k0;
}

// The coverage output of the block's pixels (COVERAGE) and, with SAMPLES, its edge pixels
// appended to the edge list (one atomic per block).
fn sample_block(origin: vec2u) {
    let p = origin.y * frame.size.x + origin.x;
    var edges = sample_row(p, 0u, origin.x);
    if (origin.y + 1u < frame.size.y) {
        edges |= sample_row(p + frame.size.x, 4u, origin.x);
    }
#ifdef SAMPLES
    if (edges != 0u) {
        let n = countOneBits(edges);
        var at = atomicAdd(&dispatch[GRID_EDGES + 3u], n);
        grow_grid(GRID_EDGES, (at + n + WG_LINEAR - 1u) / WG_LINEAR);
        while (edges != 0u) {
            let q = block_pixel(origin, firstTrailingBit(edges));
            edges &= edges - 1u;
            edge_pixels[at] = q.y * frame.size.x + q.x;
            at++;
        }
    }
#endif
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(num_workgroups) nwg: vec3u) {
    let b = linear_index(gid, nwg);
    if (b >= block_count()) {
        return;
    }
    let origin = block_origin(b);
    var seen = Seen(0u, 0u, vec4u(0u), 0u);
#ifdef ALIGNED_BLOCKS
    let p = origin.y * frame.size.x + origin.x;
    see_row(&seen, p, 0u);
    if (origin.y + 1u < frame.size.y) {
        see_row(&seen, p + frame.size.x, 4u);
    }
#else
    for (var k = 0u; k < SHADE_BLOCK; k++) {
        let q = block_pixel(origin, k);
        if (in_image(q)) {
            see(&seen, vis[q.y * frame.size.x + q.x], k);
        }
    }
#endif
    if (seen.covered != 0u) {
        list_block(b, seen);    // shade writes all of the block's pixels
    } else {
        write_background(origin);
    }
#ifdef SAMPLES
    sample_block(origin);
#else
#ifdef COVERAGE
    sample_block(origin);
#endif
#endif
}
