// Shadow-map lookup: the visibility term vis(i) of Bouatouch's course (Basic Computer
// Graphics). The point is moved off the surface by `normal offset` (+ half the PCF kernel
// width times the slope, except for area lights) texels along the geometric normal (on the
// light's side) and `light offset` texels towards the light, then compared with the stored
// depth of the nearest occluder; PCF averages the comparison over a kernel of texels
// (tent_pcf; one texel, hard shadows, for pcf = 1).
// Needs `shadow_views` declared by the including pass, and
// `fn shadow_texel(v: ShadowView, t: vec2i) -> u32`, the stored key of texel t (already
// clamped to the map) of view v, which the including pass provides: the compute passes by
// `#import shadow_buffer` (the maps in the `shadow_maps` storage buffer).

fn stored_key(v: ShadowView, x: i32, y: i32) -> u32 {
    let r = i32(v.map.y);
    return shadow_texel(v, vec2i(clamp(x, 0, r - 1), clamp(y, 0, r - 1)));
}

// Distance along the light's axis of a perspective shadow-map depth.
fn linear_depth(v: ShadowView, z: f32) -> f32 {
    return v.texel.z * v.texel.w / (v.texel.w - z * (v.texel.w - v.texel.z));
}

const SOFT_TAPS: i32 = 7;        // blocker search and filter use SOFT_TAPS^2 taps each
const SOFT_MAX_TEXELS: f32 = 64.0;

// Percentage-closer soft shadows for an area light of radius R (its half diagonal) whose map
// is rendered from its centre: the average blocker distance d_b among the texels that can
// hide the light from the receiver (at distance d_r) sets the penumbra half-width
// R (d_r - d_b) / d_b on the receiver, i.e. R (d_r - d_b) / (d_b d_r texel) texels, over
// which the depth comparisons are averaged.
fn soft_shadow(li: u32, v: ShadowView, st: vec2f, z: f32, d_r: f32) -> f32 {
    let radius = length(lights[li].params.xy) * select(1.0, 0.70710678, lights[li].params.z > 0.5);
    let key = depth_key(max(z, 0.0));
    let search = min(radius / (d_r * v.texel.x), SOFT_MAX_TEXELS);
    var blockers = 0.0;
    var sum = 0.0;
    for (var j = 0; j < SOFT_TAPS; j++) {
        for (var i = 0; i < SOFT_TAPS; i++) {
            let o = (vec2f(f32(i), f32(j)) + 0.5) / f32(SOFT_TAPS) * 2.0 - 1.0;
            let t = st + o * search;
            let k = stored_key(v, i32(floor(t.x)), i32(floor(t.y)));
            if (k > key) {
                blockers += 1.0;
                sum += linear_depth(v, bitcast<f32>(~k));
            }
        }
    }
    if (blockers == 0.0) {
        return 1.0;
    }
    let d_b = sum / blockers;
    let width = clamp(radius * (d_r - d_b) / (d_b * d_r * v.texel.x), 0.5, SOFT_MAX_TEXELS);
    var lit = 0.0;
    for (var j = 0; j < SOFT_TAPS; j++) {
        for (var i = 0; i < SOFT_TAPS; i++) {
            let o = (vec2f(f32(i), f32(j)) + 0.5) / f32(SOFT_TAPS) * 2.0 - 1.0;
            let t = st + o * width;
            lit += select(0.0, 1.0, key >= stored_key(v, i32(floor(t.x)), i32(floor(t.y))));
        }
    }
    return lit / f32(SOFT_TAPS * SOFT_TAPS);
}

// Fraction of light l that reaches point p with geometric normal ng (0 = fully shadowed).
fn shadow_visibility(li: u32, p: vec3f, ng: vec3f, to_light: vec3f) -> f32 {
    if (lights[li].shadow.y == 0u) {
        return 1.0;
    }
    var k = lights[li].shadow.x;
    if (lights[li].shadow.y == 6u) {
        // cube face of the major axis of the light -> point direction: +x -x +y -y +z -z
        let d = p - lights[li].position.xyz;
        let a = abs(d);
        if (a.x >= a.y && a.x >= a.z) {
            k += select(1u, 0u, d.x > 0.0);
        } else if (a.y >= a.z) {
            k += select(3u, 2u, d.y > 0.0);
        } else {
            k += select(5u, 4u, d.z > 0.0);
        }
    }
    let v = shadow_views[k];
    let c = v.view_proj * vec4f(p, 1.0);
    let texel = v.texel.x * select(1.0, c.w, v.texel.y > 0.5);
    let n = select(-ng, ng, dot(ng, to_light) >= 0.0);
    // The normal offset grows with the PCF kernel's radius times the slope (sin of the angle
    // to the light): a tap r texels up a grazing slope would otherwise read the surface
    // itself as its occluder, while thin occluders lit head-on keep their full shadow.
    let slope = sqrt(max(0.0, 1.0 - dot(n, to_light) * dot(n, to_light)));
    let offset = lights[li].shadow_bias.x + select(0.5 * f32(max(lights[li].shadow.z, 1u)) * slope, 0.0, lights[li].kind == LIGHT_AREA);
    let q = p + n * (texel * offset) + to_light * (texel * lights[li].shadow_bias.y);
    let cq = v.view_proj * vec4f(q, 1.0);
    if (cq.w <= 0.0) {
        return 1.0;
    }
    var ndc = cq.xyz / cq.w;
    if (lights[li].shadow.y == 6u) {
        // the offset point may step just across the cube face's edge: stay on the face
        ndc = vec3f(clamp(ndc.xy, vec2f(-1.0), vec2f(1.0)), ndc.z);
    }
    if (any(abs(ndc.xy) > vec2f(1.0)) || ndc.z > 1.0) {
        return 1.0;   // outside the light's view: nothing there casts a shadow
    }
    let res = f32(v.map.y);
    let st = vec2f((ndc.x * 0.5 + 0.5) * res, (0.5 - ndc.y * 0.5) * res);
    if (lights[li].kind == LIGHT_AREA) {
        return soft_shadow(li, v, st, ndc.z, cq.w);
    }
    let kernel = i32(max(lights[li].shadow.z, 1u));
    let key = depth_key(max(ndc.z, 0.0));
    if (kernel == 1) {
        // hard shadows: the one texel the point falls in
        // (stored is ~depth, 0 = nothing: lit when our ~depth is at least the stored one)
        return select(0.0, 1.0, key >= stored_key(v, i32(floor(st.x)), i32(floor(st.y))));
    }
    return tent_pcf(v, st, key, kernel);
}

// Bilinearly weighted PCF: the average of the k x k comparisons of a box of k texels
// centred on the lookup point st, each comparison bilinearly interpolated between the four
// texel centres around its position (what k x k hardware comparisons with linear filtering
// give). Every texel centre of the (k + 1) x (k + 1) around st enters with the weight
// w_x w_y (summing to k^2), w = 1 - f, 1, ..., 1, f along each axis, f the sub-texel position of
// st - k/2: a box of k texels convolved with a tent of one texel either side, so the shadow
// term is a continuous function of st (no per-texel staircase at the edges). The lit and
// shadowed weights are summed apart, so fully lit is exactly 1 and fully shadowed exactly 0.
fn tent_pcf(v: ShadowView, st: vec2f, key: u32, kernel: i32) -> f32 {
    let p0 = st - 0.5 * f32(kernel);
    let base = floor(p0);
    let f = p0 - base;
    let bx = i32(base.x);
    let by = i32(base.y);
    var lit = 0.0;
    var dark = 0.0;
    for (var j = 0; j <= kernel; j++) {
        let wy = select(select(1.0, f.y, j == kernel), 1.0 - f.y, j == 0);
        for (var i = 0; i <= kernel; i++) {
            let w = wy * select(select(1.0, f.x, i == kernel), 1.0 - f.x, i == 0);
            if (key >= stored_key(v, bx + i, by + j)) {
                lit += w;
            } else {
                dark += w;
            }
        }
    }
    return select(lit / f32(kernel * kernel), 1.0, dark == 0.0);
}
