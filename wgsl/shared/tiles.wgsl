// Which tiles a large triangle touches; shared by setup (counting) and bin_scatter
// (writing), which must agree exactly. Needs `frame` declared by the including pass.

// Inclusive tile range covered by a pixel bbox.
fn tile_range(bb: vec4i) -> vec4i {
    return bb / vec4i(i32(TILE));
}

// Conservative test: can any pixel centre of tile (tx, ty) inside the triangle's bbox be
// covered? Edge functions are linear, so each edge's maximum is at a corner.
fn tile_overlaps(t: RasterTri, tx: i32, ty: i32) -> bool {
    let ts = i32(TILE);
    let lo = max(vec2i(tx * ts, ty * ts), t.bbox.xy);
    let hi = min(vec2i(tx * ts + ts - 1, ty * ts + ts - 1), t.bbox.zw);
    let c00 = pixel_centre(lo.x, lo.y);
    let c10 = pixel_centre(hi.x, lo.y);
    let c01 = pixel_centre(lo.x, hi.y);
    let c11 = pixel_centre(hi.x, hi.y);
    let a = array<vec2i, 3>(t.v0, t.v1, t.v2);
    for (var k = 0u; k < 3u; k++) {
        let p = a[k];
        let q = a[(k + 1u) % 3u];
        let b = edge_bias(p, q);
        let m = max(max(edge(p, q, c00), edge(p, q, c10)), max(edge(p, q, c01), edge(p, q, c11)));
        if (m - b < 0li) {
            return false;
        }
    }
    return true;
}
