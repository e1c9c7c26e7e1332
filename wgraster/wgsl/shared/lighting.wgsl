// The illumination model of Bouatouch's course (Basic Computer Graphics), per light i:
//   I = I_E + K_A I_AL ao + sum_i [K_D (N.L_i) + K_S (V.R_i)^n] I_i
// with K_A = ka * color, K_D = kd * color, K_S = ks * specular, and each light's term
// scaled by its shadow-map visibility and relief self-shadowing. PBR materials (with the
// PBR define) replace the bracket by the glTF BRDF f(L_i, V) (N.L_i) (pbr.wgsl) and K_A by
// c_diff, through the same light loop, area-light sampling and shadow terms. Needs `lights`,
// `frame`, `shadow_views`, `textures` and `texels` declared by the including pass, and
// shadow.wgsl's `shadow_texel` (shadow_buffer.wgsl's, which reads `shadow_maps`, in
// wgraster's passes). Distances are taken of prescaled vectors (scaled.wgsl), so 1 / d^2
// neither overflows nor underflows at any scale float32 positions hold.
#import scaled
#import viewer
#ifdef PBR
#import pbr
#endif

// Light reaching point p from light li: unit direction towards the light and intensity.
// (Lights are read field by field: a CPU backend gathers every field of a struct copy.)
struct Incident {
    dir: vec3f,
    intensity: vec3f,
}

// LOCAL_LIGHTS / SPOT_LIGHTS: the frame has point or spot lights (else their code, which a
// SIMD backend would run for every light, is compiled out).
fn incident(li: u32, p: vec3f) -> Incident {
#ifndef LOCAL_LIGHTS
    return Incident(-lights[li].direction.xyz, lights[li].color.rgb);
#else
    if (lights[li].kind == LIGHT_DIRECTIONAL) {
        return Incident(-lights[li].direction.xyz, lights[li].color.rgb);
    }
    let to_light = lights[li].position.xyz - p;
    let k = prescale(to_light);
    let d = to_light * k;
    let dist = max(length(d), 1e-20);       // the clamp only for d = 0 (else |d| >= 1)
    let dir = d / dist;
    var intensity = lights[li].color.rgb;
    if (lights[li].params.w > 0.5) {
        intensity = intensity / (dist * dist) * k * k;
    }
#ifdef SPOT_LIGHTS
    if (lights[li].kind == LIGHT_SPOT) {
        let c = dot(-dir, lights[li].direction.xyz);
        // A hard cone when inner == outer (smoothstep needs distinct edges).
        let cone = select(smoothstep(lights[li].params.y, lights[li].params.x, c),
                          select(0.0, 1.0, c >= lights[li].params.y), lights[li].params.x <= lights[li].params.y);
        intensity = intensity * cone * select(pow(max(c, 0.0), lights[li].params.z), 1.0, lights[li].params.z == 0.0);
    }
#endif
    return Incident(dir, intensity);
#endif
}

// (V.R)^n, with 0^0 = 1 (WGSL leaves pow(0, 0) undefined).
fn phong_lobe(vr: f32, n: f32) -> f32 {
    return select(pow(vr, n), 1.0, n == 0.0);
}

// What the surface reflects towards v per unit intensity of a light in unit direction l with
// N.L = ndl > 0: the course's K_D (N.L) + K_S (V.R)^n, or for PBR materials f(l, v) (N.L).
fn reflected(m: Lit, n: vec3f, l: vec3f, v: vec3f, ndl: f32) -> vec3f {
#ifdef PBR
    if (m.pbr != 0u) {
        return pbr_brdf(m.color.rgb, m.metallic, m.roughness, n, l, v) * ndl;
    }
#endif
    let r = 2.0 * ndl * n - l;
    let spec = phong_lobe(max(dot(v, r), 0.0), m.shininess);
    return m.kd * m.color.rgb * ndl + m.ks * m.specular.rgb * spec;
}

// The ambient term: K_A I_AL, or for PBR materials c_diff I_AL (the diffuse light of a
// uniform surround of radiance I_AL), times the ambient occlusion (DETAIL: an occlusion map).
fn ambient(m: Lit) -> vec3f {
    var k = m.ka * m.color.rgb;
#ifdef PBR
    k = select(k, m.color.rgb * (1.0 - m.metallic), m.pbr != 0u);
#endif
    var a = k * frame.ambient.rgb;
#ifdef DETAIL
    a *= m.occlusion;
#endif
    return a;
}

// Point s of area light l for stratified sample (i, j) of its n x n grid: a rectangle, or a
// disc through Shirley's concentric (area-preserving) map of the square.
fn area_sample(li: u32, i: u32, j: u32) -> vec3f {
    let n = f32(lights[li].params.w);
    let u = vec2f((f32(i) + 0.5) / n, (f32(j) + 0.5) / n) * 2.0 - 1.0;
    var o: vec2f;
    if (lights[li].params.z < 0.5) {
        o = u * lights[li].params.xy;
    } else if (all(u == vec2f(0.0))) {
        o = vec2f(0.0);    // the centre sample of an odd grid (the map below divides by u)
    } else {
        var r: f32;
        var phi: f32;
        if (abs(u.x) > abs(u.y)) {
            r = u.x;
            phi = 0.7853981633974483 * (u.y / u.x);
        } else {
            r = u.y;
            phi = 1.5707963267948966 - 0.7853981633974483 * (u.x / u.y);
        }
        o = r * lights[li].params.x * vec2f(cos(phi), sin(phi));
    }
    let t = lights[li].axis.xyz;
    let b = cross(lights[li].direction.xyz, t);
    return lights[li].position.xyz + o.x * t + o.y * b;
}

// Light reflected from an area light, the light sampled as n^2 points: each is a
// point light of intensity L cos(theta_emitter) (A / n^2) / d^2 (the integral of radiance L
// over the emitter, by the midpoint rule on a stratified grid).
fn area_light(m: Lit, li: u32, p: vec3f, n: vec3f, v: vec3f) -> vec3f {
    let count = u32(lights[li].params.w);
    let weight = lights[li].axis.w / f32(count * count);
    var c = vec3f(0.0);
    for (var j = 0u; j < count; j++) {
        for (var i = 0u; i < count; i++) {
            let to_sample = area_sample(li, i, j) - p;
            let k = prescale(to_sample);
            let d = to_sample * k;
            let dist2 = max(dot(d, d), 1e-20);      // the clamp only for d = 0 (else |d| >= 1)
            let dir = d * inverseSqrt(dist2);
            let emit = dot(-dir, lights[li].direction.xyz);
            let ndl = dot(n, dir);
            if (emit <= 0.0 || ndl <= 0.0) {
                continue;
            }
            c += reflected(m, n, dir, v, ndl) * (emit * weight / dist2 * k * k);
        }
    }
    return c * lights[li].color.rgb;
}

// The course's vis(i): shadow maps (SHADOWS) and relief self-shadowing (DETAIL). A CPU SIMD
// backend runs every branch some lane takes, so features a frame does not use are compiled
// out by these defines rather than skipped at run time.
fn light_visibility(li: u32, ps: vec3f, ng: vec3f, to_light: vec3f) -> f32 {
    var vis = 1.0;
#ifdef SHADOWS
    vis *= shadow_visibility(li, ps, ng, to_light);
#endif
#ifdef DETAIL
    vis *= relief_visibility(to_light);
#endif
    return vis;
}

// Linear radiance leaving point p with unit shading normal n towards the viewer. Shadows are
// looked up at ps (the pixel's point; p itself except for flat shading's centroid) with
// geometric normal ng, used to offset the lookup off the surface.
fn illuminate(m: Lit, p: vec3f, n: vec3f, ps: vec3f, ng: vec3f) -> vec3f {
    let v = view_dir(p);
    var c = m.emission.rgb + ambient(m);
    for (var i = 0u; i < light_count(); i++) {
#ifdef AREA_LIGHTS
        if (lights[i].kind == LIGHT_AREA) {
            let to_light = unit_vector(lights[i].position.xyz - ps);
            c += area_light(m, i, p, n, v) * light_visibility(i, ps, ng, to_light);
            continue;
        }
#endif
        let inc = incident(i, p);
        let ndl = dot(n, inc.dir);
        if (ndl <= 0.0) {
            continue;
        }
        let vis = light_visibility(i, ps, ng, inc.dir);
        c += reflected(m, n, inc.dir, v, ndl) * inc.intensity * vis;
    }
    return c;
}
