//! The one run driver: every simulation glossa runs (`glossa simulate`,
//! `glossa sweep`, `glossa figure`, the calibration's solver kinds) goes
//! through here.
//!
//! - [`backend`]: `--backend auto|gpu|cpu`, resolved once, the fall-back
//!   to the CPU and its log line;
//! - [`Run`]: one model on the chosen backend (the CPU's
//!   [`Simulation`], or a GPU batch of one), with one set of methods
//!   whichever it is;
//! - [`drive`]: the checkpoint loop, advancing a run through a list of
//!   times, reporting progress and handing each checkpoint to the caller
//!   (who writes frames, keeps a state, reads a force);
//! - [`batch`]: many activation patterns of one model at once (the GPU
//!   batch, or the CPU's patterns in parallel), each pattern's final state
//!   handed to the caller;
//! - [`simulate`]: a scenario run to its outputs (frames and summary);
//! - [`budget`]: the steps and frames of a run, estimated before it
//!   starts, and their limits.

pub mod backend;
pub mod batch;
pub mod budget;
pub mod simulate;

pub use backend::{select_backend, select_logged, Backend, BackendChoice};

use crate::backend::cpu::passes::element_outputs::ElementOutput;
use crate::backend::cpu::Simulation;
use crate::backend::gpu::{GpuContext, GpuError, GpuSimulation};
use crate::model::state::{MuscleMaxima, MusclePeaks};
use crate::model::{DisplacementPeak, Energies, Model, SolverError, TimeStepStats};
use std::sync::atomic::{AtomicI32, Ordering};

/// Why a run failed: the run's own errors, or the GPU's.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Glossa(#[from] crate::Error),
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// A stop was asked for (by the signal `signal`, e.g. SIGINT), and the
    /// run stopped between steps at `time_s`.
    #[error("stopped by {} at t = {time_s} s", signal_name(*.signal))]
    Interrupted { signal: i32, time_s: f64 },
}

/// Where a run is asked to stop between steps: 0 while it may go on, else
/// the number of the signal that asked (the command line's handler of
/// SIGINT and SIGTERM stores it; nothing else is done in the handler).
pub type StopRequest = AtomicI32;

/// SIGINT, SIGTERM (the same numbers on every Unix), or "signal N".
pub fn signal_name(signal: i32) -> String {
    match signal {
        2 => "SIGINT".into(),
        15 => "SIGTERM".into(),
        n => format!("signal {n}"),
    }
}

/// The signal a stop was asked for with, if one was.
pub fn stop_requested(stop: &StopRequest) -> Option<i32> {
    match stop.load(Ordering::SeqCst) {
        0 => None,
        signal => Some(signal),
    }
}

impl From<SolverError> for RunError {
    fn from(e: SolverError) -> RunError {
        RunError::Glossa(e.into())
    }
}

/// What the progress callback is told.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    pub time_s: f64,
    pub duration_s: f64,
    pub steps: u64,
    pub wall_s: f64,
}

/// A single run on the GPU backend ([`GpuSimulation`], a batch of one),
/// with the last displacements read back.
pub struct GpuRun {
    sim: GpuSimulation,
    u: Vec<[f64; 3]>,
    /// The time `u` was read at (NaN: not yet).
    u_time: f64,
    /// Where the run stopped, when it failed.
    failed_at: Option<(f64, u64)>,
    /// The largest displacement read back so far (after each call of
    /// [`Run::advance_to`], not after every step).
    peak: DisplacementPeak,
    /// The muscles' maxima from the element outputs read back so far
    /// (after each call of [`Run::advance_to`], and at the frames).
    muscle_peaks: MusclePeaks,
}

impl GpuRun {
    /// The model with its own activations on `ctx`.
    pub fn new(ctx: &GpuContext, model: &Model) -> Result<GpuRun, GpuError> {
        let sim = GpuSimulation::single(ctx, model)?;
        Ok(GpuRun {
            u: vec![[0.0; 3]; model.n_nodes],
            u_time: f64::NAN,
            sim,
            failed_at: None,
            peak: DisplacementPeak::default(),
            muscle_peaks: MusclePeaks::new(model.n_elements, &model.muscle_sets),
        })
    }

    pub fn simulation(&self) -> &GpuSimulation {
        &self.sim
    }

    fn displacements(&mut self) -> Result<&[[f64; 3]], GpuError> {
        if self.u_time.to_bits() != self.sim.time().to_bits() {
            self.u = self.sim.displacements_of(0)?;
            self.u_time = self.sim.time();
        }
        Ok(&self.u)
    }

    /// A CPU simulation holding this run's current state (for the
    /// quantities the GPU does not compute: energies, reaction forces).
    fn cpu_copy(&mut self) -> Result<Simulation, RunError> {
        let u = self.displacements()?.to_vec();
        let v = self.sim.velocities_of(0)?;
        let mut cpu = Simulation::new(self.sim.model().clone())?;
        cpu.state.u = u;
        cpu.state.v = v;
        cpu.state.time = self.sim.time();
        cpu.state.step = self.sim.step_count();
        cpu.state.dt_previous = self.sim.time_step();
        cpu.set_internal_state(self.sim.internal_of(0)?);
        Ok(cpu)
    }
}

/// One model on one backend.
#[allow(clippy::large_enum_variant)]
pub enum Run {
    Cpu(Simulation),
    Gpu(GpuRun),
}

impl Run {
    /// Starts `model` from rest on `backend`.
    pub fn start(model: Model, backend: &Backend) -> Result<Run, RunError> {
        match backend {
            Backend::Cpu => Ok(Run::Cpu(Simulation::new(model)?)),
            Backend::Gpu(ctx) => Ok(Run::Gpu(GpuRun::new(ctx, &model)?)),
        }
    }

    pub fn model(&self) -> &Model {
        match self {
            Run::Cpu(s) => &s.model,
            Run::Gpu(g) => g.sim.model(),
        }
    }

    /// t(n), s (for a failed run: where it stopped).
    pub fn time(&self) -> f64 {
        match self {
            Run::Cpu(s) => s.state.time,
            Run::Gpu(g) => g.failed_at.map_or(g.sim.time(), |(t, _)| t),
        }
    }

    /// n.
    pub fn steps(&self) -> u64 {
        match self {
            Run::Cpu(s) => s.state.step,
            Run::Gpu(g) => g.failed_at.map_or(g.sim.step_count(), |(_, n)| n),
        }
    }

    pub fn time_step_stats(&self) -> TimeStepStats {
        match self {
            Run::Cpu(s) => s.time_step_stats(),
            Run::Gpu(g) => g.sim.time_step_stats(),
        }
    }

    /// Steps until t = `time` exactly (the last step shortened).
    pub fn advance_to(&mut self, time: f64) -> Result<(), RunError> {
        match self {
            Run::Cpu(s) => Ok(s.advance_to(time)?),
            Run::Gpu(g) => {
                g.sim.advance_to(time)?;
                if let Some(e) = g.sim.pattern_error(0) {
                    let e = e.copy();
                    g.failed_at = e.stopped_at();
                    return Err(e.into());
                }
                let time = g.sim.time();
                let mut peak = g.peak;
                peak.observe(g.displacements()?, time);
                g.peak = peak;
                let outputs = g.sim.element_outputs()?.swap_remove(0);
                g.muscle_peaks.observe_outputs(&outputs);
                Ok(())
            }
        }
    }

    /// The largest displacement reached so far: checked after every step on
    /// the CPU; on the GPU at the end of each [`Run::advance_to`] (the
    /// displacements stay on the device between), so there it can miss a
    /// peak between two calls.
    pub fn displacement_peak(&self) -> DisplacementPeak {
        match self {
            Run::Cpu(s) => s.displacement_peak(),
            Run::Gpu(g) => g.peak,
        }
    }

    /// Each muscle's largest von Mises strain and stress so far, in the
    /// order of `Model::muscle_sets`: on the CPU from every step's element
    /// pass; on the GPU from the element outputs read back at the end of
    /// each [`Run::advance_to`]; on both from every
    /// [`Run::element_outputs`].
    pub fn muscle_peaks(&self) -> Vec<MuscleMaxima> {
        match self {
            Run::Cpu(s) => s.muscle_peaks().maxima(),
            Run::Gpu(g) => g.muscle_peaks.maxima(),
        }
    }

    /// Whether the largest displacement and the muscles' maxima are checked
    /// after every step (the CPU) or only at the end of each
    /// [`Run::advance_to`] (the GPU).
    pub fn peak_every_step(&self) -> bool {
        matches!(self, Run::Cpu(_))
    }

    /// Displacements u(n), m.
    pub fn displacements(&mut self) -> Result<&[[f64; 3]], RunError> {
        match self {
            Run::Cpu(s) => Ok(&s.state.u),
            Run::Gpu(g) => Ok(g.displacements()?),
        }
    }

    /// Element output fields at the current state (taken into the
    /// muscles' maxima: see [`Run::muscle_peaks`]).
    pub fn element_outputs(&mut self, out: &mut Vec<ElementOutput>) -> Result<(), RunError> {
        match self {
            Run::Cpu(s) => s.element_outputs(out),
            Run::Gpu(g) => {
                *out = g.sim.element_outputs()?.swap_remove(0);
                g.muscle_peaks.observe_outputs(out);
            }
        }
        Ok(())
    }

    /// Energies at the current state. The GPU does not tally the damping
    /// work: on the GPU `damping_work_j` is NaN (null in JSON), the rest is
    /// evaluated by the CPU from the GPU's state.
    pub fn energies(&mut self) -> Energies {
        match self {
            Run::Cpu(s) => s.energies(),
            Run::Gpu(g) => match g.cpu_copy() {
                Ok(cpu) => Energies {
                    damping_work_j: f64::NAN,
                    ..cpu.energies()
                },
                Err(_) => Energies {
                    damping_work_j: f64::NAN,
                    ..Default::default()
                },
            },
        }
    }

    /// The force the tissue exerts on a set of nodes at the current state,
    /// N ([`Simulation::tissue_force_on`]).
    pub fn tissue_force_on(&mut self, nodes: &[u32]) -> Result<[f64; 3], RunError> {
        match self {
            Run::Cpu(s) => Ok(s.tissue_force_on(nodes)),
            Run::Gpu(g) => Ok(g.cpu_copy()?.tissue_force_on(nodes)),
        }
    }
}

/// Drives `run` through `checkpoints` (increasing times, s; the last is
/// the end of the run), calling `progress` about every `report_every_s` of
/// simulated time and `at_checkpoint(k, run)` at each checkpoint k reached.
///
/// Returns the solver's failure, if the run stopped (an inversion, a
/// divergence: the run then stays at its failing state, and the last
/// checkpoint handed over is the last good one), or the error of
/// `at_checkpoint` (writing a frame, say), which stops the run at once.
pub fn drive(
    run: &mut Run,
    checkpoints: &[f64],
    report_every_s: f64,
    progress: &mut dyn FnMut(Progress),
    at_checkpoint: &mut dyn FnMut(usize, &mut Run) -> Result<(), RunError>,
) -> Result<Option<RunError>, RunError> {
    let never = StopRequest::new(0);
    match drive_until(
        run,
        checkpoints,
        report_every_s,
        &never,
        progress,
        at_checkpoint,
    )? {
        Ended::Completed => Ok(None),
        Ended::Failed(e) | Ended::Stopped(e) => Ok(Some(e)),
    }
}

/// How [`drive_until`] ended.
#[derive(Debug)]
pub enum Ended {
    /// Every checkpoint was reached.
    Completed,
    /// The solver failed (the run stays at its failing state).
    Failed(RunError),
    /// A stop was asked for: [`RunError::Interrupted`], at the time reached.
    Stopped(RunError),
}

/// [`drive`], which also stops between two reports (every `report_every_s`
/// of simulated time) once `stop` asks it to.
pub fn drive_until(
    run: &mut Run,
    checkpoints: &[f64],
    report_every_s: f64,
    stop: &StopRequest,
    progress: &mut dyn FnMut(Progress),
    at_checkpoint: &mut dyn FnMut(usize, &mut Run) -> Result<(), RunError>,
) -> Result<Ended, RunError> {
    let start = std::time::Instant::now();
    let duration = checkpoints.last().copied().unwrap_or(0.0);
    let report_every = report_every_s.max(1e-9);
    let stopped = |run: &Run| {
        stop_requested(stop).map(|signal| {
            Ended::Stopped(RunError::Interrupted {
                signal,
                time_s: run.time(),
            })
        })
    };
    for (k, &target) in checkpoints.iter().enumerate() {
        while run.time() < target - 1e-12 {
            if let Some(s) = stopped(run) {
                return Ok(s);
            }
            let next = (run.time() + report_every).min(target);
            if let Err(e) = run.advance_to(next) {
                return Ok(Ended::Failed(e));
            }
            progress(Progress {
                time_s: run.time(),
                duration_s: duration,
                steps: run.steps(),
                wall_s: start.elapsed().as_secs_f64(),
            });
        }
        at_checkpoint(k, run)?;
    }
    Ok(Ended::Completed)
}

/// Evenly spaced checkpoints: 0, then every `interval_s` up to
/// `duration_s` (the last one shortened to land on it).
pub fn checkpoints(duration_s: f64, interval_s: f64) -> Vec<f64> {
    let n = (duration_s / interval_s - 1e-9).ceil().max(1.0) as usize;
    std::iter::once(0.0)
        .chain((1..=n).map(|k| (k as f64 * interval_s).min(duration_s)))
        .collect()
}
