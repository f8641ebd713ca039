//! The passes of a step, each the twin of `shaders/passes/<pass>.wgsl`
//! (checked one to one by a test): the same name, the same inputs, the same
//! terms called in the same order.

pub mod element_forces;
pub mod element_outputs;
pub mod node_update;
pub mod stable_time_step;

/// Every pass, by module name (= WGSL file stem = entry point).
pub const PASSES: [&str; 4] = [
    "element_forces",
    "element_outputs",
    "node_update",
    "stable_time_step",
];
