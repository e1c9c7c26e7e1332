// Shadow-map lookup: the notes' visibility term vis(i). The point is moved off the surface by
// `normal offset` texels along the geometric normal (on the light's side) and `light offset`
// texels towards the light, then compared with the stored depth of the nearest occluder;
// PCF averages the comparison over a kernel of texels. Needs `shadow_views` and
// `shadow_maps` declared by the including pass.

// Fraction of light l that reaches point p with geometric normal ng (0 = fully shadowed).
fn shadow_visibility(l: Light, p: vec3f, ng: vec3f, to_light: vec3f) -> f32 {
    if (l.shadow.y == 0u) {
        return 1.0;
    }
    var k = l.shadow.x;
    if (l.shadow.y == 6u) {
        // cube face of the major axis of the light -> point direction: +x -x +y -y +z -z
        let d = p - l.position.xyz;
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
    let q = p + n * (texel * l.shadow_bias.x) + to_light * (texel * l.shadow_bias.y);
    let cq = v.view_proj * vec4f(q, 1.0);
    if (cq.w <= 0.0) {
        return 1.0;
    }
    let ndc = cq.xyz / cq.w;
    if (any(abs(ndc.xy) > vec2f(1.0)) || ndc.z > 1.0) {
        return 1.0;   // outside the light's view: nothing there casts a shadow
    }
    let res = f32(v.map.y);
    let sx = i32(floor((ndc.x * 0.5 + 0.5) * res));
    let sy = i32(floor((0.5 - ndc.y * 0.5) * res));
    let kernel = i32(max(l.shadow.z, 1u));
    let half = (kernel - 1) / 2;
    let key = depth_key(max(ndc.z, 0.0));
    var lit = 0.0;
    let r = i32(v.map.y);
    for (var dy = -half; dy <= kernel - 1 - half; dy++) {
        for (var dx = -half; dx <= kernel - 1 - half; dx++) {
            let x = clamp(sx + dx, 0, r - 1);
            let y = clamp(sy + dy, 0, r - 1);
            // stored is ~depth (0 = nothing): lit when our ~depth is at least the stored one
            lit += select(0.0, 1.0, key >= shadow_maps[v.map.x + u32(y * r + x)]);
        }
    }
    return lit / f32(kernel * kernel);
}
