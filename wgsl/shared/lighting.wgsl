// The course notes' illumination model, per light i:
//   I = I_E + K_A I_AL + sum_i [K_D (N.L_i) + K_S (V.R_i)^n] I_i
// with K_A = ka * color, K_D = kd * color, K_S = ks * specular, and each light's term
// scaled by its shadow-map visibility. Needs `lights`, `frame`, `shadow_views` and
// `shadow_maps` declared by the including pass.

// Light reaching point p from light l: unit direction towards the light and intensity.
struct Incident {
    dir: vec3f,
    intensity: vec3f,
}

fn incident(l: Light, p: vec3f) -> Incident {
    if (l.kind == LIGHT_DIRECTIONAL) {
        return Incident(-l.direction.xyz, l.color.rgb);
    }
    let d = l.position.xyz - p;
    let dist = max(length(d), 1e-20);
    let dir = d / dist;
    var intensity = l.color.rgb;
    if (l.params.w > 0.5) {
        intensity = intensity / (dist * dist);
    }
    if (l.kind == LIGHT_SPOT) {
        let c = dot(-dir, l.direction.xyz);
        // A hard cone when inner == outer (smoothstep needs distinct edges).
        let cone = select(smoothstep(l.params.y, l.params.x, c),
                          select(0.0, 1.0, c >= l.params.y), l.params.x <= l.params.y);
        intensity = intensity * cone * pow(max(c, 0.0), l.params.z);
    }
    return Incident(dir, intensity);
}

// Direction from p towards the viewer.
fn view_dir(p: vec3f) -> vec3f {
    if (frame.eye.w > 0.5) {
        return normalize(frame.eye.xyz - p);
    }
    return -frame.forward.xyz;
}

// Linear radiance leaving point p with unit shading normal n towards the viewer. Shadows are
// looked up at ps (the pixel's point; p itself except for flat shading's centroid) with
// geometric normal ng, used to offset the lookup off the surface.
fn illuminate(m: Material, p: vec3f, n: vec3f, ps: vec3f, ng: vec3f) -> vec3f {
    let v = view_dir(p);
    var c = m.emission.rgb + m.ka * m.color.rgb * frame.ambient.rgb;
    for (var i = 0u; i < frame.num_lights; i++) {
        let inc = incident(lights[i], p);
        let ndl = dot(n, inc.dir);
        if (ndl <= 0.0) {
            continue;
        }
        let r = 2.0 * ndl * n - inc.dir;
        let spec = pow(max(dot(v, r), 0.0), m.shininess);
        let vis = shadow_visibility(lights[i], ps, ng, inc.dir);
        c += (m.kd * m.color.rgb * ndl + m.ks * m.specular.rgb * spec) * inc.intensity * vis;
    }
    return c;
}
