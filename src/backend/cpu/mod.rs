//! The CPU backend: one module per pass ([`passes`]), each named as the
//! WGSL pass it mirrors (`shaders/passes/<pass>.wgsl`), and the
//! [`Simulation`] that owns a state and steps it with them.
//!
//! A step is:
//! 1. [`element_forces`]: per element, the deformation gradient, the Yeoh and
//!    Hill-type stresses, the hourglass forces, written as eight element-local
//!    nodal forces. No scatter: each element writes only its own slots.
//! 2. [`node_update`]: per node, the gather of those forces through the
//!    node-to-(element, local node) table in a fixed order, gravity and
//!    obstacle contact, boundary conditions, and the central-difference
//!    update with mass damping.
//!
//! Every `check_interval` steps [`stable_time_step`] re-evaluates the
//! critical step on the current geometry and activation; at output times
//! [`element_outputs`] evaluates the stress and strain fields and energies.
//!
//! Each pass runs on the thread pool as one parallel loop
//! ([`Simulation::step`]), or, for many steps at once
//! ([`Simulation::advance_to`]), on a [`team`] of threads that claim its work
//! items and meet at a barrier between passes. Both call the same
//! per-range functions ([`element_forces::element_forces_range`],
//! [`node_update::node_update_range`]), so the results are the same to the
//! bit.
//!
//! # Inlining
//!
//! The per-element and per-node helpers that return a stress (a 72-byte
//! `DMat3`) or a force (`[f64; 3]`) are `#[inline(always)]`. Returned
//! through memory, such a value is written with 8-byte stores and read
//! back with 16-byte loads, and each of those loads waits for the stores
//! to retire (a failed store-to-load forward); inlined, it stays in
//! registers. On the full tongue this took the element pass from 1.2 to
//! 1.0 ms and the node pass from 365 to 268 us on one thread, with
//! bit-identical results (BENCHMARKS.md).

pub mod passes;
pub mod simulation;
pub mod team;

pub use simulation::{Simulation, State};

/// Below this many items a pass runs on the calling thread: waking the
/// thread pool costs more than a few thousand items of work.
pub const PARALLEL_THRESHOLD: usize = 4096;

/// For logs and summaries: `cpu (N threads, <isa> lanes)`, the element
/// pass's instruction set ([`crate::simd::Isa::detect`]).
pub fn describe() -> String {
    format!(
        "cpu ({} threads, {} lanes)",
        rayon::current_num_threads(),
        crate::simd::Isa::detect().name()
    )
}

/// Whether a pass over `n` items should use the thread pool.
#[inline]
pub fn parallel(n: usize) -> bool {
    n >= PARALLEL_THRESHOLD && rayon::current_num_threads() > 1
}
