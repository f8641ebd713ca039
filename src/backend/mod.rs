//! Backends that run the solver's passes. [`cpu`] runs every pass on all
//! cores in f64; each pass is a plain function over the flat arrays of
//! [`crate::model::Model`] and [`cpu::State`]. [`gpu`] runs the
//! same passes as WGSL compute shaders through wgpu, in f32, for a batch of
//! activation patterns at once.

pub mod cpu;
pub mod gpu;
