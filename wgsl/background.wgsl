// background: one thread per row block of SHADE_BLOCK pixels (outputs.wgsl). A block that
// holds any geometry goes on one of shade's three lists, growing that list's indirect grid
// (the coherent list when its covered pixels show one triangle, the pair list when they
// show two, else the pixel list), and shade writes all of its pixels; an empty block gets
// the background outputs here.
// With ALIGNED_ROWS (image width a multiple of SHADE_BLOCK, so a block starts on a multiple
// of 8 pixels) a block is read as 4 vec4 loads and written as 2 vec4 stores per 32-bit
// output: on a CPU backend each load or store instruction costs about the same whatever
// its width, and this pass touches every pixel.
// Reads: frame, vis. Writes: out_color and the requested AOVs (empty blocks), pixel_blocks
//        (block indices), coherent_blocks (CoherentBlock: the block's index, its triangles
//        and which pixels show which; the coherent list from the start, the pair list from
//        the end), dispatch (the shade_grid buffer, cleared beforehand and named for
//        grow_grid: the three grids and list lengths at GRID_PIXELS, GRID_COHERENT and
//        GRID_PAIRS).
#import types
#import dispatch
#import color
#import grids
#import outputs

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(2) var<storage, read_write> pixel_blocks: array<u32>;
@group(0) @binding(3) var<storage, read_write> dispatch: array<atomic<u32>>;
@group(0) @binding(9) var<storage, read_write> coherent_blocks: array<CoherentBlock>;
#ifdef ALIGNED_ROWS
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

// The background outputs: colour, infinite depth, zero normal, ids -1, written to the
// pixels [p0, p0 + count) of one row block.
fn write_background(p0: u32, count: u32) {
#ifdef ALIGNED_ROWS
    let bg = unpack4x8unorm(frame.background);
    let linear = vec4f(srgb_to_linear(bg.rgb), bg.a);
    let inf = bitcast<f32>(0x7f800000u);
    for (var k = 0u; k < SHADE_BLOCK / 4u; k++) {
        out_color[p0 / 4u + k] = vec4u(frame.background);
#ifdef OUT_DEPTH
        out_depth[p0 / 4u + k] = vec4f(inf);
#endif
#ifdef OUT_IDS
        out_ids[p0 / 2u + 2u * k] = vec4i(-1);
        out_ids[p0 / 2u + 2u * k + 1u] = vec4i(-1);
#endif
    }
#ifdef OUT_NORMAL
    for (var k = 0u; k < 3u * SHADE_BLOCK / 4u; k++) {
        out_normal[3u * p0 / 4u + k] = vec4f(0.0);
    }
#endif
#ifdef OUT_LINEAR
    for (var p = p0; p < p0 + SHADE_BLOCK; p++) {
        out_linear[p] = linear;
    }
#endif
#else
    for (var p = p0; p < p0 + count; p++) {
        write_background_pixel(p);
    }
#endif
}

// What a block shows so far: which pixels are covered (bit k: pixel k of the block), and
// whether its covered pixels show at most two triangles: id keys `first` (the leftmost
// covered pixel's) and `second`, and the pixels that show another triangle than `first`.
struct Seen {
    covered: u32,
    few: bool,
    first: u32,
    second: u32,
    other: u32,
}

fn see(seen: ptr<function, Seen>, key: vec2u, k: u32) {
    if (key.y != 0u) {
        if ((*seen).covered == 0u) {
            (*seen).first = key.x;
            (*seen).second = key.x;
        } else if (key.x != (*seen).first) {
            (*seen).few = (*seen).few && (key.x == (*seen).second || (*seen).second == (*seen).first);
            (*seen).second = key.x;
            (*seen).other |= 1u << k;
        }
        (*seen).covered |= 1u << k;
    }
}

// Append block b to the coherent or the pair list (with what shade needs of it, so that
// shade does not read its keys again) or the pixel list, growing that list's grid.
fn list_block(b: u32, seen: Seen) {
    let pair = seen.second != seen.first;
    let grid = select(GRID_PIXELS, select(GRID_COHERENT, GRID_PAIRS, pair), seen.few);
    let k = atomicAdd(&dispatch[grid + 3u], 1u);
    if (seen.few) {
        coherent_blocks[select(k, arrayLength(&coherent_blocks) - 1u - k, pair)] =
            CoherentBlock(b, ~seen.first, ~seen.second, seen.covered | (seen.other << SHADE_BLOCK));
    } else {
        pixel_blocks[k] = b;
    }
    grow_for_entry(grid, k, select(SHADE_WG / SHADE_BLOCK, SHADE_WG, seen.few));
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(num_workgroups) nwg: vec3u) {
    let b = linear_index(gid, nwg);
    if (b >= row_blocks() * frame.size.y) {
        return;
    }
    let origin = block_origin(b);
    let p0 = origin.y * frame.size.x + origin.x;
    let count = min(SHADE_BLOCK, frame.size.x - origin.x);
    var seen = Seen(0u, true, 0u, 0u, 0u);
#ifdef ALIGNED_ROWS
    for (var k = 0u; k < SHADE_BLOCK / 2u; k++) {
        let keys = vis[p0 / 2u + k];
        see(&seen, keys.xy, 2u * k);
        see(&seen, keys.zw, 2u * k + 1u);
    }
#else
    for (var p = p0; p < p0 + count; p++) {
        see(&seen, vis[p], p - p0);
    }
#endif
    if (seen.covered != 0u) {
        list_block(b, seen);    // shade writes all of the block's pixels
    } else {
        write_background(p0, count);
    }
}
