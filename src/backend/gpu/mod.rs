//! The GPU backend: the solver's passes as WGSL compute shaders run through
//! wgpu, in f32, for a batch of activation patterns at once.
//!
//! - [`context`]: adapter and device ([`GpuContext`]). Software adapters
//!   (lavapipe, llvmpipe) only when asked for (the choice of a run's
//!   backend is the driver's: `run::backend`).
//! - [`simulation`]: [`GpuSimulation`], B patterns advanced together:
//!   the stepping, the readbacks, the single passes the tests compare.
//! - [`buffers`]: the pipelines, the buffers and their bind groups.
//! - [`pack`]: the model, the terms' parameters and the activation curves
//!   as the records the WGSL reads.
//! - [`layout`]: the `#[repr(C)]` twins of the WGSL structs.
//! - [`shaders`], [`manifest`]: the WGSL sources, each pass assembled from
//!   the files `shaders/passes.txt` lists; [`reflect`]: its bindings, read
//!   from the WGSL with naga.
//!
//! Each pass is the twin of the CPU function of the same name in
//! [`crate::backend::cpu`]; `tests/gpu.rs` compares them pass by pass.
//!
//! Precision: the state is the displacement u in f32 with a Kahan
//! compensation term (the sum of 10^4..10^5 small increments keeps f64-like
//! accuracy), and the volumetric and isochoric measures (J - 1, ln J,
//! J^(-2/3) - 1, I1bar - 3) are formed from H = du/dX without cancellation.

pub mod buffers;
pub mod context;
pub mod layout;
pub mod manifest;
pub mod pack;
pub mod reflect;
pub mod shaders;
pub mod simulation;

pub use context::{GpuContext, GpuOptions, ALLOW_SOFTWARE_ENV};
pub use simulation::{BatchOptions, GpuSimulation, PassTraffic, Pattern};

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
    #[error("invalid batch: {0}")]
    Config(String),
    #[error(transparent)]
    Solver(#[from] crate::model::SolverError),
}
