//! The work a run will take, estimated before it starts, and the limits
//! beyond which it is refused unless asked for (`--allow-long`).
//!
//! An explicit run takes about duration / dt steps, dt its fixed step or
//! the automatic first step (safety x the critical step of the undeformed
//! mesh at the run's largest activation, as [`crate::backend::cpu::Simulation`]
//! takes it); it writes one frame per checkpoint. A slip of the exponent in
//! `fixed_dt_s` or `duration_s` would otherwise start a run of years, or one
//! that fills the disk, and leave nothing but its first frame.
//!
//! - steps of one run (or of each pattern of a sweep): at most [`MAX_STEPS`];
//! - steps of a sweep, patterns x steps: at most [`MAX_SWEEP_STEPS`];
//! - frames written by one run: at most [`MAX_FRAME_BYTES`] bytes;
//!
//! each lifted by [`Limits::allow_long`] (`--allow-long`). The checkpoints
//! of a run ([`crate::scenario::MAX_FRAMES`]) and the worker threads
//! ([`check_threads`]) are bounded always.

use crate::backend::cpu::passes::element_outputs::FRAME_FIELDS;
use crate::backend::cpu::passes::stable_time_step::stable_time_step;
use crate::mesh::Mesh;
use crate::model::Model;
use crate::params::short_number;

/// Steps one run, or one pattern of a sweep, may take without
/// `--allow-long`: 200 times the default tongue's 0.5 s (about 44 000
/// steps of 11 us).
pub const MAX_STEPS: f64 = 1e7;

/// Steps a whole sweep may take (patterns x steps) without `--allow-long`.
pub const MAX_SWEEP_STEPS: f64 = 1e9;

/// Bytes of .vtu frames one run may write without `--allow-long` (16 GiB).
pub const MAX_FRAME_BYTES: f64 = 16.0 * 1024.0 * 1024.0 * 1024.0;

/// Worker threads per core at most (`--threads`): more only slow a run.
pub const THREADS_PER_CORE: usize = 4;

/// How much work a run may take.
#[derive(Clone, Copy, Debug, Default)]
pub struct Limits {
    /// Lift [`MAX_STEPS`], [`MAX_SWEEP_STEPS`] and [`MAX_FRAME_BYTES`].
    pub allow_long: bool,
}

/// Why a run was refused before it started.
#[derive(Debug, thiserror::Error)]
pub enum BudgetError {
    #[error("{what}: about {steps:.2e} steps ({} s at {dt_from} {dt_s:.3e} s), above the limit of {}; pass --allow-long to run it anyway", short_number(*.duration_s), short_number(*.limit))]
    TooManySteps {
        what: String,
        steps: f64,
        duration_s: f64,
        dt_s: f64,
        dt_from: &'static str,
        limit: f64,
    },
    #[error("{what}: {patterns} patterns of about {steps:.2e} steps each are {total:.2e} steps, above the limit of {}; pass --allow-long to run it anyway", short_number(*.limit))]
    SweepTooLong {
        what: String,
        patterns: usize,
        steps: f64,
        total: f64,
        limit: f64,
    },
    #[error("{what}: {frames} frames of about {frame_mib:.1} MiB are {total_gib:.1} GiB, above the limit of {limit_gib:.0} GiB; write fewer (a longer output.frame_interval_s, or frames = false) or pass --allow-long")]
    TooMuchOutput {
        what: String,
        frames: usize,
        frame_mib: f64,
        total_gib: f64,
        limit_gib: f64,
    },
    #[error(
        "--threads {requested}: at most {max} ({THREADS_PER_CORE} per core, {cores} cores here)"
    )]
    TooManyThreads {
        requested: usize,
        max: usize,
        cores: usize,
    },
}

/// The step a run of `model` keeps to, s, and whether it is the fixed
/// one: `fixed_dt_s`, or safety x the critical step of the undeformed mesh
/// at the largest activation. An `initial_dt_s` is left aside: it is the
/// first step only, re-evaluated after `check_interval` steps.
pub fn first_time_step(model: &Model) -> (f64, bool) {
    if let Some(fixed) = model.time_step.fixed_dt_s {
        return (fixed, true);
    }
    let full = vec![model.max_activation(); model.channels.len()];
    let zero = vec![[0.0; 3]; model.n_nodes];
    let (critical, _) = stable_time_step(model, &zero, &full);
    (model.time_step.safety * critical, false)
}

/// About how many bytes one .vtu frame of `mesh` takes: base64 of the
/// points (f64), displacements (f32) and node ids, one byte per node set;
/// per hexahedron its id, connectivity and offset (i64), type, one byte per
/// muscle set and the element fields (f32).
pub fn frame_bytes(mesh: &Mesh) -> f64 {
    let per_node = 8 + 24 + 12 + mesh.node_sets.len();
    let per_element = 8 + 64 + 8 + 1 + mesh.muscles.len() + 4 * FRAME_FIELDS.len();
    4.0 / 3.0 * (mesh.nodes.len() * per_node + mesh.elements.len() * per_element) as f64
}

/// The work of one run (or of one pattern).
#[derive(Clone, Copy, Debug)]
pub struct Estimate {
    pub duration_s: f64,
    /// The first step, s.
    pub dt_s: f64,
    /// Whether `dt_s` is the fixed step.
    pub fixed: bool,
    /// About duration / dt.
    pub steps: f64,
}

impl Estimate {
    /// The steps of a run of `model` over `duration_s`.
    pub fn of(model: &Model, duration_s: f64) -> Estimate {
        let (dt_s, fixed) = first_time_step(model);
        Estimate::with_step(duration_s, dt_s, fixed)
    }

    /// The steps of a run over `duration_s` at a first step of `dt_s`.
    pub fn with_step(duration_s: f64, dt_s: f64, fixed: bool) -> Estimate {
        Estimate {
            duration_s,
            dt_s,
            fixed,
            steps: (duration_s / dt_s).ceil(),
        }
    }

    /// Refuses more than [`MAX_STEPS`] unless `limits` allow it; `what`
    /// names the run.
    pub fn check(&self, what: &str, limits: Limits) -> Result<(), BudgetError> {
        // NaN steps (a zero critical step) are refused too.
        if limits.allow_long || self.steps <= MAX_STEPS {
            return Ok(());
        }
        Err(BudgetError::TooManySteps {
            what: what.into(),
            steps: self.steps,
            duration_s: self.duration_s,
            dt_s: self.dt_s,
            dt_from: if self.fixed {
                "the fixed step"
            } else {
                "the automatic first step"
            },
            limit: MAX_STEPS,
        })
    }

    /// Refuses a sweep of `patterns` runs like this one beyond
    /// [`MAX_STEPS`] each or [`MAX_SWEEP_STEPS`] in all, unless `limits`
    /// allow it.
    pub fn check_sweep(
        &self,
        what: &str,
        patterns: usize,
        limits: Limits,
    ) -> Result<(), BudgetError> {
        self.check(what, limits)?;
        let total = self.steps * patterns as f64;
        if limits.allow_long || total <= MAX_SWEEP_STEPS {
            return Ok(());
        }
        Err(BudgetError::SweepTooLong {
            what: what.into(),
            patterns,
            steps: self.steps,
            total,
            limit: MAX_SWEEP_STEPS,
        })
    }
}

/// Refuses `frames` frames of `mesh` beyond [`MAX_FRAME_BYTES`] unless
/// `limits` allow it.
pub fn check_frames(
    what: &str,
    mesh: &Mesh,
    frames: usize,
    limits: Limits,
) -> Result<(), BudgetError> {
    let per_frame = frame_bytes(mesh);
    let total = per_frame * frames as f64;
    if limits.allow_long || total <= MAX_FRAME_BYTES {
        return Ok(());
    }
    const GIB: f64 = 1024.0 * 1024.0 * 1024.0;
    Err(BudgetError::TooMuchOutput {
        what: what.into(),
        frames,
        frame_mib: per_frame / (1024.0 * 1024.0),
        total_gib: total / GIB,
        limit_gib: MAX_FRAME_BYTES / GIB,
    })
}

/// The cores of this machine (1 where unknown).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Refuses more than [`THREADS_PER_CORE`] worker threads per core (and
/// none at all).
pub fn check_threads(requested: usize) -> Result<(), BudgetError> {
    let cores = cores();
    let max = THREADS_PER_CORE * cores;
    if (1..=max).contains(&requested) {
        Ok(())
    } else {
        Err(BudgetError::TooManyThreads {
            requested,
            max,
            cores,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_picosecond_step_over_half_a_second_is_refused_unless_allowed() {
        let e = Estimate::with_step(0.5, 1e-12, true);
        let err = e
            .check("x.toml", Limits::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("x.toml: about 5.00e11 steps")
                && err.contains("the fixed step 1.000e-12 s")
                && err.contains("--allow-long"),
            "{err}"
        );
        assert!(e.check("x.toml", Limits { allow_long: true }).is_ok());
        // The default tongue's own run is well within.
        assert!(Estimate::with_step(0.5, 1.133e-5, false)
            .check("x", Limits::default())
            .is_ok());
    }

    #[test]
    fn a_sweep_counts_its_patterns() {
        let e = Estimate::with_step(0.5, 1e-5, false);
        assert!(e.check_sweep("s", 1000, Limits::default()).is_ok());
        let err = e
            .check_sweep("s", 100_000, Limits::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("100000 patterns"), "{err}");
        assert!(e
            .check_sweep("s", 100_000, Limits { allow_long: true })
            .is_ok());
    }

    #[test]
    fn threads_are_bounded_by_the_cores() {
        let max = THREADS_PER_CORE * cores();
        assert!(check_threads(1).is_ok() && check_threads(max).is_ok());
        let err = check_threads(max + 1).unwrap_err().to_string();
        assert!(
            err.contains(&format!("--threads {}: at most {max}", max + 1)),
            "{err}"
        );
        assert!(check_threads(0).is_err());
    }

    #[test]
    fn the_frame_estimate_is_near_a_written_frame() {
        let mesh = crate::mesh::tongue::generate(crate::mesh::tongue::Resolution::Coarse).mesh;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("frame.vtu");
        let u = vec![[0.0; 3]; mesh.nodes.len()];
        let outputs = vec![Default::default(); mesh.elements.len()];
        crate::output::write_frame_of(&path, &mesh, &mesh.nodes, &u, &outputs).unwrap();
        let written = std::fs::metadata(&path).unwrap().len() as f64;
        let b = frame_bytes(&mesh);
        assert!(
            (b / written - 1.0).abs() < 0.1,
            "{b} estimated, {written} written"
        );
    }
}
