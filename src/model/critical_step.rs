//! The critical step of an element, the law behind the `stable_time_step`
//! pass (src/backend/cpu/passes/stable_time_step.rs and its WGSL twin
//! shaders/passes/stable_time_step.wgsl) and behind mass scaling
//! ([`super::mass_scaling`]).
//!
//! The critical step of a one-point hexahedron with lumped mass follows
//! from its largest eigenfrequency (Flanagan & Belytschko 1981):
//!
//! omega_max^2 <= 8 c^2 sum_a |b_a|^2,  dt_crit = 2 / omega_max,
//!
//! with b_a = F^-T B_a the current gradients and c the largest wave speed
//! the current tangent allows:
//!
//! rho c^2 = kappa + 4/3 mu_t + alpha_hg mu + E_fibre,
//!
//! rho the element's density (the tissue's, times the element's mass scale
//! where mass scaling added mass to its nodes: [`Model::mass_scale`]),
//! mu_t the Yeoh tangent shear modulus at the current I1bar (with the C01
//! term, and times 1 + sum g_i for a viscoelastic tissue; the isochoric and
//! hourglass shares times the stiffening of the element's active muscles,
//! [`Model::element_stiffening`]) and E_fibre the
//! sum over the element's fibres of an upper bound of their tangent
//! stiffness at the current stretch and activation (dilatational and active
//! fibre waves), the series elastic element's sigma_max a fL / eps_se
//! included (the stiffness of the contractile element's Maxwell branch,
//! see [`crate::terms::fibre`]). By Irons' element eigenvalue theorem the
//! mesh's omega_max is at most the largest element's, the elements' mass
//! matrices being their shares of the lumped masses (rho_e V_e / 8 at each
//! node, mass scaling's included), so the minimum over elements is a safe
//! step.

use super::Model;
use crate::element::{deformation_gradient, trace_ftf};
use crate::terms::{anisotropy, fibre, volumetric};
use glam::DVec3;

/// The terms of an element's critical step: the geometric factor
/// sum_a |b_a|^2 and the wave modulus rho c^2 with its parts, at one
/// displacement and activation. The element's density is the tissue's times
/// its mass scale ([`Model::mass_scale`], 1 unless mass scaling added mass
/// to its nodes).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepTerms {
    /// sum_a |F^-T B_a|^2, 1/m^2.
    pub gradient_sum_per_m2: f64,
    /// rho c^2, Pa: the sum of the four parts below, in that order.
    pub modulus_pa: f64,
    /// The volumetric (bulk) part, kappa.
    pub bulk_pa: f64,
    /// The shear part, 4/3 mu_t.
    pub shear_pa: f64,
    /// The hourglass control's part, alpha_hg mu.
    pub hourglass_pa: f64,
    /// The fibres' part (the series elastic element's included).
    pub fibre_pa: f64,
    /// The element's density, kg/m^3.
    pub density_kg_m3: f64,
}

impl StepTerms {
    /// The critical step 2 / omega_max, omega_max^2 = 8 c^2 sum |b_a|^2, s.
    #[inline]
    pub fn critical_step_s(&self) -> f64 {
        let c2 = self.modulus_pa / self.density_kg_m3;
        let omega = (8.0 * c2 * self.gradient_sum_per_m2).sqrt();
        2.0 / omega
    }

    /// The element's size for the step: the edge of a cube of the same
    /// geometric factor (for a cube of edge a, 8 sum |b_a|^2 = 12 / a^2, so
    /// that the step is a / (sqrt(3) c)), m.
    pub fn size_m(&self) -> f64 {
        (12.0 / (8.0 * self.gradient_sum_per_m2)).sqrt()
    }
}

/// The terms of the critical step of element `e` at displacement `u` and
/// activation `activation`; None when the element is inverted (det F <= 0).
#[inline]
pub fn element_step_terms(
    model: &Model,
    e: usize,
    u: &[[f64; 3]],
    activation: &[f64],
) -> Option<StepTerms> {
    let conn = &model.elements[e];
    let b = &model.gradients[e];
    let (f, _) = deformation_gradient(conn, b, u, u);
    let j = f.determinant();
    if !(j > 0.0) {
        return None;
    }
    let f_inv_t = f.inverse().transpose();
    let mut bb = 0.0;
    for ba in b {
        bb += (f_inv_t * DVec3::from_array(*ba)).length_squared();
    }
    let t = &model.tissue;
    let i1m3 = j.powf(-2.0 / 3.0) * trace_ftf(f) - 3.0;
    let i1m3 = i1m3.max(0.0);
    // Tangent shear modulus, times 1 + sum g_i w(I1bar) for the
    // instantaneous response of a viscoelastic tissue (1 when elastic).
    // Both scaled by the stiffening of the element's active muscles (the
    // Prony terms' share a little more than needed: they relax the passive
    // stress).
    let stiffening = model.element_stiffening(e, activation);
    let mu_t =
        t.tangent_shear_modulus_pa(f, i1m3) * t.prony.instantaneous_factor_at(i1m3) * stiffening;
    let bulk_pa = volumetric::wave_modulus_pa(&t.volumetric);
    let shear_pa = 4.0 / 3.0 * mu_t;
    let hourglass_pa = model.hourglass_coefficient_mu() * stiffening;
    let mut modulus = bulk_pa + shear_pa + hourglass_pa;
    let mut fibre_pa = 0.0;
    let lo = model.fibre_offsets[e] as usize;
    let hi = model.fibre_offsets[e + 1] as usize;
    for entry in &model.fibres[lo..hi] {
        let stretch = (f * DVec3::from_array(entry.direction)).length();
        // 10% of headroom: the stretch cannot grow more than that before
        // the next check, check_interval steps later.
        let k = if entry.channel == anisotropy::TISSUE_FIBRE {
            anisotropy::stiffness_bound(&t.anisotropy, 1.1 * stretch)
        } else {
            fibre::fibre_stiffness_bound(
                &model.fibre,
                activation[entry.channel as usize],
                1.1 * stretch,
            )
        };
        modulus += k;
        fibre_pa += k;
    }
    Some(StepTerms {
        gradient_sum_per_m2: bb,
        modulus_pa: modulus,
        bulk_pa,
        shear_pa,
        hourglass_pa,
        fibre_pa,
        density_kg_m3: t.mass.density_kg_m3 * model.mass_scale[e],
    })
}
