//! Calibration: fit the declared model to measured data, analyse the
//! residual, try the candidate effects the model lacks, keep them one by
//! one while the data demand them, and report the error before and after
//! each.
//!
//! - [`experiment`]: the experiment file (TOML) and datasets (CSV), strict.
//! - [`forward`]: the forward models (homogeneous closed forms of the
//!   element's own law for uniaxial, equibiaxial, pure shear and simple
//!   shear, the solver for compression and indentation).
//! - [`fit`]: bounded Levenberg-Marquardt with standard errors.
//! - [`residual`]: runs and autocorrelation tests, structure of the residual.
//! - [`report`]: report.md, report.json; [`plot`]: PNG plots.
//!
//! Weighting: each dataset's residual is divided by its declared noise, or
//! without one by 1% of the RMS of its data (so datasets in different units
//! weigh alike). Information criteria use the Gaussian likelihood with the
//! weighted residual sum of squares: BIC = n ln(RSS/n) + k ln n,
//! AIC = n ln(RSS/n) + 2k.
//!
//! Forward selection: round by round, every remaining candidate is added to
//! the current model (the declared one in the first round, then the declared
//! one with the effects kept so far) and the whole is refitted from the
//! current fit. A candidate is demanded when it lowers the current model's
//! BIC by more than 10 ("very strong" evidence, Kass & Raftery 1995) with a
//! converged refit and a law stable over the data; of those, the one with
//! the lowest BIC is kept and becomes part of the model for the next round.
//! The rounds stop when no remaining candidate is demanded or none is left.

pub mod experiment;
pub mod fit;
pub mod forward;
pub mod plot;
pub mod report;
pub mod residual;

use experiment::{parameter_range, parameter_unit, Dataset, Experiment, Kind};
use fit::{levenberg_marquardt, FitResult, FreeParam};
use residual::Analysis;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Why a calibration could not run.
#[derive(Debug, thiserror::Error)]
pub enum CalibrateError {
    #[error("{path}: {message}")]
    Io { path: PathBuf, message: String },
    #[error("{file}:{line}:{column}: {key}{}{message}", if key.is_empty() { "" } else { ": " })]
    Experiment {
        file: String,
        line: usize,
        column: usize,
        key: String,
        message: String,
    },
    #[error("{file}:{line}:{column}: {}{message}", if key.is_empty() { String::new() } else { format!("column {key}: ") })]
    Data {
        file: String,
        line: usize,
        column: usize,
        key: String,
        message: String,
    },
    #[error("the fit of the {model} model failed: {message}")]
    Fit { model: String, message: String },
}

/// BIC drop a candidate must achieve to be kept.
pub const BIC_THRESHOLD: f64 = 10.0;

/// One parameter estimate.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Estimate {
    pub value: f64,
    /// Standard error (null when the parameter was held fixed or is not identifiable).
    pub std_error: Option<f64>,
    pub unit: &'static str,
    pub free: bool,
}

/// Error of one dataset.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DatasetError {
    pub name: String,
    pub unit: &'static str,
    pub rmse: f64,
    /// RMSE / (max - min of the data).
    pub nrmse: f64,
}

/// A fitted model.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FitSummary {
    /// The model's name: "declared" or the candidate effect.
    pub name: String,
    pub params: BTreeMap<String, Estimate>,
    /// RMSE over all samples of all datasets, in their unit.
    pub rmse: f64,
    /// Mean of the datasets' NRMSE.
    pub nrmse: f64,
    pub datasets: Vec<DatasetError>,
    pub bic: f64,
    pub aic: f64,
    pub n: usize,
    pub k: usize,
    pub converged: bool,
    pub at_bounds: Vec<String>,
    /// Whether the fitted law is stable over the data's range.
    pub stability: Stability,
    /// Predictions per dataset (for plots).
    #[serde(skip)]
    pub predictions: Vec<Vec<f64>>,
}

/// The stability of a fitted law over the data's range: its equilibrium
/// tangent stiffness, dP/dl of the incompressible nominal stress P(l) of
/// the dataset's stretch test (uniaxial, equibiaxial, pure shear) for a
/// stretch dataset, dtau/dgamma of the simple-shear stress for a shear one,
/// at [`STABILITY_POINTS`] points from the undeformed state to
/// each end of the dataset's range. A law whose tangent is not positive
/// there softens under load within the data: it fits a curve, it is not a
/// material law. (The solver kinds refuse any law unstable at some strain,
/// [`crate::model::TissueParams::validate`], so they pass by construction.)
#[derive(Clone, Debug, serde::Serialize)]
pub struct Stability {
    pub stable: bool,
    /// The least tangent found, Pa (None without a homogeneous dataset).
    pub min_tangent_pa: Option<f64>,
    /// The dataset, and the stretch or shear (`drive`) where it is found.
    pub dataset: Option<String>,
    pub drive: Option<&'static str>,
    pub at: Option<f64>,
}

/// Points of the stability check over each dataset's range.
pub const STABILITY_POINTS: usize = 400;

/// The stability ([`Stability`]) of `tissue` over the datasets' ranges:
/// of its isotropic matrix, without a fibre reinforcement, which only adds
/// tangent stiffness (leaving it out is conservative).
pub fn stability(datasets: &[Dataset], tissue: &crate::model::TissueParams) -> Stability {
    use crate::terms::{ogden, yeoh};
    let (y, o) = (&tissue.yeoh, &tissue.ogden);
    let mut least: Option<(f64, &Dataset, f64)> = None;
    for ds in datasets {
        let law: &dyn Fn(f64) -> f64 = match ds.kind {
            Kind::Uniaxial => {
                &|l| yeoh::uniaxial_nominal_stress(y, l) + ogden::uniaxial_nominal_stress(o, l)
            }
            Kind::Equibiaxial => &|l| {
                yeoh::equibiaxial_nominal_stress(y, l) + ogden::equibiaxial_nominal_stress(o, l)
            },
            Kind::PureShear => {
                &|l| yeoh::pure_shear_nominal_stress(y, l) + ogden::pure_shear_nominal_stress(o, l)
            }
            Kind::Shear => &|g| yeoh::simple_shear_stress(y, g) + ogden::simple_shear_stress(o, g),
            Kind::Compression | Kind::Indentation => continue,
        };
        let rest = ds.kind.rest();
        let lo = ds.drive.iter().fold(rest, |a, b| a.min(*b));
        let hi = ds.drive.iter().fold(rest, |a, b| a.max(*b));
        let h = 1e-6 * (hi - lo).max(1e-9);
        for i in 0..=STABILITY_POINTS {
            let x = lo + (hi - lo) * i as f64 / STABILITY_POINTS as f64;
            let tangent = (law(x + h) - law(x - h)) / (2.0 * h);
            if least.as_ref().map(|l| tangent < l.0).unwrap_or(true) {
                least = Some((tangent, ds, x));
            }
        }
    }
    match least {
        Some((t, ds, x)) => Stability {
            stable: t > 0.0,
            min_tangent_pa: Some(t),
            dataset: Some(ds.name.clone()),
            drive: Some(ds.drive_name()),
            at: Some(x),
        },
        None => Stability {
            stable: true,
            min_tangent_pa: None,
            dataset: None,
            drive: None,
            at: None,
        },
    }
}

/// A candidate effect's outcome.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Candidate {
    pub name: String,
    /// Whether it could be tried on these data.
    pub tried: bool,
    pub note: String,
    pub params: BTreeMap<String, Estimate>,
    pub rmse: Option<f64>,
    pub nrmse: Option<f64>,
    pub bic: Option<f64>,
    pub aic: Option<f64>,
    /// BIC of the candidate minus BIC of the model it was added to (the
    /// declared one in the first round).
    pub delta_bic: Option<f64>,
    pub delta_aic: Option<f64>,
    pub demanded: bool,
    /// Whether its residual is consistent with noise in every dataset.
    pub explains_residual: Option<bool>,
    #[serde(skip)]
    pub fit: Option<FitSummary>,
}

/// The residual verdict of a fit.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ResidualSummary {
    pub consistent_with_noise: bool,
    pub structure: Vec<Analysis>,
}

/// Folds of the held-out check.
pub const HELD_OUT_FOLDS: usize = 5;

/// Blocked cross-validation of a fitted model: every dataset is cut into
/// [`HELD_OUT_FOLDS`] contiguous blocks of samples; for each fold k the
/// model is refitted without block k of every dataset (from the full fit's
/// values) and its prediction of the left-out samples is scored. Contiguous
/// blocks, not random samples, so that a fold asks the model to predict a
/// stretch of the history it has not seen (the end of the hold, the
/// unloading), which is what overfitting and a missing effect fail at.
#[derive(Clone, Debug, serde::Serialize)]
pub struct HeldOut {
    pub folds: usize,
    /// RMSE over the left-out samples of all folds, in the data's unit.
    pub rmse: f64,
    /// RMSE of each fold's left-out samples.
    pub fold_rmse: Vec<f64>,
}

/// The fold of sample `i` of `n`.
fn fold_of(i: usize, n: usize) -> usize {
    i * HELD_OUT_FOLDS / n.max(1)
}

/// The held-out check of `spec` fitted as `fitted`.
fn held_out(exp: &Experiment, spec: &Spec, fitted: &FitSummary) -> Result<HeldOut, String> {
    let mut spec = spec.clone();
    for fp in spec.free.iter_mut() {
        fp.start = fitted.params[&fp.name].value;
    }
    let sizes: Vec<usize> = exp.datasets.iter().map(|d| d.data.len()).collect();
    let (mut sq_all, mut n_all) = (0.0, 0usize);
    let mut fold_rmse = Vec::with_capacity(HELD_OUT_FOLDS);
    for k in 0..HELD_OUT_FOLDS {
        let keep = |d: usize, i: usize| fold_of(i, sizes[d]) != k;
        // Each fold starts at the full fit, a few iterations from its own
        // optimum: solver-driven folds are capped at 4 (each costs k + 1
        // solver runs).
        let cap = uses_solver(exp).then_some(4);
        let (fit, _) = fit_spec_on(exp, &spec, &keep, cap).map_err(|e| format!("fold {k}: {e}"))?;
        let (mut sq, mut n) = (0.0, 0usize);
        for (d, (ds, pred)) in exp.datasets.iter().zip(&fit.predictions).enumerate() {
            for (i, (m, y)) in pred.iter().zip(&ds.data).enumerate() {
                if !keep(d, i) {
                    sq += (m - y) * (m - y);
                    n += 1;
                }
            }
        }
        fold_rmse.push((sq / n.max(1) as f64).sqrt());
        sq_all += sq;
        n_all += n;
    }
    Ok(HeldOut {
        folds: HELD_OUT_FOLDS,
        rmse: (sq_all / n_all.max(1) as f64).sqrt(),
        fold_rmse,
    })
}

/// The whole calibration.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Report {
    pub experiment: String,
    pub datasets: Vec<String>,
    pub declared: FitSummary,
    pub residual: ResidualSummary,
    /// The first round's candidates, each added to the declared model
    /// (`rounds[0].candidates`).
    pub candidates: Vec<Candidate>,
    /// Every round of the forward selection, in order.
    pub rounds: Vec<Round>,
    /// The first effect kept (None when none is): the whole selection of a
    /// single-effect calibration; `selected_effects` lists every one.
    pub selected: Option<String>,
    /// The effects kept, in the order they were kept.
    pub selected_effects: Vec<SelectedEffect>,
    #[serde(rename = "final")]
    pub final_fit: FitSummary,
    pub final_residual: ResidualSummary,
    pub improvement: f64,
    /// The held-out check ([`HeldOut`]) of the declared and the final
    /// model, or why it could not be made.
    pub held_out: HeldOutCheck,
    /// The prediction of the `[[validation]]` datasets (never fitted) by
    /// the declared and the final model.
    pub validation: Vec<Validation>,
    /// The story, line by line.
    pub story: Vec<String>,
}

impl Report {
    /// The effects of the final model joined by " + " ("none" without one).
    pub fn final_effects(&self) -> String {
        if self.selected_effects.is_empty() {
            "none".into()
        } else {
            self.selected_effects
                .iter()
                .map(|k| k.name.as_str())
                .collect::<Vec<_>>()
                .join(" + ")
        }
    }
}

/// One round of the forward selection: the remaining candidates, each
/// added to the current model and refitted.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Round {
    /// The model the candidates were added to: "declared", or the effects
    /// kept so far joined by " + ".
    pub base: String,
    pub candidates: Vec<Candidate>,
    /// The candidate kept in this round (None: none was demanded, and the
    /// selection stopped).
    pub kept: Option<String>,
}

/// One effect kept by the forward selection, with the error of the model
/// before and after it was added.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SelectedEffect {
    pub name: String,
    /// RMSE over all samples of the model it was added to, in the data's unit.
    pub rmse_before: f64,
    /// RMSE with it.
    pub rmse_after: f64,
    /// BIC with it minus BIC without it (below -[`BIC_THRESHOLD`]).
    pub delta_bic: f64,
}

/// A model's prediction of a dataset it was not fitted to.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Prediction {
    pub rmse: f64,
    /// RMSE / (max - min of the data).
    pub nrmse: f64,
    /// The predicted measurement at every sample (for plots).
    #[serde(skip)]
    pub values: Vec<f64>,
}

/// The prediction of one `[[validation]]` dataset by the declared and the
/// final model (None, with the reason in `note`, where the forward model
/// failed), and the stability of each law over this dataset's range,
/// which the fit did not see.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Validation {
    pub name: String,
    pub unit: &'static str,
    pub samples: usize,
    pub declared: Option<Prediction>,
    #[serde(rename = "final")]
    pub final_fit: Option<Prediction>,
    pub declared_stability: Stability,
    pub final_stability: Stability,
    pub note: String,
}

/// The values of every parameter of a fit, free and fixed.
fn fitted_values(fit: &FitSummary) -> BTreeMap<String, f64> {
    fit.params
        .iter()
        .map(|(k, e)| (k.clone(), e.value))
        .collect()
}

/// The prediction of `ds` by the fitted `fit`.
fn predict_with(fit: &FitSummary, ds: &Dataset) -> Result<Prediction, String> {
    let phys = forward::physical(&fitted_values(fit))?;
    let values = forward::predict(&phys, ds)?;
    let (rmse, nrmse) = errors_of(&values, &ds.data);
    Ok(Prediction {
        rmse,
        nrmse,
        values,
    })
}

/// RMSE of `pred` against `data`, and that RMSE over the data's range.
fn errors_of(pred: &[f64], data: &[f64]) -> (f64, f64) {
    let s2: f64 = pred.iter().zip(data).map(|(m, d)| (m - d) * (m - d)).sum();
    let rmse = (s2 / data.len() as f64).sqrt();
    let range = data.iter().fold(f64::NEG_INFINITY, |a, b| a.max(*b))
        - data.iter().fold(f64::INFINITY, |a, b| a.min(*b));
    (rmse, rmse / range.max(1e-300))
}

/// The prediction of every validation dataset by both fits.
fn validate(exp: &Experiment, declared: &FitSummary, final_fit: &FitSummary) -> Vec<Validation> {
    exp.validation
        .iter()
        .map(|ds| {
            let mut notes = Vec::new();
            let mut run = |which: &str, fit: &FitSummary| match predict_with(fit, ds) {
                Ok(p) => Some(p),
                Err(e) => {
                    notes.push(format!("{which}: the forward model failed: {e}"));
                    None
                }
            };
            let (d, f) = (run("declared", declared), run("final", final_fit));
            let tissue_of = |fit: &FitSummary| {
                forward::physical(&fitted_values(fit))
                    .map(|p| p.tissue)
                    .ok()
            };
            let stability_of = |fit: &FitSummary| match tissue_of(fit) {
                Some(t) => stability(std::slice::from_ref(ds), &t),
                None => fit.stability.clone(),
            };
            Validation {
                name: ds.name.clone(),
                unit: ds.measured.unit(),
                samples: ds.data.len(),
                declared: d,
                final_fit: f,
                declared_stability: stability_of(declared),
                final_stability: stability_of(final_fit),
                note: notes.join("; "),
            }
        })
        .collect()
}

/// The story of the validation: each dataset's prediction error against
/// the fit's own, so that a model that fits and does not predict shows as
/// one.
fn tell_validation(story: &mut Vec<String>, v: &[Validation], final_fit: &FitSummary) {
    if v.is_empty() {
        return;
    }
    story.push(format!(
        "Prediction of the {} validation dataset(s), never fitted, with the fitted parameters (the fitted datasets' NRMSE: {:.2}%):",
        v.len(),
        100.0 * final_fit.nrmse
    ));
    let pct = |p: &Option<Prediction>| {
        p.as_ref()
            .map(|p| format!("RMSE {:.4e}, NRMSE {:.2}%", p.rmse, 100.0 * p.nrmse))
            .unwrap_or_else(|| "failed".into())
    };
    for x in v {
        story.push(format!(
            "  {:<13} declared {}; final {}{}",
            x.name,
            pct(&x.declared),
            pct(&x.final_fit),
            if x.note.is_empty() {
                String::new()
            } else {
                format!(" ({})", x.note)
            }
        ));
        if let Some(p) = &x.final_fit {
            if p.nrmse > 2.0 * final_fit.nrmse {
                story.push(format!(
                    "    the final model predicts {} {:.1} times worse than it fits its own data: it fits, it does not predict these data",
                    x.name,
                    p.nrmse / final_fit.nrmse.max(1e-300)
                ));
            }
        }
        if !x.final_stability.stable {
            story.push(format!(
                "    warning: on {}, {}",
                x.name,
                unstable_note(&x.final_stability)
            ));
        }
    }
}

/// The held-out errors before and after.
#[derive(Clone, Debug, serde::Serialize)]
pub struct HeldOutCheck {
    pub declared: Option<HeldOut>,
    #[serde(rename = "final")]
    pub final_fit: Option<HeldOut>,
    /// Held-out RMSE declared / final (1 when nothing was added).
    pub improvement: Option<f64>,
    /// Why a check is missing, if one is.
    pub note: String,
}

/// Weight (1 / scale) of each dataset's residual.
fn dataset_scale(ds: &Dataset) -> f64 {
    ds.noise.unwrap_or_else(|| {
        let rms = (ds.data.iter().map(|v| v * v).sum::<f64>() / ds.data.len() as f64).sqrt();
        (0.01 * rms).max(1e-300)
    })
}

/// A model to fit: the free parameters and the fixed values.
#[derive(Clone, Debug)]
struct Spec {
    name: String,
    free: Vec<FreeParam>,
    fixed: BTreeMap<String, f64>,
}

fn free_param(name: &str, start: f64, exp: &Experiment) -> FreeParam {
    let (lo, hi) = exp
        .model
        .bounds
        .get(name)
        .copied()
        .unwrap_or_else(|| parameter_range(name));
    let log = matches!(name, "c10" | "bulk_modulus" | "density") || name.starts_with("tau");
    let scale = match parameter_unit(name) {
        Some("Pa") => exp
            .model
            .start
            .get("c10")
            .copied()
            .unwrap_or(100.0)
            .abs()
            .max(1.0),
        _ => 1.0,
    };
    FreeParam {
        name: name.into(),
        start,
        lo,
        hi,
        log,
        scale,
    }
}

fn uses_solver(exp: &Experiment) -> bool {
    exp.datasets.iter().any(|d| !d.kind.homogeneous())
}

/// Fits `spec` to every dataset jointly.
fn fit_spec(exp: &Experiment, spec: &Spec) -> Result<(FitSummary, FitResult), String> {
    fit_spec_on(exp, spec, &|_, _| true, None)
}

/// Fits `spec` to the samples `(dataset, sample)` that `used` accepts; the
/// summary's errors and predictions cover every sample.
fn fit_spec_on(
    exp: &Experiment,
    spec: &Spec,
    used: &dyn Fn(usize, usize) -> bool,
    max_iterations: Option<usize>,
) -> Result<(FitSummary, FitResult), String> {
    let scales: Vec<f64> = exp.datasets.iter().map(dataset_scale).collect();
    let values_of = |p: &[f64]| {
        let mut v = spec.fixed.clone();
        for (fp, x) in spec.free.iter().zip(p) {
            v.insert(fp.name.clone(), *x);
        }
        v
    };
    let residual = |p: &[f64]| -> Result<Vec<f64>, String> {
        let phys = forward::physical(&values_of(p))?;
        let mut r = Vec::new();
        for (k, (ds, s)) in exp.datasets.iter().zip(&scales).enumerate() {
            let pred =
                forward::predict(&phys, ds).map_err(|e| format!("dataset {}: {e}", ds.name))?;
            r.extend(
                pred.iter()
                    .zip(&ds.data)
                    .enumerate()
                    .filter(|(i, _)| used(k, *i))
                    .map(|(_, (m, d))| (m - d) / s),
            );
        }
        Ok(r)
    };
    let solver = uses_solver(exp);
    let result = levenberg_marquardt(
        &spec.free,
        &residual,
        if solver { 1e-3 } else { 1e-6 },
        max_iterations.unwrap_or(if solver { 30 } else { 200 }),
    )?;
    let values = values_of(&result.params);
    let phys = forward::physical(&values)?;
    let mut predictions = Vec::new();
    let mut datasets = Vec::new();
    let mut sq = 0.0;
    let mut n = 0;
    for ds in &exp.datasets {
        let pred = forward::predict(&phys, ds)?;
        let s2: f64 = pred
            .iter()
            .zip(&ds.data)
            .map(|(m, d)| (m - d) * (m - d))
            .sum();
        let rmse = (s2 / ds.data.len() as f64).sqrt();
        let range = ds.data.iter().fold(f64::NEG_INFINITY, |a, b| a.max(*b))
            - ds.data.iter().fold(f64::INFINITY, |a, b| a.min(*b));
        sq += s2;
        n += ds.data.len();
        datasets.push(DatasetError {
            name: ds.name.clone(),
            unit: ds.measured.unit(),
            rmse,
            nrmse: rmse / range.max(1e-300),
        });
        predictions.push(pred);
    }
    let k = spec.free.len();
    let nf = n as f64;
    let ll = nf * (result.cost / nf).max(1e-300).ln();
    let mut params = BTreeMap::new();
    for (name, v) in &spec.fixed {
        params.insert(
            name.clone(),
            Estimate {
                value: *v,
                std_error: None,
                unit: parameter_unit(name).unwrap_or(""),
                free: false,
            },
        );
    }
    for (i, fp) in spec.free.iter().enumerate() {
        let se = result.std_errors[i];
        params.insert(
            fp.name.clone(),
            Estimate {
                value: result.params[i],
                std_error: if se.is_finite() { Some(se) } else { None },
                unit: parameter_unit(&fp.name).unwrap_or(""),
                free: true,
            },
        );
    }
    let summary = FitSummary {
        name: spec.name.clone(),
        params,
        rmse: (sq / nf).sqrt(),
        nrmse: datasets.iter().map(|d| d.nrmse).sum::<f64>() / datasets.len() as f64,
        datasets,
        bic: ll + k as f64 * nf.ln(),
        aic: ll + 2.0 * k as f64,
        n,
        k,
        converged: result.converged,
        at_bounds: result.at_bounds.clone(),
        stability: stability(&exp.datasets, &phys.tissue),
        predictions,
    };
    Ok((summary, result))
}

fn analyse_fit(exp: &Experiment, fit: &FitSummary) -> ResidualSummary {
    let kd = fit.k as f64 / exp.datasets.len() as f64;
    let structure: Vec<Analysis> = exp
        .datasets
        .iter()
        .zip(&fit.predictions)
        .map(|(ds, pred)| {
            let r: Vec<f64> = pred.iter().zip(&ds.data).map(|(m, d)| m - d).collect();
            residual::analyse(
                &ds.name,
                &ds.time_s,
                &ds.drive,
                ds.kind.rest(),
                &r,
                ds.noise,
                kd,
            )
        })
        .collect();
    ResidualSummary {
        consistent_with_noise: structure.iter().all(|a| a.consistent_with_noise),
        structure,
    }
}

/// The declared model's spec.
fn declared_spec(exp: &Experiment) -> Spec {
    let mut fixed = BTreeMap::new();
    for (k, v) in &exp.model.start {
        if !exp.model.fit.contains(k) {
            fixed.insert(k.clone(), *v);
        }
    }
    let free = exp
        .model
        .fit
        .iter()
        .map(|n| free_param(n, exp.model.start[n], exp))
        .collect();
    Spec {
        name: "declared".into(),
        free,
        fixed,
    }
}

/// The name of the model `base` with the effect `effect` added:
/// "declared" with viscoelastic is "viscoelastic", "viscoelastic" with
/// friction "viscoelastic + friction".
fn with_effect(base: &str, effect: &str) -> String {
    if base == "declared" {
        effect.to_string()
    } else {
        format!("{base} + {effect}")
    }
}

/// Variants (added parameters with start values) of a candidate added to
/// the current model (`spec` fitted as `current`), or why it cannot be
/// tried: not applicable to these data, or its parameter already free,
/// declared so or added by an effect kept before.
fn candidate_variants(
    exp: &Experiment,
    spec: &Spec,
    name: &str,
    current: &FitSummary,
) -> Result<Vec<Vec<(String, f64)>>, String> {
    let already = |p: &str| -> Result<(), String> {
        if exp.model.fit.iter().any(|f| f == p) {
            Err(format!("already declared ({p} is a free parameter)"))
        } else if spec.free.iter().any(|f| f.name == p) {
            Err(format!(
                "already in the model ({p} was added by {})",
                spec.name
            ))
        } else {
            Ok(())
        }
    };
    // The Yeoh law's own extensions are no extensions of an Ogden law.
    let not_after_ogden = || -> Result<(), String> {
        if spec.free.iter().any(|f| f.name == "ogden_mu1") {
            Err("not applicable: the model's isochoric law is Ogden's now, not Yeoh's".into())
        } else {
            Ok(())
        }
    };
    // The added stiffnesses are sized by the current C10, or by half the
    // shear modulus once an Ogden law holds it (C10 then sits at its floor).
    let c10 = if current.params.contains_key("ogden_mu1") {
        0.5 * shear_modulus(current)
    } else {
        current.params.get("c10").map(|e| e.value).unwrap_or(192.0)
    };
    let t_span = exp
        .datasets
        .iter()
        .map(|d| d.time_s[d.time_s.len() - 1] - d.time_s[0])
        .fold(0.0, f64::max);
    let solver = uses_solver(exp);
    match name {
        "viscoelastic" => {
            already("g1")?;
            let mut v = vec![];
            let one: &[f64] = if solver { &[0.1] } else { &[0.01, 0.1, 0.5] };
            for f in one {
                v.push(vec![("g1".into(), 0.5), ("tau1".into(), f * t_span)]);
            }
            let two: &[(f64, f64)] = if solver {
                &[]
            } else {
                &[(0.005, 0.2), (0.02, 0.5)]
            };
            for (a, b) in two {
                v.push(vec![
                    ("g1".into(), 0.5),
                    ("tau1".into(), a * t_span),
                    ("g2".into(), 0.5),
                    ("tau2".into(), b * t_span),
                ]);
            }
            Ok(v)
        }
        "yeoh_c30" => {
            already("c30")?;
            not_after_ogden()?;
            Ok(vec![vec![("c30".into(), 0.01 * c10)]])
        }
        "mooney_c01" => {
            already("c01")?;
            not_after_ogden()?;
            Ok(vec![vec![("c01".into(), 0.1 * c10)]])
        }
        "compressible" => {
            already("bulk_modulus")?;
            let mu = 2.0 * c10;
            Ok(vec![
                vec![("bulk_modulus".into(), 3.0 * mu)],
                vec![("bulk_modulus".into(), 30.0 * mu)],
            ])
        }
        "friction" => {
            already("friction")?;
            if !solver {
                return Err("not applicable: no compression or indentation dataset (homogeneous tests have no plate contact)".into());
            }
            let slides = exp.datasets.iter().any(|d| match d.specimen {
                experiment::Specimen::Block { plates, .. } => {
                    plates == experiment::Plates::Frictionless
                }
                experiment::Specimen::Indented { .. } => true,
                experiment::Specimen::Homogeneous => false,
            });
            if !slides {
                return Err("not applicable: every plate is bonded (nothing slides)".into());
            }
            // Coulomb friction of the plates or the punch (contact obstacles
            // with the solver's stick/slip law, forward::solver_with_friction).
            Ok(vec![vec![("friction".into(), 0.2)]])
        }
        "anisotropic" => {
            already("fibre_stiffness")?;
            let undeclared: Vec<&str> = exp
                .datasets
                .iter()
                .chain(&exp.validation)
                .filter(|d| d.fibre.is_none())
                .map(|d| d.name.as_str())
                .collect();
            if undeclared.len() == exp.datasets.len() + exp.validation.len() {
                return Err("not applicable: no dataset declares its fibre direction (fibre = \"along\" | \"across\" | [x, y, z])".into());
            }
            if !undeclared.is_empty() {
                return Err(format!(
                    "not applicable: {} declare(s) no fibre direction, and a reinforcement needs one in every dataset",
                    undeclared.join(", ")
                ));
            }
            // The muscle's passive fibre law along each dataset's fibre
            // (crate::terms::anisotropy): its stiffness alone at the
            // muscle's exponent, or with the exponent.
            Ok(vec![
                vec![("fibre_stiffness".into(), c10)],
                vec![
                    ("fibre_stiffness".into(), c10),
                    ("fibre_exponent".into(), 6.6),
                ],
            ])
        }
        "nonlinear_viscoelastic" => {
            already("strain_sensitivity")?;
            // Relaxation whose strength depends on the strain: the Prony
            // weights g_i max(0, 1 + beta (I1bar - 3)) (crate::terms::prony)
            // on the model's own Prony terms, beta > 0 relaxing more and
            // beta < 0 less the further the tissue is deformed. It builds
            // on relaxation the model already has, so that its one
            // parameter is tested against the quasi-linear series it
            // extends (tried from scratch, it would be kept in place of
            // viscoelastic for a tiny gain, beta standing in for another
            // effect and carried on unidentified).
            let has_prony = spec.free.iter().any(|f| f.name == "g1")
                || spec.fixed.get("g1").is_some_and(|g| *g > 0.0);
            if !has_prony {
                return Err(if exp.candidates.iter().any(|c| c == BUILDS_ON.1) {
                    format!(
                        "waits for {0}: it builds on the relaxation of {0}, which the model has not got yet",
                        BUILDS_ON.1
                    )
                } else {
                    format!(
                        "not applicable: it builds on Prony terms, and the model has none (declare g1 and tau1, or add {} to the candidates)",
                        BUILDS_ON.1
                    )
                });
            }
            // beta starts at 1 (beta is fitted on a linear scale, so the
            // fit reaches either sign from there).
            Ok(vec![vec![("strain_sensitivity".into(), 1.0)]])
        }
        "ogden" => {
            already("ogden_mu1")?;
            if !spans_tension_and_compression(&exp.datasets) {
                return Err("not applicable: the data do not span both tension and compression, the asymmetry an Ogden exponent is tried for".into());
            }
            // An Ogden law in place of the Yeoh polynomial
            // (crate::terms::ogden; the Yeoh terms are held at nothing,
            // [`replaced_by`]), its shear modulus started at the current
            // one: one term at exponents of either sign (negative: stiffer
            // in compression than in tension), and two terms of opposite
            // signs.
            let mu = shear_modulus(current);
            let one: &[f64] = if solver {
                &[-4.0, 4.0]
            } else {
                &[-8.0, -2.0, 2.0, 8.0]
            };
            let mut v: Vec<Vec<(String, f64)>> = one
                .iter()
                .map(|a| vec![("ogden_mu1".into(), mu), ("ogden_alpha1".into(), *a)])
                .collect();
            if !solver {
                v.push(vec![
                    ("ogden_mu1".into(), 0.5 * mu),
                    ("ogden_alpha1".into(), -8.0),
                    ("ogden_mu2".into(), 0.5 * mu),
                    ("ogden_alpha2".into(), 4.0),
                ]);
            }
            Ok(v)
        }
        other => Err(format!("unknown candidate {other}")),
    }
}

/// Whether the fitted datasets load the tissue both in tension (a stretch
/// test above 1) and in compression (a stretch test below 1, or a
/// compression or indentation test); simple shear is symmetric and shows
/// neither.
fn spans_tension_and_compression(datasets: &[Dataset]) -> bool {
    let eps = 1e-3;
    let tension = datasets
        .iter()
        .any(|d| d.kind.stretched() && d.drive.iter().any(|l| *l > 1.0 + eps));
    let compression = datasets.iter().any(|d| {
        matches!(d.kind, Kind::Compression | Kind::Indentation)
            || (d.kind.stretched() && d.drive.iter().any(|l| *l < 1.0 - eps))
    });
    tension && compression
}

/// The parameters a candidate takes out of the model, with the values
/// they are held at: `ogden` replaces the Yeoh polynomial (C10 at the
/// registry's floor, the other terms at 0).
fn replaced_by(name: &str) -> &'static [(&'static str, f64)] {
    match name {
        "ogden" => &[("c10", 1e-3), ("c20", 0.0), ("c30", 0.0), ("c01", 0.0)],
        _ => &[],
    }
}

/// A candidate that extends another (its parameters act on what the other
/// adds): it is tried only once the other is in the model, and waits for it
/// while the other may still be kept.
const BUILDS_ON: (&str, &str) = ("nonlinear_viscoelastic", "viscoelastic");

/// How many Prony terms a set of values holds.
fn prony_terms(params: &BTreeMap<String, Estimate>) -> usize {
    (1..=3)
        .filter(|i| params.contains_key(&format!("g{i}")))
        .count()
}

/// Runs the whole loop on a parsed experiment.
pub fn calibrate(exp: &Experiment) -> Result<Report, CalibrateError> {
    let mut story = Vec::new();
    let spec = declared_spec(exp);
    let declared = fit_declared(exp, &spec)?;
    tell_declared_fit(&mut story, exp, &declared);
    let residual = analyse_fit(exp, &declared);
    tell_residual(&mut story, &residual);

    let selection = forward_selection(exp, &spec, &declared, &mut story);
    let final_fit = selection.fit.clone();
    let final_residual = if selection.kept.is_empty() {
        tell_none_selected(&mut story, &residual);
        residual.clone()
    } else {
        let r = analyse_fit(exp, &final_fit);
        tell_selected(&mut story, &selection.kept, &declared, &final_fit, &r);
        r
    };
    let improvement = declared.rmse / final_fit.rmse;

    let final_spec = (!selection.kept.is_empty()).then_some(&selection.spec);
    let held = held_out_check(exp, &spec, &declared, final_spec, &final_fit);
    tell_held_out(&mut story, &held);
    let validation = validate(exp, &declared, &final_fit);
    tell_validation(&mut story, &validation, &final_fit);
    Ok(Report {
        experiment: exp.path.display().to_string(),
        datasets: exp.datasets.iter().map(|d| d.name.clone()).collect(),
        declared,
        residual,
        candidates: selection.rounds[0].candidates.clone(),
        selected: selection.kept.first().map(|k| k.name.clone()),
        selected_effects: selection.kept,
        rounds: selection.rounds,
        final_fit,
        final_residual,
        improvement,
        held_out: held,
        validation,
        story,
    })
}

/// The outcome of the forward selection: its rounds, the effects kept,
/// and the final model's spec and fit (the declared ones when none is
/// kept).
struct Selection {
    rounds: Vec<Round>,
    kept: Vec<SelectedEffect>,
    spec: Spec,
    fit: FitSummary,
}

/// Forward selection from the declared model (`spec` fitted as
/// `declared`): each round adds every remaining candidate to the current
/// model, keeps the demanded one of lowest BIC and goes on from it, until
/// none is demanded or none is left. A candidate that cannot be tried on
/// these data (not applicable, already declared) is reported in the first
/// round and not again; one that builds on another ([`BUILDS_ON`]) waits
/// for it while it may still be kept; one that replaces the declared law
/// ([`replaced_by`]) gives way to a demanded extension that leaves a
/// residual of noise.
fn forward_selection(
    exp: &Experiment,
    spec: &Spec,
    declared: &FitSummary,
    story: &mut Vec<String>,
) -> Selection {
    let mut current = (spec.clone(), declared.clone());
    let mut remaining: Vec<String> = exp.candidates.clone();
    let mut rounds: Vec<Round> = Vec::new();
    let mut kept: Vec<SelectedEffect> = Vec::new();
    loop {
        let mut candidates = Vec::new();
        let mut specs: BTreeMap<String, Spec> = BTreeMap::new();
        for name in &remaining {
            let (c, s) = try_candidate(exp, &current.0, name, &current.1);
            if let Some(s) = s {
                specs.insert(name.clone(), s);
            }
            candidates.push(c);
        }
        tell_candidates(story, rounds.len() + 1, &current.1.name, &candidates);
        // A candidate that replaces the declared law (ogden) gives way to
        // an extension of it that is demanded and leaves a residual of
        // noise: the smaller change that explains the data goes first (it
        // may still be tried on top of it in the next round).
        let extension_explains = candidates.iter().any(|c| {
            c.demanded && c.explains_residual == Some(true) && replaced_by(&c.name).is_empty()
        });
        let best = candidates
            .iter()
            .filter(|c| c.demanded)
            .filter(|c| !(extension_explains && !replaced_by(&c.name).is_empty()))
            .min_by(|a, b| a.bic.unwrap().total_cmp(&b.bic.unwrap()))
            .map(|c| c.name.clone());
        let mut round = Round {
            base: current.1.name.clone(),
            candidates,
            kept: best.clone(),
        };
        let Some(name) = best else {
            if !kept.is_empty() {
                tell_selection_stops(story, &current.1, &round.candidates);
            }
            rounds.push(round);
            break;
        };
        let c = round
            .candidates
            .iter_mut()
            .find(|c| c.name == name)
            .unwrap();
        let fit = c.fit.take().expect("a demanded candidate has its fit");
        let step = SelectedEffect {
            name: name.clone(),
            rmse_before: current.1.rmse,
            rmse_after: fit.rmse,
            delta_bic: fit.bic - current.1.bic,
        };
        tell_kept(story, kept.len() + 1, &step, &current.1, &fit);
        kept.push(step);
        current = (specs.remove(&name).unwrap(), fit);
        // The kept one is part of the model now; a candidate that cannot be
        // tried on these data (its variants refused, a reason of the data or
        // the declaration) is not tried again, one whose refits failed is.
        // A candidate waiting for one that may still be kept stays.
        let waiting = |n: &str| n == BUILDS_ON.0 && remaining.iter().any(|r| r == BUILDS_ON.1);
        let stays: Vec<bool> = remaining
            .iter()
            .map(|n| {
                *n != name
                    && (candidate_variants(exp, &current.0, n, &current.1).is_ok() || waiting(n))
            })
            .collect();
        let mut stays = stays.into_iter();
        remaining.retain(|_| stays.next().unwrap_or(false));
        rounds.push(round);
        if remaining.is_empty() {
            break;
        }
    }
    Selection {
        rounds,
        kept,
        spec: current.0,
        fit: current.1,
    }
}

/// The fit of the declared model, which must converge.
fn fit_declared(exp: &Experiment, spec: &Spec) -> Result<FitSummary, CalibrateError> {
    let fail = |message: String| CalibrateError::Fit {
        model: "declared".into(),
        message,
    };
    let (declared, _) = fit_spec(exp, spec).map_err(fail)?;
    check_finite(&declared).map_err(fail)?;
    if !declared.converged {
        return Err(fail(format!(
            "Levenberg-Marquardt did not converge (RMSE {:.4e} at parameters {}); check the start values and bounds",
            declared.rmse,
            fmt_params(&declared.params)
        )));
    }
    Ok(declared)
}

/// Refuses a fit whose error or parameters are not finite numbers (an
/// overflow in the model's prediction): such a fit is no result.
fn check_finite(fit: &FitSummary) -> Result<(), String> {
    if let Some((name, _)) = fit.params.iter().find(|(_, e)| !e.value.is_finite()) {
        return Err(format!(
            "parameter {name} ended at {} (parameters {})",
            fit.params[name].value,
            fmt_params(&fit.params)
        ));
    }
    if !fit.rmse.is_finite() {
        return Err(format!(
            "its RMSE is {} at parameters {}: the predictions overflowed",
            fit.rmse,
            fmt_params(&fit.params)
        ));
    }
    Ok(())
}

/// The story of the declared fit: its error, its parameters, the bounds
/// it ended on.
fn tell_declared_fit(story: &mut Vec<String>, exp: &Experiment, declared: &FitSummary) {
    let n_total: usize = exp.datasets.iter().map(|d| d.data.len()).sum();
    story.push(format!(
        "Fitted the declared {} model ({}) to {} dataset(s), {} samples: RMSE {} (NRMSE {:.2}%).",
        exp.model.material,
        exp.model.fit.join(", "),
        exp.datasets.len(),
        n_total,
        fmt_rmse(declared),
        100.0 * declared.nrmse
    ));
    story.push(format!("  parameters: {}", fmt_params(&declared.params)));
    if !declared.at_bounds.is_empty() {
        story.push(format!(
            "  warning: {} ended on a bound: the declared model is strained to fit",
            declared.at_bounds.join(", ")
        ));
    }
    if !declared.stability.stable {
        story.push(format!(
            "  warning: {}: it fits a curve, it is not a material law to use",
            unstable_note(&declared.stability)
        ));
    }
}

/// The story of the declared fit's residual: noise, or its structure in
/// each dataset.
fn tell_residual(story: &mut Vec<String>, residual: &ResidualSummary) {
    if residual.consistent_with_noise {
        story.push("The residual is consistent with noise (runs test, lag-1 autocorrelation, declared noise).".into());
    } else {
        story.push("The residual is NOT consistent with noise:".into());
        for a in &residual.structure {
            for f in &a.findings {
                story.push(format!("  {}: {f}", a.dataset));
            }
        }
    }
}

/// The small-strain shear modulus mu = 2 (C10 + C01) of a fit, Pa.
fn shear_modulus(fit: &FitSummary) -> f64 {
    let v = |n: &str| fit.params.get(n).map(|e| e.value);
    let c10 = v("c10").unwrap_or(crate::terms::yeoh::YeohParams::default().c10_pa);
    2.0 * (c10 + v("c01").unwrap_or(0.0))
        + v("ogden_mu1").unwrap_or(0.0)
        + v("ogden_mu2").unwrap_or(0.0)
}

/// Why an unstable law is not a material law, where it fails.
fn unstable_note(s: &Stability) -> String {
    format!(
        "the fitted law is unstable within the data: its tangent stiffness is {:.4e} Pa (not positive) at {} {:.4} of {}",
        s.min_tangent_pa.unwrap_or(f64::NAN),
        s.drive.unwrap_or("drive"),
        s.at.unwrap_or(f64::NAN),
        s.dataset.as_deref().unwrap_or("?")
    )
}

/// The candidate `name` added to the current model (`spec` fitted as
/// `current`) and refitted from the current fit (and, when that fit is an
/// unstable law, from `spec`'s own start values too) with each of its
/// variants of added parameters, the variant of lowest BIC kept; with the spec of
/// that refit, if one succeeded. Candidates compose: each adds its own
/// parameters to the spec (a Prony series, a bulk modulus that makes the
/// homogeneous kinds compressible, a friction coefficient that makes the
/// plates contact obstacles), and the forward models take any of them
/// together.
fn try_candidate(
    exp: &Experiment,
    spec: &Spec,
    name: &str,
    current: &FitSummary,
) -> (Candidate, Option<Spec>) {
    let mut c = Candidate {
        name: name.to_string(),
        tried: false,
        note: String::new(),
        params: BTreeMap::new(),
        rmse: None,
        nrmse: None,
        bic: None,
        aic: None,
        delta_bic: None,
        delta_aic: None,
        demanded: false,
        explains_residual: None,
        fit: None,
    };
    let variants = match candidate_variants(exp, spec, name, current) {
        Err(why) => {
            c.note = why;
            return (c, None);
        }
        Ok(variants) => variants,
    };
    let mut best: Option<(FitSummary, Spec)> = None;
    let mut errors: Vec<String> = Vec::new();
    // Each variant starts from the current fit; where that fit is not a
    // stable law (an isotropic law bent to fit what it cannot, e.g. a C20
    // far below zero), also from the current model's own start values,
    // which a missing effect has not distorted.
    let restarts: &[bool] = if current.stability.stable {
        &[false]
    } else {
        &[false, true]
    };
    let starts = variants
        .iter()
        .flat_map(|v| restarts.iter().map(move |r| (v.clone(), *r)));
    for (added, restart) in starts {
        let mut s = spec.clone();
        s.name = with_effect(&spec.name, name);
        // The added stiffnesses are sized by the current C10; from the
        // model's own start they follow its C10 instead.
        let mut rescale = 1.0;
        if restart {
            if let (Some(start), Some(now)) = (
                s.free.iter().find(|f| f.name == "c10").map(|f| f.start),
                current.params.get("c10").map(|e| e.value),
            ) {
                rescale = start / now;
            }
        } else {
            for fp in s.free.iter_mut() {
                fp.start = current.params[&fp.name].value;
            }
        }
        for (p, held) in replaced_by(name) {
            s.free.retain(|f| f.name != *p);
            s.fixed.insert(p.to_string(), *held);
        }
        for (p, mut v) in added {
            if parameter_unit(&p) == Some("Pa") {
                v *= rescale;
            }
            s.fixed.remove(&p);
            let mut fp = free_param(&p, v, exp);
            if p == "bulk_modulus" {
                // Compressibility only ever softens the incompressible
                // tissue: kappa stays below its incompressible tie.
                fp.hi = fp
                    .hi
                    .min(forward::INCOMPRESSIBLE_BULK_RATIO * shear_modulus(current));
            }
            s.free.push(fp);
        }
        match fit_spec(exp, &s) {
            Ok((f, _)) => {
                if best.as_ref().map(|b| f.bic < b.0.bic).unwrap_or(true) {
                    best = Some((f, s));
                }
            }
            Err(e) => errors.push(e),
        }
    }
    let Some((f, s)) = best else {
        c.note = format!(
            "every refit failed (the forward model failed: {})",
            errors.join("; ")
        );
        return (c, None);
    };
    c.tried = true;
    c.params = f.params.clone();
    c.rmse = Some(f.rmse);
    c.nrmse = Some(f.nrmse);
    c.bic = Some(f.bic);
    c.aic = Some(f.aic);
    c.delta_bic = Some(f.bic - current.bic);
    c.delta_aic = Some(f.aic - current.aic);
    c.demanded = f.bic - current.bic < -BIC_THRESHOLD && f.converged && f.stability.stable;
    c.explains_residual = Some(analyse_fit(exp, &f).consistent_with_noise);
    if name == "viscoelastic" {
        c.note = format!(
            "{} Prony term(s) (the count with the lowest BIC)",
            prony_terms(&f.params)
        );
    }
    if name == "ogden" {
        let v = |n: &str| f.params.get(n).map(|e| e.value);
        let terms: Vec<String> = [("ogden_mu1", "ogden_alpha1"), ("ogden_mu2", "ogden_alpha2")]
            .iter()
            .filter_map(|(m, a)| Some(format!("mu {:.4e} Pa, alpha {:.3}", v(m)?, v(a)?)))
            .collect();
        let asymmetry = [("ogden_mu1", "ogden_alpha1"), ("ogden_mu2", "ogden_alpha2")]
            .iter()
            .filter_map(|(m, a)| Some(v(m)? * v(a)?.signum()))
            .sum::<f64>();
        c.note = format!(
            "Ogden in place of Yeoh, {} term(s): {}; the fitted law is {}",
            terms.len(),
            terms.join("; "),
            if asymmetry < 0.0 {
                "stiffer in compression than in tension"
            } else {
                "stiffer in tension than in compression"
            }
        );
    }
    if name == "nonlinear_viscoelastic" {
        if let Some(beta) = f.params.get("strain_sensitivity") {
            c.note = format!(
                "strain sensitivity {:.3} of the Prony weights ({} term(s)): the tissue relaxes {} the further it is deformed",
                beta.value,
                prony_terms(&f.params),
                if beta.value >= 0.0 { "more" } else { "less" }
            );
        }
    }
    let mut notes = vec![std::mem::take(&mut c.note)];
    if !f.converged {
        notes.push("the refit did not converge".into());
    }
    if !f.stability.stable {
        notes.push(unstable_note(&f.stability));
    }
    c.note = notes
        .into_iter()
        .filter(|n| !n.is_empty())
        .collect::<Vec<_>>()
        .join("; ");
    c.fit = Some(f);
    (c, Some(s))
}

/// The story of one round of candidates (`round`, from 1, each added to
/// the model `base`): each one's error and BIC against that model, or why
/// it was not tried.
fn tell_candidates(story: &mut Vec<String>, round: usize, base: &str, candidates: &[Candidate]) {
    story.push(if round == 1 {
        format!("Candidate effects, each refitted with its added parameters (dBIC < -{BIC_THRESHOLD} to be kept):")
    } else {
        format!("Round {round}: the remaining candidates, each added to {base} and refitted (dBIC against {base} < -{BIC_THRESHOLD} to be kept):")
    });
    for c in candidates {
        if c.tried {
            story.push(format!(
                "  {:<22} RMSE {:.4e}  dBIC {:+.1}  dAIC {:+.1}  {}{}{}",
                c.name,
                c.rmse.unwrap(),
                c.delta_bic.unwrap(),
                c.delta_aic.unwrap(),
                if c.demanded {
                    "demanded"
                } else {
                    "not demanded"
                },
                if c.explains_residual == Some(true) {
                    ", residual then consistent with noise"
                } else {
                    ""
                },
                if c.note.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", c.note)
                }
            ));
        } else {
            story.push(format!("  {:<22} not tried: {}", c.name, c.note));
        }
    }
}

/// The story of one kept effect (`step`, the `number`th), added to the
/// model fitted as `before` and fitted as `after`.
fn tell_kept(
    story: &mut Vec<String>,
    number: usize,
    step: &SelectedEffect,
    before: &FitSummary,
    after: &FitSummary,
) {
    story.push(format!(
        "Kept {} (step {number}): RMSE {} -> {} ({:.2}x lower), dBIC {:+.1} against {}; the next round starts from it.",
        step.name,
        fmt_rmse(before),
        fmt_rmse(after),
        step.rmse_before / step.rmse_after,
        step.delta_bic,
        before.name
    ));
}

/// The story of the round where the selection stops: none of the
/// remaining candidates is demanded by the model `current`.
fn tell_selection_stops(story: &mut Vec<String>, current: &FitSummary, candidates: &[Candidate]) {
    story.push(if candidates.iter().any(|c| c.tried) {
        format!(
            "None of the remaining candidates is demanded: the selection stops at {}.",
            current.name
        )
    } else {
        format!(
            "None of the remaining candidates could be tried: the selection stops at {}.",
            current.name
        )
    });
}

/// The story of the selected effects `kept`, in order, the final model
/// fitted as `f` with the residual `r`: how much lower its error is than
/// the declared one, and whether it explains the residual.
fn tell_selected(
    story: &mut Vec<String>,
    kept: &[SelectedEffect],
    declared: &FitSummary,
    f: &FitSummary,
    r: &ResidualSummary,
) {
    let names = kept
        .iter()
        .map(|k| k.name.as_str())
        .collect::<Vec<_>>()
        .join(", then ");
    story.push(format!(
        "Selected {names}: RMSE {} -> {} ({:.2}x lower), parameters {}.",
        fmt_rmse(declared),
        fmt_rmse(f),
        declared.rmse / f.rmse,
        fmt_params(&f.params)
    ));
    if r.consistent_with_noise {
        story.push(format!(
            "With {} the residual is consistent with noise.",
            if kept.len() == 1 { "it" } else { "them" }
        ));
    } else {
        story.push(format!(
            "{} {} demanded by the data but {} not explain the whole residual: it is still structured ({}). The model still lacks something none of the candidates supplies.",
            f.name,
            if kept.len() == 1 { "is" } else { "are" },
            if kept.len() == 1 { "does" } else { "do" },
            r.structure.iter().flat_map(|a| a.findings.iter().map(move |f| format!("{}: {f}", a.dataset))).collect::<Vec<_>>().join("; ")
        ));
    }
}

/// The story when no candidate is selected: whether the declared model
/// needs none.
fn tell_none_selected(story: &mut Vec<String>, residual: &ResidualSummary) {
    if residual.consistent_with_noise {
        story.push("No candidate is demanded, and none is needed: the declared model explains the data to within the noise.".into());
    } else {
        story.push("No candidate explains the residual: none lowers the BIC enough to be kept. The declared model is kept, and the residual above stays unexplained.".into());
    }
}

/// The held-out check of the declared fit and of the final one (the spec
/// with the selected effects, or the declared model again without one).
fn held_out_check(
    exp: &Experiment,
    spec: &Spec,
    declared: &FitSummary,
    final_spec: Option<&Spec>,
    final_fit: &FitSummary,
) -> HeldOutCheck {
    let before = held_out(exp, spec, declared);
    let after = match final_spec {
        Some(s) => held_out(exp, s, final_fit),
        None => before.clone(),
    };
    let note = [("declared", &before), ("final", &after)]
        .iter()
        .filter_map(|(w, r)| r.as_ref().err().map(|e| format!("{w}: {e}")))
        .collect::<Vec<_>>()
        .join("; ");
    let (before, after) = (before.ok(), after.ok());
    let ratio = match (&before, &after) {
        (Some(b), Some(a)) if a.rmse > 0.0 => Some(b.rmse / a.rmse),
        _ => None,
    };
    HeldOutCheck {
        declared: before,
        final_fit: after,
        improvement: ratio,
        note,
    }
}

/// The story of the held-out check: both errors, or why it was not made.
fn tell_held_out(story: &mut Vec<String>, held: &HeldOutCheck) {
    match (&held.declared, &held.final_fit) {
        (Some(b), Some(a)) => story.push(format!(
            "Held-out check ({HELD_OUT_FOLDS} contiguous blocks of every dataset left out in turn, refitted without them, predicted): RMSE {:.4e} declared, {:.4e} final ({:.2}x).",
            b.rmse,
            a.rmse,
            b.rmse / a.rmse
        )),
        _ => story.push(format!("Held-out check not made: {}", held.note)),
    }
}

/// Parameters as "name = value +/- se unit".
pub fn fmt_params(p: &BTreeMap<String, Estimate>) -> String {
    p.iter()
        .filter(|(_, e)| e.free)
        .map(|(k, e)| match e.std_error {
            Some(se) => format!("{k} = {:.4} +/- {:.2} {}", e.value, se, e.unit),
            None => format!("{k} = {:.4} (s.e. n/a) {}", e.value, e.unit),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The unit of a fit's RMSE over all its datasets ("(mixed units)" where
/// they differ).
fn rmse_unit(f: &FitSummary) -> &'static str {
    let units: Vec<&str> = f.datasets.iter().map(|d| d.unit).collect();
    if units.windows(2).all(|w| w[0] == w[1]) {
        units[0]
    } else {
        "(mixed units)"
    }
}

fn fmt_rmse(f: &FitSummary) -> String {
    format!("{:.4} {}", f.rmse, rmse_unit(f))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fit(rmse: f64, c10: f64) -> FitSummary {
        FitSummary {
            name: "declared".into(),
            params: BTreeMap::from([(
                "c10".to_string(),
                Estimate {
                    value: c10,
                    std_error: None,
                    unit: "Pa",
                    free: true,
                },
            )]),
            rmse,
            nrmse: 0.0,
            datasets: vec![],
            bic: 0.0,
            aic: 0.0,
            n: 10,
            k: 1,
            converged: true,
            at_bounds: vec![],
            stability: Stability {
                stable: true,
                min_tangent_pa: None,
                dataset: None,
                drive: None,
                at: None,
            },
            predictions: vec![],
        }
    }

    /// A fit that overflowed ("RMSE inf", a NaN parameter) is no result:
    /// it is refused with what was not finite.
    #[test]
    fn a_fit_that_is_not_finite_is_an_error() {
        assert!(check_finite(&fit(1.0, 300.0)).is_ok());
        let e = check_finite(&fit(f64::INFINITY, 300.0)).unwrap_err();
        assert!(e.contains("RMSE is inf"), "{e}");
        let e = check_finite(&fit(1.0, f64::NAN)).unwrap_err();
        assert!(e.contains("parameter c10 ended at NaN"), "{e}");
    }
}
