// background: one thread per row block of SHADE_BLOCK pixels (outputs.wgsl). Writes the
// background outputs of its empty pixels and, when any pixel of the block holds geometry,
// appends the block to the list that shade runs over, growing shade's indirect grid.
// Reads: frame, vis. Writes: out_color and the requested AOVs (background pixels only),
//        blocks (1 + block index; cleared to 0 beforehand), dispatch (shade's grid; word 3
//        counts the list).
#import types
#import dispatch
#import color
#import grids
#import outputs

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> vis: array<vec2u>;
@group(0) @binding(2) var<storage, read_write> blocks: array<u32>;
@group(0) @binding(3) var<storage, read_write> dispatch: array<atomic<u32>>;
@group(0) @binding(4) var<storage, read_write> out_color: array<u32>;
@group(0) @binding(5) var<storage, read_write> out_linear: array<vec4f>;
@group(0) @binding(6) var<storage, read_write> out_depth: array<f32>;
@group(0) @binding(7) var<storage, read_write> out_normal: array<f32>;
@group(0) @binding(8) var<storage, read_write> out_ids: array<vec2i>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(num_workgroups) nwg: vec3u) {
    let b = linear_index(gid, nwg);
    let row_blocks = (frame.size.x + SHADE_BLOCK - 1u) / SHADE_BLOCK;
    if (b >= row_blocks * frame.size.y) {
        return;
    }
    let y = b / row_blocks;
    let x0 = (b % row_blocks) * SHADE_BLOCK;
    let x1 = min(x0 + SHADE_BLOCK, frame.size.x);
    var covered = false;
    for (var x = x0; x < x1; x++) {
        let p = y * frame.size.x + x;
        if (vis[p].y == 0u) {
            write_background(p);
        } else {
            covered = true;
        }
    }
    if (covered) {
        let k = atomicAdd(&dispatch[3], 1u);
        blocks[k] = b + 1u;
        let per_group = SHADE_WG / SHADE_BLOCK;
        if (k % per_group == 0u) {
            grow_grid(0u, k / per_group + 1u);
        }
    }
}
