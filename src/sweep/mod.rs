//! Activation sweeps: many patterns on one model, a summary row each.
//!
//! A sweep file is a scenario file ([`crate::scenario`]: every scenario
//! key works in it, and means what it means there) with two more tables:
//!
//! ```toml
//! [mesh]
//! builtin = "coarse"              # the scenario's tables: mesh, material,
//! [solver]                        # muscle, boundary, anchors, contact,
//! duration_s = 0.5                # solver, activation_dynamics ...
//!
//! [patterns]                      # one of:
//! kind = "grid"                   # every combination of levels
//! muscles = ["GGP", "STY"]
//! levels = [0.0, 0.05, 0.1]
//! # kind = "list"
//! # patterns = [{ GGP = 0.1 }, { STY = 0.05, HG = 0.1 }]
//! # kind = "latin_hypercube"      # seeded, levels in [min, max]
//! # muscles = ["GGP", "STY", "HG"]
//! # samples = 100
//! # seed = 1
//! # min = 0.0
//! # max = 0.2
//! curve = "constant"              # how a level becomes a curve: constant | ramp
//! rise_s = 0.05                   # ramp only
//!
//! [sweep]
//! dir = "out/sweep"               # the rows' folder (default: [output] dir, or out/sweep)
//! vtu = false                     # frames/pattern_NNNNNN.vtu: each pattern's final frame
//! batch_size = 64                 # patterns per GPU batch
//! ```
//!
//! A pattern's levels are constant (or ramped) activations from t = 0; with
//! `[activation_dynamics]` they are excitations, as in a scenario. The
//! scenario's own `[[activation]]` entries, if any, are added to every
//! pattern.
//!
//! Rows are appended to `rows.jsonl` and `rows.csv` (with `--shard K/N`:
//! `rows.part-K-of-N.*`) and flushed as each pattern finishes, so a stopped
//! sweep keeps every finished row; [`RunOptions::resume`] skips the
//! patterns already in the JSON lines file (the authority: the CSV is
//! rewritten from it, which also drops a half-written last line).
//! [`merge`] joins the parts.
//!
//! Each part's `manifest*.json` keeps the sweep's [`Fingerprint`]: resume
//! and merge refuse rows of another one. A sweep is refused before it runs
//! when its patterns would take more steps than [`crate::run::budget`]
//! allows.

mod fingerprint;
mod merge;

pub use fingerprint::Fingerprint;
use fingerprint::{definition_hash, mesh_hash, read_fingerprint};
pub use merge::{merge, MergeReport};

use crate::backend::cpu::passes::element_outputs::ElementOutput;
use crate::backend::gpu::Pattern;
use crate::element::hex8;
use crate::mesh::tongue::{self, Landmarks};
use crate::model::{Model, SolverError};
use crate::muscle_names::MuscleName;
use crate::params::Range;
use crate::run::{batch, Backend, RunError};
use crate::scenario::Scenario;
use crate::terms::activation::ActivationCurve;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Why a sweep could not run.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error("{file}: {message}")]
    File { file: String, message: String },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Model(#[from] crate::Error),
    #[error(transparent)]
    Gpu(#[from] crate::backend::gpu::GpuError),
    #[error("{0}")]
    Invalid(String),
    /// A stop was asked for (by SIGINT or SIGTERM): no pattern was started
    /// after it, and `rows` of the shard's `patterns` are written, whole.
    #[error("stopped by {} with {rows} of {patterns} patterns done: --resume carries on", crate::run::signal_name(*.signal))]
    Interrupted {
        signal: i32,
        rows: usize,
        patterns: usize,
    },
}

impl From<RunError> for SweepError {
    fn from(e: RunError) -> SweepError {
        match e {
            RunError::Glossa(e) => SweepError::Model(e),
            RunError::Gpu(e) => SweepError::Gpu(e),
            // The counts are filled in by the sweep that stopped.
            RunError::Interrupted { signal, .. } => SweepError::Interrupted {
                signal,
                rows: 0,
                patterns: 0,
            },
        }
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SweepError + '_ {
    move |source| SweepError::Io {
        path: path.to_path_buf(),
        source,
    }
}

crate::params::parameters! {
    /// A sweep's own settings (table `[sweep]`, besides its `dir`).
    pub struct SweepParams {
        /// Write each pattern's final state as `frames/pattern_NNNNNN.vtu`,
        /// with the fields of a simulation's frames.
        vtu: bool = false, unit "", range Range::FINITE, source "off";
        /// Patterns per GPU batch.
        batch_size: u32 = 64, unit "patterns", range Range::closed(1.0, 1e6),
            source "glossa's choice: a few batches fill a GPU";
    }
}

crate::params::parameters! {
    /// How a pattern's level becomes an activation curve (table
    /// `[patterns]`, with `curve = "constant" | "ramp"`).
    pub struct CurveParams {
        /// The rise time of a ramp, s.
        rise_s: f64 = 0.05, unit "s", range Range::closed(0.0, 1e3),
            source "glossa's choice";
    }
}

/// The sweep's tables, as read from its file.
#[derive(Clone, Debug, Serialize)]
pub struct SweepFile {
    pub patterns: PatternSpec,
    /// constant | ramp.
    pub curve: String,
    pub curve_params: CurveParams,
    /// The rows' folder.
    pub dir: PathBuf,
    pub settings: SweepParams,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PatternSpec {
    Grid {
        muscles: Vec<String>,
        levels: Vec<f64>,
    },
    List {
        patterns: Vec<BTreeMap<String, f64>>,
    },
    LatinHypercube {
        muscles: Vec<String>,
        samples: usize,
        #[serde(default)]
        seed: u64,
        #[serde(default)]
        min: f64,
        #[serde(default = "default_max")]
        max: f64,
    },
}

fn default_max() -> f64 {
    0.2
}

/// One pattern: its id (its index in the full, unsharded list) and levels.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PatternLevels {
    pub id: usize,
    pub levels: Vec<(String, f64)>,
}

/// A deterministic generator (SplitMix64), uniform in [0, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: usize) -> usize {
        ((self.next() * n as f64) as usize).min(n - 1)
    }
}

fn check_muscle(name: &str) -> Result<MuscleName, SweepError> {
    MuscleName::parse(name).ok_or_else(|| {
        SweepError::Invalid(format!(
            "unknown muscle '{name}' (expected GGA GGM GGP STY HG VERT TRANS SL IL GH MH, optionally _L or _R)"
        ))
    })
}

/// The most patterns one sweep file may expand to.
pub const MAX_PATTERNS: usize = 10_000_000;

/// Each muscle once: a pattern gives a muscle one level.
fn check_muscles(muscles: &[String]) -> Result<(), SweepError> {
    if muscles.is_empty() {
        return Err(SweepError::Invalid("the patterns name no muscle".into()));
    }
    let mut seen: Vec<MuscleName> = Vec::new();
    for m in muscles {
        let name = check_muscle(m)?;
        if seen.contains(&name) {
            return Err(SweepError::Invalid(format!(
                "muscle '{m}' is named twice: a pattern gives each muscle one level"
            )));
        }
        seen.push(name);
    }
    Ok(())
}

fn check_level(l: f64) -> Result<(), SweepError> {
    if l.is_finite() && (0.0..=1.0).contains(&l) {
        Ok(())
    } else {
        Err(SweepError::Invalid(format!(
            "activation level {} is outside [0, 1]",
            crate::params::short_number(l)
        )))
    }
}

impl PatternSpec {
    /// Every pattern of the sweep, in a fixed order (ids 0..).
    pub fn expand(&self) -> Result<Vec<PatternLevels>, SweepError> {
        let mut out = Vec::new();
        match self {
            PatternSpec::Grid { muscles, levels } => {
                check_muscles(muscles)?;
                for &l in levels {
                    check_level(l)?;
                }
                if levels.is_empty() {
                    return Err(SweepError::Invalid("a grid needs levels".into()));
                }
                let total = u32::try_from(muscles.len())
                    .ok()
                    .and_then(|n| levels.len().checked_pow(n))
                    .filter(|&t| t <= MAX_PATTERNS)
                    .ok_or_else(|| {
                        SweepError::Invalid(format!(
                            "the grid has more than {MAX_PATTERNS} patterns"
                        ))
                    })?;
                for id in 0..total {
                    let mut k = id;
                    let mut lv = Vec::new();
                    // The last muscle varies fastest.
                    let mut digits = vec![0; muscles.len()];
                    for d in digits.iter_mut().rev() {
                        *d = k % levels.len();
                        k /= levels.len();
                    }
                    for (m, d) in muscles.iter().zip(digits) {
                        lv.push((m.to_ascii_uppercase(), levels[d]));
                    }
                    out.push(PatternLevels { id, levels: lv });
                }
            }
            PatternSpec::List { patterns } => {
                if patterns.is_empty() {
                    return Err(SweepError::Invalid("the list has no pattern".into()));
                }
                for (id, p) in patterns.iter().enumerate() {
                    let mut lv = Vec::new();
                    if !p.is_empty() {
                        // (An empty pattern is the tongue at rest.)
                        check_muscles(&p.keys().cloned().collect::<Vec<_>>())?;
                    }
                    for (m, &l) in p {
                        check_level(l)?;
                        lv.push((m.to_ascii_uppercase(), l));
                    }
                    out.push(PatternLevels { id, levels: lv });
                }
            }
            PatternSpec::LatinHypercube {
                muscles,
                samples,
                seed,
                min,
                max,
            } => {
                check_muscles(muscles)?;
                check_level(*min)?;
                check_level(*max)?;
                if !(max >= min) || *samples == 0 || *samples > MAX_PATTERNS {
                    return Err(SweepError::Invalid(format!(
                        "latin_hypercube needs 1 <= samples <= {MAX_PATTERNS} and min <= max"
                    )));
                }
                // One stratum per sample along each muscle, strata permuted
                // independently (Fisher-Yates), a uniform point in each.
                let mut rng = Rng(*seed ^ 0x5EED_5EED);
                let mut columns = Vec::new();
                for _ in muscles {
                    let mut perm: Vec<usize> = (0..*samples).collect();
                    for i in (1..*samples).rev() {
                        perm.swap(i, rng.below(i + 1));
                    }
                    let col: Vec<f64> = perm
                        .iter()
                        .map(|&s| {
                            let x = (s as f64 + rng.next()) / *samples as f64;
                            min + (max - min) * x
                        })
                        .collect();
                    columns.push(col);
                }
                for id in 0..*samples {
                    let lv = muscles
                        .iter()
                        .zip(&columns)
                        .map(|(m, c)| (m.to_ascii_uppercase(), c[id]))
                        .collect();
                    out.push(PatternLevels { id, levels: lv });
                }
            }
        }
        Ok(out)
    }
}

/// `--shard K/N` (1 <= K <= N): pattern i belongs to shard (i mod N) + 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let (a, b) = s
            .split_once('/')
            .ok_or_else(|| format!("shard '{s}': expected K/N, e.g. 3/10"))?;
        let k: usize = a
            .trim()
            .parse()
            .map_err(|_| format!("shard '{s}': K is not a number"))?;
        let n: usize = b
            .trim()
            .parse()
            .map_err(|_| format!("shard '{s}': N is not a number"))?;
        if n == 0 || k == 0 || k > n {
            return Err(format!("shard '{s}': need 1 <= K <= N"));
        }
        Ok(Shard { k, n })
    }
}

impl Shard {
    pub fn contains(&self, id: usize) -> bool {
        id % self.n == self.k - 1
    }
    fn suffix(&self) -> String {
        format!(".part-{}-of-{}", self.k, self.n)
    }
}

/// Per-muscle maxima over the muscle's elements.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MuscleSummary {
    pub max_von_mises_strain: f64,
    pub max_von_mises_stress_pa: f64,
}

/// The summary of one pattern.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub pattern: usize,
    pub activations: BTreeMap<String, f64>,
    /// "ok", or the solver's error.
    pub status: String,
    /// Landmark displacements, mm.
    pub tip_mm: [f64; 3],
    pub blade_mm: [f64; 3],
    pub dorsum_mm: [f64; 3],
    pub root_mm: [f64; 3],
    /// Change of the mid-sagittal upper outline's height over the stations
    /// of [`crate::output::outline_stations`] (dorsum, palatal, blade,
    /// front), mm; a station the section no longer reaches (or a state
    /// that is not finite) is left out.
    /// Empty in rows written before it was recorded.
    #[serde(default)]
    pub outline_mm: BTreeMap<String, f64>,
    pub max_displacement_mm: f64,
    /// By mesh muscle set.
    pub muscles: BTreeMap<String, MuscleSummary>,
    /// Relative change of the tongue's volume.
    pub volume_change: f64,
    /// The hourglass springs' share of the strain energy in the final
    /// state ([`crate::output::HOURGLASS_SHARE_RULE`]); None in rows
    /// written before it was recorded, or when the state stores no energy.
    #[serde(default)]
    pub hourglass_share: Option<f64>,
    pub simulated_s: f64,
    pub backend: String,
}

/// Summarises a final state (u, element outputs) as a row.
#[allow(clippy::too_many_arguments)]
pub fn summarize(
    model: &Model,
    landmarks: &Landmarks,
    outline: &crate::output::OutlineProbe,
    pattern: &PatternLevels,
    u: &[[f64; 3]],
    outputs: &[ElementOutput],
    error: Option<&SolverError>,
    simulated_s: f64,
    backend: &str,
) -> Row {
    let mm = |n: usize| u[n].map(|c| c * 1e3);
    let max_u = u
        .iter()
        .map(|x| (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt())
        .fold(0.0, f64::max);
    let mut muscles = BTreeMap::new();
    for (name, elements) in &model.muscle_sets {
        let mut s = MuscleSummary {
            max_von_mises_strain: 0.0,
            max_von_mises_stress_pa: 0.0,
        };
        for &e in elements {
            if let Some(o) = outputs.get(e as usize) {
                s.max_von_mises_strain = s.max_von_mises_strain.max(o.von_mises_strain);
                s.max_von_mises_stress_pa = s.max_von_mises_stress_pa.max(o.von_mises_stress);
            }
        }
        muscles.insert(name.to_string(), s);
    }
    let (mut v0, mut v1) = (0.0, 0.0);
    for conn in &model.elements {
        let mut x = [[0.0; 3]; 8];
        for a in 0..8 {
            let n = conn[a] as usize;
            let r = model.reference_positions[n];
            x[a] = [r[0] + u[n][0], r[1] + u[n][1], r[2] + u[n][2]];
        }
        v1 += hex8::volume(&x);
    }
    for v in &model.volumes {
        v0 += v;
    }
    Row {
        pattern: pattern.id,
        activations: pattern.levels.iter().cloned().collect(),
        status: error.map(|e| e.to_string()).unwrap_or_else(|| "ok".into()),
        tip_mm: mm(landmarks.tip),
        blade_mm: mm(landmarks.blade),
        dorsum_mm: mm(landmarks.dorsum),
        root_mm: mm(landmarks.root),
        outline_mm: outline
            .stations
            .iter()
            .zip(outline.heights(&model.reference_positions, u))
            .filter_map(|((name, _, rest), z)| Some((name.clone(), (z? - rest) * 1e3)))
            // A row must read back: JSON has no NaN for a diverged state.
            .filter(|(_, c)| c.is_finite())
            .collect(),
        max_displacement_mm: max_u * 1e3,
        muscles,
        volume_change: v1 / v0 - 1.0,
        hourglass_share: crate::output::total_hourglass_share(outputs),
        simulated_s,
        backend: backend.into(),
    }
}

fn csv_header(activation_names: &[String], muscles: &[String]) -> String {
    let mut h = vec!["pattern".to_string(), "status".into()];
    for m in activation_names {
        h.push(format!("a_{m}"));
    }
    for l in ["tip", "blade", "dorsum", "root"] {
        for c in ["x", "y", "z"] {
            h.push(format!("{l}_d{c}_mm"));
        }
    }
    for s in crate::output::OUTLINE_STATIONS {
        h.push(format!("outline_{s}_mm"));
    }
    h.push("max_displacement_mm".into());
    h.push("volume_change".into());
    h.push("hourglass_share".into());
    for m in muscles {
        h.push(format!("{m}_max_vm_strain"));
        h.push(format!("{m}_max_vm_stress_pa"));
    }
    h.push("simulated_s".into());
    h.push("backend".into());
    h.join(",")
}

fn csv_quote(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\"").replace('\n', " "))
    } else {
        s.to_string()
    }
}

fn csv_line(row: &Row, activation_names: &[String], muscles: &[String]) -> String {
    let mut v = vec![row.pattern.to_string(), csv_quote(&row.status)];
    for m in activation_names {
        v.push(row.activations.get(m).copied().unwrap_or(0.0).to_string());
    }
    for d in [row.tip_mm, row.blade_mm, row.dorsum_mm, row.root_mm] {
        for c in d {
            v.push(format!("{c:.6e}"));
        }
    }
    for s in crate::output::OUTLINE_STATIONS {
        v.push(
            row.outline_mm
                .get(s)
                .map(|c| format!("{c:.6e}"))
                .unwrap_or_default(),
        );
    }
    v.push(format!("{:.6e}", row.max_displacement_mm));
    v.push(format!("{:.6e}", row.volume_change));
    v.push(
        row.hourglass_share
            .map(|s| format!("{s:.6e}"))
            .unwrap_or_default(),
    );
    for m in muscles {
        match row.muscles.get(m) {
            Some(s) => {
                v.push(format!("{:.6e}", s.max_von_mises_strain));
                v.push(format!("{:.6e}", s.max_von_mises_stress_pa));
            }
            None => {
                v.push(String::new());
                v.push(String::new());
            }
        }
    }
    v.push(row.simulated_s.to_string());
    v.push(csv_quote(&row.backend));
    v.join(",")
}

/// Reads the rows of a JSON lines file, skipping a line that does not parse
/// (a row half-written when the sweep was stopped).
pub fn read_rows(path: &Path) -> Result<Vec<Row>, SweepError> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(vec![]),
        Err(e) => return Err(io(path)(e)),
    };
    Ok(text
        .lines()
        .filter_map(|l| serde_json::from_str::<Row>(l).ok())
        .collect())
}

/// Writes rows to `stem.jsonl` and `stem.csv` (replacing them), sorted by pattern.
fn write_rows(dir: &Path, stem: &str, rows: &[Row]) -> Result<(), SweepError> {
    let (acts, muscles) = columns(rows);
    let mut jsonl = String::new();
    let mut csv = csv_header(&acts, &muscles) + "\n";
    for r in rows {
        jsonl.push_str(&serde_json::to_string(r).expect("rows serialise"));
        jsonl.push('\n');
        csv.push_str(&csv_line(r, &acts, &muscles));
        csv.push('\n');
    }
    for (ext, text) in [("jsonl", jsonl), ("csv", csv)] {
        let path = dir.join(format!("{stem}.{ext}"));
        crate::mesh::vtu::write_atomic(&path, text.as_bytes()).map_err(io(&path))?;
    }
    Ok(())
}

/// The rows already written to `jsonl_path`, one per pattern (refused
/// without `resume`).
fn rows_done(jsonl_path: &Path, resume: bool) -> Result<Vec<Row>, SweepError> {
    let mut done = read_rows(jsonl_path)?;
    if !done.is_empty() && !resume {
        return Err(SweepError::Invalid(format!(
            "{} already holds {} rows: pass --resume to carry on, or remove it",
            jsonl_path.display(),
            done.len()
        )));
    }
    done.sort_by_key(|r| r.pattern);
    done.dedup_by_key(|r| r.pattern);
    Ok(done)
}

/// Writes the CSV of the rows `done` under the header of the columns the
/// appended rows use.
fn write_csv(
    csv_path: &Path,
    done: &[Row],
    acts: &[String],
    muscles: &[String],
) -> Result<(), SweepError> {
    // The header of the CSV must list the columns used below.
    let header = csv_header(acts, muscles) + "\n";
    let mut csv = String::new();
    csv.push_str(&header);
    for r in done {
        csv.push_str(&csv_line(r, acts, muscles));
        csv.push('\n');
    }
    crate::mesh::vtu::write_atomic(csv_path, csv.as_bytes()).map_err(io(csv_path))
}

/// The bar of the patterns to run, drawn only with `show`.
fn progress_bar(patterns: usize, show: bool) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(patterns as u64);
    if !show {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} patterns ({per_sec}, eta {eta})",
        )
        .unwrap(),
    );
    bar
}

fn columns(rows: &[Row]) -> (Vec<String>, Vec<String>) {
    let mut acts = BTreeSet::new();
    let mut muscles = BTreeSet::new();
    for r in rows {
        acts.extend(r.activations.keys().cloned());
        muscles.extend(r.muscles.keys().cloned());
    }
    (acts.into_iter().collect(), muscles.into_iter().collect())
}

/// Appends rows as they finish, flushing each.
struct RowWriter {
    jsonl: std::fs::File,
    csv: std::fs::File,
    acts: Vec<String>,
    muscles: Vec<String>,
    path: PathBuf,
}

impl RowWriter {
    fn append(&mut self, row: &Row) -> Result<(), SweepError> {
        let mut line = serde_json::to_string(row).expect("rows serialise");
        line.push('\n');
        self.jsonl
            .write_all(line.as_bytes())
            .map_err(io(&self.path))?;
        self.jsonl.flush().map_err(io(&self.path))?;
        let c = csv_line(row, &self.acts, &self.muscles) + "\n";
        self.csv.write_all(c.as_bytes()).map_err(io(&self.path))?;
        self.csv.flush().map_err(io(&self.path))?;
        Ok(())
    }
}

/// How to run a sweep.
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub backend: Backend,
    pub shard: Option<Shard>,
    pub resume: bool,
    /// Overrides `[sweep] dir`.
    pub out_dir: Option<PathBuf>,
    pub progress: bool,
    /// The work the sweep may take ([`crate::run::budget`], `--allow-long`).
    pub limits: crate::run::budget::Limits,
}

/// What a sweep did.
#[derive(Clone, Debug, Serialize)]
pub struct SweepReport {
    pub total_patterns: usize,
    pub in_shard: usize,
    pub already_done: usize,
    pub ran: usize,
    pub failed: usize,
    pub wall_s: f64,
    pub simulated_s: f64,
    /// patterns x simulated seconds per wall second (of this run).
    pub throughput: f64,
    pub backend: String,
    pub rows_jsonl: PathBuf,
    pub rows_csv: PathBuf,
}

/// Reads the sweep's own tables, `[patterns]` and `[sweep]`, of a sweep
/// file whose scenario is `scenario`.
fn sweep_tables(
    raw: &crate::scenario::file::ScenarioFile,
    scenario: &Scenario,
    text: &str,
    file: &str,
) -> Result<SweepFile, SweepError> {
    let reader = crate::scenario::Reader { text, file };
    let at = |key: &str, message: String| -> SweepError { reader.value_err(key, message).into() };
    let mut table = match &raw.patterns {
        Some(toml::Value::Table(t)) => t.clone(),
        Some(other) => {
            return Err(at(
                "patterns",
                format!("expected a table [patterns], found {}", other.type_str()),
            ))
        }
        None => {
            return Err(at(
                "patterns",
                "a sweep file needs a [patterns] table".into(),
            ))
        }
    };
    let curve = match table.remove("curve") {
        None => "constant".to_string(),
        Some(toml::Value::String(c)) if c == "constant" || c == "ramp" => c,
        Some(other) => {
            return Err(at(
                "patterns.curve",
                format!("{other}: expected \"constant\" or \"ramp\""),
            ))
        }
    };
    let mut curve_params = CurveParams::default();
    if let Some(r) = table.remove("rise_s") {
        let one: toml::Table = [("rise_s".to_string(), r)].into_iter().collect();
        reader.apply("patterns", Some(&one), &mut [&mut curve_params], &[])?;
    }
    let patterns: PatternSpec = toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| at("patterns", e.message().to_string()))?;
    let mut settings = SweepParams::default();
    let sweep = match &raw.sweep {
        None => None,
        Some(toml::Value::Table(t)) => Some(t),
        Some(other) => {
            return Err(at(
                "sweep",
                format!("expected a table [sweep], found {}", other.type_str()),
            ))
        }
    };
    reader.apply("sweep", sweep, &mut [&mut settings], &["dir"])?;
    let output_dir = raw.output.as_ref().and_then(|o| o.get("dir")).is_some();
    let dir = match sweep.and_then(|t| t.get("dir")) {
        None if output_dir => scenario.output.dir.clone(),
        None => PathBuf::from("out/sweep"),
        Some(toml::Value::String(d)) => PathBuf::from(d),
        Some(other) => {
            return Err(at(
                "sweep.dir",
                format!("expected a folder name, found {}", other.type_str()),
            ))
        }
    };
    Ok(SweepFile {
        patterns,
        curve,
        curve_params,
        dir,
        settings,
    })
}

/// A parsed sweep, ready to run.
pub struct Sweep {
    pub file: SweepFile,
    pub base: PathBuf,
    pub name: String,
    /// The scenario every pattern runs (its duration, mesh and model
    /// configuration; its own activations are added to each pattern's).
    pub scenario: Scenario,
    pub model: Model,
    pub landmarks: Landmarks,
    /// Where the rows read the outline.
    pub outline: crate::output::OutlineProbe,
    pub patterns: Vec<PatternLevels>,
    /// What defines its rows.
    pub fingerprint: Fingerprint,
}

impl Sweep {
    pub fn from_file(path: &Path) -> Result<Sweep, SweepError> {
        let text = std::fs::read_to_string(path).map_err(io(path))?;
        Sweep::from_str(
            &text,
            &path.display().to_string(),
            path.parent().unwrap_or(Path::new(".")),
        )
    }

    pub fn from_str(text: &str, file: &str, base: &Path) -> Result<Sweep, SweepError> {
        let name = Path::new(file)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "sweep".into());
        let (scenario, raw) = crate::scenario::parse_with_scenario(
            text,
            file,
            base,
            &name,
            crate::scenario::file::FileKind::Sweep,
        )?;
        let invalid = |m: String| SweepError::File {
            file: file.into(),
            message: m,
        };
        let parsed = sweep_tables(&raw, &scenario, text, file)?;
        let model = Model::new(&scenario.mesh, &scenario.config).map_err(crate::Error::from)?;
        let patterns = parsed
            .patterns
            .expand()
            .map_err(|e| invalid(e.to_string()))?;
        let fingerprint = Fingerprint {
            code: env!("CARGO_PKG_VERSION").into(),
            definition: definition_hash(text),
            mesh: mesh_hash(&scenario.mesh, &scenario.config.obstacles),
            duration_s: scenario.duration_s,
            total_patterns: patterns.len(),
        };
        let sweep = Sweep {
            fingerprint,
            landmarks: tongue::landmarks(&scenario.mesh),
            outline: crate::output::OutlineProbe::new(&scenario.mesh),
            name: file.into(),
            base: base.to_path_buf(),
            file: parsed,
            scenario,
            model,
            patterns,
        };
        // Every pattern must resolve on this mesh.
        for p in &sweep.patterns {
            sweep
                .model
                .channel_curves(&sweep.pattern(p))
                .map_err(|e| invalid(format!("pattern {}: {e}", p.id)))?;
        }
        Ok(sweep)
    }

    /// The simulated time of every pattern, s.
    pub fn duration_s(&self) -> f64 {
        self.scenario.duration_s
    }

    /// A pattern's activation curves.
    pub fn pattern(&self, p: &PatternLevels) -> Pattern {
        p.levels
            .iter()
            .filter(|(_, l)| *l > 0.0)
            .map(|(m, l)| {
                let curve = match self.file.curve.as_str() {
                    "ramp" => ActivationCurve::Ramp {
                        level: *l,
                        start_s: 0.0,
                        rise_s: self.file.curve_params.rise_s,
                    },
                    _ => ActivationCurve::Constant {
                        level: *l,
                        start_s: 0.0,
                    },
                };
                let curve = match &self.scenario.activation_dynamics {
                    Some(d) => d.activation_curve(&[curve], self.duration_s()),
                    None => curve,
                };
                (MuscleName::parse(m).expect("checked"), curve)
            })
            .chain(self.scenario.config.activations.iter().cloned())
            .collect()
    }

    /// Refuses a sweep whose patterns would take, together, more steps
    /// (patterns x duration / dt, dt the first step of the sweep's model)
    /// or more frames than `options.limits` allow, before anything runs.
    pub fn check_budget(&self, options: &RunOptions) -> Result<(), SweepError> {
        use crate::run::budget;
        let patterns = self
            .patterns
            .iter()
            .filter(|p| options.shard.is_none_or(|s| s.contains(p.id)))
            .count();
        let budget_err = |e: budget::BudgetError| SweepError::Model(e.into());
        budget::Estimate::of(&self.model, self.duration_s())
            .check_sweep(&self.name, patterns, options.limits)
            .map_err(budget_err)?;
        if self.file.settings.vtu {
            budget::check_frames(&self.name, &self.scenario.mesh, patterns, options.limits)
                .map_err(budget_err)?;
        }
        Ok(())
    }

    /// Runs the sweep (the shard's patterns not yet done), once
    /// [`Sweep::check_budget`] allows it.
    pub fn run(&self, options: &RunOptions) -> Result<SweepReport, SweepError> {
        self.run_until(options, &crate::run::StopRequest::new(0))
    }

    /// [`Sweep::run`], starting no further pattern once `stop` asks (see
    /// [`batch::run_patterns`]): the sweep then ends
    /// [`SweepError::Interrupted`], its manifest says `interrupted`, and
    /// every row written is whole, for `--resume` to carry on from.
    pub fn run_until(
        &self,
        options: &RunOptions,
        stop: &crate::run::StopRequest,
    ) -> Result<SweepReport, SweepError> {
        self.check_budget(options)?;
        let dir = options
            .out_dir
            .clone()
            .unwrap_or_else(|| self.base.join(&self.file.dir));
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        let stem = format!(
            "rows{}",
            options.shard.map(|s| s.suffix()).unwrap_or_default()
        );
        let jsonl_path = dir.join(format!("{stem}.jsonl"));
        let csv_path = dir.join(format!("{stem}.csv"));
        let manifest = format!(
            "manifest{}.json",
            options.shard.map(|s| s.suffix()).unwrap_or_default()
        );
        // What a killed run of this shard left half-written.
        let own = [format!("{stem}.jsonl"), format!("{stem}.csv"), manifest];
        crate::output::remove_temporaries_of(&dir, &own).map_err(io(&dir))?;
        let done = rows_done(&jsonl_path, options.resume)?;
        if !done.is_empty() {
            self.check_rows_are_ours(&dir, options.shard, &jsonl_path)?;
        }
        let done_ids: BTreeSet<usize> = done.iter().map(|r| r.pattern).collect();
        let in_shard: Vec<&PatternLevels> = self
            .patterns
            .iter()
            .filter(|p| options.shard.is_none_or(|s| s.contains(p.id)))
            .collect();
        let todo: Vec<&PatternLevels> = in_shard
            .iter()
            .copied()
            .filter(|p| !done_ids.contains(&p.id))
            .collect();
        let (acts, muscles) = self.columns_with(&done);
        // Rewrite what is kept (drops a torn last line), then append.
        write_rows(&dir, &stem, &done)?;
        write_csv(&csv_path, &done, &acts, &muscles)?;
        let in_shard_done = in_shard.len() - todo.len();
        self.write_manifest(
            &dir,
            options,
            in_shard.len(),
            "running",
            in_shard_done,
            None,
        )?;
        let open = |p: &Path| {
            std::fs::OpenOptions::new()
                .append(true)
                .open(p)
                .map_err(io(p))
        };
        let writer = std::sync::Mutex::new(RowWriter {
            jsonl: open(&jsonl_path)?,
            csv: open(&csv_path)?,
            acts,
            muscles,
            path: jsonl_path.clone(),
        });
        let bar = progress_bar(todo.len(), options.progress);
        let duration = self.duration_s();
        let start = std::time::Instant::now();
        let failed = std::sync::atomic::AtomicUsize::new(0);
        let written = std::sync::atomic::AtomicUsize::new(0);
        let emit = |p: &PatternLevels,
                    u: &[[f64; 3]],
                    outputs: &[ElementOutput],
                    err: Option<&SolverError>,
                    simulated: f64,
                    backend: &str|
         -> Result<(), SweepError> {
            let row = summarize(
                &self.model,
                &self.landmarks,
                &self.outline,
                p,
                u,
                outputs,
                err,
                simulated,
                backend,
            );
            if err.is_some() {
                failed.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
            if self.file.settings.vtu {
                self.write_vtu(&dir, p.id, u, outputs)?;
            }
            writer
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .append(&row)?;
            written.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            bar.inc(1);
            Ok(())
        };
        let backend = options.backend.describe();
        let patterns: Vec<Pattern> = todo.iter().map(|p| self.pattern(p)).collect();
        let result = batch::run_patterns(
            &self.model,
            &patterns,
            &options.backend,
            duration,
            self.file.settings.batch_size as usize,
            stop,
            &|end: batch::PatternEnd| -> Result<(), SweepError> {
                emit(
                    todo[end.index],
                    end.u,
                    end.outputs,
                    end.error,
                    end.simulated_s,
                    &backend,
                )
            },
        );
        bar.finish_and_clear();
        let rows = in_shard_done + written.into_inner();
        let result = match result {
            Err(SweepError::Interrupted { signal, .. }) => Err(SweepError::Interrupted {
                signal,
                rows,
                patterns: in_shard.len(),
            }),
            other => other,
        };
        let (status, error) = match &result {
            Ok(()) => ("completed", None),
            Err(e @ SweepError::Interrupted { .. }) => ("interrupted", Some(e.to_string())),
            Err(e) => ("failed", Some(e.to_string())),
        };
        self.write_manifest(&dir, options, in_shard.len(), status, rows, error)?;
        result?;
        let wall = start.elapsed().as_secs_f64();
        let ran = todo.len();
        Ok(SweepReport {
            total_patterns: self.patterns.len(),
            in_shard: in_shard.len(),
            already_done: in_shard.len() - ran,
            ran,
            failed: failed.into_inner(),
            wall_s: wall,
            simulated_s: duration,
            throughput: ran as f64 * duration / wall.max(1e-9),
            backend,
            rows_jsonl: jsonl_path,
            rows_csv: csv_path,
        })
    }

    /// The columns of the rows (activations, muscles): those of the rows
    /// `done` and every muscle of the sweep and of the mesh.
    fn columns_with(&self, done: &[Row]) -> (Vec<String>, Vec<String>) {
        let mut acts = BTreeSet::new();
        for p in &self.patterns {
            acts.extend(p.levels.iter().map(|(m, _)| m.clone()));
        }
        let mut rows_for_columns = done.to_vec();
        rows_for_columns.push(Row {
            pattern: 0,
            activations: acts.iter().map(|m| (m.clone(), 0.0)).collect(),
            status: String::new(),
            tip_mm: [0.0; 3],
            blade_mm: [0.0; 3],
            dorsum_mm: [0.0; 3],
            root_mm: [0.0; 3],
            outline_mm: BTreeMap::new(),
            max_displacement_mm: 0.0,
            muscles: self
                .model
                .muscle_sets
                .iter()
                .map(|(n, _)| {
                    (
                        n.to_string(),
                        MuscleSummary {
                            max_von_mises_strain: 0.0,
                            max_von_mises_stress_pa: 0.0,
                        },
                    )
                })
                .collect(),
            volume_change: 0.0,
            hourglass_share: None,
            simulated_s: 0.0,
            backend: String::new(),
        });
        columns(&rows_for_columns)
    }

    /// Refuses to resume the rows of `jsonl_path` unless the shard's
    /// manifest in `dir` has this sweep's fingerprint.
    fn check_rows_are_ours(
        &self,
        dir: &Path,
        shard: Option<Shard>,
        jsonl_path: &Path,
    ) -> Result<(), SweepError> {
        let manifest = dir.join(format!(
            "manifest{}.json",
            shard.map(|s| s.suffix()).unwrap_or_default()
        ));
        let found = read_fingerprint(&manifest)?.ok_or_else(|| {
            SweepError::Invalid(format!(
                "{}: no fingerprint in {} tells which sweep wrote these rows, so --resume cannot add to them; remove them or give another --out",
                jsonl_path.display(),
                manifest.display()
            ))
        })?;
        let differences =
            self.fingerprint
                .differences(&found, &self.name, &jsonl_path.display().to_string());
        if differences.is_empty() {
            Ok(())
        } else {
            Err(SweepError::Invalid(format!(
                "{}: its rows are of another sweep ({}), and --resume would mix the two; remove them or give another --out",
                jsonl_path.display(),
                differences.join("; ")
            )))
        }
    }

    /// The shard's `manifest*.json`: the sweep, its pattern counts, its
    /// simulated time, its [`Fingerprint`], and where it stands: `status` "running" (also what a
    /// sweep killed outright leaves), "completed", "interrupted" or
    /// "failed" (with `error`), with the shard's `rows_done` (at the start
    /// and the end; rows.jsonl is the authority in between).
    fn write_manifest(
        &self,
        dir: &Path,
        options: &RunOptions,
        patterns_in_shard: usize,
        status: &str,
        rows_done: usize,
        error: Option<String>,
    ) -> Result<(), SweepError> {
        let manifest = serde_json::json!({
            "sweep": self.name,
            "total_patterns": self.patterns.len(),
            "shard": options.shard.map(|s| format!("{}/{}", s.k, s.n)),
            "patterns_in_shard": patterns_in_shard,
            "duration_s": self.duration_s(),
            "fingerprint": self.fingerprint,
            "status": status,
            "rows_done": rows_done,
            "error": error,
        });
        let mpath = dir.join(format!(
            "manifest{}.json",
            options.shard.map(|s| s.suffix()).unwrap_or_default()
        ));
        let text = serde_json::to_string_pretty(&manifest).expect("a manifest serialises");
        crate::mesh::vtu::write_atomic(&mpath, text.as_bytes()).map_err(io(&mpath))
    }

    fn write_vtu(
        &self,
        dir: &Path,
        id: usize,
        u: &[[f64; 3]],
        outputs: &[ElementOutput],
    ) -> Result<(), SweepError> {
        let frames = dir.join("frames");
        std::fs::create_dir_all(&frames).map_err(io(&frames))?;
        let path = frames.join(format!("pattern_{id:06}.vtu"));
        let mesh = &self.scenario.mesh;
        crate::output::write_frame_of(&path, mesh, &mesh.nodes, u, outputs).map_err(io(&path))
    }
}

/// The parameter sets of a sweep file's own tables, by section, for the
/// registry's documentation.
pub fn parameter_sets() -> Vec<(&'static str, Vec<Box<dyn crate::params::ParamSet>>)> {
    vec![
        ("patterns", vec![Box::new(CurveParams::default())]),
        ("sweep", vec![Box::new(SweepParams::default())]),
    ]
}
