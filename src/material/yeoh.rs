//! Uncoupled Yeoh hyperelasticity with a volumetric penalty.
//!
//! Strain energy per reference volume:
//!
//! W(F) = C10 (I1bar - 3) + C20 (I1bar - 3)^2 + C30 (I1bar - 3)^3
//!        + C01 (I2bar - 3) + U(J),
//! U(J) = kappa/2 (ln J)^2,
//!
//! with J = det F, C = F^T F, I1bar = J^(-2/3) tr C and
//! I2bar = J^(-4/3) (tr(C)^2 - tr(C^2)) / 2. The C01 term (Mooney-Rivlin
//! I2 dependence) defaults to 0, which is the chapter's law. The logarithmic penalty
//! is chosen over kappa/2 (J - 1)^2 because it grows without bound as J -> 0
//! (an element cannot be squeezed through zero volume at finite energy) and
//! is symmetric in the sense U(J) = U(1/J).
//!
//! First Piola-Kirchhoff stress, with W1 = dW/dI1bar:
//!
//! P = 2 W1 J^(-2/3) (F - (tr C / 3) F^-T)
//!   + 2 C01 J^(-4/3) (I1 F - F C - (2/3) I2 F^-T) + kappa ln J F^-T.
//!
//! The small-strain shear modulus is mu = 2 (C10 + C01); the chapter's
//! tissue has mu = 384 Pa. An optional Prony series ([`PronySeries`], see
//! [`super::viscoelastic`]) makes the isochoric part viscoelastic; by
//! default it has no terms.

use super::viscoelastic::PronySeries;
use super::{check_range, MaterialError};
use glam::DMat3;

/// Passive tissue parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TissueParams {
    /// C10, Pa. Default 192 Pa: Gerard et al. (2005), fitted to the ex vivo
    /// indentation of a fresh cadaver tongue (the chapter, eq. 1).
    pub c10_pa: f64,
    /// C20, Pa. Default 90 Pa (Gerard et al. 2005).
    pub c20_pa: f64,
    /// C30, Pa. Default 0 (the chapter's law has two terms).
    pub c30_pa: f64,
    /// C01, Pa: the Mooney-Rivlin I2bar term. Default 0 (the chapter's law
    /// has no I2 dependence).
    pub c01_pa: f64,
    /// Bulk modulus kappa of the volumetric penalty, Pa. Default 0.5 MPa,
    /// about 1300 times the shear modulus (Poisson's ratio 0.4998): the
    /// active stresses of the chapter's activations (about 10 kPa) then
    /// change the volume by well under 1% (a test checks it), while the
    /// dilatational wave speed (22 m/s), which sets the time step, stays
    /// low. The chapter's model is incompressible; this is the penalty form
    /// of that constraint.
    pub bulk_modulus_pa: f64,
    /// Density, kg/m^3. Default 1040 (the chapter, section 3.2).
    pub density_kg_m3: f64,
    /// Prony series of the isochoric stress (viscoelasticity). Default: no
    /// terms (elastic).
    pub prony: PronySeries,
}

impl Default for TissueParams {
    fn default() -> Self {
        TissueParams {
            c10_pa: 192.0,
            c20_pa: 90.0,
            c30_pa: 0.0,
            c01_pa: 0.0,
            bulk_modulus_pa: 5.0e5,
            density_kg_m3: 1040.0,
            prony: PronySeries::default(),
        }
    }
}

impl TissueParams {
    /// The "muscle tone" set of Buchaillard et al. (2007, 2009):
    /// C10 = 1037 Pa, C20 = 486 Pa.
    pub fn muscle_tone() -> Self {
        TissueParams {
            c10_pa: 1037.0,
            c20_pa: 486.0,
            ..Default::default()
        }
    }

    /// Small-strain (equilibrium) shear modulus mu = 2 (C10 + C01), Pa.
    pub fn shear_modulus_pa(&self) -> f64 {
        2.0 * (self.c10_pa + self.c01_pa)
    }

    /// Checks every parameter's range.
    pub fn validate(&self) -> Result<(), MaterialError> {
        check_range("c10_pa", self.c10_pa, 1e-3, 1e9, "0 < C10 <= 1 GPa")?;
        check_range("c20_pa", self.c20_pa, 0.0, 1e9, "0 <= C20 <= 1 GPa")?;
        check_range("c30_pa", self.c30_pa, 0.0, 1e9, "0 <= C30 <= 1 GPa")?;
        check_range("c01_pa", self.c01_pa, 0.0, 1e9, "0 <= C01 <= 1 GPa")?;
        self.prony.validate()?;
        check_range(
            "bulk_modulus_pa",
            self.bulk_modulus_pa,
            self.c10_pa,
            1e12,
            "C10 <= kappa <= 1 TPa",
        )?;
        check_range(
            "density_kg_m3",
            self.density_kg_m3,
            1.0,
            1e5,
            "1 <= rho <= 1e5 kg/m^3",
        )?;
        Ok(())
    }
}

/// dW/dI1bar for the Yeoh polynomial at I1bar - 3 = `i1m3`.
#[inline]
pub fn dw_di1bar(p: &TissueParams, i1m3: f64) -> f64 {
    p.c10_pa + 2.0 * p.c20_pa * i1m3 + 3.0 * p.c30_pa * i1m3 * i1m3
}

/// Strain energy per reference volume, J/m^3.
pub fn strain_energy(p: &TissueParams, f: DMat3) -> f64 {
    let j = f.determinant();
    let i1 = trace_ftf(f);
    let i1m3 = j.powf(-2.0 / 3.0) * i1 - 3.0;
    let ln_j = j.ln();
    let c = f.transpose() * f;
    let i2 = 0.5 * (i1 * i1 - trace_ftf(c));
    let i2m3 = j.powf(-4.0 / 3.0) * i2 - 3.0;
    p.c10_pa * i1m3
        + p.c20_pa * i1m3 * i1m3
        + p.c30_pa * i1m3 * i1m3 * i1m3
        + p.c01_pa * i2m3
        + 0.5 * p.bulk_modulus_pa * ln_j * ln_j
}

/// tr(F^T F).
#[inline]
pub fn trace_ftf(f: DMat3) -> f64 {
    f.x_axis.length_squared() + f.y_axis.length_squared() + f.z_axis.length_squared()
}

/// First Piola-Kirchhoff stress P = dW/dF, Pa (the equilibrium response:
/// without the viscous stresses of the Prony series).
#[inline(always)]
pub fn first_piola(p: &TissueParams, f: DMat3) -> DMat3 {
    let (f_inv_t, j) = inverse_transpose_and_det(f);
    let ln_j = j.ln();
    isochoric_from(p, f, f_inv_t, ln_j) + f_inv_t * (p.bulk_modulus_pa * ln_j)
}

/// F^-T and J = det F from the cofactor matrix cof F = J F^-T, whose columns
/// are cross products of the columns of F (cheaper than det plus inverse).
#[inline(always)]
pub fn inverse_transpose_and_det(f: DMat3) -> (DMat3, f64) {
    let cof = DMat3::from_cols(
        f.y_axis.cross(f.z_axis),
        f.z_axis.cross(f.x_axis),
        f.x_axis.cross(f.y_axis),
    );
    let j = f.x_axis.dot(cof.x_axis);
    (cof * (1.0 / j), j)
}

/// The isochoric part of P (the Yeoh and C01 terms, without the
/// volumetric penalty), Pa. Its pull-back F^-1 P_iso drives the Prony series.
pub fn first_piola_isochoric(p: &TissueParams, f: DMat3) -> DMat3 {
    let (f_inv_t, j) = inverse_transpose_and_det(f);
    isochoric_from(p, f, f_inv_t, j.ln())
}

/// P_iso given F^-T and ln J (J^(-2/3) = exp(-2/3 ln J), which reuses the
/// logarithm the volumetric part needs).
#[inline(always)]
fn isochoric_from(p: &TissueParams, f: DMat3, f_inv_t: DMat3, ln_j: f64) -> DMat3 {
    let i1 = trace_ftf(f);
    let j23 = (-2.0 / 3.0 * ln_j).exp();
    let w1 = dw_di1bar(p, j23 * i1 - 3.0);
    let mut pk = (f - f_inv_t * (i1 / 3.0)) * (2.0 * w1 * j23);
    if p.c01_pa != 0.0 {
        let c = f.transpose() * f;
        let i2 = 0.5 * (i1 * i1 - trace_ftf(c));
        pk += (f * i1 - f * c - f_inv_t * (2.0 / 3.0 * i2)) * (2.0 * p.c01_pa * j23 * j23);
    }
    pk
}

/// Uniaxial nominal stress (force per reference area) of the incompressible
/// law in homogeneous uniaxial tension or compression at stretch `l`:
/// P = 2 (l - l^-2) (W1(I1 = l^2 + 2/l) + C01 / l).
pub fn uniaxial_nominal_stress(p: &TissueParams, l: f64) -> f64 {
    let i1m3 = l * l + 2.0 / l - 3.0;
    2.0 * (l - 1.0 / (l * l)) * (dw_di1bar(p, i1m3) + p.c01_pa / l)
}

/// Simple-shear nominal shear stress of the incompressible law at shear
/// `gamma`: P12 = 2 gamma (W1(I1 = 3 + gamma^2) + C01).
pub fn simple_shear_stress(p: &TissueParams, gamma: f64) -> f64 {
    2.0 * gamma * (dw_di1bar(p, gamma * gamma) + p.c01_pa)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn stiff_penalty() -> TissueParams {
        TissueParams {
            bulk_modulus_pa: 1e9,
            ..Default::default()
        }
    }

    fn with_c01() -> TissueParams {
        TissueParams {
            c01_pa: 150.0,
            c30_pa: 20.0,
            bulk_modulus_pa: 1e9,
            ..Default::default()
        }
    }

    /// The lateral stretch that makes the lateral stress vanish, found by
    /// bisection on the compressible law, for a uniaxial stretch `l`.
    fn uniaxial_state(p: &TissueParams, l: f64) -> DMat3 {
        let (mut lo, mut hi) = (0.2, 3.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            let f = DMat3::from_diagonal(DVec3::new(l, mid, mid));
            if first_piola(p, f).y_axis.y > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let t = 0.5 * (lo + hi);
        DMat3::from_diagonal(DVec3::new(l, t, t))
    }

    #[test]
    fn uniaxial_tension_and_compression_match_the_closed_form() {
        for p in [stiff_penalty(), with_c01()] {
            for l in [0.6, 0.8, 0.95, 1.05, 1.3, 1.6] {
                let f = uniaxial_state(&p, l);
                let p11 = first_piola(&p, f).x_axis.x;
                let exact = uniaxial_nominal_stress(&p, l);
                assert!(
                    ((p11 - exact) / exact).abs() < 5e-3,
                    "stretch {l}: {p11} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn simple_shear_matches_the_closed_form() {
        for p in [stiff_penalty(), with_c01()] {
            for g in [0.1, 0.5, 1.0, 1.5] {
                let f = DMat3::from_cols(DVec3::X, DVec3::new(g, 1.0, 0.0), DVec3::Z);
                // P = F S; the shear component P12 is row 0, column 1.
                let p12 = first_piola(&p, f).y_axis.x;
                let exact = simple_shear_stress(&p, g);
                assert!(
                    ((p12 - exact) / exact).abs() < 5e-3,
                    "shear {g}: {p12} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn stress_is_the_derivative_of_energy() {
        let p = TissueParams {
            c30_pa: 40.0,
            c01_pa: 70.0,
            bulk_modulus_pa: 5e4,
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
                let mut fp = f;
                let mut fm = f;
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
    fn rotation_gives_zero_stress() {
        let p = TissueParams::default();
        let r = DMat3::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7);
        let pk = first_piola(&p, r);
        for c in 0..3 {
            assert!(pk.col(c).length() < 1e-9);
        }
    }

    #[test]
    fn ranges_are_checked() {
        let mut p = TissueParams::default();
        p.c10_pa = -1.0;
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("c10_pa"), "{e}");
    }
}
