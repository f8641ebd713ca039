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
//! [material.ogden]              # optional: Ogden terms added to the Yeoh law
//! mu1_pa = 700.0                # (c10_pa = 0.001, c20_pa = 0 for Ogden alone)
//! alpha1 = -19.0                # negative: stiffer in compression than tension
//!
//! [material.anisotropy]         # optional: a passive fibre reinforcement
//! fibre_stiffness_pa = 200.0    # k_f of the muscle's passive curve (0: isotropic)
//! direction = "muscles"         # each element's muscle fibre, or [x, y, z]
//!
//! [muscle]                      # Hill-type fibres, every key optional
//! sigma_max_pa = 1.0e5
//! active_stiffness_ratio = 1.0  # tissue stiffness at full activation over rest (Duck 1990: 17.7)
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
//! # initial_dt_s = 1e-5           # the first step only, then re-evaluated (a replay's)
//! # mass_scaling_dt_s = 2e-5      # selective mass scaling: elements below it get mass
//! # mass_scaling_cap = 0.01        # at most this share of the mass added (else refused)
//! # mass_scaling_above_cap = false # accept more than the cap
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
//! Every numeric key of `[material]`, `[material.prony]`,
//! `[material.anisotropy]`, `[muscle]`,
//! `[activation_dynamics]`, `[solver]`, `[solver.time_step]`, `[contact]`
//! and `[output]` is a parameter of the registry ([`crate::params`]; the
//! list with units, ranges, defaults and sources is `glossa params` and
//! `docs/parameters.md`). Unknown keys are refused with their line; values
//! out of range are refused with the key and its line.

pub mod file;

use crate::mesh::tongue::{self, Resolution};
use crate::mesh::{AnchorSpec, Mesh, Obstacle};
use crate::model::{component_mask, FibreDirection, ModelConfig};
use crate::muscle_names::MuscleName;
use crate::params::{apply_table, ParamSet, Range, TableError};
use crate::terms::activation::dynamics::ActivationDynamics;
use crate::terms::activation::ActivationCurve;
use file::{entry_line, key_line, line_of, FileKind, MeshSpec, ObstacleSpec, ScenarioFile};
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

crate::params::parameters! {
    /// The run's length (scenario section `[solver]`).
    pub struct RunParams {
        /// Simulated time, s.
        duration_s: f64 = 0.5, unit "s", range Range::open_closed(0.0, 1e3),
            source "the chapter's runs: 500 ms";
    }
}

crate::params::parameters! {
    /// What a run writes (scenario section `[output]`, besides its `dir`).
    pub struct OutputParams {
        /// Time between .vtu frames, s (a frame is also written at t = 0
        /// and at the end; at most [`MAX_FRAMES`] frames).
        frame_interval_s: f64 = 0.05, unit "s", range Range::open(0.0, 1e3),
            source "glossa's choice: 11 frames over the chapter's 500 ms";
        /// Write .vtu/.pvd frames at all.
        frames: bool = true, unit "", range Range::FINITE, source "on";
    }
}

/// Where and what a run writes.
#[derive(Clone, Debug)]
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
        let p = OutputParams::default();
        OutputSpec {
            dir: PathBuf::from("out"),
            frame_interval_s: p.frame_interval_s,
            frames: p.frames,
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
    /// The work the run may take ([`crate::run::budget`]; not a key of the
    /// file: `--allow-long` lifts it).
    pub limits: crate::run::budget::Limits,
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

/// Reads a file's scenario tables: `text` is the file (for lines), `file`
/// names it in messages.
pub struct Reader<'a> {
    pub text: &'a str,
    pub file: &'a str,
}

impl Reader<'_> {
    /// The error of key `key`, at its line.
    pub fn value_err(&self, key: &str, message: String) -> crate::Error {
        ScenarioError::Value {
            file: self.file.into(),
            line: key_line(self.text, key).unwrap_or(1),
            key: key.into(),
            message,
        }
        .into()
    }

    /// Applies `table` (section `section`) to `sets`, leaving the keys of
    /// `skip` alone.
    pub fn apply(
        &self,
        section: &str,
        table: Option<&toml::Table>,
        sets: &mut [&mut dyn ParamSet],
        skip: &[&str],
    ) -> Result<(), crate::Error> {
        let Some(t) = table else { return Ok(()) };
        apply_table(section, t, sets, skip)
            .map_err(|TableError { key, message }| self.value_err(&key, message))
    }

    /// The sub-table `key` of `table`, or an error if `key` is not a table.
    pub fn sub_table<'t>(
        &self,
        table: Option<&'t toml::Table>,
        section: &str,
        key: &str,
    ) -> Result<Option<&'t toml::Table>, crate::Error> {
        match table.and_then(|t| t.get(key)) {
            None => Ok(None),
            Some(toml::Value::Table(t)) => Ok(Some(t)),
            Some(other) => Err(self.value_err(
                &format!("{section}.{key}"),
                format!(
                    "expected a table [{section}.{key}], found {}",
                    other.type_str()
                ),
            )),
        }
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
        let raw = parse_file(text, file)?;
        let reader = Reader { text, file };
        if let Some((key, of)) = raw.foreign_table(FileKind::Scenario) {
            return Err(reader.value_err(key, ScenarioFile::foreign_message(key, of, file)));
        }
        // An empty file (a truncated copy, a wrong path to a new file) would
        // run the full tongue for 0.5 s without a word: it is refused.
        if toml::from_str::<toml::Table>(text).is_ok_and(|t| t.is_empty()) {
            return Err(ScenarioError::Invalid {
                file: file.into(),
                message: "the scenario file is empty: it needs at least a [mesh] table \
                          (e.g. builtin = \"full\" for the default tongue)"
                    .into(),
            }
            .into());
        }
        Scenario::from_parsed(&raw, &reader, base, name)
    }

    /// The scenario of a parsed file (a scenario or a sweep file).
    pub(crate) fn from_parsed(
        raw: &ScenarioFile,
        reader: &Reader,
        base: &Path,
        name: &str,
    ) -> Result<Scenario, crate::Error> {
        let mut config = ModelConfig::default();
        let mut run = RunParams::default();
        let mut out = OutputParams::default();
        let mut dynamics = raw
            .activation_dynamics
            .as_ref()
            .map(|_| ActivationDynamics::default());
        apply_sections(raw, reader, &mut config, &mut run, &mut out, &mut dynamics)?;
        // The two steps exclude each other: refused here, at the key, not
        // when a run starts.
        if let (Some(initial), Some(fixed)) =
            (config.time_step.initial_dt_s, config.time_step.fixed_dt_s)
        {
            return Err(reader.value_err(
                "solver.time_step.initial_dt_s",
                format!(
                    "{initial:e} s beside fixed_dt_s = {fixed:e} s (line {}): a fixed step has no first step of its own; give one of them",
                    key_line(reader.text, "solver.time_step.fixed_dt_s").unwrap_or(1)
                ),
            ));
        }
        // With frames = false the run still stops at every interval (the
        // summary's checkpoints), so the count is bounded either way.
        check_frame_count(run.duration_s, out.frame_interval_s)
            .map_err(|m| reader.value_err("output.frame_interval_s", m))?;
        let dir = match raw.output.as_ref().and_then(|o| o.get("dir")) {
            None => OutputSpec::default().dir,
            Some(toml::Value::String(s)) => PathBuf::from(s),
            Some(other) => {
                return Err(reader.value_err(
                    "output.dir",
                    format!("expected a folder name, found {}", other.type_str()),
                ))
            }
        };
        config.activations = activations(raw, reader)?;
        if let Some(d) = &dynamics {
            config.activations =
                with_dynamics(d, std::mem::take(&mut config.activations), run.duration_s);
        }
        let (mesh, builtin_obstacles) = load_mesh(&raw.mesh, base, reader.file)?;
        config.fixed_sets = match &raw.boundary.fixed {
            Some(_) => fixed_sets(raw, reader)?,
            None => default_fixed_sets(&mesh),
        };
        let moved = prescribed(raw, reader, base)?;
        config.prescribed = moved.ramps;
        config.trajectories = moved.paths;
        config.moving_obstacles = moved.obstacles;
        config.anchors = match &raw.anchor {
            Some(_) => anchors(raw, reader)?,
            None => default_anchors(&mesh),
        };
        config.obstacles = obstacles(&raw.mesh.obstacles, base, builtin_obstacles, reader)?;
        Ok(Scenario {
            name: name.into(),
            mesh,
            config,
            duration_s: run.duration_s,
            output: OutputSpec {
                dir,
                frame_interval_s: out.frame_interval_s,
                frames: out.frames,
            },
            activation_dynamics: dynamics,
            limits: Default::default(),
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
            .map_err(|e| invalid(e.in_section("activation_dynamics").to_string()))?;
        let excitations = std::mem::take(&mut self.config.activations);
        self.config.activations = with_dynamics(&dynamics, excitations, self.duration_s);
        self.activation_dynamics = Some(dynamics);
        Ok(self)
    }

    /// The quick form: one muscle at a constant level on a mesh, with the
    /// default boundary conditions, anchors and obstacles of a scenario
    /// file that names only the mesh. Each bad value names its flag.
    pub fn single_muscle(
        mesh_choice: &str,
        muscle: &str,
        activation: f64,
        duration_s: f64,
    ) -> Result<Scenario, crate::Error> {
        let flag = |flag: &'static str, value: String, message: String| -> crate::Error {
            ScenarioError::QuickForm {
                flag,
                value,
                message,
            }
            .into()
        };
        for (f, value) in [("--activation", activation), ("--duration", duration_s)] {
            if value.is_nan() {
                return Err(flag(f, format!("{value}"), "not a number".into()));
            }
        }
        let name = MuscleName::parse(muscle).ok_or_else(|| {
            flag(
                "--muscle",
                muscle.into(),
                format!("unknown muscle '{muscle}' ({MUSCLES_EXPECTED})"),
            )
        })?;
        let curve = ActivationCurve::Constant {
            level: activation,
            start_s: 0.0,
        };
        curve
            .validate()
            .map_err(|m| flag("--activation", format!("{activation}"), m))?;
        let mut run = RunParams::default();
        run.set("duration_s", &[duration_s]).map_err(|e| {
            let message = match e {
                crate::params::ParamError::OutOfRange { rule, .. } => {
                    format!("{duration_s} must be {rule}")
                }
                other => other.to_string(),
            };
            flag("--duration", format!("{duration_s}"), message)
        })?;
        let mesh = match mesh_choice {
            "coarse" | "full" | "artisynth" => MeshSpec {
                builtin: Some(mesh_choice.into()),
                ..Default::default()
            },
            path => MeshSpec {
                builtin: None,
                path: Some(PathBuf::from(path)),
                ..Default::default()
            },
        };
        let raw = ScenarioFile {
            mesh,
            ..Default::default()
        };
        let reader = Reader {
            text: "",
            file: "command line",
        };
        let label = format!("{}_{}", muscle.to_ascii_uppercase(), activation);
        let mut s =
            Scenario::from_parsed(&raw, &reader, Path::new("."), &label).map_err(|e| match e {
                crate::Error::Scenario(ScenarioError::Invalid { message, .. }) => {
                    flag("--mesh", mesh_choice.into(), message)
                }
                other => other,
            })?;
        s.config.activations = vec![(name, curve)];
        s.duration_s = run.duration_s;
        Ok(s)
    }
}

/// What a muscle name may be, for messages.
const MUSCLES_EXPECTED: &str =
    "expected GGA GGM GGP STY HG VERT TRANS SL IL GH MH, optionally _L or _R";

/// Parses the file's text, naming the line of a syntax error or an unknown
/// table.
fn parse_file(text: &str, file: &str) -> Result<ScenarioFile, crate::Error> {
    toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| line_of(text, s.start)).unwrap_or(1);
        ScenarioError::Syntax {
            file: file.into(),
            line,
            message: e.message().to_string(),
        }
        .into()
    })
}

/// Parses a sweep or a tracking file (`kind`): its scenario part, and the
/// file kept for its own tables; a table of another kind of file is
/// refused.
pub(crate) fn parse_with_scenario(
    text: &str,
    file: &str,
    base: &Path,
    name: &str,
    kind: FileKind,
) -> Result<(Scenario, ScenarioFile), crate::Error> {
    let raw = parse_file(text, file)?;
    let reader = Reader { text, file };
    if let Some((key, of)) = raw.foreign_table(kind) {
        return Err(reader.value_err(key, ScenarioFile::foreign_message(key, of, file)));
    }
    let scenario = Scenario::from_parsed(&raw, &reader, base, name)?;
    Ok((scenario, raw))
}

/// Applies the numeric tables of `raw` through the registry: the model's
/// sections ([`ModelConfig::sections`]), the run's length, the outputs and
/// the activation dynamics.
fn apply_sections<'a>(
    raw: &ScenarioFile,
    reader: &Reader,
    config: &'a mut ModelConfig,
    run: &'a mut RunParams,
    out: &mut OutputParams,
    dynamics: &mut Option<ActivationDynamics>,
) -> Result<(), crate::Error> {
    let prony = reader.sub_table(raw.material.as_ref(), "material", "prony")?;
    let ogden = reader.sub_table(raw.material.as_ref(), "material", "ogden")?;
    let anisotropy = reader.sub_table(raw.material.as_ref(), "material", "anisotropy")?;
    if let Some(d) = anisotropy.and_then(|t| t.get("direction")) {
        config.tissue_fibre =
            fibre_direction(d).map_err(|m| reader.value_err("material.anisotropy.direction", m))?;
    }
    let time_step = reader.sub_table(raw.solver.as_ref(), "solver", "time_step")?;
    // The run's length is read with the model's [solver] keys.
    let mut run = Some(run as &'a mut dyn ParamSet);
    for (section, mut sets) in config.sections() {
        let (table, skip): (Option<&toml::Table>, &[&str]) = match section {
            "material" => (raw.material.as_ref(), &["prony", "ogden", "anisotropy"]),
            "material.prony" => (prony, &[]),
            "material.ogden" => (ogden, &[]),
            "material.anisotropy" => (anisotropy, &["direction"]),
            "muscle" => (raw.muscle.as_ref(), &[]),
            "solver" => {
                sets.extend(run.take());
                (raw.solver.as_ref(), &["time_step"])
            }
            "solver.time_step" => (time_step, &[]),
            "contact" => (raw.contact.as_ref(), &[]),
            other => unreachable!("no table for section {other}"),
        };
        reader.apply(section, table, &mut sets, skip)?;
    }
    reader.apply("output", raw.output.as_ref(), &mut [out], &["dir"])?;
    if let Some(d) = dynamics {
        reader.apply(
            "activation_dynamics",
            raw.activation_dynamics.as_ref(),
            &mut [d],
            &[],
        )?;
    }
    Ok(())
}

/// `[material.anisotropy] direction`: "muscles" or a vector [x, y, z] of
/// non-zero length (normalised).
fn fibre_direction(value: &toml::Value) -> Result<FibreDirection, String> {
    let expected = "expected \"muscles\" or a direction [x, y, z]";
    match value {
        toml::Value::String(s) if s == "muscles" => Ok(FibreDirection::Muscles),
        toml::Value::String(s) => Err(format!("\"{s}\": {expected}")),
        toml::Value::Array(a) => {
            let v: Vec<f64> = a
                .iter()
                .map(|x| match x {
                    toml::Value::Float(f) => Some(*f),
                    toml::Value::Integer(i) => Some(*i as f64),
                    _ => None,
                })
                .collect::<Option<_>>()
                .ok_or_else(|| format!("{value}: {expected} of numbers"))?;
            let len = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if v.len() != 3 || !(len > 0.0) || !len.is_finite() {
                return Err(format!(
                    "{value}: {expected} of three numbers, not all zero"
                ));
            }
            Ok(FibreDirection::Uniform([
                v[0] / len,
                v[1] / len,
                v[2] / len,
            ]))
        }
        other => Err(format!("found {}: {expected}", other.type_str())),
    }
}

/// The `[[activation]]` entries, each muscle named and each curve checked.
fn activations(
    raw: &ScenarioFile,
    reader: &Reader,
) -> Result<Vec<(MuscleName, ActivationCurve)>, crate::Error> {
    let mut out = Vec::new();
    for (i, a) in raw.activation.iter().enumerate() {
        let bad = |key: String, message: String| -> crate::Error {
            ScenarioError::Value {
                file: reader.file.into(),
                line: entry_line(reader.text, "activation", i),
                key,
                message,
            }
            .into()
        };
        let name = MuscleName::parse(&a.muscle).ok_or_else(|| {
            bad(
                format!("activation[{}].muscle", i + 1),
                format!("unknown muscle '{}' ({MUSCLES_EXPECTED})", a.muscle),
            )
        })?;
        a.curve
            .validate()
            .map_err(|m| bad(format!("activation[{}]", i + 1), m))?;
        out.push((name, a.curve.clone()));
    }
    Ok(out)
}

/// The `[[boundary.fixed]]` entries.
fn fixed_sets(raw: &ScenarioFile, reader: &Reader) -> Result<Vec<(String, u8)>, crate::Error> {
    let mut out = Vec::new();
    for (i, f) in raw.boundary.fixed.iter().flatten().enumerate() {
        let mask = component_mask(&f.components).ok_or_else(|| -> crate::Error {
            ScenarioError::Value {
                file: reader.file.into(),
                line: entry_line(reader.text, "boundary.fixed", i),
                key: format!("boundary.fixed[{}].components", i + 1),
                message: format!("'{}' is not a set of x, y, z", f.components),
            }
            .into()
        })?;
        out.push((f.set.clone(), mask));
    }
    Ok(out)
}

/// The default tongue's insertions ([`tongue::FIXED_SETS`]) that `mesh` has,
/// fixed in x, y and z.
pub fn default_fixed_sets(mesh: &Mesh) -> Vec<(String, u8)> {
    tongue::FIXED_SETS
        .iter()
        .filter(|s| mesh.node_sets.contains_key(**s))
        .map(|s| (s.to_string(), 7))
        .collect()
}

/// The moved node sets of `[[boundary.prescribed]]`, by their form:
/// the ramps and the paths (numbered after the ramps), each with its set
/// and components, and the obstacles that move with each.
struct Moved {
    ramps: Vec<(String, u8, crate::model::boundary::RigidMotion)>,
    paths: Vec<(String, u8, crate::model::boundary::RigidTrajectory)>,
    obstacles: Vec<(String, usize)>,
}

/// The `[[boundary.prescribed]]` entries.
fn prescribed(raw: &ScenarioFile, reader: &Reader, base: &Path) -> Result<Moved, crate::Error> {
    let mut out = Moved {
        ramps: vec![],
        paths: vec![],
        obstacles: vec![],
    };
    // Each entry's obstacles, with the entry's index among ramps or paths.
    let mut moving: Vec<(String, bool, usize)> = Vec::new();
    for (i, p) in raw.boundary.prescribed.iter().enumerate() {
        let bad = |key: String, message: String| -> crate::Error {
            ScenarioError::Value {
                file: reader.file.into(),
                line: entry_line(reader.text, "boundary.prescribed", i),
                key,
                message,
            }
            .into()
        };
        let mask = component_mask(&p.components).ok_or_else(|| {
            bad(
                format!("boundary.prescribed[{}].components", i + 1),
                format!("'{}' is not a set of x, y, z", p.components),
            )
        })?;
        let key = format!("boundary.prescribed[{}]", i + 1);
        let form = p.form(base).map_err(|m| bad(key.clone(), m))?;
        match form {
            file::PrescribedForm::Ramp(m) => {
                m.validate().map_err(|e| bad(key.clone(), e))?;
                moving.extend(
                    p.obstacles
                        .iter()
                        .map(|o| (o.clone(), false, out.ramps.len())),
                );
                out.ramps.push((p.set.clone(), mask, m));
            }
            file::PrescribedForm::Path(t) => {
                t.validate().map_err(|e| bad(key.clone(), e))?;
                moving.extend(
                    p.obstacles
                        .iter()
                        .map(|o| (o.clone(), true, out.paths.len())),
                );
                out.paths.push((p.set.clone(), mask, t));
            }
        }
    }
    let ramps = out.ramps.len();
    out.obstacles = moving
        .into_iter()
        .map(|(o, path, k)| (o, if path { ramps + k } else { k }))
        .collect();
    Ok(out)
}

/// The `[[anchor]]` entries.
fn anchors(raw: &ScenarioFile, reader: &Reader) -> Result<Vec<AnchorSpec>, crate::Error> {
    let mut v = Vec::new();
    for (i, a) in raw.anchor.iter().flatten().enumerate() {
        let bad = |key: &str, message: String| -> crate::Error {
            ScenarioError::Value {
                file: reader.file.into(),
                line: entry_line(reader.text, "anchor", i),
                key: format!("anchor[{}].{key}", i + 1),
                message,
            }
            .into()
        };
        let muscle = MuscleName::parse(&a.muscle)
            .ok_or_else(|| bad("muscle", format!("unknown muscle '{}'", a.muscle)))?;
        let range = file::ANCHOR_FORCE_RANGE_N;
        if !range.contains(a.max_force_n) {
            return Err(bad(
                "max_force_n",
                format!("{} must be {} N", a.max_force_n, range.describe()),
            ));
        }
        if a.position_m.iter().any(|x| !x.is_finite()) {
            return Err(bad("position_m", "must be finite".into()));
        }
        v.push(AnchorSpec {
            muscle,
            position_m: a.position_m,
            node_set: a.node_set.clone(),
            max_force_n: a.max_force_n,
        });
    }
    Ok(v)
}

/// The default tongue's styloid anchors, when `mesh` has their insertion
/// sets; none otherwise.
pub fn default_anchors(mesh: &Mesh) -> Vec<AnchorSpec> {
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

/// The obstacles of `[mesh] obstacles`.
fn obstacles(
    spec: &ObstacleSpec,
    base: &Path,
    builtin: Vec<Obstacle>,
    reader: &Reader,
) -> Result<Vec<Obstacle>, crate::Error> {
    match spec {
        ObstacleSpec::Named(n) if n == "builtin" => Ok(builtin),
        ObstacleSpec::Named(n) if n == "none" => Ok(vec![]),
        ObstacleSpec::Named(n) => Err(reader.value_err(
            "mesh.obstacles",
            format!("'{n}': expected \"builtin\", \"none\" or a list of .obj files"),
        )),
        ObstacleSpec::Files(files) => {
            let mut v = Vec::new();
            for f in files {
                let p = base.join(f);
                let text = std::fs::read_to_string(&p).map_err(|source| ScenarioError::Io {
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
            Ok(v)
        }
    }
}

/// The most checkpoints (.vtu frames, where written) one run may have.
pub const MAX_FRAMES: f64 = 100_000.0;

/// Refuses a frame interval that would make more than [`MAX_FRAMES`]
/// checkpoints over `duration_s` (a slip of the exponent would fill the
/// disk, or, with frames = false, stop the run at every checkpoint). The
/// bound holds whether frames are written or not.
pub fn check_frame_count(duration_s: f64, interval_s: f64) -> Result<(), String> {
    let frames = (duration_s / interval_s).ceil() + 1.0;
    if frames <= MAX_FRAMES {
        Ok(())
    } else {
        Err(format!(
            "a frame every {} s over {} s is {frames:.3e} frames (at most {MAX_FRAMES}, with or without frames = false)",
            crate::params::short_number(interval_s),
            crate::params::short_number(duration_s),
        ))
    }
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

/// The mesh of `[mesh]`, and the built-in obstacles that go with it (the
/// default tongue's; none for other meshes).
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

/// Every parameter set a scenario file reads, by section (the model's,
/// the run's length, the outputs, the activation dynamics), each at its
/// default, for the registry's documentation.
pub fn parameter_sets() -> Vec<(&'static str, Vec<Box<dyn ParamSet>>)> {
    let c = ModelConfig::default();
    let t = c.tissue;
    vec![
        (
            "material",
            vec![Box::new(t.yeoh), Box::new(t.volumetric), Box::new(t.mass)],
        ),
        ("material.prony", vec![Box::new(t.prony)]),
        ("material.ogden", vec![Box::new(t.ogden)]),
        ("material.anisotropy", vec![Box::new(t.anisotropy)]),
        ("muscle", vec![Box::new(c.fibre)]),
        (
            "activation_dynamics",
            vec![Box::new(ActivationDynamics::default())],
        ),
        (
            "solver",
            vec![
                Box::new(RunParams::default()),
                Box::new(c.solver),
                Box::new(c.hourglass),
            ],
        ),
        ("solver.time_step", vec![Box::new(c.time_step)]),
        ("contact", vec![Box::new(c.contact)]),
        ("output", vec![Box::new(OutputParams::default())]),
    ]
}
