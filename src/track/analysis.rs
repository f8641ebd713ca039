//! Errors and the residual's analysis, in the spirit of `glossa
//! calibrate`: is what remains the sensors' noise, and if not, what does it
//! follow?
//!
//! The residual of target s at sample k is r_s(k) = model - target (mm,
//! three components). Errors are distances: a sensor's `rmse_mm` is
//! sqrt(mean_k |r_s(k)|^2), the overall one pools every sensor's samples.
//! A declared noise sigma (`recording.noise_mm`, per axis) alone gives a
//! distance error of sigma sqrt(3): that is the noise level errors are
//! compared with (`noise_rmse_mm`).
//!
//! The tests (on every component series, in turn sensor by sensor and axis
//! by axis):
//! - chi^2 = sum r^2 / sigma^2 against its 1 % point for as many degrees
//!   of freedom as components (with a declared noise);
//! - the runs test of the signs and the lag-1 autocorrelation of the
//!   series laid end to end (a systematic residual has long runs and
//!   correlates with its neighbours);
//! - the correlation of each series with time, with its sensor's measured
//!   speed, and with each reference sensor's displacement along each axis
//!   (the jaw's, the lips'): the largest in size is the residual's
//!   structure; one of 0.5 or more is what it "follows".

use crate::calibrate::residual::{correlation, lag1_autocorrelation, runs_test, Z};

/// One sensor's errors.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SensorError {
    pub name: String,
    pub rmse_mm: f64,
    pub max_mm: f64,
}

/// The errors of a tracking.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Errors {
    pub sensors: Vec<SensorError>,
    pub rmse_mm: f64,
    pub max_mm: f64,
}

/// Errors of the model positions `model` against `target` (per sensor,
/// per sample, mm) over the samples `from..`.
pub fn errors(
    names: &[String],
    model: &[Vec<[f64; 3]>],
    target: &[Vec<[f64; 3]>],
    from: usize,
) -> Errors {
    let mut sensors = Vec::new();
    let (mut sum, mut count, mut max) = (0.0, 0usize, 0.0f64);
    for (i, name) in names.iter().enumerate() {
        let (mut s, mut m, mut c) = (0.0, 0.0f64, 0usize);
        for k in from..model[i].len().min(target[i].len()) {
            let d2: f64 = (0..3)
                .map(|a| (model[i][k][a] - target[i][k][a]).powi(2))
                .sum();
            s += d2;
            m = m.max(d2.sqrt());
            c += 1;
        }
        sensors.push(SensorError {
            name: name.clone(),
            rmse_mm: (s / c.max(1) as f64).sqrt(),
            max_mm: m,
        });
        sum += s;
        count += c;
        max = max.max(m);
    }
    Errors {
        sensors,
        rmse_mm: (sum / count.max(1) as f64).sqrt(),
        max_mm: max,
    }
}

/// A quantity the residual may follow, at each sample.
#[derive(Clone, Debug)]
pub struct Covariate {
    pub name: String,
    pub values: Vec<f64>,
}

/// How strongly one residual series follows one quantity.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Structure {
    pub quantity: String,
    pub sensor: String,
    pub axis: &'static str,
    pub correlation: f64,
}

/// The residual's analysis.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Analysis {
    /// Components analysed (sensors x 3 x samples).
    pub n: usize,
    pub rmse_mm: f64,
    /// sigma sqrt(3): the distance error of the declared noise alone.
    pub noise_rmse_mm: Option<f64>,
    pub chi2: Option<f64>,
    pub chi2_threshold: Option<f64>,
    pub runs: usize,
    pub runs_z: f64,
    pub lag1_autocorrelation: f64,
    pub lag1_threshold: f64,
    pub consistent_with_noise: bool,
    /// The strongest correlation with each quantity, largest first.
    pub structure: Vec<Structure>,
    pub findings: Vec<String>,
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// The correlation of 0.5 or more that counts as "follows".
pub const FOLLOWS: f64 = 0.5;

/// Analyses the residual model - target (per sensor, per sample, mm) over
/// the samples `from..`, with the declared per-axis noise, against the
/// covariates (each with a value per sample) and each sensor's speed.
pub fn analyse(
    names: &[String],
    model: &[Vec<[f64; 3]>],
    target: &[Vec<[f64; 3]>],
    times_s: &[f64],
    from: usize,
    noise_mm: Option<f64>,
    covariates: &[Covariate],
) -> Analysis {
    let n_samples = times_s.len();
    let series = residual_series(names.len(), model, target, from, n_samples);
    let pooled: Vec<f64> = series
        .iter()
        .flat_map(|(_, _, r)| r.iter().copied())
        .collect();
    let n = pooled.len();
    let rmse_mm = (pooled.iter().map(|v| v * v).sum::<f64>() / n.max(1) as f64 * 3.0).sqrt();
    let (runs, _, runs_z) = runs_test(&pooled);
    let lag1 = lag1_autocorrelation(&pooled);
    let lag1_threshold = Z / (n.max(1) as f64).sqrt();
    let (chi2, chi2_threshold) = match noise_mm {
        Some(s) => {
            let dof = n as f64;
            (
                Some(pooled.iter().map(|v| v * v).sum::<f64>() / (s * s)),
                Some(dof + Z * (2.0 * dof).sqrt()),
            )
        }
        None => (None, None),
    };
    let runs_ok = runs_z >= -Z;
    let lag_ok = lag1 <= lag1_threshold;
    let chi_ok = match (chi2, chi2_threshold) {
        (Some(c), Some(t)) => c <= t,
        _ => true,
    };
    // What it follows.
    let mut structure = covariate_structure(names, &series, times_s, covariates, from);
    structure.extend(speed_structure(names, &series, target, times_s, from));
    structure.sort_by(|a, b| b.correlation.abs().total_cmp(&a.correlation.abs()));
    let consistent_with_noise = runs_ok && lag_ok && chi_ok;
    let mut analysis = Analysis {
        n,
        rmse_mm,
        noise_rmse_mm: noise_mm.map(|s| s * 3f64.sqrt()),
        chi2,
        chi2_threshold,
        runs,
        runs_z,
        lag1_autocorrelation: lag1,
        lag1_threshold,
        consistent_with_noise,
        structure,
        findings: Vec::new(),
    };
    analysis.findings = findings(&analysis, runs_ok, lag_ok);
    analysis
}

/// The residual's component series (sensor, axis, model - target in mm
/// over the samples `from..n_samples`), sensor by sensor and axis by axis.
fn residual_series(
    n_sensors: usize,
    model: &[Vec<[f64; 3]>],
    target: &[Vec<[f64; 3]>],
    from: usize,
    n_samples: usize,
) -> Vec<(usize, usize, Vec<f64>)> {
    let mut series: Vec<(usize, usize, Vec<f64>)> = Vec::new();
    for i in 0..n_sensors {
        for a in 0..3 {
            let r: Vec<f64> = (from..n_samples)
                .map(|k| model[i][k][a] - target[i][k][a])
                .collect();
            series.push((i, a, r));
        }
    }
    series
}

/// The strongest correlation of a residual series with time and with each
/// covariate, one per quantity in that order.
fn covariate_structure(
    names: &[String],
    series: &[(usize, usize, Vec<f64>)],
    times_s: &[f64],
    covariates: &[Covariate],
    from: usize,
) -> Vec<Structure> {
    let n_samples = times_s.len();
    let mut quantities: Vec<Covariate> = vec![Covariate {
        name: "time".into(),
        values: times_s.to_vec(),
    }];
    quantities.extend(covariates.iter().cloned());
    let mut structure = Vec::new();
    for q in &quantities {
        let qv = &q.values[from..n_samples];
        let mut best: Option<Structure> = None;
        for (i, a, r) in series {
            let c = correlation(r, qv);
            if best.as_ref().is_none_or(|b| c.abs() > b.correlation.abs()) {
                best = Some(Structure {
                    quantity: q.name.clone(),
                    sensor: names[*i].clone(),
                    axis: AXES[*a],
                    correlation: c,
                });
            }
        }
        structure.extend(best);
    }
    structure
}

/// The strongest correlation of a residual series with its own sensor's
/// measured speed (mm/s); `None` without series.
fn speed_structure(
    names: &[String],
    series: &[(usize, usize, Vec<f64>)],
    target: &[Vec<[f64; 3]>],
    times_s: &[f64],
    from: usize,
) -> Option<Structure> {
    let mut speed_best: Option<Structure> = None;
    for (i, a, r) in series {
        let speed = speed_mm_per_s(&target[*i], times_s, from);
        let c = correlation(r, &speed);
        if speed_best
            .as_ref()
            .is_none_or(|b| c.abs() > b.correlation.abs())
        {
            speed_best = Some(Structure {
                quantity: "sensor speed".into(),
                sensor: names[*i].clone(),
                axis: AXES[*a],
                correlation: c,
            });
        }
    }
    speed_best
}

/// A track's speed (mm/s) at the samples `from..` by central differences,
/// one-sided at the first and the last sample.
fn speed_mm_per_s(track: &[[f64; 3]], times_s: &[f64], from: usize) -> Vec<f64> {
    let n_samples = times_s.len();
    (from..n_samples)
        .map(|k| {
            let (p, q) = if k == 0 {
                (0, 1)
            } else if k + 1 == n_samples {
                (k - 1, k)
            } else {
                (k - 1, k + 1)
            };
            let d: f64 = (0..3)
                .map(|b| (track[q][b] - track[p][b]).powi(2))
                .sum::<f64>()
                .sqrt();
            d / (times_s[q] - times_s[p])
        })
        .collect()
}

/// The analysis's findings in words: the residual's size against the
/// noise, its runs (`runs_ok`), its lag-1 correlation (`lag_ok`) and what
/// it follows.
fn findings(a: &Analysis, runs_ok: bool, lag_ok: bool) -> Vec<String> {
    let Analysis {
        n,
        rmse_mm,
        runs,
        runs_z,
        lag1_autocorrelation: lag1,
        lag1_threshold,
        ..
    } = *a;
    let mut findings = Vec::new();
    if let (Some(c), Some(t)) = (a.chi2, a.chi2_threshold) {
        findings.push(if c > t {
            format!(
                "The residual is larger than the declared noise: chi^2 = {c:.0} for {n} components (1 % point {t:.0}); {rmse_mm:.2} mm RMS against {:.2} mm from the noise alone.",
                a.noise_rmse_mm.unwrap_or(0.0)
            )
        } else {
            format!("The residual's size is within the declared noise: chi^2 = {c:.0} for {n} components (1 % point {t:.0}).")
        });
    }
    if !runs_ok {
        findings.push(format!(
            "Its signs come in long runs ({runs} runs, z = {runs_z:.1}): it is systematic, not noise."
        ));
    }
    if !lag_ok {
        findings.push(format!(
            "Neighbouring samples correlate (lag-1 autocorrelation {lag1:.2} > {lag1_threshold:.2})."
        ));
    }
    match a.structure.first() {
        Some(s) if s.correlation.abs() >= FOLLOWS => findings.push(format!(
            "It follows {}: correlation {:.2} ({} {}).",
            s.quantity, s.correlation, s.sensor, s.axis
        )),
        Some(s) => findings.push(format!(
            "It follows none of the quantities tried strongly (the largest correlation: {:.2} with {}).",
            s.correlation, s.quantity
        )),
        None => {}
    }
    findings
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(k: usize, seed: u64) -> f64 {
        // A fixed pseudo-random sequence in [-0.5, 0.5).
        let mut x = (k as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ seed;
        x ^= x >> 33;
        x = x.wrapping_mul(0xff51_afd7_ed55_8ccd);
        x ^= x >> 33;
        (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    #[test]
    fn noise_passes_and_a_drift_with_the_jaw_is_found() {
        let t: Vec<f64> = (0..200).map(|k| k as f64 * 0.01).collect();
        let names = vec!["TT".to_string()];
        let target = vec![vec![[0.0; 3]; 200]];
        // Uniform noise of standard deviation 0.3 mm: half-width 0.3 sqrt(3).
        let w = 0.3 * 12f64.sqrt();
        let white: Vec<[f64; 3]> = (0..200)
            .map(|k| {
                [
                    w * noise(3 * k, 1),
                    w * noise(3 * k + 1, 1),
                    w * noise(3 * k + 2, 1),
                ]
            })
            .collect();
        let jaw: Vec<f64> = t.iter().map(|x| -5.0 * (3.0 * x).sin().powi(2)).collect();
        let cov = [Covariate {
            name: "JAW z displacement".into(),
            values: jaw.clone(),
        }];
        let a = analyse(&names, &[white.clone()], &target, &t, 1, Some(0.3), &cov);
        assert!(a.consistent_with_noise, "{:?}", a.findings);
        let drift: Vec<[f64; 3]> = white
            .iter()
            .zip(&jaw)
            .map(|(p, j)| [p[0], p[1], p[2] - 0.3 * j])
            .collect();
        let b = analyse(&names, &[drift], &target, &t, 1, Some(0.3), &cov);
        assert!(!b.consistent_with_noise);
        assert_eq!(b.structure[0].quantity, "JAW z displacement");
        assert!(
            b.structure[0].correlation < -FOLLOWS,
            "{:?}",
            b.structure[0]
        );
    }

    #[test]
    fn errors_are_distances() {
        let m = vec![vec![[0.0; 3], [3.0, 4.0, 0.0]]];
        let t = vec![vec![[0.0; 3], [0.0; 3]]];
        let e = errors(&["A".into()], &m, &t, 1);
        assert!((e.rmse_mm - 5.0).abs() < 1e-12 && (e.max_mm - 5.0).abs() < 1e-12);
    }
}
