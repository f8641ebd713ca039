//! Backends that run the solver's passes. [`cpu`] runs every pass on all
//! cores in f64; each pass is a plain function over the flat arrays of
//! [`crate::solver::Model`] and [`crate::solver::State`].

pub mod cpu;
