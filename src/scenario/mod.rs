//! Scenario files (TOML): mesh, material, muscles and activations, boundary
//! conditions, gravity, contact, duration, outputs.
//!
//! ```toml
//! [mesh]
//! builtin = "coarse"            # coarse | full | artisynth, or path = "my.vtu"
//! obstacles = "builtin"         # builtin | none, or a list of .obj paths
//!
//! [material]                    # passive tissue (Yeoh), every key optional
//! c10_pa = 192.0
//! c20_pa = 90.0
//!
//! [muscle]                      # Hill-type fibres, every key optional
//! sigma_max_pa = 1.0e5
//!
//! [[activation]]
//! muscle = "GGP"                # GGA GGM GGP STY HG VERT TRANS SL IL GH MH, or STY_L ...
//! kind = "constant"             # constant | ramp | piecewise
//! level = 0.1
//!
//! [activation_dynamics]           # optional: the curves above become neural
//! activation_time_constant_s = 0.015    # excitations, and the muscles'
//! deactivation_time_constant_s = 0.05   # activations follow them (Zajac 1989)
//!
//! [[boundary.fixed]]              # default: hyoid, mandible, mylohyoid_line, sublingual
//! set = "hyoid"
//! [[boundary.fixed]]
//! set = "mandible"
//! components = "xyz"
//!
//! [[boundary.prescribed]]         # a node set moved rigidly, e.g. the jaw opening
//! set = "mandible"                # (where a node is also fixed, the motion wins)
//! components = "xyz"
//! centre_m = [-0.08, 0.0, 0.03]   # rotation about an axis through centre_m
//! axis = [0.0, 1.0, 0.0]
//! angle_deg = 5.0                 # |angle_deg| <= 360
//! translation_m = [0.0, 0.0, 0.0] # then a translation, <= 1 m on each axis
//! start_s = 0.0                   # both grow linearly over duration_s, then hold
//! duration_s = 0.1
//!
//! [[anchor]]                      # default: the styloid anchors of the default tongue
//! muscle = "STY_L"
//! position_m = [-0.068, 0.035, 0.05]
//! node_set = "STY_L_insertion"
//! max_force_n = 12.0
//!
//! [solver]
//! duration_s = 0.5
//! damping_alpha_per_s = 20.0
//! hourglass_coefficient = 1.0
//! gravity_m_s2 = [0.0, 0.0, 0.0]
//!
//! [solver.time_step]
//! safety = 0.9                    # dt = safety x the critical step
//! check_interval = 25             # steps between re-evaluations of it
//! # fixed_dt_s = 1e-5             # a fixed step instead (refused above the critical one)
//!
//! [contact]                       # penalty contact with the obstacles
//! enabled = true
//! stiffness_factor = 0.2          # k_c = factor x m / dt^2, in (0, 1]
//! grid_spacing_m = 0.002          # of the signed-distance grids
//! friction_coefficient = 0.0      # Coulomb, in [0, 10]
//!
//! [output]
//! dir = "out/ggp"
//! frame_interval_s = 0.05
//! ```
//!
//! Unknown keys are refused with their line; values out of range are
//! refused with the key and its line.

use crate::material::{MuscleParams, TissueParams};
use crate::mesh::tongue::{self, Resolution};
use crate::mesh::{Mesh, Obstacle};
use crate::muscle_names::MuscleName;
use crate::solver::activation_dynamics::ActivationDynamics;
use crate::solver::boundary::RigidMotion;
use crate::solver::control::ActivationCurve;
use crate::solver::model::{component_mask, ContactParams, ModelConfig, TimeStepParams};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Why a scenario was refused.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}:{line}: {message}")]
    Syntax {
        file: String,
        line: usize,
        message: String,
    },
    #[error("{file}:{line}: key '{key}': {message}")]
    Value {
        file: String,
        line: usize,
        key: String,
        message: String,
    },
    #[error("{file}: {message}")]
    Invalid { file: String, message: String },
    /// A bad value given to the quick form of `glossa simulate` (no file).
    #[error("{flag} {value}: {message}")]
    QuickForm {
        flag: &'static str,
        value: String,
        message: String,
    },
}

/// The file as written.
#[derive(Clone, Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    #[serde(default)]
    pub mesh: MeshSpec,
    #[serde(default)]
    pub material: TissueParams,
    #[serde(default)]
    pub muscle: MuscleParams,
    #[serde(default)]
    pub activation: Vec<ActivationSpec>,
    #[serde(default)]
    pub boundary: BoundarySpec,
    #[serde(default)]
    pub solver: SolverSpec,
    #[serde(default)]
    pub contact: ContactSpec,
    #[serde(default)]
    pub output: OutputSpec,
    pub anchor: Option<Vec<AnchorToml>>,
    /// When present, the `[[activation]]` curves are excitations and each
    /// muscle's activation follows them with these time constants.
    pub activation_dynamics: Option<ActivationDynamics>,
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
/// ([`tongue::FIXED_SETS`]: hyoid, mandible, mylohyoid_line, sublingual) are fixed, those
/// of them that the mesh has.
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

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSpec {
    pub duration_s: f64,
    pub damping_alpha_per_s: f64,
    pub hourglass_coefficient: f64,
    pub gravity_m_s2: [f64; 3],
    pub time_step: TimeStepParams,
}

impl Default for SolverSpec {
    fn default() -> Self {
        let c = ModelConfig::default();
        SolverSpec {
            duration_s: 0.5,
            damping_alpha_per_s: c.damping_alpha_per_s,
            hourglass_coefficient: c.hourglass_coefficient,
            gravity_m_s2: c.gravity_m_s2,
            time_step: c.time_step,
        }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactSpec {
    pub enabled: bool,
    #[serde(flatten)]
    pub params: ContactParams,
}

impl Default for ContactSpec {
    fn default() -> Self {
        ContactSpec {
            enabled: true,
            params: ContactParams::default(),
        }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Output folder, relative to the working directory.
    pub dir: PathBuf,
    /// Time between .vtu frames, s (a frame is also written at t = 0 and at the end).
    pub frame_interval_s: f64,
    /// Write .vtu/.pvd frames at all.
    pub frames: bool,
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            dir: PathBuf::from("out"),
            frame_interval_s: 0.05,
            frames: true,
        }
    }
}

/// A scenario ready to run: the mesh, the model configuration and the run settings.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// A name for titles and summaries (the file stem, or the muscle).
    pub name: String,
    pub mesh: Mesh,
    pub config: ModelConfig,
    pub duration_s: f64,
    pub output: OutputSpec,
    /// The activation dynamics the activations of `config` went through
    /// (None: the curves are applied as written).
    pub activation_dynamics: Option<ActivationDynamics>,
}

/// Line (1-based) of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())]
        .bytes()
        .filter(|&b| b == b'\n')
        .count()
        + 1
}

/// Line of a dotted key (`material.c10_pa`, `activation.0.level`) in the file, if found.
fn key_line(text: &str, key: &str) -> Option<usize> {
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

/// Each muscle's activation driven by its entries' summed excitation
/// through `dynamics`, over the run's `duration_s` (one curve per muscle,
/// in the order the muscles first appear).
fn with_dynamics(
    dynamics: &ActivationDynamics,
    excitations: Vec<(MuscleName, ActivationCurve)>,
    duration_s: f64,
) -> Vec<(MuscleName, ActivationCurve)> {
    let mut order: Vec<MuscleName> = Vec::new();
    for (name, _) in &excitations {
        if !order.contains(name) {
            order.push(*name);
        }
    }
    order
        .into_iter()
        .map(|name| {
            let curves: Vec<ActivationCurve> = excitations
                .iter()
                .filter(|(n, _)| *n == name)
                .map(|(_, c)| c.clone())
                .collect();
            (name, dynamics.activation_curve(&curves, duration_s))
        })
        .collect()
}

/// The number of the array-of-tables entry, for finding its line.
fn entry_line(text: &str, table: &str, index: usize) -> usize {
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

impl Scenario {
    /// Reads and checks a scenario file. Relative mesh and obstacle paths
    /// are taken from the file's folder.
    pub fn from_file(path: &Path) -> Result<Scenario, crate::Error> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            file: file.clone(),
            source,
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scenario".into());
        Scenario::from_str(&text, &file, base, &name)
    }

    /// Parses scenario text; `file` names it in messages, `base` resolves paths.
    pub fn from_str(
        text: &str,
        file: &str,
        base: &Path,
        name: &str,
    ) -> Result<Scenario, crate::Error> {
        let raw: ScenarioFile = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| line_of(text, s.start)).unwrap_or(1);
            ScenarioError::Syntax {
                file: file.into(),
                line,
                message: e.message().to_string(),
            }
        })?;
        let value_err = |key: &str, message: String| -> crate::Error {
            ScenarioError::Value {
                file: file.into(),
                line: key_line(text, key).unwrap_or(1),
                key: key.into(),
                message,
            }
            .into()
        };
        if let Err(crate::material::MaterialError::OutOfRange { name, value, rule }) =
            raw.material.validate()
        {
            return Err(value_err(
                &format!("material.{name}"),
                format!("{value} is out of range: {rule}"),
            ));
        }
        if let Err(crate::material::MaterialError::OutOfRange { name, value, rule }) =
            raw.muscle.validate()
        {
            return Err(value_err(
                &format!("muscle.{name}"),
                format!("{value} is out of range: {rule}"),
            ));
        }
        let s = &raw.solver;
        if !(s.duration_s > 0.0 && s.duration_s <= 1e3) {
            return Err(value_err(
                "solver.duration_s",
                format!("{} must be in (0, 1000] s", s.duration_s),
            ));
        }
        if !(s.damping_alpha_per_s >= 0.0 && s.damping_alpha_per_s <= 1e5) {
            return Err(value_err(
                "solver.damping_alpha_per_s",
                format!("{} must be in [0, 1e5] 1/s", s.damping_alpha_per_s),
            ));
        }
        if !(s.hourglass_coefficient >= 0.0 && s.hourglass_coefficient <= 10.0) {
            return Err(value_err(
                "solver.hourglass_coefficient",
                format!("{} must be in [0, 10]", s.hourglass_coefficient),
            ));
        }
        if s.gravity_m_s2
            .iter()
            .any(|g| !g.is_finite() || g.abs() > 1e3)
        {
            return Err(value_err(
                "solver.gravity_m_s2",
                "each component must be finite, |g| <= 1000 m/s^2".into(),
            ));
        }
        let ts = &s.time_step;
        if !(ts.safety > 0.0 && ts.safety <= 1.0) {
            return Err(value_err(
                "solver.time_step.safety",
                format!("{} must be in (0, 1]", ts.safety),
            ));
        }
        if ts.check_interval == 0 {
            return Err(value_err(
                "solver.time_step.check_interval",
                "must be >= 1".into(),
            ));
        }
        if let Some(dt) = ts.fixed_dt_s {
            if !(dt > 0.0 && dt < 1.0) {
                return Err(value_err(
                    "solver.time_step.fixed_dt_s",
                    format!("{dt} must be in (0, 1) s"),
                ));
            }
        }
        let c = &raw.contact.params;
        if !(c.stiffness_factor > 0.0 && c.stiffness_factor <= 1.0) {
            return Err(value_err(
                "contact.stiffness_factor",
                format!("{} must be in (0, 1]", c.stiffness_factor),
            ));
        }
        if !(c.grid_spacing_m > 1e-5 && c.grid_spacing_m < 0.05) {
            return Err(value_err(
                "contact.grid_spacing_m",
                format!("{} must be in (1e-5, 0.05) m", c.grid_spacing_m),
            ));
        }
        if !(c.friction_coefficient >= 0.0 && c.friction_coefficient <= 10.0) {
            return Err(value_err(
                "contact.friction_coefficient",
                format!("{} must be in [0, 10]", c.friction_coefficient),
            ));
        }
        let o = &raw.output;
        if !(o.frame_interval_s > 0.0) {
            return Err(value_err(
                "output.frame_interval_s",
                format!("{} must be > 0", o.frame_interval_s),
            ));
        }
        if o.frames {
            check_frame_count(raw.solver.duration_s, o.frame_interval_s)
                .map_err(|m| value_err("output.frame_interval_s", m))?;
        }

        let mut activations = Vec::new();
        for (i, a) in raw.activation.iter().enumerate() {
            let name = MuscleName::parse(&a.muscle).ok_or_else(|| -> crate::Error {
                ScenarioError::Value {
                    file: file.into(),
                    line: entry_line(text, "activation", i),
                    key: format!("activation[{}].muscle", i + 1),
                    message: format!(
                        "unknown muscle '{}' (expected GGA GGM GGP STY HG VERT TRANS SL IL GH MH, optionally _L or _R)",
                        a.muscle
                    ),
                }
                .into()
            })?;
            a.curve.validate().map_err(|m| -> crate::Error {
                ScenarioError::Value {
                    file: file.into(),
                    line: entry_line(text, "activation", i),
                    key: format!("activation[{}]", i + 1),
                    message: m,
                }
                .into()
            })?;
            activations.push((name, a.curve.clone()));
        }
        if let Some(d) = &raw.activation_dynamics {
            d.validate().map_err(|(key, message)| {
                value_err(&format!("activation_dynamics.{key}"), message)
            })?;
            activations = with_dynamics(d, activations, s.duration_s);
        }
        let mut fixed_sets = Vec::new();
        for (i, f) in raw.boundary.fixed.iter().flatten().enumerate() {
            let mask = component_mask(&f.components).ok_or_else(|| -> crate::Error {
                ScenarioError::Value {
                    file: file.into(),
                    line: entry_line(text, "boundary.fixed", i),
                    key: format!("boundary.fixed[{}].components", i + 1),
                    message: format!("'{}' is not a set of x, y, z", f.components),
                }
                .into()
            })?;
            fixed_sets.push((f.set.clone(), mask));
        }
        let mut prescribed = Vec::new();
        for (i, p) in raw.boundary.prescribed.iter().enumerate() {
            let line = entry_line(text, "boundary.prescribed", i);
            let mask = component_mask(&p.components).ok_or_else(|| -> crate::Error {
                ScenarioError::Value {
                    file: file.into(),
                    line,
                    key: format!("boundary.prescribed[{}].components", i + 1),
                    message: format!("'{}' is not a set of x, y, z", p.components),
                }
                .into()
            })?;
            p.motion.validate().map_err(|m| -> crate::Error {
                ScenarioError::Value {
                    file: file.into(),
                    line,
                    key: format!("boundary.prescribed[{}]", i + 1),
                    message: m,
                }
                .into()
            })?;
            prescribed.push((p.set.clone(), mask, p.motion.clone()));
        }

        let (mesh, builtin_obstacles) = load_mesh(&raw.mesh, base, file)?;
        if raw.boundary.fixed.is_none() {
            for set in tongue::FIXED_SETS {
                if mesh.node_sets.contains_key(set) {
                    fixed_sets.push((set.to_string(), 7));
                }
            }
        }
        let anchors = match &raw.anchor {
            Some(list) => {
                let mut v = Vec::new();
                for (i, a) in list.iter().enumerate() {
                    let line = entry_line(text, "anchor", i);
                    let bad = |key: &str, message: String| -> crate::Error {
                        ScenarioError::Value {
                            file: file.into(),
                            line,
                            key: format!("anchor[{}].{key}", i + 1),
                            message,
                        }
                        .into()
                    };
                    let muscle = MuscleName::parse(&a.muscle)
                        .ok_or_else(|| bad("muscle", format!("unknown muscle '{}'", a.muscle)))?;
                    if !(a.max_force_n >= 0.0 && a.max_force_n <= 1e4) {
                        return Err(bad(
                            "max_force_n",
                            format!("{} must be in [0, 10000] N", a.max_force_n),
                        ));
                    }
                    if a.position_m.iter().any(|x| !x.is_finite()) {
                        return Err(bad("position_m", "must be finite".into()));
                    }
                    v.push(crate::solver::anchors::AnchorSpec {
                        muscle,
                        position_m: a.position_m,
                        node_set: a.node_set.clone(),
                        max_force_n: a.max_force_n,
                    });
                }
                v
            }
            None => {
                let defaults = tongue::default_anchors();
                if defaults
                    .iter()
                    .all(|a| mesh.node_sets.contains_key(&a.node_set))
                {
                    defaults
                } else {
                    vec![]
                }
            }
        };
        let obstacles = if !raw.contact.enabled {
            vec![]
        } else {
            match &raw.mesh.obstacles {
                ObstacleSpec::Named(n) if n == "builtin" => builtin_obstacles,
                ObstacleSpec::Named(n) if n == "none" => vec![],
                ObstacleSpec::Named(n) => {
                    return Err(value_err(
                        "mesh.obstacles",
                        format!("'{n}': expected \"builtin\", \"none\" or a list of .obj files"),
                    ))
                }
                ObstacleSpec::Files(files) => {
                    let mut v = Vec::new();
                    for f in files {
                        let p = base.join(f);
                        let text =
                            std::fs::read_to_string(&p).map_err(|source| ScenarioError::Io {
                                file: p.display().to_string(),
                                source,
                            })?;
                        let name = p
                            .file_stem()
                            .map(|s| s.to_string_lossy().into_owned())
                            .unwrap_or_default();
                        v.push(Obstacle::from_obj(
                            &text,
                            &p.display().to_string(),
                            &name,
                            tongue::OBSTACLE_THICKNESS,
                        )?);
                    }
                    v
                }
            }
        };
        let config = ModelConfig {
            tissue: raw.material,
            muscle: raw.muscle,
            damping_alpha_per_s: s.damping_alpha_per_s,
            hourglass_coefficient: s.hourglass_coefficient,
            gravity_m_s2: s.gravity_m_s2,
            fixed_sets,
            prescribed,
            obstacles,
            contact: raw.contact.params,
            time_step: s.time_step,
            activations,
            anchors,
        };
        Ok(Scenario {
            name: name.into(),
            mesh,
            config,
            duration_s: s.duration_s,
            output: raw.output,
            activation_dynamics: raw.activation_dynamics,
        })
    }

    /// The scenario with its activation curves taken as excitations through
    /// `dynamics` over its duration (one curve per muscle, see
    /// [`ActivationDynamics::activation_curve`]). Refused when the curves
    /// already went through activation dynamics.
    pub fn with_activation_dynamics(
        mut self,
        dynamics: ActivationDynamics,
    ) -> Result<Scenario, crate::Error> {
        let invalid = |message: String| -> crate::Error {
            ScenarioError::Invalid {
                file: self.name.clone(),
                message,
            }
            .into()
        };
        if self.activation_dynamics.is_some() {
            return Err(invalid(
                "its activations already follow [activation_dynamics]".into(),
            ));
        }
        dynamics
            .validate()
            .map_err(|(key, m)| invalid(format!("activation_dynamics.{key} = {m}")))?;
        let excitations = std::mem::take(&mut self.config.activations);
        self.config.activations = with_dynamics(&dynamics, excitations, self.duration_s);
        self.activation_dynamics = Some(dynamics);
        Ok(self)
    }

    /// The quick form: one muscle at a constant level on a mesh, with the
    /// default boundary conditions (hyoid and mandible fixed) and obstacles.
    pub fn single_muscle(
        mesh_choice: &str,
        muscle: &str,
        activation: f64,
        duration_s: f64,
    ) -> Result<Scenario, crate::Error> {
        for (flag, value) in [("--activation", activation), ("--duration", duration_s)] {
            if value.is_nan() {
                return Err(ScenarioError::QuickForm {
                    flag,
                    value: format!("{value}"),
                    message: "not a number".into(),
                }
                .into());
            }
        }
        let mut text = String::new();
        let mesh_line = match mesh_choice {
            "coarse" | "full" | "artisynth" => format!("builtin = \"{mesh_choice}\""),
            path => format!("path = {}", toml_string(path)),
        };
        text.push_str(&format!("[mesh]\n{mesh_line}\n\n"));
        text.push_str(&format!(
            "[[activation]]\nmuscle = {}\nkind = \"constant\"\nlevel = {activation:?}\n\n",
            toml_string(muscle)
        ));
        text.push_str(&format!("[solver]\nduration_s = {duration_s:?}\n"));
        let name = format!("{}_{}", muscle.to_ascii_uppercase(), activation);
        Scenario::from_str(&text, "command line", Path::new("."), &name).map_err(|e| {
            // Name the flag the value came from, not a line of the text above.
            let crate::Error::Scenario(ScenarioError::Value { key, message, .. }) = &e else {
                return e;
            };
            let (flag, value) = if key.starts_with("mesh") {
                ("--mesh", mesh_choice.to_string())
            } else if key.ends_with(".muscle") {
                ("--muscle", muscle.to_string())
            } else if key.starts_with("activation") {
                ("--activation", format!("{activation}"))
            } else if key.starts_with("solver.duration") {
                ("--duration", format!("{duration_s}"))
            } else {
                return e;
            };
            ScenarioError::QuickForm {
                flag,
                value,
                message: message.clone(),
            }
            .into()
        })
    }
}

/// The most .vtu frames one run may write.
pub const MAX_FRAMES: f64 = 100_000.0;

/// Refuses a frame interval that would write more than [`MAX_FRAMES`]
/// frames over `duration_s` (a slip of the exponent would fill the disk).
pub fn check_frame_count(duration_s: f64, interval_s: f64) -> Result<(), String> {
    let frames = (duration_s / interval_s).ceil() + 1.0;
    if frames <= MAX_FRAMES {
        Ok(())
    } else {
        Err(format!(
            "a frame every {interval_s} s over {duration_s} s is {frames:.3e} frames (at most {MAX_FRAMES})"
        ))
    }
}

fn toml_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Where the ArtiSynth tongue is looked for: `$GLOSSA_DATA/artisynth-tongue`,
/// else `../shared/data/artisynth-tongue` from the working directory or
/// from the crate.
pub fn artisynth_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("GLOSSA_DATA") {
        return PathBuf::from(d).join("artisynth-tongue");
    }
    let local = PathBuf::from("../shared/data/artisynth-tongue");
    if local.exists() {
        return local;
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/artisynth-tongue")
}

fn load_mesh(
    spec: &MeshSpec,
    base: &Path,
    file: &str,
) -> Result<(Mesh, Vec<Obstacle>), crate::Error> {
    match (&spec.builtin, &spec.path) {
        (Some(_), Some(_)) => Err(ScenarioError::Invalid {
            file: file.into(),
            message: "[mesh] takes either builtin or path, not both".into(),
        }
        .into()),
        (Some(b), None) => match b.as_str() {
            "coarse" => {
                let t = tongue::try_generate(Resolution::Coarse)?;
                Ok((t.mesh, t.obstacles))
            }
            "full" => {
                let t = tongue::try_generate(Resolution::Full)?;
                Ok((t.mesh, t.obstacles))
            }
            "artisynth" => Ok((crate::mesh::read_mesh(&artisynth_dir())?, vec![])),
            other => Err(ScenarioError::Invalid {
                file: file.into(),
                message: format!(
                    "[mesh] builtin = \"{other}\": expected coarse, full or artisynth"
                ),
            }
            .into()),
        },
        (None, Some(p)) => Ok((crate::mesh::read_mesh(&base.join(p))?, vec![])),
        (None, None) => {
            let t = tongue::try_generate(Resolution::Full)?;
            Ok((t.mesh, t.obstacles))
        }
    }
}
