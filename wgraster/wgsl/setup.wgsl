// setup: one workgroup per cluster that cull_clusters listed, one thread per triangle of it
// within the chunk: non-finite check, frustum reject, then
// either emit (snap, cull, small-triangle raster or binning; shared/emit.wgsl) or, for the
// rare triangle that crosses the near plane or the guard band, a place on the clip list for
// the clip pass, with the clip coordinates computed here (kept out of this hot path: a SIMD
// backend would run its code for every triangle).
// Reads: frame_uniform (the frame), chunk, cluster_list, faces, vert_instance, instances,
//        materials, world_pos (clip coordinates from to_clip).
// Writes: vis (small triangles), records, clip_list, status, dispatch (clip and bin_count
//         grids).
#import types
#import dispatch
#import fixed
#import vis
#import planes
#import grids
#import emit

@group(0) @binding(0) var<uniform> frame_uniform: Frame;
// a private copy (made first in main): lavapipe reloads a uniform at every use, and the
// small-triangle walk uses the frame for every pixel; a private copy stays in registers
var<private> frame: Frame;
@group(0) @binding(1) var<uniform> chunk: Chunk;
@group(0) @binding(2) var<storage, read> faces: array<u32>;
@group(0) @binding(3) var<storage, read> vert_instance: array<u32>;
@group(0) @binding(4) var<storage, read> instances: array<Instance>;
@group(0) @binding(5) var<storage, read> materials: array<Material>;
@group(0) @binding(6) var<storage, read> world_pos: array<vec4f>;
@group(0) @binding(7) var<storage, read_write> records: array<RasterTri>;
@group(0) @binding(8) var<storage, read_write> status: array<atomic<u32>>;
@group(0) @binding(9) var<storage, read_write> clip_list: array<ClipEntry>;
@group(0) @binding(10) var<storage, read_write> dispatch: array<atomic<u32>>;
@group(0) @binding(11) var<storage, read> cluster_list: array<u32>;

@compute @workgroup_size(CLUSTER)
fn main(@builtin(local_invocation_index) lid: u32, @builtin(workgroup_id) wid: vec3u,
        @builtin(num_workgroups) nwg: vec3u) {
    frame = frame_uniform;
    // workgroup -> cluster on cull_clusters' list -> triangle
    let k = workgroup_index(wid, nwg);
    let entry = select(0u, cluster_list[min(k, arrayLength(&cluster_list) - 1u)], k < arrayLength(&cluster_list));
    let t = (entry - 1u) * CLUSTER + lid;
    if (entry == 0u || t < chunk.start || t >= chunk.start + chunk.count) {
        return;
    }
    let tri = triangle_input(t);
    if (!tri.drawn) {
        return;
    }
    let f = tri.f;
    let c0 = to_clip(world_pos[f.x].xyz);
    let c1 = to_clip(world_pos[f.y].xyz);
    let c2 = to_clip(world_pos[f.z].xyz);
    if (!(finite(c0) && finite(c1) && finite(c2))) {
        atomicAdd(&status[STATUS_NONFINITE], 1u);
        return;
    }
    if ((frustum_bits(c0) & frustum_bits(c1) & frustum_bits(c2)) != 0u) {
        return;
    }
    if (needs_clip(c0) || needs_clip(c1) || needs_clip(c2)) {
        let k = atomicAdd(&status[STATUS_CLIP], 1u);
        atomicMax(&status[STATUS_CLIP_MAX], k + 1u);
        if (k < frame.clip_capacity) {
            clip_list[k] = ClipEntry(c0, c1, c2, t, 0u, 0u, 0u);
            grow_for_entry(DISPATCH_CLIP, k, WG_LINEAR);
        } else {
            atomicOr(&status[STATUS_FLAGS], FAIL_CLIP);
        }
        return;
    }
    emit(c0, c1, c2, t, tri.cull_back, tri.mirrored);
}
