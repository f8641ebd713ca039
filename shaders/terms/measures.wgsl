// Term measures (twin of src/terms/measures.rs): the stress and strain
// measures of the outputs.

const PI: f32 = 3.14159265358979;

// Eigenvalues of a symmetric 3x3 matrix, ascending (Smith 1961), as
// measures::symmetric_eigenvalues.
fn symmetric_eigenvalues(m0: mat3x3<f32>) -> vec3<f32> {
    let m = (m0 + transpose(m0)) * 0.5;
    let a11 = m[0].x;
    let a22 = m[1].y;
    let a33 = m[2].z;
    let a12 = m[1].x;
    let a23 = m[2].y;
    let a13 = m[2].x;
    let p1 = a12 * a12 + a13 * a13 + a23 * a23;
    let q = (a11 + a22 + a33) / 3.0;
    let p2 = (a11 - q) * (a11 - q) + (a22 - q) * (a22 - q) + (a33 - q) * (a33 - q) + 2.0 * p1;
    if (p2 <= 1e-30) {
        let lo = min(a11, min(a22, a33));
        let hi = max(a11, max(a22, a33));
        return vec3<f32>(lo, a11 + a22 + a33 - lo - hi, hi);
    }
    let p = sqrt(p2 / 6.0);
    let bm = (m - identity3() * q) * (1.0 / p);
    let r = clamp(determinant(bm) / 2.0, -1.0, 1.0);
    let phi = acos(r) / 3.0;
    let e1 = q + 2.0 * p * cos(phi);
    let e3 = q + 2.0 * p * cos(phi + 2.0 * PI / 3.0);
    let e2 = 3.0 * q - e1 - e3;
    return vec3<f32>(e3, e2, e1);
}

// Von Mises equivalent of the principal logarithmic strains, from the
// eigenvalues of C - I = H + H^T + H^T H (no cancellation near I).
fn von_mises_strain(h: mat3x3<f32>) -> f32 {
    let cm1 = h + transpose(h) + transpose(h) * h;
    let ev = symmetric_eigenvalues(cm1);
    let e = vec3<f32>(
        0.5 * log1p_f(max(ev.x, -1.0 + 1e-30)),
        0.5 * log1p_f(max(ev.y, -1.0 + 1e-30)),
        0.5 * log1p_f(max(ev.z, -1.0 + 1e-30)),
    );
    let s = (e.x - e.y) * (e.x - e.y) + (e.y - e.z) * (e.y - e.z) + (e.z - e.x) * (e.z - e.x);
    return 2.0 / 3.0 * sqrt(0.5 * s);
}

fn von_mises_stress(sigma0: mat3x3<f32>) -> f32 {
    let s = (sigma0 + transpose(sigma0)) * 0.5;
    let xx = s[0].x;
    let yy = s[1].y;
    let zz = s[2].z;
    let xy = s[1].x;
    let yz = s[2].y;
    let zx = s[0].z;
    let w = 0.5 * ((xx - yy) * (xx - yy) + (yy - zz) * (yy - zz) + (zz - xx) * (zz - xx))
        + 3.0 * (xy * xy + yz * yz + zx * zx);
    return sqrt(max(w, 0.0));
}
