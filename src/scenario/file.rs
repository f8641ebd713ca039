//! The scenario file as written: its tables, and the lines of its keys for
//! messages. The numeric tables are kept as TOML tables and read through
//! the parameter registry ([`crate::params::apply_table`]); the others are
//! typed here.

use crate::model::boundary::RigidMotion;
use crate::params::Range;
use crate::terms::activation::ActivationCurve;
use serde::Deserialize;
use std::path::PathBuf;

/// The file as written. A sweep file is a scenario file with `[patterns]`
/// and `[sweep]` ([`crate::sweep`]); a scenario refuses them.
#[derive(Clone, Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    #[serde(default)]
    pub mesh: MeshSpec,
    /// `[material]` (with `[material.prony]`): the tissue's parameters.
    pub material: Option<toml::Table>,
    /// `[muscle]`: the fibres' parameters.
    pub muscle: Option<toml::Table>,
    #[serde(default)]
    pub activation: Vec<ActivationSpec>,
    /// `[activation_dynamics]`: when present, the `[[activation]]` curves
    /// are excitations and each muscle's activation follows them.
    pub activation_dynamics: Option<toml::Table>,
    #[serde(default)]
    pub boundary: BoundarySpec,
    pub anchor: Option<Vec<AnchorToml>>,
    /// `[solver]` (with `[solver.time_step]`).
    pub solver: Option<toml::Table>,
    /// `[contact]`.
    pub contact: Option<toml::Table>,
    /// `[output]`.
    pub output: Option<toml::Table>,
    /// A sweep's `[patterns]` (refused in a scenario).
    pub patterns: Option<toml::Value>,
    /// A sweep's `[sweep]` (refused in a scenario).
    pub sweep: Option<toml::Value>,
}

/// Which mesh, and which obstacles.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// coarse | full | artisynth.
    pub builtin: Option<String>,
    /// A mesh file (.vtu, .inp, or an ArtiSynth folder), relative to the scenario.
    pub path: Option<PathBuf>,
    /// "builtin" (the default tongue's obstacles; none for other meshes),
    /// "none", or a list of .obj files.
    #[serde(default)]
    pub obstacles: ObstacleSpec,
}

impl Default for MeshSpec {
    fn default() -> Self {
        MeshSpec {
            builtin: Some("full".into()),
            path: None,
            obstacles: ObstacleSpec::default(),
        }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum ObstacleSpec {
    Named(String),
    Files(Vec<PathBuf>),
}

impl Default for ObstacleSpec {
    fn default() -> Self {
        ObstacleSpec::Named("builtin".into())
    }
}

/// One activation entry: a muscle and its curve.
#[derive(Clone, Debug, Deserialize)]
pub struct ActivationSpec {
    pub muscle: String,
    #[serde(flatten)]
    pub curve: ActivationCurve,
}

/// Boundary conditions. Without `fixed`, the default tongue's insertions
/// ([`crate::mesh::tongue::FIXED_SETS`]: hyoid, mandible, mylohyoid_line,
/// sublingual) are fixed, those of them that the mesh has.
#[derive(Clone, Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct BoundarySpec {
    pub fixed: Option<Vec<FixedSpec>>,
    #[serde(default)]
    pub prescribed: Vec<PrescribedSpec>,
}

/// An external muscle origin (`[[anchor]]`): a fixed point pulling a node
/// set with a Hill-type force driven by the muscle's activation. Without any
/// `[[anchor]]`, a mesh that has the default tongue's insertion sets
/// (`STY_L_insertion`, `STY_R_insertion`) gets the styloid anchors.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnchorToml {
    pub muscle: String,
    pub position_m: [f64; 3],
    pub node_set: String,
    pub max_force_n: f64,
}

/// The range of an anchor's maximal force, N.
pub const ANCHOR_FORCE_RANGE_N: Range = Range::closed(0.0, 1e4);

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixedSpec {
    pub set: String,
    #[serde(default = "xyz")]
    pub components: String,
}

fn xyz() -> String {
    "xyz".into()
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PrescribedSpec {
    pub set: String,
    #[serde(default = "xyz")]
    pub components: String,
    #[serde(flatten)]
    pub motion: RigidMotion,
}

/// Line (1-based) of a byte offset.
pub fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())]
        .bytes()
        .filter(|&b| b == b'\n')
        .count()
        + 1
}

/// Line of a dotted key (`material.c10_pa`, `activation.0.level`) in the
/// file, if found.
pub fn key_line(text: &str, key: &str) -> Option<usize> {
    let doc = toml_edit::ImDocument::parse(text).ok()?;
    let mut item: &toml_edit::Item = doc.as_item();
    for part in key.split('.') {
        item = match part.parse::<usize>() {
            Ok(i) => match item {
                toml_edit::Item::ArrayOfTables(a) => {
                    let t = a.get(i)?;
                    return t
                        .span()
                        .map(|s| line_of(text, s.start))
                        .or_else(|| Some(line_of(text, 0)));
                }
                _ => item.get(i)?,
            },
            Err(_) => item.get(part)?,
        };
    }
    item.span().map(|s| line_of(text, s.start))
}

/// The line of entry `index` of the array of tables `table`, for messages.
pub fn entry_line(text: &str, table: &str, index: usize) -> usize {
    let doc = match toml_edit::ImDocument::parse(text) {
        Ok(d) => d,
        Err(_) => return 1,
    };
    let mut item = doc.as_item();
    for part in table.split('.') {
        match item.get(part) {
            Some(i) => item = i,
            None => return 1,
        }
    }
    match item {
        toml_edit::Item::ArrayOfTables(a) => a
            .get(index)
            .and_then(|t| {
                t.iter()
                    .next()
                    .and_then(|(k, _)| t.key(k).and_then(|k| k.span()))
            })
            .map(|s| line_of(text, s.start))
            .unwrap_or(1),
        _ => key_line(text, table).unwrap_or(1),
    }
}
