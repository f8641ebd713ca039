//! Why a model could not be built, or a run stopped.

use crate::mesh::MeshError;
use crate::params::ParamError;

/// Why a model could not be built or a run stopped.
#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    #[error("invalid configuration: {0}")]
    Config(String),
    #[error("invalid parameter: {0}")]
    Param(#[from] ParamError),
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error("element {element} inverted at t = {time_s:.6} s (step {step}): det F = {jacobian:.3e}; the time step {dt_s:.3e} s may be too large, the activation too strong, or the mesh too distorted")]
    ElementInverted {
        element: u64,
        time_s: f64,
        step: u64,
        jacobian: f64,
        dt_s: f64,
    },
    #[error("the solution diverged at t = {time_s:.6} s (step {step}): node {node} has a non-finite displacement or velocity")]
    Diverged { node: u64, time_s: f64, step: u64 },
    #[error("the fixed time step {fixed_s:.3e} s exceeds the critical step {critical_s:.3e} s (element {element})")]
    UnstableTimeStep {
        fixed_s: f64,
        critical_s: f64,
        element: u64,
    },
    #[error("the initial time step {initial_s:.3e} s (solver.time_step.initial_dt_s) exceeds the critical step {critical_s:.3e} s at the activations of t = 0 (element {element})")]
    UnstableInitialStep {
        initial_s: f64,
        critical_s: f64,
        element: u64,
    },
}

impl SolverError {
    /// A copy of a run's failure (an inversion, a divergence, an unstable
    /// step); any other error is copied as its message.
    pub fn copy(&self) -> SolverError {
        match self {
            SolverError::ElementInverted {
                element,
                time_s,
                step,
                jacobian,
                dt_s,
            } => SolverError::ElementInverted {
                element: *element,
                time_s: *time_s,
                step: *step,
                jacobian: *jacobian,
                dt_s: *dt_s,
            },
            SolverError::Diverged { node, time_s, step } => SolverError::Diverged {
                node: *node,
                time_s: *time_s,
                step: *step,
            },
            SolverError::UnstableTimeStep {
                fixed_s,
                critical_s,
                element,
            } => SolverError::UnstableTimeStep {
                fixed_s: *fixed_s,
                critical_s: *critical_s,
                element: *element,
            },
            SolverError::UnstableInitialStep {
                initial_s,
                critical_s,
                element,
            } => SolverError::UnstableInitialStep {
                initial_s: *initial_s,
                critical_s: *critical_s,
                element: *element,
            },
            other => SolverError::Config(other.to_string()),
        }
    }

    /// Where a run that failed stopped: (t, step) of an inversion or a
    /// divergence.
    pub fn stopped_at(&self) -> Option<(f64, u64)> {
        match self {
            SolverError::ElementInverted { time_s, step, .. }
            | SolverError::Diverged { time_s, step, .. } => Some((*time_s, *step)),
            _ => None,
        }
    }
}
