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
    /// A tracking file's tables (refused in a scenario or a sweep).
    pub recording: Option<toml::Value>,
    pub sensor: Option<toml::Value>,
    pub registration: Option<toml::Value>,
    pub tracking: Option<toml::Value>,
    pub effects: Option<toml::Value>,
    pub jaw: Option<toml::Value>,
    pub hyoid: Option<toml::Value>,
}

/// The kinds of file that share the scenario's tables.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    Scenario,
    Sweep,
    Tracking,
}

impl FileKind {
    fn command(self) -> &'static str {
        match self {
            FileKind::Scenario => "glossa simulate",
            FileKind::Sweep => "glossa sweep",
            FileKind::Tracking => "glossa track",
        }
    }
}

impl ScenarioFile {
    /// The first table of another kind of file: (its key, the kind it
    /// belongs to).
    pub fn foreign_table(&self, kind: FileKind) -> Option<(&'static str, FileKind)> {
        let tables = [
            ("patterns", self.patterns.is_some(), FileKind::Sweep),
            ("sweep", self.sweep.is_some(), FileKind::Sweep),
            ("recording", self.recording.is_some(), FileKind::Tracking),
            ("sensor", self.sensor.is_some(), FileKind::Tracking),
            (
                "registration",
                self.registration.is_some(),
                FileKind::Tracking,
            ),
            ("tracking", self.tracking.is_some(), FileKind::Tracking),
            ("effects", self.effects.is_some(), FileKind::Tracking),
            ("jaw", self.jaw.is_some(), FileKind::Tracking),
            ("hyoid", self.hyoid.is_some(), FileKind::Tracking),
        ];
        tables
            .into_iter()
            .find(|(_, given, of)| *given && *of != kind)
            .map(|(key, _, of)| (key, of))
    }

    /// The message for a table of another kind of file, run as `file`.
    pub fn foreign_message(key: &str, of: FileKind, file: &str) -> String {
        let what = match of {
            FileKind::Scenario => "a scenario",
            FileKind::Sweep => "a sweep file",
            FileKind::Tracking => "a tracking file",
        };
        format!(
            "[{key}] belongs to {what}: run it with `{} {file}`",
            of.command()
        )
    }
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

/// A moved node set (`[[boundary.prescribed]]`): a ramp to a pose (a
/// rotation of `angle_deg` about `axis` through `centre_m`, then
/// `translation_m`, over `duration_s` from `start_s`), or a path of poses
/// (`trajectory`, inline, or `trajectory_csv`, a file of rows
/// `t_s,rx_rad,ry_rad,rz_rad,dx_m,dy_m,dz_m` about `centre_m`). The
/// obstacles named in `obstacles` move with it (the mandible's wall and
/// floor with the jaw).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PrescribedSpec {
    pub set: String,
    #[serde(default = "xyz")]
    pub components: String,
    #[serde(default)]
    pub obstacles: Vec<String>,
    pub centre_m: Option<[f64; 3]>,
    pub axis: Option<[f64; 3]>,
    pub angle_deg: Option<f64>,
    pub translation_m: Option<[f64; 3]>,
    pub start_s: Option<f64>,
    pub duration_s: Option<f64>,
    pub trajectory: Option<TrajectorySpec>,
    pub trajectory_csv: Option<PathBuf>,
}

/// An inline path of poses (see [`crate::model::boundary::RigidTrajectory`]).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectorySpec {
    pub times_s: Vec<f64>,
    pub rotation_rad: Vec<[f64; 3]>,
    pub translation_m: Vec<[f64; 3]>,
}

/// How a [`PrescribedSpec`] moves its set.
pub enum PrescribedForm {
    Ramp(RigidMotion),
    Path(crate::model::boundary::RigidTrajectory),
}

impl PrescribedSpec {
    /// The motion it describes, with `base` to resolve `trajectory_csv`;
    /// the message says what is wrong.
    pub fn form(&self, base: &std::path::Path) -> Result<PrescribedForm, String> {
        let ramp_keys = [
            ("axis", self.axis.is_some()),
            ("angle_deg", self.angle_deg.is_some()),
            ("translation_m", self.translation_m.is_some()),
            ("start_s", self.start_s.is_some()),
            ("duration_s", self.duration_s.is_some()),
        ];
        let path = match (&self.trajectory, &self.trajectory_csv) {
            (Some(_), Some(_)) => {
                return Err("give trajectory or trajectory_csv, not both".into());
            }
            (Some(t), None) => Some(crate::model::boundary::RigidTrajectory {
                centre_m: self.centre_m.unwrap_or_default(),
                times_s: t.times_s.clone(),
                rotation_rad: t.rotation_rad.clone(),
                translation_m: t.translation_m.clone(),
            }),
            (None, Some(f)) => Some(read_trajectory_csv(
                &base.join(f),
                self.centre_m.unwrap_or_default(),
            )?),
            (None, None) => None,
        };
        match path {
            Some(p) => {
                if let Some((key, _)) = ramp_keys.iter().find(|(_, given)| *given) {
                    return Err(format!(
                        "{key} belongs to a ramp; a path gives its poses itself"
                    ));
                }
                Ok(PrescribedForm::Path(p))
            }
            None => Ok(PrescribedForm::Ramp(RigidMotion {
                centre_m: self.centre_m.unwrap_or_default(),
                axis: self.axis.unwrap_or([0.0, 1.0, 0.0]),
                angle_deg: self.angle_deg.unwrap_or(0.0),
                translation_m: self.translation_m.unwrap_or_default(),
                start_s: self.start_s.unwrap_or(0.0),
                duration_s: self
                    .duration_s
                    .ok_or("a ramp needs duration_s (or give a trajectory)")?,
            })),
        }
    }
}

/// Reads a path of poses from a CSV file of rows
/// `t_s,rx_rad,ry_rad,rz_rad,dx_m,dy_m,dz_m` (a header line first); the
/// message names the file and the line.
pub fn read_trajectory_csv(
    path: &std::path::Path,
    centre_m: [f64; 3],
) -> Result<crate::model::boundary::RigidTrajectory, String> {
    let file = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{file}: {e}"))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let expected = ["t_s", "rx_rad", "ry_rad", "rz_rad", "dx_m", "dy_m", "dz_m"];
    match lines.next() {
        Some((_, h)) if h.split(',').map(str::trim).eq(expected) => {}
        Some((i, h)) => {
            return Err(format!(
                "{file}:{}: header '{}': expected {}",
                i + 1,
                h.trim(),
                expected.join(",")
            ))
        }
        None => return Err(format!("{file}: the file is empty (it needs a header)")),
    }
    let mut t = crate::model::boundary::RigidTrajectory {
        centre_m,
        times_s: vec![],
        rotation_rad: vec![],
        translation_m: vec![],
    };
    for (i, line) in lines {
        let v: Vec<f64> = line
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("{file}:{}: {e}", i + 1))?;
        if v.len() != 7 {
            return Err(format!("{file}:{}: {} fields, expected 7", i + 1, v.len()));
        }
        t.times_s.push(v[0]);
        t.rotation_rad.push([v[1], v[2], v[3]]);
        t.translation_m.push([v[4], v[5], v[6]]);
    }
    t.validate().map_err(|m| format!("{file}: {m}"))?;
    Ok(t)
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
