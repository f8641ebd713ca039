//! An Ogden term of the isochoric passive tissue, beside (or in place of)
//! the Yeoh polynomial ([`super::yeoh`]): a law of the principal stretches
//! whose exponents can make the tissue stiffer in compression than in
//! tension (brain tissue, Budday et al. 2017: one term, alpha about -20).
//!
//! Strain energy per reference volume, in the isochoric principal
//! stretches lbar_a = J^(-1/3) lambda_a (lambda_a^2 the eigenvalues of
//! C = F^T F):
//!
//! W_og = sum_p (2 mu_p / alpha_p^2) (lbar_1^alpha_p + lbar_2^alpha_p + lbar_3^alpha_p - 3),
//!
//! whose small-strain shear modulus is sum_p mu_p whatever the exponents.
//! With beta_a = lbar_a dW/dlbar_a = sum_p (2 mu_p / alpha_p) lbar_a^alpha_p
//! the isochoric Kirchhoff stress has the principal values
//! tau_a = beta_a - (beta_1 + beta_2 + beta_3) / 3 along the eigenvectors
//! N_a of C (pushed forward), so that
//!
//! S = sum_a (tau_a / lambda_a^2) N_a (x) N_a,      P = F S.
//!
//! Equal stretches give equal tau_a, so any orthonormal eigenbasis of a
//! repeated eigenvalue gives the same stress; the eigenproblem
//! ([`symmetric_eigen`]: the closed-form cubic for the most separated
//! eigenvalue, one Jacobi rotation for the other two) always returns an
//! orthonormal basis. mu_p = 0 switches a term off; both are off by
//! default (the chapter's tissue is Yeoh's). The WGSL twin is
//! `shaders/terms/ogden.wgsl`.

use crate::params::Range;
use glam::{DMat3, DVec3};

crate::params::parameters! {
    /// Up to two Ogden terms of the isochoric tissue (scenario section
    /// `[material.ogden]`), added to the Yeoh law; off by default.
    pub struct OgdenParams {
        /// mu_1, Pa: the first term's share of the small-strain shear modulus.
        mu1_pa: f64 = 0.0, unit "Pa", range Range::closed(0.0, 1e9),
            source "0: the chapter's tissue is Yeoh's", short "ogden_mu1";
        /// alpha_1: the first term's exponent (negative: stiffer in
        /// compression than in tension).
        alpha1: f64 = 2.0, unit "-", range Range::closed(-100.0, 100.0),
            source "2: the neo-Hookean law when alone", short "ogden_alpha1";
        /// mu_2, Pa: the second term's share of the shear modulus.
        mu2_pa: f64 = 0.0, unit "Pa", range Range::closed(0.0, 1e9),
            source "0: one term", short "ogden_mu2";
        /// alpha_2: the second term's exponent.
        alpha2: f64 = -2.0, unit "-", range Range::closed(-100.0, 100.0),
            source "-2: with alpha_1 = 2, the Mooney-Rivlin law", short "ogden_alpha2";
    }
    gpu OgdenGpu;
}

/// The smallest |alpha| of an active term: W_og divides by alpha^2.
pub const MIN_ABS_ALPHA: f64 = 0.01;

impl OgdenParams {
    /// The terms (mu_p, alpha_p) that are on (mu_p > 0).
    pub fn terms(&self) -> impl Iterator<Item = (f64, f64)> {
        [(self.mu1_pa, self.alpha1), (self.mu2_pa, self.alpha2)]
            .into_iter()
            .filter(|(mu, _)| *mu > 0.0)
    }

    /// Whether any term is on.
    pub fn is_active(&self) -> bool {
        self.terms().next().is_some()
    }

    /// The small-strain shear modulus sum_p mu_p, Pa.
    pub fn shear_modulus_pa(&self) -> f64 {
        self.terms().map(|(mu, _)| mu).sum()
    }

    /// An active term's exponent must be away from 0 (W_og divides by
    /// alpha^2). mu_p >= 0 (the registry's range) makes every term's
    /// energy convex in the log stretches, so the law is stable at every
    /// strain.
    pub fn check_exponents(&self) -> Result<(), String> {
        for (k, (mu, alpha)) in [(self.mu1_pa, self.alpha1), (self.mu2_pa, self.alpha2)]
            .into_iter()
            .enumerate()
        {
            if mu > 0.0 && alpha.abs() < MIN_ABS_ALPHA {
                return Err(format!(
                    "ogden alpha{} = {alpha} with mu{} = {mu} Pa: an active term's exponent must be at least {MIN_ABS_ALPHA} in magnitude",
                    k + 1,
                    k + 1
                ));
            }
        }
        Ok(())
    }

    /// An upper bound of the term's tangent shear modulus at the
    /// isochoric principal stretches `lbar`, Pa, for the stable time step:
    /// d beta_a / d ln lbar_a = 2 mu_p lbar_a^alpha_p, so every
    /// incremental shear modulus is at most sum_p mu_p max_a lbar_a^alpha_p.
    pub fn tangent_shear_modulus_pa(&self, lbar: DVec3) -> f64 {
        self.terms()
            .map(|(mu, alpha)| {
                mu * lbar
                    .to_array()
                    .iter()
                    .map(|l| l.powf(alpha))
                    .fold(0.0, f64::max)
            })
            .sum()
    }
}

/// Eigenvalues and orthonormal eigenvectors (the columns) of a symmetric
/// 3x3 matrix. The eigenvalue farthest from the other two comes from the
/// trigonometric solution of the characteristic cubic (accurate where its
/// gap is largest), its eigenvector from the largest cross product of two
/// rows of A - lambda I; the other two from one Jacobi rotation of A
/// restricted to the plane orthogonal to it, exact and stable however
/// close they are. Repeated eigenvalues get an orthonormal basis of their
/// eigenspace.
pub fn symmetric_eigen(a: DMat3) -> (DVec3, DMat3) {
    // Scaled to entries of order 1, so that neither the cubic's p^3 nor the
    // rows' cross products underflow (a strain of 1e-82 occurs at rest).
    let scale = a.to_cols_array().iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return (DVec3::splat(a.x_axis.x), DMat3::IDENTITY);
    }
    let (values, vectors) = unit_symmetric_eigen(a * (1.0 / scale));
    (values * scale, vectors)
}

/// [`symmetric_eigen`] of a matrix whose largest entry is 1 in magnitude.
fn unit_symmetric_eigen(a: DMat3) -> (DVec3, DMat3) {
    let (a00, a11, a22) = (a.x_axis.x, a.y_axis.y, a.z_axis.z);
    let (a01, a02, a12) = (a.y_axis.x, a.z_axis.x, a.z_axis.y);
    let q = (a00 + a11 + a22) / 3.0;
    let (b00, b11, b22) = (a00 - q, a11 - q, a22 - q);
    let off2 = a01 * a01 + a02 * a02 + a12 * a12;
    let p2 = (b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * off2) / 6.0;
    let size2 = a00 * a00 + a11 * a11 + a22 * a22 + 2.0 * off2;
    if p2 <= 1e-30 * size2 || p2 == 0.0 {
        // A multiple of the identity: every basis is an eigenbasis.
        return (DVec3::splat(q), DMat3::IDENTITY);
    }
    let p = p2.sqrt();
    let det_b = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
        + a02 * (a01 * a12 - b11 * a02);
    let r = (det_b / (2.0 * p * p * p)).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let largest = q + 2.0 * p * phi.cos();
    let smallest = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    let middle = 3.0 * q - largest - smallest;
    let single = if largest - middle >= middle - smallest {
        largest
    } else {
        smallest
    };
    let m = a - DMat3::IDENTITY * single;
    let (r0, r1, r2) = (m.row(0), m.row(1), m.row(2));
    let v = [r0.cross(r1), r0.cross(r2), r1.cross(r2)]
        .into_iter()
        .max_by(|x, y| x.length_squared().total_cmp(&y.length_squared()))
        .unwrap_or(DVec3::X)
        .normalize();
    let (u, w) = plane_basis(v);
    let (au, aw) = (a * u, a * w);
    let (m00, m01, m11) = (u.dot(au), u.dot(aw), w.dot(aw));
    let (t, c, s) = jacobi_angle(m00, m01, m11);
    let values = DVec3::new(single, m00 - t * m01, m11 + t * m01);
    let vectors = DMat3::from_cols(v, u * c - w * s, u * s + w * c);
    (values, vectors)
}

/// An orthonormal basis (u, w) of the plane orthogonal to the unit `v`,
/// with (v, u, w) right-handed.
fn plane_basis(v: DVec3) -> (DVec3, DVec3) {
    // Against the axis least aligned with v.
    let axis = if v.x.abs() <= v.y.abs() && v.x.abs() <= v.z.abs() {
        DVec3::X
    } else if v.y.abs() <= v.z.abs() {
        DVec3::Y
    } else {
        DVec3::Z
    };
    let u = v.cross(axis).normalize();
    (u, v.cross(u))
}

/// The Jacobi rotation that diagonalises [[m00, m01], [m01, m11]]: tan,
/// cos and sin of its angle (t = 0 when it is diagonal already).
fn jacobi_angle(m00: f64, m01: f64, m11: f64) -> (f64, f64, f64) {
    if m01 == 0.0 {
        return (0.0, 1.0, 0.0);
    }
    let theta = (m11 - m00) / (2.0 * m01);
    let sign = if theta >= 0.0 { 1.0 } else { -1.0 };
    let t = sign / (theta.abs() + (theta * theta + 1.0).sqrt());
    let c = 1.0 / (t * t + 1.0).sqrt();
    (t, c, t * c)
}

/// The logarithms x_a = ln lbar_a of the isochoric principal stretches,
/// the eigenvectors N_a of C (columns) and the principal values
/// lambda_a^2 of C, at F. The eigenproblem is solved for C - I = 2E, whose
/// small eigenvalues e_a keep their digits at small strain (lambda_a^2 =
/// 1 + e_a, x_a = ln(1 + e_a) / 2 - ln(J) / 3), as the WGSL twin must in
/// f32.
pub fn principal_log_stretches(f: DMat3) -> (DVec3, DMat3, DVec3) {
    let (e, n) = symmetric_eigen(f.transpose() * f - DMat3::IDENTITY);
    let third_ln_j = f.determinant().ln() / 3.0;
    let e = e.max(DVec3::splat(-1.0 + 1e-300));
    let x = DVec3::new(e.x.ln_1p(), e.y.ln_1p(), e.z.ln_1p()) * 0.5 - DVec3::splat(third_ln_j);
    (x, n, e + DVec3::ONE)
}

/// The isochoric principal stretches lbar_a and the eigenvectors N_a of C
/// at F.
pub fn principal_stretches(f: DMat3) -> (DVec3, DMat3) {
    let (x, n, _) = principal_log_stretches(f);
    (DVec3::new(x.x.exp(), x.y.exp(), x.z.exp()), n)
}

/// The isochoric strain energy W_og(F) per reference volume, J/m^3:
/// sum_p (2 mu_p / alpha_p^2) sum_a (exp(alpha_p x_a) - 1).
pub fn strain_energy(p: &OgdenParams, f: DMat3) -> f64 {
    if !p.is_active() {
        return 0.0;
    }
    let (x, _, _) = principal_log_stretches(f);
    p.terms()
        .map(|(mu, alpha)| {
            2.0 * mu / (alpha * alpha)
                * ((alpha * x.x).exp_m1() + (alpha * x.y).exp_m1() + (alpha * x.z).exp_m1())
        })
        .sum()
}

/// The isochoric first Piola-Kirchhoff stress P_og(F), Pa (zero when no
/// term is on). The principal Kirchhoff stresses are taken as
/// tau_a = sum_p (2 mu_p / alpha_p) (m_a - mean(m)), m_a = exp(alpha_p x_a) - 1,
/// which keeps their digits at small strain.
pub fn first_piola(p: &OgdenParams, f: DMat3) -> DMat3 {
    if !p.is_active() {
        return DMat3::ZERO;
    }
    let (x, n, l2) = principal_log_stretches(f);
    let mut tau = DVec3::ZERO;
    for (mu, alpha) in p.terms() {
        let m = DVec3::new(
            (alpha * x.x).exp_m1(),
            (alpha * x.y).exp_m1(),
            (alpha * x.z).exp_m1(),
        );
        let mean = (m.x + m.y + m.z) / 3.0;
        tau += (m - DVec3::splat(mean)) * (2.0 * mu / alpha);
    }
    let mut s = DMat3::ZERO;
    for a in 0..3 {
        let na = n.col(a);
        s += outer(na, na) * (tau[a] / l2[a]);
    }
    f * s
}

fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// Uniaxial nominal stress of the incompressible Ogden law at stretch `l`,
/// F = diag(l, l^-1/2, l^-1/2): P = sum_p (2 mu_p / alpha_p)
/// (l^(alpha_p - 1) - l^(-alpha_p/2 - 1)).
pub fn uniaxial_nominal_stress(p: &OgdenParams, l: f64) -> f64 {
    p.terms()
        .map(|(mu, a)| 2.0 * mu / a * (l.powf(a - 1.0) - l.powf(-a / 2.0 - 1.0)))
        .sum()
}

/// Equibiaxial nominal stress at stretch `l` in two directions,
/// F = diag(l, l, l^-2): P = sum_p (2 mu_p / alpha_p) (l^(alpha_p - 1) - l^(-2 alpha_p - 1)).
pub fn equibiaxial_nominal_stress(p: &OgdenParams, l: f64) -> f64 {
    p.terms()
        .map(|(mu, a)| 2.0 * mu / a * (l.powf(a - 1.0) - l.powf(-2.0 * a - 1.0)))
        .sum()
}

/// Pure-shear nominal stress at stretch `l`, F = diag(l, 1, 1/l):
/// P = sum_p (2 mu_p / alpha_p) (l^(alpha_p - 1) - l^(-alpha_p - 1)).
pub fn pure_shear_nominal_stress(p: &OgdenParams, l: f64) -> f64 {
    p.terms()
        .map(|(mu, a)| 2.0 * mu / a * (l.powf(a - 1.0) - l.powf(-a - 1.0)))
        .sum()
}

/// Simple-shear stress at shear `gamma`: the principal stretches are
/// l = sqrt(1 + gamma^2/4) + gamma/2, 1/l and 1, and
/// P12 = dW/dgamma = sum_p (2 mu_p / alpha_p) (l^alpha_p - l^-alpha_p) / (l + 1/l).
pub fn simple_shear_stress(p: &OgdenParams, gamma: f64) -> f64 {
    let l = (1.0 + gamma * gamma / 4.0).sqrt() + gamma / 2.0;
    p.terms()
        .map(|(mu, a)| 2.0 * mu / a * (l.powf(a) - l.powf(-a)) / (l + 1.0 / l))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_terms() -> OgdenParams {
        OgdenParams {
            mu1_pa: 300.0,
            alpha1: -12.0,
            mu2_pa: 150.0,
            alpha2: 3.5,
        }
    }

    fn sheared(g: f64) -> DMat3 {
        DMat3::from_cols(
            DVec3::new(1.1, 0.05, -0.02),
            DVec3::new(g, 0.9, 0.07),
            DVec3::new(0.03, -0.04, 1.05),
        )
    }

    #[test]
    fn the_eigenbasis_is_orthonormal_and_exact_also_for_repeated_eigenvalues() {
        let f = sheared(0.3);
        for a in [
            f.transpose() * f,
            DMat3::IDENTITY * 2.0,
            DMat3::from_diagonal(DVec3::new(1.0, 4.0, 1.0)),
        ] {
            let (l, n) = symmetric_eigen(a);
            let back = n * DMat3::from_diagonal(l) * n.transpose();
            assert!(
                (back - a).abs().to_cols_array().iter().all(|d| *d < 1e-13),
                "{back} vs {a}"
            );
            let ortho = n.transpose() * n - DMat3::IDENTITY;
            assert!(ortho.abs().to_cols_array().iter().all(|d| *d < 1e-13));
        }
    }

    /// P = dW/dF, by central differences of the energy.
    #[test]
    fn the_stress_is_the_derivative_of_the_energy() {
        let p = two_terms();
        for f in [
            sheared(0.3),
            sheared(-0.6),
            DMat3::from_diagonal(DVec3::new(0.7, 1.2, 1.1)),
        ] {
            let stress = first_piola(&p, f);
            let h = 1e-6;
            for c in 0..3 {
                for r in 0..3 {
                    let mut plus = f;
                    let mut minus = f;
                    plus.col_mut(c)[r] += h;
                    minus.col_mut(c)[r] -= h;
                    let fd = (strain_energy(&p, plus) - strain_energy(&p, minus)) / (2.0 * h);
                    let got = stress.col(c)[r];
                    assert!(
                        (got - fd).abs() < 1e-5 * (1.0 + fd.abs()),
                        "P[{r}{c}] {got} vs {fd}"
                    );
                }
            }
        }
    }

    /// The homogeneous closed forms are the tensor law's, the pressure of
    /// incompressibility taken from the stress-free faces.
    #[test]
    fn the_closed_forms_follow_from_the_tensor_law() {
        let p = two_terms();
        for l in [0.6, 0.85, 1.3, 1.8] {
            let f = DMat3::from_diagonal(DVec3::new(l, 1.0 / l.sqrt(), 1.0 / l.sqrt()));
            let s = first_piola(&p, f);
            // P11 - pressure F^-T_11 with the pressure from P22 = 0.
            let pressure = s.y_axis.y * f.y_axis.y;
            let p11 = s.x_axis.x - pressure / l;
            assert!((p11 - uniaxial_nominal_stress(&p, l)).abs() < 1e-9 * (1.0 + p11.abs()));
            let f = DMat3::from_diagonal(DVec3::new(l, l, 1.0 / (l * l)));
            let s = first_piola(&p, f);
            let pressure = s.z_axis.z * f.z_axis.z;
            let p11 = s.x_axis.x - pressure / l;
            assert!((p11 - equibiaxial_nominal_stress(&p, l)).abs() < 1e-9 * (1.0 + p11.abs()));
            let f = DMat3::from_diagonal(DVec3::new(l, 1.0, 1.0 / l));
            let s = first_piola(&p, f);
            let pressure = s.z_axis.z * f.z_axis.z;
            let p11 = s.x_axis.x - pressure / l;
            assert!((p11 - pure_shear_nominal_stress(&p, l)).abs() < 1e-9 * (1.0 + p11.abs()));
        }
        for g in [-0.8, 0.2, 1.1] {
            let mut f = DMat3::IDENTITY;
            f.y_axis.x = g;
            let p12 = first_piola(&p, f).y_axis.x;
            assert!((p12 - simple_shear_stress(&p, g)).abs() < 1e-9 * (1.0 + p12.abs()));
        }
    }

    /// Small strain: shear modulus sum mu_p; one term with alpha = 2 is
    /// neo-Hookean (Yeoh with C10 = mu / 2 alone).
    #[test]
    fn small_strain_modulus_and_the_neo_hookean_limit() {
        let p = two_terms();
        let g = 1e-6;
        assert!((simple_shear_stress(&p, g) / g - p.shear_modulus_pa()).abs() < 1e-3);
        let neo = OgdenParams {
            mu1_pa: 384.0,
            alpha1: 2.0,
            ..Default::default()
        };
        let yeoh = crate::terms::yeoh::YeohParams {
            c10_pa: 192.0,
            c20_pa: 0.0,
            ..Default::default()
        };
        let f = sheared(0.4);
        let d = first_piola(&neo, f) - crate::terms::yeoh::first_piola(&yeoh, f);
        assert!(d.abs().to_cols_array().iter().all(|x| *x < 1e-9), "{d}");
        // Stiffer in compression than in tension with a negative exponent.
        let brain = OgdenParams {
            mu1_pa: 700.0,
            alpha1: -19.0,
            ..Default::default()
        };
        assert!(-uniaxial_nominal_stress(&brain, 0.9) > 2.0 * uniaxial_nominal_stress(&brain, 1.1));
        assert!(p.check_exponents().is_ok());
        let flat = OgdenParams { alpha1: 0.0, ..p };
        assert!(flat.check_exponents().unwrap_err().contains("alpha1"));
        assert_eq!(OgdenParams::default().shear_modulus_pa(), 0.0);
        assert_eq!(first_piola(&OgdenParams::default(), f), DMat3::ZERO);
    }
}

#[cfg(test)]
mod eigen_tests {
    use super::*;

    fn jacobi_reference(a: DMat3) -> (DVec3, DMat3) {
        let mut m = [[0.0f64; 3]; 3];
        for (i, row) in m.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = a.col(j)[i];
            }
        }
        let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let size: f64 = m.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
        for _sweep in 0..16 {
            let off = (m[0][1] * m[0][1] + m[0][2] * m[0][2] + m[1][2] * m[1][2]).sqrt();
            if off <= 1e-15 * size {
                break;
            }
            for (p, q) in [(0, 1), (0, 2), (1, 2)] {
                jacobi_rotate(&mut m, &mut v, p, q);
            }
        }
        let values = DVec3::new(m[0][0], m[1][1], m[2][2]);
        let vectors = DMat3::from_cols(
            DVec3::new(v[0][0], v[1][0], v[2][0]),
            DVec3::new(v[0][1], v[1][1], v[2][1]),
            DVec3::new(v[0][2], v[1][2], v[2][2]),
        );
        (values, vectors)
    }

    /// One Jacobi rotation in the (p, q) plane that zeroes m[p][q]: m <- J^T m J,
    /// v <- v J.
    fn jacobi_rotate(m: &mut [[f64; 3]; 3], v: &mut [[f64; 3]; 3], p: usize, q: usize) {
        let apq = m[p][q];
        if apq == 0.0 {
            return;
        }
        let theta = (m[q][q] - m[p][p]) / (2.0 * apq);
        let sign = if theta >= 0.0 { 1.0 } else { -1.0 };
        let t = sign / (theta.abs() + (theta * theta + 1.0).sqrt());
        let c = 1.0 / (t * t + 1.0).sqrt();
        let s = t * c;
        for row in m.iter_mut() {
            let (mkp, mkq) = (row[p], row[q]);
            row[p] = c * mkp - s * mkq;
            row[q] = s * mkp + c * mkq;
        }
        for k in 0..3 {
            let (mpk, mqk) = (m[p][k], m[q][k]);
            m[p][k] = c * mpk - s * mqk;
            m[q][k] = s * mpk + c * mqk;
        }
        for row in v.iter_mut() {
            let (vkp, vkq) = (row[p], row[q]);
            row[p] = c * vkp - s * vkq;
            row[q] = s * vkp + c * vkq;
        }
    }

    #[test]
    fn agrees_with_jacobi_on_random_cases() {
        let mut state = 0x1234_5678_9abc_def1u64;
        let mut unit = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for k in 0..2000 {
            let mut a = DMat3::ZERO;
            for c in 0..3 {
                for r in 0..=c {
                    let v = unit() * 0.2;
                    a.col_mut(c)[r] = v;
                    a.col_mut(r)[c] = v;
                }
            }
            let (l1, _) = symmetric_eigen(a);
            let (l2, _) = jacobi_reference(a);
            let mut x = l1.to_array();
            let mut y = l2.to_array();
            x.sort_by(f64::total_cmp);
            y.sort_by(f64::total_cmp);
            for i in 0..3 {
                assert!(
                    (x[i] - y[i]).abs() < 1e-12,
                    "case {k}: {x:?} vs {y:?} of {a}"
                );
            }
        }
    }

    /// Seeded matrices C - I of deformation gradients near and far from
    /// rest, with repeated and nearly repeated stretches: finite,
    /// orthonormal and reconstructing to 1e-12 of the matrix's size.
    #[test]
    fn the_eigenproblem_holds_over_seeded_deformations() {
        let mut state = 0x9e3779b97f4a7c15u64;
        let mut unit = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for k in 0..20000 {
            let scale = [1e-90, 1e-15, 1e-12, 1e-9, 1e-5, 1e-2, 0.3][k % 7];
            let mut f = DMat3::IDENTITY;
            for c in 0..3 {
                for r in 0..3 {
                    f.col_mut(c)[r] += scale * unit();
                }
            }
            if k % 5 == 0 {
                // An axisymmetric stretch: two equal eigenvalues.
                f = DMat3::from_diagonal(DVec3::new(1.0 + scale, 1.0 - scale, 1.0 - scale));
            }
            let a = f.transpose() * f - DMat3::IDENTITY;
            let (l, n) = symmetric_eigen(a);
            let size = a.to_cols_array().iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!(l.is_finite() && n.is_finite(), "case {k}: {a} -> {l} {n}");
            let back = n * DMat3::from_diagonal(l) * n.transpose();
            let err = (back - a)
                .to_cols_array()
                .iter()
                .map(|x| x.abs())
                .fold(0.0, f64::max);
            assert!(
                err <= 1e-12 * size.max(1e-300),
                "case {k}: error {err:e} of {size:e}"
            );
            let ortho = (n.transpose() * n - DMat3::IDENTITY)
                .to_cols_array()
                .iter()
                .map(|x| x.abs())
                .fold(0.0, f64::max);
            assert!(ortho < 1e-12, "case {k}: orthonormality {ortho:e}");
            let p = OgdenParams {
                mu1_pa: 384.0,
                alpha1: 2.0,
                ..Default::default()
            };
            let stress = first_piola(&p, f);
            assert!(stress.is_finite(), "case {k}: {f} -> {stress}");
        }
    }
}
