//! Which effects the data demand: forward selection by held-out error.
//!
//! The declared model is tracked first. Then, round by round, each
//! remaining candidate is added to the current model and tracked; the
//! candidate with the lowest held-out error among those that lower the
//! current model's held-out error by at least `held_out_margin` and its
//! in-sample error by at least `in_sample_margin` (a tenth each by default)
//! is kept, or, where the current model's tracking stops, the best with
//! which it reaches the recording's end, or, where the current model's
//! held-out folds stop (the rounds then judge in-sample errors), the one
//! with which every fold reaches the end, fitting no worse ([`decide`]);
//! the rounds stop when none is kept or none is left.
//!
//! Both errors, because the held-out one alone rewards any smoothing of
//! the inverse: `activation_dynamics` only restricts the activation paths
//! the inverse can choose (every path it makes, the model without it can
//! make too), so it cannot fit the data better than the current model at
//! its best; it lowered the held-out error of a recording made without it
//! by 14 % (tracked across meshes), and its in-sample error by 5 %. An
//! effect the data hold (a jaw that moved) lowers both, by far. A trial whose fold stopped has no held-out error: it ranks after
//! those that have one, and its in-sample error is never compared with
//! another's held-out one.
//!
//! The held-out error is that of the leave-one-target-out folds
//! ([`super::inverse`]): each target sensor predicted by a tracking of the
//! others. An effect that only lends the inverse more freedom (the
//! hyoid's two translations per window) fits the tracked sensors better
//! without predicting the held-out one better, and is not kept; an effect
//! the data hold (a jaw that moved) predicts every sensor better. With a
//! single target there is no fold, and the in-sample error stands in for
//! the held-out one (the report says so).

use super::analysis::{self, Analysis, Errors};
use super::effects;
use super::file::{Effect, Tracking};
use super::inverse::{self, Input, Tracked};
use super::placement::{self, Fit, Grid, Rank, Searched};
use super::prepare::Prepared;
use super::registration::Attachment;
use super::TrackError;
use crate::backend::gpu::GpuContext;

/// One tracking of one set of effects, judged.
#[derive(Clone, Debug)]
pub struct Trial {
    pub effects: Vec<Effect>,
    pub tracked: Tracked,
    pub errors: Errors,
    /// The folds' errors on their held-out sensors (None: one target, or a
    /// fold failed).
    pub held_out: Option<Errors>,
    pub analysis: Analysis,
    /// Where the sensors were moved to, with the `attachment` effect.
    pub placement: Option<Fit>,
}

impl Trial {
    /// The error selection compares: the held-out one when the selection
    /// judges `held_out`, else the in-sample one. A trial without the
    /// error compared (a fold of it stopped) or that stopped before the
    /// recording's end loses to any that has it (infinite): a held-out
    /// error is never compared with an in-sample one.
    pub fn criterion_mm(&self, held_out: bool) -> f64 {
        if self.tracked.stopped.is_some() {
            return f64::INFINITY;
        }
        if held_out {
            self.held_out.as_ref().map_or(f64::INFINITY, |h| h.rmse_mm)
        } else {
            self.errors.rmse_mm
        }
    }

    /// How a round ranks its trials, lowest first: by
    /// [`Trial::criterion_mm`]; among those without it, one that reaches
    /// the recording's end (a fold stopped) before one that stops, then by
    /// the in-sample error.
    fn ranking(&self, held_out: bool) -> (u8, f64) {
        let c = self.criterion_mm(held_out);
        if c.is_finite() {
            (0, c)
        } else if self.tracked.stopped.is_none() {
            (1, self.errors.rmse_mm)
        } else {
            (2, self.errors.rmse_mm)
        }
    }

    /// The effects' names joined by " + " ("none" for none).
    pub fn label(&self) -> String {
        label(&self.effects)
    }

    /// What the selection's decision reads of the trial.
    fn standing(&self) -> Standing {
        Standing {
            reaches_end: self.tracked.stopped.is_none(),
            folds_failed: !self.tracked.fold_failures.is_empty(),
            held_out_mm: self.held_out.as_ref().map(|h| h.rmse_mm),
            rmse_mm: self.errors.rmse_mm,
        }
    }
}

/// A trial as the selection's decision sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Standing {
    /// Its tracking reaches the recording's end.
    reaches_end: bool,
    /// A held-out fold of it stopped.
    folds_failed: bool,
    held_out_mm: Option<f64>,
    rmse_mm: f64,
}

impl Standing {
    /// As [`Trial::criterion_mm`].
    fn criterion_mm(&self, held_out: bool) -> f64 {
        if !self.reaches_end {
            f64::INFINITY
        } else if held_out {
            self.held_out_mm.unwrap_or(f64::INFINITY)
        } else {
            self.rmse_mm
        }
    }
}

/// Why a round keeps a candidate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Reason {
    /// The current model's tracking stops and with it the tracking
    /// reaches the recording's end.
    ReachesEnd,
    /// It lowers the error compared by `margin` and the in-sample error
    /// by `fit_margin`.
    Lowers,
    /// The current model's held-out folds stop (so the rounds judge
    /// in-sample errors), with it every fold reaches the recording's end,
    /// and it fits no worse.
    FoldsReachEnd,
}

/// Which candidate a round keeps, and why: `trials` (in `order`, best
/// first) against `current`, judging held-out errors when `held_out`,
/// with the margins (held-out or compared, in-sample).
///
/// 1. Where the current model's tracking stops, the best with which it
///    reaches the recording's end, whatever its errors.
/// 2. Otherwise the best that lowers both errors by their margins: one
///    that predicts better without fitting better only smooths the
///    inverse, as a restriction of the controls does.
/// 3. Otherwise, where the selection judges in-sample errors because the
///    current model's folds stopped, the candidate with the lowest
///    held-out error among those with which every fold reaches the end
///    and which fit no worse: the current model cannot predict the
///    held-out sensors past its folds' stops, and it can. The rounds after
///    it judge held-out errors.
fn decide(
    current: Standing,
    trials: &[Standing],
    order: &[usize],
    held_out: bool,
    (margin, fit_margin): (f64, f64),
) -> Option<(usize, Reason)> {
    let first = *order.first()?;
    if !current.reaches_end && trials[first].reaches_end {
        return Some((first, Reason::ReachesEnd));
    }
    let threshold = (1.0 - margin) * current.criterion_mm(held_out);
    let fit_threshold = (1.0 - fit_margin) * current.rmse_mm;
    if let Some(i) = order.iter().copied().find(|&i| {
        let t = &trials[i];
        t.criterion_mm(held_out) < threshold && t.rmse_mm < fit_threshold
    }) {
        return Some((i, Reason::Lowers));
    }
    if held_out || !current.reaches_end || !current.folds_failed {
        return None;
    }
    order
        .iter()
        .copied()
        .filter(|&i| {
            let t = &trials[i];
            t.reaches_end && t.held_out_mm.is_some() && t.rmse_mm <= current.rmse_mm
        })
        .min_by(|&a, &b| {
            let h = |i: usize| trials[i].held_out_mm.unwrap_or(f64::INFINITY);
            h(a).total_cmp(&h(b))
        })
        .map(|i| (i, Reason::FoldsReachEnd))
}

/// The effects' names joined by " + " ("none" for none).
pub fn label(effects: &[Effect]) -> String {
    if effects.is_empty() {
        "none".into()
    } else {
        effects
            .iter()
            .map(|e| e.name())
            .collect::<Vec<_>>()
            .join(" + ")
    }
}

/// A candidate tried in a round.
#[derive(Clone, Debug)]
pub struct Tried {
    pub round: usize,
    pub candidate: Effect,
    pub trial: Trial,
    pub kept: bool,
}

/// The whole selection.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub declared: Trial,
    pub tried: Vec<Tried>,
    /// The effects added, in order.
    pub selected: Vec<Effect>,
    pub final_trial: Trial,
    /// Whether held-out folds judged the candidates.
    pub held_out: bool,
    pub story: Vec<String>,
}

/// How a trial places the sensors and what it observes beside them.
#[derive(Clone, Copy, Default)]
pub struct Observation<'a> {
    /// The `attachment` effect's placement (the registration's without).
    pub placement: Option<&'a Fit>,
}

/// Tracks with `effects` and judges the result, the sensors placed and
/// observed as `observation` says; the windows' batches on `gpu` when
/// given ([`super::gpu_batch`]).
pub fn trial(
    tracking: &Tracking,
    prepared: &Prepared,
    effects: &[Effect],
    observation: Observation,
    gpu: Option<&GpuContext>,
    progress: &(dyn Fn(&str, usize, usize) + Sync),
) -> Result<Trial, TrackError> {
    let setup = effects::setup(tracking, effects, prepared.jaw_path.as_ref())?;
    let label = label(&setup.effects);
    let placement = observation
        .placement
        .filter(|_| setup.effects.contains(&Effect::Attachment));
    if setup.effects.contains(&Effect::Attachment) && placement.is_none() {
        return Err(TrackError::File {
            file: tracking.file.clone(),
            message: "the attachment effect needs a placement fitted on a tracking without it"
                .into(),
        });
    }
    let moved = placement.map(|f| placement::moved(&prepared.targets, f));
    let input = Input {
        tracking,
        registration: prepared.registration,
        times_s: &prepared.recording.times_s,
        targets: moved.as_deref().unwrap_or(&prepared.targets),
        folds: tracking.effects.held_out,
        gpu,
        held_out_at: placement.map(|f| f.held_out_attachments.as_slice()),
    };
    let tracked = inverse::track(&input, &setup, &|done, total| progress(&label, done, total))?;
    let names: Vec<String> = prepared.targets.iter().map(|t| t.name.clone()).collect();
    let from = match tracking.targets {
        super::file::TargetKind::Displacement => 1,
        super::file::TargetKind::Position => 0,
    };
    let errors = analysis::errors(&names, &tracked.model_mm, &tracked.target_mm, from);
    let held_out = match &tracked.held_out_mm {
        Some(h) if tracked.fold_failures.is_empty() => {
            Some(analysis::errors(&names, h, &tracked.target_mm, from))
        }
        _ => None,
    };
    let reached = tracked.model_times_s.len();
    let analysis = analysis::analyse(
        &names,
        &tracked.model_mm,
        &tracked.target_mm,
        &prepared.recording.times_s[..reached],
        from,
        tracking.recording.noise_mm,
        &prepared.covariates,
    );
    Ok(Trial {
        effects: setup.effects,
        tracked,
        errors,
        held_out,
        analysis,
        placement: placement.cloned(),
    })
}

/// The grid of the `attachment` candidate's offsets for `prepared`'s
/// targets (each from its registered point, or its `attach_m`), when the
/// tracking has the candidate.
pub fn attachment_grid(
    tracking: &Tracking,
    prepared: &Prepared,
) -> Result<Option<Grid>, TrackError> {
    if !tracking.candidates.contains(&Effect::Attachment) {
        return Ok(None);
    }
    let base: Vec<[f64; 3]> = prepared
        .placements
        .iter()
        .map(|p| {
            if p.given {
                p.attached_m
            } else {
                p.registered_m
            }
        })
        .collect();
    let e = &tracking.effects;
    Grid::of(
        &tracking.scenario.mesh,
        &base,
        e.attachment_reach_mm,
        e.attachment_step_mm,
    )
    .map(Some)
    .ok_or_else(|| TrackError::File {
        file: tracking.file.clone(),
        message: "the attachment candidate: the model has no upper surface to move the sensors on"
            .into(),
    })
}

/// Tracks the declared model, then selects among the candidates (the
/// windows' batches on `gpu` when given).
pub fn select(
    tracking: &Tracking,
    prepared: &Prepared,
    gpu: Option<&GpuContext>,
    progress: &(dyn Fn(&str, usize, usize) + Sync),
) -> Result<Outcome, TrackError> {
    let grid = attachment_grid(tracking, prepared)?;
    let observe = Observation { placement: None };
    let declared = trial(
        tracking,
        prepared,
        &tracking.declared,
        observe,
        gpu,
        progress,
    )?;
    let mut held_out = declared.held_out.is_some();
    let mut story = declared_story(tracking, prepared, &declared);
    let margin = tracking.effects.held_out_margin;
    let fit_margin = tracking.effects.in_sample_margin;
    let mut current = declared.clone();
    let mut remaining: Vec<Effect> = tracking.candidates.clone();
    let mut tried = Vec::new();
    let mut selected = Vec::new();
    let mut round = 0;
    while !remaining.is_empty() {
        round += 1;
        let trials = round_trials(
            tracking,
            prepared,
            (&current, grid.as_ref()),
            &remaining,
            round,
            gpu,
            progress,
            &mut story,
        )?;
        let threshold = (1.0 - margin) * current.criterion_mm(held_out);
        let fit_threshold = (1.0 - fit_margin) * current.errors.rmse_mm;
        let mut order: Vec<usize> = (0..trials.len()).collect();
        order.sort_by(|&a, &b| {
            let (ra, rb) = (trials[a].1.ranking(held_out), trials[b].1.ranking(held_out));
            ra.0.cmp(&rb.0).then(ra.1.total_cmp(&rb.1))
        });
        let standings: Vec<Standing> = trials.iter().map(|(_, t)| t.standing()).collect();
        let decision = decide(
            current.standing(),
            &standings,
            &order,
            held_out,
            (margin, fit_margin),
        );
        let reaches_where_current_stops = matches!(decision, Some((_, Reason::ReachesEnd)));
        let folds_reach_where_current_stop = matches!(decision, Some((_, Reason::FoldsReachEnd)));
        let kept_index = decision.map(|(i, _)| i);
        let keep = kept_index.is_some();
        for &i in &order {
            let (c, t) = &trials[i];
            if Some(i) == kept_index {
                break;
            }
            if held_out && t.criterion_mm(true) < threshold && t.errors.rmse_mm >= fit_threshold {
                story.push(format!(
                    "Not kept {}: its held-out error {:.2} mm is below {:.2} mm, but its in-sample error {:.2} mm is not {:.0} % under the current {:.2} mm: it predicts better without fitting better, as a smoother inverse would.",
                    c.name(),
                    t.criterion_mm(true),
                    threshold,
                    t.errors.rmse_mm,
                    100.0 * fit_margin,
                    current.errors.rmse_mm
                ));
            }
        }
        let best = kept_index.unwrap_or(order[0]);
        let which = if held_out { "held-out" } else { "in-sample" };
        for (i, (c, t)) in trials.into_iter().enumerate() {
            let kept = keep && i == best;
            if kept {
                story.push(if folds_reach_where_current_stop {
                    format!(
                        "Kept {}: the current model's held-out folds stop ({}), and with it every fold reaches the recording's end (held-out error {:.2} mm), fitting no worse (in-sample {:.2} mm against {:.2} mm); the rounds after it judge held-out errors.",
                        c.name(),
                        current.tracked.fold_failures.join("; "),
                        t.held_out.as_ref().map_or(f64::NAN, |h| h.rmse_mm),
                        t.errors.rmse_mm,
                        current.errors.rmse_mm
                    )
                } else if reaches_where_current_stops {
                    format!(
                        "Kept {}: the current model ({}) does not reach the recording's end, and with it the tracking does ({}).",
                        c.name(),
                        current.label(),
                        match &t.held_out {
                            Some(h) => format!("held-out error {:.2} mm", h.rmse_mm),
                            None => format!(
                                "in-sample error {:.2} mm; no held-out error, a fold stopped",
                                t.errors.rmse_mm
                            ),
                        }
                    )
                } else {
                    format!(
                        "Kept {}: its {which} error {:.2} mm is below {:.2} mm ({:.0} % under the current {:.2} mm){}.",
                        c.name(),
                        t.criterion_mm(held_out),
                        threshold,
                        100.0 * margin,
                        current.criterion_mm(held_out),
                        if held_out {
                            format!(
                                ", and its in-sample error {:.2} mm below {:.2} mm",
                                t.errors.rmse_mm, fit_threshold
                            )
                        } else {
                            String::new()
                        }
                    )
                });
                // The kept candidate joins the model for the next round.
                selected.push(c);
                remaining.retain(|r| *r != c);
                current = t.clone();
                if folds_reach_where_current_stop {
                    held_out = true;
                }
            }
            tried.push(Tried {
                round,
                candidate: c,
                trial: t,
                kept,
            });
        }
        if !keep {
            story.push(none_kept(
                &current,
                &tried,
                round,
                held_out,
                (margin, threshold),
                (fit_margin, fit_threshold),
            ));
            break;
        }
    }
    if selected.is_empty() && !declared.analysis.consistent_with_noise {
        story.push(
            "No candidate explains the residual: the model lacks something none of them adds."
                .into(),
        );
    }
    story.push(format!(
        "Final model ({}): {:.2} mm RMS (declared {:.2} mm), {:.2} mm at most.",
        current.label(),
        current.errors.rmse_mm,
        declared.errors.rmse_mm,
        current.errors.max_mm
    ));
    Ok(Outcome {
        declared,
        tried,
        selected,
        final_trial: current,
        held_out,
        story,
    })
}

/// The story's opening: the declared model's errors, where it stopped,
/// its residual's findings and, without held-out folds, why the in-sample
/// error judges the candidates.
fn declared_story(tracking: &Tracking, prepared: &Prepared, declared: &Trial) -> Vec<String> {
    let mut story = Vec::new();
    let held_out = declared.held_out.is_some();
    story.push(format!(
        "Declared model ({}): {:.2} mm RMS over {} target sensors, {:.2} mm at most{}.",
        declared.label(),
        declared.errors.rmse_mm,
        prepared.targets.len(),
        declared.errors.max_mm,
        declared
            .held_out
            .as_ref()
            .map(|h| format!("; held out {:.2} mm", h.rmse_mm))
            .unwrap_or_default()
    ));
    if let Some(why) = &declared.tracked.stopped {
        story.push(format!(
            "The declared model {why}; its errors are over the samples it reached."
        ));
    }
    story.extend(declared.analysis.findings.iter().cloned());
    if !held_out {
        story.push(if !tracking.effects.held_out {
            "The file asks for no held-out folds (effects.held_out = false): the in-sample error judges the candidates.".into()
        } else if prepared.targets.len() < 2 {
            "One target sensor: no sensor can be held out, so the in-sample error judges the candidates.".into()
        } else {
            format!(
                "A held-out fold failed ({}): the in-sample error judges the candidates.",
                declared.tracked.fold_failures.join("; ")
            )
        });
    }
    story
}

/// Round `round`'s trials: each remaining candidate added to the current
/// model's effects and tracked, in turn, each told in the story. The
/// `attachment` candidate's placement is fitted on the current model's
/// tracking, which recorded `grid`'s points; once kept, it holds.
#[allow(clippy::too_many_arguments)]
fn round_trials(
    tracking: &Tracking,
    prepared: &Prepared,
    (current, grid): (&Trial, Option<&Grid>),
    remaining: &[Effect],
    round: usize,
    gpu: Option<&GpuContext>,
    progress: &(dyn Fn(&str, usize, usize) + Sync),
    story: &mut Vec<String>,
) -> Result<Vec<(Effect, Trial)>, TrackError> {
    let mut trials = Vec::new();
    for &c in remaining {
        let mut effects = current.effects.clone();
        effects.push(c);
        let t = match (&current.placement, grid) {
            (None, Some(g)) if c == Effect::Attachment => attachment_trial(
                tracking, prepared, current, g, &effects, gpu, progress, story,
            )?,
            (placement, _) => {
                let observe = Observation {
                    placement: placement.as_ref(),
                };
                trial(tracking, prepared, &effects, observe, gpu, progress)?
            }
        };
        story.push(format!(
            "Round {round}: + {}: {:.2} mm RMS, held out {}{}.",
            c.name(),
            t.errors.rmse_mm,
            match (&t.held_out, t.tracked.fold_failures.is_empty()) {
                (Some(h), _) => format!("{:.2} mm", h.rmse_mm),
                (None, true) => "none".into(),
                (None, false) => format!("none ({})", t.tracked.fold_failures.join("; ")),
            },
            t.tracked
                .stopped
                .as_ref()
                .map(|w| format!("; {w}"))
                .unwrap_or_default()
        ));
        trials.push((c, t));
    }
    Ok(trials)
}

/// The `attachment` candidate's trial: the offset found by a compass
/// search of trackings ([`placement::compass_search`], in-sample, without
/// folds), from the current model's tracking at the registration's points
/// (offset 0); then, at the offset found, the tracking with the folds,
/// each predicting its sensor at the searched offset whose tracking fitted
/// the other sensors best. Where nothing fits better than the
/// registration's points, the trial is the current model's tracking.
#[allow(clippy::too_many_arguments)]
fn attachment_trial(
    tracking: &Tracking,
    prepared: &Prepared,
    current: &Trial,
    grid: &Grid,
    effects: &[Effect],
    gpu: Option<&GpuContext>,
    progress: &(dyn Fn(&str, usize, usize) + Sync),
    story: &mut Vec<String>,
) -> Result<Trial, TrackError> {
    let step_mm = tracking.effects.attachment_step_mm;
    let steps = (tracking.effects.attachment_reach_mm / step_mm).floor() as i64;
    // The grid's offsets are i * step (Grid::of), so they compare exactly.
    let row = |o: i64| {
        grid.offsets_mm
            .iter()
            .position(|x| x[0] == o as f64 * step_mm)
            .expect("the search stays within the grid's reach")
    };
    let points = |o: i64| -> Vec<Attachment> {
        grid.index[row(o)].iter().map(|&i| grid.points[i]).collect()
    };
    let at = |o: i64, held_out: &[i64], searched: Vec<Searched>, after_mm: f64| Fit {
        offset_mm: [o as f64 * step_mm, 0.0, 0.0],
        attachments: points(o),
        before_mm: current.errors.rmse_mm,
        after_mm,
        held_out_offsets_mm: held_out
            .iter()
            .map(|&h| [h as f64 * step_mm, 0.0, 0.0])
            .collect(),
        held_out_attachments: held_out
            .iter()
            .enumerate()
            .map(|(k, &h)| points(h)[k])
            .collect(),
        searched,
    };
    let rank = |t: &Trial| Rank {
        stopped: t.tracked.stopped.is_some(),
        rmse_mm: t.errors.rmse_mm,
    };
    let mut in_sample = tracking.clone();
    in_sample.effects.held_out = false;
    let n = prepared.targets.len();
    let mut tracked: Vec<(i64, Trial)> = Vec::new();
    let (best, seen) = placement::compass_search(steps, rank(current), |o| {
        let fit = at(o, &vec![o; n], Vec::new(), f64::NAN);
        let observe = Observation {
            placement: Some(&fit),
        };
        let t = trial(&in_sample, prepared, effects, observe, gpu, progress)?;
        story.push(format!(
            "The attachment candidate's tracking at {:+.0} mm forward: {:.2} mm RMS{}.",
            o as f64 * step_mm,
            t.errors.rmse_mm,
            t.tracked
                .stopped
                .as_ref()
                .map(|w| format!("; {w}"))
                .unwrap_or_default()
        ));
        let r = rank(&t);
        tracked.push((o, t));
        Ok::<Rank, TrackError>(r)
    })?;
    let trial_at = |o: i64| -> &Trial {
        if o == 0 {
            current
        } else {
            &tracked.iter().find(|(x, _)| *x == o).expect("tracked").1
        }
    };
    // Each fold's offset: the searched one whose tracking fitted the other
    // targets best (reaching the end first), ties to the earlier searched;
    // at the registration's points the trial is the current model's, whose
    // folds predicted there.
    let held_out: Vec<i64> = (0..n)
        .map(|k| {
            if best == 0 {
                return 0;
            }
            let others = |t: &Trial| {
                let e: Vec<f64> = t
                    .errors
                    .sensors
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != k)
                    .map(|(_, s)| s.rmse_mm * s.rmse_mm)
                    .collect();
                Rank {
                    stopped: t.tracked.stopped.is_some(),
                    rmse_mm: (e.iter().sum::<f64>() / e.len().max(1) as f64).sqrt(),
                }
            };
            let mut pick = (seen[0].0, others(trial_at(seen[0].0)));
            for &(o, _) in &seen[1..] {
                let r = others(trial_at(o));
                if r.better_than(&pick.1) {
                    pick = (o, r);
                }
            }
            pick.0
        })
        .collect();
    let searched: Vec<Searched> = seen
        .iter()
        .map(|(o, r)| Searched {
            offset_mm: *o as f64 * step_mm,
            rmse_mm: r.rmse_mm,
            reached_end: !r.stopped,
        })
        .collect();
    let fit = at(best, &held_out, searched, trial_at(best).errors.rmse_mm);
    story.push(placement_story(
        prepared,
        &fit,
        folds_run(tracking, prepared),
    ));
    if best == 0 {
        // The registration's points: the current model's tracking.
        let mut t = current.clone();
        t.effects = effects::setup(tracking, effects, prepared.jaw_path.as_ref())?.effects;
        t.placement = Some(fit);
        return Ok(t);
    }
    if !folds_run(tracking, prepared) {
        let mut t = tracked
            .into_iter()
            .find(|(o, _)| *o == best)
            .expect("tracked")
            .1;
        t.placement = Some(fit);
        return Ok(t);
    }
    let observe = Observation {
        placement: Some(&fit),
    };
    trial(tracking, prepared, effects, observe, gpu, progress)
}

/// Whether the trials run the leave-one-sensor-out folds: the file asks
/// for them and there are two target sensors at least.
pub(super) fn folds_run(tracking: &Tracking, prepared: &Prepared) -> bool {
    tracking.effects.held_out && prepared.targets.len() >= 2
}

/// The story's line of the `attachment` candidate's placement `f`, found
/// by the search; `folds`: whether the folds ran ([`folds_run`]).
fn placement_story(prepared: &Prepared, f: &Fit, folds: bool) -> String {
    let moved: Vec<String> = prepared
        .targets
        .iter()
        .zip(f.moved_m(&prepared.targets))
        .map(|(t, d)| format!("{} by {:.1} mm", t.name, d * 1e3))
        .collect();
    let fold_offsets: Vec<String> = prepared
        .targets
        .iter()
        .zip(&f.held_out_offsets_mm)
        .map(|(t, o)| format!("without {} {:+.0}", t.name, o[0]))
        .collect();
    let searched: Vec<String> = f
        .searched
        .iter()
        .map(|s| {
            format!(
                "{:+.0} mm {:.2}{}",
                s.offset_mm,
                s.rmse_mm,
                if s.reached_end { "" } else { " (stopped)" }
            )
        })
        .collect();
    let found = if f.offset_mm[0] == 0.0 {
        format!(
            "no offset fits better than the registration's points ({:.2} mm RMS)",
            f.before_mm
        )
    } else {
        format!(
            "the sensors fit best {:+.0} mm forward of where the registration put them ({:.2} mm RMS against {:.2} mm): {}",
            f.offset_mm[0],
            f.after_mm,
            f.before_mm,
            moved.join(", ")
        )
    };
    format!(
        "The attachment candidate, tracked at {} offsets ({}): {found}{}.",
        f.searched.len(),
        searched.join(", "),
        if folds {
            format!(
                "; the folds' offsets (mm, the searched tracking that fitted the other sensors best) {}",
                fold_offsets.join(", ")
            )
        } else {
            String::new()
        }
    )
}

/// The story's line when round `round` keeps no candidate: the errors
/// cannot be compared (`threshold` infinite: the current model has no
/// held-out error, or no model reaches the recording's end), or none
/// lowers the error compared (held-out or in-sample) by its margin
/// (`criterion`: the margin and the threshold) and the in-sample error by
/// its own (`fit`).
fn none_kept(
    current: &Trial,
    tried: &[Tried],
    round: usize,
    held_out: bool,
    criterion: (f64, f64),
    fit: (f64, f64),
) -> String {
    let (margin, threshold) = criterion;
    let which = if held_out { "held-out" } else { "in-sample" };
    let best = tried
        .iter()
        .filter(|t| t.round == round)
        .map(|t| t.trial.criterion_mm(held_out))
        .fold(f64::INFINITY, f64::min);
    if !threshold.is_finite() && current.tracked.stopped.is_none() {
        format!(
            "The current model ({}) has no {which} error (a fold stopped): the candidates cannot be compared with it, and none is kept.",
            current.label()
        )
    } else if !threshold.is_finite() {
        format!(
            "Neither the current model ({}) nor any candidate reaches the recording's end: their errors cannot be compared, and none is kept.",
            current.label()
        )
    } else if !best.is_finite() {
        let stops: Vec<String> = tried
            .iter()
            .filter(|t| t.round == round)
            .map(|t| match &t.trial.tracked.stopped {
                Some(why) => format!("+ {} {why}", t.candidate.name()),
                None => format!(
                    "+ {}: a fold stopped, no held-out error",
                    t.candidate.name()
                ),
            })
            .collect();
        format!(
            "No candidate's {which} error can be compared with the current model's ({}), which reaches the recording's end: {}. None is kept.",
            current.label(),
            stops.join("; ")
        )
    } else if best < threshold {
        format!(
            "No candidate lowers both the {which} error by {:.0} % ({:.2} mm needed) and the in-sample error by {:.0} % ({:.2} mm needed): none is kept.",
            100.0 * margin,
            threshold,
            100.0 * fit.0,
            fit.1
        )
    } else {
        format!(
            "No candidate lowers the {which} error by {:.0} % ({:.2} mm needed, the best reached {:.2} mm): none is kept.",
            100.0 * margin,
            threshold,
            best
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn standing(reaches_end: bool, held_out_mm: Option<f64>, rmse_mm: f64) -> Standing {
        Standing {
            reaches_end,
            folds_failed: reaches_end && held_out_mm.is_none(),
            held_out_mm,
            rmse_mm,
        }
    }

    const MARGINS: (f64, f64) = (0.1, 0.1);

    /// The three rules, in their order, on the standings of the real
    /// sentence's rounds and on their edges.
    #[test]
    fn a_round_keeps_by_the_first_rule_that_applies() {
        // The current model stops: the best that reaches the end, whatever
        // its errors.
        let stops = standing(false, None, 4.0);
        let trials = [standing(true, None, 6.0), standing(false, None, 3.0)];
        assert_eq!(
            decide(stops, &trials, &[0, 1], true, MARGINS),
            Some((0, Reason::ReachesEnd))
        );
        // Held-out errors judged: both errors lowered by a tenth.
        let current = standing(true, Some(2.0), 1.0);
        let trials = [
            standing(true, Some(1.5), 0.95), // predicts better, fits no better
            standing(true, Some(1.7), 0.8),
        ];
        assert_eq!(
            decide(current, &trials, &[0, 1], true, MARGINS),
            Some((1, Reason::Lowers))
        );
        assert_eq!(decide(current, &trials[..1], &[0], true, MARGINS), None);
        // The real sentence, 2026-12-24: the declared model reaches the end
        // but its folds stop, so in-sample errors are judged (4.16 mm);
        // the jaw's tracking stops, active stiffening's folds all reach the
        // end (held out 6.67 mm) and it fits better by 5.5 % only.
        let declared = standing(true, None, 4.16);
        let trials = [
            standing(true, Some(6.67), 3.93),
            standing(false, None, 5.10),
        ];
        assert_eq!(
            decide(declared, &trials, &[0, 1], false, MARGINS),
            Some((0, Reason::FoldsReachEnd))
        );
        // ... not if it fitted worse, nor where held-out errors are judged
        // already, nor where the current model's folds reached the end.
        let worse = [standing(true, Some(6.67), 4.2)];
        assert_eq!(decide(declared, &worse, &[0], false, MARGINS), None);
        assert_eq!(decide(declared, &trials, &[0, 1], true, MARGINS), None);
        let single_target = Standing {
            folds_failed: false,
            ..declared
        };
        assert_eq!(
            decide(single_target, &trials, &[0, 1], false, MARGINS),
            None
        );
        // Among several whose folds reach the end, the lowest held-out error.
        let trials = [
            standing(true, Some(6.0), 4.1),
            standing(true, Some(5.0), 4.15),
        ];
        assert_eq!(
            decide(declared, &trials, &[0, 1], false, MARGINS),
            Some((1, Reason::FoldsReachEnd))
        );
        // A candidate that lowers the in-sample error by a tenth goes first.
        let trials = [standing(true, None, 3.5), standing(true, Some(5.0), 4.0)];
        assert_eq!(
            decide(declared, &trials, &[0, 1], false, MARGINS),
            Some((0, Reason::Lowers))
        );
    }
}
