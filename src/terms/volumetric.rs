//! The volumetric part of the passive tissue: the penalty that makes it
//! nearly incompressible,
//!
//! U(J) = kappa/2 (ln J)^2,   P_vol = dU/dF = kappa ln J F^-T,
//!
//! kappa the bulk modulus. The logarithmic form is chosen over
//! kappa/2 (J - 1)^2 because it grows without bound as J -> 0 (an element
//! cannot be squeezed through zero volume at finite energy) and is
//! symmetric in the sense U(J) = U(1/J). The chapter's model is
//! incompressible; this is the penalty form of that constraint. Its
//! dilatational wave speed sqrt(kappa / rho) sets the explicit time step.
//! The WGSL twin is `shaders/terms/volumetric.wgsl`.

use crate::params::Range;
use glam::DMat3;

crate::params::parameters! {
    /// The bulk modulus of the volumetric penalty (scenario section
    /// `[material]`).
    pub struct VolumetricParams {
        /// Bulk modulus kappa, Pa. About 1300 times the default shear
        /// modulus (Poisson's ratio 0.4998): the active stresses of the
        /// chapter's activations (about 10 kPa) then change the volume by
        /// well under 1% (a test checks it), while the dilatational wave
        /// speed (22 m/s), which sets the time step, stays low.
        bulk_modulus_pa: f64 = 5.0e5, unit "Pa", range Range::closed(1.0, 1e12),
            source "glossa's choice: nearly incompressible (nu = 0.4998) at a time step the chapter's runs afford", short "bulk_modulus";
    }
    gpu VolumetricGpu;
}

/// P_vol = kappa ln J F^-T, Pa, given F^-T and ln J.
#[inline(always)]
pub fn first_piola(p: &VolumetricParams, f_inv_t: DMat3, ln_j: f64) -> DMat3 {
    f_inv_t * (p.bulk_modulus_pa * ln_j)
}

/// U = kappa/2 (ln J)^2 per reference volume, J/m^3.
#[inline]
pub fn strain_energy(p: &VolumetricParams, ln_j: f64) -> f64 {
    0.5 * p.bulk_modulus_pa * ln_j * ln_j
}

/// The modulus of the dilatational wave, Pa: kappa (the 4/3 mu of the
/// isochoric part is added by the caller).
#[inline]
pub fn wave_modulus_pa(p: &VolumetricParams) -> f64 {
    p.bulk_modulus_pa
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn stress_is_the_derivative_of_energy() {
        let p = VolumetricParams {
            bulk_modulus_pa: 3e4,
        };
        let f = DMat3::from_cols(
            DVec3::new(1.1, 0.05, -0.02),
            DVec3::new(0.1, 0.9, 0.03),
            DVec3::new(-0.04, 0.07, 1.05),
        );
        let energy = |f: DMat3| strain_energy(&p, f.determinant().ln());
        let pk = first_piola(&p, f.inverse().transpose(), f.determinant().ln());
        let h = 1e-6;
        for c in 0..3 {
            for r in 0..3 {
                let (mut fp, mut fm) = (f, f);
                fp.col_mut(c)[r] += h;
                fm.col_mut(c)[r] -= h;
                let fd = (energy(fp) - energy(fm)) / (2.0 * h);
                let an = pk.col(c)[r];
                assert!(
                    (fd - an).abs() < 1e-5 * (1.0 + an.abs()),
                    "({r},{c}): {fd} vs {an}"
                );
            }
        }
    }
}
