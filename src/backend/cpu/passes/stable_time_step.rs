//! Pass `stable_time_step` (twin of `shaders/passes/stable_time_step.wgsl`):
//! the smallest critical step over the elements, and the element that sets
//! it. Each element's critical step is the law of
//! [`crate::model::critical_step`] (Flanagan & Belytschko's bound with the
//! current gradients, wave moduli and the element's density).

use crate::model::critical_step::element_step_terms;
use crate::model::{Model, SolverError};
use rayon::prelude::*;

/// Critical step of element `e` at displacement `u`, activation
/// `activation` (0 for an inverted element).
#[inline]
pub fn element_critical_step(model: &Model, e: usize, u: &[[f64; 3]], activation: &[f64]) -> f64 {
    element_step_terms(model, e, u, activation).map_or(0.0, |t| t.critical_step_s())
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
