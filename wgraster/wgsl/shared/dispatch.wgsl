const WG_LINEAR: u32 = 64u;     // workgroup size of the 1-D passes (plan.WG_LINEAR)

// A 1-D count of workgroups as a grid of rows of at most 65,535 (as plan.linear_grid).
fn fold_grid(groups: u32) -> vec3u {
    return vec3u(min(groups, 65535u), (groups + 65534u) / 65535u, 1u);
}

// Index of a workgroup in such a grid.
fn workgroup_index(wid: vec3u, nwg: vec3u) -> u32 {
    return wid.x + wid.y * nwg.x;
}

// Linear invocation index for 1-D work in such a grid of WG_LINEAR-wide workgroups.
fn linear_index(gid: vec3u, nwg: vec3u) -> u32 {
    return gid.x + gid.y * nwg.x * WG_LINEAR;
}

// Where each indirect grid (x, y, z words) lives in the dispatch buffer.
const DISPATCH_BIN_SCATTER: u32 = 0u;   // written by bin_scan
const DISPATCH_RASTER_TILE: u32 = 3u;   // written by bin_scan
const DISPATCH_BIN_COUNT: u32 = 6u;     // grown by setup and clip as they add records
const DISPATCH_CLIP: u32 = 9u;          // grown by setup as it fills the clip list
