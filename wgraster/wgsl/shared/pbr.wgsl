// The glTF 2.0 metallic-roughness BRDF (the specification's Appendix B, "Implementation"):
//   c_diff = mix(base, black, metallic),  f0 = mix(0.04, base, metallic),  alpha = roughness^2
//   F = f0 + (1 - f0) (1 - |V.H|)^5                                    (Schlick)
//   D = alpha^2 chi+(N.H) / (pi ((N.H)^2 (alpha^2 - 1) + 1)^2)          (Trowbridge-Reitz / GGX)
//   Vis = chi+(H.L) / (|N.L| + sqrt(alpha^2 + (1 - alpha^2) (N.L)^2))
//       * chi+(H.V) / (|N.V| + sqrt(alpha^2 + (1 - alpha^2) (N.V)^2))   (height-correlated Smith)
//   f = (1 - F) c_diff / pi + F D Vis
// A pure function (no bindings); lighting.wgsl multiplies it by N.L and each light's intensity.
// tests/test_pbr.py holds it to a NumPy copy of the same formulas.

const INV_PI: f32 = 0.3183098861837907;
// Perceptual roughness is clamped from below (alpha >= 0.002): a smoother lobe is narrower
// than the float32 arithmetic of D resolves, and a point light would light a single pixel.
const MIN_ROUGHNESS: f32 = 0.045;

fn pow5(x: f32) -> f32 {
    let x2 = x * x;
    return x2 * x2 * x;
}

// f(l, v) for unit shading normal n, unit direction to the light l and to the viewer v.
fn pbr_brdf(base: vec3f, metallic: f32, roughness: f32, n: vec3f, l: vec3f, v: vec3f) -> vec3f {
    let r = clamp(roughness, MIN_ROUGHNESS, 1.0);
    let a2 = r * r * r * r;
    let c_diff = base * (1.0 - metallic);
    let f0 = mix(vec3f(0.04), base, metallic);
    let hv = l + v;
    // (l = -v has no half vector: its specular term is zero whatever h is taken)
    let h = select(n, normalize(hv), dot(hv, hv) > 1e-12);
    let nl = abs(dot(n, l));
    let nv = abs(dot(n, v));
    let nh = dot(n, h);
    let fresnel = f0 + (1.0 - f0) * pow5(1.0 - abs(dot(v, h)));
    // (N.H)^2 (alpha^2 - 1) + 1 as (N.H)^2 alpha^2 + |N x H|^2: no cancellation near N.H = 1
    let c = cross(n, h);
    let d = nh * nh * a2 + dot(c, c);
    let distribution = select(0.0, a2 * INV_PI / (d * d), nh > 0.0);
    let visibility = 1.0 / ((nl + sqrt(a2 + (1.0 - a2) * nl * nl)) * (nv + sqrt(a2 + (1.0 - a2) * nv * nv)));
    return (1.0 - fresnel) * c_diff * INV_PI + fresnel * (distribution * visibility);
}
