// Indirect grids grown on the GPU while a list fills: the thread that appends the first
// entry of a workgroup's worth of the list makes the grid (words at..at+2 of `dispatch`,
// which the including pass declares as array<atomic<u32>>) cover that workgroup, laid out
// by fold_grid.
#import dispatch

fn grow_grid(at: u32, groups: u32) {
    let g = fold_grid(groups);
    atomicMax(&dispatch[at], g.x);
    atomicMax(&dispatch[at + 1u], g.y);
    atomicMax(&dispatch[at + 2u], g.z);
}

// Entry k was appended to a list that its reader takes per_group entries per workgroup.
fn grow_for_entry(at: u32, k: u32, per_group: u32) {
    if (k % per_group == 0u) {
        grow_grid(at, k / per_group + 1u);
    }
}
