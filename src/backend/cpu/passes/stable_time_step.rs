//! Pass `stable_time_step` (twin of `shaders/passes/stable_time_step.wgsl`).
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
//! mu_t the Yeoh tangent shear modulus at the current I1bar (with the C01
//! term, and times 1 + sum g_i for a viscoelastic tissue) and E_fibre the
//! sum over the element's fibres of an upper bound of their tangent
//! stiffness at the current stretch and activation (dilatational and active
//! fibre waves, as the issue asks), the series elastic element's
//! sigma_max a fL / eps_se included (the stiffness of the contractile
//! element's Maxwell branch, see [`crate::terms::fibre`]). By Irons' element eigenvalue theorem the
//! mesh's omega_max is at most the largest element's, so the minimum over
//! elements is a safe step.

use crate::element::{deformation_gradient, trace_ftf};
use crate::model::{Model, SolverError};
use crate::terms::{fibre, volumetric};
use glam::DVec3;
use rayon::prelude::*;

/// Critical step of element `e` at displacement `u`, activation `activation`.
pub fn element_critical_step(model: &Model, e: usize, u: &[[f64; 3]], activation: &[f64]) -> f64 {
    let conn = &model.elements[e];
    let b = &model.gradients[e];
    let (f, _) = deformation_gradient(conn, b, u, u);
    let j = f.determinant();
    if !(j > 0.0) {
        return 0.0;
    }
    let f_inv_t = f.inverse().transpose();
    let mut bb = 0.0;
    for ba in b {
        bb += (f_inv_t * DVec3::from_array(*ba)).length_squared();
    }
    let t = &model.tissue;
    let i1m3 = j.powf(-2.0 / 3.0) * trace_ftf(f) - 3.0;
    let i1m3 = i1m3.max(0.0);
    // Tangent shear modulus, times 1 + sum g_i for the instantaneous
    // response of a viscoelastic tissue (1 when elastic).
    let mu_t = t.yeoh.tangent_shear_modulus_pa(i1m3) * t.prony.instantaneous_factor();
    let mut modulus = volumetric::wave_modulus_pa(&t.volumetric)
        + 4.0 / 3.0 * mu_t
        + model.hourglass_coefficient_mu();
    let lo = model.fibre_offsets[e] as usize;
    let hi = model.fibre_offsets[e + 1] as usize;
    for entry in &model.fibres[lo..hi] {
        let stretch = (f * DVec3::from_array(entry.direction)).length();
        // 10% of headroom: the stretch cannot grow more than that before
        // the next check, check_interval steps later.
        modulus += fibre::fibre_stiffness_bound(
            &model.fibre,
            activation[entry.channel as usize],
            1.1 * stretch,
        );
    }
    let c2 = modulus / t.mass.density_kg_m3;
    let omega = (8.0 * c2 * bb).sqrt();
    2.0 / omega
}

/// The smaller of two (critical step, element) pairs, the lower element on
/// a tie: the reduction of [`stable_time_step`], whatever the order.
#[inline]
pub fn smaller(a: (f64, usize), b: (f64, usize)) -> (f64, usize) {
    if b.0 < a.0 || (b.0 == a.0 && b.1 < a.1) {
        b
    } else {
        a
    }
}

/// The smallest critical step over all elements, s, and the element that sets it.
pub fn stable_time_step(model: &Model, u: &[[f64; 3]], activation: &[f64]) -> (f64, usize) {
    let step = |e: usize| (element_critical_step(model, e, u, activation), e);
    if crate::backend::cpu::parallel(model.n_elements) {
        (0..model.n_elements)
            .into_par_iter()
            .with_min_len(256)
            .map(step)
            .reduce(|| (f64::INFINITY, usize::MAX), smaller)
    } else {
        (0..model.n_elements)
            .map(step)
            .fold((f64::INFINITY, usize::MAX), smaller)
    }
}

/// A run's first step, s, and the element whose critical step bounds it,
/// on both backends: `safety` times the critical step of the undeformed
/// mesh at the run's largest activation `largest_activation` (safe
/// before the first re-evaluation, whatever the activations do); or the
/// fixed step, refused above that critical step; or the initial step
/// (`initial_dt_s`), refused above the critical step at the activations
/// of t = 0 `starting_activation` (per channel), after which the step is
/// re-evaluated as usual.
pub fn first_time_step(
    model: &Model,
    largest_activation: f64,
    starting_activation: &[f64],
) -> Result<(f64, usize), SolverError> {
    let zero = vec![[0.0; 3]; model.n_nodes];
    let ts = &model.time_step;
    if let (Some(initial), Some(_)) = (ts.initial_dt_s, ts.fixed_dt_s) {
        return Err(SolverError::Config(format!(
            "solver.time_step: initial_dt_s = {initial:e} s beside fixed_dt_s; give one of them"
        )));
    }
    if let Some(initial) = ts.initial_dt_s {
        let (critical, element) = stable_time_step(model, &zero, starting_activation);
        if initial > critical {
            return Err(SolverError::UnstableInitialStep {
                initial_s: initial,
                critical_s: critical,
                element: model.element_ids[element],
            });
        }
        return Ok((initial, element));
    }
    let full = vec![largest_activation; model.channels.len()];
    let (critical, element) = stable_time_step(model, &zero, &full);
    match ts.fixed_dt_s {
        Some(fixed) if fixed > critical => Err(SolverError::UnstableTimeStep {
            fixed_s: fixed,
            critical_s: critical,
            element: model.element_ids[element],
        }),
        Some(fixed) => Ok((fixed, element)),
        None => Ok((ts.safety * critical, element)),
    }
}
