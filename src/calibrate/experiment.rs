//! Experiment files (TOML) and their datasets (CSV), parsed strictly: every
//! error names the file, the line and column where it can, and the key.
//!
//! ```toml
//! [[dataset]]
//! kind = "uniaxial"             # uniaxial | equibiaxial | pure_shear | shear | compression | indentation
//! file = "rate_F_01.csv"        # relative to the experiment file
//! noise = 5.0                   # optional: standard deviation of the measurement, in its unit
//! fibre = "along"               # optional: the tissue's fibres along the stretch, "across" it,
//!                               # or [x, y, z] along an axis of the kind's frame (Kind::fibre_axes)
//!
//! [model]
//! material = "yeoh"
//! fit = ["c10", "c20"]
//! [model.start]                 # start values; names not in `fit` are held fixed
//! c10 = 500.0
//! c20 = 100.0
//! [model.bounds]                # optional
//! c10 = [1.0, 1e5]
//!
//! [[validation]]                # optional: predicted with the final parameters, never fitted
//! kind = "uniaxial"             # the keys of [[dataset]]; a name no fitted dataset has
//! file = "rate_XF_01.csv"
//!
//! [candidates]                  # optional; default: every candidate
//! try = ["viscoelastic", "yeoh_c30", "mooney_c01", "compressible", "friction", "anisotropic",
//!        "nonlinear_viscoelastic", "ogden"]
//! ```
//!
//! Columns by kind: `uniaxial`, `equibiaxial`, `pure_shear`:
//! `time_s,stretch,nominal_stress_pa` or `time_s,stretch,cauchy_stress_pa`,
//! the stress along the stretch (equibiaxial: the same stretch in two
//! directions, the stress in either; pure shear, or planar tension: the
//! width held at its length); `shear`: `time_s,shear,nominal_shear_stress_pa`;
//! `compression`: `time_s,displacement_m,force_n` with `specimen_m = [width, depth, height]`
//! and `plates = "frictionless" | "bonded"`; `indentation`: `time_s,depth_m,force_n`
//! with `block_m = [length, width, height]` and `indenter_radius_m` (a flat punch).
//! Displacements and depths are positive toward the specimen, forces positive in
//! compression.

use super::CalibrateError;
use crate::csv_table::{increasing_time, Row, ShapeFault, Table};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// The kinds of experiment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// Uniaxial stress: F = diag(l, x, x).
    Uniaxial,
    /// Equibiaxial stress: F = diag(l, l, x).
    Equibiaxial,
    /// Pure shear, or planar tension: F = diag(l, 1, x).
    PureShear,
    /// Simple shear: F = I + gamma e_x (x) e_y.
    Shear,
    Compression,
    Indentation,
}

impl Kind {
    /// Every kind, in the order the documentation lists them.
    pub const ALL: [Kind; 6] = [
        Kind::Uniaxial,
        Kind::Equibiaxial,
        Kind::PureShear,
        Kind::Shear,
        Kind::Compression,
        Kind::Indentation,
    ];

    /// The fibre directions "along" and "across" in the kind's frame: the
    /// stretch axis x and the lateral y (uniaxial, pure shear, where y is
    /// the held width), x and the thickness z (equibiaxial), the shear
    /// direction x and the sheared planes' normal y (shear), the loading
    /// axis z and x (compression, indentation).
    pub fn fibre_axes(&self) -> ([f64; 3], [f64; 3]) {
        const X: [f64; 3] = [1.0, 0.0, 0.0];
        const Y: [f64; 3] = [0.0, 1.0, 0.0];
        const Z: [f64; 3] = [0.0, 0.0, 1.0];
        match self {
            Kind::Uniaxial | Kind::PureShear | Kind::Shear => (X, Y),
            Kind::Equibiaxial => (X, Z),
            Kind::Compression | Kind::Indentation => (Z, X),
        }
    }

    /// The kind's frame, in words (for messages).
    pub fn frame(&self) -> &'static str {
        match self {
            Kind::Uniaxial | Kind::Equibiaxial | Kind::PureShear => "x is the stretch axis",
            Kind::Shear => "x is the shear direction, y the normal of the sheared planes",
            Kind::Compression | Kind::Indentation => "z is the loading axis",
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Kind::Uniaxial => "uniaxial",
            Kind::Equibiaxial => "equibiaxial",
            Kind::PureShear => "pure_shear",
            Kind::Shear => "shear",
            Kind::Compression => "compression",
            Kind::Indentation => "indentation",
        }
    }

    /// The kind's name with its article: "a uniaxial", "an equibiaxial".
    pub fn with_article(&self) -> String {
        let article = if self.name().starts_with(['a', 'e', 'i', 'o', 'u']) {
            "an"
        } else {
            "a"
        };
        format!("{article} {}", self.name())
    }

    /// Whether the homogeneous closed form stands in for the solver.
    pub fn homogeneous(&self) -> bool {
        !matches!(self, Kind::Compression | Kind::Indentation)
    }

    /// Whether the drive is a stretch (the stretch tests: uniaxial,
    /// equibiaxial, pure shear).
    pub fn stretched(&self) -> bool {
        matches!(self, Kind::Uniaxial | Kind::Equibiaxial | Kind::PureShear)
    }

    /// The drive's value in the undeformed state: stretch 1, shear,
    /// displacement and depth 0.
    pub fn rest(&self) -> f64 {
        if self.stretched() {
            1.0
        } else {
            0.0
        }
    }
}

/// What the measured column is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Measured {
    NominalStressPa,
    CauchyStressPa,
    NominalShearStressPa,
    ForceN,
}

impl Measured {
    pub fn column(&self) -> &'static str {
        match self {
            Measured::NominalStressPa => "nominal_stress_pa",
            Measured::CauchyStressPa => "cauchy_stress_pa",
            Measured::NominalShearStressPa => "nominal_shear_stress_pa",
            Measured::ForceN => "force_n",
        }
    }
    pub fn unit(&self) -> &'static str {
        match self {
            Measured::ForceN => "N",
            _ => "Pa",
        }
    }
}

/// Plate condition of a compression test.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Plates {
    Frictionless,
    Bonded,
}

/// The specimen geometry of the solver kinds.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum Specimen {
    /// A block between plates: width (x), depth (y), height (z), m.
    Block { size_m: [f64; 3], plates: Plates },
    /// A block on a rigid bonded base under a frictionless flat punch of
    /// radius `radius_m` at the centre of its top face.
    Indented { size_m: [f64; 3], radius_m: f64 },
    /// Homogeneous (uniaxial, equibiaxial, pure shear, simple shear).
    Homogeneous,
}

/// One dataset: a time history of a driving quantity and a measured one.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Dataset {
    pub name: String,
    pub kind: Kind,
    pub file: PathBuf,
    pub measured: Measured,
    pub time_s: Vec<f64>,
    /// Stretch (uniaxial, equibiaxial, pure shear), shear (shear),
    /// displacement or depth, m (solver kinds).
    pub drive: Vec<f64>,
    pub data: Vec<f64>,
    /// Declared noise (standard deviation) in the measured unit.
    pub noise: Option<f64>,
    pub specimen: Specimen,
    /// Elements of the specimen mesh per axis (solver kinds).
    pub mesh: [usize; 3],
    /// The tissue's fibre direction, a unit vector along an axis of the
    /// kind's frame ([`Kind::fibre_axes`]); None when not declared.
    pub fibre: Option<[f64; 3]>,
}

impl Dataset {
    /// Name of the driving column.
    pub fn drive_name(&self) -> &'static str {
        match self.kind {
            Kind::Uniaxial | Kind::Equibiaxial | Kind::PureShear => "stretch",
            Kind::Shear => "shear",
            Kind::Compression => "displacement_m",
            Kind::Indentation => "depth_m",
        }
    }
}

/// A dataset's `fibre`: "along" or "across" (the axes of
/// [`Kind::fibre_axes`]) or a vector [x, y, z] in the kind's frame, which
/// must lie along one of its axes (the homogeneous deformations and the
/// quarter meshes of the solver kinds keep their symmetry only then).
fn fibre_axis(kind: Kind, value: &toml::Value) -> Result<[f64; 3], String> {
    let (along, across) = kind.fibre_axes();
    let expected = "expected \"along\", \"across\" or a vector [x, y, z]";
    let v = match value {
        toml::Value::String(s) if s == "along" => return Ok(along),
        toml::Value::String(s) if s == "across" => return Ok(across),
        toml::Value::String(s) => return Err(format!("\"{s}\": {expected}")),
        toml::Value::Array(a) => a
            .iter()
            .map(|x| match x {
                toml::Value::Float(f) => Some(*f),
                toml::Value::Integer(i) => Some(*i as f64),
                _ => None,
            })
            .collect::<Option<Vec<f64>>>()
            .filter(|v| v.len() == 3)
            .ok_or_else(|| format!("{value}: {expected} of three numbers"))?,
        other => return Err(format!("found {}: {expected}", other.type_str())),
    };
    let len = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    if !(len > 0.0) || !len.is_finite() {
        return Err(format!(
            "{value}: a direction needs a finite, non-zero length"
        ));
    }
    let unit = [v[0] / len, v[1] / len, v[2] / len];
    if unit.iter().filter(|c| c.abs() > 1e-9).count() != 1 {
        return Err(format!(
            "{value} is not along an axis of the {} test ({}): a fibre off its axes would shear the homogeneous deformation or break the quarter mesh's symmetry",
            kind.name(),
            kind.frame()
        ));
    }
    Ok(unit.map(|c| if c.abs() > 1e-9 { c.signum() } else { 0.0 }))
}

/// The parameters a calibration may fit or hold: the tissue's
/// (`[material]`, `[material.prony]`) and the plates' and punches'
/// friction (`contact.friction_coefficient`), by the short names of the
/// registry ([`crate::params`]; `c10`, `g1`, ...) or their dotted keys.
pub fn parameter_names() -> Vec<String> {
    crate::model::ModelConfig::default()
        .param_names()
        .into_iter()
        .filter(|n| !n.contains('.'))
        .filter(|n| calibrated(n))
        .collect()
}

/// Whether `name` is a parameter a calibration may fit or hold.
fn calibrated(name: &str) -> bool {
    match crate::model::ModelConfig::default().param_key(name) {
        Some(key) => key.starts_with("material.") || key == "contact.friction_coefficient",
        None => false,
    }
}

/// The unit of a parameter, or None for a name the calibration does not know.
pub fn parameter_unit(name: &str) -> Option<&'static str> {
    if !calibrated(name) {
        return None;
    }
    crate::model::ModelConfig::default()
        .param(name)
        .map(|(spec, _)| spec.unit)
}

/// The valid range of a parameter (the registry's), the default bounds of a fit.
pub fn parameter_range(name: &str) -> (f64, f64) {
    crate::model::ModelConfig::default()
        .param(name)
        .map(|(spec, _)| (spec.range.min, spec.range.max))
        .unwrap_or((f64::NEG_INFINITY, f64::INFINITY))
}

/// The candidate effects.
pub const CANDIDATES: &[&str] = &[
    "viscoelastic",
    "yeoh_c30",
    "mooney_c01",
    "compressible",
    "friction",
    "anisotropic",
    "nonlinear_viscoelastic",
    "ogden",
];

/// The declared model.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ModelDecl {
    pub material: String,
    /// The free parameters, in declaration order.
    pub fit: Vec<String>,
    /// Start values of free parameters and values of fixed ones.
    pub start: BTreeMap<String, f64>,
    pub bounds: BTreeMap<String, (f64, f64)>,
}

/// A parsed experiment.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Experiment {
    pub name: String,
    pub path: PathBuf,
    pub datasets: Vec<Dataset>,
    /// Datasets predicted with the fitted parameters and never fitted
    /// (`[[validation]]`).
    pub validation: Vec<Dataset>,
    pub model: ModelDecl,
    pub candidates: Vec<String>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawExperiment {
    name: Option<String>,
    #[serde(default)]
    dataset: Vec<RawDataset>,
    #[serde(default)]
    validation: Vec<RawDataset>,
    model: RawModel,
    candidates: Option<RawCandidates>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDataset {
    name: Option<Spanned<String>>,
    kind: Spanned<String>,
    file: Spanned<String>,
    noise: Option<Spanned<f64>>,
    specimen_m: Option<Spanned<[f64; 3]>>,
    plates: Option<Spanned<String>>,
    block_m: Option<Spanned<[f64; 3]>>,
    indenter_radius_m: Option<Spanned<f64>>,
    mesh: Option<Spanned<[usize; 3]>>,
    fibre: Option<Spanned<toml::Value>>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawModel {
    material: Spanned<String>,
    fit: Vec<Spanned<String>>,
    #[serde(default)]
    start: BTreeMap<Spanned<String>, Spanned<f64>>,
    #[serde(default)]
    bounds: BTreeMap<Spanned<String>, Spanned<[f64; 2]>>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCandidates {
    #[serde(rename = "try")]
    try_: Vec<Spanned<String>>,
}

/// 1-based line and column of byte `offset` in `text`.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map(|i| offset - i).unwrap_or(offset + 1);
    (line, col)
}

impl Experiment {
    /// Reads and checks an experiment file and every dataset it names.
    pub fn load(path: &Path) -> Result<Experiment, CalibrateError> {
        let text = std::fs::read_to_string(path).map_err(|e| CalibrateError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Experiment::parse(&text, path)
    }

    /// Parses experiment text; `path` names it in errors and anchors the
    /// dataset files.
    pub fn parse(text: &str, path: &Path) -> Result<Experiment, CalibrateError> {
        let src = Source {
            text,
            file: path.display().to_string(),
        };
        let raw: RawExperiment = toml::from_str(text).map_err(|e| {
            let (line, column) = e.span().map(|s| line_col(text, s.start)).unwrap_or((0, 0));
            CalibrateError::Experiment {
                file: src.file.clone(),
                line,
                column,
                key: String::new(),
                message: e.message().to_string(),
            }
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        if raw.dataset.is_empty() {
            return Err(src.at(0..0, "dataset", "the experiment has no [[dataset]]".into()));
        }
        let mut datasets = Vec::new();
        for d in &raw.dataset {
            datasets.push(src.dataset(d, base, "dataset")?);
        }
        let mut validation: Vec<Dataset> = Vec::new();
        for d in &raw.validation {
            let v = src.dataset(d, base, "validation")?;
            let span = d.name.as_ref().map(|n| n.span()).unwrap_or(d.file.span());
            if datasets.iter().any(|f| f.name == v.name) {
                return Err(src.at(
                    span,
                    "validation.name",
                    format!(
                        "'{}' is the name of a fitted [[dataset]]: a validation dataset is never fitted, so it needs a name of its own",
                        v.name
                    ),
                ));
            }
            if validation.iter().any(|f| f.name == v.name) {
                return Err(src.at(
                    span,
                    "validation.name",
                    format!("'{}' names two [[validation]] datasets", v.name),
                ));
            }
            validation.push(v);
        }
        let model = src.model(&raw.model)?;
        let candidates = src.candidates(raw.candidates.as_ref())?;
        Ok(Experiment {
            name: raw.name.clone().unwrap_or_else(|| {
                path.file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default()
            }),
            path: path.to_path_buf(),
            datasets,
            validation,
            model,
            candidates,
        })
    }
}

/// An experiment file's text and name, to place its errors.
struct Source<'a> {
    text: &'a str,
    file: String,
}

impl Source<'_> {
    /// The error at `span` of the text, under `key`.
    fn at(&self, span: std::ops::Range<usize>, key: &str, message: String) -> CalibrateError {
        let (line, column) = line_col(self.text, span.start);
        CalibrateError::Experiment {
            file: self.file.clone(),
            line,
            column,
            key: key.to_string(),
            message,
        }
    }

    /// One `[[dataset]]` (or `[[validation]]`: `section`), checked, with
    /// its CSV (relative to `base`) read.
    fn dataset(
        &self,
        d: &RawDataset,
        base: &Path,
        section: &str,
    ) -> Result<Dataset, CalibrateError> {
        let kind = self.dataset_kind(d, section)?;
        let specimen = self.specimen(d, kind)?;
        let mesh = match &d.mesh {
            Some(m) if m.get_ref().iter().all(|&n| (1..=24).contains(&n)) => *m.get_ref(),
            Some(m) => {
                return Err(self.at(
                    m.span(),
                    "mesh",
                    "elements per axis must be in 1..=24".into(),
                ))
            }
            None => match kind {
                Kind::Indentation => [6, 6, 3],
                _ => [3, 3, 3],
            },
        };
        let noise = match &d.noise {
            Some(n) if *n.get_ref() > 0.0 && n.get_ref().is_finite() => Some(*n.get_ref()),
            Some(n) => return Err(self.at(n.span(), "noise", "must be finite and > 0".into())),
            None => None,
        };
        let csv_path = base.join(d.file.get_ref());
        let csv = std::fs::read_to_string(&csv_path).map_err(|e| {
            self.at(
                d.file.span(),
                &format!("{section}.file"),
                format!("cannot read {}: {e}", csv_path.display()),
            )
        })?;
        let fibre = match &d.fibre {
            None => None,
            Some(v) => Some(
                fibre_axis(kind, v.get_ref())
                    .map_err(|m| self.at(v.span(), &format!("{section}.fibre"), m))?,
            ),
        };
        let (measured, time_s, drive, data) = parse_csv(&csv, &csv_path, kind)?;
        let name = d
            .name
            .as_ref()
            .map(|n| n.get_ref().clone())
            .unwrap_or_else(|| {
                csv_path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default()
            });
        Ok(Dataset {
            name,
            kind,
            file: csv_path,
            measured,
            time_s,
            drive,
            data,
            noise,
            specimen,
            mesh,
            fibre,
        })
    }

    /// A dataset's `kind`.
    fn dataset_kind(&self, d: &RawDataset, section: &str) -> Result<Kind, CalibrateError> {
        let name = d.kind.get_ref().as_str();
        Kind::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| {
                self.at(
                    d.kind.span(),
                    &format!("{section}.kind"),
                    format!(
                        "unknown kind '{name}' (known: {})",
                        Kind::ALL.map(|k| k.name()).join(", ")
                    ),
                )
            })
    }

    /// A dataset's specimen: none for the homogeneous kinds (which refuse
    /// the solver kinds' keys), the block and its plates for compression,
    /// the block and the punch's radius for indentation.
    fn specimen(&self, d: &RawDataset, kind: Kind) -> Result<Specimen, CalibrateError> {
        let positive3 =
            |v: &Option<Spanned<[f64; 3]>>, key: &str| -> Result<[f64; 3], CalibrateError> {
                match v {
                    None => Err(self.at(
                        d.kind.span(),
                        key,
                        format!("{} dataset needs {key}", kind.with_article()),
                    )),
                    Some(s) if s.get_ref().iter().all(|x| x.is_finite() && *x > 0.0) => {
                        Ok(*s.get_ref())
                    }
                    Some(s) => {
                        Err(self.at(s.span(), key, "every size must be finite and > 0 m".into()))
                    }
                }
            };
        Ok(match kind {
            Kind::Uniaxial | Kind::Equibiaxial | Kind::PureShear | Kind::Shear => {
                for (v, key) in [
                    (d.specimen_m.as_ref().map(|s| s.span()), "specimen_m"),
                    (d.block_m.as_ref().map(|s| s.span()), "block_m"),
                    (d.plates.as_ref().map(|s| s.span()), "plates"),
                    (
                        d.indenter_radius_m.as_ref().map(|s| s.span()),
                        "indenter_radius_m",
                    ),
                ] {
                    if let Some(span) = v {
                        return Err(self.at(
                            span,
                            key,
                            format!(
                                "{key} has no meaning for a homogeneous {} dataset",
                                kind.name()
                            ),
                        ));
                    }
                }
                Specimen::Homogeneous
            }
            Kind::Compression => {
                let size_m = positive3(&d.specimen_m, "specimen_m")?;
                let plates = match d.plates.as_ref().map(|s| (s.get_ref().as_str(), s.span())) {
                    None | Some(("frictionless", _)) => Plates::Frictionless,
                    Some(("bonded", _)) => Plates::Bonded,
                    Some((other, span)) => {
                        return Err(self.at(
                            span,
                            "plates",
                            format!("unknown plates '{other}' (frictionless or bonded)"),
                        ))
                    }
                };
                Specimen::Block { size_m, plates }
            }
            Kind::Indentation => {
                let size_m = positive3(&d.block_m, "block_m")?;
                let radius_m = match &d.indenter_radius_m {
                    Some(r) if *r.get_ref() > 0.0 && r.get_ref().is_finite() => *r.get_ref(),
                    Some(r) => {
                        return Err(self.at(r.span(), "indenter_radius_m", "must be > 0 m".into()))
                    }
                    None => {
                        return Err(self.at(
                            d.kind.span(),
                            "indenter_radius_m",
                            "an indentation dataset needs indenter_radius_m".into(),
                        ))
                    }
                };
                Specimen::Indented { size_m, radius_m }
            }
        })
    }

    /// The `[model]`: its material, free parameters, start values and
    /// bounds, each inside its parameter's valid range.
    fn model(&self, m: &RawModel) -> Result<ModelDecl, CalibrateError> {
        if m.material.get_ref() != "yeoh" {
            return Err(self.at(
                m.material.span(),
                "model.material",
                format!("unknown material '{}' (known: yeoh)", m.material.get_ref()),
            ));
        }
        let fit = self.free_parameters(m)?;
        let start = self.start_values(m, &fit)?;
        let bounds = self.bounds(m, &start)?;
        Ok(ModelDecl {
            material: m.material.get_ref().clone(),
            fit,
            start,
            bounds,
        })
    }

    /// A parameter name under `key`, known to the calibration.
    fn parameter_name(&self, s: &Spanned<String>, key: &str) -> Result<String, CalibrateError> {
        let n = s.get_ref();
        if parameter_unit(n).is_none() {
            return Err(self.at(
                s.span(),
                key,
                format!(
                    "unknown parameter '{n}' (known: {})",
                    parameter_names().join(", ")
                ),
            ));
        }
        Ok(n.clone())
    }

    /// `model.fit`: the free parameters, each once, at least one.
    fn free_parameters(&self, m: &RawModel) -> Result<Vec<String>, CalibrateError> {
        let mut fit = Vec::new();
        for s in &m.fit {
            let n = self.parameter_name(s, "model.fit")?;
            if fit.contains(&n) {
                return Err(self.at(s.span(), "model.fit", format!("'{n}' is listed twice")));
            }
            fit.push(n);
        }
        if fit.is_empty() {
            return Err(self.at(m.material.span(), "model.fit", "no free parameter".into()));
        }
        Ok(fit)
    }

    /// `[model.start]`: each value inside its parameter's valid range, and
    /// one for every free parameter of `fit`.
    fn start_values(
        &self,
        m: &RawModel,
        fit: &[String],
    ) -> Result<BTreeMap<String, f64>, CalibrateError> {
        let mut start = BTreeMap::new();
        for (k, v) in &m.start {
            let n = self.parameter_name(k, "model.start")?;
            let (lo, hi) = parameter_range(&n);
            let x = *v.get_ref();
            if !(x.is_finite() && x >= lo && x <= hi) {
                return Err(self.at(
                    v.span(),
                    &format!("model.start.{n}"),
                    format!("{x} is outside the valid range [{lo}, {hi}]"),
                ));
            }
            start.insert(n, x);
        }
        for (n, s) in fit.iter().zip(&m.fit) {
            if !start.contains_key(n) {
                return Err(self.at(
                    s.span(),
                    "model.start",
                    format!("the free parameter '{n}' has no start value in [model.start]"),
                ));
            }
        }
        Ok(start)
    }

    /// `[model.bounds]`: increasing, inside the parameter's valid range,
    /// and around its start value.
    fn bounds(
        &self,
        m: &RawModel,
        start: &BTreeMap<String, f64>,
    ) -> Result<BTreeMap<String, (f64, f64)>, CalibrateError> {
        let mut bounds = BTreeMap::new();
        for (k, v) in &m.bounds {
            let n = self.parameter_name(k, "model.bounds")?;
            let [lo, hi] = *v.get_ref();
            let (vlo, vhi) = parameter_range(&n);
            if !(lo.is_finite() && hi.is_finite() && lo < hi && lo >= vlo && hi <= vhi) {
                return Err(self.at(
                    v.span(),
                    &format!("model.bounds.{n}"),
                    format!("bounds [{lo}, {hi}] must be increasing and inside [{vlo}, {vhi}]"),
                ));
            }
            if let Some(&x) = start.get(&n) {
                if x < lo || x > hi {
                    return Err(self.at(
                        v.span(),
                        &format!("model.bounds.{n}"),
                        format!("the start value {x} is outside the bounds [{lo}, {hi}]"),
                    ));
                }
            }
            bounds.insert(n, (lo, hi));
        }
        Ok(bounds)
    }

    /// `candidates.try`, each a known candidate; every candidate without it.
    fn candidates(&self, c: Option<&RawCandidates>) -> Result<Vec<String>, CalibrateError> {
        match c {
            None => Ok(CANDIDATES.iter().map(|s| s.to_string()).collect()),
            Some(c) => {
                let mut v = Vec::new();
                for s in &c.try_ {
                    if !CANDIDATES.contains(&s.get_ref().as_str()) {
                        return Err(self.at(
                            s.span(),
                            "candidates.try",
                            format!(
                                "unknown candidate '{}' (known: {})",
                                s.get_ref(),
                                CANDIDATES.join(", ")
                            ),
                        ));
                    }
                    v.push(s.get_ref().clone());
                }
                Ok(v)
            }
        }
    }
}

/// A dataset's columns: the measured quantity, time (s), drive and data.
pub type Columns = (Measured, Vec<f64>, Vec<f64>, Vec<f64>);

/// The error at `line` and `column` of the dataset `file`, under `key`.
fn data_err(file: &str, line: usize, column: usize, key: &str, message: String) -> CalibrateError {
    CalibrateError::Data {
        file: file.to_string(),
        line,
        column,
        key: key.to_string(),
        message,
    }
}

/// Parses a dataset's CSV for `kind`: (measured quantity, time, drive, data).
pub fn parse_csv(text: &str, path: &Path, kind: Kind) -> Result<Columns, CalibrateError> {
    let file = path.display().to_string();
    let err = |line: usize, column: usize, key: &str, message: String| {
        data_err(&file, line, column, key, message)
    };
    let shape = |f: ShapeFault| err(f.line, 1, "", f.message);
    let table = Table::read(text).map_err(shape)?;
    let hl = table.header_line - 1;
    let cols: Vec<String> = table.columns.iter().map(|c| c.to_string()).collect();
    let header = table.header;
    let at = locate_columns(&cols, header, hl, kind, &file)?;
    let (mut t, mut dv, mut mv) = (vec![], vec![], vec![]);
    for row in table {
        let row = row.map_err(shape)?;
        let (tv, d, m) = sample_row(&row, &cols, &at, kind, t.last().copied(), &file)?;
        t.push(tv);
        dv.push(d);
        mv.push(m);
    }
    if t.len() < 3 {
        return Err(err(
            hl + 1,
            1,
            "",
            format!("{} samples: at least 3 are needed", t.len()),
        ));
    }
    Ok((at.measured, t, dv, mv))
}

/// The values a dataset's column may hold, with their unit for messages:
/// wide beyond any measurement of soft tissue (its stresses are kPa, its
/// forces N, its strains tens of percent), so that only a slip (a unit,
/// an exponent) is refused before it reaches the fit.
fn plausible_range(column: &str) -> (f64, f64, &'static str) {
    match column {
        "time_s" => (-1e6, 1e6, " s"),
        "stretch" => (-1e3, 1e3, ""),
        "shear" => (-1e3, 1e3, ""),
        "displacement_m" | "depth_m" => (-1e3, 1e3, " m"),
        "force_n" => (-1e6, 1e6, " N"),
        // Stresses, Pa: a GPa is a hundred thousand times the tongue's.
        _ => (-1e9, 1e9, " Pa"),
    }
}

/// Where a dataset's columns are in its header.
struct ColumnsAt {
    measured: Measured,
    time: usize,
    drive: usize,
    data: usize,
}

/// A kind's driving column and the measured columns it accepts.
fn kind_columns(kind: Kind) -> (&'static str, &'static [Measured]) {
    match kind {
        Kind::Uniaxial | Kind::Equibiaxial | Kind::PureShear => (
            "stretch",
            &[Measured::NominalStressPa, Measured::CauchyStressPa],
        ),
        Kind::Shear => ("shear", &[Measured::NominalShearStressPa]),
        Kind::Compression => ("displacement_m", &[Measured::ForceN]),
        Kind::Indentation => ("depth_m", &[Measured::ForceN]),
    }
}

/// Whether the column `c` belongs to another kind than the one of
/// `drive_name` and `allowed`, or carries another unit.
fn foreign_column(c: &str, drive_name: &str, allowed: &[Measured]) -> bool {
    let known = [
        "stretch",
        "shear",
        "displacement_m",
        "depth_m",
        "force_n",
        "nominal_stress_pa",
        "cauchy_stress_pa",
        "nominal_shear_stress_pa",
    ];
    (known.contains(&c) && c != drive_name && !allowed.iter().any(|m| m.column() == c))
        || c.contains("stress") && !c.ends_with("_pa")
        || c.starts_with("force") && c != "force_n"
        || (c.starts_with("displacement") || c.starts_with("depth")) && !c.ends_with("_m")
        || c.starts_with("time") && c != "time_s"
}

/// The time, drive and measured columns of `kind` in the header `cols`
/// (on line `hl`, 0-based): each there, one measured quantity only; a
/// missing column's error names a column of another kind or unit if the
/// header has one.
fn locate_columns(
    cols: &[String],
    header: &str,
    hl: usize,
    kind: Kind,
    file: &str,
) -> Result<ColumnsAt, CalibrateError> {
    let err = |line: usize, column: usize, key: &str, message: String| {
        data_err(file, line, column, key, message)
    };
    let find = |name: &str| cols.iter().position(|c| c == name);
    let (drive_name, allowed) = kind_columns(kind);
    let expected = format!(
        "time_s,{drive_name},{}",
        allowed
            .iter()
            .map(|m| m.column())
            .collect::<Vec<_>>()
            .join(" or ")
    );
    let t_col = find("time_s");
    let d_col = find(drive_name);
    let m_found: Vec<(Measured, usize)> = allowed
        .iter()
        .filter_map(|m| find(m.column()).map(|i| (*m, i)))
        .collect();
    if t_col.is_none() || d_col.is_none() || m_found.is_empty() {
        let hint = cols
            .iter()
            .find(|c| foreign_column(c, drive_name, allowed))
            .map(|c| {
                format!(
                    "; the column '{c}' does not match the kind {} (units or quantity): {} dataset needs {expected}",
                    kind.name(),
                    kind.with_article()
                )
            })
            .unwrap_or_default();
        let missing: Vec<&str> = [
            (t_col.is_none(), "time_s"),
            (d_col.is_none(), drive_name),
            (m_found.is_empty(), allowed[0].column()),
        ]
        .iter()
        .filter(|(m, _)| *m)
        .map(|(_, n)| *n)
        .collect();
        return Err(err(
            hl + 1,
            1,
            missing[0],
            format!(
                "missing column {} (header: '{}'; expected {expected}){hint}",
                missing.join(", "),
                header.trim()
            ),
        ));
    }
    if m_found.len() > 1 {
        return Err(err(
            hl + 1,
            1,
            "",
            format!(
                "both {} and {} given: keep one",
                m_found[0].0.column(),
                m_found[1].0.column()
            ),
        ));
    }
    let (measured, m_col) = m_found[0];
    Ok(ColumnsAt {
        measured,
        time: t_col.unwrap(),
        drive: d_col.unwrap(),
        data: m_col,
    })
}

/// One sample's row (line `ln`, 0-based): its time (s), drive and
/// measured value, each a finite number, the time after the previous
/// sample's `prev` and a stretch > 0 (the stretch tests).
fn sample_row(
    row: &Row,
    cols: &[String],
    at: &ColumnsAt,
    kind: Kind,
    prev: Option<f64>,
    file: &str,
) -> Result<(f64, f64, f64), CalibrateError> {
    let ln = row.line - 1;
    let err = |line: usize, column: usize, key: &str, message: String| {
        data_err(file, line, column, key, message)
    };
    let column_of = |i: usize| row.column_of(i);
    let get = |i: usize| -> Result<f64, CalibrateError> {
        let s = row.field(i);
        let v: f64 = s.parse().map_err(|_| {
            err(
                ln + 1,
                column_of(i),
                &cols[i],
                format!("'{s}' is not a number"),
            )
        })?;
        if !v.is_finite() {
            return Err(err(
                ln + 1,
                column_of(i),
                &cols[i],
                format!("'{s}' is not finite (NaN or infinite values are refused)"),
            ));
        }
        let (lo, hi, unit) = plausible_range(&cols[i]);
        if !(lo..=hi).contains(&v) {
            return Err(err(
                ln + 1,
                column_of(i),
                &cols[i],
                format!(
                    "{} is beyond any measurement of soft tissue: it must be in [{}, {}]{unit}",
                    crate::params::short_number(v),
                    crate::params::short_number(lo),
                    crate::params::short_number(hi),
                ),
            ));
        }
        Ok(v)
    };
    let (tv, d, m) = (get(at.time)?, get(at.drive)?, get(at.data)?);
    increasing_time(tv, prev).map_err(|m| err(ln + 1, column_of(at.time), "time_s", m))?;
    if kind.stretched() && d <= 0.0 {
        return Err(err(
            ln + 1,
            column_of(at.drive),
            "stretch",
            format!("stretch {d} must be > 0"),
        ));
    }
    Ok((tv, d, m))
}
