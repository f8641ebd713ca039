//! The WGSL sources of the compute passes, each assembled as the GPU backend
//! and build.rs see it: `shaders/common.wgsl` followed by the pass.

/// Shared structs, bindings, Yeoh and Hill-type laws, mat3 helpers.
pub const COMMON: &str = include_str!("../../../shaders/common.wgsl");

/// A compute pass: its name (= WGSL file stem = entry point = CPU twin module).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Pass {
    ElementForces,
    NodeUpdate,
    StableTimeStep,
    ElementOutputs,
}

impl Pass {
    pub const ALL: [Pass; 4] = [
        Pass::ElementForces,
        Pass::NodeUpdate,
        Pass::StableTimeStep,
        Pass::ElementOutputs,
    ];

    /// The file stem, entry point and CPU module name.
    pub fn name(self) -> &'static str {
        match self {
            Pass::ElementForces => "element_forces",
            Pass::NodeUpdate => "node_update",
            Pass::StableTimeStep => "stable_time_step",
            Pass::ElementOutputs => "element_outputs",
        }
    }

    /// The pass's own WGSL.
    pub fn pass_source(self) -> &'static str {
        match self {
            Pass::ElementForces => include_str!("../../../shaders/element_forces.wgsl"),
            Pass::NodeUpdate => include_str!("../../../shaders/node_update.wgsl"),
            Pass::StableTimeStep => include_str!("../../../shaders/stable_time_step.wgsl"),
            Pass::ElementOutputs => include_str!("../../../shaders/element_outputs.wgsl"),
        }
    }

    /// The module as compiled: common.wgsl, then the pass.
    pub fn source(self) -> String {
        format!("{COMMON}\n{}", self.pass_source())
    }
}
