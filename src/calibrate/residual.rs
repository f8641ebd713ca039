//! Residual analysis: is a residual consistent with noise, and what
//! structure does it have?
//!
//! Tests (per dataset, at the 1% level, one-sided toward structure):
//! - Wald-Wolfowitz runs test on the signs: z = (R - mu_R) / sigma_R; too
//!   few runs (z < -2.33) means runs of one sign, i.e. a systematic misfit.
//! - Lag-1 autocorrelation r1 > 2.33 / sqrt(n).
//! - With a declared noise sigma: chi^2 = RSS / sigma^2 above
//!   (n - k) + 2.33 sqrt(2 (n - k)) means a residual above the noise.
//!
//! Structure: the correlation of the residual with time, with the driving
//! quantity (stretch, shear, displacement) and with its rate; the mean
//! residual while loading (|drive - rest| growing), holding (drive constant)
//! and unloading; and in tension versus compression.

/// Residual statistics of one dataset.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Analysis {
    pub dataset: String,
    pub n: usize,
    pub rmse: f64,
    pub runs: usize,
    pub runs_z: f64,
    pub lag1_autocorrelation: f64,
    /// RSS / sigma^2 and its 1% threshold, with a declared noise.
    pub chi2: Option<f64>,
    pub chi2_threshold: Option<f64>,
    pub consistent_with_noise: bool,
    pub correlation_with_time: f64,
    pub correlation_with_drive: f64,
    pub correlation_with_rate: f64,
    pub mean_loading: Option<f64>,
    pub mean_hold: Option<f64>,
    pub mean_unloading: Option<f64>,
    pub mean_tension: Option<f64>,
    pub mean_compression: Option<f64>,
    /// Plain-language findings.
    pub findings: Vec<String>,
}

/// The one-sided 1 % point of the standard normal: the tests' threshold.
pub const Z: f64 = 2.33;

/// Pearson's correlation of `a` and `b` (0 when either is constant).
pub fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let ma = a.iter().sum::<f64>() / n;
    let mb = b.iter().sum::<f64>() / n;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    if saa <= 0.0 || sbb <= 0.0 {
        0.0
    } else {
        sab / (saa * sbb).sqrt()
    }
}

/// The Wald-Wolfowitz runs test of the residual's signs: the number of
/// runs, the number noise would give, and the z score (below -Z: too few
/// runs, a systematic pattern; -10 when every sign is the same).
pub fn runs_test(r: &[f64]) -> (usize, f64, f64) {
    let n = r.len();
    let signs: Vec<bool> = r.iter().map(|&v| v >= 0.0).collect();
    let np = signs.iter().filter(|&&s| s).count() as f64;
    let nm = n as f64 - np;
    let runs = 1 + signs.windows(2).filter(|w| w[0] != w[1]).count();
    let mu = 2.0 * np * nm / (np + nm) + 1.0;
    let var = 2.0 * np * nm * (2.0 * np * nm - np - nm) / ((np + nm).powi(2) * (np + nm - 1.0));
    let z = if var > 0.0 {
        (runs as f64 - mu) / var.sqrt()
    } else {
        -10.0
    };
    (runs, mu, z)
}

/// The lag-1 autocorrelation of the residual (white noise: within
/// Z / sqrt(n) of 0).
pub fn lag1_autocorrelation(r: &[f64]) -> f64 {
    let n = r.len();
    let mean = r.iter().sum::<f64>() / n as f64;
    let c0: f64 = r.iter().map(|v| (v - mean) * (v - mean)).sum();
    let c1: f64 = r.windows(2).map(|w| (w[0] - mean) * (w[1] - mean)).sum();
    if c0 > 0.0 {
        c1 / c0
    } else {
        0.0
    }
}

fn mean_where(r: &[f64], keep: impl Fn(usize) -> bool) -> Option<f64> {
    let v: Vec<f64> = (0..r.len()).filter(|&i| keep(i)).map(|i| r[i]).collect();
    if v.len() < 2 {
        None
    } else {
        Some(v.iter().sum::<f64>() / v.len() as f64)
    }
}

/// Analyses the residual `r` (model - data, in the measured unit) of a
/// dataset with time `t` and driving quantity `drive` (at rest `rest`), a
/// fit of `k` parameters in all and an optional declared noise.
pub fn analyse(
    name: &str,
    t: &[f64],
    drive: &[f64],
    rest: f64,
    r: &[f64],
    noise: Option<f64>,
    k_per_dataset: f64,
) -> Analysis {
    let n = r.len();
    let rmse = (r.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    let (runs, mu, runs_z) = runs_test(r);
    let r1 = lag1_autocorrelation(r);
    let dof = (n as f64 - k_per_dataset).max(1.0);
    let (chi2, chi2_threshold) = match noise {
        Some(s) => (
            Some(r.iter().map(|v| v * v).sum::<f64>() / (s * s)),
            Some(dof + Z * (2.0 * dof).sqrt()),
        ),
        None => (None, None),
    };
    let runs_ok = runs_z >= -Z;
    let ac_ok = r1 <= Z / (n as f64).sqrt();
    let chi_ok = match (chi2, chi2_threshold) {
        (Some(c), Some(th)) => c <= th,
        _ => true,
    };
    // Rates and phases.
    let rate: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b) = if i == 0 {
                (0, 1)
            } else if i == n - 1 {
                (n - 2, n - 1)
            } else {
                (i - 1, i + 1)
            };
            (drive[b] - drive[a]) / (t[b] - t[a])
        })
        .collect();
    let max_rate = rate.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let hold = |i: usize| rate[i].abs() <= 1e-3 * max_rate;
    let away = |i: usize| (drive[i] - rest).signum() * rate[i];
    let loading = |i: usize| !hold(i) && away(i) > 0.0;
    let unloading = |i: usize| !hold(i) && away(i) < 0.0;
    let mean_loading = mean_where(r, loading);
    let mean_hold = mean_where(r, hold);
    let mean_unloading = mean_where(r, unloading);
    let mean_tension = mean_where(r, |i| drive[i] > rest);
    let mean_compression = mean_where(r, |i| drive[i] < rest);
    let ct = correlation(r, t);
    let cd = correlation(r, drive);
    let cr = correlation(r, &rate);
    let mut findings = Vec::new();
    if !runs_ok {
        findings.push(format!(
            "{runs} runs of sign where noise would give {mu:.1} (z = {runs_z:.1}): the residual is systematic"
        ));
    }
    if !ac_ok {
        findings.push(format!(
            "lag-1 autocorrelation {r1:.2} (noise: below {:.2})",
            Z / (n as f64).sqrt()
        ));
    }
    if let (Some(c), Some(th)) = (chi2, chi2_threshold) {
        if c > th {
            findings.push(format!(
                "RMSE {rmse:.3} is {:.1} times the declared noise {}",
                rmse / noise.unwrap(),
                noise.unwrap()
            ));
        }
    }
    let strong = 0.5;
    for (c, what) in [(ct, "time"), (cd, "the driving quantity"), (cr, "its rate")] {
        if c.abs() > strong {
            findings.push(format!("the residual correlates with {what} (r = {c:.2})"));
        }
    }
    if let (Some(l), Some(h)) = (mean_loading, mean_hold) {
        if (l - h).abs() > 2.0 * rmse.max(1e-300) * 0.5 && (l.signum() != h.signum()) {
            findings.push(format!(
                "mean residual {l:.3} while loading against {h:.3} while held: a rate- or history-dependent misfit (relaxation)"
            ));
        }
    }
    if let (Some(a), Some(b)) = (mean_tension, mean_compression) {
        if a.signum() != b.signum() && a.abs().min(b.abs()) > 0.3 * rmse {
            findings.push(format!(
                "mean residual {a:.3} in tension against {b:.3} in compression: a tension-compression asymmetry"
            ));
        }
    }
    Analysis {
        dataset: name.to_string(),
        n,
        rmse,
        runs,
        runs_z,
        lag1_autocorrelation: r1,
        chi2,
        chi2_threshold,
        consistent_with_noise: runs_ok && ac_ok && chi_ok,
        correlation_with_time: ct,
        correlation_with_drive: cd,
        correlation_with_rate: cr,
        mean_loading,
        mean_hold,
        mean_unloading,
        mean_tension,
        mean_compression,
        findings,
    }
}
