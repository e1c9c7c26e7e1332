// What every illumination model needs of the frame besides its lights: the direction to the
// viewer and the number of lights. Imported by lighting.wgsl, and by any replacement of it
// (docs/kernels.md), so that a model of one's own does not repeat these. Needs `frame`
// declared by the including pass.
#import scaled

// Direction from p towards the viewer.
fn view_dir(p: vec3f) -> vec3f {
    if (frame.eye.w > 0.5) {
        return unit_vector(frame.eye.xyz - p);
    }
    return -frame.forward.xyz;
}

// The frame's lights, besides ambient ones. The renderer compiles frames with few lights
// for their count (LIGHT_COUNT, a pipeline constant): a CPU backend unrolls a loop of known
// length, and can then keep a coherent block's light loads out of its pixel loop, which the
// mere presence of a loop of unknown length keeps it from doing.
#ifdef LIGHT_COUNT
override LIGHT_COUNT: u32;
fn light_count() -> u32 {
    return LIGHT_COUNT;
}
#else
fn light_count() -> u32 {
    return frame.num_lights;
}
#endif
