// Linear invocation index for 1-D work laid out on a 2-D grid of 64-wide workgroups
// (the host splits counts above 65,535 workgroups into rows).
fn linear_index(gid: vec3u, nwg: vec3u) -> u32 {
    return gid.x + gid.y * nwg.x * 64u;
}

// Where each indirect grid (x, y, z words) lives in the dispatch buffer.
const DISPATCH_BIN_SCATTER: u32 = 0u;   // written by bin_scan
const DISPATCH_RASTER_TILE: u32 = 3u;   // written by bin_scan
const DISPATCH_BIN_COUNT: u32 = 6u;     // grown by setup and clip as they add records
const DISPATCH_CLIP: u32 = 9u;          // grown by setup as it fills the clip list
