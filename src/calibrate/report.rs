//! DIR/report.md, DIR/report.json and the PNG plots of a calibration.

use super::experiment::Experiment;
use super::plot::{write_figure, Panel, Series, BLUE, GREEN, ORANGE, RED};
use super::{fmt_params, FitSummary, Report};
use std::fmt::Write as _;
use std::path::Path;

/// The plots written, by file name.
pub const PLOTS: &[&str] = &[
    "fit_vs_time.png",
    "fit_vs_drive.png",
    "residual_vs_time.png",
    "residual_vs_drive.png",
];

/// The plots of the `[[validation]]` datasets' predictions, written when
/// the experiment has any.
pub const VALIDATION_PLOTS: &[&str] = &["validation_vs_time.png", "validation_vs_drive.png"];

/// How many plots [`write_all`] writes for `exp`.
pub fn plots_written(exp: &Experiment) -> usize {
    PLOTS.len()
        + if exp.validation.is_empty() {
            0
        } else {
            VALIDATION_PLOTS.len()
        }
}

/// Writes report.md, report.json and the plots into `dir` (created).
pub fn write_all(report: &Report, exp: &Experiment, dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let json = serde_json::to_string_pretty(report).map_err(|e| e.to_string())?;
    std::fs::write(dir.join("report.json"), json).map_err(|e| e.to_string())?;
    std::fs::write(dir.join("report.md"), markdown(report, exp)).map_err(|e| e.to_string())?;
    plots(report, exp, dir)?;
    validation_plots(report, exp, dir)
}

/// The measured validation data and both models' predictions of them,
/// against time and against the drive.
fn validation_plots(report: &Report, exp: &Experiment, dir: &Path) -> Result<(), String> {
    if exp.validation.is_empty() {
        return Ok(());
    }
    let final_label = format!("final ({}), predicted", report.final_effects());
    for (file, vs_time) in [(VALIDATION_PLOTS[0], true), (VALIDATION_PLOTS[1], false)] {
        let mut panels = Vec::new();
        for (ds, v) in exp.validation.iter().zip(&report.validation) {
            let x: &[f64] = if vs_time { &ds.time_s } else { &ds.drive };
            let mut series = vec![Series {
                label: "measured (not fitted)",
                x,
                y: &ds.data,
                color: BLUE,
                markers: true,
            }];
            if let Some(p) = &v.declared {
                series.push(Series {
                    label: "declared, predicted",
                    x,
                    y: &p.values,
                    color: ORANGE,
                    markers: false,
                });
            }
            if let Some(p) = &v.final_fit {
                series.push(Series {
                    label: &final_label,
                    x,
                    y: &p.values,
                    color: RED,
                    markers: false,
                });
            }
            panels.push(Panel {
                title: format!(
                    "{} (validation): {}, final NRMSE {}",
                    ds.name,
                    ds.measured.column(),
                    v.final_fit
                        .as_ref()
                        .map(|p| format!("{:.1}%", 100.0 * p.nrmse))
                        .unwrap_or_else(|| "n/a".into())
                ),
                x_label: if vs_time { "time (s)" } else { ds.drive_name() },
                y_label: ds.measured.column(),
                series,
            });
        }
        write_figure(&dir.join(file), &panels, 900, 320)?;
    }
    Ok(())
}

fn plots(report: &Report, exp: &Experiment, dir: &Path) -> Result<(), String> {
    let final_label = format!("final ({})", report.final_effects());
    let resid = |f: &FitSummary, k: usize| -> Vec<f64> {
        f.predictions[k]
            .iter()
            .zip(&exp.datasets[k].data)
            .map(|(m, d)| m - d)
            .collect()
    };
    let declared_r: Vec<Vec<f64>> = (0..exp.datasets.len())
        .map(|k| resid(&report.declared, k))
        .collect();
    let final_r: Vec<Vec<f64>> = (0..exp.datasets.len())
        .map(|k| resid(&report.final_fit, k))
        .collect();
    for (file, vs_time, residuals) in [
        (PLOTS[0], true, false),
        (PLOTS[1], false, false),
        (PLOTS[2], true, true),
        (PLOTS[3], false, true),
    ] {
        let mut panels = Vec::new();
        for (k, ds) in exp.datasets.iter().enumerate() {
            let x: &[f64] = if vs_time { &ds.time_s } else { &ds.drive };
            let x_label = if vs_time { "time (s)" } else { ds.drive_name() };
            let unit = ds.measured.unit();
            let series = if residuals {
                vec![
                    Series {
                        label: "declared",
                        x,
                        y: &declared_r[k],
                        color: ORANGE,
                        markers: true,
                    },
                    Series {
                        label: &final_label,
                        x,
                        y: &final_r[k],
                        color: GREEN,
                        markers: true,
                    },
                ]
            } else {
                vec![
                    Series {
                        label: "measured",
                        x,
                        y: &ds.data,
                        color: BLUE,
                        markers: true,
                    },
                    Series {
                        label: "declared",
                        x,
                        y: &report.declared.predictions[k],
                        color: ORANGE,
                        markers: false,
                    },
                    Series {
                        label: &final_label,
                        x,
                        y: &report.final_fit.predictions[k],
                        color: RED,
                        markers: false,
                    },
                ]
            };
            panels.push(Panel {
                title: format!(
                    "{}: {} {}",
                    ds.name,
                    if residuals {
                        "residual (model - data),"
                    } else {
                        ""
                    },
                    if residuals {
                        unit
                    } else {
                        ds.measured.column()
                    }
                ),
                x_label,
                y_label: if residuals {
                    "residual"
                } else {
                    ds.measured.column()
                },
                series,
            });
        }
        write_figure(&dir.join(file), &panels, 900, 320)?;
    }
    Ok(())
}

fn fit_table(out: &mut String, f: &FitSummary) {
    let _ = writeln!(
        out,
        "| parameter | value | std. error | unit |\n|---|---|---|---|"
    );
    for (k, e) in &f.params {
        let _ = writeln!(
            out,
            "| {k}{} | {:.5} | {} | {} |",
            if e.free { "" } else { " (fixed)" },
            e.value,
            e.std_error
                .map(|s| format!("{s:.3}"))
                .unwrap_or_else(|| "-".into()),
            e.unit
        );
    }
    let _ = writeln!(out, "\n| dataset | RMSE | NRMSE |\n|---|---|---|");
    for d in &f.datasets {
        let _ = writeln!(
            out,
            "| {} | {:.4} {} | {:.2}% |",
            d.name,
            d.rmse,
            d.unit,
            100.0 * d.nrmse
        );
    }
    let _ = writeln!(
        out,
        "| all | {:.4} | {:.2}% |\n\nBIC {:.1}, AIC {:.1}, n = {}, k = {}{}\n",
        f.rmse,
        100.0 * f.nrmse,
        f.bic,
        f.aic,
        f.n,
        f.k,
        if f.converged { "" } else { ", NOT CONVERGED" }
    );
    let st = &f.stability;
    if let (Some(t), Some(ds), Some(drive), Some(at)) =
        (st.min_tangent_pa, &st.dataset, st.drive, st.at)
    {
        let _ = writeln!(
            out,
            "Stability over the data's range: **{}** (least tangent stiffness {t:.4e} Pa, at {drive} {at:.4} of {ds}){}\n",
            if st.stable { "stable" } else { "UNSTABLE" },
            if st.stable { "." } else { ": the fitted law softens under load within the data; it fits a curve, it is not a material law" }
        );
    }
}

/// The report as Markdown.
pub fn markdown(r: &Report, exp: &Experiment) -> String {
    let mut s = String::new();
    datasets_section(&mut s, r, exp);
    let _ = writeln!(s, "\n## Story\n");
    for l in &r.story {
        let _ = writeln!(s, "    {l}");
    }
    let _ = writeln!(s, "\n## Declared model\n");
    fit_table(&mut s, &r.declared);
    declared_residual_section(&mut s, r);
    candidates_section(&mut s, r);
    final_model_section(&mut s, r);
    held_out_section(&mut s, r);
    validation_section(&mut s, r);
    let _ = writeln!(s, "\n## Plots\n");
    for p in PLOTS {
        let _ = writeln!(s, "![{p}]({p})\n");
    }
    s
}

/// The prediction of the validation datasets: each one's error by the
/// declared and the final model, next to the fit's own error, and the
/// plots.
fn validation_section(out: &mut String, r: &Report) {
    if r.validation.is_empty() {
        return;
    }
    let _ = writeln!(
        out,
        "\n## Prediction of the validation datasets\n\nPredicted with the fitted parameters; never fitted. For comparison, the fitted datasets' mean NRMSE is {:.2}% (declared) and {:.2}% (final).\n",
        100.0 * r.declared.nrmse,
        100.0 * r.final_fit.nrmse
    );
    let _ = writeln!(
        out,
        "| dataset | samples | declared RMSE | declared NRMSE | final RMSE | final NRMSE | final law over its range |\n|---|---:|---:|---:|---:|---:|---|"
    );
    let cell = |p: &Option<super::Prediction>, unit: &str| match p {
        Some(p) => (
            format!("{:.4} {unit}", p.rmse),
            format!("{:.2}%", 100.0 * p.nrmse),
        ),
        None => ("failed".into(), "-".into()),
    };
    for v in &r.validation {
        let (dr, dn) = cell(&v.declared, v.unit);
        let (fr, fnr) = cell(&v.final_fit, v.unit);
        let _ = writeln!(
            out,
            "| {} | {} | {dr} | {dn} | {fr} | {fnr} | {} |",
            v.name,
            v.samples,
            if v.final_stability.stable {
                "stable"
            } else {
                "UNSTABLE"
            }
        );
    }
    for v in r.validation.iter().filter(|v| !v.note.is_empty()) {
        let _ = writeln!(out, "\n- {}: {}", v.name, v.note);
    }
    let _ = writeln!(out);
    for p in VALIDATION_PLOTS {
        let _ = writeln!(out, "![{p}]({p})\n");
    }
}

/// The title and the list of the experiment's datasets (kind, samples,
/// columns, declared noise).
fn datasets_section(out: &mut String, r: &Report, exp: &Experiment) {
    let _ = writeln!(out, "# Calibration: {}\n", exp.name);
    let _ = writeln!(out, "Experiment `{}`; datasets:\n", r.experiment);
    for d in &exp.datasets {
        let _ = writeln!(
            out,
            "- `{}`: {} ({} samples, {} against {}{})",
            d.name,
            d.kind.name(),
            d.data.len(),
            d.measured.column(),
            d.drive_name(),
            d.noise
                .map(|n| format!(", declared noise {n}"))
                .unwrap_or_default()
        );
    }
}

/// The declared model's residual: whether it is consistent with noise,
/// the table of each dataset's tests and their findings.
fn declared_residual_section(out: &mut String, r: &Report) {
    let _ = writeln!(
        out,
        "## Residual of the declared model\n\nConsistent with noise: **{}**.\n\n| dataset | runs (z) | lag-1 autocorr. | chi^2 / threshold | corr. time | corr. drive | corr. rate | mean loading | mean hold | mean unloading |\n|---|---|---|---|---|---|---|---|---|---|",
        if r.residual.consistent_with_noise { "yes" } else { "no" }
    );
    let o = |v: Option<f64>| v.map(|x| format!("{x:.3}")).unwrap_or_else(|| "-".into());
    for a in &r.residual.structure {
        let _ = writeln!(
            out,
            "| {} | {} ({:.1}) | {:.2} | {} | {:.2} | {:.2} | {:.2} | {} | {} | {} |",
            a.dataset,
            a.runs,
            a.runs_z,
            a.lag1_autocorrelation,
            match (a.chi2, a.chi2_threshold) {
                (Some(c), Some(t)) => format!("{c:.1} / {t:.1}"),
                _ => "no noise declared".into(),
            },
            a.correlation_with_time,
            a.correlation_with_drive,
            a.correlation_with_rate,
            o(a.mean_loading),
            o(a.mean_hold),
            o(a.mean_unloading)
        );
    }
    for a in &r.residual.structure {
        for f in &a.findings {
            let _ = writeln!(out, "\n- {}: {f}", a.dataset);
        }
    }
}

/// The candidate effects, one table per round of the forward selection
/// (each one's RMSE, dBIC, dAIC and parameters against the round's model,
/// or why it was not tried), and the table of the effects kept.
fn candidates_section(out: &mut String, r: &Report) {
    let _ = writeln!(
        out,
        "\n## Candidate effects\n\nForward selection: in each round every remaining candidate is added to the current model and refitted; the demanded one of lowest BIC (it must lower the current model's BIC by more than {}) is kept and the next round starts from it.",
        super::BIC_THRESHOLD
    );
    for (i, round) in r.rounds.iter().enumerate() {
        let _ = writeln!(
            out,
            "\n### Round {}: added to {}\n\n| candidate | RMSE | dBIC | dAIC | demanded | residual then consistent | parameters / note |\n|---|---|---|---|---|---|---|",
            i + 1,
            round.base
        );
        for c in &round.candidates {
            if c.tried {
                let _ = writeln!(
                    out,
                    "| {} | {:.4} | {:+.1} | {:+.1} | {} | {} | {} {} |",
                    c.name,
                    c.rmse.unwrap(),
                    c.delta_bic.unwrap(),
                    c.delta_aic.unwrap(),
                    if c.demanded { "yes" } else { "no" },
                    if c.explains_residual == Some(true) {
                        "yes"
                    } else {
                        "no"
                    },
                    fmt_params(&c.params),
                    c.note
                );
            } else {
                let _ = writeln!(
                    out,
                    "| {} | - | - | - | - | - | not tried: {} |",
                    c.name, c.note
                );
            }
        }
        let _ = writeln!(
            out,
            "\nKept: **{}**.",
            round.kept.as_deref().unwrap_or("none")
        );
    }
    selected_effects_table(out, r);
}

/// The effects kept, in order, with the RMSE before and after each and its
/// BIC change.
fn selected_effects_table(out: &mut String, r: &Report) {
    if r.selected_effects.is_empty() {
        return;
    }
    let unit = super::rmse_unit(&r.final_fit);
    let _ = writeln!(
        out,
        "\n### Selected effects\n\n| step | effect | RMSE before | RMSE after | dBIC |\n|---:|---|---:|---:|---:|"
    );
    for (i, k) in r.selected_effects.iter().enumerate() {
        let _ = writeln!(
            out,
            "| {} | {} | {:.4} {unit} | {:.4} {unit} | {:+.1} |",
            i + 1,
            k.name,
            k.rmse_before,
            k.rmse_after,
            k.delta_bic
        );
    }
}

/// The final model: its fit table, whether its residual is consistent
/// with noise, the improvement over the declared model and the findings.
fn final_model_section(out: &mut String, r: &Report) {
    let _ = writeln!(
        out,
        "\n## Final model: {}\n",
        if r.selected_effects.is_empty() {
            "declared (no effect added)".to_string()
        } else {
            r.final_fit.name.clone()
        }
    );
    fit_table(out, &r.final_fit);
    let _ = writeln!(
        out,
        "Residual consistent with noise: **{}**. Improvement (declared RMSE / final RMSE): **{:.2}**.\n",
        if r.final_residual.consistent_with_noise { "yes" } else { "no" },
        r.improvement
    );
    for a in &r.final_residual.structure {
        for f in &a.findings {
            let _ = writeln!(out, "- {}: {f}", a.dataset);
        }
    }
}

/// The held-out error of the blocked cross-validation, declared against
/// final, or why it was not made.
fn held_out_section(out: &mut String, r: &Report) {
    let _ = writeln!(out, "\n## Held-out error\n");
    match (&r.held_out.declared, &r.held_out.final_fit) {
        (Some(b), Some(a)) => {
            let _ = writeln!(
                out,
                "Blocked cross-validation: each dataset is cut into {} contiguous blocks; each block (of every \
                 dataset at once) is left out in turn, the model refitted without it and its prediction of the \
                 block scored.\n",
                b.folds
            );
            let _ = writeln!(out, "| model | held-out RMSE | per fold |");
            let _ = writeln!(out, "|---|---:|---|");
            for (name, h) in [("declared", b), ("final", a)] {
                let _ = writeln!(
                    out,
                    "| {name} | {:.4e} | {} |",
                    h.rmse,
                    h.fold_rmse
                        .iter()
                        .map(|x| format!("{x:.3e}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            }
            let _ = writeln!(
                out,
                "\nHeld-out improvement (declared / final): **{:.2}**.",
                b.rmse / a.rmse
            );
        }
        _ => {
            let _ = writeln!(out, "Not made: {}", r.held_out.note);
        }
    }
}
