//! Many activation patterns of one model, each run to the same end: on the
//! GPU as batches (one dispatch per pass for a whole batch), on the CPU as
//! one simulation per pattern, the patterns spread over the thread pool.

use super::{stop_requested, Backend, RunError, StopRequest};
use crate::backend::cpu::passes::element_outputs::ElementOutput;
use crate::backend::cpu::Simulation;
use crate::backend::gpu::{BatchOptions, GpuSimulation, Pattern};
use crate::model::{Model, SolverError};

/// How a pattern ended.
pub struct PatternEnd<'a> {
    /// The pattern's index in the list given.
    pub index: usize,
    /// Its final displacements, m (at its failing state if it failed).
    pub u: &'a [[f64; 3]],
    /// Its final element outputs.
    pub outputs: &'a [ElementOutput],
    /// Why it stopped early, if it did.
    pub error: Option<&'a SolverError>,
    /// The time it reached, s.
    pub simulated_s: f64,
}

/// Runs every pattern of `patterns` (activations on `model`'s channels)
/// for `duration_s` on `backend`, `batch_size` patterns per GPU batch, and
/// hands each end to `on_end` (from several threads on the CPU, in order of
/// the batches on the GPU). A pattern's own failure is its end's `error`;
/// an error of `on_end` or of the device stops the whole run.
///
/// Once `stop` asks, the run ends [`RunError::Interrupted`]: on the CPU the
/// patterns under way stop between two steps and are not handed over; on
/// the GPU the batch under way finishes and is handed over. No other is
/// started.
pub fn run_patterns<E>(
    model: &Model,
    patterns: &[Pattern],
    backend: &Backend,
    duration_s: f64,
    batch_size: usize,
    stop: &StopRequest,
    on_end: &(dyn Fn(PatternEnd) -> Result<(), E> + Sync),
) -> Result<(), E>
where
    E: From<RunError> + Send,
{
    let stopped = |time_s: f64| {
        stop_requested(stop).map_or(Ok(()), |signal| {
            Err(E::from(RunError::Interrupted { signal, time_s }))
        })
    };
    match backend {
        Backend::Gpu(ctx) => {
            for (k, batch) in patterns.chunks(batch_size.max(1)).enumerate() {
                stopped(0.0)?;
                let first = k * batch_size.max(1);
                let mut sim = GpuSimulation::new(ctx, model, batch, &BatchOptions::default())
                    .map_err(|e| E::from(e.into()))?;
                sim.advance_to(duration_s).map_err(|e| E::from(e.into()))?;
                let us = sim.displacements().map_err(|e| E::from(e.into()))?;
                let outs = sim.element_outputs().map_err(|e| E::from(e.into()))?;
                for (i, (u, outputs)) in us.iter().zip(&outs).enumerate() {
                    let error = sim.pattern_error(i);
                    on_end(PatternEnd {
                        index: first + i,
                        u,
                        outputs,
                        error,
                        simulated_s: error
                            .and_then(|e| e.stopped_at())
                            .map_or(duration_s, |(t, _)| t),
                    })?;
                }
            }
            Ok(())
        }
        Backend::Cpu => {
            use rayon::prelude::*;
            patterns
                .par_iter()
                .enumerate()
                .with_max_len(1)
                .try_for_each(|(index, p)| -> Result<(), E> {
                    let m = model
                        .with_activations(p)
                        .map_err(|e| E::from(RunError::from(e)))?;
                    let mut sim = Simulation::new(m).map_err(|e| E::from(RunError::from(e)))?;
                    let go_on = || stop_requested(stop).is_none();
                    let result = sim.advance_to_while(duration_s, &go_on);
                    if !go_on() {
                        return stopped(sim.state.time);
                    }
                    let mut outputs = Vec::new();
                    sim.element_outputs(&mut outputs);
                    on_end(PatternEnd {
                        index,
                        u: &sim.state.u,
                        outputs: &outputs,
                        error: result.as_ref().err(),
                        simulated_s: sim.state.time,
                    })
                })
        }
    }
}
