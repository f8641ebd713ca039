//! The isochoric part of the passive tissue: the uncoupled Yeoh law with
//! an optional Mooney-Rivlin C01 term.
//!
//! Strain energy per reference volume (the volumetric part U(J) is
//! [`super::volumetric`]):
//!
//! W_iso(F) = C10 (I1bar - 3) + C20 (I1bar - 3)^2 + C30 (I1bar - 3)^3
//!            + C01 (I2bar - 3),
//!
//! with J = det F, C = F^T F, I1bar = J^(-2/3) tr C and
//! I2bar = J^(-4/3) (tr(C)^2 - tr(C^2)) / 2. The C01 term defaults to 0,
//! which is the chapter's law.
//!
//! Its first Piola-Kirchhoff stress, with W1 = dW/dI1bar:
//!
//! P_iso = 2 W1 J^(-2/3) (F - (tr C / 3) F^-T)
//!       + 2 C01 J^(-4/3) (I1 F - F C - (2/3) I2 F^-T).
//!
//! The small-strain shear modulus is mu = 2 (C10 + C01); the chapter's
//! tissue has mu = 384 Pa. The WGSL twin is `shaders/terms/yeoh.wgsl`.

use crate::element::{inverse_transpose_and_det, trace_ftf};
use crate::params::Range;
use glam::DMat3;

crate::params::parameters! {
    /// The Yeoh (and Mooney C01) coefficients of the passive tissue
    /// (scenario section `[material]`).
    pub struct YeohParams {
        /// C10, Pa: the linear term, half the small-strain shear modulus.
        c10_pa: f64 = 192.0, unit "Pa", range Range::closed(1e-3, 1e9),
            source "Gerard et al. (2005), fitted to the ex vivo indentation of a fresh cadaver tongue (the chapter, eq. 1)", short "c10";
        /// C20, Pa: the quadratic term, the stiffening at large strain (or,
        /// negative, the softening of rubber at moderate strain; the law
        /// must then stay stable, [`YeohParams::check_stable`]).
        c20_pa: f64 = 90.0, unit "Pa", range Range::closed(-1e9, 1e9),
            source "Gerard et al. (2005)", short "c20";
        /// C30, Pa: a cubic term (negative only where the law stays stable).
        c30_pa: f64 = 0.0, unit "Pa", range Range::closed(-1e9, 1e9),
            source "0: the chapter's law has two terms", short "c30";
        /// C01, Pa: the Mooney-Rivlin I2bar term.
        c01_pa: f64 = 0.0, unit "Pa", range Range::closed(0.0, 1e9),
            source "0: the chapter's law has no I2 dependence", short "c01";
    }
    gpu YeohGpu;
}

impl YeohParams {
    /// The "muscle tone" set of Buchaillard et al. (2007, 2009):
    /// C10 = 1037 Pa, C20 = 486 Pa.
    pub fn muscle_tone() -> Self {
        YeohParams {
            c10_pa: 1037.0,
            c20_pa: 486.0,
            ..Default::default()
        }
    }

    /// Small-strain (equilibrium) shear modulus mu = 2 (C10 + C01), Pa.
    pub fn shear_modulus_pa(&self) -> f64 {
        2.0 * (self.c10_pa + self.c01_pa)
    }

    /// Checks that the law is stable at every strain: dW/dI1bar =
    /// C10 + 2 C20 x + 3 C30 x^2 > 0 for every x = I1bar - 3 >= 0 (a
    /// positive secant shear modulus), which the solver needs since it may
    /// take the tissue to any strain. With C20 < 0 this asks for C30 > 0
    /// and C20^2 < 3 C10 C30 (the classic three-term fits of rubber); a
    /// negative C30 fails at large strain. Returns where it fails.
    pub fn check_stable(&self) -> Result<(), String> {
        let (c1, c2, c3) = (self.c10_pa, self.c20_pa, self.c30_pa);
        // The minimum of the quadratic over x >= 0.
        let x_min = if c3 > 0.0 && c2 < 0.0 {
            -c2 / (3.0 * c3)
        } else {
            0.0
        };
        let unstable_at = if c3 < 0.0 || (c3 == 0.0 && c2 < 0.0) {
            // Decreasing without bound: W1 = 0 at the positive root.
            let x0 = if c3 == 0.0 {
                -c1 / (2.0 * c2)
            } else {
                (-c2 - (c2 * c2 - 3.0 * c1 * c3).sqrt()) / (3.0 * c3)
            };
            Some(x0.max(0.0))
        } else if dw_di1bar(self, x_min) <= 0.0 {
            Some(x_min)
        } else {
            None
        };
        match unstable_at {
            None => Ok(()),
            Some(x) => Err(format!(
                "the Yeoh law (C10 = {c1} Pa, C20 = {c2} Pa, C30 = {c3} Pa) is unstable at large strain: dW/dI1bar <= 0 from I1bar - 3 = {x:.4}; a negative C20 needs C30 > 0 with C20^2 < 3 C10 C30, and C30 must not be negative"
            )),
        }
    }

    /// The tangent shear modulus at I1bar - 3 = `i1m3` (>= 0), Pa: an upper
    /// bound of the isochoric law's stiffness in any direction, for the
    /// stable time step,
    /// mu_t = 2 W1 + 4 (2 C20 + 6 C30 x) x + 2 C01 (1 + x), x = I1bar - 3.
    #[inline]
    pub fn tangent_shear_modulus_pa(&self, i1m3: f64) -> f64 {
        2.0 * dw_di1bar(self, i1m3)
            + 4.0 * (2.0 * self.c20_pa + 6.0 * self.c30_pa * i1m3) * i1m3
            + 2.0 * self.c01_pa * (1.0 + i1m3)
    }
}

/// dW/dI1bar for the Yeoh polynomial at I1bar - 3 = `i1m3`.
#[inline]
pub fn dw_di1bar(p: &YeohParams, i1m3: f64) -> f64 {
    p.c10_pa + 2.0 * p.c20_pa * i1m3 + 3.0 * p.c30_pa * i1m3 * i1m3
}

/// The isochoric strain energy per reference volume W_iso(F), J/m^3.
pub fn strain_energy(p: &YeohParams, f: DMat3) -> f64 {
    let j = f.determinant();
    let i1 = trace_ftf(f);
    let i1m3 = j.powf(-2.0 / 3.0) * i1 - 3.0;
    let c = f.transpose() * f;
    let i2 = 0.5 * (i1 * i1 - trace_ftf(c));
    let i2m3 = j.powf(-4.0 / 3.0) * i2 - 3.0;
    p.c10_pa * i1m3 + p.c20_pa * i1m3 * i1m3 + p.c30_pa * i1m3 * i1m3 * i1m3 + p.c01_pa * i2m3
}

/// The isochoric first Piola-Kirchhoff stress P_iso(F), Pa. Its pull-back
/// F^-1 P_iso drives the Prony series ([`super::prony`]).
pub fn first_piola(p: &YeohParams, f: DMat3) -> DMat3 {
    let (f_inv_t, j) = inverse_transpose_and_det(f);
    first_piola_from(p, f, f_inv_t, j.ln())
}

/// P_iso given F^-T and ln J (J^(-2/3) = exp(-2/3 ln J), which reuses the
/// logarithm the volumetric part needs).
#[inline(always)]
pub fn first_piola_from(p: &YeohParams, f: DMat3, f_inv_t: DMat3, ln_j: f64) -> DMat3 {
    first_piola_and_i1bar(p, f, f_inv_t, ln_j).0
}

/// [`first_piola_from`], with the isochoric invariant
/// I1bar = J^(-2/3) tr(F^T F) it is made from (which the CPU's tracking of
/// the strain maxima compares: [`crate::model::state::MusclePeaks`]).
#[inline(always)]
pub fn first_piola_and_i1bar(p: &YeohParams, f: DMat3, f_inv_t: DMat3, ln_j: f64) -> (DMat3, f64) {
    let i1 = trace_ftf(f);
    let j23 = (-2.0 / 3.0 * ln_j).exp();
    let i1bar = j23 * i1;
    let w1 = dw_di1bar(p, i1bar - 3.0);
    let mut pk = (f - f_inv_t * (i1 / 3.0)) * (2.0 * w1 * j23);
    if p.c01_pa != 0.0 {
        let c = f.transpose() * f;
        let i2 = 0.5 * (i1 * i1 - trace_ftf(c));
        pk += (f * i1 - f * c - f_inv_t * (2.0 / 3.0 * i2)) * (2.0 * p.c01_pa * j23 * j23);
    }
    (pk, i1bar)
}

/// Uniaxial nominal stress (force per reference area) of the incompressible
/// law in homogeneous uniaxial tension or compression at stretch `l`:
/// P = 2 (l - l^-2) (W1(I1 = l^2 + 2/l) + C01 / l).
pub fn uniaxial_nominal_stress(p: &YeohParams, l: f64) -> f64 {
    let i1m3 = l * l + 2.0 / l - 3.0;
    2.0 * (l - 1.0 / (l * l)) * (dw_di1bar(p, i1m3) + p.c01_pa / l)
}

/// Equibiaxial nominal stress (force per reference area, in either
/// stretched direction) of the incompressible law at stretch `l` in two
/// directions, F = diag(l, l, l^-2), the thickness stress-free:
/// P = 2 (l - l^-5) (W1(I1 = 2 l^2 + l^-4) + l^2 C01).
pub fn equibiaxial_nominal_stress(p: &YeohParams, l: f64) -> f64 {
    let i1m3 = 2.0 * l * l + 1.0 / l.powi(4) - 3.0;
    2.0 * (l - 1.0 / l.powi(5)) * (dw_di1bar(p, i1m3) + l * l * p.c01_pa)
}

/// Pure-shear (planar tension) nominal stress of the incompressible law at
/// stretch `l`, the width held, F = diag(l, 1, 1/l), the thickness
/// stress-free: P = 2 (l - l^-3) (W1(I1 = l^2 + 1 + l^-2) + C01).
pub fn pure_shear_nominal_stress(p: &YeohParams, l: f64) -> f64 {
    let i1m3 = l * l + 1.0 / (l * l) - 2.0;
    2.0 * (l - 1.0 / l.powi(3)) * (dw_di1bar(p, i1m3) + p.c01_pa)
}

/// Simple-shear nominal shear stress of the incompressible law at shear
/// `gamma`: P12 = 2 gamma (W1(I1 = 3 + gamma^2) + C01).
pub fn simple_shear_stress(p: &YeohParams, gamma: f64) -> f64 {
    2.0 * gamma * (dw_di1bar(p, gamma * gamma) + p.c01_pa)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ParamSet;
    use glam::DVec3;

    #[test]
    fn isochoric_stress_is_the_derivative_of_isochoric_energy() {
        let p = YeohParams {
            c30_pa: 40.0,
            c01_pa: 70.0,
            ..Default::default()
        };
        let f = DMat3::from_cols(
            DVec3::new(1.1, 0.05, -0.02),
            DVec3::new(0.1, 0.9, 0.03),
            DVec3::new(-0.04, 0.07, 1.05),
        );
        let pk = first_piola(&p, f);
        let h = 1e-6;
        for c in 0..3 {
            for r in 0..3 {
                let (mut fp, mut fm) = (f, f);
                fp.col_mut(c)[r] += h;
                fm.col_mut(c)[r] -= h;
                let fd = (strain_energy(&p, fp) - strain_energy(&p, fm)) / (2.0 * h);
                let an = pk.col(c)[r];
                assert!(
                    (fd - an).abs() < 1e-5 * (1.0 + an.abs()),
                    "({r},{c}): {fd} vs {an}"
                );
            }
        }
    }

    #[test]
    fn ranges_are_checked() {
        let p = YeohParams {
            c10_pa: -1.0,
            ..Default::default()
        };
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("c10_pa"), "{e}");
    }
}
