// The visibility buffer: per pixel, the nearest fragment as (depth, triangle id). Both are
// stored inverted (~depth bits, ~id) so that a zero-filled buffer is "background" and
// atomicMax keeps the nearest fragment, ties going to the lowest triangle id.
//
// DEPTH_ONLY (shadow maps): 32-bit atomicMax of ~depth only.
// VIS64: one 64-bit atomicMax of (~depth << 32 | ~id).
// otherwise: two 32-bit words per pixel, [2p] = ~id, [2p + 1] = ~depth, written in two
// phases over the whole frame: PHASE_DEPTH keeps the nearest depth, then PHASE_ID keeps
// the lowest id among fragments at exactly that depth. Same bytes as VIS64.

#ifdef DEPTH_ONLY
// Shadow maps: one 32-bit ~depth per texel, no ids.
@group(1) @binding(0) var<storage, read_write> vis: array<atomic<u32>>;

fn vis_write(p: u32, dkey: u32, ikey: u32) {
    if (dkey > atomicLoad(&vis[p])) {
        atomicMax(&vis[p], dkey);
    }
}
#else
#ifdef VIS64
@group(1) @binding(0) var<storage, read_write> vis: array<atomic<u64>>;

fn vis_write(p: u32, dkey: u32, ikey: u32) {
    let key = (u64(dkey) << 32u) | u64(ikey);
    if (key > atomicLoad(&vis[p])) {
        atomicMax(&vis[p], key);
    }
}
#else
@group(1) @binding(0) var<storage, read_write> vis: array<atomic<u32>>;

fn vis_write(p: u32, dkey: u32, ikey: u32) {
#ifdef PHASE_DEPTH
    if (dkey > atomicLoad(&vis[2u * p + 1u])) {
        atomicMax(&vis[2u * p + 1u], dkey);
    }
#else
    if (dkey == atomicLoad(&vis[2u * p + 1u]) && ikey > atomicLoad(&vis[2u * p])) {
        atomicMax(&vis[2u * p], ikey);
    }
#endif
}
#endif
#endif
