// background: one thread per row block of SHADE_BLOCK pixels (outputs.wgsl). Writes the
// background outputs of its empty pixels and, when any pixel of the block holds geometry,
// appends the block to one of shade's two lists, growing that list's indirect grid: the
// coherent list when all its covered pixels show one triangle, else the pixel list.
// Reads: frame, vis. Writes: out_color and the requested AOVs (background pixels only),
//        pixel_blocks, coherent_blocks (1 + block index; cleared to 0 beforehand), dispatch
//        (the shade_grid buffer, named for grow_grid: the two grids and list lengths at
//        GRID_PIXELS and GRID_COHERENT).
#import types
#import dispatch
#import color
#import grids
#import outputs

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> vis: array<vec2u>;
@group(0) @binding(2) var<storage, read_write> pixel_blocks: array<u32>;
@group(0) @binding(3) var<storage, read_write> dispatch: array<atomic<u32>>;
@group(0) @binding(4) var<storage, read_write> out_color: array<u32>;
@group(0) @binding(5) var<storage, read_write> out_linear: array<vec4f>;
@group(0) @binding(6) var<storage, read_write> out_depth: array<f32>;
@group(0) @binding(7) var<storage, read_write> out_normal: array<f32>;
@group(0) @binding(8) var<storage, read_write> out_ids: array<vec2i>;
@group(0) @binding(9) var<storage, read_write> coherent_blocks: array<u32>;

// Append block b to the coherent list or the pixel list, growing its grid.
fn list_block(b: u32, coherent_block: bool) {
    let grid = select(GRID_PIXELS, GRID_COHERENT, coherent_block);
    let k = atomicAdd(&dispatch[grid + 3u], 1u);
    if (coherent_block) {
        coherent_blocks[k] = b + 1u;
    } else {
        pixel_blocks[k] = b + 1u;
    }
    let per_group = select(SHADE_WG / SHADE_BLOCK, SHADE_WG, coherent_block);
    if (k % per_group == 0u) {
        grow_grid(grid, k / per_group + 1u);
    }
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(num_workgroups) nwg: vec3u) {
    let b = linear_index(gid, nwg);
    if (b >= row_blocks() * frame.size.y) {
        return;
    }
    let origin = block_origin(b);
    let x0 = origin.x;
    let y = origin.y;
    let x1 = min(x0 + SHADE_BLOCK, frame.size.x);
    var covered = false;
    var one = true;         // every covered pixel shows the same triangle
    var first = 0u;
    for (var x = x0; x < x1; x++) {
        let p = y * frame.size.x + x;
        let key = vis[p];
        if (key.y == 0u) {
            write_background(p);
        } else {
            one = one && (!covered || key.x == first);
            covered = true;
            first = key.x;
        }
    }
    if (covered) {
        list_block(b, one);
    }
}
