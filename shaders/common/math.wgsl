// glossa: f32 maths helpers of the compute passes (the CPU has them from
// std and glam in f64).

// Not NaN and not +-inf (WGSL lets compilers assume finite floats, so the
// test looks at the bits).
fn is_finite(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}

// ln(1 + x) = 2 atanh(s), s = x / (2 + x), by its odd series where
// |x| < 0.5 (|s| < 0.2: the first neglected term is below 0.2^17 / 17):
// accurate for small x, and independent of the accuracy of the
// adapter's log (software rasterisers approximate it).
fn log1p_f(x: f32) -> f32 {
    if (abs(x) < 0.5) {
        let s = x / (2.0 + x);
        let s2 = s * s;
        return 2.0 * s * (1.0 + s2 * (1.0 / 3.0 + s2 * (0.2 + s2 * (1.0 / 7.0 + s2 * (1.0 / 9.0 + s2 * (1.0 / 11.0 + s2 * (1.0 / 13.0 + s2 * (1.0 / 15.0))))))));
    }
    return log(1.0 + x);
}

// exp(x) by range reduction x = k ln 2 + r, |r| <= ln 2 / 2, a degree-9
// Taylor polynomial of exp(r) (relative error below 1e-9) and an exact
// power of two: the built-in exp of software rasterisers is a coarser
// approximation (llvmpipe's is off by ~1e-4 relative at x ~ 1).
fn exp_f(x: f32) -> f32 {
    let xc = clamp(x, -87.0, 88.0);
    let k = round(xc * 1.4426950408889634);
    let r = (xc - k * 0.693145751953125) - k * 1.428606765330187e-6;
    let p = 1.0 + r * (1.0 + r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0 + r * (1.0 / 40320.0 + r * (1.0 / 362880.0)))))))));
    // 2^k from its bits (k in [-126, 127] here): exact, unlike an
    // approximated exp2 inside ldexp.
    let ki = clamp(i32(k), -126, 127);
    return p * bitcast<f32>(u32(ki + 127) << 23u);
}

// exp(x) - 1 by its Taylor series where |x| < 0.5 (first neglected term
// below 0.5^12 / 12!), else exp(x) - 1.
fn expm1_f(x: f32) -> f32 {
    if (abs(x) < 0.5) {
        return x * (1.0 + x * (0.5 + x * (1.0 / 6.0 + x * (1.0 / 24.0 + x * (1.0 / 120.0 + x * (1.0 / 720.0 + x * (1.0 / 5040.0 + x * (1.0 / 40320.0 + x * (1.0 / 362880.0 + x * (1.0 / 3628800.0 + x * (1.0 / 39916800.0)))))))))));
    }
    return exp_f(x) - 1.0;
}

fn identity3() -> mat3x3<f32> {
    return mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0));
}

// det(I + H) - 1 = tr H + (sum of principal 2x2 minors of H) + det H.
fn det_minus_one(h: mat3x3<f32>) -> f32 {
    let tr = h[0].x + h[1].y + h[2].z;
    let m2 = (h[0].x * h[1].y - h[1].x * h[0].y)
        + (h[1].y * h[2].z - h[2].y * h[1].z)
        + (h[0].x * h[2].z - h[2].x * h[0].z);
    return tr + m2 + determinant(h);
}

// The cofactor matrix of F: F^-T = cof(F) / J.
fn cofactor(f: mat3x3<f32>) -> mat3x3<f32> {
    return mat3x3<f32>(cross(f[1], f[2]), cross(f[2], f[0]), cross(f[0], f[1]));
}

fn outer(a: vec3<f32>, b: vec3<f32>) -> mat3x3<f32> {
    return mat3x3<f32>(a * b.x, a * b.y, a * b.z);
}
