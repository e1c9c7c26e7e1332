// raster_layers: the tile raster of the LAYERED triangles (mask and blend materials), one
// workgroup per non-empty tile; each pixel has one writer (plain loads and stores, no
// atomics).
//
// Camera view: TILE threads, one per column of the tile (as raster_tile: a list entry's
// fetch, bbox test and edge set-up are made once per 16 pixels, its edge functions stepped
// down the rows by additions). Keeps, per pixel and round, the LAYER_SLOTS nearest fragments
// that lie in front of the opaque surface (the visibility key at the pixel centre: vis) and
// behind the pixel's limit (the farthest fragment of the previous round; FIRST_ROUND: none),
// sorted nearest first as (~depth << 32 | ~id) keys. The first round counts every such
// fragment (composite turns the count into the fragments left, layer_left); a later round
// counts those it meets and stops where the rest cannot matter (walk_range). Chunks of one
// round merge into the same slots. composite shades and composites the kept fragments and
// sets the limit of the next round, so every fragment is composited once, however many a
// pixel has (rounds = ceil(most fragments at a pixel / LAYER_SLOTS)).
// Reads: frame, records, tile_offset, tile_count, tile_fill, tile_wide, tile_queue,
//        status, vis (the opaque keys: layer 0), layer_limit, layer_left (after the first
//        round); layers and layer_count from the round's earlier chunks; tile_list and
//        tile_reach (after the round that sorted them).
// Writes: layers (LAYER_SLOTS keys per pixel, nearest first), layer_count; SORT: tile_list
//         (each tile's ranges sorted nearest first) and tile_reach (each entry's depth keys
//         in its tile).
//
// DEPTH_ONLY (a shadow map, mask materials): TILE x TILE threads, one per texel; each keeps the nearest fragment whose
// alpha (shared/shading.wgsl's surface_alpha, through the shadow view's rays) is at least
// its material's cutoff, over what the opaque casters left in the map.
// Reads: what shared/shading.wgsl declares, the tile lists as above.
// Writes: depth_target (the view's shadow map).
#import types
#import dispatch
#import fixed
#ifdef DEPTH_ONLY
#import shading
#else
@group(0) @binding(0) var<uniform> frame_uniform: Frame;
var<private> frame: Frame;
#endif

@group(0) @binding(24) var<storage, read> records: array<RasterTri>;
@group(0) @binding(25) var<storage, read> tile_offset: array<u32>;
@group(0) @binding(26) var<storage, read> tile_count: array<u32>;
@group(0) @binding(27) var<storage, read> tile_fill: array<u32>;
@group(0) @binding(28) var<storage, read> tile_wide: array<u32>;
@group(0) @binding(29) var<storage, read> tile_queue: array<u32>;
#ifdef DEPTH_ONLY
@group(0) @binding(30) var<storage, read> tile_list: array<u32>;
#else
@group(0) @binding(30) var<storage, read_write> tile_list: array<u32>;      // SORT: sorted in place
#endif
@group(0) @binding(31) var<storage, read> status: array<u32>;
#ifdef DEPTH_ONLY
@group(0) @binding(32) var<storage, read_write> depth_target: array<u32>;
#else
@group(0) @binding(32) var<storage, read> vis: array<u32>;
@group(0) @binding(33) var<storage, read_write> layers: array<vec4u>;       // two keys each
@group(0) @binding(34) var<storage, read_write> layer_count: array<u32>;
@group(0) @binding(35) var<storage, read> layer_limit: array<vec2u>;
@group(0) @binding(38) var<storage, read> layer_left: array<u32>;
@group(0) @binding(39) var<storage, read_write> tile_reach: array<vec2u>;
#endif

#ifdef DEPTH_ONLY
// A fragment of triangle t at pixel centre p (1/256 px): whether it covers p, and its depth.
struct Fragment {
    inside: bool,
    depth: f32,
}

fn fragment(t: RasterTri, p: vec2i) -> Fragment {
    let e0 = edge(t.v1, t.v2, p);
    let e1 = edge(t.v2, t.v0, p);
    let e2 = edge(t.v0, t.v1, p);
    let inside = e0 >= edge_bias(t.v1, t.v2) && e1 >= edge_bias(t.v2, t.v0) && e2 >= edge_bias(t.v0, t.v1);
    let d = depth_at(f32(e1), f32(e2), t.z);
    return Fragment(inside && d <= 1.0, d);
}

fn in_bbox(t: RasterTri, x: i32, y: i32) -> bool {
    return x >= t.bbox.x && x <= t.bbox.z && y >= t.bbox.y && y <= t.bbox.w;
}

// The nearer of `nearest` and t's fragment at pixel (x, y) where t's alpha passes its cutoff.
fn cutout(t: RasterTri, x: i32, y: i32, ndc: vec2f, nearest: u32) -> u32 {
    if (in_bbox(t, x, y)) {
        let f = fragment(t, pixel_centre(x, y));
        let dk = depth_key(f.depth);
        if (f.inside && dk > nearest) {
            let tri = load_triangle(t.id);
            if (surface_alpha(tri, ndc) >= materials[tri.mi].alpha_cutoff) {
                return dk;
            }
        }
    }
    return nearest;
}

@compute @workgroup_size(TILE, TILE)
fn main(@builtin(workgroup_id) wid: vec3u, @builtin(local_invocation_id) lid: vec3u,
        @builtin(num_workgroups) nwg: vec3u) {
    let k = workgroup_index(wid, nwg);
    load_constants();
    if (k >= status[STATUS_TILES]) {
        return;
    }
    let tile = tile_queue[k];
    let x = i32((tile % frame.tiles.x) * TILE + lid.x);
    let y = i32((tile / frame.tiles.x) * TILE + lid.y);
    if (x >= i32(frame.size.x) || y >= i32(frame.size.y)) {
        return;
    }
    let p = u32(y) * frame.size.x + u32(x);
    let first = tile_offset[tile];
    let end = first + tile_count[tile];
    var nearest = depth_target[p];
    let ndc = pixel_ndc(vec2f(f32(x), f32(y)) + 0.5);
    for (var j = first; j < first + tile_fill[tile]; j++) {
        nearest = cutout(records[tile_list[j]], x, y, ndc, nearest);
    }
    for (var j = end - tile_wide[tile]; j < end; j++) {
        nearest = cutout(records[tile_list[j]], x, y, ndc, nearest);
    }
    depth_target[p] = nearest;
}
#else
fn key64(k: vec2u) -> u64 {
    return (u64(k.y) << 32u) | u64(k.x);
}

fn key_words(k: u64) -> vec2u {
    return vec2u(u32(k & 0xfffffffflu), u32(k >> 32u));
}

// The depth keys t's fragments can have at the pixels of the tile from pixel (x0, y0): its
// depth is affine over the tile, so it lies between its values at the four corner pixels,
// and between its vertices' depths; (nearest key + margin, farthest key - margin).
fn tile_keys(t: RasterTri, x0: i32, y0: i32) -> vec2u {
    var lo = 1e30;
    var hi = -1e30;
    for (var i = 0; i < 4; i++) {
        let p = pixel_centre(x0 + (i & 1) * i32(TILE - 1u), y0 + (i >> 1u) * i32(TILE - 1u));
        let d = depth_at(f32(edge(t.v2, t.v0, p)), f32(edge(t.v0, t.v1, p)), t.z);
        lo = min(lo, d);
        hi = max(hi, d);
    }
    let near = depth_key(max(lo, min(min(t.z.x, t.z.y), t.z.z)));
    let far = depth_key(min(hi, max(max(t.z.x, t.z.y), t.z.z)));
    return vec2u(near + min(~near, 64u), far - min(far, 64u));
}

// The tile's pixels' slots: pixel (column c, row r) of the tile keeps LAYER_SLOTS keys from
// slot_base(c, r), in descending order (nearest first): the first min(count, LAYER_SLOTS)
// hold keys, the others anything but the last, which is 0 until all are full. In workgroup
// memory: 16 pixels' slots per thread would not stay in registers, and this is the thread's
// own part.
var<workgroup> slots: array<u64, TILE * TILE * LAYER_SLOTS>;
const_assert LAYER_SLOTS % 2u == 0u;        // layers are loaded and stored in pairs
var<workgroup> bound_key: atomic<u32>;

fn slot_base(c: u32, r: u32) -> u32 {
    return (r * TILE + c) * LAYER_SLOTS;
}

// Insert key k into the `fill` keys of the pixel whose slots start at b (with all LAYER_SLOTS
// filled, the farthest is dropped: the pixel's count says a later round takes it), from the
// far end: the walk goes near to far where it can, so most keys land at the end at the cost of
// one comparison (shifting every slot from the front costs a CPU backend far more).
fn insert(b: u32, k: u64, fill: u32) {
    var i = min(fill, LAYER_SLOTS - 1u);
    while (i > 0u && slots[b + i - 1u] < k) {
        slots[b + i] = slots[b + i - 1u];
        i--;
    }
    slots[b + i] = k;
}

// Per row of the thread's column: the opaque surface's depth key, the round's limit (0: the
// pixel is done or outside the image), the fragments counted and (after the first round)
// those left behind the limit (composite's layer_left).
var<private> opaque: array<u32, TILE>;
var<private> limit: array<u64, TILE>;
var<private> count: array<u32, TILE>;
var<private> left: array<u32, TILE>;
// After the first round: the live rows that have met fewer than min(left, LAYER_SLOTS)
// fragments (while any has, nothing can be skipped: settled_key is 0, and not computed).
var<private> unfilled: u32;

// Count t's fragments down column x (rows from y0) that lie between the opaque surface and the
// round's limit, and insert those nearer than the pixel's last slot; whether any was.
fn walk(t: RasterTri, x: i32, y0: i32, c: u32) -> bool {
    if (x < t.bbox.x || x > t.bbox.z) {
        return false;
    }
    var inserted = false;
    let p0 = pixel_centre(x, y0);
    var e = vec3<i64>(edge(t.v1, t.v2, p0), edge(t.v2, t.v0, p0), edge(t.v0, t.v1, p0));
    let st = 256li * vec3<i64>(i64(t.v2.x - t.v1.x), i64(t.v0.x - t.v2.x), i64(t.v1.x - t.v0.x));
    let b = vec3<i64>(edge_bias(t.v1, t.v2), edge_bias(t.v2, t.v0), edge_bias(t.v0, t.v1));
    let ik = u64(~t.id);
    let r0 = u32(max(t.bbox.y - y0, 0));
    let r1 = u32(min(t.bbox.w - y0, i32(TILE) - 1));
    e += i64(r0) * st;
    for (var r = r0; r <= r1; r++) {
        if (all(e >= b)) {
            let d = depth_at(f32(e.y), f32(e.z), t.z);
            let dk = depth_key(d);
            let key = (u64(dk) << 32u) | ik;
            if (d <= 1.0 && dk > opaque[r] && key < limit[r]) {
                let sb = slot_base(c, r);
                if (key > slots[sb + LAYER_SLOTS - 1u]) {
                    insert(sb, key, count[r]);
                    inserted = true;
                }
                count[r] += 1u;
#ifndef FIRST_ROUND
                if (count[r] == min(left[r], LAYER_SLOTS)) {
                    unfilled -= 1u;
                }
#endif
            }
        }
        e += st;
    }
    return inserted;
}

// After the first round, the smallest key a later list entry must beat for the column to need
// it (0: none can be skipped). A row is settled once it holds all the fragments it has left
// (at most LAYER_SLOTS), or its slots are full, when only a key nearer than its last one
// would change them; a done row settles nothing.
fn settled_key(c: u32) -> u64 {
    var need = 0xfffffffffffffffflu;
    for (var r = 0u; r < TILE; r++) {
        if (limit[r] != 0lu && count[r] < left[r]) {
            need = min(need, select(0lu, slots[slot_base(c, r) + LAYER_SLOTS - 1u], count[r] >= LAYER_SLOTS));
        }
    }
    return need;
}

// SORT (the round after the binning): the tile_keys of each of the n entries from `first` into
// tile_reach, every thread a share; then the entries sorted nearest key first, in place with
// their keys, by a bitonic network (a list of n entries padded to a power of two with
// entries farther than any, whose compare-exchanges are skipped), every thread a share of
// each stage. The walk then meets the fragments near to far where the list allows, so most
// insertions land at a pixel's last slot, and after the first round a column can stop once
// the next entry's nearest key cannot reach its slots. The order changes nothing but the
// time: each pixel keeps its nearest keys whatever the order.
fn entry_keys(first: u32, n: u32, x0: i32, y0: i32, c: u32) {
    for (var i = c; i < n; i += TILE) {
        tile_reach[first + i] = tile_keys(records[tile_list[first + i]], x0, y0);
    }
}

// Entries a < b of tile_list in order: the one with the nearer key first.
fn exchange(a: u32, b: u32) {
    let ka = tile_reach[a];
    let kb = tile_reach[b];
    if (kb.x > ka.x) {
        tile_reach[a] = kb;
        tile_reach[b] = ka;
        let la = tile_list[a];
        tile_list[a] = tile_list[b];
        tile_list[b] = la;
    }
}

fn sort_entries(first: u32, n: u32, c: u32) {
    var size = 1u;
    while (size < n) {
        size <<= 1u;
    }
    for (var k = 2u; k <= size; k <<= 1u) {
        let half = k >> 1u;
        for (var i = c; i < (size >> 1u); i += TILE) {
            let a = (i / half) * k + i % half;
            let b = (i / half) * k + k - 1u - i % half;
            if (b < n) {
                exchange(first + a, first + b);
            }
        }
        storageBarrier();
        for (var h = k >> 2u; h > 0u; h >>= 1u) {
            for (var i = c; i < (size >> 1u); i += TILE) {
                let a = (i / h) * 2u * h + i % h;
                if (a + h < n) {
                    exchange(first + a, first + a + h);
                }
            }
            storageBarrier();
        }
    }
}

// The n list entries from `first`, nearest key first (SORT). After the first round, those
// every pixel of the tile has composited are skipped (their farthest key in the tile is nearer
// than every pixel's limit: `bound`), and the walk stops once the next entry's nearest key is
// farther than what the column still needs (settled_key).
fn walk_range(first: u32, n: u32, x: i32, y0: i32, c: u32, bound: u32) {
#ifdef FIRST_ROUND
    for (var j = first; j < first + n; j++) {
        walk(records[tile_list[j]], x, y0, c);
    }
#else
    // the skipped entries at the start in a loop of their own: on a CPU backend a loop around
    // walk() costs several times as much per entry, even where it is not called
    var j = first;
    while (j < first + n && tile_reach[j].y > bound) {
        j++;
    }
    var need = select(0lu, settled_key(c), unfilled == 0u);
    for (; j < first + n; j++) {
        let keys = tile_reach[j];
        if (((u64(keys.x) << 32u) | 0xfffffffflu) <= need) {
            return;                         // no entry left can change the column's slots
        }
        if (keys.y <= bound && walk(records[tile_list[j]], x, y0, c) && unfilled == 0u) {
            need = settled_key(c);
        }
    }
#endif
}

// The tile's narrow entries, then its wide ones (the two ends of its list space).
@compute @workgroup_size(TILE)
fn main(@builtin(workgroup_id) wid: vec3u, @builtin(local_invocation_index) c: u32,
        @builtin(num_workgroups) nwg: vec3u) {
    frame = frame_uniform;
    let k = workgroup_index(wid, nwg);
    if (k >= status[STATUS_TILES]) {
        return;
    }
    let tile = tile_queue[k];
    let x = i32((tile % frame.tiles.x) * TILE + c);
    let y0 = i32((tile / frame.tiles.x) * TILE);
    if (c == 0u) {
        atomicStore(&bound_key, 0u);
    }
    var live = 0u;
    var far = 0u;
    unfilled = 0u;
    for (var r = 0u; r < TILE; r++) {
        let y = y0 + i32(r);
        let inside = x < i32(frame.size.x) && y < i32(frame.size.y);
        let p = select(0u, u32(y) * frame.size.x + u32(x), inside);
        opaque[r] = vis[2u * p + 1u];
#ifdef FIRST_ROUND
        limit[r] = select(0lu, 0xfffffffffffffffflu, inside);
#else
        limit[r] = select(0lu, ~key64(layer_limit[p]), inside);
#endif
        count[r] = select(0u, layer_count[p], limit[r] != 0lu);
#ifndef FIRST_ROUND
        left[r] = select(0u, layer_left[p], limit[r] != 0lu);
        unfilled += select(0u, 1u, count[r] < min(left[r], LAYER_SLOTS));
#endif
        // an earlier chunk's keys, in pairs; the slots past the count are never read but for
        // the last one, which says whether they are all full (0: not)
        let sb = slot_base(c, r);
        for (var i = 0u; i < min(count[r], LAYER_SLOTS); i += 2u) {
            let pair = layers[(p * LAYER_SLOTS + i) / 2u];
            slots[sb + i] = key64(pair.xy);
            slots[sb + i + 1u] = key64(pair.zw);
        }
        if (count[r] < LAYER_SLOTS) {
            slots[sb + LAYER_SLOTS - 1u] = 0lu;
        }
        live += select(0u, 1u, limit[r] != 0lu);
        far = max(far, u32(limit[r] >> 32u));
    }
    workgroupBarrier();
    atomicMax(&bound_key, far);
    // the largest depth key of the tile's limits: a triangle nearer than that everywhere was
    // composited in an earlier round at every pixel of the tile
    let bound = workgroupUniformLoad(&bound_key);
    let first = tile_offset[tile];
    let end = first + tile_count[tile];
#ifdef SORT
    let x0 = x - i32(c);
    entry_keys(first, tile_fill[tile], x0, y0, c);
    entry_keys(end - tile_wide[tile], tile_wide[tile], x0, y0, c);
    storageBarrier();
    sort_entries(first, tile_fill[tile], c);
    sort_entries(end - tile_wide[tile], tile_wide[tile], c);
#endif
    if (live == 0u) {
        return;                             // every fragment of this column is composited
    }
    let count0 = count;
    walk_range(first, tile_fill[tile], x, y0, c, bound);
    walk_range(end - tile_wide[tile], tile_wide[tile], x, y0, c, bound);
    for (var r = 0u; r < TILE; r++) {
        if (count[r] != count0[r]) {
            let p = u32(y0 + i32(r)) * frame.size.x + u32(x);
            layer_count[p] = count[r];
            // every slot, in pairs (one store each: a CPU backend pays per store, not per
            // byte); those past the count hold stale keys that no pass uses
            let sb = slot_base(c, r);
            for (var i = 0u; i < LAYER_SLOTS; i += 2u) {
                layers[(p * LAYER_SLOTS + i) / 2u] = vec4u(key_words(slots[sb + i]), key_words(slots[sb + i + 1u]));
            }
        }
    }
}
#endif
