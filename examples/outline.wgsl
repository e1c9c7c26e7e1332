// outline: a post-process after shade that draws the silhouettes of the scene's nodes, in two
// passes from this one file. A pixel showing a node is on an outline when a pixel within
// OUTLINE_WIDTH of it (a square window, inside the image) shows another node or the
// background; outline pixels get the colour `style` and a 1 in `edges`.
//
// With NODES (pass outline_nodes): the node each pixel shows, once per pixel.
//   Reads: frame (image size), vis (the visibility buffer: per pixel ~triangle id, ~depth;
//          0 = background), faces, vert_instance, instances (triangle -> node).
//   Writes: nodes (per pixel: node index, -1 for the background).
// Without (pass outline): the window test on `nodes`, which every pixel reads
// (2 OUTLINE_WIDTH + 1)^2 times: one load each, where the visibility buffer would take four.
//   Reads: frame, nodes, style. Writes: out_color (outline pixels only), edges (every pixel).
#import types

@group(0) @binding(0) var<uniform> frame: Frame;
#ifdef NODES
@group(0) @binding(1) var<storage, read> vis: array<vec2u>;
@group(0) @binding(2) var<storage, read> faces: array<u32>;
@group(0) @binding(3) var<storage, read> vert_instance: array<u32>;
@group(0) @binding(4) var<storage, read> instances: array<Instance>;
@group(0) @binding(5) var<storage, read_write> nodes: array<i32>;
#else
@group(0) @binding(1) var<storage, read> nodes: array<i32>;
@group(0) @binding(2) var<storage, read_write> out_color: array<u32>;
@group(0) @binding(3) var<storage, read_write> edges: array<u32>;
@group(0) @binding(4) var<uniform> style: vec4f;      // outline colour, sRGB RGBA in [0, 1]
#endif

// The outline's half-width in pixels: a pipeline constant set by the define OUTLINE_WIDTH=n.
#ifdef OUTLINE_WIDTH
override OUTLINE_WIDTH: i32;
#else
const OUTLINE_WIDTH: i32 = 1;
#endif

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    if (gid.x >= frame.size.x || gid.y >= frame.size.y) {
        return;
    }
    let p = gid.y * frame.size.x + gid.x;
#ifdef NODES
    let key = vis[p];
    nodes[p] = select(i32(instances[vert_instance[faces[3u * ~key.x]]].node), -1, key.y == 0u);
#else
    let size = vec2i(frame.size);
    let me = nodes[p];
    var edge = false;
    if (me >= 0) {
        for (var dy = -OUTLINE_WIDTH; dy <= OUTLINE_WIDTH; dy++) {
            for (var dx = -OUTLINE_WIDTH; dx <= OUTLINE_WIDTH; dx++) {
                let q = vec2i(gid.xy) + vec2i(dx, dy);
                if (all(q >= vec2i(0)) && all(q < size) && nodes[u32(q.y * size.x + q.x)] != me) {
                    edge = true;
                }
            }
        }
    }
    edges[p] = select(0u, 1u, edge);
    if (edge) {
        out_color[p] = pack4x8unorm(style);
    }
#endif
}
