// bin_count: one thread per large-triangle record of the chunk (grid sized by setup and
// clip): counts the record into every tile it overlaps and, where it covers a whole tile,
// offers itself as that tile's occluder (tiles.wgsl). Kept out of setup, whose SIMD lanes
// mostly rasterize small triangles: a CPU backend would run this loop for all of them.
// NO_OCCLUSION_CULLING (Renderer(occlusion_culling=False)) offers no occluders, so
// bin_scatter keeps every entry.
// Reads: frame, records, status, tile_occluder. Writes: tile_count, tile_occluder.
#import types
#import dispatch
#import fixed
#import tiles

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> records: array<RasterTri>;
@group(0) @binding(2) var<storage, read_write> tile_count: array<atomic<u32>>;
@group(0) @binding(3) var<storage, read_write> tile_occluder: array<atomic<u32>>;
@group(0) @binding(4) var<storage, read> status: array<u32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(num_workgroups) nwg: vec3u) {
    let r = linear_index(gid, nwg);
    if (r >= min(status[STATUS_RECORDS], frame.record_capacity)) {
        return;
    }
    let t = records[r];
    let tb = tile_range(t.bbox);
    for (var ty = tb.y; ty <= tb.w; ty++) {
        for (var tx = tb.x; tx <= tb.z; tx++) {
            let cov = tile_coverage(t, tx, ty);
            let tile = u32(ty) * frame.tiles.x + u32(tx);
            if ((cov.flags & TILE_OVERLAP) != 0u) {
                atomicAdd(&tile_count[tile], 1u);
            }
#ifndef NO_OCCLUSION_CULLING
            let key = occluder_key(cov);
            if ((cov.flags & TILE_COVERED) != 0u && key > atomicLoad(&tile_occluder[tile])) {
                atomicMax(&tile_occluder[tile], key);
            }
#endif
        }
    }
}
