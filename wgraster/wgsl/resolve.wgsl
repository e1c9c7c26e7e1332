// resolve: one thread per pixel on background's edge list, in a frame with several samples
// per pixel: the pixel's colour as the box filter of its samples in linear radiance. Each
// distinct triangle its samples show weighs by its share of the samples, with its radiance
// evaluated once: the pixel centre's triangle takes shade's radiance at the centre
// (out_linear), every other one is gathered and shaded where the view ray through the
// centroid of its samples meets its plane (inside the triangle, as the samples are). The
// background's samples weigh in the background colour by its alpha. The colour is stored
// straight (not premultiplied), and alpha is the covered share plus the background's alpha
// times the rest: the coverage over a transparent background, 1 over an opaque one. The AOVs
// stay those of the pixel centre.
// Reads: what shared/shading.wgsl declares, vis (the pixel centres), vis_samples (SAMPLES
//        layers of arrayLength / SAMPLES keys), sample_positions (each sample's position in
//        pixels from the pixel's corner), edge_pixels, lists (shade_grid: the edge list's
//        length at GRID_EDGES + 3), out_linear (the centre's radiance).
// Writes: out_color, out_linear of the listed pixels.
#import types
#import dispatch
#import shading
#import blocks

@group(0) @binding(1) var<storage, read> vis_samples: array<vec2u>;
@group(0) @binding(10) var<storage, read_write> out_color: array<u32>;
@group(0) @binding(11) var<storage, read_write> out_linear: array<vec4f>;
@group(0) @binding(12) var<storage, read> vis: array<vec2u>;
@group(0) @binding(20) var<storage, read> edge_pixels: array<u32>;
@group(0) @binding(22) var<storage, read> lists: array<u32, GRID_WORDS>;
@group(0) @binding(24) var<storage, read> sample_positions: array<vec2f>;

override SAMPLES: u32;

@compute @workgroup_size(WG_LINEAR)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(num_workgroups) nwg: vec3u) {
    load_constants();
    let i = linear_index(gid, nwg);
    if (i >= lists[GRID_EDGES + 3u]) {
        return;
    }
    let p = edge_pixels[i];
    let layer = arrayLength(&vis_samples) / SAMPLES;
    // The distinct triangles (id keys) of the covered samples, the centre's first (where it is
    // covered; its count may stay 0), with their sample counts and sums of sample positions.
    let centre = vis[p];
    var tris: array<u32, MAX_SAMPLES + 1u>;
    var counts: array<u32, MAX_SAMPLES + 1u>;
    var sums: array<vec2f, MAX_SAMPLES + 1u>;
    tris[0] = centre.x;
    counts[0] = 0u;
    var distinct = select(0u, 1u, centre.y != 0u);
    var covered = 0u;
    for (var s = 0u; s < SAMPLES; s++) {
        let key = vis_samples[s * layer + p];
        if (key.y != 0u) {
            var j = 0u;
            while (j < distinct && tris[j] != key.x) {
                j++;
            }
            if (j == distinct) {
                tris[j] = key.x;
                counts[j] = 0u;
                sums[j] = vec2f(0.0);
                distinct++;
            }
            counts[j]++;
            sums[j] += sample_positions[s];
            covered++;
        }
    }
    var radiance = vec3f(0.0);
    var first = 0u;
    if (centre.y != 0u) {
        radiance = f32(counts[0]) * out_linear[p].rgb;
        first = 1u;
    }
    let corner = vec2f(f32(p % frame.size.x), f32(p / frame.size.x));
    for (var j = first; j < distinct; j++) {
        let n = f32(counts[j]);
        let s = shade_surface(load_triangle(~tris[j]), pixel_ndc(corner + sums[j] / n));
        radiance += n * s.radiance;
    }
    let bg = unpack4x8unorm(frame.background);
    let uncovered = f32(SAMPLES - covered) * bg.a;
    let weight = f32(covered) + uncovered;
    let straight = select(vec3f(0.0), (radiance + uncovered * srgb_to_linear(bg.rgb)) / weight, weight > 0.0);
    let alpha = weight / f32(SAMPLES);
    out_color[p] = pack4x8unorm(vec4f(linear_to_srgb(straight), alpha));
    out_linear[p] = vec4f(straight, alpha);
}
