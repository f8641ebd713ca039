//! The tracking file (TOML): a scenario file (every scenario key works:
//! `[mesh]`, `[material]`, `[muscle]`, `[solver]`, `[contact]`,
//! `[[boundary.fixed]]`, `[[anchor]]` ...) with the tables below.
//!
//! ```toml
//! [recording]
//! file = "../shared/data/ema-haskins/F01_B01_S01_R01_N_sensors.csv"
//! time_column = "t_s"
//! unit = "mm"                  # mm | cm | m: the unit of the position columns
//! noise_mm = 0.3               # optional: the sensors' noise (standard deviation)
//! max_gap_s = 0.05             # longest gap interpolated (longer ones are refused)
//! window_s = [0.0, 2.61]       # optional: the part of the recording tracked
//!
//! [[sensor]]                   # one per sensor used
//! name = "TT"
//! columns = ["TT_c1", "TT_c2", "TT_c3"]
//! role = "target"              # target (on the tongue) | jaw | reference
//! # attach_m = [0.044, 0.0, 0.017]  # where on the model; default: the nearest
//!                                   # point of its upper surface at the first sample
//!
//! [registration]
//! # incisor_m = [0.0555, 0.0, 0.024] # default: the model's upper incisor
//! scale = 1.0                  # from the speaker to the model
//! targets = "displacement"     # displacement (from the first sample) | position
//! reference_s = 0.0            # displacements from the mean of the first samples over this span
//! max_distance_m = 0.02        # a sensor farther from the surface is refused
//!
//! [tracking]
//! window_s = 0.02              # the inverse's window (a multiple of the sampling)
//! # muscles = ["GGA", "GGM", "GGP", "STY", "HG", "VERT", "TRANS", "SL", "IL", "GH", "MH"]
//! paired = true                # false: left and right sides apart (GGP_L, GGP_R ...)
//! perturbation = 0.02          # of each activation, for the sensitivities
//! size_weight_mm2 = 0.01       # regularisation of the activations' size
//! change_weight_mm2 = 1.0      # and of their change from window to window
//! velocity_weight_s = 0.01     # the sensors' velocity matched too, times this
//! lookahead_s = 0.02           # the batch's runs go on this long, controls held
//! max_change = 0.1            # the most an activation changes per window
//! strain_limit = 1.2           # each element's von Mises strain held under this
//! strain_weight_mm = 100.0     # mm of sensor error per unit of strain over it (0: off)
//! settle_s = 0.0               # settling at rest before the first sample
//!
//! [effects]
//! declared = []                # effects the model is declared with
//! candidates = ["jaw", "hyoid", "activation_dynamics", "active_stiffening", "attachment"]
//! held_out = true              # judge by leave-one-target-out folds (false: in-sample)
//! held_out_margin = 0.1        # a candidate must lower the held-out error by this share
//! in_sample_margin = 0.1       # ... and the in-sample error by this share
//! attachment_reach_mm = 16.0   # `attachment`: the largest offset tried, forward and back
//! attachment_step_mm = 2.0     # ... in steps of this (a compass search of trackings)
//!
//! [jaw]                        # the `jaw` effect: the mandible follows the jaw sensors
//! hinge_mm = [-85.0, 0.0, 25.0]  # its rotation centre, in the recording's frame
//! translation_weight = 1.0     # how much a translation costs beside the rotation
//! smoothing_s = 0.01           # Gaussian smoothing of the estimated pose
//! rest = "first"               # first | closest: the sample the model's rest mandible is
//!                              # (closest: the most closed one; the mandible opens to the
//!                              # first sample's pose over the first half of settle_s)
//! # sets = ["mandible", "mylohyoid_line", "sublingual"]  # the nodes that ride on it
//! # obstacles = ["mandible"]   # the obstacles that ride on it
//!
//! [hyoid]                      # the `hyoid` effect: the hyoid seat translates
//! # set = "hyoid"
//! max_mm = 10.0                # its largest translation along x and z
//! change_weight_mm2 = 1.0      # regularisation of its change per window (per mm)
//! ```
//!
//! Every numeric key is a parameter of the registry (`glossa params`);
//! unknown keys and values out of range are refused with the file, the line
//! and the key.

use super::TrackError;
use crate::params::{ParamSet, Range};
use crate::scenario::file::{FileKind, ScenarioFile};
use crate::scenario::{Reader, Scenario};
use std::path::{Path, PathBuf};

crate::params::parameters! {
    /// How the recording is read (table `[recording]`).
    pub struct RecordingParams {
        /// The sensors' noise (standard deviation), mm; absent: not declared.
        noise_mm: Option<f64> = None, unit "mm", range Range::open(0.0, 100.0),
            source "none: the recording's own";
        /// The longest gap (missing samples) filled by linear interpolation, s.
        max_gap_s: f64 = 0.05, unit "s", range Range::closed(0.0, 10.0),
            source "glossa's choice: five samples at 100 Hz";
    }
}

crate::params::parameters! {
    /// The recording's frame to the model's (table `[registration]`).
    pub struct RegistrationParams {
        /// The uniform scale from the speaker to the model.
        scale: f64 = 1.0, unit "-", range Range::closed(0.2, 5.0),
            source "1: the model's size";
        /// The largest distance from a target sensor to the model's upper
        /// surface at the first sample, m.
        max_distance_m: f64 = 0.02, unit "m", range Range::open_closed(0.0, 0.1),
            source "glossa's choice: 2 cm, the tongue's half height";
        /// With displacement targets, the span from the first sample over
        /// which the measured positions are averaged for the reference the
        /// displacements are taken from (0: the first sample alone), s. A
        /// recording that starts at rest averages the reference's noise
        /// away; one that starts in motion should keep 0.
        reference_s: f64 = 0.0, unit "s", range Range::closed(0.0, 1.0),
            source "0: the first sample";
    }
}

crate::params::parameters! {
    /// The inverse (table `[tracking]`).
    pub struct TrackParams {
        /// The window of each least-squares solve, s.
        window_s: f64 = 0.02, unit "s", range Range::closed(1e-4, 1.0),
            source "measured: 20 ms with the 20 ms look-ahead tracks best (docs/tracking/method.md)";
        /// Left and right sides of a paired muscle together.
        paired: bool = true, unit "", range Range::FINITE, source "together";
        /// The step of each activation for the sensitivities.
        perturbation: f64 = 0.02, unit "-", range Range::closed(1e-4, 0.5),
            source "glossa's choice: small against the activations, large against round-off";
        /// The regularisation of the activations' size: the cost of an
        /// activation of 1, mm^2 of sensor error.
        size_weight_mm2: f64 = 0.01, unit "mm^2", range Range::closed(0.0, 1e6),
            source "glossa's choice";
        /// The regularisation of the activations' change from a window to
        /// the next: the cost of a change of 1, mm^2.
        change_weight_mm2: f64 = 1.0, unit "mm^2", range Range::closed(0.0, 1e6),
            source "glossa's choice";
        /// The weight of the sensors' velocity at each window's end beside
        /// their positions: a velocity error of 1 mm/s counts as a position
        /// error of this many mm (0: positions only). Matching the velocity
        /// too keeps the tongue from overshooting into the next window.
        velocity_weight_s: f64 = 0.01, unit "s", range Range::closed(0.0, 1.0),
            source "glossa's choice: one window";
        /// How far past each window the batch's runs go on, the controls
        /// held, their positions there matched too (0: none): the
        /// activations' effect outlasts the window, and a window that sees
        /// only itself overshoots. A multiple of the sampling interval.
        lookahead_s: f64 = 0.02, unit "s", range Range::closed(0.0, 1.0),
            source "glossa's choice: two windows";
        /// The most a muscle's activation may change from one window to
        /// the next (a trust region: the window's sensitivities hold for
        /// small changes only; a step of a few tenths snaps the soft
        /// tissue's elements within milliseconds, docs/tracking/method.md).
        max_change: f64 = 0.1, unit "-", range Range::closed(1e-3, 1.0),
            source "glossa's choice: from rest to full activation in ten windows";
        /// The strain guard's limit: the largest von Mises strain an
        /// element is let reach at a window's samples (src/track/guard.rs).
        strain_limit: f64 = 1.2, unit "-", range Range::closed(0.05, 10.0),
            source "the chapter's largest simulated strain, 120 % (styloglossus; Hermant et al., Fig. 7)";
        /// The cost of an element's strain over the limit, mm of sensor
        /// error per unit of strain (0: no guard).
        strain_weight_mm: f64 = 100.0, unit "mm", range Range::closed(0.0, 1e6),
            source "glossa's choice: 0.01 over the limit costs as much as 1 mm of sensor error";
        /// Settling at rest (no activation) before the first sample, s.
        settle_s: f64 = 0.0, unit "s", range Range::closed(0.0, 10.0),
            source "none";
    }
}

crate::params::parameters! {
    /// Which effects are kept (table `[effects]`).
    pub struct EffectParams {
        /// Judge the candidates by leave-one-target-out folds (false: by the
        /// in-sample error, about a third of the runs fewer).
        held_out: bool = true, unit "", range Range::FINITE, source "held out";
        /// The share of the held-out error a candidate must remove to be kept.
        held_out_margin: f64 = 0.1, unit "-", range Range::closed(0.0, 1.0),
            source "glossa's choice: a tenth, above the folds' scatter";
        /// The share of the in-sample error a candidate must remove too
        /// (0: it need only lower it): an effect the data hold fits them
        /// better as well as predicting them better.
        in_sample_margin: f64 = 0.1, unit "-", range Range::closed(0.0, 1.0),
            source "glossa's choice: a tenth, as held_out_margin";
        /// The `attachment` candidate: the largest offset of the sensors'
        /// points tried, forward and back (along x), mm.
        attachment_reach_mm: f64 = 16.0, unit "mm", range Range::closed(0.0, 50.0),
            source "glossa's choice: beyond the 14 to 15 mm the shared sentence's arc-length probe moved the sensors";
        /// ... in steps of this, mm.
        attachment_step_mm: f64 = 2.0, unit "mm", range Range::closed(0.1, 50.0),
            source "glossa's choice: about the coarse tongue's shortest edges";
    }
}

crate::params::parameters! {
    /// The `jaw` effect (table `[jaw]`).
    pub struct JawParams {
        /// The jaw's rotation centre (about the condyles), mm, in the
        /// recording's frame.
        hinge_mm: [f64; 3] = [-85.0, 0.0, 25.0], unit "mm", range Range::closed(-500.0, 500.0),
            source "the condyle about 8.5 cm behind and 2.5 cm above the upper incisor (adult anatomy)";
        /// The cost of a translation beside the rotation (0: free).
        translation_weight: f64 = 1.0, unit "-", range Range::closed(0.0, 1e6),
            source "glossa's choice: a translation costs as much as the misfit";
        /// The standard deviation of the Gaussian smoothing of the pose, s.
        smoothing_s: f64 = 0.01, unit "s", range Range::closed(0.0, 1.0),
            source "glossa's choice: one sample at 100 Hz";
    }
}

crate::params::parameters! {
    /// The `hyoid` effect (table `[hyoid]`).
    pub struct HyoidParams {
        /// The hyoid seat's largest translation along x and along z, mm.
        max_mm: f64 = 10.0, unit "mm", range Range::closed(0.0, 50.0),
            source "glossa's choice: the hyoid's excursion in speech is a few mm";
        /// The regularisation of its change from a window to the next, per
        /// mm of change, mm^2 of sensor error.
        change_weight_mm2: f64 = 1.0, unit "mm^2", range Range::closed(0.0, 1e6),
            source "glossa's choice";
    }
}

/// A sensor's role.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// On the tongue: tracked.
    Target,
    /// On the mandible: for the `jaw` effect and the residual analysis.
    Jaw,
    /// Elsewhere (lips): for the residual analysis.
    Reference,
}

/// One sensor of the file.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SensorSpec {
    pub name: String,
    pub columns: [String; 3],
    pub role: Role,
    /// Where it sits on the model, m (None: found by registration).
    pub attach_m: Option<[f64; 3]>,
}

/// What the targets are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetKind {
    /// Each sensor's displacement from the first sample.
    Displacement,
    /// Each sensor's registered position.
    Position,
}

/// Which sample of the recording the model's rest mandible stands for
/// (`[jaw] rest`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum JawRest {
    /// The first sample: the mandible's path starts at rest.
    First,
    /// The jaw's most closed sample (its incisor sensor highest): a model
    /// whose rest has the teeth together (the default tongue's) then never
    /// closes its mandible past that, and opens it to the first sample's
    /// pose while the tongue settles before the first sample.
    Closest,
}

/// An effect the model may lack.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Effect {
    /// The mandible moves rigidly as its sensors say.
    Jaw,
    /// The hyoid seat translates (estimated with the activations).
    Hyoid,
    /// The activations follow neural excitations (first-order dynamics).
    ActivationDynamics,
    /// The tissue stiffens where its muscles are active
    /// ([`crate::terms::fibre::active_stiffening`]).
    ActiveStiffening,
    /// The target sensors sit at one common offset from where the
    /// registration attached them ([`super::placement`]).
    Attachment,
}

impl Effect {
    pub const ALL: [Effect; 5] = [
        Effect::Jaw,
        Effect::Hyoid,
        Effect::ActivationDynamics,
        Effect::ActiveStiffening,
        Effect::Attachment,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Effect::Jaw => "jaw",
            Effect::Hyoid => "hyoid",
            Effect::ActivationDynamics => "activation_dynamics",
            Effect::ActiveStiffening => "active_stiffening",
            Effect::Attachment => "attachment",
        }
    }

    fn parse(s: &str) -> Option<Effect> {
        Effect::ALL.into_iter().find(|e| e.name() == s)
    }
}

/// A parsed tracking file.
#[derive(Clone, Debug)]
pub struct Tracking {
    /// The file, for messages and reports.
    pub file: String,
    pub scenario: Scenario,
    pub recording_file: PathBuf,
    pub time_column: String,
    /// mm per unit of the position columns.
    pub mm_per_unit: f64,
    pub recording: RecordingParams,
    pub window_s: Option<(f64, f64)>,
    pub sensors: Vec<SensorSpec>,
    pub incisor_m: Option<[f64; 3]>,
    pub registration: RegistrationParams,
    pub targets: TargetKind,
    pub track: TrackParams,
    /// The free muscles, by name (`GGP`, or `GGP_L` unpaired).
    pub muscles: Vec<String>,
    pub declared: Vec<Effect>,
    pub candidates: Vec<Effect>,
    pub effects: EffectParams,
    pub jaw: JawParams,
    pub jaw_sets: Vec<String>,
    pub jaw_obstacles: Vec<String>,
    pub jaw_rest: JawRest,
    pub hyoid: HyoidParams,
    pub hyoid_set: String,
    /// The file's scenario tables as written (the tracking's own removed,
    /// paths made absolute): the replay scenario starts from them.
    pub scenario_table: toml::Table,
}

/// The most offsets the `attachment` candidate's grid may hold (each
/// sensor's point at each is observed at every sample of every fold).
pub const MAX_ATTACHMENT_OFFSETS: usize = 501;

/// The eleven muscles, the default free set.
pub const MUSCLES: [&str; 11] = [
    "GGA", "GGM", "GGP", "STY", "HG", "VERT", "TRANS", "SL", "IL", "GH", "MH",
];

impl Tracking {
    pub fn from_file(path: &Path) -> Result<Tracking, TrackError> {
        let text = std::fs::read_to_string(path).map_err(|e| TrackError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Tracking::from_str(
            &text,
            &path.display().to_string(),
            path.parent().unwrap_or(Path::new(".")),
        )
    }

    /// Parses tracking text; `file` names it, `base` resolves its paths.
    pub fn from_str(text: &str, file: &str, base: &Path) -> Result<Tracking, TrackError> {
        let name = Path::new(file)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "track".into());
        let (scenario, raw) =
            crate::scenario::parse_with_scenario(text, file, base, &name, FileKind::Tracking)?;
        let reader = Reader { text, file };
        if !raw.activation.is_empty() {
            return Err(bad_activation(&reader));
        }
        let tables = Tables { reader: &reader };
        let rec = tables.recording(&raw, base)?;
        let sensors = sensors(&raw, &reader)?;
        let reg = tables.registration(&raw)?;
        let (track, muscles) = tables.tracking(&raw)?;
        let (effects, declared, candidates) = tables.effects(&raw, &scenario)?;
        let (jaw, jaw_sets, jaw_obstacles, jaw_rest) = tables.jaw(&raw, &scenario)?;
        let (hyoid, hyoid_set) = tables.hyoid(&raw)?;

        let uses = |e: Effect| declared.contains(&e) || candidates.contains(&e);
        tables.check_effect_parts(&scenario, &sensors, &jaw_sets, &hyoid_set, uses)?;
        if jaw_rest == JawRest::Closest && uses(Effect::Jaw) && track.settle_s <= 0.0 {
            return Err(tables.bad(
                "jaw.rest",
                "rest = \"closest\" opens the mandible to the first sample's pose before the first sample: set tracking.settle_s (0.2 s, say) for it".into(),
            ));
        }
        Ok(Tracking {
            file: file.into(),
            scenario,
            recording_file: rec.file,
            time_column: rec.time_column,
            mm_per_unit: rec.mm_per_unit,
            recording: rec.params,
            window_s: rec.window_s,
            sensors,
            incisor_m: reg.incisor_m,
            registration: reg.params,
            targets: reg.targets,
            track,
            muscles,
            declared,
            candidates,
            effects,
            jaw,
            jaw_sets,
            jaw_obstacles,
            jaw_rest,
            hyoid,
            hyoid_set,
            scenario_table: scenario_table(text, base),
        })
    }

    /// The sensors of one role.
    pub fn sensors_of(&self, role: Role) -> impl Iterator<Item = &SensorSpec> {
        self.sensors.iter().filter(move |s| s.role == role)
    }
}

/// The `[recording]` table, read.
struct RecordingSection {
    file: PathBuf,
    time_column: String,
    mm_per_unit: f64,
    params: RecordingParams,
    window_s: Option<(f64, f64)>,
}

/// The `[registration]` table, read.
struct RegistrationSection {
    params: RegistrationParams,
    incisor_m: Option<[f64; 3]>,
    targets: TargetKind,
}

/// The tracking's own tables of a file, read through its reader: each
/// error names the key, at its line.
struct Tables<'a> {
    reader: &'a Reader<'a>,
}

impl Tables<'_> {
    fn bad(&self, key: &str, message: String) -> TrackError {
        self.reader.value_err(key, message).into()
    }

    /// The table `[key]`, if the file has it.
    fn table(&self, v: &Option<toml::Value>, key: &str) -> Result<Option<toml::Table>, TrackError> {
        match v {
            None => Ok(None),
            Some(toml::Value::Table(t)) => Ok(Some(t.clone())),
            Some(other) => Err(self.bad(
                key,
                format!("expected a table [{key}], found {}", other.type_str()),
            )),
        }
    }

    /// The string `section.key`, if given.
    fn string(
        &self,
        t: &toml::Table,
        section: &str,
        key: &str,
    ) -> Result<Option<String>, TrackError> {
        match t.get(key) {
            None => Ok(None),
            Some(toml::Value::String(s)) => Ok(Some(s.clone())),
            Some(other) => Err(self.bad(
                &format!("{section}.{key}"),
                format!("expected a string, found {}", other.type_str()),
            )),
        }
    }

    /// The list of strings `section.key`, if given.
    fn strings(
        &self,
        t: &toml::Table,
        section: &str,
        key: &str,
    ) -> Result<Option<Vec<String>>, TrackError> {
        match t.get(key) {
            None => Ok(None),
            Some(toml::Value::Array(a)) => a
                .iter()
                .map(|v| match v {
                    toml::Value::String(s) => Ok(s.clone()),
                    other => Err(self.bad(
                        &format!("{section}.{key}"),
                        format!("expected strings, found {}", other.type_str()),
                    )),
                })
                .collect::<Result<Vec<_>, _>>()
                .map(Some),
            Some(other) => Err(self.bad(
                &format!("{section}.{key}"),
                format!("expected a list of strings, found {}", other.type_str()),
            )),
        }
    }

    /// `[recording]`: the recording's file (relative to `base`), its time
    /// column, its length unit, the time window to track and its numbers.
    fn recording(&self, raw: &ScenarioFile, base: &Path) -> Result<RecordingSection, TrackError> {
        let rec = self.table(&raw.recording, "recording")?.ok_or_else(|| {
            self.bad(
                "recording",
                "a tracking file needs a [recording] table".into(),
            )
        })?;
        let file = base.join(
            self.string(&rec, "recording", "file")?
                .ok_or_else(|| self.bad("recording", "[recording] needs file = \"...\"".into()))?,
        );
        let time_column = self
            .string(&rec, "recording", "time_column")?
            .unwrap_or_else(|| "t_s".into());
        let mm_per_unit = match self.string(&rec, "recording", "unit")?.as_deref() {
            None | Some("mm") => 1.0,
            Some("cm") => 10.0,
            Some("m") => 1000.0,
            Some(other) => {
                return Err(self.bad(
                    "recording.unit",
                    format!("'{other}': expected \"mm\", \"cm\" or \"m\""),
                ))
            }
        };
        let window_s = self.window_s(&rec)?;
        let mut params = RecordingParams::default();
        self.reader.apply(
            "recording",
            Some(&rec),
            &mut [&mut params],
            &["file", "time_column", "unit", "window_s"],
        )?;
        Ok(RecordingSection {
            file,
            time_column,
            mm_per_unit,
            params,
            window_s,
        })
    }

    /// `recording.window_s`: [start, end] in seconds, start < end.
    fn window_s(&self, rec: &toml::Table) -> Result<Option<(f64, f64)>, TrackError> {
        Ok(match rec.get("window_s") {
            None => None,
            Some(toml::Value::Array(a)) if a.len() == 2 => {
                let n = |v: &toml::Value| match v {
                    toml::Value::Float(x) => Some(*x),
                    toml::Value::Integer(i) => Some(*i as f64),
                    _ => None,
                };
                match (n(&a[0]), n(&a[1])) {
                    (Some(lo), Some(hi)) if lo.is_finite() && hi.is_finite() && lo < hi => {
                        Some((lo, hi))
                    }
                    _ => {
                        return Err(self.bad(
                            "recording.window_s",
                            "expected [start, end] in seconds, start < end".into(),
                        ))
                    }
                }
            }
            Some(_) => {
                return Err(self.bad(
                    "recording.window_s",
                    "expected [start, end] in seconds".into(),
                ))
            }
        })
    }

    /// `[registration]`: its numbers, the model's incisor (m) if given,
    /// and whether the targets are displacements or positions.
    fn registration(&self, raw: &ScenarioFile) -> Result<RegistrationSection, TrackError> {
        let reg = self
            .table(&raw.registration, "registration")?
            .unwrap_or_default();
        let mut params = RegistrationParams::default();
        self.reader.apply(
            "registration",
            Some(&reg),
            &mut [&mut params],
            &["incisor_m", "targets"],
        )?;
        let incisor_m = match reg.get("incisor_m") {
            None => None,
            Some(v) => Some(vector3(v).ok_or_else(|| {
                self.bad(
                    "registration.incisor_m",
                    "expected three finite numbers, m".into(),
                )
            })?),
        };
        let targets = match self.string(&reg, "registration", "targets")?.as_deref() {
            None | Some("displacement") => TargetKind::Displacement,
            Some("position") => TargetKind::Position,
            Some(other) => {
                return Err(self.bad(
                    "registration.targets",
                    format!("'{other}': expected \"displacement\" or \"position\""),
                ))
            }
        };
        Ok(RegistrationSection {
            params,
            incisor_m,
            targets,
        })
    }

    /// `[tracking]`: its numbers and the free muscles (every muscle by
    /// default), each a known muscle.
    fn tracking(&self, raw: &ScenarioFile) -> Result<(TrackParams, Vec<String>), TrackError> {
        let tr = self.table(&raw.tracking, "tracking")?.unwrap_or_default();
        let mut track = TrackParams::default();
        self.reader
            .apply("tracking", Some(&tr), &mut [&mut track], &["muscles"])?;
        let muscles = self
            .strings(&tr, "tracking", "muscles")?
            .unwrap_or_else(|| MUSCLES.iter().map(|m| m.to_string()).collect());
        for m in &muscles {
            if crate::muscle_names::MuscleName::parse(m).is_none() {
                return Err(self.bad(
                    "tracking.muscles",
                    format!("unknown muscle '{m}' (expected GGA GGM GGP STY HG VERT TRANS SL IL GH MH, optionally _L or _R)"),
                ));
            }
        }
        if muscles.is_empty() {
            return Err(self.bad("tracking.muscles", "no free muscle".into()));
        }
        Ok((track, muscles))
    }

    /// `[effects]`: its numbers, the declared effects (with
    /// `activation_dynamics` where the scenario has the table) and the
    /// candidates not declared.
    fn effects(
        &self,
        raw: &ScenarioFile,
        scenario: &Scenario,
    ) -> Result<(EffectParams, Vec<Effect>, Vec<Effect>), TrackError> {
        let ef = self.table(&raw.effects, "effects")?.unwrap_or_default();
        let mut effects = EffectParams::default();
        self.reader.apply(
            "effects",
            Some(&ef),
            &mut [&mut effects],
            &["declared", "candidates"],
        )?;
        let offsets =
            2.0 * (effects.attachment_reach_mm / effects.attachment_step_mm).floor() + 1.0;
        if offsets > MAX_ATTACHMENT_OFFSETS as f64 {
            return Err(self.bad(
                "effects.attachment_step_mm",
                format!(
                    "{offsets} offsets for attachment_reach_mm = {}: at most {MAX_ATTACHMENT_OFFSETS} (a larger step or a smaller reach)",
                    effects.attachment_reach_mm
                ),
            ));
        }
        let list = |key: &str, default: Vec<Effect>| -> Result<Vec<Effect>, TrackError> {
            match self.strings(&ef, "effects", key)? {
                None => Ok(default),
                Some(names) => names
                    .iter()
                    .map(|n| {
                        Effect::parse(n).ok_or_else(|| {
                            self.bad(
                                &format!("effects.{key}"),
                                format!(
                                    "unknown effect '{n}' (known: {})",
                                    Effect::ALL.map(|e| e.name()).join(", ")
                                ),
                            )
                        })
                    })
                    .collect(),
            }
        };
        let mut declared = list("declared", vec![])?;
        if declared.contains(&Effect::Attachment) {
            return Err(self.bad(
                "effects.declared",
                "attachment is fitted on a tracking without it, so it can only be a candidate; to place the sensors yourself, give each [[sensor]] its attach_m (the report of a tracking that kept it lists them)".into(),
            ));
        }
        // A scenario with [activation_dynamics] declares the effect.
        if scenario.activation_dynamics.is_some() && !declared.contains(&Effect::ActivationDynamics)
        {
            declared.push(Effect::ActivationDynamics);
        }
        // So does one whose active muscle stiffens the tissue.
        if scenario.config.fibre.stiffens() && !declared.contains(&Effect::ActiveStiffening) {
            declared.push(Effect::ActiveStiffening);
        }
        let candidates: Vec<Effect> = list("candidates", Effect::ALL.to_vec())?
            .into_iter()
            .filter(|c| !declared.contains(c))
            .collect();
        Ok((effects, declared, candidates))
    }

    /// `[jaw]`: its numbers, the node sets it moves (those of the mesh's
    /// mandible, mylohyoid line and sublingual sets by default), the
    /// obstacles it carries (the mandible by default) and the sample its
    /// rest stands for.
    #[allow(clippy::type_complexity)]
    fn jaw(
        &self,
        raw: &ScenarioFile,
        scenario: &Scenario,
    ) -> Result<(JawParams, Vec<String>, Vec<String>, JawRest), TrackError> {
        let jw = self.table(&raw.jaw, "jaw")?.unwrap_or_default();
        let mut jaw = JawParams::default();
        self.reader.apply(
            "jaw",
            Some(&jw),
            &mut [&mut jaw],
            &["sets", "obstacles", "rest"],
        )?;
        let rest = match self.string(&jw, "jaw", "rest")?.as_deref() {
            None | Some("first") => JawRest::First,
            Some("closest") => JawRest::Closest,
            Some(other) => {
                return Err(self.bad(
                    "jaw.rest",
                    format!("'{other}': expected \"first\" or \"closest\""),
                ))
            }
        };
        let jaw_sets = self.strings(&jw, "jaw", "sets")?.unwrap_or_else(|| {
            ["mandible", "mylohyoid_line", "sublingual"]
                .iter()
                .filter(|s| scenario.mesh.node_sets.contains_key(**s))
                .map(|s| s.to_string())
                .collect()
        });
        let jaw_obstacles = self.strings(&jw, "jaw", "obstacles")?.unwrap_or_else(|| {
            scenario
                .config
                .obstacles
                .iter()
                .filter(|o| o.name == "mandible")
                .map(|o| o.name.clone())
                .collect()
        });
        Ok((jaw, jaw_sets, jaw_obstacles, rest))
    }

    /// `[hyoid]`: its numbers and the node set of its seat (`hyoid` by
    /// default).
    fn hyoid(&self, raw: &ScenarioFile) -> Result<(HyoidParams, String), TrackError> {
        let hy = self.table(&raw.hyoid, "hyoid")?.unwrap_or_default();
        let mut hyoid = HyoidParams::default();
        self.reader
            .apply("hyoid", Some(&hy), &mut [&mut hyoid], &["set"])?;
        let hyoid_set = self
            .string(&hy, "hyoid", "set")?
            .unwrap_or_else(|| "hyoid".into());
        Ok((hyoid, hyoid_set))
    }

    /// The effects the tracking `uses` (declared or candidate) find their
    /// parts: the jaw a jaw sensor and its node sets in the mesh, the hyoid
    /// its node set.
    fn check_effect_parts(
        &self,
        scenario: &Scenario,
        sensors: &[SensorSpec],
        jaw_sets: &[String],
        hyoid_set: &str,
        uses: impl Fn(Effect) -> bool,
    ) -> Result<(), TrackError> {
        if uses(Effect::Jaw) && !sensors.iter().any(|s| s.role == Role::Jaw) {
            return Err(self.bad(
                "effects",
                "the jaw effect needs a [[sensor]] with role = \"jaw\"".into(),
            ));
        }
        for set in jaw_sets.iter().filter(|_| uses(Effect::Jaw)) {
            if !scenario.mesh.node_sets.contains_key(set) {
                return Err(self.bad(
                    "jaw.sets",
                    format!(
                        "node set '{set}' is not in the mesh {}",
                        scenario.mesh.source
                    ),
                ));
            }
        }
        if uses(Effect::Hyoid) && !scenario.mesh.node_sets.contains_key(hyoid_set) {
            return Err(self.bad(
                "hyoid.set",
                format!(
                    "node set '{hyoid_set}' is not in the mesh {}",
                    scenario.mesh.source
                ),
            ));
        }
        Ok(())
    }
}

/// The scenario tables of `text` (already parsed once), the tracking's
/// own removed, relative paths resolved against `base`.
fn scenario_table(text: &str, base: &Path) -> toml::Table {
    let mut t: toml::Table = text.parse().unwrap_or_default();
    for key in [
        "recording",
        "sensor",
        "registration",
        "tracking",
        "effects",
        "jaw",
        "hyoid",
    ] {
        t.remove(key);
    }
    let absolute = |v: &mut toml::Value| {
        if let toml::Value::String(p) = v {
            let path = Path::new(p.as_str());
            if path.is_relative() {
                let joined = base.join(path);
                *p = std::path::absolute(&joined)
                    .unwrap_or(joined)
                    .display()
                    .to_string();
            }
        }
    };
    if let Some(toml::Value::Table(mesh)) = t.get_mut("mesh") {
        if let Some(v) = mesh.get_mut("path") {
            absolute(v);
        }
        if let Some(toml::Value::Array(list)) = mesh.get_mut("obstacles") {
            list.iter_mut().for_each(absolute);
        }
    }
    if let Some(toml::Value::Table(b)) = t.get_mut("boundary") {
        if let Some(toml::Value::Array(list)) = b.get_mut("prescribed") {
            for e in list.iter_mut() {
                if let Some(v) = e.as_table_mut().and_then(|e| e.get_mut("trajectory_csv")) {
                    absolute(v);
                }
            }
        }
    }
    t
}

fn bad_activation(reader: &Reader) -> TrackError {
    reader
        .value_err(
            "activation",
            "a tracking file finds the activations itself: remove its [[activation]] entries"
                .into(),
        )
        .into()
}

fn vector3(v: &toml::Value) -> Option<[f64; 3]> {
    let a = v.as_array()?;
    if a.len() != 3 {
        return None;
    }
    let mut out = [0.0; 3];
    for (o, x) in out.iter_mut().zip(a) {
        *o = match x {
            toml::Value::Float(f) => *f,
            toml::Value::Integer(i) => *i as f64,
            _ => return None,
        };
        if !o.is_finite() {
            return None;
        }
    }
    Some(out)
}

/// The `[[sensor]]` entries.
fn sensors(raw: &ScenarioFile, reader: &Reader) -> Result<Vec<SensorSpec>, TrackError> {
    let entries = match &raw.sensor {
        Some(toml::Value::Array(a)) => a.clone(),
        Some(_) => {
            return Err(reader
                .value_err("sensor", "expected [[sensor]] entries".into())
                .into())
        }
        None => {
            return Err(reader
                .value_err("sensor", "a tracking file needs [[sensor]] entries".into())
                .into())
        }
    };
    let mut out: Vec<SensorSpec> = Vec::new();
    for (i, e) in entries.iter().enumerate() {
        let key = |k: &str| format!("sensor.{i}.{k}");
        let at = |k: &str, m: String| -> TrackError {
            let e: crate::Error = crate::scenario::ScenarioError::Value {
                file: reader.file.into(),
                line: crate::scenario::file::entry_line(reader.text, "sensor", i),
                key: format!("sensor[{}].{k}", i + 1),
                message: m,
            }
            .into();
            let _ = key(k);
            e.into()
        };
        let t = e
            .as_table()
            .ok_or_else(|| at("", "expected a table".into()))?;
        for k in t.keys() {
            if !["name", "columns", "role", "attach_m"].contains(&k.as_str()) {
                return Err(at(
                    k,
                    format!("unknown key '{k}' (known: name, columns, role, attach_m)"),
                ));
            }
        }
        let name = t
            .get("name")
            .and_then(|v| v.as_str())
            .ok_or_else(|| at("name", "a sensor needs name = \"...\"".into()))?
            .to_string();
        if out.iter().any(|s| s.name == name) {
            return Err(at("name", format!("sensor '{name}' is named twice")));
        }
        let columns: [String; 3] =
            match t.get("columns").and_then(|v| v.as_array()) {
                Some(a) if a.len() == 3 && a.iter().all(|c| c.is_str()) => {
                    [0, 1, 2].map(|k| a[k].as_str().unwrap().to_string())
                }
                Some(_) => return Err(at(
                    "columns",
                    "expected the three position columns, e.g. [\"TT_c1\", \"TT_c2\", \"TT_c3\"]"
                        .into(),
                )),
                None => [1, 2, 3].map(|c| format!("{name}_c{c}")),
            };
        let role = match t.get("role").and_then(|v| v.as_str()) {
            Some("target") | None => Role::Target,
            Some("jaw") => Role::Jaw,
            Some("reference") => Role::Reference,
            Some(other) => {
                return Err(at(
                    "role",
                    format!("'{other}': expected target, jaw or reference"),
                ))
            }
        };
        let attach_m = match t.get("attach_m") {
            None => None,
            Some(v) => Some(
                vector3(v)
                    .ok_or_else(|| at("attach_m", "expected three finite numbers, m".into()))?,
            ),
        };
        out.push(SensorSpec {
            name,
            columns,
            role,
            attach_m,
        });
    }
    if !out.iter().any(|s| s.role == Role::Target) {
        return Err(reader
            .value_err(
                "sensor",
                "no sensor has role = \"target\": nothing to track".into(),
            )
            .into());
    }
    Ok(out)
}

/// Every parameter set of a tracking file's own tables, for the
/// registry's documentation.
pub fn parameter_sets() -> Vec<(&'static str, Vec<Box<dyn ParamSet>>)> {
    vec![
        ("recording", vec![Box::new(RecordingParams::default())]),
        (
            "registration",
            vec![Box::new(RegistrationParams::default())],
        ),
        ("tracking", vec![Box::new(TrackParams::default())]),
        ("effects", vec![Box::new(EffectParams::default())]),
        ("jaw", vec![Box::new(JawParams::default())]),
        ("hyoid", vec![Box::new(HyoidParams::default())]),
    ]
}
