// Term yeoh (twin of src/terms/yeoh.rs): the isochoric passive tissue,
// W_iso = C10 (I1bar - 3) + C20 (I1bar - 3)^2 + C30 (I1bar - 3)^3 + C01 (I2bar - 3).

struct YeohParams {
    c10_pa: f32,
    c20_pa: f32,
    c30_pa: f32,
    c01_pa: f32,
}

@group(1) @binding(0) var<uniform> yeoh: YeohParams;

fn dw_di1bar(i1m3: f32) -> f32 {
    return yeoh.c10_pa + 2.0 * yeoh.c20_pa * i1m3 + 3.0 * yeoh.c30_pa * i1m3 * i1m3;
}

// mu = 2 (C10 + C01), Pa.
fn yeoh_shear_modulus() -> f32 {
    return 2.0 * (yeoh.c10_pa + yeoh.c01_pa);
}

// The tangent shear modulus at I1bar - 3 = x >= 0 (YeohParams::tangent_shear_modulus_pa).
fn yeoh_tangent_shear_modulus(x: f32) -> f32 {
    return 2.0 * dw_di1bar(x) + 4.0 * (2.0 * yeoh.c20_pa + 6.0 * yeoh.c30_pa * x) * x
        + 2.0 * yeoh.c01_pa * (1.0 + x);
}

// P_iso = 2 W1 J^(-2/3) (F - (tr C / 3) F^-T)
//       + 2 C01 J^(-4/3) (I1 F - F C - (2/3) I2 F^-T) (yeoh::first_piola_from).
fn yeoh_first_piola(f: mat3x3<f32>, f_inv_t: mat3x3<f32>, inv: Invariants) -> mat3x3<f32> {
    let w1 = dw_di1bar(inv.i1m3);
    var p = (f - f_inv_t * (inv.tr_c / 3.0)) * (2.0 * w1 * inv.j23);
    if (yeoh.c01_pa != 0.0) {
        let c = transpose(f) * f;
        let trc2 = dot(c[0], c[0]) + dot(c[1], c[1]) + dot(c[2], c[2]);
        let i2 = 0.5 * (inv.tr_c * inv.tr_c - trc2);
        p += (f * inv.tr_c - f * c - f_inv_t * (2.0 / 3.0 * i2)) * (2.0 * yeoh.c01_pa * inv.j23 * inv.j23);
    }
    return p;
}

// W_iso per reference volume (yeoh::strain_energy).
fn yeoh_energy(f: mat3x3<f32>, inv: Invariants) -> f32 {
    let x = inv.i1m3;
    var w = yeoh.c10_pa * x + yeoh.c20_pa * x * x + yeoh.c30_pa * x * x * x;
    if (yeoh.c01_pa != 0.0) {
        let c = transpose(f) * f;
        let trc2 = dot(c[0], c[0]) + dot(c[1], c[1]) + dot(c[2], c[2]);
        let i2 = 0.5 * (inv.tr_c * inv.tr_c - trc2);
        w += yeoh.c01_pa * (inv.j23 * inv.j23 * i2 - 3.0);
    }
    return w;
}
