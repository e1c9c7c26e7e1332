// Scale-free vector arithmetic: squared lengths and cross products of world-space vectors
// grow as the square (or fourth power) of the scene's scale and leave float32 range for
// scenes near 1e±10 that float32 positions hold well. Vectors are multiplied first by a
// power of two that brings their largest component into [1, 2): a power of two changes no
// mantissa, so every result has the bits it had unscaled wherever that did not over- or
// underflow, and the same at every scale.

// 2^-e for the exponent e of the largest component of v (|v_i| < 2^(e + 1)): v * prescale(v)
// has its largest component in [1, 2) (or [2, 4) for components near float32's maximum,
// whose inverse power of two is subnormal; zero stays zero).
fn prescale(v: vec3f) -> f32 {
    let a = abs(v);
    let biased = i32(bitcast<u32>(max(max(a.x, a.y), a.z)) >> 23u);
    return bitcast<f32>(u32(clamp(254 - biased, 1, 254)) << 23u);
}

// normalize(v) for any finite v (NaN for zero, as normalize).
fn unit_vector(v: vec3f) -> vec3f {
    return normalize(v * prescale(v));
}

// length(v) for any finite v.
fn vector_length(v: vec3f) -> f32 {
    let k = prescale(v);
    return length(v * k) / k;
}
