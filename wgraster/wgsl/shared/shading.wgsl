// Deferred shading of one surface point, shared by shade (a pixel's triangle at the pixel
// centre) and resolve (each triangle an anti-aliased edge pixel's samples show, at the
// centroid of its samples): gather a triangle (load_triangle), intersect the view ray
// through an NDC point with its plane (ray_hit: perspective-correct barycentrics) and
// evaluate the material and the lights there (shade_surface).
// Declares what shading reads, bound by these names (wgraster/plan.py SHADING_INPUTS):
// frame_uniform (the frame buffer), rays_uniform (its second half), faces, vert_instance,
// instances, materials, lights, world_pos, world_normal, vertex_color (Gouraud),
// shadow_views and shadow_maps (SHADOWS), uvs, textures and texels (DETAIL), colors
// (VERTEX_COLORS: per-vertex linear RGBA that multiplies the material's colour; flat
// shading takes the mean of the face's three, its colour at the centroid where it is lit).
// The including pass declares its own bindings at other numbers and calls load_constants()
// first.
#import types
#import color
#import fixed
#import scaled
#import shadow
#import shadow_buffer
#import texture
#import surface
#import lighting

@group(0) @binding(0) var<uniform> frame_uniform: Frame;
@group(0) @binding(2) var<storage, read> faces: array<u32>;
@group(0) @binding(3) var<storage, read> vert_instance: array<u32>;
@group(0) @binding(4) var<storage, read> instances: array<Instance>;
@group(0) @binding(5) var<storage, read> materials: array<Material>;
@group(0) @binding(6) var<uniform> lights: array<Light, MAX_LIGHTS>;
@group(0) @binding(7) var<storage, read> world_pos: array<vec4f>;
@group(0) @binding(8) var<storage, read> world_normal: array<vec4f>;
@group(0) @binding(9) var<storage, read> vertex_color: array<vec4f>;
@group(0) @binding(15) var<storage, read> shadow_views: array<ShadowView>;
@group(0) @binding(16) var<storage, read> shadow_maps: array<u32>;
@group(0) @binding(17) var<storage, read> uvs: array<vec2f>;
@group(0) @binding(18) var<storage, read> textures: array<TextureInfo>;
@group(0) @binding(19) var<storage, read> texels: array<vec4f>;
// The camera's view rays, a uniform binding of their own (the frame buffer's second half)
// rather than fields of `frame`: lavapipe (Mesa 22.3) can inline a uniform buffer's values
// into a pass and then recompiles the pass at every dispatch after they were rewritten,
// keeping each copy; camera matrices read from `frame` in shade set that off (test_memory
// catches the memory the copies keep).
@group(0) @binding(21) var<uniform> rays_uniform: ViewRays;
@group(0) @binding(23) var<storage, read> colors: array<vec4f>;

// Private copies of both, made once per thread (load_constants): lavapipe reloads a uniform
// at every use, and the pixel loop uses the frame's fields (image size, view, eye, ambient,
// lights' count) and the rays for every pixel; a private copy stays in registers.
var<private> frame: Frame;
var<private> rays: ViewRays;

fn load_constants() {
    frame = frame_uniform;
    rays = rays_uniform;
}

// Where the view ray through NDC point ndc meets triangle t's plane, and the barycentrics
// there (in the dual basis m1, m2 of the triangle's edges): perspective-correct
// interpolation, solved in world space.
struct Hit {
    b: vec3f,
    pos: vec3f,
}

fn ray_hit(t: Tri, ndc: vec2f) -> Hit {
    let o = rays.origin.xyz + ndc.x * rays.origin_dx.xyz + ndc.y * rays.origin_dy.xyz;
    let d = rays.dir.xyz + ndc.x * rays.dir_dx.xyz + ndc.y * rays.dir_dy.xyz;
    let po = t.p0 - o;      // relative to the ray's origin first: exact far from the world origin
    let q = dot(t.face_n, po) / dot(t.face_n, d) * d - po;
    let b1 = dot(q, t.m1);
    let b2 = dot(q, t.m2);
    return Hit(vec3f(1.0 - b1 - b2, b1, b2), t.p0 + q);
}

// What shading reads of a triangle: gathered once per pixel, or once per coherent block.
struct Tri {
    f: vec3u,               // world vertex indices (world_pos, world_normal, vertex_color)
    fm: vec3u,              // the same vertices in the node's mesh (uvs, colors)
    mi: u32,
    shading: u32,
    p0: vec3f,
    p1: vec3f,
    p2: vec3f,
    m1: vec3f,              // dual basis of the edges p1 - p0, p2 - p0 in the triangle's plane:
    m2: vec3f,              // the barycentrics of p0 + q are dot(q, m1), dot(q, m2)
    n0: vec3f,              // world vertex normals (zero for flat shading)
    n1: vec3f,
    n2: vec3f,
    face_n: vec3f,          // unit geometric normal (flipped for mirroring instances)
    double_sided: bool,
    lit: Lit,
    ids: vec2i,             // triangle id within its mesh, node index
}

fn load_triangle(tri: u32) -> Tri {
    var t: Tri;
    t.f = vec3u(faces[3u * tri], faces[3u * tri + 1u], faces[3u * tri + 2u]);
#ifdef SINGLE_INSTANCE
    let inst = 0u;      // the same for every lane: its loads below are made once per SIMD group
#else
    let inst = vert_instance[t.f.x];
#endif
    t.fm = t.f - vec3u(instances[inst].vertex_delta);
    t.mi = instances[inst].material;
    t.shading = materials[t.mi].shading;
    // two vec4 loads per vertex: position, normal
    let a0 = world_pos[t.f.x];
    let a1 = world_pos[t.f.y];
    let a2 = world_pos[t.f.z];
    let b0 = world_normal[t.f.x];
    let b1 = world_normal[t.f.y];
    let b2 = world_normal[t.f.z];
    t.p0 = a0.xyz;
    t.p1 = a1.xyz;
    t.p2 = a2.xyz;
    if (t.shading != SHADING_FLAT) {
        t.n0 = b0.xyz;
        t.n1 = b1.xyz;
        t.n2 = b2.xyz;
    }
    // The edges prescaled by k (scaled.wgsl): g and gg grow as the scene's scale squared and
    // to the fourth; the dual basis, proportional to 1 / scale, is scaled back by k.
    let k = prescale(max(abs(t.p1 - t.p0), abs(t.p2 - t.p0)));
    let e1 = (t.p1 - t.p0) * k;
    let e2 = (t.p2 - t.p0) * k;
    let g = cross(e1, e2);
    let gg = dot(g, g);
    t.m1 = cross(e2, g) / gg * k;
    t.m2 = cross(g, e1) / gg * k;
    t.face_n = g * (inverseSqrt(gg) * select(1.0, -1.0, instances[inst].mirrored != 0u));
    t.double_sided = materials[t.mi].double_sided != 0u;
    t.lit = materials[t.mi].lit;
    t.ids = vec2i(i32((tri - instances[inst].tri_offset) / instances[inst].cells), i32(instances[inst].node));
    return t;
}

// The radiance leaving triangle t towards the camera where the view ray through NDC point
// ndc meets its plane (a point off the triangle extrapolates its attributes), with that
// point, the shading normal and the surface's alpha there (opacity x the colour texture's
// alpha x the vertex colours' alpha; what mask and blend materials use).
struct Shaded {
    radiance: vec3f,
    pos: vec3f,
    n: vec3f,
    alpha: f32,
}

// Texture coordinates at barycentrics b of triangle t, and their derivatives one pixel to the
// right and down (from the exact barycentrics at the neighbouring pixel centres: the mip level).
struct UvAt {
    uv: vec2f,
    dx: vec2f,
    dy: vec2f,
    t0: vec2f,
    t1: vec2f,
    t2: vec2f,
}

fn uv_at(t: Tri, b: vec3f, ndc: vec2f) -> UvAt {
    let t0 = uvs[t.fm.x];
    let t1 = uvs[t.fm.y];
    let t2 = uvs[t.fm.z];
    let uv = b.x * t0 + b.y * t1 + b.z * t2;
    let bx = ray_hit(t, ndc + vec2f(2.0 / f32(frame.size.x), 0.0)).b;
    let by = ray_hit(t, ndc - vec2f(0.0, 2.0 / f32(frame.size.y))).b;
    return UvAt(uv, bx.x * t0 + bx.y * t1 + bx.z * t2 - uv, by.x * t0 + by.y * t1 + by.z * t2 - uv, t0, t1, t2);
}

// The vertex colours (linear RGBA) at barycentrics b: their mean for flat shading, which lights
// the centroid; white without VERTEX_COLORS.
fn vertex_rgba(t: Tri, b: vec3f) -> vec4f {
#ifdef VERTEX_COLORS
    let w = select(b, vec3f(1.0 / 3.0), t.shading == SHADING_FLAT);
    return w.x * colors[t.fm.x] + w.y * colors[t.fm.y] + w.z * colors[t.fm.z];
#else
    return vec4f(1.0);
#endif
}

// Triangle t's alpha where the view ray through ndc meets it, without shading it (the
// cut-outs of mask materials in shadow maps): shade_surface's alpha.
fn surface_alpha(t: Tri, ndc: vec2f) -> f32 {
    let b = ray_hit(t, ndc).b;
    var alpha = t.lit.color.a * vertex_rgba(t, b).a;
#ifdef DETAIL
    let m = materials[t.mi];
    if (m.maps.x >= 0) {
        let u = uv_at(t, b, ndc);
        alpha = alpha * sample_texture(m.maps.x, u.uv, u.dx, u.dy).a;
    }
#endif
    return alpha;
}

fn shade_surface(t: Tri, ndc: vec2f) -> Shaded {
#ifdef DETAIL
    relief.enabled = 0u;    // a relief hit of the previous point shaded is not this one's
#endif
    let f = t.f;
    let p0 = t.p0;
    let p1 = t.p1;
    let p2 = t.p2;
    let hit = ray_hit(t, ndc);
    let b = hit.b;
    let pos = hit.pos;

    // A visible back face of a double-sided material is lit from its own side.
    let flip = t.double_sided && dot(t.face_n, view_dir(pos)) < 0.0;
    let sgn = select(1.0, -1.0, flip);
    let face_n = t.face_n * sgn;

    var n = face_n;
    var at = (p0 + p1 + p2) / 3.0;
    if (t.shading != SHADING_FLAT) {
        let ni = b.x * t.n0 + b.y * t.n1 + b.z * t.n2;
        n = select(face_n, normalize(ni) * sgn, dot(ni, ni) > 1e-20);
        at = pos;
    }
    var lit = t.lit;
    lit.color = lit.color * vertex_rgba(t, b);
#ifdef DETAIL
    let m = materials[t.mi];
    if (any(m.maps >= vec4i(0)) || m.relief_map >= 0 || any(m.maps2 >= vec4i(0))) {
        let u = uv_at(t, b, ndc);
        let uv0 = u.uv;
        let duvdx = u.dx;
        let duvdy = u.dy;
        let tf = tangent_frame(p0, p1, p2, u.t0, u.t1, u.t2);
        var uv = uv0;
        if (m.relief_map >= 0 && tf.ok) {
            relief = relief_intersect(m, uv0, n, view_dir(pos), tf);
            uv = relief.uv;
            n = bump_normal(m.relief_map, m.detail.y, uv, n, tf);
        }
        if (m.maps.x >= 0) {
            lit.color = lit.color * sample_texture(m.maps.x, uv, duvdx, duvdy);
        }
        if (m.maps.y >= 0) {
            lit.ks = lit.ks * sample_texture(m.maps.y, uv, duvdx, duvdy).r;
        }
        if (m.maps.z >= 0 && tf.ok) {
            n = bump_normal(m.maps.z, m.detail.x, uv, n, tf);
        }
        if (m.maps.w >= 0 && tf.ok) {
            n = mapped_normal(m.maps.w, uv, duvdx, duvdy, n, tf, m.detail.w);
        }
        if (m.maps2.x >= 0) {       // glTF's channels: green roughness, blue metallic
            let mr = clamp(sample_texture(m.maps2.x, uv, duvdx, duvdy), vec4f(0.0), vec4f(1.0));
            lit.roughness = lit.roughness * mr.g;
            lit.metallic = lit.metallic * mr.b;
        }
        if (m.maps2.y >= 0) {
            lit.emission = vec4f(lit.emission.rgb * sample_texture(m.maps2.y, uv, duvdx, duvdy).rgb, lit.emission.a);
        }
        if (m.maps2.z >= 0) {
            let ao = clamp(sample_texture(m.maps2.z, uv, duvdx, duvdy).r, 0.0, 1.0);
            lit.occlusion = 1.0 + m.occlusion_strength * (ao - 1.0);
        }
    }
#endif
    var radiance = illuminate(lit, at, n, pos, face_n);
    if (t.shading == SHADING_GOURAUD) {
        let side = select(0u, 1u, flip);
        radiance = b.x * vertex_color[2u * f.x + side].rgb + b.y * vertex_color[2u * f.y + side].rgb +
                   b.z * vertex_color[2u * f.z + side].rgb;
    }
    return Shaded(radiance, pos, n, lit.color.a);
}

// The depth output of a shaded point: camera-space z distance along the viewing axis.
fn view_depth(pos: vec3f) -> f32 {
    return -(frame.view * vec4f(pos, 1.0)).z;
}

// NDC of the point at pixel coordinates q (pixel (x, y) spans [x, x + 1) x [y, y + 1), y down).
fn pixel_ndc(q: vec2f) -> vec2f {
    return vec2f(q.x / f32(frame.size.x) * 2.0 - 1.0, 1.0 - q.y / f32(frame.size.y) * 2.0);
}
