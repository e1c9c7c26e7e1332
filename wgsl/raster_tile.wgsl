// raster_tile: one TILE x TILE workgroup per non-empty tile, one thread per pixel. Each
// thread walks its tile's list with plain register depth compares and makes a single
// visibility-buffer write at the end.
// Reads: frame, records, tile_offset, tile_count, tile_queue, tile_list, status.
// Writes: vis.
#import types
#import fixed
#import vis

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> records: array<RasterTri>;
@group(0) @binding(2) var<storage, read> tile_offset: array<u32>;
@group(0) @binding(3) var<storage, read> tile_count: array<u32>;
@group(0) @binding(4) var<storage, read> tile_queue: array<u32>;
@group(0) @binding(5) var<storage, read> tile_list: array<u32>;
@group(0) @binding(6) var<storage, read> status: array<u32>;

@compute @workgroup_size(16, 16)
fn main(@builtin(workgroup_id) wid: vec3u, @builtin(local_invocation_id) lid: vec3u,
        @builtin(num_workgroups) nwg: vec3u) {
    let k = wid.x + wid.y * nwg.x;
    if (k >= status[STATUS_TILES]) {
        return;
    }
    let tile = tile_queue[k];
    let x = i32((tile % frame.tiles.x) * TILE + lid.x);
    let y = i32((tile / frame.tiles.x) * TILE + lid.y);
    if (x >= i32(frame.size.x) || y >= i32(frame.size.y)) {
        return;
    }
    let p = pixel_centre(x, y);
    var best_d = 0u;
    var best_i = 0u;
    let first = tile_offset[tile];
    let last = first + tile_count[tile];
    for (var j = first; j < last; j++) {
        let t = records[tile_list[j]];
        if (x < t.bbox.x || x > t.bbox.z || y < t.bbox.y || y > t.bbox.w) {
            continue;
        }
        // 32-bit edge functions when the triangle is narrow enough to be exact, else 64-bit.
        var inside: bool;
        var e1: f32;
        var e2: f32;
        let ext = max(max(t.v0, t.v1), t.v2) - min(min(t.v0, t.v1), t.v2);
        if (max(ext.x, ext.y) <= NARROW_EXTENT) {
            let a0 = edge32(t.v1, t.v2, p);
            let a1 = edge32(t.v2, t.v0, p);
            let a2 = edge32(t.v0, t.v1, p);
            inside = a0 >= i32(edge_bias(t.v1, t.v2)) && a1 >= i32(edge_bias(t.v2, t.v0)) &&
                     a2 >= i32(edge_bias(t.v0, t.v1));
            e1 = f32(a1);
            e2 = f32(a2);
        } else {
            let a0 = edge(t.v1, t.v2, p);
            let a1 = edge(t.v2, t.v0, p);
            let a2 = edge(t.v0, t.v1, p);
            inside = a0 >= edge_bias(t.v1, t.v2) && a1 >= edge_bias(t.v2, t.v0) &&
                     a2 >= edge_bias(t.v0, t.v1);
            e1 = f32(a1);
            e2 = f32(a2);
        }
        if (!inside) {
            continue;
        }
        let d = depth_at(e1, e2, t.z);
        if (d > 1.0) {
            continue;
        }
        let dk = depth_key(d);
        let ik = ~t.id;
        if (dk > best_d || (dk == best_d && ik > best_i)) {
            best_d = dk;
            best_i = ik;
        }
    }
    if (best_d != 0u) {
        vis_write(u32(y) * frame.size.x + u32(x), best_d, best_i);
    }
}
