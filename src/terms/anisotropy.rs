//! The passive anisotropy of the tissue: a transversely isotropic
//! reinforcement along a fibre direction a0, with the muscle's passive
//! fibre law ([`super::fibre`], Blemker, Pinsky & Delp 2005) in its own
//! stiffness. The WGSL twin is `shaders/terms/anisotropy.wgsl`.
//!
//! With the fibre stretch lambda = |F a0| the reinforcement carries the
//! nominal stress (force per reference area across the fibre)
//!
//! s(lambda) = k_f fP(lambda),  fP = 0 for lambda <= 1,
//! fP = exp(b (lambda - 1)) - 1 up to lambda*, then its tangent line,
//!
//! (k_f = `fibre_stiffness_pa`, b = `fibre_exponent`, lambda* =
//! `fibre_linear_stretch`: the muscle's curve with P1 sigma_max = k_f),
//! from the energy W_f = k_f integral_1^lambda fP, and adds
//!
//! P_f = (s / lambda) (F a0) (x) a0
//!
//! to the isotropic tissue's stress. Like the muscle's passive fibres it
//! resists stretching along a0 only: a tissue compressed along its fibres
//! responds as the isotropic matrix, one compressed across them is held
//! by the fibres the lateral expansion stretches. The reinforcement is
//! elastic (the Prony series acts on the isotropic stress) and not active.
//!
//! In a model, each element with a reinforcement has a fibre entry of the
//! channel [`TISSUE_FIBRE`] (`crate::model::FibreEntry`) beside its
//! muscles' fibres: a uniform direction, or its first muscle's.

use crate::params::Range;
use crate::simd::Wide;
use crate::terms::fibre;
use glam::{DMat3, DVec3};

/// The channel of a fibre entry that is the tissue's reinforcement, not a
/// muscle's fibre (no activation, the law of this module).
pub const TISSUE_FIBRE: u32 = u32::MAX;

crate::params::parameters! {
    /// The tissue's passive fibre reinforcement (scenario section
    /// `[material.anisotropy]`). Off by default (k_f = 0: isotropic).
    pub struct AnisotropyParams {
        /// k_f, Pa: the stiffness of the reinforcement, P1 sigma_max of
        /// the muscle's passive curve.
        fibre_stiffness_pa: f64 = 0.0, unit "Pa", range Range::closed(0.0, 1e9),
            source "0: the chapter's tissue is isotropic", short "fibre_stiffness";
        /// b: the exponent of the passive curve.
        fibre_exponent: f64 = 6.6, unit "-", range Range::closed(0.01, 100.0),
            source "Blemker, Pinsky & Delp (2005), P2 of the muscle's passive curve", short "fibre_exponent";
        /// lambda*: the stretch beyond which the curve is linear.
        fibre_linear_stretch: f64 = 1.4, unit "-", range Range::closed(1.01, 5.0),
            source "Blemker, Pinsky & Delp (2005)";
    }
    gpu AnisotropyGpu;
}

impl AnisotropyParams {
    /// Whether the tissue has a reinforcement (k_f > 0).
    pub fn is_active(&self) -> bool {
        self.fibre_stiffness_pa > 0.0
    }

    /// The muscle fibre law's passive parameters with this curve (P1 = 1,
    /// sigma_max = k_f), so that the curve and its energy are the muscle's.
    fn as_fibre(&self) -> fibre::FibreParams {
        fibre::FibreParams {
            sigma_max_pa: self.fibre_stiffness_pa,
            passive_p1: 1.0,
            passive_p2: self.fibre_exponent,
            passive_linear_stretch: self.fibre_linear_stretch,
            ..Default::default()
        }
    }
}

/// Nominal stress s(lambda) = k_f fP(lambda), Pa.
#[inline(always)]
pub fn nominal_stress<W: Wide>(p: &AnisotropyParams, stretch: W) -> W {
    let f = p.as_fibre();
    W::splat(f.sigma_max_pa) * fibre::passive(&f, stretch)
}

/// Energy per reference volume W_f = k_f integral_1^lambda fP, J/m^3.
pub fn energy(p: &AnisotropyParams, stretch: f64) -> f64 {
    fibre::passive_energy(&p.as_fibre(), stretch)
}

/// The reinforcement's first Piola-Kirchhoff stress at F along a0 (a unit
/// vector), Pa.
#[inline(always)]
pub fn first_piola(p: &AnisotropyParams, f: DMat3, a0: DVec3) -> DMat3 {
    let stretch = (f * a0).length();
    fibre::fibre_first_piola(f, a0, nominal_stress(p, stretch), stretch)
}

/// An upper bound of the reinforcement's tangent stiffness
/// ds/dlambda + s/lambda over stretches in (0, max_stretch], Pa, for the
/// stable time step (the muscle fibre's bound without activation).
pub fn stiffness_bound(p: &AnisotropyParams, max_stretch: f64) -> f64 {
    fibre::fibre_stiffness_bound(&p.as_fibre(), 0.0, max_stretch)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reinforced() -> AnisotropyParams {
        AnisotropyParams {
            fibre_stiffness_pa: 250.0,
            fibre_exponent: 4.0,
            ..Default::default()
        }
    }

    #[test]
    fn stress_is_the_derivative_of_energy_in_f() {
        let p = reinforced();
        let a0 = DVec3::new(0.3, 1.0, -0.4).normalize();
        let f = DMat3::from_cols(
            DVec3::new(1.1, 0.1, 0.05),
            DVec3::new(0.2, 1.35, 0.0),
            DVec3::new(0.0, 0.2, 0.9),
        );
        let pf = first_piola(&p, f, a0);
        let w = |f: DMat3| energy(&p, (f * a0).length());
        let h = 1e-6;
        for c in 0..3 {
            for r in 0..3 {
                let (mut fp, mut fm) = (f, f);
                fp.col_mut(c)[r] += h;
                fm.col_mut(c)[r] -= h;
                let fd = (w(fp) - w(fm)) / (2.0 * h);
                let an = pf.col(c)[r];
                assert!(
                    (fd - an).abs() < 1e-5 * (1.0 + an.abs()),
                    "({r},{c}): {fd} vs {an}"
                );
            }
        }
    }

    #[test]
    fn compressed_along_the_fibre_it_carries_nothing() {
        let p = reinforced();
        let f = DMat3::from_diagonal(DVec3::new(0.7, 1.2, 1.2));
        assert_eq!(first_piola(&p, f, DVec3::X), DMat3::ZERO);
        // Across: the lateral stretch 1.2 loads it, s = k_f (e^(b 0.2) - 1).
        let pf = first_piola(&p, f, DVec3::Y);
        let s = 250.0 * ((4.0f64 * 0.2).exp() - 1.0);
        assert!((pf.y_axis.y - s).abs() < 1e-12 * s);
        assert!(pf.x_axis.x == 0.0 && pf.z_axis.z == 0.0);
    }

    #[test]
    fn the_default_is_isotropic_and_the_bound_holds() {
        assert!(!AnisotropyParams::default().is_active());
        let p = reinforced();
        for l in [0.5, 1.0, 1.1, 1.3, 1.5] {
            let h = 1e-6;
            let ds = (nominal_stress(&p, l + h) - nominal_stress(&p, l - h)) / (2.0 * h);
            let k = ds + nominal_stress(&p, l) / l;
            assert!(k <= stiffness_bound(&p, l) * (1.0 + 1e-9), "l {l}: {k}");
        }
    }
}
