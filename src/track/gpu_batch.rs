//! A window's batch of forward runs on the GPU: the nominal pattern, the
//! perturbed ones and the folds' nominal ones (see [`super::inverse`]), as
//! one [`GpuSimulation`] whose patterns continue from their branches'
//! states.
//!
//! Each pattern starts from its CPU simulation's state at the window's
//! start t0: u(n), v(n - 1/2), the internal variables (Prony history,
//! contractile rates) and the Coulomb stick anchors; the batch takes the
//! tracking's clock (t(n), n, dt(n - 1/2), the step to take and the steps
//! since the last critical-step check), with the smallest step of the
//! branches, so its steps are those a CPU run would take up to the
//! critical step's f32 rounding and the batch's common step. The channels'
//! activation curves are the window's knots with the lookahead's
//! ([`super::inverse`]'s `window_curves`). At each of the window's and the
//! lookahead's samples the displacements and the element outputs of every
//! pattern are read back: the targets' positions and each element's
//! largest von Mises strain; the targets' velocities at the window's end.
//!
//! Not on the GPU: the `hyoid` effect, whose seat's path differs between
//! patterns (a GPU batch shares its model's prescribed motions); the
//! tracking then runs its batch on the CPU.

use super::inverse::{sensor_positions_of, sensor_velocities_of, Target};
use super::registration::Registration;
use crate::backend::cpu::Simulation;
use crate::backend::gpu::{BatchOptions, GpuContext, GpuError, GpuSimulation};
use crate::model::SolverError;
use crate::terms::activation::ActivationCurve;

/// One pattern of a window's batch: the state it starts from and every
/// channel's activation curves.
pub struct WindowPattern<'a> {
    pub from: &'a Simulation,
    pub curves: Vec<Vec<ActivationCurve>>,
}

/// What one pattern's run observed.
#[derive(Clone, Debug, PartialEq)]
pub struct PatternRun {
    /// The targets' positions (mm, recording frame) at each of the
    /// window's samples, then the lookahead's.
    pub positions: Vec<Vec<[f64; 3]>>,
    /// The targets' velocities at the window's end, mm/s.
    pub velocities: Vec<[f64; 3]>,
    /// Each element's largest von Mises strain at those samples.
    pub peak_strain: Vec<f64>,
}

/// Runs `patterns` from their states at t0 over `sample_times` and on
/// over `ahead` (model clock, s) as one batch on `ctx`, the model and
/// clock those of `patterns[0].from`. A pattern's own failure is its
/// entry's error; a device failure is the call's.
pub fn run(
    ctx: &GpuContext,
    patterns: Vec<WindowPattern>,
    sample_times: &[f64],
    ahead: &[f64],
    targets: &[Target],
    reg: &Registration,
) -> Result<Vec<Result<PatternRun, SolverError>>, GpuError> {
    let Some(first) = patterns.first() else {
        return Ok(Vec::new());
    };
    let model = &first.from.model;
    let mut clock = first.from.clock();
    for p in &patterns {
        clock.dt_s = clock.dt_s.min(p.from.time_step());
    }
    let sims: Vec<&Simulation> = patterns.iter().map(|p| p.from).collect();
    let curves = patterns.into_iter().map(|p| p.curves).collect();
    let mut gpu = GpuSimulation::continuing(ctx, model, curves, clock, &BatchOptions::default())?;
    for (b, sim) in sims.iter().enumerate() {
        gpu.set_state(b, &sim.state.u, &sim.state.v)?;
        gpu.set_internal(b, sim.internal_state())?;
        gpu.set_stick_anchors(b, sim.stick_anchors())?;
    }
    let n = sims.len();
    let mut runs = vec![
        PatternRun {
            positions: Vec::new(),
            velocities: Vec::new(),
            peak_strain: vec![0.0; model.n_elements],
        };
        n
    ];
    for (i, &t) in sample_times.iter().chain(ahead).enumerate() {
        gpu.advance_to(t)?;
        let us = gpu.displacements()?;
        let outputs = gpu.element_outputs()?;
        for (b, run) in runs.iter_mut().enumerate() {
            if gpu.pattern_error(b).is_some() {
                continue;
            }
            run.positions
                .push(sensor_positions_of(&us[b], targets, reg));
            for (peak, o) in run.peak_strain.iter_mut().zip(&outputs[b]) {
                *peak = peak.max(o.von_mises_strain);
            }
        }
        if i + 1 == sample_times.len() {
            for (b, run) in runs.iter_mut().enumerate() {
                if gpu.pattern_error(b).is_none() {
                    run.velocities = sensor_velocities_of(&gpu.velocities_of(b)?, targets, reg);
                }
            }
        }
    }
    Ok(runs
        .into_iter()
        .enumerate()
        .map(|(b, run)| match gpu.pattern_error(b) {
            Some(e) => Err(e.copy()),
            None => Ok(run),
        })
        .collect())
}
