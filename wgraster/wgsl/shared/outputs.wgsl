// The optional outputs (AOVs) of a pixel, written by shade and by background (whose
// ALIGNED_BLOCKS variant writes them as vec4s itself). Each is compiled in only when
// requested (OUT_LINEAR, OUT_DEPTH, OUT_NORMAL, OUT_IDS); the including pass declares
// out_linear, out_depth, out_normal and out_ids.
#import blocks

// Not in background's ALIGNED_BLOCKS variant, which declares the outputs as vec4 arrays.
#ifndef ALIGNED_BLOCKS
// The outputs of pixel p: colour (packed sRGB) and the AOVs, or the background's where
// `covered` is false (colour frame.background, linear background, depth +inf, normal 0,
// ids -1): one store per output either way.
fn write_pixel(p: u32, covered: bool, color: u32, linear: vec4f, depth: f32, n: vec3f, ids: vec2i) {
    let bg = unpack4x8unorm(frame.background);
    out_color[p] = select(frame.background, color, covered);
    write_aovs(p, select(vec4f(srgb_to_linear(bg.rgb), bg.a), linear, covered),
               select(bitcast<f32>(0x7f800000u), depth, covered), select(vec3f(0.0), n, covered),
               select(vec2i(-1), ids, covered));
}

// The background's outputs at pixel p.
fn write_background_pixel(p: u32) {
    write_pixel(p, false, 0u, vec4f(0.0), 0.0, vec3f(0.0), vec2i(0));
}

fn write_aovs(p: u32, linear: vec4f, depth: f32, n: vec3f, ids: vec2i) {
#ifdef OUT_LINEAR
    out_linear[p] = linear;
#endif
#ifdef OUT_DEPTH
    out_depth[p] = depth;
#endif
#ifdef OUT_NORMAL
    out_normal[3u * p] = n.x;
    out_normal[3u * p + 1u] = n.y;
    out_normal[3u * p + 2u] = n.z;
#endif
#ifdef OUT_IDS
    out_ids[p] = ids;
#endif
}
#endif
