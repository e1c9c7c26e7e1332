// Linear invocation index for 1-D work laid out on a 2-D grid of 64-wide workgroups
// (the host splits counts above 65,535 workgroups into rows).
fn linear_index(gid: vec3u, nwg: vec3u) -> u32 {
    return gid.x + gid.y * nwg.x * 64u;
}
