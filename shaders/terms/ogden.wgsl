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

// Eigenvalues and orthonormal eigenvectors of a symmetric matrix by cyclic
// Jacobi rotations (ogden::symmetric_eigen): six sweeps, more than f32
// needs for a 3 x 3.
fn symmetric_eigen(a: mat3x3<f32>) -> Eigen {
    var m = a;
    var v = identity3();
    for (var sweep = 0u; sweep < 6u; sweep++) {
        for (var k = 0u; k < 3u; k++) {
            // The planes (0, 1), (0, 2), (1, 2).
            let p = select(0u, 1u, k == 2u);
            let q = select(k + 1u, 2u, k == 2u);
            let apq = m[q][p];
            if (abs(apq) > 1e-30) {
                let theta = (m[q][q] - m[p][p]) / (2.0 * apq);
                let t = select(-1.0, 1.0, theta >= 0.0) / (abs(theta) + sqrt(theta * theta + 1.0));
                let c = inverseSqrt(t * t + 1.0);
                let s = t * c;
                // m <- m J (columns p, q), then J^T m (rows p, q), v <- v J.
                let cp = m[p];
                let cq = m[q];
                m[p] = cp * c - cq * s;
                m[q] = cp * s + cq * c;
                for (var j = 0u; j < 3u; j++) {
                    let rp = m[j][p];
                    let rq = m[j][q];
                    m[j][p] = c * rp - s * rq;
                    m[j][q] = s * rp + c * rq;
                }
                let vp = v[p];
                let vq = v[q];
                v[p] = vp * c - vq * s;
                v[q] = vp * s + vq * c;
            }
        }
    }
    return Eigen(vec3<f32>(m[0][0], m[1][1], m[2][2]), v);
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
