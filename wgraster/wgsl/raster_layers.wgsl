// raster_layers: the tile raster of the LAYERED triangles (mask and blend materials), one
// workgroup of TILE x TILE threads per non-empty tile, one thread per pixel, which walks the
// tile's list and owns its pixel's words (plain loads and stores, no atomics).
//
// Camera view: keeps, per pixel and round, the LAYER_SLOTS nearest fragments that lie in
// front of the opaque surface (the visibility key at the pixel centre: vis) and behind the
// pixel's limit (the farthest fragment of the previous round; FIRST_ROUND: none), sorted
// nearest first as (~depth << 32 | ~id) keys, and counts every such fragment. Chunks of one
// round merge into the same slots. composite shades and composites the kept fragments and
// sets the limit of the next round, so every fragment is composited once, however many a
// pixel has (rounds = ceil(most fragments at a pixel / LAYER_SLOTS)).
// Reads: frame, records, tile_offset, tile_count, tile_fill, tile_wide, tile_queue,
//        tile_list, status, vis (the opaque keys: layer 0), layer_limit; layers and
//        layer_count from the round's earlier chunks.
// Writes: layers (LAYER_SLOTS keys per pixel, nearest first), layer_count.
//
// DEPTH_ONLY (a shadow map, mask materials): each texel keeps the nearest fragment whose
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
@group(0) @binding(30) var<storage, read> tile_list: array<u32>;
@group(0) @binding(31) var<storage, read> status: array<u32>;
#ifdef DEPTH_ONLY
@group(0) @binding(32) var<storage, read_write> depth_target: array<u32>;
#else
@group(0) @binding(32) var<storage, read> vis: array<u32>;
@group(0) @binding(33) var<storage, read_write> layers: array<vec2u>;
@group(0) @binding(34) var<storage, read_write> layer_count: array<u32>;
@group(0) @binding(35) var<storage, read> layer_limit: array<vec2u>;
#endif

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

#ifndef DEPTH_ONLY
fn key64(k: vec2u) -> u64 {
    return (u64(k.y) << 32u) | u64(k.x);
}

fn key_words(k: u64) -> vec2u {
    return vec2u(u32(k & 0xfffffffflu), u32(k >> 32u));
}

// A pixel's LAYER_SLOTS keys, in descending order (nearest first; 0: empty), as scalars that
// can stay in registers (an array indexed at run time would live in memory).
const_assert LAYER_SLOTS == 8u;
struct Slots {
    k0: u64,
    k1: u64,
    k2: u64,
    k3: u64,
    k4: u64,
    k5: u64,
    k6: u64,
    k7: u64,
}

// Insert key k (the key pushed off the end is dropped: the pixel's count says a later round
// takes it). Only keys nearer than the last slot's get here.
fn insert(s: ptr<function, Slots>, k: u64) {
    var x = k;
    var a = (*s).k0;
    (*s).k0 = max(a, x);
    x = min(a, x);
    a = (*s).k1;
    (*s).k1 = max(a, x);
    x = min(a, x);
    a = (*s).k2;
    (*s).k2 = max(a, x);
    x = min(a, x);
    a = (*s).k3;
    (*s).k3 = max(a, x);
    x = min(a, x);
    a = (*s).k4;
    (*s).k4 = max(a, x);
    x = min(a, x);
    a = (*s).k5;
    (*s).k5 = max(a, x);
    x = min(a, x);
    a = (*s).k6;
    (*s).k6 = max(a, x);
    x = min(a, x);
    (*s).k7 = max((*s).k7, x);
}

fn slot_key(base: u32, i: u32, count: u32) -> u64 {
    return select(0lu, key64(layers[base + i]), count > i);
}

// A pixel's slots from its first `count` words (the rest empty), and back.
fn load_slots(base: u32, count: u32) -> Slots {
    return Slots(slot_key(base, 0u, count), slot_key(base, 1u, count), slot_key(base, 2u, count),
                 slot_key(base, 3u, count), slot_key(base, 4u, count), slot_key(base, 5u, count),
                 slot_key(base, 6u, count), slot_key(base, 7u, count));
}

fn store_slots(base: u32, s: Slots) {
    layers[base] = key_words(s.k0);
    layers[base + 1u] = key_words(s.k1);
    layers[base + 2u] = key_words(s.k2);
    layers[base + 3u] = key_words(s.k3);
    layers[base + 4u] = key_words(s.k4);
    layers[base + 5u] = key_words(s.k5);
    layers[base + 6u] = key_words(s.k6);
    layers[base + 7u] = key_words(s.k7);
}

// The smallest depth key any fragment of t can have (its farthest vertex's, less a margin for
// the rounding of interpolated depths).
fn farthest_key(t: RasterTri) -> u32 {
    let k = depth_key(max(max(t.z.x, t.z.y), t.z.z));
    return k - min(k, 64u);
}
#endif

#ifdef DEPTH_ONLY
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
#else
// Count t's fragment at pixel (x, y) and insert it into the slots if it lies between the
// opaque surface's depth key and the round's limit.
// (bound: the largest depth key of the tile's limits; a triangle nearer than that everywhere
// was composited in an earlier round, at every pixel of the tile.)
fn consider(t: RasterTri, x: i32, y: i32, opaque: u32, limit: u64, bound: u32,
            s: ptr<function, Slots>, count: ptr<function, u32>) {
    if (farthest_key(t) <= bound && in_bbox(t, x, y)) {
        let f = fragment(t, pixel_centre(x, y));
        let dk = depth_key(f.depth);
        let key = (u64(dk) << 32u) | u64(~t.id);
        if (f.inside && dk > opaque && key < limit) {
            *count += 1u;
            if (key > (*s).k7) {
                insert(s, key);
            }
        }
    }
}
#endif

#ifndef DEPTH_ONLY
var<workgroup> bound_key: atomic<u32>;
#endif

// The tile's narrow entries, then its wide ones (the two ends of its list space).
@compute @workgroup_size(TILE, TILE)
fn main(@builtin(workgroup_id) wid: vec3u, @builtin(local_invocation_id) lid: vec3u,
        @builtin(num_workgroups) nwg: vec3u) {
    let k = workgroup_index(wid, nwg);
#ifdef DEPTH_ONLY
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
#else
    frame = frame_uniform;
    if (k >= status[STATUS_TILES]) {
        return;
    }
    let tile = tile_queue[k];
    let x = i32((tile % frame.tiles.x) * TILE + lid.x);
    let y = i32((tile / frame.tiles.x) * TILE + lid.y);
    let live = x < i32(frame.size.x) && y < i32(frame.size.y);
    let p = select(0u, u32(y) * frame.size.x + u32(x), live);
    let opaque = vis[2u * p + 1u];          // ~depth of the opaque surface (0: background)
#ifdef FIRST_ROUND
    let limit = 0xfffffffffffffffflu;
    let bound = 0xffffffffu;
#else
    let limit = select(0lu, ~key64(layer_limit[p]), live);
    if (all(lid.xy == vec2u(0u))) {
        atomicStore(&bound_key, 0u);
    }
    workgroupBarrier();
    atomicMax(&bound_key, u32(limit >> 32u));
    let bound = workgroupUniformLoad(&bound_key);
    if (bound == 0u) {
        return;                             // every fragment of the tile is composited
    }
#endif
    if (limit == 0lu) {
        return;                             // every fragment of this pixel is composited
    }
    let first = tile_offset[tile];
    let end = first + tile_count[tile];
    let count0 = layer_count[p];
    var count = count0;
    let base = p * LAYER_SLOTS;
    var s = Slots(0lu, 0lu, 0lu, 0lu, 0lu, 0lu, 0lu, 0lu);
    if (count0 != 0u) {
        s = load_slots(base, count0);
    }
    for (var j = first; j < first + tile_fill[tile]; j++) {
        consider(records[tile_list[j]], x, y, opaque, limit, bound, &s, &count);
    }
    for (var j = end - tile_wide[tile]; j < end; j++) {
        consider(records[tile_list[j]], x, y, opaque, limit, bound, &s, &count);
    }
    if (count != count0) {
        layer_count[p] = count;
        store_slots(base, s);
    }
#endif
}
