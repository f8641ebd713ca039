//! glossa: a finite-element model of the human tongue driven by its muscles.
//!
//! The model follows Hermant, Perrier & Payan, "Human tongue biomechanical
//! modeling": a hexahedral tongue mesh with eleven muscles, incompressible
//! two-parameter Yeoh tissue, Hill-type transversely isotropic muscle fibres,
//! Rayleigh mass damping, fixed hyoid and mandible insertions, contact with
//! rigid obstacles and gravity.
//!
//! Layout, in layers that import downward only:
//!
//! 1. Physics: [`params`] (the parameter registry), [`muscle_names`],
//!    [`geometry`] (rigid poses),
//!    [`mesh`] (meshes, readers, writers, validation, the tongue
//!    generator), [`element`] (the hex8 element and its kinematics),
//!    [`terms`] (each law with its parameters, beside its WGSL twin),
//!    [`model`] (the precomputed model built from a mesh and a
//!    configuration).
//! 2. Backends: [`backend::cpu`] (the passes on all cores, in f64) and
//!    [`backend::gpu`] (the same passes as WGSL compute shaders, in f32,
//!    for a batch of patterns).
//! 3. Drivers: [`scenario`] (scenario files), [`output`] (frames and
//!    summaries), [`run`] (the one run driver: backend choice, fall-back,
//!    checkpoints), [`sweep`], [`calibrate`], [`track`], [`render`].
//! 4. The command line (`src/cli/`, the binary).
//!
//! Units are SI throughout (m, kg, s, N, Pa). The head frame has x forward,
//! y to the subject's left and z up; the mid-sagittal plane is y = 0.

// Checks are written `!(x > 0.0)` on purpose: unlike `x <= 0.0`, they also
// refuse NaN, which is what user input and diverging states must not pass.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod backend;
pub mod calibrate;
pub mod csv_table;
pub mod element;
pub mod error;
pub mod geometry;
pub mod mesh;
pub mod model;
pub mod muscle_names;
pub mod output;
pub mod params;
pub mod render;
pub mod run;
pub mod scenario;
pub mod simd;
pub mod sweep;
pub mod terms;
pub mod track;

pub use error::{Error, Result};
