// edges: one thread per pixel of a frame rendered with several samples per pixel (or with the
// coverage output). A pixel whose samples (vis_samples, one layer per sample) all show the
// triangle of its centre (vis), or all show the background as its centre does, has its
// colour from shade or background already; every other pixel goes on the edge list, whose
// colour resolve computes from its samples.
// Reads: frame, vis, vis_samples (SAMPLES layers of arrayLength / SAMPLES keys; with one
//        sample it is vis itself).
// Writes: out_coverage (COVERAGE: the fraction of the pixel's samples that are covered),
//         edge_pixels (pixel indices), dispatch (the resolve_grid buffer: resolve's grid and,
//         at word 3, the list's length).
#import types
#import dispatch
#import grids

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> vis: array<vec2u>;
@group(0) @binding(2) var<storage, read> vis_samples: array<vec2u>;
@group(0) @binding(3) var<storage, read_write> out_coverage: array<f32>;
@group(0) @binding(4) var<storage, read_write> edge_pixels: array<u32>;
@group(0) @binding(5) var<storage, read_write> dispatch: array<atomic<u32>>;

override SAMPLES: u32;

@compute @workgroup_size(WG_LINEAR)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(num_workgroups) nwg: vec3u) {
    let p = linear_index(gid, nwg);
    if (p >= frame.size.x * frame.size.y) {
        return;
    }
    let layer = arrayLength(&vis_samples) / SAMPLES;
    let centre = vis[p];
    var covered = 0u;
    var same = true;
    for (var s = 0u; s < SAMPLES; s++) {
        let key = vis_samples[s * layer + p];
        covered += select(0u, 1u, key.y != 0u);
        same = same && (key.y != 0u) == (centre.y != 0u) && (key.y == 0u || key.x == centre.x);
    }
#ifdef COVERAGE
    out_coverage[p] = f32(covered) / f32(SAMPLES);
#endif
    if (!same) {
        let k = atomicAdd(&dispatch[3u], 1u);
        edge_pixels[k] = p;
        grow_for_entry(0u, k, WG_LINEAR);
    }
}
