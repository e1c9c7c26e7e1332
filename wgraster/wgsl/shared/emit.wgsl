// Everything after clipping, shared by setup and clip: snap a triangle to 1/256 px, cull
// it (back face, zero area, no pixel centre), and route it by size: small ones are
// rasterized by the calling thread into the visibility buffer, larger ones get a RasterTri
// record (bump-allocated, overflow flagged) for bin_count, bin_scatter and raster_tile. With
// SAMPLES, a small triangle is rasterized into every layer of the visibility buffer, and a
// record's bbox holds the pixels any of whose samples it can cover.
// Which triangles a raster draws, by their material's alpha mode (only in frames that have
// mask or blend materials): OPAQUE_ONLY the opaque ones (the visibility buffer and the shadow
// maps); LAYERED the others for raster_layers: mask and blend ones in the camera's view,
// mask ones alone in shadow maps (DEPTH_ONLY; blended surfaces cast no shadow). LAYERED
// triangles all get records: raster_layers, not the small-triangle path, rasterizes them.
// Needs `frame`, `faces`, `vert_instance`, `instances`, `materials`, `records`, `status`,
// `dispatch` (indirect grids, atomic; grids.wgsl) and the visibility buffer (vis.wgsl).

// A triangle's vertex indices, how its instance wants it culled, and whether this raster
// draws it at all.
struct TriangleInput {
    f: vec3u,
    cull_back: bool,
    mirrored: bool,
    drawn: bool,
}

fn triangle_input(t: u32) -> TriangleInput {
    let f = vec3u(faces[3u * t], faces[3u * t + 1u], faces[3u * t + 2u]);
    let inst = vert_instance[f.x];
    let mi = instances[inst].material;
#ifdef DEPTH_ONLY
    // Shadow maps draw both sides: the surface nearest the light, front or back, occludes.
    let cull_back = false;
#else
    let cull_back = materials[mi].cull_back != 0u;
#endif
    var drawn = true;
#ifdef OPAQUE_ONLY
    drawn = materials[mi].alpha_mode == ALPHA_OPAQUE;
#endif
#ifdef LAYERED
#ifdef DEPTH_ONLY
    drawn = materials[mi].alpha_mode == ALPHA_MASK;
#else
    drawn = materials[mi].alpha_mode != ALPHA_OPAQUE;
#endif
#endif
    return TriangleInput(f, cull_back, instances[inst].mirrored != 0u, drawn);
}

// One thread walks the pixel bbox of a small (narrow) triangle with 32-bit edge functions,
// in chunks of up to 32 pixels (whole rows of a power-of-two width, or 32-pixel pieces of a
// wider row): first the chunk's covered pixels as the bits of a mask (arithmetic only),
// then one visibility write per set bit. A SIMD backend runs a loop as often as its busiest
// lane needs and a write costs about the same with one lane active as with eight, so the
// writes run once per covered pixel of the busiest lane rather than once per bbox pixel.
// `base`: the first key of the visibility layer written.
fn rasterize_small(v0: vec2i, v1: vec2i, v2: vec2i, z: vec4f, bb: vec4i, id: u32, base: u32) {
    let b0 = i32(edge_bias(v1, v2));
    let b1 = i32(edge_bias(v2, v0));
    let b2 = i32(edge_bias(v0, v1));
    let ikey = ~id;
    let width = i32(frame.size.x);
    let w = u32(bb.z - bb.x);                       // bbox width - 1
    let sh = select(min(firstLeadingBit(w) + 1u, 5u), 0u, w == 0u);
    let seg = 1 << sh;                              // pixels of a row in a chunk
    let rows = 1 << (5u - sh);                      // rows in a chunk
    for (var y0 = bb.y; y0 <= bb.w; y0 += rows) {
        for (var x0 = bb.x; x0 <= bb.z; x0 += seg) {
            var mask = 0u;
            for (var y = y0; y < min(y0 + rows, bb.w + 1); y++) {
                for (var x = x0; x < min(x0 + seg, bb.z + 1); x++) {
                    let p = pixel_centre(x, y);
                    let e0 = edge32(v1, v2, p);
                    let e1 = edge32(v2, v0, p);
                    let e2 = edge32(v0, v1, p);
                    if (e0 >= b0 && e1 >= b1 && e2 >= b2 && depth_at(f32(e1), f32(e2), z) <= 1.0) {
                        mask |= 1u << (u32(y - y0) << sh | u32(x - x0));
                    }
                }
            }
            while (mask != 0u) {
                let bit = firstTrailingBit(mask);
                mask &= mask - 1u;
                let x = x0 + i32(bit & u32(seg - 1));
                let y = y0 + i32(bit >> sh);
                let p = pixel_centre(x, y);
                let d = depth_at(f32(edge32(v2, v0, p)), f32(edge32(v0, v1, p)), z);
                vis_write(base + u32(y * width + x), depth_key(d), ikey);
            }
        }
    }
}

// A large triangle gets a record (bump-allocated, overflow flagged); bin_count puts it into
// the tiles it touches.
fn record_large(t: RasterTri) {
    let r = atomicAdd(&status[STATUS_RECORDS], 1u);
    atomicMax(&status[STATUS_RECORDS_MAX], r + 1u);
    if (r >= frame.record_capacity) {
        atomicOr(&status[STATUS_FLAGS], FAIL_RECORDS);
        return;
    }
    records[r] = t;
    grow_for_entry(DISPATCH_BIN_COUNT, r, WG_LINEAR);
}

// The pixels (first x, y, last x, y; clipped to the image) with a sample inside the 1/256 px
// box [lo, hi]: x*256 + o in range for an offset o of `span` (smallest x, y, largest x, y;
// 128 everywhere: the pixel centres alone).
fn pixel_range(lo: vec2i, hi: vec2i, span: vec4i) -> vec4i {
    return vec4i(max((lo + vec2i(255) - span.zw) >> vec2u(8u), vec2i(0)),
                 min((hi - span.xy) >> vec2u(8u), vec2i(frame.size) - vec2i(1)));
}

// Snap, cull, bound and route one (possibly clipped) triangle.
fn emit(c0: vec4f, c1: vec4f, c2: vec4f, id: u32, cull_back: bool, mirrored: bool) {
    var v0 = snap(c0.xy / c0.w, frame.size);
    var v1 = snap(c1.xy / c1.w, frame.size);
    var v2 = snap(c2.xy / c2.w, frame.size);
    var z = vec3f(c0.z / c0.w, c1.z / c1.w, c2.z / c2.w);
    var area = edge(v0, v1, v2);
    if (area == 0li) {
        return;
    }
    // area < 0 is counter-clockwise in NDC: a front face (the other way round when the
    // instance's transform mirrors it).
    if ((area > 0li) != mirrored && cull_back) {
        return;
    }
    if (area < 0li) {
        let tv = v1;
        v1 = v2;
        v2 = tv;
        z = z.xzy;
        area = -area;
    }
    let lo = min(min(v0, v1), v2);
    let hi = max(max(v0, v1), v2);
    let bb = pixel_range(lo, hi, frame.sample_span);
    let pmin = bb.xy;
    let pmax = bb.zw;
    if (pmin.x > pmax.x || pmin.y > pmax.y) {
        return;
    }
    let zz = vec4f(z, 1.0 / f32(area));
    let ext = pmax - pmin;
    // The pixel bbox is clipped to the screen, so also require narrow vertices: edge32 must
    // be exact (a huge triangle poking into a corner has a small clipped bbox).
    // (Sample layers evaluate the edge functions up to a pixel further.)
#ifdef SAMPLES
    let narrow = max(hi.x - lo.x, hi.y - lo.y) <= NARROW_EXTENT - 256;
#else
    let narrow = max(hi.x - lo.x, hi.y - lo.y) <= NARROW_EXTENT;
#endif
#ifdef LAYERED
    let small = false;
#else
    let small = ext.x < frame.small_dim && ext.y < frame.small_dim && narrow;
#endif
    if (small) {
#ifdef SAMPLES
        for (var l = 0u; l <= SAMPLES; l++) {
            let d = layer_shift(l);
            let lb = pixel_range(lo - d, hi - d, vec4i(128));      // the layer's pixel centres
            if (all(lb.xy <= lb.zw)) {
                rasterize_small(v0 - d, v1 - d, v2 - d, zz, lb, id, l * layer_keys());
            }
        }
#else
        rasterize_small(v0, v1, v2, zz, bb, id, 0u);
#endif
    } else {
        record_large(RasterTri(v0, v1, v2, id, select(1u, 0u, narrow), zz, bb));
    }
}

