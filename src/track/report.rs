//! What `glossa track` writes into its output directory:
//!
//! - `report.md`: the story, the errors before and after, the residual's
//!   tests, the candidates, the plots;
//! - `report.json`: the same as numbers (`sensors`, `registration`,
//!   `declared`, `residual`, `candidates`, `selected`, `final`,
//!   `improvement`, `speed`);
//! - `sensors.csv`: per sample, each target's tracked position and the
//!   declared and final models' positions, mm;
//! - `activations.csv`: per sample, the final model's controls (and the
//!   activations, with `activation_dynamics`);
//! - `replay.toml` (with `jaw.csv`, `hyoid.csv`): the final activations as
//!   a scenario ([`super::replay`]);
//! - the plots: `trajectories.png` (measured and model trajectories per
//!   sensor and axis), `residual_vs_jaw.png`, `activations.png`,
//!   `midsagittal.png` (the model's mid-sagittal outline with the measured
//!   and model sensor points at a few instants).
//!
//! Files are written under temporary names and renamed into place, so that
//! a report that fails midway leaves the previous one whole.

use super::analysis::{Analysis, Errors};
use super::controls::ControlKind;
use super::file::{JawRest, Role, TargetKind, Tracking};
use super::inverse::Tracked;
use super::prepare::{Placement, Prepared};
use super::registration::Registration;
use super::replay;
use super::select::{Outcome, Trial};
use super::TrackError;
use crate::calibrate::plot::{self, Panel, Series};
use crate::mesh::outline::SagittalOutline;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The plots written.
pub const PLOTS: [&str; 4] = [
    "trajectories.png",
    "residual_vs_jaw.png",
    "activations.png",
    "midsagittal.png",
];

#[derive(Serialize)]
struct TrialJson<'a> {
    effects: Vec<&'static str>,
    rmse_mm: f64,
    max_mm: f64,
    sensors: &'a [super::analysis::SensorError],
    held_out_rmse_mm: Option<f64>,
    held_out_sensors: Option<&'a [super::analysis::SensorError]>,
    wall_s: f64,
    windows: usize,
    runs_per_window: usize,
    perturbation_failures: usize,
    fold_failures: &'a [String],
    largest_strain: f64,
    guarded_windows: usize,
    /// With the `attachment` effect: where the sensors were moved.
    placement: Option<&'a super::placement::Fit>,
}

fn trial_json(t: &Trial) -> TrialJson<'_> {
    TrialJson {
        effects: t.effects.iter().map(|e| e.name()).collect(),
        rmse_mm: t.errors.rmse_mm,
        max_mm: t.errors.max_mm,
        sensors: &t.errors.sensors,
        held_out_rmse_mm: t.held_out.as_ref().map(|h| h.rmse_mm),
        held_out_sensors: t.held_out.as_ref().map(|h| h.sensors.as_slice()),
        wall_s: t.tracked.wall_s,
        windows: t.tracked.windows,
        runs_per_window: t.tracked.runs_per_window,
        perturbation_failures: t.tracked.perturbation_failures,
        fold_failures: &t.tracked.fold_failures,
        largest_strain: t.tracked.largest_strain,
        guarded_windows: t.tracked.guarded_windows,
        placement: t.placement.as_ref(),
    }
}

#[derive(Serialize)]
struct CandidateJson<'a> {
    name: &'static str,
    round: usize,
    effects: Vec<&'static str>,
    rmse_mm: f64,
    held_out_rmse_mm: Option<f64>,
    kept: bool,
    residual: &'a Analysis,
    /// The `attachment` candidate's placement.
    #[serde(skip_serializing_if = "Option::is_none")]
    placement: Option<&'a super::placement::Fit>,
}

#[derive(Serialize)]
struct SensorJson<'a> {
    name: &'a str,
    role: Role,
    placement: Option<&'a Placement>,
}

#[derive(Serialize)]
struct ImprovementJson {
    rmse_mm_before: f64,
    rmse_mm_after: f64,
    /// after / before.
    ratio: f64,
    held_out_rmse_mm_before: Option<f64>,
    held_out_rmse_mm_after: Option<f64>,
    sensors: Vec<(String, f64, f64)>,
}

#[derive(Serialize)]
struct ReportJson<'a> {
    file: &'a str,
    recording: RecordingJson<'a>,
    sensors: Vec<SensorJson<'a>>,
    registration: RegistrationJson,
    declared: TrialJson<'a>,
    residual: &'a Analysis,
    candidates: Vec<CandidateJson<'a>>,
    selected: Vec<&'static str>,
    held_out: bool,
    #[serde(rename = "final")]
    final_: TrialJson<'a>,
    final_residual: &'a Analysis,
    improvement: ImprovementJson,
    /// NaN (null) when the replay failed.
    replay_max_deviation_mm: f64,
    /// Why the replay from rest failed, if it did.
    replay_failure: Option<&'a str>,
    story: &'a [String],
}

#[derive(Serialize)]
struct RecordingJson<'a> {
    file: String,
    samples: usize,
    start_s: f64,
    end_s: f64,
    noise_mm: Option<f64>,
    filled_gaps: &'a [super::recording::FilledGap],
}

#[derive(Serialize)]
struct RegistrationJson {
    incisor_m: [f64; 3],
    scale: f64,
    targets: TargetKind,
    reference_s: f64,
    /// The sample the model's rest mandible stands for (`[jaw] rest`).
    jaw_rest: Option<super::prepare::JawRestSample>,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> TrackError + '_ {
    move |e| TrackError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Writes `text` to `path` through a temporary file renamed into place.
pub(super) fn put(path: &Path, text: &[u8]) -> Result<(), TrackError> {
    let tmp = path.with_extension("partial");
    std::fs::write(&tmp, text).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// Writes every output of `outcome` into `dir`; returns the replay's
/// largest deviation from the tracked sensor positions, mm.
pub fn write_all(
    tracking: &Tracking,
    prepared: &Prepared,
    outcome: &Outcome,
    dir: &Path,
) -> Result<f64, TrackError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let reach = Reach::of(outcome);
    // The report's recording is the whole one; its tables and plots end
    // where the trial that went further stopped.
    let whole = prepared;
    let shortened;
    let prepared = if reach.longer() < prepared.recording.times_s.len() {
        shortened = up_to(prepared, reach.longer());
        &shortened
    } else {
        prepared
    };
    let fin = &outcome.final_trial;
    // The replay: the final activations run once more, from rest.
    let model = replay::model(tracking, prepared, &fin.tracked)?;
    let rest = model.reference_positions.clone();
    // A replay that fails is reported with what it reached, and keeps
    // nothing else from being written.
    let (states, replay_failure) =
        replay::positions_until_failure(model, &fin.tracked.model_times_s);
    let replay_failure = replay_failure.map(|e| e.to_string());
    let reg = prepared.registration;
    let mut deviation = 0.0f64;
    for (k, x) in states.iter().enumerate() {
        // Where the final trial's sensors sat (moved, with `attachment`).
        for (i, a) in fin.tracked.attachments.iter().enumerate() {
            let mut p = [0.0; 3];
            for (n, w) in a.nodes.iter().zip(a.weights) {
                for c in 0..3 {
                    p[c] += w * x[*n as usize][c];
                }
            }
            let q = reg.to_recording(p);
            let m = fin.tracked.model_mm[i][k];
            let d = ((q[0] - m[0]).powi(2) + (q[1] - m[1]).powi(2) + (q[2] - m[2]).powi(2)).sqrt();
            deviation = deviation.max(d);
        }
    }
    replay::write_scenario(tracking, &fin.tracked, dir)?;
    put(
        &dir.join("sensors.csv"),
        sensors_csv(prepared, outcome).as_bytes(),
    )?;
    put(
        &dir.join("activations.csv"),
        activations_csv(prepared, fin).as_bytes(),
    )?;
    plots(tracking, prepared, outcome, &rest, &states, dir)?;
    let deviation = if replay_failure.is_some() {
        f64::NAN
    } else {
        deviation
    };
    let mut json = report_json(tracking, whole, outcome, deviation);
    json.replay_failure = replay_failure.as_deref();
    let text = serde_json::to_string_pretty(&json).map_err(|e| TrackError::Io {
        path: dir.join("report.json"),
        message: e.to_string(),
    })?;
    put(&dir.join("report.json"), text.as_bytes())?;
    put(
        &dir.join("report.md"),
        markdown(
            tracking,
            whole,
            outcome,
            deviation,
            replay_failure.as_deref(),
        )
        .as_bytes(),
    )?;
    Ok(deviation)
}

fn report_json<'a>(
    tracking: &'a Tracking,
    prepared: &'a Prepared,
    outcome: &'a Outcome,
    deviation: f64,
) -> ReportJson<'a> {
    let d = &outcome.declared;
    let f = &outcome.final_trial;
    let rec = &prepared.recording;
    ReportJson {
        file: &tracking.file,
        recording: RecordingJson {
            file: tracking.recording_file.display().to_string(),
            samples: rec.times_s.len(),
            start_s: rec.times_s[0],
            end_s: *rec.times_s.last().expect("samples"),
            noise_mm: tracking.recording.noise_mm,
            filled_gaps: &prepared.filled,
        },
        sensors: tracking
            .sensors
            .iter()
            .map(|s| SensorJson {
                name: &s.name,
                role: s.role,
                placement: prepared.placements.iter().find(|p| p.name == s.name),
            })
            .collect(),
        registration: RegistrationJson {
            incisor_m: prepared.registration.incisor_m,
            scale: prepared.registration.scale,
            targets: tracking.targets,
            reference_s: tracking.registration.reference_s,
            jaw_rest: prepared.jaw_rest,
        },
        declared: trial_json(d),
        residual: &d.analysis,
        candidates: outcome
            .tried
            .iter()
            .map(|t| CandidateJson {
                name: t.candidate.name(),
                round: t.round,
                effects: t.trial.effects.iter().map(|e| e.name()).collect(),
                rmse_mm: t.trial.errors.rmse_mm,
                held_out_rmse_mm: t.trial.held_out.as_ref().map(|h| h.rmse_mm),
                kept: t.kept,
                residual: &t.trial.analysis,
                placement: t
                    .trial
                    .placement
                    .as_ref()
                    .filter(|_| t.candidate == super::file::Effect::Attachment),
            })
            .collect(),
        selected: outcome.selected.iter().map(|e| e.name()).collect(),
        held_out: outcome.held_out,
        final_: trial_json(f),
        final_residual: &f.analysis,
        improvement: ImprovementJson {
            rmse_mm_before: d.errors.rmse_mm,
            rmse_mm_after: f.errors.rmse_mm,
            ratio: f.errors.rmse_mm / d.errors.rmse_mm,
            held_out_rmse_mm_before: d.held_out.as_ref().map(|h| h.rmse_mm),
            held_out_rmse_mm_after: f.held_out.as_ref().map(|h| h.rmse_mm),
            sensors: d
                .errors
                .sensors
                .iter()
                .zip(&f.errors.sensors)
                .map(|(a, b)| (a.name.clone(), a.rmse_mm, b.rmse_mm))
                .collect(),
        },
        replay_max_deviation_mm: deviation,
        replay_failure: None,
        story: &outcome.story,
    }
}

/// The samples a trial reached (one that stopped early has its arrays
/// end there; at least the first).
fn reach(t: &Tracked) -> usize {
    [
        t.model_mm.iter().map(Vec::len).min().unwrap_or(0),
        t.target_mm.iter().map(Vec::len).min().unwrap_or(0),
        t.values.len(),
        t.activations.len(),
        t.model_times_s.len(),
    ]
    .into_iter()
    .min()
    .unwrap_or(0)
    .max(1)
}

/// How far each trial of a report reached: each table and plot follows
/// each trial to its own end, the measured tracks to the longer of the two.
#[derive(Clone, Copy)]
struct Reach {
    declared: usize,
    final_: usize,
}

impl Reach {
    fn of(outcome: &Outcome) -> Reach {
        Reach {
            declared: reach(&outcome.declared.tracked),
            final_: reach(&outcome.final_trial.tracked),
        }
    }

    fn longer(self) -> usize {
        self.declared.max(self.final_)
    }

    /// The targets' tracked positions over the longer reach (mm): those of
    /// the trial that went further.
    fn targets(self, outcome: &Outcome) -> &[Vec<[f64; 3]>] {
        if self.final_ >= self.declared {
            &outcome.final_trial.tracked.target_mm
        } else {
            &outcome.declared.tracked.target_mm
        }
    }
}

/// `prepared` with its samples cut to the first `n`, so that the tables
/// and plots end where the trial that went further stopped.
fn up_to(prepared: &Prepared, n: usize) -> Prepared {
    let mut p = prepared.clone();
    p.recording.times_s.truncate(n);
    for track in p.recording.positions_mm.values_mut() {
        track.truncate(n);
    }
    for t in &mut p.targets {
        t.measured_mm.truncate(n);
    }
    for c in &mut p.covariates {
        c.values.truncate(n);
    }
    if let Some(poses) = &mut p.jaw_poses {
        poses.truncate(n);
    }
    p
}

/// `sensors.csv`: per sample, each target's tracked position and the
/// declared and final models' sensor; a trial's columns are blank past
/// the sample where it stopped.
fn sensors_csv(prepared: &Prepared, outcome: &Outcome) -> String {
    let d = &outcome.declared.tracked;
    let f = &outcome.final_trial.tracked;
    let reach = Reach::of(outcome);
    let targets = reach.targets(outcome);
    let mut s = String::from("t_s");
    for t in &prepared.targets {
        for what in ["target", "declared", "final"] {
            for a in ["x", "y", "z"] {
                s.push_str(&format!(",{}_{what}_{a}_mm", t.name));
            }
        }
    }
    s.push('\n');
    for (k, time) in prepared.recording.times_s.iter().enumerate() {
        s.push_str(&format!("{time}"));
        for i in 0..prepared.targets.len() {
            let columns = [
                targets[i].get(k),
                d.model_mm[i].get(k).filter(|_| k < reach.declared),
                f.model_mm[i].get(k).filter(|_| k < reach.final_),
            ];
            for p in columns {
                match p {
                    Some(p) => p.iter().for_each(|c| s.push_str(&format!(",{c:.4}"))),
                    None => s.push_str(",,,"),
                }
            }
        }
        s.push('\n');
    }
    s
}

fn activations_csv(prepared: &Prepared, fin: &Trial) -> String {
    let t = &fin.tracked;
    let dynamics = t.effects.contains(&super::file::Effect::ActivationDynamics);
    let mut s = String::from("t_s,model_t_s");
    for c in &t.controls {
        let unit = if c.is_muscle() {
            if dynamics {
                "excitation"
            } else {
                "activation"
            }
        } else {
            "mm"
        };
        s.push_str(&format!(",{}_{unit}", c.name));
    }
    if dynamics {
        for c in t.controls.iter().filter(|c| c.is_muscle()) {
            s.push_str(&format!(",{}_activation", c.name));
        }
    }
    s.push('\n');
    let reached = reach(t);
    for (k, time) in prepared.recording.times_s.iter().enumerate().take(reached) {
        s.push_str(&format!("{time},{}", t.model_times_s[k]));
        for v in &t.values[k] {
            s.push_str(&format!(",{v:.6}"));
        }
        if dynamics {
            for (c, ctl) in t.controls.iter().enumerate() {
                if ctl.is_muscle() {
                    s.push_str(&format!(",{:.6}", t.activations[k][c]));
                }
            }
        }
        s.push('\n');
    }
    s
}

fn figure(path: PathBuf, panels: &[Panel], panel_height: u32) -> Result<(), TrackError> {
    let tmp = path.with_extension("partial.png");
    plot::write_figure(&tmp, panels, 900, panel_height).map_err(|m| TrackError::Io {
        path: path.clone(),
        message: m,
    })?;
    std::fs::rename(&tmp, &path).map_err(io(&path))
}

/// The figures of a tracking's report: trajectories, residuals against
/// the jaw, activations and mid-sagittal outlines.
fn plots(
    tracking: &Tracking,
    prepared: &Prepared,
    outcome: &Outcome,
    rest: &[[f64; 3]],
    states: &[Vec<[f64; 3]>],
    dir: &Path,
) -> Result<(), TrackError> {
    let declared_label = format!("declared ({})", outcome.declared.label());
    let final_label = format!("final ({})", outcome.final_trial.label());
    let labels = (declared_label.as_str(), final_label.as_str());
    trajectories_figure(prepared, outcome, labels, dir)?;
    residual_vs_jaw_figure(tracking, prepared, outcome, labels, dir)?;
    activations_figure(prepared, outcome, dir)?;
    midsagittal_figure(tracking, prepared, outcome, rest, states, dir)
}

/// One coordinate (`a`: 0 x, 1 y, 2 z) of a track.
fn axis(track: &[[f64; 3]], a: usize) -> Vec<f64> {
    track.iter().map(|p| p[a]).collect()
}

/// `trajectories.png`: each sensor's x and z (mm) against time, measured
/// and as the declared and final models (`labels`) follow it.
fn trajectories_figure(
    prepared: &Prepared,
    outcome: &Outcome,
    (declared_label, final_label): (&str, &str),
    dir: &Path,
) -> Result<(), TrackError> {
    let times = &prepared.recording.times_s;
    let d = &outcome.declared.tracked;
    let f = &outcome.final_trial.tracked;
    let reach = Reach::of(outcome);
    let targets = reach.targets(outcome);
    // Trajectories: each sensor, x and z, each trial to where it stopped.
    let mut data: Vec<(String, Vec<f64>, Vec<f64>, Vec<f64>)> = Vec::new();
    for (i, t) in prepared.targets.iter().enumerate() {
        for (a, name) in [(0, "x"), (2, "z")] {
            data.push((
                format!("{} {name} (mm)", t.name),
                axis(&targets[i][..reach.longer()], a),
                axis(&d.model_mm[i][..reach.declared], a),
                axis(&f.model_mm[i][..reach.final_], a),
            ));
        }
    }
    let panels: Vec<Panel> = data
        .iter()
        .map(|(title, m, dm, fm)| Panel {
            title: title.clone(),
            x_label: "t (s)",
            y_label: "mm",
            series: vec![
                Series {
                    label: "measured",
                    x: &times[..m.len()],
                    y: m,
                    color: plot::BLACK,
                    markers: true,
                },
                Series {
                    label: declared_label,
                    x: &times[..dm.len()],
                    y: dm,
                    color: plot::ORANGE,
                    markers: false,
                },
                Series {
                    label: final_label,
                    x: &times[..fm.len()],
                    y: fm,
                    color: plot::BLUE,
                    markers: false,
                },
            ],
        })
        .collect();
    figure(dir.join("trajectories.png"), &panels, 220)
}

/// `residual_vs_jaw.png`: each sensor's z residual (model - measured, mm)
/// of the declared and final models against the jaw's displacement (its
/// first sensor's z), or against time without jaw sensors.
fn residual_vs_jaw_figure(
    tracking: &Tracking,
    prepared: &Prepared,
    outcome: &Outcome,
    (declared_label, final_label): (&str, &str),
    dir: &Path,
) -> Result<(), TrackError> {
    let times = &prepared.recording.times_s;
    let d = &outcome.declared.tracked;
    let f = &outcome.final_trial.tracked;
    let jaw = tracking.sensors_of(Role::Jaw).next();
    let (x_name, x_values): (String, Vec<f64>) = match jaw {
        Some(s) => {
            let track = &prepared.recording.positions_mm[&s.name];
            (
                format!("{} z displacement (mm)", s.name),
                track.iter().map(|p| p[2] - track[0][2]).collect(),
            )
        }
        None => ("t (s)".into(), times.clone()),
    };
    let mut res: Vec<(String, Vec<f64>, Vec<f64>)> = Vec::new();
    for (i, t) in prepared.targets.iter().enumerate() {
        let r = |tr: &Tracked| -> Vec<f64> {
            (0..reach(tr))
                .map(|k| tr.model_mm[i][k][2] - tr.target_mm[i][k][2])
                .collect()
        };
        res.push((format!("{} z residual (mm)", t.name), r(d), r(f)));
    }
    let panels: Vec<Panel> = res
        .iter()
        .map(|(title, rd, rf)| Panel {
            title: title.clone(),
            x_label: &x_name,
            y_label: "model - measured (mm)",
            series: vec![
                Series {
                    label: declared_label,
                    x: &x_values[..rd.len()],
                    y: rd,
                    color: plot::ORANGE,
                    markers: true,
                },
                Series {
                    label: final_label,
                    x: &x_values[..rf.len()],
                    y: rf,
                    color: plot::BLUE,
                    markers: true,
                },
            ],
        })
        .collect();
    figure(dir.join("residual_vs_jaw.png"), &panels, 220)
}

/// `activations.png`: the final model's muscle activations against time,
/// and the hyoid's translation (mm) where it is a control.
fn activations_figure(
    prepared: &Prepared,
    outcome: &Outcome,
    dir: &Path,
) -> Result<(), TrackError> {
    let f = &outcome.final_trial.tracked;
    let times = &prepared.recording.times_s[..reach(f)];
    let colours = [
        plot::BLUE,
        plot::ORANGE,
        plot::GREEN,
        plot::RED,
        plot::BLACK,
        plot::GREY,
        [140, 86, 75],
        [148, 103, 189],
        [227, 119, 194],
        [188, 189, 34],
        [23, 190, 207],
    ];
    let muscle: Vec<(String, Vec<f64>)> = f
        .controls
        .iter()
        .enumerate()
        .filter(|(_, c)| matches!(c.kind, ControlKind::Muscle { .. }))
        .map(|(c, ctl)| {
            (
                ctl.name.clone(),
                f.activations
                    .iter()
                    .take(times.len())
                    .map(|a| a[c])
                    .collect(),
            )
        })
        .collect();
    let mut panels = vec![Panel {
        title: format!("activations, final model ({})", outcome.final_trial.label()),
        x_label: "t (s)",
        y_label: "activation",
        series: muscle
            .iter()
            .enumerate()
            .map(|(k, (name, v))| Series {
                label: name,
                x: times,
                y: v,
                color: colours[k % colours.len()],
                markers: false,
            })
            .collect(),
    }];
    let hyoid: Vec<(String, Vec<f64>)> = f
        .controls
        .iter()
        .enumerate()
        .filter(|(_, c)| !c.is_muscle())
        .map(|(c, ctl)| {
            let v = f.values.iter().take(times.len()).map(|v| v[c]).collect();
            (ctl.name.clone(), v)
        })
        .collect();
    if !hyoid.is_empty() {
        panels.push(Panel {
            title: "hyoid translation".into(),
            x_label: "t (s)",
            y_label: "mm",
            series: hyoid
                .iter()
                .enumerate()
                .map(|(k, (name, v))| Series {
                    label: name,
                    x: times,
                    y: v,
                    color: colours[k],
                    markers: false,
                })
                .collect(),
        });
    }
    figure(dir.join("activations.png"), &panels, 320)
}

/// The mid-sagittal outline (y = 0) of the mesh at the node positions `x`
/// (m), sampled at 201 points across its x extent, in the recording's
/// frame (mm): upper x and z, lower x and z.
fn sagittal_outline_mm(
    mesh: &crate::mesh::Mesh,
    reg: Registration,
    x: &[[f64; 3]],
) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let o = SagittalOutline::of_mesh(mesh, x, 0.0);
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p[0]), b.max(p[0]))
        });
    let (mut ux, mut uz, mut lx, mut lz) = (vec![], vec![], vec![], vec![]);
    for s in 0..=200 {
        let xs = lo + (hi - lo) * s as f64 / 200.0;
        if let Some(z) = o.upper(xs) {
            let p = reg.to_recording([xs, 0.0, z]);
            ux.push(p[0]);
            uz.push(p[2]);
        }
        if let Some(z) = o.lower(xs) {
            let p = reg.to_recording([xs, 0.0, z]);
            lx.push(p[0]);
            lz.push(p[2]);
        }
    }
    (ux, uz, lx, lz)
}

/// `midsagittal.png`: at a quarter, half, three quarters and the end of
/// the recording, the final model's mid-sagittal outline over the rest
/// outline, with the measured and the model's sensors.
fn midsagittal_figure(
    tracking: &Tracking,
    prepared: &Prepared,
    outcome: &Outcome,
    rest: &[[f64; 3]],
    states: &[Vec<[f64; 3]>],
    dir: &Path,
) -> Result<(), TrackError> {
    let f = &outcome.final_trial.tracked;
    let times = &prepared.recording.times_s[..reach(f)];
    let mesh = &tracking.scenario.mesh;
    let reg = prepared.registration;
    let n = times.len();
    let instants: Vec<usize> = [n / 4, n / 2, 3 * n / 4, n - 1]
        .into_iter()
        .filter(|&k| k < n && k < states.len())
        .collect();
    // A replay that failed before its first picture: the first sample.
    let instants = if instants.is_empty() {
        vec![0]
    } else {
        instants
    };
    let rest_outline = sagittal_outline_mm(mesh, reg, rest);
    let pictures: Vec<_> = instants
        .iter()
        .map(|&k| {
            // A replay that failed before its first sample: the rest shape.
            let o = sagittal_outline_mm(mesh, reg, states.get(k).map_or(rest, |x| x.as_slice()));
            let measured: Vec<[f64; 3]> = (0..prepared.targets.len())
                .map(|i| f.target_mm[i][k])
                .collect();
            let model: Vec<[f64; 3]> = (0..prepared.targets.len())
                .map(|i| f.model_mm[i][k])
                .collect();
            (
                k,
                o,
                measured.iter().map(|p| p[0]).collect::<Vec<f64>>(),
                measured.iter().map(|p| p[2]).collect::<Vec<f64>>(),
                model.iter().map(|p| p[0]).collect::<Vec<f64>>(),
                model.iter().map(|p| p[2]).collect::<Vec<f64>>(),
            )
        })
        .collect();
    let panels: Vec<Panel> = pictures
        .iter()
        .map(|(k, o, mx, mz, px, pz)| Panel {
            title: format!(
                "mid-sagittal outline at t = {:.2} s ({}), recording frame",
                times[*k],
                outcome.final_trial.label()
            ),
            x_label: "x (mm, forward)",
            y_label: "z (mm)",
            series: vec![
                Series {
                    label: "rest",
                    x: &rest_outline.0,
                    y: &rest_outline.1,
                    color: plot::GREY,
                    markers: false,
                },
                Series {
                    label: "",
                    x: &rest_outline.2,
                    y: &rest_outline.3,
                    color: plot::GREY,
                    markers: false,
                },
                Series {
                    label: "model",
                    x: &o.0,
                    y: &o.1,
                    color: plot::BLUE,
                    markers: false,
                },
                Series {
                    label: "",
                    x: &o.2,
                    y: &o.3,
                    color: plot::BLUE,
                    markers: false,
                },
                Series {
                    label: "measured sensors",
                    x: mx,
                    y: mz,
                    color: plot::BLACK,
                    markers: true,
                },
                Series {
                    label: "model sensors",
                    x: px,
                    y: pz,
                    color: plot::RED,
                    markers: true,
                },
            ],
        })
        .collect();
    figure(dir.join("midsagittal.png"), &panels, 360)
}

fn errors_table(s: &mut String, d: &Errors, f: &Errors, dh: Option<&Errors>, fh: Option<&Errors>) {
    s.push_str("| sensor | declared RMS (mm) | declared max (mm) | final RMS (mm) | final max (mm) | held out, declared (mm) | held out, final (mm) |\n");
    s.push_str("|---|---|---|---|---|---|---|\n");
    let held = |h: Option<&Errors>, i: usize| {
        h.map(|h| format!("{:.2}", h.sensors[i].rmse_mm))
            .unwrap_or_else(|| "-".into())
    };
    for (i, (a, b)) in d.sensors.iter().zip(&f.sensors).enumerate() {
        s.push_str(&format!(
            "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} |\n",
            a.name,
            a.rmse_mm,
            a.max_mm,
            b.rmse_mm,
            b.max_mm,
            held(dh, i),
            held(fh, i)
        ));
    }
    s.push_str(&format!(
        "| all | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} |\n\n",
        d.rmse_mm,
        d.max_mm,
        f.rmse_mm,
        f.max_mm,
        dh.map(|h| format!("{:.2}", h.rmse_mm))
            .unwrap_or_else(|| "-".into()),
        fh.map(|h| format!("{:.2}", h.rmse_mm))
            .unwrap_or_else(|| "-".into()),
    ));
}

fn analysis_md(s: &mut String, title: &str, a: &Analysis) {
    s.push_str(&format!("### {title}\n\n"));
    s.push_str(&format!(
        "- consistent with noise: **{}**\n",
        if a.consistent_with_noise { "yes" } else { "no" }
    ));
    if let (Some(c), Some(t)) = (a.chi2, a.chi2_threshold) {
        s.push_str(&format!(
            "- chi^2 = {c:.0} for {} components (1 % point {t:.0})\n",
            a.n
        ));
    }
    s.push_str(&format!(
        "- runs: {} (z = {:.1}); lag-1 autocorrelation {:.2} (threshold {:.2})\n",
        a.runs, a.runs_z, a.lag1_autocorrelation, a.lag1_threshold
    ));
    s.push_str("- strongest correlations:\n");
    for st in a.structure.iter().take(5) {
        s.push_str(&format!(
            "  - {}: {:.2} ({} {})\n",
            st.quantity, st.correlation, st.sensor, st.axis
        ));
    }
    s.push('\n');
}

fn markdown(
    tracking: &Tracking,
    prepared: &Prepared,
    outcome: &Outcome,
    deviation: f64,
    replay_failure: Option<&str>,
) -> String {
    let d = &outcome.declared;
    let f = &outcome.final_trial;
    let mut s = format!("# Tracking report: {}\n\n", tracking.file);
    recording_md(&mut s, tracking, prepared);
    s.push_str("\n## Story\n\n");
    for line in &outcome.story {
        s.push_str(&format!("- {line}\n"));
    }
    registration_md(&mut s, prepared);
    if let Some(fit) = &f.placement {
        placement_md(
            &mut s,
            prepared,
            fit,
            super::select::folds_run(tracking, prepared),
        );
    }
    errors_md(&mut s, tracking, d, f);
    s.push_str("## Residual\n\n");
    analysis_md(
        &mut s,
        &format!("Declared model ({})", d.label()),
        &d.analysis,
    );
    analysis_md(&mut s, &format!("Final model ({})", f.label()), &f.analysis);
    candidates_md(&mut s, outcome);
    runs_md(&mut s, tracking, outcome, deviation, replay_failure);
    s.push_str("\n## Plots\n\n");
    for p in PLOTS {
        s.push_str(&format!("![{p}]({p})\n\n"));
    }
    s
}

/// The recording's line (samples, times, target sensors, kind of
/// targets) and the gaps filled in it.
fn recording_md(s: &mut String, tracking: &Tracking, prepared: &Prepared) {
    let rec = &prepared.recording;
    s.push_str(&format!(
        "Recording `{}`: {} samples from {:.3} to {:.3} s; {} target sensors; targets are {}.\n\n",
        tracking.recording_file.display(),
        rec.times_s.len(),
        rec.times_s[0],
        rec.times_s.last().expect("samples"),
        prepared.targets.len(),
        match tracking.targets {
            TargetKind::Displacement => "displacements from the first sample",
            TargetKind::Position => "registered positions",
        }
    ));
    for g in &prepared.filled {
        s.push_str(&format!(
            "- gap of {} samples in {} ({:.3} to {:.3} s) filled by linear interpolation\n",
            g.samples, g.sensor, g.from_s, g.to_s
        ));
    }
}

/// The registration: the upper incisor, the scale and the table of the
/// sensors' attachment points (m) and distances (mm).
fn registration_md(s: &mut String, prepared: &Prepared) {
    s.push_str("\n## Registration\n\n");
    s.push_str(&format!(
        "Upper incisor at ({:.4}, {:.4}, {:.4}) m, scale {}.\n\n",
        prepared.registration.incisor_m[0],
        prepared.registration.incisor_m[1],
        prepared.registration.incisor_m[2],
        prepared.registration.scale
    ));
    if let Some(r) = prepared.jaw_rest.filter(|r| r.rest == JawRest::Closest) {
        s.push_str(&format!(
            "The model's rest mandible is the jaw's most closed sample (t = {:.2} s); the `jaw` effect opens it to the first sample's pose ({:.2} deg about the hinge, {:+.2} mm forward, {:+.2} mm up) while the tongue settles.\n\n",
            r.time_s,
            r.first_pose.theta_rad.to_degrees(),
            r.first_pose.dx_mm,
            r.first_pose.dz_mm
        ));
    }
    s.push_str("| sensor | attached at (m) | distance (mm) |\n|---|---|---|\n");
    for p in &prepared.placements {
        s.push_str(&format!(
            "| {} | ({:.4}, {:.4}, {:.4}){} | {:.2} |\n",
            p.name,
            p.attached_m[0],
            p.attached_m[1],
            p.attached_m[2],
            if p.given { " given" } else { "" },
            p.distance_mm
        ));
    }
}

/// The `attachment` effect's placement of the final model: the offset,
/// each sensor's new point (as `attach_m` would give it) and, when the
/// tracking ran `folds`, the folds' offsets.
fn placement_md(s: &mut String, prepared: &Prepared, fit: &super::placement::Fit, folds: bool) {
    let folds_line = if folds {
        " Each fold predicted its sensor at the offset fitted without it: of the offsets searched, the one whose tracking fitted the other sensors best."
    } else {
        ""
    };
    let searched: Vec<String> = fit
        .searched
        .iter()
        .map(|t| {
            format!(
                "{:+.0} mm: {:.2} mm{}",
                t.offset_mm,
                t.rmse_mm,
                if t.reached_end { "" } else { " (stopped)" }
            )
        })
        .collect();
    s.push_str(&format!(
        "\nThe `attachment` effect moved the target sensors' points {:+.1} mm forward before attaching them again to the upper surface; a tracking file that declares them there gives each `[[sensor]]` the `attach_m` below. The offset was found by tracking at {} offsets, in the order of the search, each with its in-sample RMS error: {}.{folds_line}\n\n",
        fit.offset_mm[0],
        fit.searched.len(),
        searched.join("; "),
    ));
    s.push_str("| sensor | attach_m | moved (mm) | its fold's offset (mm) |\n|---|---|---|---|\n");
    let moved_m = fit.moved_m(&prepared.targets);
    for (i, t) in prepared.targets.iter().enumerate() {
        let a = fit.attachments[i].point_m;
        let moved = moved_m[i];
        let o = fit.held_out_offsets_mm[i];
        let fold = if folds {
            format!("{:+.0}", o[0])
        } else {
            "-".into()
        };
        s.push_str(&format!(
            "| {} | [{:.4}, {:.4}, {:.4}] | {:.1} | {fold} |\n",
            t.name,
            a[0],
            a[1],
            a[2],
            moved * 1e3,
        ));
    }
}

/// The errors of the declared model `d` and the final one `f`, and the
/// RMS error (mm) of the declared noise alone.
fn errors_md(s: &mut String, tracking: &Tracking, d: &Trial, f: &Trial) {
    s.push_str(&format!(
        "\n## Errors: declared ({}) and final ({})\n\n",
        d.label(),
        f.label()
    ));
    errors_table(
        s,
        &d.errors,
        &f.errors,
        d.held_out.as_ref(),
        f.held_out.as_ref(),
    );
    if let Some(n) = d.analysis.noise_rmse_mm {
        s.push_str(&format!(
            "The declared noise alone gives {n:.2} mm RMS (sigma sqrt(3), sigma = {} mm per axis).\n\n",
            tracking.recording.noise_mm.unwrap_or(0.0)
        ));
    }
}

/// The table of the candidates tried, round by round, and the effects
/// selected.
fn candidates_md(s: &mut String, outcome: &Outcome) {
    s.push_str("## Candidates\n\n| round | candidate | effects | RMS (mm) | held out (mm) | kept |\n|---|---|---|---|---|---|\n");
    for t in &outcome.tried {
        s.push_str(&format!(
            "| {} | {} | {} | {:.2} | {} | {} |\n",
            t.round,
            t.candidate.name(),
            t.trial.label(),
            t.trial.errors.rmse_mm,
            t.trial
                .held_out
                .as_ref()
                .map(|h| format!("{:.2}", h.rmse_mm))
                .unwrap_or_else(|| "-".into()),
            if t.kept { "yes" } else { "no" }
        ));
    }
    s.push_str(&format!(
        "\nSelected: {}.\n\n",
        if outcome.selected.is_empty() {
            "none".to_string()
        } else {
            outcome
                .selected
                .iter()
                .map(|e| e.name())
                .collect::<Vec<_>>()
                .join(", ")
        }
    ));
}

/// The table of each tracking's windows, runs, wall time and largest
/// element strain, the strain guard's settings, and how
/// far the replay from rest moved from the tracking (or why it failed).
fn runs_md(
    s: &mut String,
    tracking: &Tracking,
    outcome: &Outcome,
    deviation: f64,
    replay_failure: Option<&str>,
) {
    let d = &outcome.declared;
    s.push_str(
        "## Runs\n\n| model | windows | forward runs per window | wall (s) | largest element strain | windows guarded |\n|---|---|---|---|---|---|\n",
    );
    for t in std::iter::once(d).chain(outcome.tried.iter().map(|t| &t.trial)) {
        s.push_str(&format!(
            "| {} | {} | {} | {:.1} | {:.2} | {} |\n",
            t.label(),
            t.tracked.windows,
            t.tracked.runs_per_window,
            t.tracked.wall_s,
            t.tracked.largest_strain,
            t.tracked.guarded_windows
        ));
    }
    s.push_str(&format!(
        "\nThe strain guard holds each element's von Mises strain near {:.2} (`strain_limit`; weight {} mm per unit of strain, `strain_weight_mm`).\n",
        tracking.track.strain_limit, tracking.track.strain_weight_mm
    ));
    match replay_failure {
        None => s.push_str(&format!(
            "\nThe replay scenario (`replay.toml`) run from rest moves the sensor points within {deviation:.2e} mm of the tracked ones.\n"
        )),
        Some(why) => s.push_str(&format!(
            "\nThe replay scenario (`replay.toml`) run from rest failed: {why}. The mid-sagittal pictures show only the instants it reached.\n"
        )),
    }
}
