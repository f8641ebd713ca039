//! A tracking's result as a scenario: the tracking file's scenario tables,
//! each free muscle's found activation as a piecewise `[[activation]]`,
//! and the jaw's and the hyoid's paths as `[[boundary.prescribed]]` paths
//! read from CSV files beside it. `glossa simulate replay.toml` runs it and
//! moves the sensor points as the tracking did.
//!
//! With `activation_dynamics` the curves written are the activations the
//! law made of the found excitations (the excitations are in
//! activations.csv), so the replay has no `[activation_dynamics]` table.
//! With `active_stiffening` its `[muscle]` table has the stiffness ratio
//! the tracking took.

use super::controls::ControlKind;
use super::effects;
use super::file::{Effect, Tracking};
use super::inverse::Tracked;
use super::prepare::Prepared;
use super::TrackError;
use crate::backend::cpu::Simulation;
use crate::model::boundary::RigidTrajectory;
use crate::model::Model;
use crate::terms::activation::ActivationCurve;
use std::path::Path;

/// The tracked model with its found activations and paths.
pub fn model(
    tracking: &Tracking,
    prepared: &Prepared,
    tracked: &Tracked,
) -> Result<Model, TrackError> {
    let setup = effects::setup(tracking, &tracked.effects, prepared.jaw_path.as_ref())?;
    let mut model = setup.model;
    if model.time_step.fixed_dt_s.is_none() {
        model.time_step.initial_dt_s = Some(tracked.initial_dt_s);
    }
    for (ch, curve) in model.channels.iter_mut().zip(&tracked.channel_curves) {
        ch.curves = vec![curve.clone()];
    }
    if let (Some(k), Some(path)) = (setup.hyoid_motion, &tracked.hyoid_path) {
        model
            .set_trajectory(k, path.clone())
            .map_err(|e| TrackError::Run {
                context: "the hyoid's path".into(),
                source: e,
            })?;
    }
    Ok(model)
}

/// The node positions of `model` run from rest to each of `times_s`
/// (stopping at every sample time, as the tracking did), m.
pub fn positions_at(model: Model, times_s: &[f64]) -> Result<Vec<Vec<[f64; 3]>>, TrackError> {
    match positions_until_failure(model, times_s) {
        (out, None) => Ok(out),
        (_, Some(e)) => Err(e),
    }
}

/// [`positions_at`] that keeps what it reached: the positions at the
/// sample times before a failure, and the failure.
pub fn positions_until_failure(
    model: Model,
    times_s: &[f64],
) -> (Vec<Vec<[f64; 3]>>, Option<TrackError>) {
    let mut sim = match Simulation::new(model) {
        Ok(sim) => sim,
        Err(e) => {
            return (
                vec![],
                Some(TrackError::Run {
                    context: "starting the replay".into(),
                    source: e,
                }),
            )
        }
    };
    let mut out = Vec::with_capacity(times_s.len());
    for &t in times_s {
        if let Err(e) = sim.advance_to(t) {
            let failure = TrackError::Run {
                context: format!("the replay at t = {t:.3} s"),
                source: e,
            };
            return (out, Some(failure));
        }
        out.push(sim.positions());
    }
    (out, None)
}

fn csv_path(path: &RigidTrajectory) -> String {
    let mut s = String::from("t_s,rx_rad,ry_rad,rz_rad,dx_m,dy_m,dz_m\n");
    for k in 0..path.times_s.len() {
        let r = path.rotation_rad[k];
        let d = path.translation_m[k];
        s.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            path.times_s[k], r[0], r[1], r[2], d[0], d[1], d[2]
        ));
    }
    s
}

/// Writes `text` to `path` atomically (a temporary file renamed into place).
fn write(path: &Path, text: &str) -> Result<(), TrackError> {
    super::report::put(path, text.as_bytes())
}

/// Writes `dir/replay.toml` (and `jaw.csv`, `hyoid.csv` for the paths).
pub fn write_scenario(
    tracking: &Tracking,
    tracked: &Tracked,
    dir: &Path,
) -> Result<(), TrackError> {
    let mut t = tracking.scenario_table.clone();
    t.remove("activation_dynamics");
    if tracked.effects.contains(&Effect::ActiveStiffening) {
        let muscle = t
            .entry("muscle")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let toml::Value::Table(m) = muscle {
            m.insert(
                "active_stiffness_ratio".into(),
                toml::Value::Float(effects::stiffness_ratio(tracking)),
            );
        }
    }
    set_duration_and_output(&mut t, tracked);
    t.insert(
        "activation".into(),
        toml::Value::Array(activation_entries(tracked)),
    );
    prescribe_paths(&mut t, tracking, tracked, dir)?;
    let body = toml::to_string(&t).map_err(|e| TrackError::Io {
        path: dir.join("replay.toml"),
        message: e.to_string(),
    })?;
    let header = scenario_header(tracking, tracked);
    write(&dir.join("replay.toml"), &(header + &body))
}

/// Sets the scenario's `solver.duration_s` to the last tracked instant,
/// its first step to the tracking's (`solver.time_step.initial_dt_s`,
/// unless the step is fixed) and its `[output]` to `replay/`, a frame per
/// tracked sample.
fn set_duration_and_output(t: &mut toml::Table, tracked: &Tracked) {
    let duration = *tracked.model_times_s.last().expect("samples");
    let solver = t
        .entry("solver")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let toml::Value::Table(s) = solver {
        s.insert("duration_s".into(), toml::Value::Float(duration));
        let step = s
            .entry("time_step")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let toml::Value::Table(step) = step {
            if !step.contains_key("fixed_dt_s") {
                step.insert(
                    "initial_dt_s".into(),
                    toml::Value::Float(tracked.initial_dt_s),
                );
            }
        }
    }
    let interval = if tracked.model_times_s.len() > 1 {
        tracked.model_times_s[1] - tracked.model_times_s[0]
    } else {
        duration
    };
    let mut output = toml::Table::new();
    output.insert("dir".into(), toml::Value::String("replay".into()));
    output.insert("frame_interval_s".into(), toml::Value::Float(interval));
    t.insert("output".into(), toml::Value::Table(output));
}

/// The scenario's `[[activation]]` entries: each free muscle's found
/// activation, piecewise linear.
fn activation_entries(tracked: &Tracked) -> Vec<toml::Value> {
    let mut activations = Vec::new();
    for control in &tracked.controls {
        if let ControlKind::Muscle { channels } = &control.kind {
            let Some(ActivationCurve::Piecewise { points }) =
                channels.first().map(|&k| &tracked.channel_curves[k])
            else {
                continue;
            };
            let mut e = toml::Table::new();
            e.insert("muscle".into(), toml::Value::String(control.name.clone()));
            e.insert("kind".into(), toml::Value::String("piecewise".into()));
            e.insert(
                "points".into(),
                toml::Value::Array(
                    points
                        .iter()
                        .map(|p| {
                            toml::Value::Array(vec![
                                toml::Value::Float(p[0]),
                                toml::Value::Float(p[1]),
                            ])
                        })
                        .collect(),
                ),
            );
            activations.push(toml::Value::Table(e));
        }
    }
    activations
}

/// A `[[boundary.prescribed]]` entry: the node set `set` moves by the
/// path of poses in `csv` about `centre`, and the `obstacles` with it.
fn prescribed_entry(set: &str, centre: [f64; 3], csv: &str, obstacles: &[String]) -> toml::Value {
    let mut e = toml::Table::new();
    e.insert("set".into(), toml::Value::String(set.into()));
    e.insert("components".into(), toml::Value::String("xyz".into()));
    e.insert(
        "centre_m".into(),
        toml::Value::Array(centre.iter().map(|c| toml::Value::Float(*c)).collect()),
    );
    e.insert("trajectory_csv".into(), toml::Value::String(csv.into()));
    if !obstacles.is_empty() {
        e.insert(
            "obstacles".into(),
            toml::Value::Array(
                obstacles
                    .iter()
                    .map(|o| toml::Value::String(o.clone()))
                    .collect(),
            ),
        );
    }
    toml::Value::Table(e)
}

/// Writes `jaw.csv` and `hyoid.csv` for the tracked paths into `dir` and
/// adds their sets to the scenario's `[[boundary.prescribed]]` entries.
fn prescribe_paths(
    t: &mut toml::Table,
    tracking: &Tracking,
    tracked: &Tracked,
    dir: &Path,
) -> Result<(), TrackError> {
    let mut prescribed: Vec<toml::Value> = match t
        .get("boundary")
        .and_then(|b| b.get("prescribed"))
        .and_then(|p| p.as_array())
    {
        Some(a) => a.clone(),
        None => vec![],
    };
    if let Some(path) = &tracked.jaw_path {
        write(&dir.join("jaw.csv"), &csv_path(path))?;
        for (i, set) in tracking.jaw_sets.iter().enumerate() {
            let obstacles = if i == 0 {
                tracking.jaw_obstacles.clone()
            } else {
                vec![]
            };
            prescribed.push(prescribed_entry(set, path.centre_m, "jaw.csv", &obstacles));
        }
    }
    if let Some(path) = &tracked.hyoid_path {
        write(&dir.join("hyoid.csv"), &csv_path(path))?;
        prescribed.push(prescribed_entry(
            &tracking.hyoid_set,
            path.centre_m,
            "hyoid.csv",
            &[],
        ));
    }
    if !prescribed.is_empty() {
        let boundary = t
            .entry("boundary")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let toml::Value::Table(b) = boundary {
            b.insert("prescribed".into(), toml::Value::Array(prescribed));
        }
    }
    Ok(())
}

/// The comment at the head of `replay.toml`: the tracking and the effects
/// it found, and how to run it.
fn scenario_header(tracking: &Tracking, tracked: &Tracked) -> String {
    format!(
        "# The activations `glossa track {}` found (effects: {}), as a scenario:\n\
         # `glossa simulate replay.toml` moves the sensor points as the tracking did.\n\n",
        tracking.file,
        if tracked.effects.is_empty() {
            "none".to_string()
        } else {
            tracked
                .effects
                .iter()
                .map(|e| e.name())
                .collect::<Vec<_>>()
                .join(", ")
        }
    )
}
