//! The passive tissue: the sum of its terms, as the element passes and
//! the calibration's homogeneous forward models evaluate it.
//!
//! W(F) = W_iso(F) + U(J): the isochoric Yeoh law ([`yeoh`]) with optional
//! Ogden terms ([`ogden`]) and the volumetric penalty ([`volumetric`]), with an optional Prony series on
//! the isochoric stress ([`prony`]), an optional passive fibre
//! reinforcement along a direction ([`anisotropy`]) and the tissue's
//! density. Together they are the `[material]` section of a scenario.

use crate::element::inverse_transpose_and_det;
use crate::params::{ParamError, ParamSet, Range};
use crate::terms::anisotropy::{self, AnisotropyParams};
use crate::terms::ogden::{self, OgdenParams};
use crate::terms::prony::PronySeries;
use crate::terms::volumetric::{self, VolumetricParams};
use crate::terms::yeoh::{self, YeohParams};
use glam::{DMat3, DVec3};

crate::params::parameters! {
    /// The tissue's mass (scenario section `[material]`).
    pub struct MassParams {
        /// Density, kg/m^3.
        density_kg_m3: f64 = 1040.0, unit "kg/m^3", range Range::closed(1.0, 1e5),
            source "the chapter, section 3.2", short "density";
    }
}

/// The passive tissue's parameters.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct TissueParams {
    pub yeoh: YeohParams,
    /// Ogden terms of the isochoric tissue, added to the Yeoh law.
    /// Default: none.
    pub ogden: OgdenParams,
    pub volumetric: VolumetricParams,
    pub mass: MassParams,
    /// Prony series of the isochoric stress (viscoelasticity). Default: no
    /// terms (elastic).
    pub prony: PronySeries,
    /// The passive fibre reinforcement. Default: none (isotropic).
    pub anisotropy: AnisotropyParams,
}

/// Where the tissue's fibre reinforcement runs in a model
/// (`[material.anisotropy] direction`).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FibreDirection {
    /// Along each element's first muscle fibre; elements outside the
    /// muscles are isotropic.
    #[default]
    Muscles,
    /// One unit direction in the model's frame, in every element.
    Uniform([f64; 3]),
}

impl TissueParams {
    /// The "muscle tone" set of Buchaillard et al. (2007, 2009):
    /// C10 = 1037 Pa, C20 = 486 Pa ([`YeohParams::muscle_tone`]).
    pub fn muscle_tone() -> Self {
        TissueParams {
            yeoh: YeohParams::muscle_tone(),
            ..Default::default()
        }
    }

    /// Small-strain (equilibrium) shear modulus mu = 2 (C10 + C01) +
    /// sum_p mu_p (Ogden), Pa.
    pub fn shear_modulus_pa(&self) -> f64 {
        self.yeoh.shear_modulus_pa() + self.ogden.shear_modulus_pa()
    }

    /// The isochoric law's tangent shear modulus at F (an upper bound of
    /// its stiffness in any direction, for the stable time step), Pa:
    /// Yeoh's at I1bar - 3 = `i1m3` plus the Ogden terms' at F's
    /// principal stretches.
    pub fn tangent_shear_modulus_pa(&self, f: DMat3, i1m3: f64) -> f64 {
        let mut mu = self.yeoh.tangent_shear_modulus_pa(i1m3);
        if self.ogden.is_active() {
            mu += self
                .ogden
                .tangent_shear_modulus_pa(ogden::principal_stretches(f).0);
        }
        mu
    }

    /// The isochoric first Piola-Kirchhoff stress (Yeoh and Ogden), Pa:
    /// what drives the Prony series.
    pub fn isochoric_first_piola(&self, f: DMat3) -> DMat3 {
        yeoh::first_piola(&self.yeoh, f) + ogden::first_piola(&self.ogden, f)
    }

    /// Checks every parameter's range, that the bulk modulus is at least
    /// C10 (a penalty softer than the tissue is no penalty), that an active
    /// Ogden term's exponent is not 0 and that the Yeoh law is stable at
    /// every strain ([`YeohParams::check_stable`]).
    pub fn validate(&self) -> Result<(), ParamError> {
        self.validate_at_bounded_strain()?;
        self.check_stable()
    }

    /// [`TissueParams::validate`] without the stability at every strain:
    /// for a use that bounds the strain itself and checks the law's
    /// stability there (the calibration's homogeneous tests, over the
    /// data's range).
    pub fn validate_at_bounded_strain(&self) -> Result<(), ParamError> {
        self.yeoh.validate()?;
        self.ogden.validate()?;
        self.volumetric.validate()?;
        self.mass.validate()?;
        self.prony.validate()?;
        self.anisotropy.validate()?;
        self.check_penalty()
    }

    /// The checks across terms (see [`TissueParams::validate`]).
    pub fn check_consistency(&self) -> Result<(), ParamError> {
        self.check_penalty()?;
        self.check_stable()
    }

    fn check_stable(&self) -> Result<(), ParamError> {
        self.yeoh
            .check_stable()
            .map_err(|message| ParamError::Inconsistent { message })
    }

    fn check_penalty(&self) -> Result<(), ParamError> {
        self.ogden
            .check_exponents()
            .map_err(|message| ParamError::Inconsistent { message })?;
        if self.volumetric.bulk_modulus_pa < self.yeoh.c10_pa {
            return Err(ParamError::Inconsistent {
                message: format!(
                    "bulk_modulus_pa = {} is below C10 = {} Pa: the volumetric penalty must be at least C10",
                    self.volumetric.bulk_modulus_pa, self.yeoh.c10_pa
                ),
            });
        }
        Ok(())
    }

    /// Strain energy per reference volume W_iso(F) + U(J), J/m^3.
    pub fn strain_energy(&self, f: DMat3) -> f64 {
        yeoh::strain_energy(&self.yeoh, f)
            + ogden::strain_energy(&self.ogden, f)
            + volumetric::strain_energy(&self.volumetric, f.determinant().ln())
    }

    /// First Piola-Kirchhoff stress P = dW/dF, Pa (the equilibrium
    /// response: without the viscous stresses of the Prony series).
    #[inline(always)]
    pub fn first_piola(&self, f: DMat3) -> DMat3 {
        let (f_inv_t, j) = inverse_transpose_and_det(f);
        let ln_j = j.ln();
        yeoh::first_piola_from(&self.yeoh, f, f_inv_t, ln_j)
            + ogden::first_piola(&self.ogden, f)
            + volumetric::first_piola(&self.volumetric, f_inv_t, ln_j)
    }

    /// [`TissueParams::first_piola`] with the fibre reinforcement along
    /// the unit vector `fibre` added (none: isotropic, or no direction).
    #[inline]
    pub fn first_piola_along(&self, f: DMat3, fibre: Option<DVec3>) -> DMat3 {
        self.first_piola(f) + self.reinforcement(f, fibre)
    }

    /// The fibre reinforcement's stress alone along `fibre`, Pa (zero
    /// without a direction or a reinforcement).
    #[inline]
    pub fn reinforcement(&self, f: DMat3, fibre: Option<DVec3>) -> DMat3 {
        match fibre {
            Some(a0) if self.anisotropy.is_active() => {
                anisotropy::first_piola(&self.anisotropy, f, a0)
            }
            _ => DMat3::ZERO,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn stiff_penalty() -> TissueParams {
        TissueParams {
            volumetric: VolumetricParams {
                bulk_modulus_pa: 1e9,
            },
            ..Default::default()
        }
    }

    fn with_c01() -> TissueParams {
        TissueParams {
            yeoh: YeohParams {
                c01_pa: 150.0,
                c30_pa: 20.0,
                ..Default::default()
            },
            volumetric: VolumetricParams {
                bulk_modulus_pa: 1e9,
            },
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
            if p.first_piola(f).y_axis.y > 0.0 {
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
                let p11 = p.first_piola(f).x_axis.x;
                let exact = yeoh::uniaxial_nominal_stress(&p.yeoh, l);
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
                let p12 = p.first_piola(f).y_axis.x;
                let exact = yeoh::simple_shear_stress(&p.yeoh, g);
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
            yeoh: YeohParams {
                c30_pa: 40.0,
                c01_pa: 70.0,
                ..Default::default()
            },
            volumetric: VolumetricParams {
                bulk_modulus_pa: 5e4,
            },
            ..Default::default()
        };
        let f = DMat3::from_cols(
            DVec3::new(1.1, 0.05, -0.02),
            DVec3::new(0.1, 0.9, 0.03),
            DVec3::new(-0.04, 0.07, 1.05),
        );
        let pk = p.first_piola(f);
        let h = 1e-6;
        for c in 0..3 {
            for r in 0..3 {
                let mut fp = f;
                let mut fm = f;
                fp.col_mut(c)[r] += h;
                fm.col_mut(c)[r] -= h;
                let fd = (p.strain_energy(fp) - p.strain_energy(fm)) / (2.0 * h);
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
        let pk = p.first_piola(r);
        for c in 0..3 {
            assert!(pk.col(c).length() < 1e-9);
        }
    }

    #[test]
    fn ranges_and_consistency_are_checked() {
        let mut p = TissueParams::default();
        p.yeoh.c10_pa = -1.0;
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("c10_pa"), "{e}");
        let mut p = TissueParams::default();
        p.volumetric.bulk_modulus_pa = 100.0;
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("bulk_modulus_pa") && e.contains("C10"), "{e}");
    }
}
