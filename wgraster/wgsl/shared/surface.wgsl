// Surface detail in the deferred pass ("Textures", "Bump mapping", "Displacement mapping" in
// Bouatouch's course, Basic Computer Graphics): tangent frames from the uv layout, Blinn's
// perturbed normal, tangent-space normal maps, and relief mapping (ray-marching a height
// field: linear then binary search, and self-shadowing towards each light). Needs
// texture.wgsl.
#import scaled

// dP/du and dP/dv of a triangle (world units per uv unit) from its positions and uvs, both
// times the power of two `scale` (scaled.wgsl) that brings their largest component into
// [1, 2): their cross product and squared lengths grow as the scene's scale squared and
// to the fourth.
struct TangentFrame {
    pu: vec3f,
    pv: vec3f,
    scale: f32,
    ok: bool,               // false when the uvs are degenerate
}

fn tangent_frame(p0: vec3f, p1: vec3f, p2: vec3f, t0: vec2f, t1: vec2f, t2: vec2f) -> TangentFrame {
    let k = prescale(max(abs(p1 - p0), abs(p2 - p0)));
    let e1 = (p1 - p0) * k;
    let e2 = (p2 - p0) * k;
    let d1 = t1 - t0;
    let d2 = t2 - t0;
    let det = d1.x * d2.y - d2.x * d1.y;
    if (abs(det) < 1e-20) {
        return TangentFrame(vec3f(0.0), vec3f(0.0), 1.0, false);
    }
    let pu = (e1 * d2.y - e2 * d1.y) / det;
    let pv = (e2 * d1.x - e1 * d2.x) / det;
    let kt = prescale(max(abs(pu), abs(pv)));
    return TangentFrame(pu * kt, pv * kt, k * kt, true);
}

// Height B(u, v) of a bump / relief map: its red channel, bilinear on level 0.
fn height(map: i32, uv: vec2f) -> f32 {
    return sample_bilinear(textures[map], 0u, uv).r;
}

// Blinn 1978, as the course derives it for P' = P + B n:
//   N' = N + (B_u (n x P_v) - B_v (n x P_u)),  N = P_u x P_v (oriented along n),
// with B = strength * height and B_u, B_v central differences one texel apart.
fn bump_normal(map: i32, strength: f32, uv: vec2f, n: vec3f, f: TangentFrame) -> vec3f {
    let size = vec2f(textures[map].size);
    let du = vec2f(1.0 / size.x, 0.0);
    let dv = vec2f(0.0, 1.0 / size.y);
    // B_u, B_v in the frame's scale
    let bu = strength * (height(map, uv + du) - height(map, uv - du)) / (2.0 * du.x) * f.scale;
    let bv = strength * (height(map, uv + dv) - height(map, uv - dv)) / (2.0 * dv.y) * f.scale;
    let c = cross(f.pu, f.pv);
    let s = select(-1.0, 1.0, dot(c, n) >= 0.0);
    return normalize(n * length(c) + s * (bu * cross(n, f.pv) - bv * cross(n, f.pu)));
}

// Tangent-space normal map (rgb = (n + 1) / 2; x along P_u, y along P_v, z along n), its x
// and y times `scale` (glTF's normalTexture.scale). n itself where the texel has no
// direction (0.5 grey, or a filtered average of opposite normals), as an interpolated vertex
// normal that cancels out falls back to the face normal.
fn mapped_normal(map: i32, uv: vec2f, duvdx: vec2f, duvdy: vec2f, n: vec3f, f: TangentFrame, scale: f32) -> vec3f {
    let t = normalize(f.pu - n * dot(n, f.pu));
    let b = cross(n, t) * select(-1.0, 1.0, dot(cross(n, t), f.pv) >= 0.0);
    let m = (sample_texture(map, uv, duvdx, duvdy).rgb * 2.0 - 1.0) * vec3f(scale, scale, 1.0);
    let mapped = t * m.x + b * m.y + n * m.z;
    return select(n, normalize(mapped), dot(mapped, mapped) > 1e-20);
}

// The uv offset of a world-space tangential vector w: solves w = P_u du + P_v dv.
fn to_uv(w: vec3f, f: TangentFrame) -> vec2f {
    let a = dot(f.pu, f.pu);
    let b = dot(f.pu, f.pv);
    let c = dot(f.pv, f.pv);
    let r = vec2f(dot(f.pu, w), dot(f.pv, w));
    return vec2f(c * r.x - b * r.y, a * r.y - b * r.x) / (a * c - b * b) * f.scale;
}

// Where relief mapping found the view ray's first hit; read by relief_visibility.
struct ReliefHit {
    enabled: u32,           // 1 while a relief hit with self-shadowing is being lit
    map: i32,
    steps: u32,
    uv: vec2f,
    depth: f32,             // normalized depth below the base surface, 0..1
    scale: f32,             // world depth of normalized depth 1
    n: vec3f,
    frame: TangentFrame,
}

var<private> relief: ReliefHit;

// The view ray (towards the viewer v) enters the height field's slab under the base surface
// at uv; depth below the surface is 1 - height. March s = normalized depth from 0 to 1: a
// linear search finds the first step inside the relief, a binary search refines it.
fn relief_intersect(m: Material, uv: vec2f, n: vec3f, v: vec3f, f: TangentFrame) -> ReliefHit {
    let vn = max(dot(v, n), 1e-3);
    let duv = to_uv(-(v - n * dot(v, n)), f) * (m.detail.y / vn);   // uv change from s = 0 to 1
    let map = m.relief_map;
    var lo = 0.0;
    var hi = 1.0;
    let linear = max(m.relief_linear, 1u);
    for (var k = 1u; k <= linear; k++) {
        let s = f32(k) / f32(linear);
        if (s >= 1.0 - height(map, uv + duv * s)) {
            hi = s;
            break;
        }
        lo = s;
    }
    for (var j = 0u; j < m.relief_binary; j++) {
        let mid = 0.5 * (lo + hi);
        if (mid >= 1.0 - height(map, uv + duv * mid)) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    return ReliefHit(m.relief_shadow, map, u32(m.detail.z), uv + duv * hi, hi, m.detail.y, n, f);
}

// Self-shadowing: 0 when the height field rises above the ray from the relief hit towards
// the light (direction l, world), 1 otherwise (and when no relief is active).
fn relief_visibility(l: vec3f) -> f32 {
    if (relief.enabled == 0u) {
        return 1.0;
    }
    let ln = dot(l, relief.n);
    if (ln <= 0.0) {
        return 0.0;
    }
    let duv = to_uv(l - relief.n * ln, relief.frame) * (relief.scale / ln);  // per unit of rise
    let steps = max(relief.steps, 1u);
    for (var k = 0u; k < steps; k++) {
        let rise = relief.depth * (f32(k) + 0.5) / f32(steps);   // midpoints of `steps` segments
        let s = relief.depth - rise;
        if (s > 1.0 - height(relief.map, relief.uv + duv * rise) + 1e-3) {
            return 0.0;
        }
    }
    return 1.0;
}
