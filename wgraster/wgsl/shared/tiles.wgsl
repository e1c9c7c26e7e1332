// Which tiles a large triangle touches; shared by bin_count (counting) and bin_scatter
// (writing), which must agree exactly. Needs `frame` declared by the including pass.
//
// Tile occlusion culling: bin_count also records, per tile, the nearest far depth of a triangle
// that covers every pixel centre of the tile (tile_occluder, stored as ~bits so that a
// zero-filled buffer means "none" and atomicMax keeps the nearest); bin_scatter leaves out
// of a tile's list every triangle whose nearest depth lies beyond it, since that triangle
// cannot win any of the tile's pixels. Both bounds are the triangle's depth range over the
// part of the tile it can cover (its depth plane at that rectangle's corners, widened by
// the rounding of those values, within its vertex depths), widened by DEPTH_SLACK, which
// covers the rounding of depth_at at any pixel inside it.

// Inclusive tile range covered by a pixel bbox.
fn tile_range(bb: vec4i) -> vec4i {
    return bb / vec4i(i32(TILE));
}

// How a triangle meets tile (tx, ty), from its edge functions at the corners of the part
// of the tile inside its pixel bbox (edge functions are linear, so their extremes over that
// rectangle are at its corners):
//   TILE_OVERLAP: some pixel centre (or sample: frame.sample_span) there may be covered
//                 (conservative);
//   TILE_COVERED: every pixel centre and sample of the tile (clipped to the image) is
//                 covered: the bbox holds the whole tile and all four corners are inside.
const TILE_OVERLAP: u32 = 1u;
const TILE_COVERED: u32 = 2u;

struct TileCover {
    flags: u32,     // TILE_OVERLAP | TILE_COVERED
    near: f32,      // depth range of the triangle over the part of the tile it can cover
    far: f32,
}

fn tile_coverage(t: RasterTri, tx: i32, ty: i32) -> TileCover {
    let ts = i32(TILE);
    let tile_lo = vec2i(tx * ts, ty * ts);
    let tile_hi = min(tile_lo + vec2i(ts - 1), vec2i(frame.size) - vec2i(1));
    let lo = max(tile_lo, t.bbox.xy);
    let hi = min(tile_hi, t.bbox.zw);
    // the extreme samples of those pixels (the pixel centres alone: frame.sample_span = 128)
    let s = frame.sample_span;
    let c = array<vec2i, 4>(256 * lo + s.xy, vec2i(256 * hi.x + s.z, 256 * lo.y + s.y),
                            vec2i(256 * lo.x + s.x, 256 * hi.y + s.w), 256 * hi + s.zw);
    // edge functions (v0, v1), (v1, v2), (v2, v0) at the four corners
    let a = array<vec2i, 3>(t.v0, t.v1, t.v2);
    var e: array<array<i64, 4>, 3>;
    var overlap = true;
    var covered = all(lo == tile_lo) & all(hi == tile_hi);
    for (var k = 0u; k < 3u; k++) {
        let p = a[k];
        let q = a[(k + 1u) % 3u];
        let b = edge_bias(p, q);
        e[k] = array<i64, 4>(edge(p, q, c[0]), edge(p, q, c[1]), edge(p, q, c[2]), edge(p, q, c[3]));
        overlap = overlap & (max(max(e[k][0], e[k][1]), max(e[k][2], e[k][3])) - b >= 0li);
        covered = covered & (min(min(e[k][0], e[k][1]), min(e[k][2], e[k][3])) - b >= 0li);
    }
    // The depth plane (depth_at without its clamp) at the corners, e1 = edge(v2, v0) and
    // e2 = edge(v0, v1). Corners outside a thin triangle have large terms that cancel, so
    // the bounds are widened by the rounding that these terms allow here and at any pixel
    // between the corners (a few float ulps of the largest of them).
    var near = max(max(t.z.x, t.z.y), t.z.z);
    var far = min(min(t.z.x, t.z.y), t.z.z);
    var terms = 0.0;
    for (var j = 0u; j < 4u; j++) {
        let a1 = f32(e[2][j]) * (t.z.y - t.z.x);
        let a2 = f32(e[0][j]) * (t.z.z - t.z.x);
        let d = t.z.x + (a1 + a2) * t.z.w;
        near = min(near, d);
        far = max(far, d);
        terms = max(terms, (abs(a1) + abs(a2)) * t.z.w);
    }
    let rounding = terms * (1.0 / 1048576.0);
    near = max(near - rounding, min(min(t.z.x, t.z.y), t.z.z));
    far = min(far + rounding, max(max(t.z.x, t.z.y), t.z.z));
    return TileCover(select(0u, TILE_OVERLAP, overlap) | select(0u, TILE_COVERED, covered),
                     near, far);
}

const DEPTH_SLACK: f32 = 1.0 / 65536.0;

// Occluder key of a triangle that covers a tile: ~bits of its widened far depth there.
// (Parts beyond the far plane are dropped, but anything behind such an occluder is too.)
fn occluder_key(cover: TileCover) -> u32 {
    return ~bitcast<u32>(cover.far + DEPTH_SLACK);
}

// Whether a triangle lies entirely behind a tile's occluder (key 0: the tile has none).
fn occluded(cover: TileCover, occluder: u32) -> bool {
    return ~bitcast<u32>(max(cover.near - DEPTH_SLACK, 0.0)) < occluder;
}
