// Indirect grids grown on the GPU while a list fills: the thread that appends the first
// entry of a workgroup's worth of the list makes the grid (words at..at+2 of `dispatch`,
// which the including pass declares as array<atomic<u32>>) cover that workgroup, laid out
// as rows of at most 65,535 workgroups.
fn grow_grid(at: u32, groups: u32) {
    atomicMax(&dispatch[at], min(groups, 65535u));
    atomicMax(&dispatch[at + 1u], (groups + 65534u) / 65535u);
    atomicMax(&dispatch[at + 2u], 1u);
}
