// composite: one thread per block of BLOCK_W x BLOCK_H pixels (shared/blocks.wgsl); shades the
// layered fragments raster_layers kept at each pixel in the current round (nearest first) and
// composites them front to back in linear radiance,
//   C += (1 - A) alpha_i c_i,  A += (1 - A) alpha_i,
// over the opaque surface's radiance (out_linear, straight alpha a_o):
//   colour = (C + (1 - A) a_o L_o) / A_total,  A_total = A + (1 - A) a_o.
// A blend fragment weighs by its alpha (shared/shading.wgsl); a mask fragment is opaque where
// its alpha reaches its cutoff (the pixel is then complete) and absent elsewhere. Each
// fragment is shaded at the pixel centre, as shade shades the opaque surface.
// The block's pixels walk their own slots with a cursor each; every step gathers one triangle
// (the one at the first unfinished pixel's cursor) and shades it at every pixel whose cursor
// shows it. Neighbouring pixels mostly see the same layers, so a triangle is gathered about
// once per block rather than once per fragment (the gather is most of a fragment's cost on a
// CPU backend), and a pixel with a layer fewer than its neighbours costs no extra gathers.
// AOVs: a mask fragment that is kept is the nearest opaque surface and writes depth, normal
// and ids; with AOV_NEAREST so does the first fragment of alpha > 0.
// A pixel with more than LAYER_SLOTS fragments left (the first round's count, then
// layer_left) has more behind the farthest kept one: that key becomes its limit for the next
// round (else the limit says "done"), and layer_left the fragments behind it.
// Reads: what shared/shading.wgsl declares, layers, layer_count, layer_accum (C, A of the
//        earlier rounds; FIRST_ROUND: none), layer_left (not in FIRST_ROUND), out_linear
//        (the opaque surface).
// Writes: out_color; layer_accum, layer_limit, layer_left, layer_count (back to 0); the AOVs
//         as above;
//         out_linear (the composited colour) once the pixel is complete; FIRST_ROUND:
//         status (STATUS_LAYERS_MAX: the most fragments at a pixel, which sizes the rounds).
#import types
#import dispatch
#import shading
#import outputs

@group(0) @binding(10) var<storage, read_write> out_color: array<u32>;
@group(0) @binding(11) var<storage, read_write> out_linear: array<vec4f>;
@group(0) @binding(12) var<storage, read_write> out_depth: array<f32>;
@group(0) @binding(13) var<storage, read_write> out_normal: array<f32>;
@group(0) @binding(14) var<storage, read_write> out_ids: array<vec2i>;
@group(0) @binding(33) var<storage, read> layers: array<vec2u>;
@group(0) @binding(34) var<storage, read_write> layer_count: array<u32>;
@group(0) @binding(35) var<storage, read_write> layer_limit: array<vec2u>;
@group(0) @binding(36) var<storage, read_write> layer_accum: array<vec4f>;
@group(0) @binding(37) var<storage, read_write> status: array<atomic<u32>>;
@group(0) @binding(38) var<storage, read_write> layer_left: array<u32>;

var<workgroup> most: atomic<u32>;

// The block's pixels: index in the image, the fragments of the current round left to composite
// (cursor .. kept; kept is 0 outside the image), the triangle at the cursor and the running
// (C, A).
var<private> pixel_index: array<u32, SHADE_BLOCK>;
var<private> cursor: array<u32, SHADE_BLOCK>;
var<private> kept: array<u32, SHADE_BLOCK>;
var<private> shown: array<u32, SHADE_BLOCK>;
var<private> acc: array<vec4f, SHADE_BLOCK>;

// Composite triangle t's fragment at pixel k of the block (cursor k shows t; its material's
// alpha mode and cutoff) and advance its cursor.
fn composite_fragment(k: u32, t: Tri, mode: u32, cutoff: f32, origin: vec2u) {
    let p = pixel_index[k];
    let s = shade_surface(t, pixel_ndc(vec2f(block_pixel(origin, k)) + 0.5));
    var alpha = clamp(s.alpha, 0.0, 1.0);
    if (mode == ALPHA_MASK) {
        alpha = select(0.0, 1.0, s.alpha >= cutoff);
    }
    var a = acc[k];
#ifdef AOV_NEAREST
    let aov = alpha > 0.0 && a.a == 0.0;
#else
    let aov = mode == ALPHA_MASK && alpha == 1.0;
#endif
    if (aov) {
        write_aovs(p, vec4f(0.0), view_depth(s.pos), s.n, t.ids);     // (no OUT_LINEAR here)
    }
    let w = (1.0 - a.a) * alpha;
    a = vec4f(a.rgb + w * s.radiance, a.a + w);
    var next = cursor[k] + 1u;
    if (mode == ALPHA_MASK && alpha == 1.0) {
        a.a = 1.0;          // nothing behind a kept cut-out shows
        next = kept[k];
    }
    acc[k] = a;
    cursor[k] = next;
    if (next < kept[k]) {
        shown[k] = ~layers[p * LAYER_SLOTS + next].x;
    }
}

// The pixel's outputs after the current round, the fragments it has left behind the round's and the
// next round's limit.
fn finish_pixel(k: u32) {
    let p = pixel_index[k];
    let count = layer_count[p];
    let a = acc[k];
    layer_accum[p] = a;
    layer_count[p] = 0u;
#ifdef FIRST_ROUND
    let before = count;                 // the first round counts every fragment
#else
    let before = layer_left[p];         // a later one stops once it holds the nearest ones
#endif
    let more = before > LAYER_SLOTS && a.a < 1.0;
    layer_left[p] = select(0u, before - LAYER_SLOTS, more);
    layer_limit[p] = select(vec2u(0xffffffffu), ~layers[p * LAYER_SLOTS + LAYER_SLOTS - 1u], more);
    let o = out_linear[p];
    let total = a.a + (1.0 - a.a) * o.a;
    let c = (a.rgb + (1.0 - a.a) * o.a * o.rgb) / max(total, 1e-30);
    out_color[p] = pack4x8unorm(vec4f(linear_to_srgb(c), total));
    if (!more) {
        out_linear[p] = vec4f(c, total);    // the pixel is complete: no later round reads it
    }
}

// Block b; returns the most fragments at one of its pixels.
fn composite_block(b: u32) -> u32 {
    let origin = block_origin(b);
    var most_here = 0u;
    for (var k = 0u; k < SHADE_BLOCK; k++) {
        let q = block_pixel(origin, k);
        var count = 0u;
        var p = 0u;
        if (in_image(q)) {
            p = q.y * frame.size.x + q.x;
            count = layer_count[p];
#ifdef FIRST_ROUND
            if (count == 0u) {
                layer_limit[p] = vec2u(0xffffffffu);    // no fragment at all: done
            }
#endif
        }
        pixel_index[k] = p;
        cursor[k] = 0u;
        kept[k] = min(count, LAYER_SLOTS);
        most_here = max(most_here, count);
        if (count > 0u) {
            shown[k] = ~layers[p * LAYER_SLOTS].x;
#ifdef FIRST_ROUND
            acc[k] = vec4f(0.0);
#else
            acc[k] = layer_accum[p];
#endif
        }
    }
    loop {
        var id = 0xffffffffu;
        for (var k = 0u; k < SHADE_BLOCK; k++) {
            if (cursor[k] < kept[k]) {
                id = shown[k];
                break;
            }
        }
        if (id == 0xffffffffu) {
            break;
        }
        let t = load_triangle(id);
        let mode = materials[t.mi].alpha_mode;
        let cutoff = materials[t.mi].alpha_cutoff;
        for (var k = 0u; k < SHADE_BLOCK; k++) {
            if (cursor[k] < kept[k] && shown[k] == id) {
                composite_fragment(k, t, mode, cutoff, origin);
            }
        }
    }
    for (var k = 0u; k < SHADE_BLOCK; k++) {
        if (kept[k] > 0u) {
            finish_pixel(k);
        }
    }
    return most_here;
}

@compute @workgroup_size(WG_LINEAR)
fn main(@builtin(local_invocation_index) lid: u32, @builtin(workgroup_id) wid: vec3u,
        @builtin(num_workgroups) nwg: vec3u) {
    load_constants();
#ifdef FIRST_ROUND
    if (lid == 0u) {
        atomicStore(&most, 0u);
    }
    workgroupBarrier();
#endif
    let b = workgroup_index(wid, nwg) * WG_LINEAR + lid;
    var count = 0u;
    if (b < block_count()) {
        count = composite_block(b);
    }
#ifdef FIRST_ROUND
    atomicMax(&most, count);
    workgroupBarrier();
    if (lid == 0u) {
        atomicMax(&status[STATUS_LAYERS_MAX], atomicLoad(&most));
    }
#endif
}
