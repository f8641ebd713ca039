// Term ogden (twin of src/terms/ogden.rs): Ogden terms of the isochoric
// tissue, added to the Yeoh law, in the isochoric principal stretches
// lbar_a = exp(x_a):
// W_og = sum_p (2 mu_p / alpha_p^2) sum_a (exp(alpha_p x_a) - 1),
// tau_a = sum_p (2 mu_p / alpha_p) (m_a - mean(m)), m_a = exp(alpha_p x_a) - 1,
// S = sum_a (tau_a / lambda_a^2) N_a (x) N_a, P = F S,
// N_a and lambda_a^2 = 1 + e_a from the eigenproblem of C - I.

struct OgdenParams {
    mu1_pa: f32,
    alpha1: f32,
    mu2_pa: f32,
    alpha2: f32,
}

@group(1) @binding(6) var<uniform> ogden: OgdenParams;

fn ogden_active() -> bool {
    return ogden.mu1_pa > 0.0 || ogden.mu2_pa > 0.0;
}

// sum_p mu_p, Pa (OgdenParams::shear_modulus_pa).
fn ogden_shear_modulus() -> f32 {
    return max(ogden.mu1_pa, 0.0) + max(ogden.mu2_pa, 0.0);
}

struct Eigen {
    values: vec3<f32>,
    // The eigenvectors, as columns.
    vectors: mat3x3<f32>,
}

// Eigenvalues and orthonormal eigenvectors of a symmetric matrix
// (ogden::symmetric_eigen): scaled to entries of order 1; the eigenvalue
// farthest from the other two from the trigonometric solution of the
// cubic, its eigenvector from the largest cross product of two rows of
// A - lambda I; the other two from one Jacobi rotation in the plane
// orthogonal to it, stable however close they are.
fn symmetric_eigen(a_in: mat3x3<f32>) -> Eigen {
    let scale = max(max(max(abs(a_in[0].x), abs(a_in[1].y)), max(abs(a_in[2].z), abs(a_in[1].x))),
        max(abs(a_in[2].x), abs(a_in[2].y)));
    if (!(scale > 0.0)) {
        return Eigen(vec3<f32>(a_in[0].x), identity3());
    }
    let a = a_in * (1.0 / scale);
    let q = (a[0].x + a[1].y + a[2].z) / 3.0;
    let b00 = a[0].x - q;
    let b11 = a[1].y - q;
    let b22 = a[2].z - q;
    let a01 = a[1].x;
    let a02 = a[2].x;
    let a12 = a[2].y;
    let off2 = a01 * a01 + a02 * a02 + a12 * a12;
    let p2 = (b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * off2) / 6.0;
    let size2 = a[0].x * a[0].x + a[1].y * a[1].y + a[2].z * a[2].z + 2.0 * off2;
    if (p2 <= 1e-14 * size2) {
        // A multiple of the identity to f32's digits: any basis.
        return Eigen(vec3<f32>(q * scale), identity3());
    }
    let p = sqrt(p2);
    let det_b = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
        + a02 * (a01 * a12 - b11 * a02);
    let r = clamp(det_b / (2.0 * p * p * p), -1.0, 1.0);
    let phi = acos(r) / 3.0;
    let largest = q + 2.0 * p * cos(phi);
    let smallest = q + 2.0 * p * cos(phi + 2.0943951);
    let middle = 3.0 * q - largest - smallest;
    let single = select(smallest, largest, largest - middle >= middle - smallest);
    let m = a - identity3() * single;
    let r0 = vec3<f32>(m[0].x, m[1].x, m[2].x);
    let r1 = vec3<f32>(m[0].y, m[1].y, m[2].y);
    let r2 = vec3<f32>(m[0].z, m[1].z, m[2].z);
    var best = cross(r0, r1);
    let c02 = cross(r0, r2);
    let c12 = cross(r1, r2);
    if (dot(c02, c02) > dot(best, best)) {
        best = c02;
    }
    if (dot(c12, c12) > dot(best, best)) {
        best = c12;
    }
    let v = normalize(best);
    // The plane orthogonal to v, against the axis least aligned with it.
    let av = abs(v);
    var axis = vec3<f32>(0.0, 0.0, 1.0);
    if (av.x <= av.y && av.x <= av.z) {
        axis = vec3<f32>(1.0, 0.0, 0.0);
    } else if (av.y <= av.z) {
        axis = vec3<f32>(0.0, 1.0, 0.0);
    }
    let u = normalize(cross(v, axis));
    let w = cross(v, u);
    let m00 = dot(u, a * u);
    let m01 = dot(u, a * w);
    let m11 = dot(w, a * w);
    var t = 0.0;
    var c = 1.0;
    var s = 0.0;
    if (m01 != 0.0) {
        let theta = (m11 - m00) / (2.0 * m01);
        t = select(-1.0, 1.0, theta >= 0.0) / (abs(theta) + sqrt(theta * theta + 1.0));
        c = inverseSqrt(t * t + 1.0);
        s = t * c;
    }
    let values = vec3<f32>(single, m00 - t * m01, m11 + t * m01) * scale;
    return Eigen(values, mat3x3<f32>(v, u * c - w * s, u * s + w * c));
}

struct Principal {
    // x_a = ln lbar_a.
    x: vec3<f32>,
    // lambda_a^2, the eigenvalues of C.
    l2: vec3<f32>,
    vectors: mat3x3<f32>,
}

// ogden::principal_log_stretches: from C - I = H + H^T + H^T H, H = F - I,
// x_a = ln(1 + e_a) / 2 - ln(J) / 3.
fn principal_log_stretches(f: mat3x3<f32>, inv: Invariants) -> Principal {
    let h = f - identity3();
    let eig = symmetric_eigen(h + transpose(h) + transpose(h) * h);
    let e = max(eig.values, vec3<f32>(-0.9999999));
    let third_ln_j = inv.ln_j / 3.0;
    let x = 0.5 * vec3<f32>(log1p_f(e.x), log1p_f(e.y), log1p_f(e.z)) - vec3<f32>(third_ln_j);
    return Principal(x, vec3<f32>(1.0) + e, eig.vectors);
}

fn ogden_m(alpha: f32, x: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(expm1_f(alpha * x.x), expm1_f(alpha * x.y), expm1_f(alpha * x.z));
}

fn ogden_term_tau(mu: f32, alpha: f32, x: vec3<f32>) -> vec3<f32> {
    if (mu <= 0.0) {
        return vec3<f32>(0.0);
    }
    let m = ogden_m(alpha, x);
    return (m - vec3<f32>((m.x + m.y + m.z) / 3.0)) * (2.0 * mu / alpha);
}

// P_og (ogden::first_piola); zero when no term is on.
fn ogden_first_piola(f: mat3x3<f32>, inv: Invariants) -> mat3x3<f32> {
    var s = mat3x3<f32>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    if (!ogden_active()) {
        return s;
    }
    let pr = principal_log_stretches(f, inv);
    let tau = ogden_term_tau(ogden.mu1_pa, ogden.alpha1, pr.x)
        + ogden_term_tau(ogden.mu2_pa, ogden.alpha2, pr.x);
    for (var a = 0u; a < 3u; a++) {
        let n = pr.vectors[a];
        s += outer(n, n) * (tau[a] / pr.l2[a]);
    }
    return f * s;
}

fn ogden_term_energy(mu: f32, alpha: f32, x: vec3<f32>) -> f32 {
    if (mu <= 0.0) {
        return 0.0;
    }
    let m = ogden_m(alpha, x);
    return 2.0 * mu / (alpha * alpha) * (m.x + m.y + m.z);
}

// W_og per reference volume (ogden::strain_energy).
fn ogden_energy(f: mat3x3<f32>, inv: Invariants) -> f32 {
    if (!ogden_active()) {
        return 0.0;
    }
    let x = principal_log_stretches(f, inv).x;
    return ogden_term_energy(ogden.mu1_pa, ogden.alpha1, x)
        + ogden_term_energy(ogden.mu2_pa, ogden.alpha2, x);
}

fn ogden_term_tangent(mu: f32, alpha: f32, x: vec3<f32>) -> f32 {
    if (mu <= 0.0) {
        return 0.0;
    }
    // lbar^alpha is largest at the largest stretch for alpha > 0, at the
    // smallest for alpha < 0.
    let xe = select(max(max(x.x, x.y), x.z), min(min(x.x, x.y), x.z), alpha < 0.0);
    return mu * exp_f(alpha * xe);
}

// The bound of the tangent shear modulus, sum_p mu_p max_a lbar_a^alpha_p
// (OgdenParams::tangent_shear_modulus_pa).
fn ogden_tangent_shear_modulus(f: mat3x3<f32>, inv: Invariants) -> f32 {
    if (!ogden_active()) {
        return 0.0;
    }
    let x = principal_log_stretches(f, inv).x;
    return ogden_term_tangent(ogden.mu1_pa, ogden.alpha1, x)
        + ogden_term_tangent(ogden.mu2_pa, ogden.alpha2, x);
}
