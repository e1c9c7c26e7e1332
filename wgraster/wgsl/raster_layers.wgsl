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

// Insert key k into the slots, kept in descending key order (nearest first; 0: empty); the
// key pushed off the end is dropped (the pixel's count says a later round takes it).
fn insert(s: ptr<function, array<u64, LAYER_SLOTS>>, k: u64) {
    var x = k;
    for (var i = 0u; i < LAYER_SLOTS; i++) {
        let a = (*s)[i];
        (*s)[i] = max(a, x);
        x = min(a, x);
    }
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
fn consider(t: RasterTri, x: i32, y: i32, opaque: u32, limit: u64, s: ptr<function, array<u64, LAYER_SLOTS>>,
            count: ptr<function, u32>) {
    if (in_bbox(t, x, y)) {
        let f = fragment(t, pixel_centre(x, y));
        let dk = depth_key(f.depth);
        let key = (u64(dk) << 32u) | u64(~t.id);
        if (f.inside && dk > opaque && key < limit) {
            *count += 1u;
            insert(s, key);
        }
    }
}
#endif

// The tile's narrow entries, then its wide ones (the two ends of its list space).
@compute @workgroup_size(TILE, TILE)
fn main(@builtin(workgroup_id) wid: vec3u, @builtin(local_invocation_id) lid: vec3u,
        @builtin(num_workgroups) nwg: vec3u) {
#ifdef DEPTH_ONLY
    load_constants();
#else
    frame = frame_uniform;
#endif
    let k = workgroup_index(wid, nwg);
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
#ifdef DEPTH_ONLY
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
    let opaque = vis[2u * p + 1u];          // ~depth of the opaque surface (0: background)
#ifdef FIRST_ROUND
    let limit = 0xfffffffffffffffflu;
#else
    let limit = ~key64(layer_limit[p]);
    if (limit == 0lu) {
        return;                             // every fragment of this pixel is composited
    }
#endif
    let count0 = layer_count[p];
    var count = count0;
    var s = array<u64, LAYER_SLOTS>();
    let base = p * LAYER_SLOTS;
    for (var i = 0u; i < min(count0, LAYER_SLOTS); i++) {
        s[i] = key64(layers[base + i]);
    }
    for (var j = first; j < first + tile_fill[tile]; j++) {
        consider(records[tile_list[j]], x, y, opaque, limit, &s, &count);
    }
    for (var j = end - tile_wide[tile]; j < end; j++) {
        consider(records[tile_list[j]], x, y, opaque, limit, &s, &count);
    }
    if (count != count0) {
        layer_count[p] = count;
        for (var i = 0u; i < min(count, LAYER_SLOTS); i++) {
            layers[base + i] = key_words(s[i]);
        }
    }
#endif
}
