// Shadow-map texels for shadow.wgsl's lookup from the `shadow_maps` storage buffer (declared
// by the including pass): the maps of all views one after another, each r x r keys row by
// row from its first texel map.x (r = map.y); a key is ~depth, 0 where nothing was drawn.

fn shadow_texel(v: ShadowView, t: vec2i) -> u32 {
    return shadow_maps[v.map.x + u32(t.y * i32(v.map.y) + t.x)];
}
