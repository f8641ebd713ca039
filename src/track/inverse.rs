//! The inverse: window by window over the recording, the controls
//! ([`super::controls`]) that move the model's sensor points as the
//! measured sensors moved.
//!
//! Each window runs from the committed state at its start t0 to its last
//! sample t1 (two samples by default, 20 ms at 100 Hz). Over it, a muscle's
//! activation goes linearly from its value at t0 to the window's unknown
//! value at t1 (with `activation_dynamics`, the unknown is the excitation,
//! held over the window, and the activation follows the first-order law
//! from its value at t0), and the hyoid seat's translation likewise. With
//! x_prev the last window's controls:
//!
//! 1. one batch of forward runs from the state at t0: the nominal pattern
//!    (x = x_prev, the warm start) and one per control with that control
//!    moved by its perturbation delta_j (down where up would leave its
//!    bounds); the sensor points at the window's samples give the residual
//!    r0 = y(x_prev) - target and the sensitivities
//!    J[:, j] = (y(x_prev + delta_j e_j) - y(x_prev)) / delta_j, in mm;
//! 2. the bounded least squares of [`super::qp`]: the new x in its bounds
//!    minimising |r0 + J (x - x_prev)|^2 plus the size and change weights;
//! 3. the committing run with x from t0 to t1, whose state starts the
//!    next window.
//!
//! Forward runs per window: 1 + n (the batch) + 1 (the commit), n the
//! controls; the batch's runs are independent and spread over the thread
//! pool.
//!
//! # Held-out folds
//!
//! With two or more target sensors, a fold per target runs beside the
//! tracking: it tracks the other targets only and predicts its own, from
//! its own state and activations. A fold's windows take their
//! sensitivities from the main tracking's batch (the rows of its sensors;
//! the fold's state differs from the main one by the held-out sensor's
//! pull only) and run their own nominal and committing runs, so that the
//! held-out sensor's predicted path is a true forward run of the fold's
//! activations: 2 more runs per window and fold.

use super::controls::{self, Control, ControlKind};
use super::effects::Setup;
use super::file::{Effect, TargetKind, Tracking};
use super::qp;
use super::registration::{Attachment, Registration};
use super::TrackError;
use crate::backend::cpu::Simulation;
use crate::model::boundary::RigidTrajectory;
use crate::model::SolverError;
use crate::terms::activation::dynamics::KNOT_SPACING_S;
use crate::terms::activation::ActivationCurve;
use rayon::prelude::*;

/// A target sensor: where it sits on the model, what it measured.
#[derive(Clone, Debug)]
pub struct Target {
    pub name: String,
    pub attachment: Attachment,
    /// Its measured positions at the samples, mm, recording frame.
    pub measured_mm: Vec<[f64; 3]>,
}

/// What one tracking needs beside the model.
pub struct Input<'a> {
    pub tracking: &'a Tracking,
    pub registration: Registration,
    /// The samples' times, s (the recording's clock).
    pub times_s: &'a [f64],
    pub targets: &'a [Target],
    /// Run the leave-one-target-out folds.
    pub folds: bool,
}

/// A tracking's result.
#[derive(Clone, Debug)]
pub struct Tracked {
    pub effects: Vec<Effect>,
    pub controls: Vec<Control>,
    /// Each sample's time in the model's clock, s (the first sample at
    /// `settle_s`).
    pub model_times_s: Vec<f64>,
    /// Each sample's control values (the first sample: at rest).
    pub values: Vec<Vec<f64>>,
    /// Each sample's activation of each muscle control (equal to its value
    /// without `activation_dynamics`; NaN for the hyoid's).
    pub activations: Vec<Vec<f64>>,
    /// Each channel's activation curve over the whole run, for the replay.
    pub channel_curves: Vec<ActivationCurve>,
    /// The hyoid's path, with the `hyoid` effect.
    pub hyoid_path: Option<RigidTrajectory>,
    /// The jaw's path, with the `jaw` effect.
    pub jaw_path: Option<RigidTrajectory>,
    /// Each target's model position at the samples, mm, recording frame.
    pub model_mm: Vec<Vec<[f64; 3]>>,
    /// Each target's tracked position at the samples, mm (the measured
    /// displacement added to the model's first position, or the measured
    /// position).
    pub target_mm: Vec<Vec<[f64; 3]>>,
    /// Each target's position predicted by its fold (tracking the others).
    pub held_out_mm: Option<Vec<Vec<[f64; 3]>>>,
    /// Why folds stopped, if any did (their targets have no prediction).
    pub fold_failures: Vec<String>,
    pub windows: usize,
    /// Forward runs per window, folds included.
    pub runs_per_window: usize,
    /// Perturbed runs that failed (their control kept for that window).
    pub perturbation_failures: usize,
    /// Windows whose committing run failed and that kept the last
    /// window's activations instead.
    pub commit_fallbacks: usize,
    /// Why the tracking stopped before the recording's end, if it did (its
    /// arrays then end at the last window it finished).
    pub stopped: Option<String>,
    pub wall_s: f64,
}

/// A state the windows continue from: the simulation and the controls in
/// force at its time.
#[derive(Clone)]
struct Branch {
    sim: Simulation,
    /// The controls' values at the state's time.
    x: Vec<f64>,
    /// Each control's activation at the state's time (muscles; the hyoid's
    /// is its translation).
    activation: Vec<f64>,
    /// The hyoid's path so far.
    hyoid: Option<RigidTrajectory>,
}

/// One window's run of one pattern: the branch at t1, the targets'
/// positions (mm) at each of the window's samples, and each control's
/// activation knots over the window.
struct WindowRun {
    branch: Branch,
    positions: Vec<Vec<[f64; 3]>>,
    /// The targets' velocities at t1, mm/s.
    velocities: Vec<[f64; 3]>,
    knots: Vec<Vec<[f64; 2]>>,
}

impl WindowRun {
    /// What the least squares matches: the positions at the window's
    /// samples, then the velocities at its end times `velocity_weight_s`
    /// (mm).
    fn observed(&self, velocity_weight_s: f64) -> Vec<Vec<[f64; 3]>> {
        let mut out = self.positions.clone();
        out.push(
            self.velocities
                .iter()
                .map(|v| v.map(|c| c * velocity_weight_s))
                .collect(),
        );
        out
    }
}

/// The targets' positions in the recording's frame, mm.
fn sensor_positions(sim: &Simulation, targets: &[Target], reg: &Registration) -> Vec<[f64; 3]> {
    targets
        .iter()
        .map(|t| {
            let d = t.attachment.displacement(&sim.state.u);
            let p = t.attachment.point_m;
            reg.to_recording([p[0] + d[0], p[1] + d[1], p[2] + d[2]])
        })
        .collect()
}

/// The targets' velocities in the recording's frame, mm/s.
fn sensor_velocities(sim: &Simulation, targets: &[Target], reg: &Registration) -> Vec<[f64; 3]> {
    let s = 1e3 / reg.scale;
    targets
        .iter()
        .map(|t| t.attachment.displacement(&sim.state.v).map(|c| c * s))
        .collect()
}

/// Drives `b` from its time t0 over the samples `sample_times` (model
/// clock) with the controls `x`, then on over the samples `ahead` with the
/// controls held (the lookahead: the branch returned is then past t1, for
/// its observations only).
#[allow(clippy::too_many_arguments)]
fn run_window(
    setup: &Setup,
    controls: &[Control],
    mut b: Branch,
    x: &[f64],
    sample_times: &[f64],
    ahead: &[f64],
    targets: &[Target],
    reg: &Registration,
) -> Result<WindowRun, SolverError> {
    let t0 = b.sim.state.time;
    let t1 = *sample_times.last().expect("a window has a sample");
    let mut knots = Vec::with_capacity(controls.len());
    for (c, control) in controls.iter().enumerate() {
        let a0 = b.activation[c];
        let points = match (&control.kind, &setup.dynamics) {
            (ControlKind::Muscle { .. }, Some(law)) => {
                let n = ((t1 - t0) / KNOT_SPACING_S).ceil().max(1.0) as usize;
                let h = (t1 - t0) / n as f64;
                let mut a = a0;
                let mut p = vec![[t0, a0]];
                for i in 1..=n {
                    a = law.advance(a, x[c], h);
                    p.push([if i == n { t1 } else { t0 + i as f64 * h }, a]);
                }
                p
            }
            _ => vec![[t0, a0], [t1, x[c]]],
        };
        match &control.kind {
            ControlKind::Muscle { channels } => {
                for &k in channels {
                    b.sim.model.channels[k].curves = vec![ActivationCurve::Piecewise {
                        points: points.clone(),
                    }];
                }
            }
            ControlKind::Hyoid { .. } => {}
        }
        b.activation[c] = points.last().expect("a knot")[1];
        knots.push(points);
    }
    if let (Some(k), Some(path)) = (setup.hyoid_motion, b.hyoid.as_mut()) {
        let h0 = controls::hyoid_mm(controls, &b.x);
        let h1 = controls::hyoid_mm(controls, x);
        if *path.times_s.last().expect("a knot") < t0 {
            path.times_s.push(t0);
            path.rotation_rad.push([0.0; 3]);
            path.translation_m.push([h0[0] * 1e-3, 0.0, h0[1] * 1e-3]);
        }
        path.times_s.push(t1);
        path.rotation_rad.push([0.0; 3]);
        path.translation_m.push([h1[0] * 1e-3, 0.0, h1[1] * 1e-3]);
        b.sim.model.set_trajectory(k, path.clone())?;
    }
    let mut positions = Vec::with_capacity(sample_times.len());
    for &t in sample_times {
        b.sim.advance_to(t)?;
        positions.push(sensor_positions(&b.sim, targets, reg));
    }
    b.x = x.to_vec();
    let velocities = sensor_velocities(&b.sim, targets, reg);
    if let (Some(law), Some(&t_end)) = (&setup.dynamics, ahead.last()) {
        // The activations go on following the held excitations.
        for (c, control) in controls.iter().enumerate() {
            if let ControlKind::Muscle { channels } = &control.kind {
                let mut points = knots[c].clone();
                let n = ((t_end - t1) / KNOT_SPACING_S).ceil().max(1.0) as usize;
                let h = (t_end - t1) / n as f64;
                let mut a = b.activation[c];
                for i in 1..=n {
                    a = law.advance(a, x[c], h);
                    points.push([t1 + i as f64 * h, a]);
                }
                for &k in channels {
                    b.sim.model.channels[k].curves = vec![ActivationCurve::Piecewise {
                        points: points.clone(),
                    }];
                }
            }
        }
    }
    for &t in ahead {
        b.sim.advance_to(t)?;
        positions.push(sensor_positions(&b.sim, targets, reg));
    }
    Ok(WindowRun {
        velocities,
        branch: b,
        positions,
        knots,
    })
}

/// The samples each window covers: `per` samples per window after the
/// first sample (the last window may be shorter).
fn windows(n_samples: usize, per: usize) -> Vec<std::ops::RangeInclusive<usize>> {
    let mut out = Vec::new();
    let mut k = 1;
    while k < n_samples {
        let end = (k + per - 1).min(n_samples - 1);
        out.push(k..=end);
        k = end + 1;
    }
    out
}

/// The number of samples per window of `window_s` for the samples at
/// `times_s`; the message says why it is refused.
pub fn samples_per_window(times_s: &[f64], window_s: f64) -> Result<usize, String> {
    let mut steps: Vec<f64> = times_s.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let dt = steps[steps.len() / 2];
    let per = (window_s / dt).round();
    if per < 1.0 || (per * dt - window_s).abs() > 0.01 * dt {
        return Err(format!(
            "tracking.window_s = {window_s} s is not a multiple of the recording's sampling interval ({dt} s)"
        ));
    }
    Ok(per as usize)
}

/// The rows of a window's least squares for the targets `rows_of`:
/// residual observed - wanted and sensitivities (mm), from the nominal
/// run's observations, the perturbed runs' (with their steps) and the
/// window's wanted observations (per entry, per target).
fn rows(
    nominal: &[Vec<[f64; 3]>],
    perturbed: &[Option<(Vec<Vec<[f64; 3]>>, f64)>],
    wanted: &[Vec<[f64; 3]>],
    rows_of: &[usize],
) -> (Vec<f64>, Vec<Vec<f64>>) {
    let mut r0 = Vec::new();
    let mut jac = Vec::new();
    for (e, want) in wanted.iter().enumerate() {
        for &i in rows_of {
            for a in 0..3 {
                let y0 = nominal[e][i][a];
                r0.push(y0 - want[i][a]);
                jac.push(
                    perturbed
                        .iter()
                        .map(|p| match p {
                            Some((y, delta)) => (y[e][i][a] - y0) / delta,
                            None => 0.0,
                        })
                        .collect(),
                );
            }
        }
    }
    (r0, jac)
}

/// What a job of a window's batch is for.
#[derive(Clone, Copy)]
enum Job {
    Nominal,
    Perturbed(usize),
    FoldNominal(usize),
}

/// Tracks the recording with the model of `setup`; `progress` hears each
/// finished window (done, total).
pub fn track(
    input: &Input,
    setup: &Setup,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Tracked, TrackError> {
    let started = std::time::Instant::now();
    let tr = input.tracking;
    let p = &tr.track;
    let file_err = |message: String| TrackError::File {
        file: tr.file.clone(),
        message,
    };
    let hyoid_max = setup.hyoid_motion.map(|_| tr.hyoid.max_mm);
    let controls = controls::controls(&setup.model, &tr.muscles, p.paired, hyoid_max)
        .map_err(|m| file_err(format!("tracking.muscles: {m}")))?;
    let n = controls.len();
    let times = input.times_s;
    let mut model_times: Vec<f64> = times.iter().map(|t| p.settle_s + (t - times[0])).collect();
    let per = samples_per_window(times, p.window_s).map_err(file_err)?;
    let windows = windows(times.len(), per);
    let run_err = |context: String| move |source: SolverError| TrackError::Run { context, source };
    let effects_named = setup
        .effects
        .iter()
        .map(|e| e.name())
        .collect::<Vec<_>>()
        .join(", ");
    let mut sim = Simulation::new(setup.model.clone()).map_err(run_err(format!(
        "starting the model with effects [{effects_named}]"
    )))?;
    if p.settle_s > 0.0 {
        sim.advance_to(p.settle_s)
            .map_err(run_err("settling before the first sample".into()))?;
    }
    let targets = input.targets;
    let reg = &input.registration;
    let first = sensor_positions(&sim, targets, reg);
    let mut target_mm: Vec<Vec<[f64; 3]>> = targets
        .iter()
        .enumerate()
        .map(|(i, t)| match tr.targets {
            TargetKind::Displacement => t
                .measured_mm
                .iter()
                .map(|m| {
                    let m0 = reference_mm(&t.measured_mm, times, tr.registration.reference_s);
                    [
                        first[i][0] + m[0] - m0[0],
                        first[i][1] + m[1] - m0[1],
                        first[i][2] + m[2] - m0[2],
                    ]
                })
                .collect(),
            TargetKind::Position => t.measured_mm.clone(),
        })
        .collect();
    let vw = p.velocity_weight_s;
    let lookahead = if p.lookahead_s > 0.0 {
        samples_per_window(times, p.lookahead_s)
            .map_err(|m| file_err(m.replace("window_s", "lookahead_s")))?
    } else {
        0
    };
    let target_velocity: Vec<Vec<[f64; 3]>> = target_mm
        .iter()
        .map(|track| velocities(track, times))
        .collect();
    let mut main = Branch {
        sim,
        x: vec![0.0; n],
        activation: vec![0.0; n],
        hyoid: setup.hyoid_motion.map(|_| super::effects::rest_path()),
    };
    let n_targets = targets.len();
    let use_folds = input.folds && n_targets >= 2;
    let mut folds: Vec<Option<Branch>> = if use_folds {
        (0..n_targets).map(|_| Some(main.clone())).collect()
    } else {
        vec![]
    };
    let mut fold_failures = Vec::new();

    // Per-control weights and perturbations.
    let size_w: Vec<f64> = controls
        .iter()
        .map(|c| {
            if c.is_muscle() {
                p.size_weight_mm2
            } else {
                0.0
            }
        })
        .collect();
    let change_w: Vec<f64> = controls
        .iter()
        .map(|c| {
            if c.is_muscle() {
                p.change_weight_mm2
            } else {
                tr.hyoid.change_weight_mm2
            }
        })
        .collect();
    let delta_of = |c: &Control| {
        if c.is_muscle() {
            p.perturbation
        } else {
            p.perturbation * tr.hyoid.max_mm.max(1.0)
        }
    };
    let lower: Vec<f64> = controls.iter().map(|c| c.lower).collect();
    let upper: Vec<f64> = controls.iter().map(|c| c.upper).collect();

    let mut values = vec![vec![0.0; n]];
    let mut activations = vec![controls
        .iter()
        .map(|c| if c.is_muscle() { 0.0 } else { f64::NAN })
        .collect::<Vec<f64>>()];
    let mut knots: Vec<Vec<[f64; 2]>> = vec![vec![[0.0, 0.0]]; n];
    let mut model_mm: Vec<Vec<[f64; 3]>> = first.iter().map(|p| vec![*p]).collect();
    let mut held_out: Vec<Vec<[f64; 3]>> = first.iter().map(|p| vec![*p]).collect();
    let mut perturbation_failures = 0;
    let mut commit_fallbacks = 0;
    let mut stopped = None;
    let all: Vec<usize> = (0..n_targets).collect();

    for (w, window) in windows.iter().enumerate() {
        let samples: Vec<usize> = window.clone().collect();
        let sample_times: Vec<f64> = samples.iter().map(|&k| model_times[k]).collect();
        let ahead: Vec<usize> =
            (window.end() + 1..=(window.end() + lookahead).min(times.len() - 1)).collect();
        let ahead_times: Vec<f64> = ahead.iter().map(|&k| model_times[k]).collect();
        let t_rec = times[*window.end()];
        // 1. The batch.
        let mut jobs: Vec<(Job, Vec<f64>)> = vec![(Job::Nominal, main.x.clone())];
        let mut deltas = vec![0.0; n];
        for (j, c) in controls.iter().enumerate() {
            let d = delta_of(c);
            let up = main.x[j] + d <= c.upper;
            deltas[j] = if up { d } else { -d };
            let mut x = main.x.clone();
            x[j] += deltas[j];
            jobs.push((Job::Perturbed(j), x));
        }
        for (f, fold) in folds.iter().enumerate() {
            if let Some(b) = fold {
                jobs.push((Job::FoldNominal(f), b.x.clone()));
            }
        }
        let results: Vec<(Job, Result<WindowRun, SolverError>)> = jobs
            .into_par_iter()
            .map(|(job, x)| {
                let from = match job {
                    Job::Nominal | Job::Perturbed(_) => main.clone(),
                    Job::FoldNominal(f) => folds[f].clone().expect("a running fold"),
                };
                (
                    job,
                    run_window(
                        setup,
                        &controls,
                        from,
                        &x,
                        &sample_times,
                        &ahead_times,
                        targets,
                        reg,
                    ),
                )
            })
            .collect();
        let mut nominal = None;
        let mut nominal_error = None;
        let mut perturbed: Vec<Option<(Vec<Vec<[f64; 3]>>, f64)>> = vec![None; n];
        let mut fold_nominal: Vec<Option<Vec<Vec<[f64; 3]>>>> = vec![None; n_targets];
        for (job, r) in results {
            match (job, r) {
                (Job::Nominal, Ok(run)) => nominal = Some(run.observed(vw)),
                (Job::Nominal, Err(e)) => {
                    nominal_error = Some(e);
                }
                (Job::Perturbed(j), Ok(run)) => perturbed[j] = Some((run.observed(vw), deltas[j])),
                (Job::Perturbed(_), Err(_)) => perturbation_failures += 1,
                (Job::FoldNominal(f), Ok(run)) => fold_nominal[f] = Some(run.observed(vw)),
                (Job::FoldNominal(f), Err(e)) => {
                    fold_failures.push(format!(
                        "the fold without {} stopped at t = {t_rec:.3} s: {e}",
                        targets[f].name
                    ));
                    folds[f] = None;
                }
            }
        }
        let Some(nominal) = nominal else {
            // The state at t0 cannot be held: the model cannot follow on.
            stopped = Some(format!(
                "stopped at the window ending at t = {t_rec:.3} s of the recording: the run with the last window's activations failed ({})",
                nominal_error.map(|e| e.to_string()).unwrap_or_default()
            ));
            break;
        };
        // The positions at the window's samples, the velocity at its end.
        let mut wanted: Vec<Vec<[f64; 3]>> = samples
            .iter()
            .chain(&ahead)
            .map(|&k| (0..n_targets).map(|i| target_mm[i][k]).collect())
            .collect();
        let k_end = *window.end();
        wanted.push(
            (0..n_targets)
                .map(|i| target_velocity[i][k_end].map(|c| c * vw))
                .collect(),
        );
        // 2. The least squares, of the tracking and of each fold.
        let solve = |y0: &[Vec<[f64; 3]>], rows_of: &[usize], x_prev: &[f64]| {
            let (r0, jac) = rows(y0, &perturbed, &wanted, rows_of);
            qp::solve(&qp::Problem {
                jacobian: &jac,
                residual: &r0,
                nominal: x_prev,
                previous: x_prev,
                size_weight: &size_w,
                change_weight: &change_w,
                lower: &lower,
                upper: &upper,
            })
            .x
        };
        let x_main = solve(&nominal, &all, &main.x);
        let mut commits: Vec<(Option<usize>, Branch, Vec<f64>)> =
            vec![(None, main.clone(), x_main)];
        for (f, fold) in folds.iter().enumerate() {
            if let (Some(b), Some(y0)) = (fold, &fold_nominal[f]) {
                let others: Vec<usize> = all.iter().copied().filter(|&i| i != f).collect();
                let x = solve(y0, &others, &b.x);
                commits.push((Some(f), b.clone(), x));
            }
        }
        // 3. The committing runs.
        let mut main_run = None;
        let committed: Vec<(Option<usize>, Result<WindowRun, SolverError>)> = commits
            .into_par_iter()
            .map(|(who, b, x)| {
                (
                    who,
                    run_window(setup, &controls, b, &x, &sample_times, &[], targets, reg),
                )
            })
            .collect();
        for (who, r) in committed {
            match (who, r) {
                (None, r) => main_run = Some(r),
                (Some(f), Ok(run)) => {
                    for pos in &run.positions {
                        held_out[f].push(pos[f]);
                    }
                    folds[f] = Some(run.branch);
                }
                (Some(f), Err(e)) => {
                    fold_failures.push(format!(
                        "the fold without {} stopped at t = {t_rec:.3} s: {e}",
                        targets[f].name
                    ));
                    folds[f] = None;
                }
            }
        }
        // A committing run that fails falls back on the last window's
        // activations held (the nominal pattern without its lookahead).
        let main_run = match main_run.expect("the main commit ran") {
            Ok(run) => Ok(run),
            Err(first) => run_window(
                setup,
                &controls,
                main.clone(),
                &main.x.clone(),
                &sample_times,
                &[],
                targets,
                reg,
            )
            .map(|run| {
                commit_fallbacks += 1;
                run
            })
            .map_err(|_| first),
        };
        match main_run {
            Ok(run) => {
                for (c, k) in run.knots.iter().enumerate() {
                    let continues = knots[c].last().map(|l| l[0]) == Some(k[0][0]);
                    knots[c].extend_from_slice(if continues { &k[1..] } else { &k[..] });
                }
                for pos in &run.positions {
                    for (i, q) in pos.iter().enumerate() {
                        model_mm[i].push(*q);
                    }
                }
                for _ in &samples {
                    values.push(run.branch.x.clone());
                }
                // The activations at each sample of the window.
                for &t in &sample_times {
                    activations.push(
                        controls
                            .iter()
                            .enumerate()
                            .map(|(c, ctl)| {
                                if ctl.is_muscle() {
                                    ActivationCurve::Piecewise {
                                        points: run.knots[c].clone(),
                                    }
                                    .at(t)
                                } else {
                                    f64::NAN
                                }
                            })
                            .collect(),
                    );
                }
                main = run.branch;
            }
            Err(e) => {
                stopped = Some(format!(
                    "stopped at the window ending at t = {t_rec:.3} s of the recording: {e}"
                ));
                break;
            }
        }
        progress(w + 1, windows.len());
    }
    let reached = model_mm[0].len();
    model_times.truncate(reached);
    target_mm.iter_mut().for_each(|t| t.truncate(reached));
    let held_out_mm = if use_folds {
        Some(
            held_out
                .into_iter()
                .map(|mut h| {
                    if h.len() >= reached {
                        h.truncate(reached);
                        h
                    } else {
                        vec![]
                    }
                })
                .collect(),
        )
    } else {
        None
    };
    let channel_curves = channel_curves(&setup.model.channels.len(), &controls, &knots);
    Ok(Tracked {
        effects: setup.effects.clone(),
        runs_per_window: 2 + n + 2 * if use_folds { n_targets } else { 0 },
        controls,
        model_times_s: model_times,
        values,
        activations,
        channel_curves,
        hyoid_path: main.hyoid.clone(),
        jaw_path: setup.jaw_path.clone(),
        model_mm,
        target_mm,
        held_out_mm,
        fold_failures,
        windows: windows.len(),
        perturbation_failures,
        commit_fallbacks,
        stopped,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// The velocity of a track at each sample (mm/s): central differences,
/// one-sided at the ends.
pub fn velocities(track: &[[f64; 3]], times_s: &[f64]) -> Vec<[f64; 3]> {
    let n = track.len();
    (0..n)
        .map(|k| {
            let (a, b) = if n < 2 {
                return [0.0; 3];
            } else if k == 0 {
                (0, 1)
            } else if k + 1 == n {
                (n - 2, n - 1)
            } else {
                (k - 1, k + 1)
            };
            let dt = times_s[b] - times_s[a];
            [0, 1, 2].map(|c| (track[b][c] - track[a][c]) / dt)
        })
        .collect()
}

/// The mean measured position over the samples within `span_s` of the
/// first: the reference displacements are taken from.
pub fn reference_mm(measured_mm: &[[f64; 3]], times_s: &[f64], span_s: f64) -> [f64; 3] {
    let mut sum = [0.0; 3];
    let mut n = 0.0;
    for (p, t) in measured_mm.iter().zip(times_s) {
        if t - times_s[0] > span_s + 1e-9 {
            break;
        }
        for a in 0..3 {
            sum[a] += p[a];
        }
        n += 1.0;
    }
    [sum[0] / n, sum[1] / n, sum[2] / n]
}

/// Each channel's curve: its control's knots (a channel no control drives
/// stays at 0).
fn channel_curves(
    n_channels: &usize,
    controls: &[Control],
    knots: &[Vec<[f64; 2]>],
) -> Vec<ActivationCurve> {
    let mut out = vec![
        ActivationCurve::Constant {
            level: 0.0,
            start_s: 0.0
        };
        *n_channels
    ];
    for (c, control) in controls.iter().enumerate() {
        if let ControlKind::Muscle { channels } = &control.kind {
            for &k in channels {
                out[k] = ActivationCurve::Piecewise {
                    points: knots[c].clone(),
                };
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_cover_every_sample_after_the_first() {
        assert_eq!(windows(5, 1), vec![1..=1, 2..=2, 3..=3, 4..=4]);
        assert_eq!(windows(6, 2), vec![1..=2, 3..=4, 5..=5]);
        let t: Vec<f64> = (0..10).map(|k| k as f64 * 0.01).collect();
        assert_eq!(samples_per_window(&t, 0.02).unwrap(), 2);
        let e = samples_per_window(&t, 0.015).unwrap_err();
        assert!(e.contains("multiple"), "{e}");
    }
}
