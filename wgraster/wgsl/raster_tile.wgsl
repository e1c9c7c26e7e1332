// raster_tile: one workgroup per non-empty TILE x TILE tile. Each of its TILE threads owns a
// column of the tile, walks the tile's list once and, for each triangle whose bbox meets
// its column, evaluates the edge functions at the column's top and steps them down its 16
// rows (four 4-pixel strips) with additions; it keeps the nearest (depth, id) per pixel
// in registers and makes one visibility write per pixel (a plain store: no other thread of
// this dispatch writes that pixel). A whole column per thread amortizes the per-entry work
// (record fetch, bbox test, edge set-up) over 16 pixels, not the 4 of a strip per thread.
// A tile's list holds the narrow triangles (32-bit edge functions are exact) at its front
// and the wide ones at its back (bin_scatter), walked by two loops so that the 64-bit code,
// which a SIMD backend would run for every entry, runs only for wide ones.
// Reads: frame, records, tile_offset, tile_count (list space), tile_fill (narrow entries
//        kept), tile_wide (wide entries kept), tile_queue, tile_list, status.
// Writes: vis.
#import types
#import dispatch
#import fixed
#import vis

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> records: array<RasterTri>;
@group(0) @binding(2) var<storage, read> tile_offset: array<u32>;
@group(0) @binding(3) var<storage, read> tile_count: array<u32>;
@group(0) @binding(4) var<storage, read> tile_fill: array<u32>;
@group(0) @binding(5) var<storage, read> tile_wide: array<u32>;
@group(0) @binding(6) var<storage, read> tile_queue: array<u32>;
@group(0) @binding(7) var<storage, read> tile_list: array<u32>;
@group(0) @binding(8) var<storage, read> status: array<u32>;

const STRIP: i32 = 4;       // rows per strip; a column (TILE = 16 rows) is four strips
const_assert TILE == 4u * u32(STRIP);   // main writes the column's four strips out

// A triangle at the strip's 4 pixels: inside (all biased edges >= 0) and the unbiased edge
// values e1 = edge(v2, v0), e2 = edge(v0, v1) that give the depth.
struct Strip {
    inside: vec4<bool>,
    e1: vec4f,
    e2: vec4f,
}

fn biases(t: RasterTri) -> vec3i {
    return vec3i(i32(edge_bias(t.v1, t.v2)), i32(edge_bias(t.v2, t.v0)), i32(edge_bias(t.v0, t.v1)));
}

// A triangle's edge functions down a column: their values at the column's top pixel
// centre, their step per pixel row (256 (b.x - a.x)) and the top-left biases; a strip's
// values follow by additions (the edge functions are evaluated once per column, not per
// strip). Narrow triangles in 32 bits (exact over a tile: NARROW_EXTENT), wide ones in 64.
struct Column32 {
    e: vec3i,
    s: vec3i,
    b: vec3i,
}

struct Column64 {
    e: vec3<i64>,
    s: vec3<i64>,
    b: vec3<i64>,
}

fn narrow_column(t: RasterTri, p: vec2i) -> Column32 {
    return Column32(vec3i(edge32(t.v1, t.v2, p), edge32(t.v2, t.v0, p), edge32(t.v0, t.v1, p)),
                    256 * vec3i(t.v2.x - t.v1.x, t.v0.x - t.v2.x, t.v1.x - t.v0.x), biases(t));
}

fn wide_column(t: RasterTri, p: vec2i) -> Column64 {
    return Column64(vec3<i64>(edge(t.v1, t.v2, p), edge(t.v2, t.v0, p), edge(t.v0, t.v1, p)),
                    256li * vec3<i64>(i64(t.v2.x - t.v1.x), i64(t.v0.x - t.v2.x), i64(t.v1.x - t.v0.x)),
                    vec3<i64>(biases(t)));
}

// Strip k (rows 4k .. 4k + 3) of a column.
fn narrow_strip(c: Column32, k: i32) -> Strip {
    let s = c.s;
    let e = c.e + (STRIP * k) * s;
    let b = c.b;
    return Strip(vec4<bool>(all(e >= b), all(e + s >= b), all(e + 2 * s >= b), all(e + 3 * s >= b)),
                 vec4f(vec4i(e.y, e.y + s.y, e.y + 2 * s.y, e.y + 3 * s.y)),
                 vec4f(vec4i(e.z, e.z + s.z, e.z + 2 * s.z, e.z + 3 * s.z)));
}

fn wide_strip(c: Column64, k: i32) -> Strip {
    let s = c.s;
    let e = c.e + i64(STRIP * k) * s;
    let b = c.b;
    return Strip(vec4<bool>(all(e >= b), all(e + s >= b), all(e + 2li * s >= b), all(e + 3li * s >= b)),
                 vec4f(f32(e.y), f32(e.y + s.y), f32(e.y + 2li * s.y), f32(e.y + 3li * s.y)),
                 vec4f(f32(e.z), f32(e.z + s.z), f32(e.z + 2li * s.z), f32(e.z + 3li * s.z)));
}

// Keep the fragment of t at strip row r if it is nearer than the row's best so far
// (best[r] = (depth key, id key); ties go to the lower triangle id).
fn keep(s: Strip, r: i32, t: RasterTri, best: ptr<function, array<vec2u, 4>>) {
    if (s.inside[r]) {
        let d = depth_at(s.e1[r], s.e2[r], t.z);
        let dk = depth_key(d);
        let ik = ~t.id;
        if (d <= 1.0 && (dk > (*best)[r].x || (dk == (*best)[r].x && ik > (*best)[r].y))) {
            (*best)[r] = vec2u(dk, ik);
        }
    }
}

fn keep_strip(s: Strip, t: RasterTri, best: ptr<function, array<vec2u, 4>>) {
    keep(s, 0, t, best);
    keep(s, 1, t, best);
    keep(s, 2, t, best);
    keep(s, 3, t, best);
}

// Keep t's fragments in the column's four strips (s0..s3: narrow_strip or wide_strip).
fn keep_column(s0: Strip, s1: Strip, s2: Strip, s3: Strip, t: RasterTri,
               b0: ptr<function, array<vec2u, 4>>, b1: ptr<function, array<vec2u, 4>>,
               b2: ptr<function, array<vec2u, 4>>, b3: ptr<function, array<vec2u, 4>>) {
    keep_strip(s0, t, b0);
    keep_strip(s1, t, b1);
    keep_strip(s2, t, b2);
    keep_strip(s3, t, b3);
}

// Whether column x can meet t at all (its pixel bbox; the tile's rows always do, or it
// would not be on the tile's list).
fn in_column(t: RasterTri, x: i32) -> bool {
    return x >= t.bbox.x && x <= t.bbox.z;
}

// The visibility writes of the strip whose top pixel is (x, y), into the layer from key base.
fn write_strip(x: i32, y: i32, best: array<vec2u, 4>, base: u32) {
    for (var r = 0; r < STRIP; r++) {
        if (best[r].x != 0u && y + r < i32(frame.size.y)) {
            vis_write_owned(base + u32(y + r) * frame.size.x + u32(x), best[r].x, best[r].y);
        }
    }
}

// The column of tile `tile` that thread lid owns, in the visibility layer from key base whose
// vertices are moved by d (layer_shift; 0 at the pixel centres).
// (The four strips are written out rather than looped over: a loop with this body is not
// unrolled, and indexing the best arrays by its counter puts them in memory.)
fn raster_column(tile: u32, lid: u32, base: u32, d: vec2i) {
    let x = i32((tile % frame.tiles.x) * TILE + lid);
    let y0 = i32((tile / frame.tiles.x) * TILE);
    if (x >= i32(frame.size.x)) {
        return;
    }
    let p0 = pixel_centre(x, y0) + d;
    var b0 = array<vec2u, 4>();
    var b1 = array<vec2u, 4>();
    var b2 = array<vec2u, 4>();
    var b3 = array<vec2u, 4>();
    let first = tile_offset[tile];
    for (var j = first; j < first + tile_fill[tile]; j++) {
        let t = records[tile_list[j]];
        if (in_column(t, x)) {
            let c = narrow_column(t, p0);
            keep_column(narrow_strip(c, 0), narrow_strip(c, 1), narrow_strip(c, 2), narrow_strip(c, 3),
                        t, &b0, &b1, &b2, &b3);
        }
    }
    let end = first + tile_count[tile];
    for (var j = end - tile_wide[tile]; j < end; j++) {
        let t = records[tile_list[j]];
        if (in_column(t, x)) {
            let c = wide_column(t, p0);
            keep_column(wide_strip(c, 0), wide_strip(c, 1), wide_strip(c, 2), wide_strip(c, 3),
                        t, &b0, &b1, &b2, &b3);
        }
    }
    write_strip(x, y0, b0, base);
    write_strip(x, y0 + STRIP, b1, base);
    write_strip(x, y0 + 2 * STRIP, b2, base);
    write_strip(x, y0 + 3 * STRIP, b3, base);
}

// With SAMPLES, every layer of the visibility buffer in turn (the tile's list is walked once
// per layer; the records' bboxes hold every pixel any of whose samples they can cover).
@compute @workgroup_size(TILE)
fn main(@builtin(workgroup_id) wid: vec3u, @builtin(local_invocation_index) lid: u32,
        @builtin(num_workgroups) nwg: vec3u) {
    let k = workgroup_index(wid, nwg);
    if (k >= status[STATUS_TILES]) {
        return;
    }
    let tile = tile_queue[k];
#ifdef SAMPLES
    for (var l = 0u; l <= SAMPLES; l++) {
        raster_column(tile, lid, l * layer_keys(), layer_shift(l));
    }
#else
    raster_column(tile, lid, 0u, vec2i(0));
#endif
}
