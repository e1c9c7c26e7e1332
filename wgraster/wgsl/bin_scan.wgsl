// bin_scan: one workgroup. Exclusive prefix sum of the per-tile triangle counts (where each
// tile's list starts), the compacted list of non-empty tiles, the overflow check of the
// tile-list buffer, and the indirect dispatch sizes of bin_scatter and raster_tile.
// Reads: frame, tile_count, status. Writes: tile_offset, tile_queue, status, dispatch.
#import types
#import dispatch

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> tile_count: array<u32>;
@group(0) @binding(2) var<storage, read_write> tile_offset: array<u32>;
@group(0) @binding(3) var<storage, read_write> tile_queue: array<u32>;
@group(0) @binding(4) var<storage, read_write> status: array<atomic<u32>>;
@group(0) @binding(5) var<storage, read_write> dispatch: array<u32>;

const WG: u32 = 256u;
var<workgroup> sums: array<u32, WG>;
var<workgroup> busy: array<u32, WG>;

// 1-D workgroup count n laid out by fold_grid.
fn write_grid(at: u32, n: u32) {
    let g = fold_grid(n);
    dispatch[at] = g.x;
    dispatch[at + 1u] = g.y;
    dispatch[at + 2u] = g.z;
}

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) lid: u32) {
    let n = frame.num_tiles;
    let per = (n + WG - 1u) / WG;
    let first = min(lid * per, n);
    let last = min(first + per, n);
    var s = 0u;
    var c = 0u;
    for (var t = first; t < last; t++) {
        let k = tile_count[t];
        s += k;
        c += select(0u, 1u, k > 0u);
    }
    sums[lid] = s;
    busy[lid] = c;
    workgroupBarrier();
    for (var off = 1u; off < WG; off <<= 1u) {
        var a = 0u;
        var b = 0u;
        if (lid >= off) {
            a = sums[lid - off];
            b = busy[lid - off];
        }
        workgroupBarrier();
        sums[lid] += a;
        busy[lid] += b;
        workgroupBarrier();
    }
    var base = sums[lid] - s;
    var qbase = busy[lid] - c;
    for (var t = first; t < last; t++) {
        let k = tile_count[t];
        tile_offset[t] = base;
        base += k;
        if (k > 0u) {
            tile_queue[qbase] = t;
            qbase++;
        }
    }
    if (lid == WG - 1u) {
        let total = sums[WG - 1u];
        atomicMax(&status[STATUS_LIST_MAX], total);
        if (total > frame.list_capacity) {
            atomicOr(&status[STATUS_FLAGS], FAIL_LIST);
        }
        let ok = atomicLoad(&status[STATUS_FLAGS]) == 0u;
        let records = min(atomicLoad(&status[STATUS_RECORDS]), frame.record_capacity);
        let tiles = busy[WG - 1u];
        atomicStore(&status[STATUS_TILES], tiles);
        write_grid(DISPATCH_BIN_SCATTER, select(0u, (records + 63u) / 64u, ok));
        write_grid(DISPATCH_RASTER_TILE, select(0u, tiles, ok));
    }
}
