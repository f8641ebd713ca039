//! Stress and strain measures for output: Cauchy stress, von Mises stress,
//! and the von Mises equivalent of the logarithmic (Hencky) strain. The
//! WGSL twin is `shaders/terms/measures.wgsl`.

use crate::simd::{LaneMat3, Wide};
use glam::DMat3;

/// Cauchy stress sigma = P F^T / J.
pub fn cauchy(first_piola: DMat3, f: DMat3) -> DMat3 {
    cauchy_with_det(first_piola, f, f.determinant())
}

/// [`cauchy`] with J = det F known (`j`, as `f.determinant()` gives it).
#[inline(always)]
pub fn cauchy_with_det(first_piola: DMat3, f: DMat3, j: f64) -> DMat3 {
    first_piola * f.transpose() * (1.0 / j)
}

/// Von Mises stress sqrt(3/2 s:s) of a symmetric stress with deviator s, Pa.
pub fn von_mises_stress(sigma: DMat3) -> f64 {
    von_mises_stress_squared(sigma).max(0.0).sqrt()
}

/// The square of [`von_mises_stress`], 3/2 s:s, Pa^2: what a comparison
/// of two stresses needs, without the root.
#[inline(always)]
pub fn von_mises_stress_squared(sigma: DMat3) -> f64 {
    let s = symmetric_part(sigma);
    let (xx, yy, zz) = (s.x_axis.x, s.y_axis.y, s.z_axis.z);
    let (xy, yz, zx) = (s.y_axis.x, s.z_axis.y, s.x_axis.z);
    0.5 * ((xx - yy).powi(2) + (yy - zz).powi(2) + (zz - xx).powi(2))
        + 3.0 * (xy * xy + yz * yz + zx * zx)
}

/// The squared von Mises measure 3/2 s:s of the Kirchhoff stress
/// tau = P F^T = J sigma, Pa^2, from its upper triangle: tau is symmetric
/// for the stress of every term (P = F S, S symmetric), so this is
/// J^2 [`von_mises_stress_squared`] of [`cauchy`] but for rounding, at
/// 18 products for tau instead of 27 and no division. What the CPU's
/// tracking of the maxima compares at every step (the GPU reads its
/// outputs instead: no WGSL twin).
#[inline(always)]
pub fn kirchhoff_von_mises_squared(first_piola: DMat3, f: DMat3) -> f64 {
    kirchhoff_von_mises_squared_lanes(&LaneMat3::from(first_piola), &LaneMat3::from(f))
}

/// [`kirchhoff_von_mises_squared`] on every lane of a register of
/// elements (on one lane, `f64`, it is that function): the same products
/// summed in the same order, so each lane is the scalar value to the bit.
#[inline(always)]
pub fn kirchhoff_von_mises_squared_lanes<W: Wide>(first_piola: &LaneMat3<W>, f: &LaneMat3<W>) -> W {
    // tau_ij = sum_k P_ik F_jk over the columns k of P and F: the six
    // entries of the upper triangle.
    // (No closures around the register's operations: inside one, an
    // intrinsic stays a call; crate::simd.)
    let zero = W::splat(0.0);
    let (mut xx, mut yy, mut zz, mut xy, mut yz, mut zx) = (zero, zero, zero, zero, zero, zero);
    let pcs = [first_piola.x_axis, first_piola.y_axis, first_piola.z_axis];
    let fcs = [f.x_axis, f.y_axis, f.z_axis];
    for k in 0..3 {
        let (pc, fc) = (pcs[k], fcs[k]);
        xx = xx + pc.x * fc.x;
        yy = yy + pc.y * fc.y;
        zz = zz + pc.z * fc.z;
        xy = xy + pc.x * fc.y;
        yz = yz + pc.y * fc.z;
        zx = zx + pc.z * fc.x;
    }
    let (a, b, c) = (xx - yy, yy - zz, zz - xx);
    W::splat(0.5) * ((a * a + b * b) + c * c) + W::splat(3.0) * ((xy * xy + yz * yz) + zx * zx)
}

#[inline(always)]
fn symmetric_part(m: DMat3) -> DMat3 {
    (m + m.transpose()) * 0.5
}

/// Eigenvalues of a symmetric 3x3 matrix, ascending (Smith 1961, the
/// trigonometric closed form).
pub fn symmetric_eigenvalues(m: DMat3) -> [f64; 3] {
    let m = symmetric_part(m);
    let (a11, a22, a33) = (m.x_axis.x, m.y_axis.y, m.z_axis.z);
    let (a12, a23, a13) = (m.y_axis.x, m.z_axis.y, m.z_axis.x);
    let p1 = a12 * a12 + a13 * a13 + a23 * a23;
    let q = (a11 + a22 + a33) / 3.0;
    let p2 = (a11 - q).powi(2) + (a22 - q).powi(2) + (a33 - q).powi(2) + 2.0 * p1;
    if p2 <= 1e-300 {
        return [a11, a22, a33].map(|v| v).into_sorted();
    }
    let p = (p2 / 6.0).sqrt();
    let b = (m - DMat3::IDENTITY * q) * (1.0 / p);
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let e1 = q + 2.0 * p * phi.cos();
    let e3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    let e2 = 3.0 * q - e1 - e3;
    [e3, e2, e1]
}

trait IntoSorted {
    fn into_sorted(self) -> Self;
}
impl IntoSorted for [f64; 3] {
    fn into_sorted(mut self) -> Self {
        self.sort_by(|a, b| a.total_cmp(b));
        self
    }
}

/// Von Mises equivalent strain of the principal logarithmic strains
/// e_i = ln(lambda_i) (lambda_i^2 the eigenvalues of C = F^T F), with the
/// effective Poisson ratio 1/2 of an incompressible solid, as ANSYS reports it:
/// e_eq = (2/3) sqrt(((e1 - e2)^2 + (e2 - e3)^2 + (e3 - e1)^2) / 2).
/// In uniaxial incompressible stretch it equals |ln lambda|.
pub fn von_mises_strain(f: DMat3) -> f64 {
    let c = f.transpose() * f;
    let ev = symmetric_eigenvalues(c);
    let e = ev.map(|v| 0.5 * v.max(1e-300).ln());
    (2.0 / 3.0)
        * (0.5 * ((e[0] - e[1]).powi(2) + (e[1] - e[2]).powi(2) + (e[2] - e[0]).powi(2))).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// The Kirchhoff measure of a stress P = F S (S symmetric) is J^2 times
    /// the Cauchy measure, under a pressure far above the deviatoric part
    /// too.
    #[test]
    fn the_kirchhoff_measure_is_j_squared_times_the_cauchy_one() {
        let f = DMat3::from_cols(
            DVec3::new(1.2, 0.1, -0.05),
            DVec3::new(0.03, 0.9, 0.2),
            DVec3::new(-0.1, 0.07, 1.05),
        );
        let j = f.determinant();
        let s = DMat3::from_cols(
            DVec3::new(300.0, 40.0, -25.0),
            DVec3::new(40.0, -120.0, 60.0),
            DVec3::new(-25.0, 60.0, 80.0),
        );
        for pressure in [0.0, 1e5, 1e8] {
            // The pressure as a PK2 term: S = -p J C^-1.
            let c_inv = (f.transpose() * f).inverse();
            let p = f * (s - c_inv * (pressure * j));
            let cauchy_squared = von_mises_stress_squared(cauchy(p, f));
            let tau2 = kirchhoff_von_mises_squared(p, f);
            let relative = (tau2 - j * j * cauchy_squared).abs() / tau2;
            assert!(relative < 1e-9, "pressure {pressure}: {relative}");
        }
    }

    #[test]
    fn uniaxial_measures() {
        let l: f64 = 1.5;
        let f = DMat3::from_diagonal(DVec3::new(l, 1.0 / l.sqrt(), 1.0 / l.sqrt()));
        assert!((von_mises_strain(f) - l.ln()).abs() < 1e-12);
        let sigma = DMat3::from_diagonal(DVec3::new(100.0, 0.0, 0.0));
        assert!((von_mises_stress(sigma) - 100.0).abs() < 1e-12);
        let ev = symmetric_eigenvalues(DMat3::from_cols(
            DVec3::new(2.0, 1.0, 0.0),
            DVec3::new(1.0, 2.0, 0.0),
            DVec3::new(0.0, 0.0, 5.0),
        ));
        assert!(
            (ev[0] - 1.0).abs() < 1e-12
                && (ev[1] - 3.0).abs() < 1e-12
                && (ev[2] - 5.0).abs() < 1e-12
        );
    }
}
