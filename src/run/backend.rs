//! Which backend a run uses: `--backend auto|gpu|cpu`, resolved once, with
//! the fall-back to the CPU and the line that says so in one place.

use crate::backend::gpu::{GpuContext, GpuError, GpuOptions};

/// `--backend auto|gpu|cpu`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum BackendChoice {
    /// A hardware GPU when there is one, else the CPU backend (a software
    /// adapter only with [`crate::backend::gpu::ALLOW_SOFTWARE_ENV`]).
    #[default]
    Auto,
    /// A GPU, or an error (a software adapter with [`crate::backend::gpu::ALLOW_SOFTWARE_ENV`]).
    Gpu,
    /// The CPU backend.
    Cpu,
}

impl std::str::FromStr for BackendChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" => Ok(BackendChoice::Auto),
            "gpu" => Ok(BackendChoice::Gpu),
            "cpu" => Ok(BackendChoice::Cpu),
            other => Err(format!("unknown backend '{other}' (auto, gpu or cpu)")),
        }
    }
}

impl std::fmt::Display for BackendChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            BackendChoice::Auto => "auto",
            BackendChoice::Gpu => "gpu",
            BackendChoice::Cpu => "cpu",
        })
    }
}

/// The backend a run got.
#[derive(Clone, Debug)]
pub enum Backend {
    Cpu,
    /// Boxed: the context is large and the CPU variant empty.
    Gpu(Box<GpuContext>),
}

impl Backend {
    /// For logs and summaries: `cpu (N threads, <isa> lanes)`
    /// ([`crate::backend::cpu::describe`]) or `gpu: <adapter>`.
    pub fn describe(&self) -> String {
        match self {
            Backend::Cpu => crate::backend::cpu::describe(),
            Backend::Gpu(c) => format!("gpu: {}", c.describe()),
        }
    }
}

/// Resolves `--backend`: `cpu` is the CPU; `gpu` a GPU or the error saying
/// why not; `auto` a GPU when [`GpuContext::new`] finds one, else the CPU
/// with the reason (for the log), never a panic.
pub fn select_backend(
    choice: BackendChoice,
    options: &GpuOptions,
) -> Result<(Backend, Option<String>), GpuError> {
    match choice {
        BackendChoice::Cpu => Ok((Backend::Cpu, None)),
        BackendChoice::Gpu => GpuContext::new(options).map(|c| (Backend::Gpu(Box::new(c)), None)),
        BackendChoice::Auto => match GpuContext::new(options) {
            Ok(c) => Ok((Backend::Gpu(Box::new(c)), None)),
            Err(e) => Ok((Backend::Cpu, Some(format!("using the CPU backend: {e}")))),
        },
    }
}

/// [`select_backend`], with the fall-back's note handed to `log` (the
/// command line prints it): the one place that says why a run is on the
/// CPU when a GPU was allowed.
pub fn select_logged(
    choice: BackendChoice,
    options: &GpuOptions,
    log: &mut dyn FnMut(&str),
) -> Result<Backend, GpuError> {
    let (backend, note) = select_backend(choice, options)?;
    if let Some(n) = note {
        log(&n);
    }
    Ok(backend)
}
