//! Tracking measured articulography (EMA): the muscle activations over
//! time that move the model's sensor points as the measured sensors
//! moved, the residual that remains, and the effect the model lacks.
//!
//! `glossa track TRACKING.toml --out DIR` runs, in order:
//!
//! 1. [`file`]: the tracking file (a scenario with the recording, the
//!    sensors, the registration, the inverse's settings and the effects);
//! 2. [`recording`]: the CSV of sensor positions, gaps filled or refused;
//! 3. [`registration`]: the recording's frame to the model's (fixed by
//!    the upper incisor and the occlusal plane), each target sensor
//!    attached to the nearest point of the model's upper surface;
//! 4. [`inverse`]: window by window (20 ms by default), the activations in
//!    [0, 1] that minimise the sensors' squared error plus a regularisation
//!    of their size and change, by a bounded linearised least squares
//!    ([`qp`]) whose sensitivities come from one batch of perturbed runs,
//!    each element's strain held under a limit ([`guard`]);
//!    leave-one-sensor-out folds run beside it for the held-out error;
//! 5. [`analysis`]: is the residual noise, and what does it follow (time,
//!    sensor speed, the jaw's and the lips' displacement)?
//! 6. [`select`]: each candidate effect ([`effects`]: `jaw`, `hyoid`,
//!    `activation_dynamics`, `active_stiffening`; [`placement`]:
//!    `attachment`) tracked in turn, kept only when the held-out error
//!    says the data demand it;
//! 7. [`report`]: report.md, report.json, the activations, the replay
//!    scenario and the plots.
//!
//! [`synthetic`] makes a recording from a known run, for the tests and
//! for trying a tracking file.

pub mod analysis;
pub mod controls;
pub mod effects;
pub mod file;
pub mod gpu_batch;
pub mod guard;
pub mod inverse;
pub mod jaw;
pub mod placement;
pub mod prepare;
pub mod qp;
pub mod recording;
pub mod registration;
pub mod replay;
pub mod report;
pub mod select;
pub mod synthetic;

use std::path::PathBuf;

/// Why a tracking could not run.
#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    #[error("{}: {message}", path.display())]
    Io { path: PathBuf, message: String },
    /// A fault of the recording, by line.
    #[error("{file}:{line}: {message}")]
    Recording {
        file: String,
        line: usize,
        message: String,
    },
    /// A sensor that cannot be placed on the model.
    #[error("{file}: sensor {sensor}: {message}")]
    Sensor {
        file: String,
        sensor: String,
        message: String,
    },
    /// A fault of the tracking file that is not a single key's.
    #[error("{file}: {message}")]
    File { file: String, message: String },
    /// The scenario part of the file, or a run.
    #[error(transparent)]
    Glossa(#[from] crate::Error),
    /// The GPU failed (not a run's own failure: the device's).
    #[error("{context}: the GPU: {source}")]
    Gpu {
        context: String,
        #[source]
        source: crate::backend::gpu::GpuError,
    },
    /// A forward run failed.
    #[error("{context}: {source}")]
    Run {
        context: String,
        #[source]
        source: crate::model::SolverError,
    },
}

impl From<crate::scenario::ScenarioError> for TrackError {
    fn from(e: crate::scenario::ScenarioError) -> TrackError {
        TrackError::Glossa(e.into())
    }
}
