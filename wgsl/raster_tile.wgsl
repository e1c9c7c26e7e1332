// raster_tile: one workgroup per non-empty TILE x TILE tile. Each of its TILE x (TILE / 4)
// threads owns a vertical strip of 4 pixels, walks the tile's list once, evaluates the edge
// functions at its first pixel and steps them down the strip with additions, keeps the
// nearest (depth, id) per pixel in registers and makes one visibility write per pixel.
// Reads: frame, records, tile_offset, tile_fill (entries bin_scatter kept), tile_queue,
//        tile_list, status.
// Writes: vis.
#import types
#import fixed
#import vis

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> records: array<RasterTri>;
@group(0) @binding(2) var<storage, read> tile_offset: array<u32>;
@group(0) @binding(3) var<storage, read> tile_fill: array<u32>;
@group(0) @binding(4) var<storage, read> tile_queue: array<u32>;
@group(0) @binding(5) var<storage, read> tile_list: array<u32>;
@group(0) @binding(6) var<storage, read> status: array<u32>;

const STRIP: i32 = 4;

// Keep fragment (e1, e2 = unbiased edge values, inside = passes all biased tests) of t if it
// is nearer than the strip pixel's best so far.
fn keep(inside: bool, e1: f32, e2: f32, t: RasterTri, bd: ptr<function, u32>,
        bi: ptr<function, u32>) {
    if (inside) {
        let d = depth_at(e1, e2, t.z);
        let dk = depth_key(d);
        let ik = ~t.id;
        if (d <= 1.0 && (dk > *bd || (dk == *bd && ik > *bi))) {
            *bd = dk;
            *bi = ik;
        }
    }
}

@compute @workgroup_size(16, 4)
fn main(@builtin(workgroup_id) wid: vec3u, @builtin(local_invocation_id) lid: vec3u,
        @builtin(num_workgroups) nwg: vec3u) {
    let k = wid.x + wid.y * nwg.x;
    if (k >= status[STATUS_TILES]) {
        return;
    }
    let tile = tile_queue[k];
    let x = i32((tile % frame.tiles.x) * TILE + lid.x);
    let y0 = i32((tile / frame.tiles.x) * TILE + lid.y * u32(STRIP));
    if (x >= i32(frame.size.x) || y0 >= i32(frame.size.y)) {
        return;
    }
    let p = pixel_centre(x, y0);
    // nearest (depth key, id key) so far of the strip's 4 pixels
    var d0 = 0u; var d1 = 0u; var d2 = 0u; var d3 = 0u;
    var i0 = 0u; var i1 = 0u; var i2 = 0u; var i3 = 0u;
    let first = tile_offset[tile];
    let last = first + tile_fill[tile];
    for (var j = first; j < last; j++) {
        let t = records[tile_list[j]];
        if (x < t.bbox.x || x > t.bbox.z || y0 + STRIP <= t.bbox.y || y0 > t.bbox.w) {
            continue;
        }
        let b = vec3i(i32(edge_bias(t.v1, t.v2)), i32(edge_bias(t.v2, t.v0)), i32(edge_bias(t.v0, t.v1)));
        let ext = max(max(t.v0, t.v1), t.v2) - min(min(t.v0, t.v1), t.v2);
        // per strip row: inside (all biased edges >= 0) and the unbiased e1, e2 for depth;
        // 32-bit edge functions when the triangle is narrow enough to be exact, else 64-bit
        var inside: vec4<bool>;
        var e1: vec4f;
        var e2: vec4f;
        if (max(ext.x, ext.y) <= NARROW_EXTENT) {
            // change of each edge function a -> b from one pixel row to the next: 256 (b.x - a.x)
            let s = 256 * vec3i(t.v2.x - t.v1.x, t.v0.x - t.v2.x, t.v1.x - t.v0.x);
            let e = vec3i(edge32(t.v1, t.v2, p), edge32(t.v2, t.v0, p), edge32(t.v0, t.v1, p));
            inside = vec4<bool>(all(e >= b), all(e + s >= b), all(e + 2 * s >= b), all(e + 3 * s >= b));
            e1 = vec4f(vec4i(e.y, e.y + s.y, e.y + 2 * s.y, e.y + 3 * s.y));
            e2 = vec4f(vec4i(e.z, e.z + s.z, e.z + 2 * s.z, e.z + 3 * s.z));
        } else {
            let bb = vec3<i64>(i64(b.x), i64(b.y), i64(b.z));
            let s = 256li * vec3<i64>(i64(t.v2.x - t.v1.x), i64(t.v0.x - t.v2.x), i64(t.v1.x - t.v0.x));
            let e = vec3<i64>(edge(t.v1, t.v2, p), edge(t.v2, t.v0, p), edge(t.v0, t.v1, p));
            inside = vec4<bool>(all(e >= bb), all(e + s >= bb), all(e + 2li * s >= bb), all(e + 3li * s >= bb));
            e1 = vec4f(f32(e.y), f32(e.y + s.y), f32(e.y + 2li * s.y), f32(e.y + 3li * s.y));
            e2 = vec4f(f32(e.z), f32(e.z + s.z), f32(e.z + 2li * s.z), f32(e.z + 3li * s.z));
        }
        keep(inside.x, e1.x, e2.x, t, &d0, &i0);
        keep(inside.y, e1.y, e2.y, t, &d1, &i1);
        keep(inside.z, e1.z, e2.z, t, &d2, &i2);
        keep(inside.w, e1.w, e2.w, t, &d3, &i3);
    }
    let row = u32(y0) * frame.size.x + u32(x);
    let h = i32(frame.size.y);
    if (d0 != 0u) { vis_write(row, d0, i0); }
    if (d1 != 0u && y0 + 1 < h) { vis_write(row + frame.size.x, d1, i1); }
    if (d2 != 0u && y0 + 2 < h) { vis_write(row + 2u * frame.size.x, d2, i2); }
    if (d3 != 0u && y0 + 3 < h) { vis_write(row + 3u * frame.size.x, d3, i3); }
}
