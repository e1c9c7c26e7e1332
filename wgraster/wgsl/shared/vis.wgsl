// The visibility buffer: per pixel, the nearest fragment as (depth, triangle id). Both are
// stored inverted (~depth bits, ~id) so that a zero-filled buffer is "background" and
// atomicMax keeps the nearest fragment, ties going to the lowest triangle id (vis_write;
// raster_tile, whose pixels have one writer per dispatch, compares and stores instead:
// vis_write_owned).
//
// DEPTH_ONLY (shadow maps): 32-bit ~depth only.
// VIS64: one 64-bit word (~depth << 32 | ~id).
// otherwise: two 32-bit words per pixel, [2p] = ~id, [2p + 1] = ~depth, written in two
// phases over the whole frame: PHASE_DEPTH keeps the nearest depth, then PHASE_ID keeps
// the lowest id among fragments at exactly that depth. Same bytes as VIS64.

// SAMPLES=N (several samples per pixel): the buffer holds N + 1 layers of one key per pixel,
// layer_keys() apart: layer 0 at the pixel centres, layer 1 + s at sample s
// (sample_positions, pixels from the pixel's corner; samples.PATTERNS), each rasterized
// exactly as the pixel centres of vertices moved by layer_shift.

// Each mode defines the word a fragment writes (vis_slot), its value there (vis_value) and
// whether the fragment is nearer than what the pixel holds (vis_nearer); the writes below
// are the same text for all of them.
#ifdef DEPTH_ONLY
// Shadow maps: one 32-bit ~depth per texel, no ids.
@group(1) @binding(0) var<storage, read_write> vis: array<atomic<u32>>;

fn vis_slot(p: u32) -> u32 {
    return p;
}

fn vis_value(dkey: u32, ikey: u32) -> u32 {
    return dkey;
}

fn vis_nearer(p: u32, dkey: u32, ikey: u32) -> bool {
    return dkey > atomicLoad(&vis[p]);
}
#else
#ifdef VIS64
@group(1) @binding(0) var<storage, read_write> vis: array<atomic<u64>>;

fn vis_slot(p: u32) -> u32 {
    return p;
}

fn vis_value(dkey: u32, ikey: u32) -> u64 {
    return (u64(dkey) << 32u) | u64(ikey);
}

fn vis_nearer(p: u32, dkey: u32, ikey: u32) -> bool {
    return vis_value(dkey, ikey) > atomicLoad(&vis[p]);
}
#else
@group(1) @binding(0) var<storage, read_write> vis: array<atomic<u32>>;

#ifdef PHASE_DEPTH
fn vis_slot(p: u32) -> u32 {
    return 2u * p + 1u;
}

fn vis_value(dkey: u32, ikey: u32) -> u32 {
    return dkey;
}

fn vis_nearer(p: u32, dkey: u32, ikey: u32) -> bool {
    return dkey > atomicLoad(&vis[2u * p + 1u]);
}
#else
fn vis_slot(p: u32) -> u32 {
    return 2u * p;
}

fn vis_value(dkey: u32, ikey: u32) -> u32 {
    return ikey;
}

fn vis_nearer(p: u32, dkey: u32, ikey: u32) -> bool {
    return dkey == atomicLoad(&vis[2u * p + 1u]) && ikey > atomicLoad(&vis[2u * p]);
}
#endif
#endif
#endif

// Keep fragment (dkey, ikey) at pixel p if it is nearer; other invocations may write p at
// the same time (setup, clip: triangles overlap), hence atomicMax after the cheap check.
fn vis_write(p: u32, dkey: u32, ikey: u32) {
    if (vis_nearer(p, dkey, ikey)) {
        atomicMax(&vis[vis_slot(p)], vis_value(dkey, ikey));
    }
}

// The same for an invocation that is the only writer of p in its dispatch (raster_tile: a
// tile's pixels belong to one thread each): a plain store after the check, which a CPU
// backend makes far more cheaply than an atomic read-modify-write.
fn vis_write_owned(p: u32, dkey: u32, ikey: u32) {
    if (vis_nearer(p, dkey, ikey)) {
        atomicStore(&vis[vis_slot(p)], vis_value(dkey, ikey));
    }
}

#ifdef SAMPLES
override SAMPLES: u32;
@group(1) @binding(1) var<storage, read> sample_positions: array<vec2f>;

// Keys from one layer to the next (the buffer is bound whole).
fn layer_keys() -> u32 {
#ifdef VIS64
    return arrayLength(&vis) / (SAMPLES + 1u);
#else
    return arrayLength(&vis) / (2u * (SAMPLES + 1u));
#endif
}

// What layer l subtracts from snapped vertices (1/256 px) so that its pixel centres are
// its samples.
fn layer_shift(l: u32) -> vec2i {
    if (l == 0u) {
        return vec2i(0);
    }
    return vec2i(round(sample_positions[l - 1u] * SUBPIXEL)) - vec2i(128);
}
#endif
