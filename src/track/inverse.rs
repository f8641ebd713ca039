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
use super::registration::{Attachment, Registration};
use super::TrackError;
use super::{gpu_batch, guard, qp};
use crate::backend::cpu::Simulation;
use crate::backend::gpu::{GpuContext, GpuError};
use crate::model::boundary::RigidTrajectory;
use crate::model::SolverError;
use crate::terms::activation::dynamics::{ActivationDynamics, KNOT_SPACING_S};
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
    /// The GPU to run the windows' batches on (the CPU's thread pool
    /// without one).
    pub gpu: Option<&'a GpuContext>,
    /// Where each target's fold predicts it (default: where the target
    /// sits).
    pub held_out_at: Option<&'a [Attachment]>,
}

impl Input<'_> {
    /// Whether the tracking runs its folds: asked for, and two targets at
    /// least.
    fn use_folds(&self) -> bool {
        self.folds && self.targets.len() >= 2
    }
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
    /// Where the targets sat on the model.
    pub attachments: Vec<Attachment>,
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
    /// The largest von Mises strain of any element at the committed
    /// windows' samples.
    pub largest_strain: f64,
    /// Windows whose least squares the strain guard entered.
    pub guarded_windows: usize,
    /// Why the tracking stopped before the recording's end, if it did (its
    /// arrays then end at the last window it finished).
    pub stopped: Option<String>,
    pub wall_s: f64,
    /// The tracking's first time step, s: its replay starts with it, so
    /// that it takes the same steps ([`crate::model::TimeStepParams`]'s
    /// `initial_dt_s`).
    pub initial_dt_s: f64,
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
    /// The observed points' positions at each of the window's samples
    /// (lookahead excluded), mm.
    observed: Vec<Vec<[f64; 3]>>,
    /// The targets' velocities at t1, mm/s.
    velocities: Vec<[f64; 3]>,
    knots: Vec<Vec<[f64; 2]>>,
    /// Each element's largest von Mises strain at the run's samples
    /// (lookahead included).
    peak_strain: Vec<f64>,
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
    sensor_positions_of(&sim.state.u, targets, reg)
}

/// The targets' positions in the recording's frame at the displacements
/// `u`, mm.
pub fn sensor_positions_of(
    u: &[[f64; 3]],
    targets: &[Target],
    reg: &Registration,
) -> Vec<[f64; 3]> {
    targets
        .iter()
        .map(|t| point_mm(u, &t.attachment, reg))
        .collect()
}

/// The position of the material point `a` in the recording's frame at the
/// displacements `u`, mm.
pub fn point_mm(u: &[[f64; 3]], a: &Attachment, reg: &Registration) -> [f64; 3] {
    let d = a.displacement(u);
    let p = a.point_m;
    reg.to_recording([p[0] + d[0], p[1] + d[1], p[2] + d[2]])
}

/// The targets' velocities in the recording's frame, mm/s.
fn sensor_velocities(sim: &Simulation, targets: &[Target], reg: &Registration) -> Vec<[f64; 3]> {
    sensor_velocities_of(&sim.state.v, targets, reg)
}

/// The targets' velocities in the recording's frame at the nodal
/// velocities `v`, mm/s.
pub fn sensor_velocities_of(
    v: &[[f64; 3]],
    targets: &[Target],
    reg: &Registration,
) -> Vec<[f64; 3]> {
    let s = 1e3 / reg.scale;
    targets
        .iter()
        .map(|t| t.attachment.displacement(v).map(|c| c * s))
        .collect()
}

/// A control's knots over the window from t0 (its activation `a0`) to t1
/// with its value `x`: a muscle's under `activation_dynamics` follow the
/// first-order law from a0 under the excitation x held, every
/// [`KNOT_SPACING_S`] at most; otherwise the line from a0 to x.
fn window_knots(
    setup: &Setup,
    control: &Control,
    a0: f64,
    x: f64,
    t0: f64,
    t1: f64,
) -> Vec<[f64; 2]> {
    match (&control.kind, &setup.dynamics) {
        (ControlKind::Muscle { .. }, Some(law)) => {
            let n = ((t1 - t0) / KNOT_SPACING_S).ceil().max(1.0) as usize;
            let h = (t1 - t0) / n as f64;
            let mut a = a0;
            let mut p = vec![[t0, a0]];
            for i in 1..=n {
                a = law.advance(a, x, h);
                p.push([if i == n { t1 } else { t0 + i as f64 * h }, a]);
            }
            p
        }
        _ => vec![[t0, a0], [t1, x]],
    }
}

/// `knots` continued from their last to `t_end` under the excitation `x`
/// held (the lookahead of a muscle under `activation_dynamics`).
fn held_excitation_knots(
    law: &ActivationDynamics,
    knots: &[[f64; 2]],
    x: f64,
    t_end: f64,
) -> Vec<[f64; 2]> {
    let mut points = knots.to_vec();
    let [t1, mut a] = *knots.last().expect("a knot");
    let n = ((t_end - t1) / KNOT_SPACING_S).ceil().max(1.0) as usize;
    let h = (t_end - t1) / n as f64;
    for i in 1..=n {
        a = law.advance(a, x, h);
        points.push([t1 + i as f64 * h, a]);
    }
    points
}

/// Hands `set` each channel of the muscle `control` with the curves that
/// follow `points` (a hyoid control has none).
fn drive_channels(
    control: &Control,
    points: &[[f64; 2]],
    mut set: impl FnMut(usize, Vec<ActivationCurve>),
) {
    if let ControlKind::Muscle { channels } = &control.kind {
        for &k in channels {
            set(
                k,
                vec![ActivationCurve::Piecewise {
                    points: points.to_vec(),
                }],
            );
        }
    }
}

/// Sets every channel of the muscle `control` of `model` to follow `points`.
fn drive_model(model: &mut crate::model::Model, control: &Control, points: &[[f64; 2]]) {
    drive_channels(control, points, |k, c| model.channels[k].curves = c);
}

/// The activation curves of every channel of `b`'s model for a window run
/// from `b` with the controls `x` over t0..t1 and the lookahead to
/// `ahead_end` (as [`run_window`] sets them): what a GPU batch's pattern
/// is given.
fn window_curves(
    setup: &Setup,
    controls: &[Control],
    b: &Branch,
    x: &[f64],
    t1: f64,
    ahead_end: Option<f64>,
) -> Vec<Vec<ActivationCurve>> {
    let t0 = b.sim.state.time;
    let mut curves: Vec<Vec<ActivationCurve>> = b
        .sim
        .model
        .channels
        .iter()
        .map(|c| c.curves.clone())
        .collect();
    for (c, control) in controls.iter().enumerate() {
        let knots = window_knots(setup, control, b.activation[c], x[c], t0, t1);
        let points = match (&setup.dynamics, ahead_end) {
            (Some(law), Some(t_end)) => held_excitation_knots(law, &knots, x[c], t_end),
            _ => knots,
        };
        drive_channels(control, &points, |k, curve| curves[k] = curve);
    }
    curves
}

/// Drives `b` from its time t0 over the samples `sample_times` (model
/// clock) with the controls `x`, then on over the samples `ahead` with the
/// controls held (the lookahead: the branch returned is then past t1, for
/// its observations only). The points `observers` are observed at the
/// window's samples.
#[allow(clippy::too_many_arguments)]
fn run_window(
    setup: &Setup,
    controls: &[Control],
    mut b: Branch,
    x: &[f64],
    sample_times: &[f64],
    ahead: &[f64],
    targets: &[Target],
    observers: &[Attachment],
    reg: &Registration,
) -> Result<WindowRun, SolverError> {
    let t0 = b.sim.state.time;
    let t1 = *sample_times.last().expect("a window has a sample");
    let mut knots = Vec::with_capacity(controls.len());
    for (c, control) in controls.iter().enumerate() {
        let points = window_knots(setup, control, b.activation[c], x[c], t0, t1);
        drive_model(&mut b.sim.model, control, &points);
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
    let mut peak_strain: Vec<f64> = Vec::new();
    let mut outputs = Vec::new();
    let mut note_strains = |sim: &Simulation| {
        sim.element_outputs(&mut outputs);
        peak_strain.resize(outputs.len(), 0.0);
        for (peak, o) in peak_strain.iter_mut().zip(&outputs) {
            *peak = (*peak).max(o.von_mises_strain);
        }
    };
    let mut observed = Vec::with_capacity(sample_times.len());
    for &t in sample_times {
        b.sim.advance_to(t)?;
        positions.push(sensor_positions(&b.sim, targets, reg));
        observed.push(
            observers
                .iter()
                .map(|a| point_mm(&b.sim.state.u, a, reg))
                .collect(),
        );
        note_strains(&b.sim);
    }
    b.x = x.to_vec();
    let velocities = sensor_velocities(&b.sim, targets, reg);
    if let (Some(law), Some(&t_end)) = (&setup.dynamics, ahead.last()) {
        // The activations go on following the held excitations.
        for (c, control) in controls.iter().enumerate() {
            if let ControlKind::Muscle { .. } = &control.kind {
                let points = held_excitation_knots(law, &knots[c], x[c], t_end);
                drive_model(&mut b.sim.model, control, &points);
            }
        }
    }
    for &t in ahead {
        b.sim.advance_to(t)?;
        positions.push(sensor_positions(&b.sim, targets, reg));
        note_strains(&b.sim);
    }
    Ok(WindowRun {
        velocities,
        branch: b,
        positions,
        observed,
        knots,
        peak_strain,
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
/// residual observed - wanted (mm), from the branch's nominal run's
/// observations `nominal` and the window's wanted observations (per entry,
/// per target); sensitivities (mm per unit) from the perturbed runs' (with
/// their steps) against the nominal run they were perturbed from, `base`
/// (the tracking's: a fold borrows its sensitivities).
fn rows(
    nominal: &[Vec<[f64; 3]>],
    base: &[Vec<[f64; 3]>],
    perturbed: &[Option<(Vec<Vec<[f64; 3]>>, f64)>],
    wanted: &[Vec<[f64; 3]>],
    rows_of: &[usize],
) -> (Vec<f64>, Vec<Vec<f64>>) {
    let mut r0 = Vec::new();
    let mut jac = Vec::new();
    for (e, want) in wanted.iter().enumerate() {
        for &i in rows_of {
            for a in 0..3 {
                r0.push(nominal[e][i][a] - want[i][a]);
                let y_base = base[e][i][a];
                jac.push(
                    perturbed
                        .iter()
                        .map(|p| match p {
                            Some((y, delta)) => (y[e][i][a] - y_base) / delta,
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

/// A window's observations of every target (per entry, per target; see
/// [`WindowRun::observed`]).
type Observed = Vec<Vec<[f64; 3]>>;

/// Each control's terms in a window's least squares and its
/// perturbation in the batch.
struct ControlTerms {
    /// The weight of the control's size, mm^2 (muscles only).
    size_weight_mm2: Vec<f64>,
    /// The weight of its change from the last window, mm^2.
    change_weight_mm2: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// The most it may change in one window (infinite for the hyoid's).
    max_change: Vec<f64>,
    /// The step of its perturbed run (the hyoid's scaled by its range, mm).
    perturbation: Vec<f64>,
}

impl ControlTerms {
    fn of(controls: &[Control], tr: &Tracking) -> ControlTerms {
        let p = &tr.track;
        let muscle_or = |c: &Control, muscle: f64, hyoid: f64| {
            if c.is_muscle() {
                muscle
            } else {
                hyoid
            }
        };
        ControlTerms {
            size_weight_mm2: controls
                .iter()
                .map(|c| muscle_or(c, p.size_weight_mm2, 0.0))
                .collect(),
            change_weight_mm2: controls
                .iter()
                .map(|c| muscle_or(c, p.change_weight_mm2, tr.hyoid.change_weight_mm2))
                .collect(),
            lower: controls.iter().map(|c| c.lower).collect(),
            upper: controls.iter().map(|c| c.upper).collect(),
            max_change: controls
                .iter()
                .map(|c| muscle_or(c, p.max_change, f64::INFINITY))
                .collect(),
            perturbation: controls
                .iter()
                .map(|c| muscle_or(c, p.perturbation, p.perturbation * tr.hyoid.max_mm.max(1.0)))
                .collect(),
        }
    }
}

/// What every run and least squares of the windows shares.
struct Context<'a> {
    setup: &'a Setup,
    controls: &'a [Control],
    targets: &'a [Target],
    reg: &'a Registration,
    terms: ControlTerms,
    velocity_weight_s: f64,
    guard: guard::Guard,
    /// The GPU the windows' batches run on, if any.
    gpu: Option<&'a GpuContext>,
    /// The points the committing runs observe: where the folds predict
    /// their targets (with [`Input::held_out_at`] and folds; empty: the
    /// folds, if any, predict their targets where they sit).
    observers: Vec<Attachment>,
}

impl<'a> Context<'a> {
    /// The GPU for this tracking's batches: none with the `hyoid` effect,
    /// whose patterns move the seat each their own way.
    fn gpu_batch(&self) -> Option<&'a GpuContext> {
        self.gpu.filter(|_| self.setup.hyoid_motion.is_none())
    }

    /// The context of tracking `tr` with `controls` on `setup`'s model.
    fn of(
        setup: &'a Setup,
        controls: &'a [Control],
        input: &'a Input,
        tr: &Tracking,
    ) -> Context<'a> {
        let held_out = input
            .held_out_at
            .filter(|_| input.use_folds())
            .unwrap_or(&[]);
        Context {
            gpu: input.gpu,
            observers: held_out.to_vec(),
            targets: input.targets,
            reg: &input.registration,
            setup,
            controls,
            terms: ControlTerms::of(controls, tr),
            velocity_weight_s: tr.track.velocity_weight_s,
            guard: guard::Guard {
                limit: tr.track.strain_limit,
                weight_mm: tr.track.strain_weight_mm,
            },
        }
    }

    /// [`run_window`] with the context's model, controls and targets.
    fn run(
        &self,
        from: Branch,
        x: &[f64],
        sample_times: &[f64],
        ahead: &[f64],
    ) -> Result<WindowRun, SolverError> {
        self.run_observing(from, x, sample_times, ahead, &[])
    }

    /// A committing run: [`Context::run`] over the window's samples, the
    /// context's points observed.
    fn commit(
        &self,
        from: Branch,
        x: &[f64],
        sample_times: &[f64],
    ) -> Result<WindowRun, SolverError> {
        self.run_observing(from, x, sample_times, &[], &self.observers)
    }

    fn run_observing(
        &self,
        from: Branch,
        x: &[f64],
        sample_times: &[f64],
        ahead: &[f64],
        observers: &[Attachment],
    ) -> Result<WindowRun, SolverError> {
        run_window(
            self.setup,
            self.controls,
            from,
            x,
            sample_times,
            ahead,
            self.targets,
            observers,
            self.reg,
        )
    }

    /// 2. The least squares of the tracking (at `main`, whose nominal run
    /// observed `nominal`) over every target, and of each running fold over
    /// the targets but its own: who, from which branch, with which new
    /// controls.
    fn least_squares(
        &self,
        main: &Branch,
        nominal: &[Vec<[f64; 3]>],
        folds: &Folds,
        batch: &Batch,
        wanted: &[Vec<[f64; 3]>],
    ) -> (Vec<(Option<usize>, Branch, Vec<f64>)>, usize) {
        let all: Vec<usize> = (0..self.targets.len()).collect();
        let (x_main, guarded) =
            self.solve(nominal, &batch.nominal_strain, batch, wanted, &all, &main.x);
        let mut commits: Vec<(Option<usize>, Branch, Vec<f64>)> =
            vec![(None, main.clone(), x_main)];
        for (f, fold) in folds.branches.iter().enumerate() {
            if let (Some(b), Some(y0), Some(strain0)) =
                (fold, &batch.fold_nominal[f], &batch.fold_nominal_strain[f])
            {
                let others: Vec<usize> = all.iter().copied().filter(|&i| i != f).collect();
                let (x, _) = self.solve(y0, strain0, batch, wanted, &others, &b.x);
                commits.push((Some(f), b.clone(), x));
            }
        }
        (commits, guarded)
    }

    /// Whether a run kept every element's strain within the guard's limit
    /// and [`STEP_BACK_MARGIN`] (always, without a guard).
    fn within_guard(&self, run: &WindowRun) -> bool {
        self.guard.weight_mm <= 0.0
            || peak(&run.peak_strain) <= self.guard.limit * (1.0 + STEP_BACK_MARGIN)
    }

    /// Each control's bounds in this window from `x_prev`: its own, within
    /// `max_change` of `x_prev`, and not past `x_prev` in the direction
    /// whose perturbed run failed (the model cannot take that step).
    fn window_bounds(&self, x_prev: &[f64], batch: &Batch) -> (Vec<f64>, Vec<f64>) {
        let t = &self.terms;
        let mut lower = Vec::with_capacity(x_prev.len());
        let mut upper = Vec::with_capacity(x_prev.len());
        for (j, &x) in x_prev.iter().enumerate() {
            // lo <= x <= hi: a branch's controls are within their bounds.
            let mut lo = t.lower[j].max(x - t.max_change[j]);
            let mut hi = t.upper[j].min(x + t.max_change[j]);
            if batch.perturbed[j].is_none() {
                if batch.perturbation_steps[j] > 0.0 {
                    hi = hi.min(x);
                } else {
                    lo = lo.max(x);
                }
            }
            lower.push(lo);
            upper.push(hi);
        }
        (lower, upper)
    }

    /// The new controls of a branch at `x_prev` whose nominal run observed
    /// `y0` and strained its elements by `strain0`: the bounded least
    /// squares over the targets `rows_of`, the strains guarded
    /// ([`guard`]), with the sensitivities of the batch's perturbed runs;
    /// and the number of elements guarded.
    fn solve(
        &self,
        y0: &[Vec<[f64; 3]>],
        strain0: &[f64],
        batch: &Batch,
        wanted: &[Vec<[f64; 3]>],
        rows_of: &[usize],
        x_prev: &[f64],
    ) -> (Vec<f64>, usize) {
        let base = batch.nominal.as_ref().expect("the batch's nominal run");
        let (r0, jac) = rows(y0, base, &batch.perturbed, wanted, rows_of);
        let (lower, upper) = self.window_bounds(x_prev, batch);
        let problem = qp::Problem {
            jacobian: &jac,
            residual: &r0,
            nominal: x_prev,
            previous: x_prev,
            size_weight: &self.terms.size_weight_mm2,
            change_weight: &self.terms.change_weight_mm2,
            lower: &lower,
            upper: &upper,
        };
        let strains = guard::Strains {
            nominal: strain0,
            base: &batch.nominal_strain,
            perturbed: &batch.perturbed_strain,
        };
        let g = guard::solve(&problem, &strains, self.guard);
        (g.x, g.guarded_elements)
    }
}

/// The samples of one window and of its lookahead, with their times.
struct WindowSamples {
    samples: Vec<usize>,
    /// The window's samples in the model's clock, s.
    sample_times: Vec<f64>,
    /// The lookahead's samples after the window's end.
    ahead: Vec<usize>,
    /// The lookahead's samples in the model's clock, s.
    ahead_times: Vec<f64>,
    /// The window's last sample.
    end: usize,
    /// The window's end in the recording's clock, s.
    t_rec: f64,
}

impl WindowSamples {
    fn of(
        window: &std::ops::RangeInclusive<usize>,
        lookahead: usize,
        model_times: &[f64],
        times: &[f64],
    ) -> WindowSamples {
        let samples: Vec<usize> = window.clone().collect();
        let sample_times: Vec<f64> = samples.iter().map(|&k| model_times[k]).collect();
        let ahead: Vec<usize> =
            (window.end() + 1..=(window.end() + lookahead).min(times.len() - 1)).collect();
        let ahead_times: Vec<f64> = ahead.iter().map(|&k| model_times[k]).collect();
        WindowSamples {
            samples,
            sample_times,
            ahead,
            ahead_times,
            end: *window.end(),
            t_rec: times[*window.end()],
        }
    }
}

/// The held-out folds: each target's fold while it runs, why folds
/// stopped, and each target's predicted positions, mm.
struct Folds {
    branches: Vec<Option<Branch>>,
    failures: Vec<String>,
    held_out: Vec<Vec<[f64; 3]>>,
}

impl Folds {
    /// With `use_folds`, one fold per target from `main`, the points the
    /// folds predict at `first` (mm); else none.
    fn starting(use_folds: bool, main: &Branch, first: &[[f64; 3]]) -> Folds {
        let n = if use_folds { first.len() } else { 0 };
        Folds {
            branches: (0..n).map(|_| Some(main.clone())).collect(),
            failures: Vec::new(),
            held_out: first.iter().map(|p| vec![*p]).collect(),
        }
    }

    /// Stops the fold without target `f`, whose run failed at `t_rec`.
    fn stop(&mut self, f: usize, targets: &[Target], t_rec: f64, e: SolverError) {
        self.failures.push(format!(
            "the fold without {} stopped at t = {t_rec:.3} s: {e}",
            targets[f].name
        ));
        self.branches[f] = None;
    }

    /// Each target's prediction over the `reached` samples (empty for a
    /// fold that stopped before them).
    fn predictions(held_out: Vec<Vec<[f64; 3]>>, reached: usize) -> Vec<Vec<[f64; 3]>> {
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
            .collect()
    }
}

/// A window's batch, run: the nominal run's observations (None: it
/// failed), each control's perturbed observations with its step, each
/// fold's nominal observations.
struct Batch {
    nominal: Option<Observed>,
    perturbed: Vec<Option<(Observed, f64)>>,
    fold_nominal: Vec<Option<Observed>>,
    /// The elements' strains of the nominal run ([`WindowRun::peak_strain`]).
    nominal_strain: Vec<f64>,
    /// The same of each perturbed run, with its step.
    perturbed_strain: Vec<Option<(Vec<f64>, f64)>>,
    /// The same of each fold's nominal run.
    fold_nominal_strain: Vec<Option<Vec<f64>>>,
    /// Each control's perturbation in the batch (negative: downward).
    perturbation_steps: Vec<f64>,
}

/// 1. The batch from the state at t0: the nominal pattern, one run per
/// control moved by its perturbation (down where up would leave its
/// bounds), and each running fold's nominal pattern. A fold whose run
/// fails stops; a failed perturbed run counts in
/// `perturbation_failures`. On the GPU when the tracking has one and no
/// `hyoid` effect ([`super::gpu_batch`]), else spread over the thread
/// pool; a device failure is the error.
fn run_batch(
    cx: &Context,
    main: &Branch,
    folds: &mut Folds,
    span: &WindowSamples,
    perturbation_failures: &mut usize,
) -> Result<Batch, GpuError> {
    let n = cx.controls.len();
    let mut jobs: Vec<(Job, Vec<f64>)> = vec![(Job::Nominal, main.x.clone())];
    let mut deltas = vec![0.0; n];
    for (j, c) in cx.controls.iter().enumerate() {
        let d = cx.terms.perturbation[j];
        let up = main.x[j] + d <= c.upper;
        deltas[j] = if up { d } else { -d };
        let mut x = main.x.clone();
        x[j] += deltas[j];
        jobs.push((Job::Perturbed(j), x));
    }
    for (f, fold) in folds.branches.iter().enumerate() {
        if let Some(b) = fold {
            jobs.push((Job::FoldNominal(f), b.x.clone()));
        }
    }
    let branches = &folds.branches;
    let from = |job: Job| match job {
        Job::Nominal | Job::Perturbed(_) => main,
        Job::FoldNominal(f) => branches[f].as_ref().expect("a running fold"),
    };
    let vw = cx.velocity_weight_s;
    let results: Vec<(Job, Result<(Observed, Vec<f64>), SolverError>)> = match cx.gpu_batch() {
        Some(ctx) => {
            let t1 = *span.sample_times.last().expect("a window has a sample");
            let patterns = jobs
                .iter()
                .map(|(job, x)| {
                    let b = from(*job);
                    let curves = window_curves(
                        cx.setup,
                        cx.controls,
                        b,
                        x,
                        t1,
                        span.ahead_times.last().copied(),
                    );
                    gpu_batch::WindowPattern {
                        from: &b.sim,
                        curves,
                    }
                })
                .collect();
            let runs = gpu_batch::run(
                ctx,
                patterns,
                &span.sample_times,
                &span.ahead_times,
                cx.targets,
                cx.reg,
            )?;
            jobs.iter()
                .zip(runs)
                .map(|((job, _), r)| {
                    let r = r.map(|run| {
                        let mut observed = run.positions;
                        observed.push(run.velocities.iter().map(|v| v.map(|c| c * vw)).collect());
                        (observed, run.peak_strain)
                    });
                    (*job, r)
                })
                .collect()
        }
        None => jobs
            .into_par_iter()
            .map(|(job, x)| {
                let r = cx
                    .run(from(job).clone(), &x, &span.sample_times, &span.ahead_times)
                    .map(|run| (run.observed(vw), run.peak_strain));
                (job, r)
            })
            .collect(),
    };
    let mut batch = Batch {
        nominal: None,
        perturbed: vec![None; n],
        fold_nominal: vec![None; cx.targets.len()],
        nominal_strain: Vec::new(),
        perturbed_strain: vec![None; n],
        fold_nominal_strain: vec![None; cx.targets.len()],
        perturbation_steps: deltas.clone(),
    };
    for (job, r) in results {
        match (job, r) {
            (Job::Nominal, Ok((observed, strain))) => {
                batch.nominal = Some(observed);
                batch.nominal_strain = strain;
            }
            (Job::Nominal, Err(_)) => {}
            (Job::Perturbed(j), Ok((observed, strain))) => {
                batch.perturbed[j] = Some((observed, deltas[j]));
                batch.perturbed_strain[j] = Some((strain, deltas[j]));
            }
            (Job::Perturbed(_), Err(_)) => *perturbation_failures += 1,
            (Job::FoldNominal(f), Ok((observed, strain))) => {
                batch.fold_nominal[f] = Some(observed);
                batch.fold_nominal_strain[f] = Some(strain);
            }
            (Job::FoldNominal(f), Err(e)) => folds.stop(f, cx.targets, span.t_rec, e),
        }
    }
    Ok(batch)
}

/// What a window's least squares wants: the targets' tracked positions at
/// the window's and the lookahead's samples, then their tracked velocities
/// at the window's end times `velocity_weight_s` (mm).
fn wanted_observations(
    span: &WindowSamples,
    target_mm: &[Vec<[f64; 3]>],
    target_velocity: &[Vec<[f64; 3]>],
    velocity_weight_s: f64,
) -> Observed {
    let n_targets = target_mm.len();
    let mut wanted: Observed = span
        .samples
        .iter()
        .chain(&span.ahead)
        .map(|&k| (0..n_targets).map(|i| target_mm[i][k]).collect())
        .collect();
    wanted.push(
        (0..n_targets)
            .map(|i| target_velocity[i][span.end].map(|c| c * velocity_weight_s))
            .collect(),
    );
    wanted
}

/// 3. The committing runs of `commits` (the tracking's, then each fold's:
/// who, from, controls) over the window without lookahead. A fold's run
/// adds its held-out sensor's positions and moves the fold on, or stops
/// it. The tracking's run, if it fails or strains an element past the
/// guard's limit, steps back ([`step_back`]), counted in
/// `commit_fallbacks`; its result is returned.
fn run_commits(
    cx: &Context,
    main: &Branch,
    commits: Vec<(Option<usize>, Branch, Vec<f64>)>,
    folds: &mut Folds,
    span: &WindowSamples,
    commit_fallbacks: &mut usize,
) -> Result<WindowRun, SolverError> {
    let mut main_run = None;
    let x_first = commits
        .iter()
        .find(|(who, _, _)| who.is_none())
        .map(|(_, _, x)| x.clone())
        .expect("the main commit");
    let committed: Vec<(Option<usize>, Result<WindowRun, SolverError>)> = commits
        .into_par_iter()
        .map(|(who, b, x)| (who, cx.commit(b, &x, &span.sample_times)))
        .collect();
    let moved = !cx.observers.is_empty();
    for (who, r) in committed {
        match (who, r) {
            (None, r) => main_run = Some(r),
            (Some(f), Ok(run)) => {
                for (pos, seen) in run.positions.iter().zip(&run.observed) {
                    folds.held_out[f].push(if moved { seen[f] } else { pos[f] });
                }
                folds.branches[f] = Some(run.branch);
            }
            (Some(f), Err(e)) => folds.stop(f, cx.targets, span.t_rec, e),
        }
    }
    let first = main_run.expect("the main commit ran");
    if let Ok(run) = &first {
        if cx.within_guard(run) {
            return first;
        }
    }
    *commit_fallbacks += 1;
    step_back(cx, main, &x_first, first, span)
}

/// The share over the guard's limit a committed run's strain may reach
/// before the commit steps back.
const STEP_BACK_MARGIN: f64 = 0.1;

/// The tracking's committing run when the least squares' controls failed
/// or strained an element past the guard's limit (by more than
/// [`STEP_BACK_MARGIN`]; `first` is the run of those controls, `x_first`):
/// the first of, in turn,
/// halfway back to the last window's controls, those held, and the muscles
/// relaxed to half of them and to rest (the hyoid held), whose run keeps
/// within the limit; if none does, the run that strained least; if every
/// run fails, the first failure. Relaxing is what the soft tissue can
/// always take: its elements snap under strong activation, not at rest.
fn step_back(
    cx: &Context,
    main: &Branch,
    x_first: &[f64],
    first: Result<WindowRun, SolverError>,
    span: &WindowSamples,
) -> Result<WindowRun, SolverError> {
    let x_prev = &main.x;
    let relaxed = |share: f64| -> Vec<f64> {
        cx.controls
            .iter()
            .zip(x_prev)
            .map(|(c, &x)| if c.is_muscle() { share * x } else { x })
            .collect()
    };
    let halfway: Vec<f64> = x_first
        .iter()
        .zip(x_prev)
        .map(|(a, b)| 0.5 * (a + b))
        .collect();
    // Each pattern once, none the one already run (with the last window's
    // controls held, or at rest, several coincide).
    let mut candidates: Vec<Vec<f64>> = Vec::new();
    for x in [halfway, x_prev.clone(), relaxed(0.5), relaxed(0.0)] {
        if x.as_slice() != x_first && !candidates.contains(&x) {
            candidates.push(x);
        }
    }
    let mut best: Option<WindowRun> = None;
    let mut first_error = None;
    match first {
        Ok(run) => best = Some(run),
        Err(e) => first_error = Some(e),
    }
    for x in candidates {
        match cx.commit(main.clone(), &x, &span.sample_times) {
            Ok(run) if cx.within_guard(&run) => return Ok(run),
            Ok(run) => {
                if best
                    .as_ref()
                    .is_none_or(|b| peak(&run.peak_strain) < peak(&b.peak_strain))
                {
                    best = Some(run);
                }
            }
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    best.ok_or_else(|| first_error.expect("a run failed"))
}

/// The largest of an element field.
fn peak(field: &[f64]) -> f64 {
    field.iter().fold(0.0, |a, &b| a.max(b))
}

/// The tracking's record so far, from the first sample (at rest).
struct History {
    /// Each sample's control values.
    values: Vec<Vec<f64>>,
    /// Each sample's activation of each muscle control (NaN for the
    /// hyoid's).
    activations: Vec<Vec<f64>>,
    /// Each control's activation knots.
    knots: Vec<Vec<[f64; 2]>>,
    /// Each target's model position at the samples, mm.
    model_mm: Vec<Vec<[f64; 3]>>,
}

impl History {
    /// At rest, the targets at `first` (mm).
    fn at_rest(controls: &[Control], first: &[[f64; 3]]) -> History {
        let n = controls.len();
        History {
            values: vec![vec![0.0; n]],
            activations: vec![controls
                .iter()
                .map(|c| if c.is_muscle() { 0.0 } else { f64::NAN })
                .collect::<Vec<f64>>()],
            knots: vec![vec![[0.0, 0.0]]; n],
            model_mm: first.iter().map(|p| vec![*p]).collect(),
        }
    }

    /// Adds a window's committed run: its knots, the targets' positions,
    /// and the controls' values and activations at each of its samples.
    fn record(&mut self, run: &WindowRun, controls: &[Control], span: &WindowSamples) {
        for (c, k) in run.knots.iter().enumerate() {
            let continues = self.knots[c].last().map(|l| l[0]) == Some(k[0][0]);
            self.knots[c].extend_from_slice(if continues { &k[1..] } else { &k[..] });
        }
        for pos in &run.positions {
            for (i, q) in pos.iter().enumerate() {
                self.model_mm[i].push(*q);
            }
        }
        for _ in &span.samples {
            self.values.push(run.branch.x.clone());
        }
        // The activations at each sample of the window.
        for &t in &span.sample_times {
            self.activations.push(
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
    }
}

/// The tracking between windows: the main branch, the folds, the record
/// so far and the failed runs counted.
struct Tracker {
    main: Branch,
    folds: Folds,
    history: History,
    perturbation_failures: usize,
    commit_fallbacks: usize,
    /// Windows whose least squares the strain guard entered.
    guarded_windows: usize,
    /// The largest element strain of the committed runs so far.
    largest_strain: f64,
}

impl Tracker {
    /// At the first sample: nothing failed, nothing guarded yet.
    fn starting(main: Branch, folds: Folds, history: History) -> Tracker {
        Tracker {
            main,
            folds,
            history,
            perturbation_failures: 0,
            commit_fallbacks: 0,
            guarded_windows: 0,
            largest_strain: 0.0,
        }
    }

    /// Tracks one window: 1. the batch, 2. the least squares, 3. the
    /// committing runs, whose main run then starts the next window. The
    /// message says why the tracking stops at this window.
    fn window(
        &mut self,
        cx: &Context,
        span: &WindowSamples,
        target_mm: &[Vec<[f64; 3]>],
        target_velocity: &[Vec<[f64; 3]>],
    ) -> Result<(), WindowEnd> {
        let t_rec = span.t_rec;
        let batch = run_batch(
            cx,
            &self.main,
            &mut self.folds,
            span,
            &mut self.perturbation_failures,
        )
        .map_err(WindowEnd::Device)?;
        let commits =
            match &batch.nominal {
                Some(nominal) => {
                    let wanted =
                        wanted_observations(span, target_mm, target_velocity, cx.velocity_weight_s);
                    let (commits, guarded) =
                        cx.least_squares(&self.main, nominal, &self.folds, &batch, &wanted);
                    if guarded > 0 {
                        self.guarded_windows += 1;
                    }
                    commits
                }
                // The last window's activations held fail within the window or
                // its look-ahead: no sensitivities to solve with, so every
                // branch holds its controls over the window, and the tracking's
                // steps back (relaxing) if that fails too.
                None => {
                    std::iter::once((None, self.main.clone(), self.main.x.clone()))
                        .chain(self.folds.branches.iter().enumerate().filter_map(|(f, b)| {
                            b.as_ref().map(|b| (Some(f), b.clone(), b.x.clone()))
                        }))
                        .collect()
                }
            };
        let run = run_commits(
            cx,
            &self.main,
            commits,
            &mut self.folds,
            span,
            &mut self.commit_fallbacks,
        )
        .map_err(|e| {
            WindowEnd::Stopped(format!(
                "stopped at the window ending at t = {t_rec:.3} s of the recording: {e}"
            ))
        })?;
        self.history.record(&run, cx.controls, span);
        self.largest_strain = self.largest_strain.max(peak(&run.peak_strain));
        self.main = run.branch;
        Ok(())
    }
}

/// Why a window did not finish: the tracking stopped there (why, for the
/// report), or the GPU failed (an error of the whole tracking).
enum WindowEnd {
    Stopped(String),
    Device(GpuError),
}

/// The simulation the windows start from: the model of `setup` settled
/// until `settle_s`.
fn settled_simulation(setup: &Setup, settle_s: f64) -> Result<Simulation, TrackError> {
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
    if settle_s > 0.0 {
        sim.advance_to(settle_s)
            .map_err(run_err("settling before the first sample".into()))?;
    }
    Ok(sim)
}

/// Each target's tracked position at the samples `times`, mm: with
/// displacement targets, the measured displacement from the reference
/// added to the model's first position `first`; else the measured
/// position.
fn target_tracks_mm(
    tr: &Tracking,
    targets: &[Target],
    first: &[[f64; 3]],
    times: &[f64],
) -> Vec<Vec<[f64; 3]>> {
    targets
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
        .collect()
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
    let sim = settled_simulation(setup, p.settle_s)?;
    let initial_dt_s = sim.time_step_stats().initial_s;
    let targets = input.targets;
    let reg = &input.registration;
    let first = sensor_positions(&sim, targets, reg);
    let mut target_mm = target_tracks_mm(tr, targets, &first, times);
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
    let main = Branch {
        sim,
        x: vec![0.0; n],
        activation: vec![0.0; n],
        hyoid: setup.hyoid_motion.map(|_| super::effects::rest_path()),
    };
    let n_targets = targets.len();
    let use_folds = input.use_folds();
    let fold_first: Vec<[f64; 3]> = match input.held_out_at {
        Some(points) => points
            .iter()
            .map(|a| point_mm(&main.sim.state.u, a, reg))
            .collect(),
        None => first.clone(),
    };
    let folds = Folds::starting(use_folds, &main, &fold_first);
    let cx = Context::of(setup, &controls, input, tr);
    let mut tracker = Tracker::starting(main, folds, History::at_rest(&controls, &first));
    let mut stopped = None;
    for (w, window) in windows.iter().enumerate() {
        let span = WindowSamples::of(window, lookahead, &model_times, times);
        match tracker.window(&cx, &span, &target_mm, &target_velocity) {
            Ok(()) => {}
            Err(WindowEnd::Stopped(why)) => {
                stopped = Some(why);
                break;
            }
            Err(WindowEnd::Device(source)) => {
                return Err(TrackError::Gpu {
                    context: format!("the batch of the window ending at t = {:.3} s", span.t_rec),
                    source,
                })
            }
        }
        progress(w + 1, windows.len());
    }
    let Tracker {
        main,
        folds,
        history,
        perturbation_failures,
        commit_fallbacks,
        guarded_windows,
        largest_strain,
    } = tracker;
    let History {
        values,
        activations,
        knots,
        model_mm,
    } = history;
    let reached = model_mm[0].len();
    model_times.truncate(reached);
    target_mm.iter_mut().for_each(|t| t.truncate(reached));
    let fold_failures = folds.failures;
    let held_out_mm = if use_folds {
        let mut predicted = Folds::predictions(folds.held_out, reached);
        if tr.targets == TargetKind::Displacement {
            // A fold that predicts its target at another point predicts its
            // displacement: from the target's own first position, as the
            // targets are tracked.
            for (i, path) in predicted.iter_mut().enumerate() {
                let shift = [0, 1, 2].map(|a| first[i][a] - fold_first[i][a]);
                for p in path.iter_mut() {
                    *p = [0, 1, 2].map(|a| p[a] + shift[a]);
                }
            }
        }
        Some(predicted)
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
        attachments: targets.iter().map(|t| t.attachment).collect(),
        fold_failures,
        windows: windows.len(),
        perturbation_failures,
        commit_fallbacks,
        largest_strain,
        guarded_windows,
        stopped,
        wall_s: started.elapsed().as_secs_f64(),
        initial_dt_s,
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
