// toon_lighting: a cel-shading model in place of wgraster's shared `lighting` module (the Phong
// illumination of shade and light_vertices). Per light i, with N the shading normal, L_i the
// direction towards the light, V towards the viewer and R_i the mirror of L_i about N:
//   I = I_E + K_A I_AL + sum_i vis_i [K_D bands(N.L_i) + K_S step(V.R_i > TOON_SPECULAR)] I_i
//   bands(x) = ceil(x TOON_BANDS) / TOON_BANDS for x > 0, else 0
// so diffuse light comes in TOON_BANDS flat steps and the highlight is a hard-edged disc.
// Directional lights travel along their direction; point, spot and area lights shine from
// their position without falloff or cone (a toon look needs flat light). vis_i is the shadow
// map's visibility where the frame has shadows.
// The interface a replacement of `lighting` provides: illuminate(m, p, n, ps, ng), and
// view_dir(p), light_count() and the `LIGHT_COUNT` pipeline constant, which it takes from
// the shared `viewer` module. Reads `lights` and `frame` (declared by the importing pass).
#import scaled
#import viewer

const TOON_BANDS: f32 = 3.0;
const TOON_SPECULAR: f32 = 0.92;

fn illuminate(m: Lit, p: vec3f, n: vec3f, ps: vec3f, ng: vec3f) -> vec3f {
    let v = view_dir(p);
    var c = m.emission.rgb + m.ka * m.color.rgb * frame.ambient.rgb;
    for (var i = 0u; i < light_count(); i++) {
        var l = -lights[i].direction.xyz;
        if (lights[i].kind != LIGHT_DIRECTIONAL) {
            l = unit_vector(lights[i].position.xyz - p);
        }
        let ndl = dot(n, l);
        if (ndl <= 0.0) {
            continue;
        }
        let r = 2.0 * ndl * n - l;
        let diffuse = ceil(ndl * TOON_BANDS) / TOON_BANDS;
        let highlight = select(0.0, 1.0, dot(v, r) > TOON_SPECULAR);
        var vis = 1.0;
#ifdef SHADOWS
        vis = shadow_visibility(i, ps, ng, l);
#endif
        c += (m.kd * m.color.rgb * diffuse + m.ks * m.specular.rgb * highlight) * lights[i].color.rgb * vis;
    }
    return c;
}
