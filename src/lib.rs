//! glossa: a finite-element model of the human tongue driven by its muscles.
//!
//! The model follows Hermant, Perrier & Payan, "Human tongue biomechanical
//! modeling": a hexahedral tongue mesh with eleven muscles, incompressible
//! two-parameter Yeoh tissue, Hill-type transversely isotropic muscle fibres,
//! Rayleigh mass damping, fixed hyoid and mandible insertions, contact with
//! rigid obstacles and gravity.
//!
//! Layout:
//! - [`mesh`]: hexahedral meshes, their node and element sets, readers,
//!   writers, validation and the tongue generator.
//! - [`material`]: the constitutive laws (Yeoh, Hill-type muscle), in f64.
//! - [`element`]: the Total Lagrangian hex8 element (one-point integration with
//!   hourglass control) and its precomputed reference data.
//! - [`solver`]: the explicit central-difference solver, organised as passes
//!   over flat arrays; [`backend::cpu`] runs those passes on all cores.
//! - [`calibrate`]: fitting to measured data, residual analysis and the
//!   candidate effects the model may lack (`glossa calibrate`).
//! - [`scenario`]: TOML scenario files.
//! - [`output`]: VTK frames and the run summary.
//! - [`render`]: off-screen wgpu rendering of frames to PNG and GIF.
//!
//! Units are SI throughout (m, kg, s, N, Pa). The head frame has x forward,
//! y to the subject's left and z up; the mid-sagittal plane is y = 0.

// Checks are written `!(x > 0.0)` on purpose: unlike `x <= 0.0`, they also
// refuse NaN, which is what user input and diverging states must not pass.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod backend;
pub mod calibrate;
pub mod element;
pub mod error;
pub mod material;
pub mod mesh;
pub mod muscle_names;
pub mod output;
pub mod render;
pub mod scenario;
pub mod solver;
pub mod sweep;

pub use error::{Error, Result};
