// composite: one thread per pixel; shades the layered fragments raster_layers kept at the
// pixel in the current round (nearest first) and composites them front to back in linear radiance,
//   C += (1 - A) alpha_i c_i,  A += (1 - A) alpha_i,
// over the opaque surface's radiance (out_linear, straight alpha a_o):
//   colour = (C + (1 - A) a_o L_o) / A_total,  A_total = A + (1 - A) a_o.
// A blend fragment weighs by its alpha (shared/shading.wgsl); a mask fragment is opaque where
// its alpha reaches its cutoff (the pixel is then complete) and absent elsewhere. Each
// fragment is shaded at the pixel centre, as shade shades the opaque surface.
// AOVs: a mask fragment that is kept is the nearest opaque surface and writes depth, normal
// and ids; with AOV_NEAREST so does the first fragment of alpha > 0.
// A pixel whose count passed LAYER_SLOTS has more fragments behind the farthest kept one:
// that key becomes its limit for the next round (else the limit says "done").
// Reads: what shared/shading.wgsl declares, layers, layer_count, layer_accum (C, A of the
//        earlier rounds; FIRST_ROUND: none), out_linear (the opaque surface).
// Writes: out_color; layer_accum, layer_limit, layer_count (back to 0); the AOVs as above;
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

var<workgroup> most: atomic<u32>;

fn composite_pixel(p: u32) -> u32 {
    let count = layer_count[p];
    if (count == 0u) {
#ifdef FIRST_ROUND
        layer_limit[p] = vec2u(0xffffffffu);    // no fragment at all: done
#endif
        return 0u;
    }
    let n = min(count, LAYER_SLOTS);
    let ndc = pixel_ndc(vec2f(f32(p % frame.size.x), f32(p / frame.size.x)) + 0.5);
#ifdef FIRST_ROUND
    var acc = vec4f(0.0);
#else
    var acc = layer_accum[p];
#endif
    for (var i = 0u; i < n; i++) {
        let key = layers[p * LAYER_SLOTS + i];
        let t = load_triangle(~key.x);
        let s = shade_surface(t, ndc);
        var alpha = clamp(s.alpha, 0.0, 1.0);
        let mode = materials[t.mi].alpha_mode;
        if (mode == ALPHA_MASK) {
            alpha = select(0.0, 1.0, s.alpha >= materials[t.mi].alpha_cutoff);
        }
#ifdef AOV_NEAREST
        let aov = alpha > 0.0 && acc.a == 0.0;
#else
        let aov = mode == ALPHA_MASK && alpha == 1.0;
#endif
        if (aov) {
            write_aovs(p, vec4f(0.0), view_depth(s.pos), s.n, t.ids);     // (no OUT_LINEAR here)
        }
        let w = (1.0 - acc.a) * alpha;
        acc = vec4f(acc.rgb + w * s.radiance, acc.a + w);
        if (mode == ALPHA_MASK && alpha == 1.0) {
            acc.a = 1.0;        // nothing behind a kept cut-out shows
            break;
        }
    }
    layer_accum[p] = acc;
    layer_count[p] = 0u;
    let more = count > LAYER_SLOTS && acc.a < 1.0;
    layer_limit[p] = select(vec2u(0xffffffffu), ~layers[p * LAYER_SLOTS + LAYER_SLOTS - 1u], more);
    let o = out_linear[p];
    let total = acc.a + (1.0 - acc.a) * o.a;
    let c = (acc.rgb + (1.0 - acc.a) * o.a * o.rgb) / max(total, 1e-30);
    out_color[p] = pack4x8unorm(vec4f(linear_to_srgb(c), total));
    if (!more) {
        out_linear[p] = vec4f(c, total);    // the pixel is complete: no later round reads it
    }
    return count;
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
    let p = workgroup_index(wid, nwg) * WG_LINEAR + lid;
    var count = 0u;
    if (p < frame.size.x * frame.size.y) {
        count = composite_pixel(p);
    }
#ifdef FIRST_ROUND
    atomicMax(&most, count);
    workgroupBarrier();
    if (lid == 0u) {
        atomicMax(&status[STATUS_LAYERS_MAX], atomicLoad(&most));
    }
#endif
}
