// bin_scatter: one thread per large-triangle record; appends the record index to the list
// of every tile it overlaps (same test as the count in bin_count) unless the tile's occluder
// hides it (tiles.wgsl; never with NO_OCCLUSION_CULLING): narrow triangles from the front
// of the tile's list space, wide ones (64-bit edge functions) from its back. Order inside a
// tile is free: raster_tile resolves by the (depth, id) key, which does not depend on order.
// Reads: frame, records, tile_offset, tile_count, tile_occluder, status.
// Writes: tile_fill, tile_wide (entries kept at the front / back), tile_list.
#import types
#import dispatch
#import fixed
#import tiles

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> records: array<RasterTri>;
@group(0) @binding(2) var<storage, read> tile_offset: array<u32>;
@group(0) @binding(3) var<storage, read_write> tile_fill: array<atomic<u32>>;
@group(0) @binding(4) var<storage, read_write> tile_list: array<u32>;
@group(0) @binding(5) var<storage, read> status: array<u32>;
@group(0) @binding(6) var<storage, read> tile_occluder: array<u32>;
@group(0) @binding(7) var<storage, read> tile_count: array<u32>;
@group(0) @binding(8) var<storage, read_write> tile_wide: array<atomic<u32>>;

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
            let tile = u32(ty) * frame.tiles.x + u32(tx);
            let cov = tile_coverage(t, tx, ty);
#ifdef NO_OCCLUSION_CULLING
            let keep = (cov.flags & TILE_OVERLAP) != 0u;
#else
            let keep = (cov.flags & TILE_OVERLAP) != 0u && !occluded(cov, tile_occluder[tile]);
#endif
            if (keep) {
                if (t.wide == 0u) {
                    tile_list[tile_offset[tile] + atomicAdd(&tile_fill[tile], 1u)] = r;
                } else {
                    let back = tile_offset[tile] + tile_count[tile] - 1u;
                    tile_list[back - atomicAdd(&tile_wide[tile], 1u)] = r;
                }
            }
        }
    }
}
