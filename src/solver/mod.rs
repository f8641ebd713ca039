//! The explicit solver.
#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    #[error("{0}")]
    Invalid(String),
}
