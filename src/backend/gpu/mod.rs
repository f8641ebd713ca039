//! The GPU backend: the solver's passes as WGSL compute shaders run through
//! wgpu, in f32, for a batch of activation patterns at once.
//!
//! - [`context`]: adapter and device ([`GpuContext`]), `--backend
//!   auto|gpu|cpu` ([`BackendChoice`], [`select_backend`]). Software
//!   adapters (lavapipe, llvmpipe) only when asked for.
//! - [`simulation`]: [`GpuSimulation`], B patterns advanced together.
//! - [`layout`]: the `#[repr(C)]` twins of the WGSL structs.
//! - [`shaders`]: the WGSL sources, `shaders/<pass>.wgsl` after `shaders/common.wgsl`.
//!
//! Each pass is the twin of the CPU function of the same name in
//! [`crate::backend::cpu`]; `tests/gpu.rs` compares them pass by pass.
//!
//! Precision: the state is the displacement u in f32 with a Kahan
//! compensation term (the sum of 10^4..10^5 small increments keeps f64-like
//! accuracy), and the volumetric and isochoric measures (J - 1, ln J,
//! J^(-2/3) - 1, I1bar - 3) are formed from H = du/dX without cancellation.

pub mod context;
pub mod layout;
pub mod shaders;
pub mod simulation;

pub use context::{
    select_backend, Backend, BackendChoice, GpuContext, GpuOptions, ALLOW_SOFTWARE_ENV,
};
pub use simulation::{BatchOptions, GpuSimulation, Pattern};

use std::time::Duration;

/// Why the GPU backend could not run.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("no wgpu adapter found (no GPU driver, nor a software Vulkan/GL driver)")]
    NoAdapter,
    #[error("only software adapters were found ({}); set GLOSSA_ALLOW_SOFTWARE_GPU=1 to use one", found.join(", "))]
    SoftwareOnly { found: Vec<String> },
    #[error("the adapter refused a device: {0}")]
    RequestDevice(String),
    #[error("the GPU device was lost: {0}")]
    DeviceLost(String),
    #[error("the GPU did not finish within {0:?}")]
    Timeout(Duration),
    #[error("mapping a GPU buffer failed: {0}")]
    Map(String),
    #[error("{0}")]
    Wgpu(String),
    #[error("the adapter's limits are too small: {0}")]
    Limits(String),
    #[error("not supported by the GPU backend: {0}")]
    Unsupported(String),
    #[error("invalid batch: {0}")]
    Config(String),
    #[error(transparent)]
    Solver(#[from] crate::solver::SolverError),
}
