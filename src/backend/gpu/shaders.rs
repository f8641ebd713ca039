//! The WGSL sources of the compute passes, each assembled from the files
//! that `shaders/passes.txt` lists for it, as build.rs assembles and
//! validates them (the same parser, [`super::manifest`]).

use super::manifest::{self, PassFiles};

include!(concat!(env!("OUT_DIR"), "/shader_files.rs"));

/// The manifest of the passes, `shaders/passes.txt`.
pub const MANIFEST: &str = include_str!("../../../shaders/passes.txt");

/// A compute pass: its name (= its WGSL file `shaders/passes/<name>.wgsl`,
/// its entry point and its CPU twin's module).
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

    /// The files the pass is assembled from, in order (paths under
    /// `shaders/` without `.wgsl`).
    pub fn files(self) -> Vec<String> {
        passes()
            .into_iter()
            .find(|p| p.pass == self.name())
            .map(|p| p.files)
            .unwrap_or_else(|| panic!("shaders/passes.txt lists no pass {}", self.name()))
    }

    /// The module as compiled: its files in order.
    pub fn source(self) -> String {
        manifest::assemble(&self.files(), |f| file(f).map(str::to_string))
            .expect("build.rs checked every file of the manifest")
            .0
    }
}

/// Every pass of the manifest (build.rs checked that it parses).
pub fn passes() -> Vec<PassFiles> {
    manifest::parse(MANIFEST).expect("build.rs checked the manifest")
}

/// The text of shader file `name` (a path under `shaders/` without `.wgsl`).
pub fn file(name: &str) -> Option<&'static str> {
    SHADER_FILES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
}
