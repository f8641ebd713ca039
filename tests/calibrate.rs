//! The calibration loop: forward models against the solver and the closed
//! forms of every homogeneous kind, synthetic data holding an undeclared
//! effect (one test per candidate, and two at once), data with no missing
//! effect, bad input, and the real muscle data.
//!
//! Synthetic data are made by independent closed forms written here (the
//! incompressible Yeoh/Mooney-Rivlin uniaxial stress, its hereditary
//! integral evaluated by quadrature on a fine grid, the compressible
//! principal-stretch equations solved by bisection), never by the fit's own
//! forward model, with Gaussian noise of a stated level.

mod common;

use glossa::calibrate::experiment::{Dataset, Experiment, Kind, Measured, Plates, Specimen};
use glossa::calibrate::{calibrate, forward, report, Report};
use glossa::model::TissueParams;
use std::path::{Path, PathBuf};

/// Deterministic standard normal deviates (splitmix64 + Box-Muller).
struct Noise(u64);
impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

/// Material constants of the independent closed forms.
#[derive(Clone, Copy)]
struct Truth {
    c10: f64,
    c20: f64,
    c30: f64,
    c01: f64,
    g: [f64; 2],
    tau: [f64; 2],
    /// The strain sensitivity of the Prony weights: g_i max(0, 1 + beta (I1 - 3)).
    beta: f64,
}

const BASE: Truth = Truth {
    c10: 400.0,
    c20: 150.0,
    c30: 0.0,
    c01: 0.0,
    g: [0.0; 2],
    tau: [1.0; 2],
    beta: 0.0,
};

/// The weights' strain factor max(0, 1 + beta (I1 - 3)) at the principal
/// stretches `s` (incompressible: I1bar = I1).
fn weight(m: &Truth, s: [f64; 3]) -> f64 {
    let i1 = s[0] * s[0] + s[1] * s[1] + s[2] * s[2];
    (1.0 + m.beta * (i1 - 3.0)).max(0.0)
}

fn w1(m: &Truth, i1m3: f64) -> f64 {
    m.c10 + 2.0 * m.c20 * i1m3 + 3.0 * m.c30 * i1m3 * i1m3
}

/// The principal stretches of the incompressible stretch test `kind` at
/// stretch `l`: uniaxial (l, l^-1/2, l^-1/2), equibiaxial (l, l, l^-2),
/// pure shear (l, 1, 1/l).
fn principal_stretches(kind: Kind, l: f64) -> [f64; 3] {
    match kind {
        Kind::Uniaxial => [l, 1.0 / l.sqrt(), 1.0 / l.sqrt()],
        Kind::Equibiaxial => [l, l, 1.0 / (l * l)],
        Kind::PureShear => [l, 1.0, 1.0 / l],
        other => panic!("{other:?} is not a stretch test"),
    }
}

/// Incompressible 2nd Piola-Kirchhoff isochoric stresses (S11, S33) at the
/// principal stretches `s`:
/// S_i = 2 W1 (1 - I1 / (3 c_i)) + 2 W2 (I1 - c_i - 2 I2 / (3 c_i)), c_i = s_i^2.
fn s_iso(m: &Truth, s: [f64; 3]) -> (f64, f64) {
    let c = s.map(|x| x * x);
    let i1 = c[0] + c[1] + c[2];
    let i2 = c[0] * c[1] + c[1] * c[2] + c[0] * c[2];
    let a = 2.0 * w1(m, i1 - 3.0);
    let b = 2.0 * m.c01;
    let si = |ci: f64| a * (1.0 - i1 / (3.0 * ci)) + b * (i1 - ci - 2.0 * i2 / (3.0 * ci));
    (si(c[0]), si(c[2]))
}

/// Nominal (or Cauchy) stress history along the stretch of the
/// incompressible viscoelastic law in the stretch test `kind`, by
/// quadrature of the hereditary integral
/// Q_i(t) = int g_i w(s) exp(-(t - s)/tau_i) dS_iso(s) on a grid of `fine`
/// points per data interval (midpoint rule, the weight w at the midpoint),
/// stretch interpolated linearly. With hereditary parts q = (Q11, Q33) and
/// the third axis stress-free, P11 = l (S11 + Q11) - c3 (S33 + Q33) / l,
/// c3 = l3^2.
fn stretch_truth(m: &Truth, kind: Kind, t: &[f64], l: &[f64], cauchy: bool) -> Vec<f64> {
    let fine = 400;
    let mut q = [[0.0f64; 2]; 2];
    let s_at = |l: f64| s_iso(m, principal_stretches(kind, l));
    let (mut s_prev, mut t_prev) = (s_at(l[0]), t[0]);
    let nominal = |l: f64, s: (f64, f64), q: &[[f64; 2]; 2]| {
        let (q11, q33) = (q[0][0] + q[1][0], q[0][1] + q[1][1]);
        let c3 = principal_stretches(kind, l)[2].powi(2);
        let p = l * (s.0 + q11) - c3 * (s.1 + q33) / l;
        if cauchy {
            p * l
        } else {
            p
        }
    };
    // The first sample is reached from rest instantaneously (samples start at l = 1 here).
    for i in 0..2 {
        q[i] = [m.g[i] * s_prev.0, m.g[i] * s_prev.1];
    }
    let mut out = vec![nominal(l[0], s_prev, &q)];
    for k in 1..t.len() {
        for j in 1..=fine {
            let tj = t[k - 1] + (t[k] - t[k - 1]) * j as f64 / fine as f64;
            let lj = l[k - 1] + (l[k] - l[k - 1]) * j as f64 / fine as f64;
            let s = s_at(lj);
            let h = tj - t_prev;
            let l_mid = lj - 0.5 * (l[k] - l[k - 1]) / fine as f64;
            let w = weight(m, principal_stretches(kind, l_mid));
            for i in 0..2 {
                // Midpoint quadrature of int g w exp(-(t - s)/tau) dS.
                let d = (-h / m.tau[i]).exp();
                let mid = (-0.5 * h / m.tau[i]).exp();
                q[i][0] = d * q[i][0] + m.g[i] * w * mid * (s.0 - s_prev.0);
                q[i][1] = d * q[i][1] + m.g[i] * w * mid * (s.1 - s_prev.1);
            }
            s_prev = s;
            t_prev = tj;
        }
        out.push(nominal(l[k], s_prev, &q));
    }
    out
}

/// The uniaxial history of [`stretch_truth`].
fn uniaxial_truth(m: &Truth, t: &[f64], l: &[f64], cauchy: bool) -> Vec<f64> {
    stretch_truth(m, Kind::Uniaxial, t, l, cauchy)
}

/// Compressible nominal stress along the stretch (Yeoh, kappa/2 (ln J)^2)
/// of the stretch test `kind` at stretch `l`: F = diag(l, l2, x), l2 = x,
/// l, 1 (uniaxial, equibiaxial, pure shear), the free stretch x found by
/// bisection of the principal stress of its axis,
/// P_i = 2 W1 J^-2/3 (l_i - I1 / (3 l_i)) + kappa ln J / l_i.
fn compressible_stretch_truth(m: &Truth, kappa: f64, kind: Kind, l: f64) -> f64 {
    let p_of = |x: f64| {
        let l2 = match kind {
            Kind::Uniaxial => x,
            Kind::Equibiaxial => l,
            Kind::PureShear => 1.0,
            other => panic!("{other:?} is not a stretch test"),
        };
        let j = l * l2 * x;
        let j23 = j.powf(-2.0 / 3.0);
        let i1 = l * l + l2 * l2 + x * x;
        let w = w1(m, j23 * i1 - 3.0);
        let p11 = 2.0 * w * j23 * (l - i1 / (3.0 * l)) + kappa * j.ln() / l;
        let p33 = 2.0 * w * j23 * (x - i1 / (3.0 * x)) + kappa * j.ln() / x;
        (p11, p33)
    };
    let (mut lo, mut hi) = (0.1, 5.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if p_of(mid).1 > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    p_of(0.5 * (lo + hi)).0
}

/// The uniaxial stress of [`compressible_stretch_truth`].
fn compressible_truth(m: &Truth, kappa: f64, l: f64) -> f64 {
    compressible_stretch_truth(m, kappa, Kind::Uniaxial, l)
}

/// A ramp from stretch 1 to `l_end` over `t_ramp`, then a hold to `t_end`, `n` samples.
fn ramp_hold(l_end: f64, t_ramp: f64, t_end: f64, n: usize) -> (Vec<f64>, Vec<f64>) {
    let t: Vec<f64> = (0..n).map(|i| t_end * i as f64 / (n - 1) as f64).collect();
    let l = t
        .iter()
        .map(|&t| 1.0 + (l_end - 1.0) * (t / t_ramp).min(1.0))
        .collect();
    (t, l)
}

struct Case {
    dir: tempfile::TempDir,
    files: Vec<(String, String)>,
}

impl Case {
    fn new() -> Case {
        Case {
            dir: tempfile::tempdir().unwrap(),
            files: vec![],
        }
    }
    fn csv(&mut self, name: &str, header: &str, rows: &[Vec<f64>]) -> &mut Self {
        let mut s = format!("{header}\n");
        for r in rows {
            s += &r
                .iter()
                .map(|v| format!("{v:.9e}"))
                .collect::<Vec<_>>()
                .join(",");
            s += "\n";
        }
        std::fs::write(self.dir.path().join(name), s).unwrap();
        self.files.push((name.into(), header.into()));
        self
    }
    fn write(&self, toml: &str) -> PathBuf {
        let p = self.dir.path().join("experiment.toml");
        std::fs::write(&p, toml).unwrap();
        p
    }
}

fn columns(t: &[f64], l: &[f64], s: &[f64]) -> Vec<Vec<f64>> {
    (0..t.len()).map(|i| vec![t[i], l[i], s[i]]).collect()
}

fn add_noise(s: &[f64], sigma: f64, seed: u64) -> Vec<f64> {
    let mut n = Noise(seed);
    s.iter().map(|v| v + sigma * n.normal()).collect()
}

const DECLARED: &str = r#"
[model]
material = "yeoh"
fit = ["c10", "c20"]
[model.start]
c10 = 300.0
c20 = 50.0
"#;

fn uniaxial_toml(files: &[&str], noise: f64, extra: &str) -> String {
    let mut s = String::new();
    for f in files {
        s += &format!("[[dataset]]\nkind = \"uniaxial\"\nfile = \"{f}\"\nnoise = {noise}\n\n");
    }
    s + DECLARED + extra
}

fn run(path: &Path) -> Report {
    let exp = Experiment::load(path).unwrap();
    let r = calibrate(&exp).unwrap();
    for l in &r.story {
        println!("{l}");
    }
    let out = path.parent().unwrap().join("out");
    report::write_all(&r, &exp, &out).unwrap();
    for p in report::PLOTS {
        assert!(out.join(p).exists(), "{p} missing");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    for key in [
        "declared",
        "residual",
        "candidates",
        "rounds",
        "selected",
        "selected_effects",
        "final",
        "improvement",
        "held_out",
    ] {
        assert!(json.get(key).is_some(), "report.json lacks {key}");
    }
    for key in ["params", "rmse", "nrmse"] {
        assert!(json["declared"].get(key).is_some() && json["final"].get(key).is_some());
    }
    assert!(json["residual"].get("consistent_with_noise").is_some());
    assert!(json["residual"].get("structure").is_some());
    r
}

fn param(r: &Report, name: &str) -> f64 {
    r.final_fit.params[name].value
}

fn assert_found(r: &Report, effect: &str, noise: f64) {
    assert!(
        !r.residual.consistent_with_noise,
        "the declared fit's residual should be above the noise"
    );
    assert_eq!(r.selected.as_deref(), Some(effect), "selected effect");
    assert!(
        r.final_fit.rmse < 1.25 * noise,
        "final RMSE {} should be near the noise {noise}",
        r.final_fit.rmse
    );
    assert!(r.final_residual.consistent_with_noise);
    // Held out: the effect must also predict the blocks it was not fitted
    // to, better than the declared model, and to near the noise (a block's
    // prediction error adds the parameters' uncertainty, a few % of the
    // noise for these sizes, to the noise itself).
    let (before, after) = (
        r.held_out.declared.as_ref().expect("held-out declared"),
        r.held_out.final_fit.as_ref().expect("held-out final"),
    );
    println!(
        "held out: declared {:.4e}, final {:.4e} (noise {noise})",
        before.rmse, after.rmse
    );
    assert!(
        after.rmse < before.rmse,
        "{} vs {}",
        after.rmse,
        before.rmse
    );
    assert!(
        after.rmse < 1.5 * noise,
        "held-out RMSE {} should be near the noise {noise}",
        after.rmse
    );
}

/// The closed form of the homogeneous kinds against the solver: a block
/// compressed between frictionless plates (quarter mesh, symmetry planes)
/// to stretch 0.8 and held, viscoelastic with C01 and C30: force / A0 must
/// equal the closed form's nominal stress within 0.5% at every sample.
#[test]
fn homogeneous_closed_form_agrees_with_the_solver() {
    let mut tissue = TissueParams {
        yeoh: glossa::terms::yeoh::YeohParams {
            c10_pa: 400.0,
            c20_pa: 150.0,
            c30_pa: 30.0,
            c01_pa: 60.0,
            ..Default::default()
        },
        ..Default::default()
    };
    tissue.prony.g = [0.6, 0.0, 0.0];
    tissue.prony.tau_s = [3.0, 1.0, 1.0];
    let h = 0.01;
    let (t, l) = ramp_hold(0.8, 5.0, 15.0, 16);
    let disp: Vec<f64> = l.iter().map(|l| (1.0 - l) * h).collect();
    let ds = Dataset {
        name: "block".into(),
        kind: Kind::Compression,
        file: PathBuf::new(),
        measured: Measured::ForceN,
        time_s: t.clone(),
        drive: disp,
        data: vec![0.0; t.len()],
        noise: None,
        specimen: Specimen::Block {
            size_m: [h, h, h],
            plates: Plates::Frictionless,
        },
        mesh: [2, 2, 2],
        fibre: None,
    };
    let p = forward::Physical {
        tissue,
        friction: 0.0,
        incompressible: false,
    };
    let force = forward::predict(&p, &ds).unwrap();
    let closed = forward::uniaxial(&tissue, &t, &l, Measured::NominalStressPa);
    let mut worst: f64 = 0.0;
    for k in 1..t.len() {
        let solver = -force[k] / (h * h);
        let err = (solver - closed[k]).abs() / closed[k].abs();
        println!(
            "t {:6.2} s  stretch {:.3}  solver {solver:9.3} Pa  closed form {:9.3} Pa  ({:.3}%)",
            t[k],
            l[k],
            closed[k],
            100.0 * err
        );
        worst = worst.max(err);
    }
    assert!(worst < 0.005, "worst disagreement {:.3}%", 100.0 * worst);
}

/// The fit's closed form against the independent incompressible one.
#[test]
fn closed_form_matches_the_independent_incompressible_solution() {
    let m = Truth {
        c01: 80.0,
        c30: 20.0,
        g: [0.5, 0.3],
        tau: [2.0, 20.0],
        ..BASE
    };
    let (t, l) = ramp_hold(0.7, 10.0, 60.0, 31);
    let truth = uniaxial_truth(&m, &t, &l, true);
    let mut tissue = TissueParams {
        yeoh: glossa::terms::yeoh::YeohParams {
            c10_pa: m.c10,
            c20_pa: m.c20,
            c30_pa: m.c30,
            c01_pa: m.c01,
            ..Default::default()
        },
        ..Default::default()
    };
    tissue.prony.g = [0.5, 0.3, 0.0];
    tissue.prony.tau_s = [2.0, 20.0, 1.0];
    let ours = forward::uniaxial(&tissue, &t, &l, Measured::CauchyStressPa);
    for k in 1..t.len() {
        let err = (ours[k] - truth[k]).abs() / truth[k].abs();
        assert!(
            err < 2e-3,
            "t {}: {} vs {} ({err})",
            t[k],
            ours[k],
            truth[k]
        );
    }
}

/// The exactly incompressible closed form (the default without a bulk
/// modulus) against the independent incompressible solution, for a stiff
/// elastomer-like law to a stretch of 7 and in compression: exact to
/// rounding, where the penalty form at the registry's bulk modulus is not.
#[test]
fn incompressible_closed_form_is_exact_for_a_stiff_material() {
    let m = Truth {
        c10: 2.0e5,
        c20: 1.5e3,
        c30: 20.0,
        c01: 1.0e4,
        ..BASE
    };
    let tissue = TissueParams {
        yeoh: glossa::terms::yeoh::YeohParams {
            c10_pa: m.c10,
            c20_pa: m.c20,
            c30_pa: m.c30,
            c01_pa: m.c01,
        },
        ..Default::default()
    };
    for (l_end, measured, cauchy) in [
        (7.0, Measured::NominalStressPa, false),
        (0.5, Measured::CauchyStressPa, true),
    ] {
        let (t, l) = ramp_hold(l_end, 10.0, 10.0, 30);
        let truth = uniaxial_truth(&m, &t, &l, cauchy);
        let exact = forward::uniaxial_incompressible(&tissue, &t, &l, measured);
        let penalty = forward::uniaxial(&tissue, &t, &l, measured);
        let rel = |a: &[f64]| {
            (1..t.len())
                .map(|k| ((a[k] - truth[k]) / truth[k]).abs())
                .fold(0.0, f64::max)
        };
        assert!(rel(&exact) < 1e-9, "incompressible: {}", rel(&exact));
        assert!(rel(&penalty) > 0.05, "penalty form: {}", rel(&penalty));
    }
    // Simple shear to gamma = 3: P12 = 2 gamma (W1(I1 = 3 + gamma^2) + C01).
    let (t, g) = ramp_hold(4.0, 10.0, 10.0, 30);
    let g: Vec<f64> = g.iter().map(|x| x - 1.0).collect();
    let ours = forward::shear_incompressible(&tissue, &t, &g);
    for k in 1..t.len() {
        let truth = 2.0 * g[k] * (w1(&m, g[k] * g[k]) + m.c01);
        assert!(
            ((ours[k] - truth) / truth).abs() < 1e-9,
            "shear {}: {} vs {truth}",
            g[k],
            ours[k]
        );
    }
}

/// The closed forms of the equibiaxial and pure-shear kinds: the exactly
/// incompressible forward model against the nominal stresses derived here,
/// in tension and compression, nominal and Cauchy, for a law with C20,
/// C30 and C01,
///   equibiaxial, F = diag(l, l, l^-2):  P = 2 (l - l^-5) (W1 + l^2 C01),  I1 = 2 l^2 + l^-4,
///   pure shear,  F = diag(l, 1, 1/l):   P = 2 (l - l^-3) (W1 + C01),      I1 = l^2 + 1 + l^-2,
/// (from sigma_i - sigma_3 = 2 (l_i^2 - l_3^2) W1 - 2 (l_i^-2 - l_3^-2) W2,
/// P = sigma_1 / l, the third axis stress-free), and the library's own
/// closed forms used by the stability check; with Prony terms against the
/// hereditary integral by quadrature; and the compressible variant
/// against the principal-stretch equations solved by bisection.
#[test]
fn equibiaxial_and_pure_shear_closed_forms_are_exact() {
    let m = Truth {
        c30: 20.0,
        c01: 80.0,
        ..BASE
    };
    let yeoh = glossa::terms::yeoh::YeohParams {
        c10_pa: m.c10,
        c20_pa: m.c20,
        c30_pa: m.c30,
        c01_pa: m.c01,
    };
    let tissue = TissueParams {
        yeoh,
        ..Default::default()
    };
    let equibiaxial = |l: f64| {
        let i1 = 2.0 * l * l + l.powi(-4);
        2.0 * (l - l.powi(-5)) * (w1(&m, i1 - 3.0) + l * l * m.c01)
    };
    let pure_shear = |l: f64| {
        let i1 = l * l + 1.0 + l.powi(-2);
        2.0 * (l - l.powi(-3)) * (w1(&m, i1 - 3.0) + m.c01)
    };
    let cases: [(
        Kind,
        forward::StretchTest,
        &dyn Fn(f64) -> f64,
        fn(&glossa::terms::yeoh::YeohParams, f64) -> f64,
    ); 2] = [
        (
            Kind::Equibiaxial,
            forward::StretchTest::Equibiaxial,
            &equibiaxial,
            glossa::terms::yeoh::equibiaxial_nominal_stress,
        ),
        (
            Kind::PureShear,
            forward::StretchTest::PureShear,
            &pure_shear,
            glossa::terms::yeoh::pure_shear_nominal_stress,
        ),
    ];
    for (kind, test, closed, library) in cases {
        for l_end in [2.0, 0.6] {
            let (t, l) = ramp_hold(l_end, 10.0, 10.0, 30);
            let nominal = forward::stretch_test_incompressible(
                test,
                &tissue,
                &t,
                &l,
                Measured::NominalStressPa,
            );
            let cauchy = forward::stretch_test_incompressible(
                test,
                &tissue,
                &t,
                &l,
                Measured::CauchyStressPa,
            );
            for k in 1..t.len() {
                let p = closed(l[k]);
                let rel = |x: f64, truth: f64| ((x - truth) / truth).abs();
                assert!(
                    rel(nominal[k], p) < 1e-9,
                    "{kind:?} l {}: {} vs {p}",
                    l[k],
                    nominal[k]
                );
                assert!(
                    rel(cauchy[k], l[k] * p) < 1e-9,
                    "{kind:?} Cauchy at l {}",
                    l[k]
                );
                assert!(
                    rel(library(&yeoh, l[k]), p) < 1e-12,
                    "{kind:?} library at l {}",
                    l[k]
                );
            }
        }
        // Relaxation: two Prony terms, ramp and hold, in tension and
        // compression (the recursion's sub-steps against the quadrature: at
        // most 1.1e-4 here).
        let mv = Truth {
            g: [0.5, 0.3],
            tau: [2.0, 20.0],
            ..m
        };
        let mut visco = tissue;
        visco.prony.g = [0.5, 0.3, 0.0];
        visco.prony.tau_s = [2.0, 20.0, 1.0];
        for l_end in [1.5, 0.7] {
            let (t, l) = ramp_hold(l_end, 10.0, 60.0, 31);
            let truth = stretch_truth(&mv, kind, &t, &l, true);
            let ours = forward::stretch_test_incompressible(
                test,
                &visco,
                &t,
                &l,
                Measured::CauchyStressPa,
            );
            for k in 1..t.len() {
                let err = ((ours[k] - truth[k]) / truth[k]).abs();
                assert!(
                    err < 5e-4,
                    "{kind:?} t {}: {} vs {} ({err})",
                    t[k],
                    ours[k],
                    truth[k]
                );
            }
        }
        // Compressible, without C01: kappa = 2 mu, the free stretch solved
        // by Newton.
        let kappa = 2.0 * 2.0 * m.c10;
        let mut soft = TissueParams {
            yeoh: glossa::terms::yeoh::YeohParams {
                c01_pa: 0.0,
                ..yeoh
            },
            ..Default::default()
        };
        soft.volumetric.bulk_modulus_pa = kappa;
        let elastic = Truth { c01: 0.0, ..m };
        for l_end in [1.6, 0.7] {
            let (t, l) = ramp_hold(l_end, 10.0, 10.0, 20);
            let ours = forward::stretch_test(test, &soft, &t, &l, Measured::NominalStressPa);
            for k in 1..t.len() {
                let truth = compressible_stretch_truth(&elastic, kappa, kind, l[k]);
                let err = ((ours[k] - truth) / truth).abs();
                assert!(
                    err < 1e-8,
                    "{kind:?} compressible l {}: {} vs {truth}",
                    l[k],
                    ours[k]
                );
            }
        }
    }
}

/// The stability check of the equibiaxial and pure-shear kinds follows
/// their own closed forms. A law that softens (C10 = 0.2 MPa, C20 = -12
/// kPa) loses its tangent stiffness at a stretch of 1.56 in equibiaxial
/// tension, 2.01 in pure shear and 2.12 in uniaxial tension: to 1.9 it is
/// unstable equibiaxially only, its least tangent the slope of the
/// equibiaxial nominal stress; to 2.06 in pure shear but not uniaxially.
#[test]
fn stability_follows_the_kind_of_stretch_test() {
    let m = Truth {
        c10: 2.0e5,
        c20: -1.2e4,
        ..BASE
    };
    let tissue = TissueParams {
        yeoh: glossa::terms::yeoh::YeohParams {
            c10_pa: m.c10,
            c20_pa: m.c20,
            ..Default::default()
        },
        ..Default::default()
    };
    let dataset = |kind: Kind, l_end: f64| {
        let (t, l) = ramp_hold(l_end, 10.0, 10.0, 20);
        Dataset {
            name: kind.name().into(),
            kind,
            file: PathBuf::new(),
            measured: Measured::NominalStressPa,
            time_s: t.clone(),
            drive: l,
            data: vec![0.0; t.len()],
            noise: None,
            specimen: Specimen::Homogeneous,
            mesh: [1, 1, 1],
            fibre: None,
        }
    };
    let st = glossa::calibrate::stability(&[dataset(Kind::Equibiaxial, 1.9)], &tissue);
    assert!(!st.stable, "{st:?}");
    assert_eq!(st.dataset.as_deref(), Some("equibiaxial"));
    assert_eq!(st.drive, Some("stretch"));
    let at = st.at.unwrap();
    let p = |l: f64| {
        let i1 = 2.0 * l * l + l.powi(-4);
        2.0 * (l - l.powi(-5)) * w1(&m, i1 - 3.0)
    };
    let h = 1e-5;
    let slope = (p(at + h) - p(at - h)) / (2.0 * h);
    let least = st.min_tangent_pa.unwrap();
    assert!(
        least < 0.0 && ((least - slope) / slope).abs() < 1e-4,
        "least tangent {least} Pa at {at}, slope of the equibiaxial closed form {slope} Pa"
    );
    let stable = |kind: Kind, l_end: f64| {
        glossa::calibrate::stability(&[dataset(kind, l_end)], &tissue).stable
    };
    assert!(stable(Kind::Uniaxial, 1.9) && stable(Kind::PureShear, 1.9));
    assert!(!stable(Kind::PureShear, 2.06) && stable(Kind::Uniaxial, 2.06));
}

/// Fits of the new kinds recover known parameters: equibiaxial (nominal
/// stress) and pure-shear (Cauchy stress) data of a viscoelastic Yeoh law
/// (C10 = 400 Pa, C20 = 150 Pa, g = 0.5, tau = 5 s), tension and
/// compression each ramped in 2 s and in 20 s and held, from the
/// independent closed form with 5 Pa of noise; the declared model frees
/// C10, C20, g1 and tau1 from a start off the truth. Each is recovered
/// within three standard errors, the residual is noise.
#[test]
fn fits_recover_known_parameters_from_equibiaxial_and_pure_shear_data() {
    let m = Truth {
        g: [0.5, 0.0],
        tau: [5.0, 1.0],
        ..BASE
    };
    let sigma = 5.0;
    for (kind, l_ends, cauchy) in [
        (Kind::Equibiaxial, [1.4, 0.8], false),
        (Kind::PureShear, [1.6, 0.7], true),
    ] {
        let mut case = Case::new();
        let mut toml = String::new();
        let header = if cauchy {
            "time_s,stretch,cauchy_stress_pa"
        } else {
            "time_s,stretch,nominal_stress_pa"
        };
        let mut i = 0;
        for l_end in l_ends {
            for ramp in [2.0, 20.0] {
                let (t, l) = ramp_hold(l_end, ramp, ramp + 40.0, 40);
                let s = add_noise(&stretch_truth(&m, kind, &t, &l, cauchy), sigma, 101 + i);
                let f = format!("d{i}.csv");
                case.csv(&f, header, &columns(&t, &l, &s));
                toml += &format!(
                    "[[dataset]]\nkind = \"{}\"\nfile = \"{f}\"\nnoise = {sigma}\n\n",
                    kind.name()
                );
                i += 1;
            }
        }
        toml += "[model]\nmaterial = \"yeoh\"\nfit = [\"c10\", \"c20\", \"g1\", \"tau1\"]\n\
                 [model.start]\nc10 = 300.0\nc20 = 50.0\ng1 = 0.2\ntau1 = 1.0\n\
                 [candidates]\ntry = []\n";
        let r = run(&case.write(&toml));
        assert!(r.residual.consistent_with_noise, "{kind:?}");
        assert!(
            r.declared.rmse < 1.25 * sigma,
            "{kind:?}: RMSE {} vs noise {sigma}",
            r.declared.rmse
        );
        for (name, truth) in [("c10", m.c10), ("c20", m.c20), ("g1", 0.5), ("tau1", 5.0)] {
            let e = &r.declared.params[name];
            let se = e.std_error.expect("standard error");
            println!("{kind:?} {name} = {} +/- {se} (truth {truth})", e.value);
            assert!(
                (e.value - truth).abs() < 3.0 * se,
                "{kind:?} {name} {} +/- {se} vs {truth}",
                e.value
            );
        }
        assert!(r.declared.stability.stable);
    }
}

/// Bad input of the new kinds is refused like that of the others: a
/// missing stretch column, a stretch that is not positive, time that does
/// not increase, a column of another kind, a specimen key, an unknown kind
/// (the message lists them all).
#[test]
fn bad_equibiaxial_and_pure_shear_input_is_refused() {
    let case = Case::new();
    let write = |name: &str, text: &str| std::fs::write(case.dir.path().join(name), text).unwrap();
    write("nostretch.csv", "time_s,nominal_stress_pa\n0,0\n1,2\n2,3\n");
    write(
        "negative.csv",
        "time_s,stretch,nominal_stress_pa\n0,1,0\n1,-0.5,-50\n2,0.8,-120\n",
    );
    write(
        "back.csv",
        "time_s,stretch,cauchy_stress_pa\n0,1,0\n1,1.1,50\n1,1.2,120\n",
    );
    write(
        "shear.csv",
        "time_s,stretch,nominal_shear_stress_pa\n0,1,0\n1,1.1,5\n2,1.2,9\n",
    );
    write(
        "ok.csv",
        "time_s,stretch,nominal_stress_pa\n0,1,0\n1,1.1,50\n2,1.2,120\n",
    );
    let toml = |kind: &str, file: &str, extra: &str| {
        format!("[[dataset]]\nkind = \"{kind}\"\nfile = \"{file}\"\n{extra}\n{DECLARED}")
    };
    let e = load_err(&case, &toml("equibiaxial", "nostretch.csv", ""));
    assert!(
        e.contains("nostretch.csv:1:1") && e.contains("missing column stretch"),
        "{e}"
    );
    let e = load_err(&case, &toml("pure_shear", "negative.csv", ""));
    assert!(
        e.contains("negative.csv:3:3") && e.contains("stretch -0.5 must be > 0"),
        "{e}"
    );
    let e = load_err(&case, &toml("equibiaxial", "back.csv", ""));
    assert!(
        e.contains("back.csv:4:1") && e.contains("time_s") && e.contains("increas"),
        "{e}"
    );
    let e = load_err(&case, &toml("equibiaxial", "shear.csv", ""));
    assert!(
        e.contains("nominal_shear_stress_pa")
            && e.contains("does not match the kind equibiaxial")
            && e.contains(
                "an equibiaxial dataset needs time_s,stretch,nominal_stress_pa or cauchy_stress_pa"
            ),
        "{e}"
    );
    let e = load_err(
        &case,
        &toml("pure_shear", "ok.csv", "specimen_m = [0.01, 0.01, 0.01]"),
    );
    assert!(
        e.contains("experiment.toml:4:")
            && e.contains("specimen_m has no meaning for a homogeneous pure_shear dataset"),
        "{e}"
    );
    let e = load_err(&case, &toml("biaxial", "ok.csv", ""));
    assert!(
        e.contains("experiment.toml:2:")
            && e.contains("dataset.kind")
            && e.contains(
                "unknown kind 'biaxial' (known: uniaxial, equibiaxial, pure_shear, shear, compression, indentation)"
            ),
        "{e}"
    );
    // And a good file of each kind loads, its drive the stretch.
    for kind in ["equibiaxial", "pure_shear"] {
        let exp = Experiment::load(&case.write(&toml(kind, "ok.csv", ""))).unwrap();
        assert_eq!(exp.datasets[0].kind.name(), kind);
        assert_eq!(exp.datasets[0].drive_name(), "stretch");
    }
}

/// Uniaxial tension of a stiff elastomer-like material (C10 = 0.2 MPa) to
/// a stretch of 7, fitted from the tongue's start values (three orders of
/// magnitude off): the declared Yeoh law fits to within the noise, nothing
/// on a bound, and `compressible` is not selected on incompressible data.
#[test]
fn stiff_material_fits_to_within_noise_and_stays_incompressible() {
    let m = Truth {
        c10: 2.0e5,
        c20: 1.5e3,
        ..BASE
    };
    let mut case = Case::new();
    // About 0.4% of the peak stress (4.7 MPa).
    let sigma = 2.0e4;
    let mut files = vec![];
    for (i, l_end) in [7.0, 0.6].iter().enumerate() {
        let (t, l) = ramp_hold(*l_end, 10.0, 10.0, 40);
        let s = add_noise(&uniaxial_truth(&m, &t, &l, false), sigma, 51 + i as u64);
        let f = format!("u{i}.csv");
        case.csv(&f, "time_s,stretch,nominal_stress_pa", &columns(&t, &l, &s));
        files.push(f);
    }
    let names: Vec<&str> = files.iter().map(|s| s.as_str()).collect();
    let toml = uniaxial_toml(&names, sigma, "[candidates]\ntry = [\"compressible\"]\n");
    let r = run(&case.write(&toml));
    assert!(
        r.declared.at_bounds.is_empty(),
        "{:?}",
        r.declared.at_bounds
    );
    assert!(r.residual.consistent_with_noise);
    assert!(
        r.declared.rmse < 1.25 * sigma,
        "RMSE {} vs noise {sigma}",
        r.declared.rmse
    );
    for (name, truth) in [("c10", m.c10), ("c20", m.c20)] {
        let e = &r.declared.params[name];
        let se = e.std_error.expect("standard error");
        assert!(
            (e.value - truth).abs() < 3.0 * se,
            "{name} {} +/- {se} vs {truth}",
            e.value
        );
    }
    assert!(r.declared.stability.stable);
    let c = &r.candidates[0];
    assert!(c.tried, "{}", c.note);
    assert!(!c.demanded && c.delta_bic.unwrap() > -10.0);
    assert_eq!(r.selected, None);
    // Compressibility only ever lowers the bulk modulus from its
    // incompressible tie, 1000 mu.
    let kappa = c.params["bulk_modulus"].value;
    let mu = 2.0 * r.declared.params["c10"].value;
    assert!(
        kappa <= 1000.0 * mu * (1.0 + 1e-9),
        "kappa {kappa}, mu {mu}"
    );
}

/// Rubber-like softening at moderate strain (C20 < 0): the fit finds the
/// negative C20 the data demand, from a positive start, and reports the
/// law stable over the data's range.
#[test]
fn negative_c20_is_found_where_the_data_demand_it() {
    let m = Truth {
        c10: 2.0e5,
        c20: -3.0e3,
        ..BASE
    };
    let mut case = Case::new();
    let sigma = 3.0e3;
    let (t, l) = ramp_hold(3.0, 10.0, 10.0, 40);
    let s = add_noise(&uniaxial_truth(&m, &t, &l, false), sigma, 61);
    case.csv(
        "u.csv",
        "time_s,stretch,nominal_stress_pa",
        &columns(&t, &l, &s),
    );
    let r = run(&case.write(&uniaxial_toml(
        &["u.csv"],
        sigma,
        "[candidates]\ntry = []\n",
    )));
    assert!(r.residual.consistent_with_noise);
    let e = &r.declared.params["c20"];
    let se = e.std_error.expect("standard error");
    assert!(
        e.value < 0.0 && (e.value - m.c20).abs() < 3.0 * se,
        "c20 {} +/- {se} vs {}",
        e.value,
        m.c20
    );
    assert!(r.declared.stability.stable);
    assert!(!r.story.iter().any(|l| l.contains("unstable")));
}

/// Data that soften under load within their range (the stress peaks before
/// the end of the tension): the fitted law's tangent stiffness is negative
/// there, and the report says so instead of offering it as a material law.
#[test]
fn an_unstable_fitted_law_is_reported() {
    let m = Truth {
        c10: 2.0e5,
        c20: -1.2e4,
        ..BASE
    };
    let mut case = Case::new();
    let sigma = 3.0e3;
    let (t, l) = ramp_hold(3.2, 10.0, 10.0, 40);
    let s = add_noise(&uniaxial_truth(&m, &t, &l, false), sigma, 71);
    case.csv(
        "u.csv",
        "time_s,stretch,nominal_stress_pa",
        &columns(&t, &l, &s),
    );
    let path = case.write(&uniaxial_toml(
        &["u.csv"],
        sigma,
        "[candidates]\ntry = []\n",
    ));
    let r = run(&path);
    let st = &r.declared.stability;
    assert!(!st.stable, "{st:?}");
    assert!(
        st.min_tangent_pa.unwrap() < 0.0 && st.at.unwrap() > 2.5,
        "{st:?}"
    );
    assert!(
        r.story
            .iter()
            .any(|l| l.contains("unstable within the data")),
        "{:?}",
        r.story
    );
    let md = std::fs::read_to_string(path.parent().unwrap().join("out/report.md")).unwrap();
    assert!(md.contains("UNSTABLE"), "report.md does not flag it");
}

/// Three loading rates, ramp then hold, with an undeclared relaxation.
#[test]
fn finds_undeclared_viscoelasticity() {
    let m = Truth {
        g: [0.8, 0.0],
        tau: [8.0, 1.0],
        ..BASE
    };
    let mut case = Case::new();
    let sigma = 8.0;
    let mut files = vec![];
    for (i, ramp) in [5.0, 15.0, 45.0].iter().enumerate() {
        let (t, l) = ramp_hold(0.7, *ramp, ramp + 60.0, 40);
        let s = add_noise(&uniaxial_truth(&m, &t, &l, true), sigma, 11 + i as u64);
        let f = format!("rate{i}.csv");
        case.csv(&f, "time_s,stretch,cauchy_stress_pa", &columns(&t, &l, &s));
        files.push(f);
    }
    let names: Vec<&str> = files.iter().map(|s| s.as_str()).collect();
    let r = run(&case.write(&uniaxial_toml(&names, sigma, "")));
    assert_found(&r, "viscoelastic", sigma);
    // One term recovered within 10% (g) and 15% (tau); c10 within 5%.
    assert!(
        (param(&r, "g1") / 0.8 - 1.0).abs() < 0.10,
        "g1 {}",
        param(&r, "g1")
    );
    assert!(
        (param(&r, "tau1") / 8.0 - 1.0).abs() < 0.15,
        "tau1 {}",
        param(&r, "tau1")
    );
    assert!((param(&r, "c10") / 400.0 - 1.0).abs() < 0.05);
    // Quasi-linear data: the strain-dependent weights are not demanded.
    let kept: Vec<&str> = r.selected_effects.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(kept, ["viscoelastic"]);
}

/// Relaxation whose strength depends on the strain (strain-dependent
/// Prony weights, beta = 3: at the deepest compression the tissue relaxes
/// three times as much as near rest), undeclared: compression ramps to
/// three depths at three rates, held. A quasi-linear series cannot fit
/// all three; the quasi-linear one is kept first, then its strain
/// dependence on top of it (which waits for it), its parameters recovered
/// from a wrong start, and nothing else is added.
#[test]
fn finds_undeclared_nonlinear_viscoelasticity() {
    let m = Truth {
        g: [0.8, 0.0],
        tau: [8.0, 1.0],
        beta: 3.0,
        ..BASE
    };
    let mut case = Case::new();
    let sigma = 8.0;
    let mut files = vec![];
    for (i, (l_end, ramp)) in [(0.9, 5.0), (0.75, 15.0), (0.6, 45.0)].iter().enumerate() {
        let (t, l) = ramp_hold(*l_end, *ramp, ramp + 60.0, 40);
        let s = add_noise(&uniaxial_truth(&m, &t, &l, true), sigma, 31 + i as u64);
        let f = format!("depth{i}.csv");
        case.csv(&f, "time_s,stretch,cauchy_stress_pa", &columns(&t, &l, &s));
        files.push(f);
    }
    let names: Vec<&str> = files.iter().map(|s| s.as_str()).collect();
    let r = run(&case.write(&uniaxial_toml(&names, sigma, "")));
    let kept: Vec<&str> = r.selected_effects.iter().map(|e| e.name.as_str()).collect();
    println!("kept: {kept:?}");
    // The quasi-linear series first, then its strain dependence on top of
    // it, and nothing else.
    assert_eq!(kept, ["viscoelastic", "nonlinear_viscoelastic"]);
    let first = |name: &str| r.candidates.iter().find(|c| c.name == name).unwrap();
    assert!(!first("nonlinear_viscoelastic").tried);
    assert!(
        first("nonlinear_viscoelastic")
            .note
            .contains("builds on the relaxation of viscoelastic"),
        "{}",
        first("nonlinear_viscoelastic").note
    );
    assert!(!r.residual.consistent_with_noise);
    assert!(
        r.final_fit.rmse < 1.25 * sigma,
        "final RMSE {}",
        r.final_fit.rmse
    );
    assert!(r.final_residual.consistent_with_noise);
    for (name, want, tol) in [
        ("strain_sensitivity", 3.0, 0.15),
        ("g1", 0.8, 0.15),
        ("tau1", 8.0, 0.15),
        ("c10", 400.0, 0.05),
    ] {
        let got = param(&r, name);
        assert!(
            (got / want - 1.0).abs() < tol,
            "{name} {got} (truth {want})"
        );
    }
    let after = r.held_out.final_fit.as_ref().expect("held-out final");
    assert!(after.rmse < 1.5 * sigma, "held out {}", after.rmse);
}

/// Tension to 1.8 and compression to 0.55 with an undeclared C30.
#[test]
fn finds_undeclared_yeoh_c30() {
    let m = Truth { c30: 60.0, ..BASE };
    let mut case = Case::new();
    let sigma = 15.0;
    let mut files = vec![];
    for (i, l_end) in [1.8, 0.55].iter().enumerate() {
        let (t, l) = ramp_hold(*l_end, 10.0, 10.0, 40);
        let s = add_noise(&uniaxial_truth(&m, &t, &l, false), sigma, 5 + i as u64);
        let f = format!("u{i}.csv");
        case.csv(&f, "time_s,stretch,nominal_stress_pa", &columns(&t, &l, &s));
        files.push(f);
    }
    let names: Vec<&str> = files.iter().map(|s| s.as_str()).collect();
    let r = run(&case.write(&uniaxial_toml(&names, sigma, "")));
    assert_found(&r, "yeoh_c30", sigma);
    assert!(
        (param(&r, "c30") / 60.0 - 1.0).abs() < 0.15,
        "c30 {}",
        param(&r, "c30")
    );
}

/// Tension and compression with an undeclared Mooney-Rivlin C01.
#[test]
fn finds_undeclared_mooney_c01() {
    let m = Truth {
        c01: 250.0,
        c20: 20.0,
        ..BASE
    };
    let mut case = Case::new();
    let sigma = 10.0;
    let mut files = vec![];
    for (i, l_end) in [1.6, 0.6].iter().enumerate() {
        let (t, l) = ramp_hold(*l_end, 10.0, 10.0, 40);
        let s = add_noise(&uniaxial_truth(&m, &t, &l, false), sigma, 21 + i as u64);
        let f = format!("u{i}.csv");
        case.csv(&f, "time_s,stretch,nominal_stress_pa", &columns(&t, &l, &s));
        files.push(f);
    }
    let names: Vec<&str> = files.iter().map(|s| s.as_str()).collect();
    // The truth is incompressible: hold the penalty stiff so that the
    // default 1 MPa penalty's compliance at these stresses does not count.
    let toml =
        uniaxial_toml(&names, sigma, "").replace("c20 = 50.0", "c20 = 50.0\nbulk_modulus = 1.0e9");
    let r = run(&case.write(&toml));
    assert_found(&r, "mooney_c01", sigma);
    assert!(
        (param(&r, "c01") / 250.0 - 1.0).abs() < 0.15,
        "c01 {}",
        param(&r, "c01")
    );
}

/// Compression and tension of a compressible tissue (kappa = 2 mu).
#[test]
fn finds_undeclared_compressibility() {
    let m = Truth { c20: 0.0, ..BASE };
    let kappa = 1600.0;
    let mut case = Case::new();
    let sigma = 3.0;
    let mut files = vec![];
    for (i, l_end) in [1.5, 0.6].iter().enumerate() {
        let (t, l) = ramp_hold(*l_end, 10.0, 10.0, 40);
        let s: Vec<f64> = l
            .iter()
            .map(|&l| compressible_truth(&m, kappa, l))
            .collect();
        let s = add_noise(&s, sigma, 31 + i as u64);
        let f = format!("u{i}.csv");
        case.csv(&f, "time_s,stretch,nominal_stress_pa", &columns(&t, &l, &s));
        files.push(f);
    }
    let names: Vec<&str> = files.iter().map(|s| s.as_str()).collect();
    let r = run(&case.write(&uniaxial_toml(&names, sigma, "")));
    assert_found(&r, "compressible", sigma);
    assert!(
        (param(&r, "bulk_modulus") / kappa - 1.0).abs() < 0.15,
        "kappa {}",
        param(&r, "bulk_modulus")
    );
    // An Ogden law in place of Yeoh (alpha about 1.4, softer than
    // neo-Hookean) mimics the compressible softening in uniaxial tension
    // about as well, at a lower BIC (it adds no parameter); the extension
    // that leaves a residual of noise goes first, the replacement gives
    // way, and is not kept on top of it.
    let ogden = r.candidates.iter().find(|c| c.name == "ogden").unwrap();
    assert!(ogden.demanded, "{ogden:?}");
    assert_eq!(r.selected_effects.len(), 1);
}

/// Two effects missing at once, relaxation and an undeclared C30: tension
/// to 1.8 and compression to 0.55, each ramped in 5 s and in 45 s and
/// held, from the independent closed form (g = 0.8, tau = 8 s, C30 = 60
/// Pa) with 15 Pa of noise, the declared two-term elastic Yeoh law started
/// off the truth. The forward selection keeps viscoelastic first (dBIC
/// -569 against the declared model), then yeoh_c30 on the new residual
/// (dBIC -538 against the viscoelastic model, where added to the declared
/// one it lowered the BIC by 8 only: the relaxation's misfit hid it), and
/// stops there: the third round adds nothing.
#[test]
fn finds_two_undeclared_effects_one_after_the_other() {
    let m = Truth {
        c30: 60.0,
        g: [0.8, 0.0],
        tau: [8.0, 1.0],
        ..BASE
    };
    let mut case = Case::new();
    let sigma = 15.0;
    let mut files = vec![];
    for (i, (l_end, ramp)) in [(1.8, 5.0), (0.55, 5.0), (1.8, 45.0), (0.55, 45.0)]
        .iter()
        .enumerate()
    {
        let (t, l) = ramp_hold(*l_end, *ramp, ramp + 60.0, 40);
        let s = add_noise(&uniaxial_truth(&m, &t, &l, false), sigma, 91 + i as u64);
        let f = format!("u{i}.csv");
        case.csv(&f, "time_s,stretch,nominal_stress_pa", &columns(&t, &l, &s));
        files.push(f);
    }
    let names: Vec<&str> = files.iter().map(|s| s.as_str()).collect();
    let path = case.write(&uniaxial_toml(&names, sigma, ""));
    let r = run(&path);
    let kept: Vec<&str> = r.selected_effects.iter().map(|k| k.name.as_str()).collect();
    assert_eq!(kept, ["viscoelastic", "yeoh_c30"]);
    assert_eq!(r.selected.as_deref(), Some("viscoelastic"));
    assert_eq!(r.final_fit.name, "viscoelastic + yeoh_c30");
    // Each step lowers the error from where the last one left it, and the
    // last round (the remaining two candidates added to both) keeps none.
    assert_eq!(r.selected_effects[0].rmse_before, r.declared.rmse);
    assert_eq!(
        r.selected_effects[1].rmse_before,
        r.selected_effects[0].rmse_after
    );
    assert_eq!(r.selected_effects[1].rmse_after, r.final_fit.rmse);
    for k in &r.selected_effects {
        assert!(k.rmse_after < k.rmse_before && k.delta_bic < -10.0, "{k:?}");
    }
    assert_eq!(r.rounds.len(), 3);
    assert_eq!(r.rounds[1].base, "viscoelastic");
    assert_eq!(r.rounds[2].base, "viscoelastic + yeoh_c30");
    assert_eq!(r.rounds[2].kept, None);
    assert!(r.rounds[2]
        .candidates
        .iter()
        .all(|c| c.tried && !c.demanded));
    // In the first round neither effect alone explains the residual, and
    // C30 is not even demanded: only on the viscoelastic model's residual.
    let first = |name: &str| r.candidates.iter().find(|c| c.name == name).unwrap();
    assert_eq!(first("viscoelastic").explains_residual, Some(false));
    assert!(!first("yeoh_c30").demanded);
    assert!(r.rounds[1].candidates[0].name == "yeoh_c30" && r.rounds[1].candidates[0].demanded);
    assert_found(&r, "viscoelastic", sigma);
    for (name, truth, tol) in [("g1", 0.8, 0.10), ("tau1", 8.0, 0.15), ("c30", 60.0, 0.15)] {
        assert!(
            (param(&r, name) / truth - 1.0).abs() < tol,
            "{name} {} vs {truth}",
            param(&r, name)
        );
    }
    let out = path.parent().unwrap().join("out");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(json["selected"], "viscoelastic");
    let steps = json["selected_effects"].as_array().unwrap();
    assert_eq!(steps.len(), 2);
    assert_eq!(steps[1]["name"], "yeoh_c30");
    for key in ["rmse_before", "rmse_after", "delta_bic"] {
        assert!(
            steps[1][key].as_f64().is_some(),
            "selected_effects[1].{key}"
        );
    }
    assert_eq!(json["rounds"].as_array().unwrap().len(), 3);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("### Round 2: added to viscoelastic"), "{md}");
    assert!(md.contains("### Selected effects"));
    assert!(r
        .story
        .iter()
        .any(|l| l.starts_with("Kept yeoh_c30 (step 2)")));
    assert!(r
        .story
        .iter()
        .any(|l| l.starts_with("Selected viscoelastic, then yeoh_c30:")));
}

/// Data with no missing effect: nothing is added.
#[test]
fn adds_nothing_when_nothing_is_missing() {
    let mut case = Case::new();
    let sigma = 5.0;
    let mut files = vec![];
    for (i, l_end) in [1.5, 0.65].iter().enumerate() {
        let (t, l) = ramp_hold(*l_end, 10.0, 20.0, 40);
        let s = add_noise(&uniaxial_truth(&BASE, &t, &l, false), sigma, 41 + i as u64);
        let f = format!("u{i}.csv");
        case.csv(&f, "time_s,stretch,nominal_stress_pa", &columns(&t, &l, &s));
        files.push(f);
    }
    let names: Vec<&str> = files.iter().map(|s| s.as_str()).collect();
    let r = run(&case.write(&uniaxial_toml(&names, sigma, "")));
    assert!(r.residual.consistent_with_noise);
    assert_eq!(r.selected, None);
    // One round: nothing kept, so nothing is tried on top of it.
    assert!(r.selected_effects.is_empty());
    assert_eq!(r.rounds.len(), 1);
    assert_eq!(r.rounds[0].kept, None);
    assert!((r.improvement - 1.0).abs() < 1e-12);
    assert_eq!(r.held_out.improvement, Some(1.0));
    let h = r.held_out.declared.as_ref().unwrap().rmse;
    assert!(h < 1.5 * sigma, "held-out RMSE {h} vs noise {sigma}");
    assert!((param(&r, "c10") / 400.0 - 1.0).abs() < 0.05);
}

/// Friction is reported, not faked, when it cannot be tried.
#[test]
fn friction_is_reported_as_not_tried_for_homogeneous_data() {
    let mut case = Case::new();
    let (t, l) = ramp_hold(0.7, 10.0, 10.0, 20);
    let s = uniaxial_truth(&BASE, &t, &l, false);
    case.csv(
        "u.csv",
        "time_s,stretch,nominal_stress_pa",
        &columns(&t, &l, &s),
    );
    let exp = Experiment::load(&case.write(&uniaxial_toml(
        &["u.csv"],
        1.0,
        "[candidates]\ntry = [\"friction\"]\n",
    )))
    .unwrap();
    let r = calibrate(&exp).unwrap();
    assert!(!r.candidates[0].tried && r.candidates[0].note.contains("not applicable"));
    assert_eq!(r.selected, None);
}

fn load_err(case: &Case, toml: &str) -> String {
    match Experiment::load(&case.write(toml)) {
        Ok(_) => panic!("accepted bad input"),
        Err(e) => {
            let s = e.to_string();
            println!("{s}");
            s
        }
    }
}

#[test]
fn bad_input_is_refused_with_file_line_column_and_key() {
    let mut case = Case::new();
    case.csv(
        "ok.csv",
        "time_s,stretch,nominal_stress_pa",
        &[
            vec![0.0, 1.0, 0.0],
            vec![1.0, 0.9, -50.0],
            vec![2.0, 0.8, -120.0],
        ],
    );
    std::fs::write(
        case.dir.path().join("missing.csv"),
        "time_s,nominal_stress_pa\n0,0\n1,2\n2,3\n",
    )
    .unwrap();
    std::fs::write(
        case.dir.path().join("back.csv"),
        "time_s,stretch,nominal_stress_pa\n0,1,0\n1,0.9,-50\n0.5,0.8,-120\n",
    )
    .unwrap();
    std::fs::write(
        case.dir.path().join("nan.csv"),
        "time_s,stretch,nominal_stress_pa\n0,1,0\n1,NaN,-50\n2,0.8,-120\n",
    )
    .unwrap();
    std::fs::write(
        case.dir.path().join("units.csv"),
        "time_s,stretch,force_n\n0,1,0\n1,0.9,-50\n2,0.8,-120\n",
    )
    .unwrap();
    std::fs::write(
        case.dir.path().join("kpa.csv"),
        "time_s,stretch,nominal_stress_kpa\n0,1,0\n1,0.9,-50\n2,0.8,-120\n",
    )
    .unwrap();

    let e = load_err(&case, &uniaxial_toml(&["missing.csv"], 1.0, ""));
    assert!(
        e.contains("missing.csv:1:1") && e.contains("missing column stretch"),
        "{e}"
    );
    let e = load_err(&case, &uniaxial_toml(&["back.csv"], 1.0, ""));
    assert!(
        e.contains("back.csv:4:1") && e.contains("time_s") && e.contains("increas"),
        "{e}"
    );
    let e = load_err(&case, &uniaxial_toml(&["nan.csv"], 1.0, ""));
    assert!(
        e.contains("nan.csv:3:3") && e.contains("stretch") && e.contains("not finite"),
        "{e}"
    );
    let e = load_err(&case, &uniaxial_toml(&["units.csv"], 1.0, ""));
    assert!(
        e.contains("force_n") && e.contains("does not match the kind uniaxial"),
        "{e}"
    );
    let e = load_err(&case, &uniaxial_toml(&["kpa.csv"], 1.0, ""));
    assert!(
        e.contains("nominal_stress_kpa") && e.contains("does not match"),
        "{e}"
    );
    // An unknown parameter name, with its line and column in the TOML.
    let toml = uniaxial_toml(&["ok.csv"], 1.0, "")
        .replace("fit = [\"c10\", \"c20\"]", "fit = [\"c10\", \"c2O\"]");
    let e = load_err(&case, &toml);
    let line = toml.lines().position(|l| l.contains("c2O")).unwrap() + 1;
    assert!(
        e.contains(&format!("experiment.toml:{line}:15"))
            && e.contains("model.fit")
            && e.contains("unknown parameter 'c2O'"),
        "{e}"
    );
    // An unknown key.
    let e = load_err(
        &case,
        &uniaxial_toml(&["ok.csv"], 1.0, "").replace("noise = 1", "nosie = 1"),
    );
    assert!(e.contains("nosie"), "{e}");
    // A start value out of range, and a kind mismatch of the specimen.
    let e = load_err(
        &case,
        &uniaxial_toml(&["ok.csv"], 1.0, "").replace("c10 = 300.0", "c10 = -3.0"),
    );
    assert!(
        e.contains("model.start.c10") && e.contains("outside"),
        "{e}"
    );
    let e = load_err(
        &case,
        &uniaxial_toml(&["ok.csv"], 1.0, "").replace("noise = 1", "noise = 1\nplates = \"bonded\""),
    );
    assert!(e.contains("plates") && e.contains("no meaning"), "{e}");
}

/// An empty dataset says so plainly; values no tissue can give (a stress
/// of 1e300 Pa, which overflowed the fit into "RMSE inf" and a NaN
/// improvement, reported as a success) are refused by file, line and
/// column before any fit.
#[test]
fn empty_or_absurd_data_is_refused_by_name_before_the_fit() {
    let case = Case::new();
    std::fs::write(case.dir.path().join("empty.csv"), "").unwrap();
    std::fs::write(
        case.dir.path().join("huge.csv"),
        "time_s,stretch,nominal_stress_pa\n0,1,0\n1,0.9,-1e300\n2,0.8,-1e300\n3,0.7,-1e300\n",
    )
    .unwrap();
    std::fs::write(
        case.dir.path().join("stretch.csv"),
        "time_s,stretch,nominal_stress_pa\n0,1,0\n1,1e6,-50\n2,0.8,-120\n",
    )
    .unwrap();
    let e = load_err(&case, &uniaxial_toml(&["empty.csv"], 1.0, ""));
    assert!(
        e.contains("empty.csv:1:1: the file is empty (it needs a header)") && !e.contains("column"),
        "{e}"
    );
    let e = load_err(&case, &uniaxial_toml(&["huge.csv"], 1.0, ""));
    assert!(
        e.contains("huge.csv:3:7: column nominal_stress_pa: -1e300 is beyond any measurement")
            && e.contains("[-1e9, 1e9] Pa"),
        "{e}"
    );
    let e = load_err(&case, &uniaxial_toml(&["stretch.csv"], 1.0, ""));
    assert!(
        e.contains("stretch.csv:3:3: column stretch: 1e6 is beyond"),
        "{e}"
    );
}

/// A fit the declared model cannot make (stress of the wrong sign):
/// a clear failure report, not a silent nonsense fit.
#[test]
fn impossible_fit_is_reported_plainly() {
    let mut case = Case::new();
    let (t, l) = ramp_hold(0.7, 10.0, 10.0, 20);
    let s: Vec<f64> = uniaxial_truth(&BASE, &t, &l, false)
        .iter()
        .map(|v| -v)
        .collect();
    case.csv(
        "u.csv",
        "time_s,stretch,nominal_stress_pa",
        &columns(&t, &l, &s),
    );
    let exp = Experiment::load(&case.write(&uniaxial_toml(&["u.csv"], 1.0, ""))).unwrap();
    match calibrate(&exp) {
        Err(e) => println!("refused: {e}"),
        Ok(r) => {
            for l in &r.story {
                println!("{l}");
            }
            assert!(!r.declared.at_bounds.is_empty());
            assert!(r.story.iter().any(|l| l.contains("ended on a bound")));
            assert!(!r.final_residual.consistent_with_noise);
            assert!(r
                .story
                .iter()
                .any(|l| l.contains("No candidate explains") || l.contains("does not explain")));
        }
    }
}

/// The real data: porcine muscle compressed at three rates and held.
#[test]
fn real_muscle_compression_data() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let data = root.join("../shared/data/muscle-compression");
    if !data.exists() {
        common::skip_without_data("real_muscle_compression_data", &data);
        return;
    }
    let exp = Experiment::load(&root.join("experiments/muscle_compression.toml")).unwrap();
    let r = calibrate(&exp).unwrap();
    for l in &r.story {
        println!("{l}");
    }
    assert!(!r.residual.consistent_with_noise);
    assert_eq!(r.selected.as_deref(), Some("viscoelastic"));
    assert!(r.improvement > 2.0, "improvement {}", r.improvement);
    let held = r.held_out.improvement.expect("held-out check");
    assert!(held > 2.0, "held-out improvement {held}");
}

fn compression_dataset(size: [f64; 3], mesh: [usize; 3], strain: f64, n: usize) -> Dataset {
    let (t, l) = ramp_hold(1.0 - strain, 10.0, 10.0, n);
    let disp: Vec<f64> = l.iter().map(|l| (1.0 - l) * size[2]).collect();
    Dataset {
        name: "block".into(),
        kind: Kind::Compression,
        file: PathBuf::new(),
        measured: Measured::ForceN,
        time_s: t.clone(),
        drive: disp,
        data: vec![0.0; t.len()],
        noise: None,
        specimen: Specimen::Block {
            size_m: size,
            plates: Plates::Frictionless,
        },
        mesh,
        fibre: None,
    }
}

/// Contact plates at a vanishing friction coefficient against the
/// prescribed frictionless plates: they differ only by the penalty's
/// penetration (force / k_c at the plate nodes), under 2.5% at 20% strain on
/// this mesh with kappa = 250 mu (the penetration grows as kappa falls,
/// since k_c scales with m / dt^2).
#[test]
fn contact_plates_without_friction_agree_with_prescribed_plates() {
    let tissue = TissueParams {
        yeoh: glossa::terms::yeoh::YeohParams {
            c10_pa: 400.0,
            c20_pa: 150.0,
            ..Default::default()
        },
        volumetric: glossa::terms::volumetric::VolumetricParams {
            bulk_modulus_pa: 2e5,
        },
        ..Default::default()
    };
    let ds = compression_dataset([0.02, 0.02, 0.01], [3, 3, 2], 0.2, 8);
    let plates = forward::predict(
        &forward::Physical {
            tissue,
            friction: 0.0,
            incompressible: false,
        },
        &ds,
    )
    .unwrap();
    let contact = forward::solver_with_friction(
        &forward::Physical {
            tissue,
            friction: 1e-9,
            incompressible: false,
        },
        &ds,
    )
    .unwrap();
    for k in 1..plates.len() {
        let err = (contact[k] / plates[k] - 1.0).abs();
        println!(
            "{:.4e} N vs {:.4e} N ({:.2}%)",
            contact[k],
            plates[k],
            100.0 * err
        );
        assert!(err < 0.025);
    }
}

/// Undeclared plate friction: a flat block (20 x 20 x 10 mm) compressed by
/// 20% between plates with Coulomb friction mu_f = 0.3, made by the solver
/// on a finer mesh (6 x 6 x 4 elements in the octant) than the fit's
/// (3 x 3 x 2), with a uniaxial tension test of the same tissue (the
/// independent closed form) that pins C10 and C20; the experiment declares
/// frictionless plates. Slow (each compression evaluation is a solver run
/// of about a second on two cores): about two minutes, the slowest test.
#[test]
fn finds_undeclared_plate_friction() {
    let tissue = TissueParams {
        yeoh: glossa::terms::yeoh::YeohParams {
            c10_pa: BASE.c10,
            c20_pa: BASE.c20,
            ..Default::default()
        },
        volumetric: glossa::terms::volumetric::VolumetricParams {
            bulk_modulus_pa: 2e5,
        },
        ..Default::default()
    };
    let mu = 0.3;
    let sigma_f = 2e-3;
    let sigma_s = 5.0;
    let fine = compression_dataset([0.02, 0.02, 0.01], [6, 6, 4], 0.2, 16);
    let f = forward::predict(
        &forward::Physical {
            tissue,
            friction: mu,
            incompressible: false,
        },
        &fine,
    )
    .unwrap();
    let f = add_noise(&f, sigma_f, 51);
    let mut case = Case::new();
    case.csv(
        "c.csv",
        "time_s,displacement_m,force_n",
        &columns(&fine.time_s, &fine.drive, &f),
    );
    let (t, l) = ramp_hold(1.3, 10.0, 10.0, 30);
    let s = add_noise(&uniaxial_truth(&BASE, &t, &l, false), sigma_s, 52);
    case.csv(
        "u.csv",
        "time_s,stretch,nominal_stress_pa",
        &columns(&t, &l, &s),
    );
    let toml = format!(
        "[[dataset]]\nkind = \"compression\"\nfile = \"c.csv\"\nnoise = {sigma_f}\nspecimen_m = [0.02, 0.02, 0.01]\nplates = \"frictionless\"\nmesh = [3, 3, 2]\n\n\
         [[dataset]]\nkind = \"uniaxial\"\nfile = \"u.csv\"\nnoise = {sigma_s}\n\n{}\
         [candidates]\ntry = [\"yeoh_c30\", \"mooney_c01\", \"friction\"]\n",
        DECLARED.replace("c20 = 50.0", "c20 = 50.0\nbulk_modulus = 2.0e5")
    );
    let r = run(&case.write(&toml));
    assert!(!r.residual.consistent_with_noise);
    assert_eq!(r.selected.as_deref(), Some("friction"));
    // mu_f within 15%; each dataset's RMSE within 1.5 times its noise.
    assert!(
        (param(&r, "friction") / mu - 1.0).abs() < 0.15,
        "mu_f {}",
        param(&r, "friction")
    );
    assert!(
        r.final_fit.datasets[0].rmse < 1.5 * sigma_f,
        "{}",
        r.final_fit.datasets[0].rmse
    );
    assert!(
        r.final_fit.datasets[1].rmse < 1.5 * sigma_s,
        "{}",
        r.final_fit.datasets[1].rmse
    );
}

/// Indentation, the chapter's experiment (Gerard et al. 2005): a flat
/// punch of 3 mm radius pressed 2 mm into a 20 x 20 x 10 mm block bonded
/// to its base, made by the solver on a finer mesh (12 x 12 x 6 elements
/// in the quarter block) than the fit's default (6 x 6 x 3), with 1% noise.
/// The declared Yeoh model must recover C10 within 12% (the two meshes'
/// punch forces differ by 9% at the same C10: the punch edge is a stress
/// singularity that a quarter mesh of 6 x 6 x 3 resolves coarsely) and add
/// no candidate: the data hold no missing effect.
#[test]
fn indentation_fits_yeoh_from_finer_mesh_data() {
    let tissue = TissueParams {
        yeoh: glossa::terms::yeoh::YeohParams {
            c10_pa: BASE.c10,
            c20_pa: BASE.c20,
            ..Default::default()
        },
        volumetric: glossa::terms::volumetric::VolumetricParams {
            bulk_modulus_pa: 2e5,
        },
        ..Default::default()
    };
    let (t, l) = ramp_hold(0.8, 10.0, 10.0, 10);
    let depth: Vec<f64> = l.iter().map(|l| (1.0 - l) * 0.01).collect();
    let fine = Dataset {
        name: "punch".into(),
        kind: Kind::Indentation,
        file: PathBuf::new(),
        measured: Measured::ForceN,
        time_s: t.clone(),
        drive: depth.clone(),
        data: vec![0.0; t.len()],
        noise: None,
        specimen: Specimen::Indented {
            size_m: [0.02, 0.02, 0.01],
            radius_m: 0.003,
        },
        mesh: [12, 12, 6],
        fibre: None,
    };
    let f = forward::predict(
        &forward::Physical {
            tissue,
            friction: 0.0,
            incompressible: false,
        },
        &fine,
    )
    .unwrap();
    let peak = f.iter().fold(0.0f64, |a, b| a.max(*b));
    assert!(peak > 0.0);
    let sigma = 0.01 * peak;
    let f = add_noise(&f, sigma, 61);
    let mut case = Case::new();
    case.csv(
        "punch.csv",
        "time_s,depth_m,force_n",
        &columns(&t, &depth, &f),
    );
    let toml = format!(
        "[[dataset]]\nkind = \"indentation\"\nfile = \"punch.csv\"\nnoise = {sigma}\nblock_m = [0.02, 0.02, 0.01]\nindenter_radius_m = 0.003\n\n{}\
         [candidates]\ntry = [\"yeoh_c30\"]\n",
        DECLARED.replace("c20 = 50.0", "c20 = 50.0\nbulk_modulus = 2.0e5")
    );
    let r = run(&case.write(&toml));
    assert!(
        (param(&r, "c10") / BASE.c10 - 1.0).abs() < 0.12,
        "c10 {}",
        param(&r, "c10")
    );
    assert_eq!(r.selected, None);
    assert!(r.held_out.declared.is_some(), "{}", r.held_out.note);
}

/// Two ramps of `truth` written as u_fit.csv (tension to `fit_end`) and
/// v.csv (to `val_end`), with noise `sigma`.
fn fit_and_validation_case(truth: &Truth, fit_end: f64, val_end: f64, sigma: f64) -> Case {
    let mut case = Case::new();
    for (i, (f, l_end)) in [("u_fit.csv", fit_end), ("v.csv", val_end)]
        .iter()
        .enumerate()
    {
        let (t, l) = ramp_hold(*l_end, 10.0, 10.0, 40);
        let s = add_noise(&uniaxial_truth(truth, &t, &l, false), sigma, 81 + i as u64);
        case.csv(f, "time_s,stretch,nominal_stress_pa", &columns(&t, &l, &s));
    }
    case
}

const VALIDATION: &str = "[[validation]]\nname = \"v\"\nkind = \"uniaxial\"\nfile = \"v.csv\"\n\n";

/// A `[[validation]]` dataset is predicted with the fitted parameters and
/// never fitted: the fit is the same as without it, and a model that is
/// right predicts it to within the noise.
#[test]
fn validation_datasets_are_predicted_and_never_fitted() {
    let sigma = 5.0;
    let case = fit_and_validation_case(&BASE, 1.5, 0.65, sigma);
    let without = uniaxial_toml(&["u_fit.csv"], sigma, "[candidates]\ntry = []\n");
    let exp = Experiment::load(&case.write(&without)).unwrap();
    let alone = calibrate(&exp).unwrap();
    assert!(alone.validation.is_empty());
    let path = case.write(&(VALIDATION.to_string() + &without));
    let r = run(&path);
    assert_eq!(r.datasets, vec!["u_fit".to_string()]);
    for p in ["c10", "c20"] {
        assert_eq!(
            param(&r, p),
            param(&alone, p),
            "{p} moved with the validation data"
        );
    }
    assert_eq!(r.validation.len(), 1);
    let v = &r.validation[0];
    let f = v.final_fit.as_ref().expect("final prediction");
    assert!(
        f.rmse < 1.5 * sigma,
        "validation RMSE {} vs noise {sigma}",
        f.rmse
    );
    let out = path.parent().unwrap().join("out");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let jv = &json["validation"][0];
    assert_eq!(jv["name"], "v");
    for model in ["declared", "final"] {
        for key in ["rmse", "nrmse"] {
            assert!(
                jv[model][key].as_f64().is_some(),
                "validation.{model}.{key}"
            );
        }
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## Prediction of the validation datasets"));
    for p in report::VALIDATION_PLOTS {
        assert!(out.join(p).exists(), "{p} missing");
        assert!(md.contains(&format!("![{p}]({p})")), "{p} not shown");
    }
    assert!(!r.story.iter().any(|l| l.contains("does not predict")));
}

/// A model fitted where it cannot tell what it lacks (small tension, an
/// undeclared C30) fits to the noise and fails to predict larger stretch:
/// the report shows it as a model that fits and does not predict.
#[test]
fn a_model_that_fits_and_does_not_predict_shows_as_one() {
    let m = Truth { c30: 60.0, ..BASE };
    let sigma = 5.0;
    let case = fit_and_validation_case(&m, 1.3, 2.2, sigma);
    let toml =
        VALIDATION.to_string() + &uniaxial_toml(&["u_fit.csv"], sigma, "[candidates]\ntry = []\n");
    let r = run(&case.write(&toml));
    assert!(r.residual.consistent_with_noise, "the fit itself is fine");
    let f = r.validation[0].final_fit.as_ref().unwrap();
    assert!(
        f.nrmse > 10.0 * r.final_fit.nrmse,
        "{} vs {}",
        f.nrmse,
        r.final_fit.nrmse
    );
    assert!(
        r.story
            .iter()
            .any(|l| l.contains("it fits, it does not predict")),
        "{:?}",
        r.story
    );
}

#[test]
fn bad_validation_input_is_refused_with_file_line_column_and_key() {
    let case = fit_and_validation_case(&BASE, 1.5, 0.65, 5.0);
    let base = uniaxial_toml(&["u_fit.csv"], 5.0, "");
    // An unknown key in [[validation]].
    let toml = VALIDATION.replace("file = ", "nosie = 1.0\nfile = ") + &base;
    let e = load_err(&case, &toml);
    assert!(e.contains("nosie") && e.contains("experiment.toml:"), "{e}");
    // A missing file.
    let toml = VALIDATION.replace("v.csv", "absent.csv") + &base;
    let e = load_err(&case, &toml);
    let line = toml.lines().position(|l| l.contains("absent.csv")).unwrap() + 1;
    assert!(
        e.contains(&format!("experiment.toml:{line}:"))
            && e.contains("validation.file")
            && e.contains("absent.csv"),
        "{e}"
    );
    // A validation dataset named like a fitted one, explicitly or by its
    // file's stem.
    let toml = VALIDATION.replace("name = \"v\"", "name = \"u_fit\"") + &base;
    let e = load_err(&case, &toml);
    assert!(
        e.contains("experiment.toml:2:")
            && e.contains("validation.name")
            && e.contains("'u_fit' is the name of a fitted"),
        "{e}"
    );
    let toml = VALIDATION
        .replace("name = \"v\"\n", "")
        .replace("v.csv", "u_fit.csv")
        + &base;
    let e = load_err(&case, &toml);
    assert!(
        e.contains("validation.name") && e.contains("'u_fit'"),
        "{e}"
    );
    // Two validation datasets of one name.
    let toml = VALIDATION.to_string() + VALIDATION + &base;
    let e = load_err(&case, &toml);
    assert!(e.contains("validation.name") && e.contains("two"), "{e}");
}

/// A negative C20 is accepted where the law stays stable at every strain
/// (the three-term fits of rubber, C20^2 < 3 C10 C30) and refused by the
/// solver's checks where it does not; the calibration's check at bounded
/// strain accepts it, leaving the stability to the data's range.
#[test]
fn negative_yeoh_terms_are_accepted_only_where_the_law_is_stable() {
    let mut p = TissueParams::default();
    p.yeoh.c10_pa = 500.0;
    p.yeoh.c20_pa = -10.0;
    p.yeoh.c30_pa = 0.3;
    assert!(p.validate().is_ok(), "{:?}", p.validate());
    p.yeoh.c30_pa = 0.0;
    // dW/dI1bar = 500 - 20 x vanishes at x = 25.
    let e = p.validate().unwrap_err().to_string();
    assert!(e.contains("unstable") && e.contains("25.0000"), "{e}");
    assert!(p.validate_at_bounded_strain().is_ok());
    let config = glossa::model::ModelConfig {
        tissue: p,
        ..Default::default()
    };
    assert!(config
        .validate()
        .unwrap_err()
        .to_string()
        .contains("unstable"));
    p.yeoh.c20_pa = 10.0;
    p.yeoh.c30_pa = -0.3;
    assert!(p.validate().unwrap_err().to_string().contains("unstable"));
    // C20^2 = 1e4 > 3 C10 C30 = 450: negative around x = -C20 / (3 C30).
    p.yeoh.c20_pa = -100.0;
    p.yeoh.c30_pa = 0.3;
    assert!(p.validate().unwrap_err().to_string().contains("unstable"));
}

/// The real data across directions: fitted along the fibres only, the
/// isotropic model (viscoelastic, selected) fits those to a few percent
/// and predicts the tests across the fibres several times worse, and the
/// report says so; and the other way round.
#[test]
fn real_muscle_data_fitted_in_one_direction_do_not_predict_the_other() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let data = root.join("../shared/data/muscle-compression");
    if !data.exists() {
        common::skip_without_data("real_muscle_data_fitted_in_one_direction", &data);
        return;
    }
    for (file, fitted, predicted) in [
        ("muscle_fibre_predicts_cross.toml", "rate_F_", "rate_XF_"),
        ("muscle_cross_predicts_fibre.toml", "rate_XF_", "rate_F_"),
    ] {
        let exp = Experiment::load(&root.join("experiments").join(file)).unwrap();
        let r = calibrate(&exp).unwrap();
        for l in &r.story {
            println!("{l}");
        }
        assert!(r.datasets.iter().all(|d| d.starts_with(fitted)));
        assert_eq!(r.selected.as_deref(), Some("viscoelastic"));
        assert_eq!(r.validation.len(), 3);
        for v in &r.validation {
            assert!(v.name.starts_with(predicted), "{}", v.name);
            let p = v.final_fit.as_ref().expect("prediction");
            assert!(
                p.nrmse > 2.0 * r.final_fit.nrmse,
                "{}: predicted NRMSE {} vs fitted {}",
                v.name,
                p.nrmse,
                r.final_fit.nrmse
            );
        }
        assert!(r.story.iter().any(|l| l.contains("it does not predict")));
    }
}

// ---- The tissue's fibre reinforcement (`anisotropic`) ----

/// The reinforcement's nominal stress of the independent closed forms:
/// k_f (exp(b (l - 1)) - 1) for l > 1 (the data stay below the curve's
/// linear part at 1.4), 0 otherwise.
fn reinforcement(kf: f64, b: f64, l: f64) -> f64 {
    assert!(l < 1.4, "the closed form has no linear part (stretch {l})");
    if l > 1.0 {
        kf * ((b * (l - 1.0)).exp() - 1.0)
    } else {
        0.0
    }
}

/// Incompressible 2nd Piola-Kirchhoff isochoric stresses of all three axes
/// at the principal stretches `s` (as [`s_iso`]).
fn s_iso3(m: &Truth, s: [f64; 3]) -> [f64; 3] {
    let c = s.map(|x| x * x);
    let i1 = c[0] + c[1] + c[2];
    let i2 = c[0] * c[1] + c[1] * c[2] + c[0] * c[2];
    let a = 2.0 * w1(m, i1 - 3.0);
    let b = 2.0 * m.c01;
    c.map(|ci| a * (1.0 - i1 / (3.0 * ci)) + b * (i1 - ci - 2.0 * i2 / (3.0 * ci)))
}

/// Uniaxial stress of the incompressible, viscoelastic (Prony terms of
/// `m` on the isochoric stress) tissue reinforced along x (`across` false)
/// or y (true) by k_f, b: principal stretches (l, y, 1/(l y)), y found at
/// every point of a grid of 400 per data interval by bisection so that both
/// lateral Cauchy stresses vanish,
/// c2 (S2 + Q2 + s(y) / y) = c3 (S3 + Q3) = p,
/// the hereditary parts Q by midpoint quadrature (as [`stretch_truth`]);
/// sigma11 = c1 (S1 + Q1 + [along] s(l) / l) - p, P11 = sigma11 / l.
#[allow(clippy::too_many_arguments)]
fn reinforced_truth(
    m: &Truth,
    kf: f64,
    b: f64,
    across: bool,
    t: &[f64],
    l: &[f64],
    cauchy: bool,
) -> Vec<f64> {
    assert_eq!(
        m.beta, 0.0,
        "the reinforced truth has strain-independent weights"
    );
    let fine = 400;
    let mut q = [[0.0f64; 3]; 2];
    let (mut s_prev, mut t_prev) = (s_iso3(m, [1.0; 3]), t[0]);
    assert_eq!(l[0], 1.0, "the samples start at rest");
    let mut out = vec![0.0];
    // The state at (l, y) with the hereditary parts advanced by h from q.
    let state = |lam: f64, y: f64, h: f64, q: &[[f64; 3]; 2], s_prev: &[f64; 3]| {
        let s = [lam, y, 1.0 / (lam * y)];
        let si = s_iso3(m, s);
        let mut qn = *q;
        for i in 0..2 {
            let d = (-h / m.tau[i]).exp();
            let mid = (-0.5 * h / m.tau[i]).exp();
            for k in 0..3 {
                qn[i][k] = d * q[i][k] + m.g[i] * mid * (si[k] - s_prev[k]);
            }
        }
        let total = |k: usize| si[k] + qn[0][k] + qn[1][k];
        let c = s.map(|x| x * x);
        let fibre = |k: usize| {
            if (k == 1) == across && k < 2 {
                reinforcement(kf, b, s[k]) / s[k]
            } else {
                0.0
            }
        };
        let sigma = [0, 1, 2].map(|k| c[k] * (total(k) + fibre(k)));
        (sigma, si, qn)
    };
    for k in 1..t.len() {
        for j in 1..=fine {
            let tj = t[k - 1] + (t[k] - t[k - 1]) * j as f64 / fine as f64;
            let lj = l[k - 1] + (l[k] - l[k - 1]) * j as f64 / fine as f64;
            let h = tj - t_prev;
            let y = if across {
                // Below the curve's linear part (the data's lateral
                // stretches stay within 0.8 .. 1.25).
                let (mut lo, mut hi) = (0.5, 1.39);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    let (sigma, _, _) = state(lj, mid, h, &q, &s_prev);
                    if sigma[1] - sigma[2] > 0.0 {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                assert!(
                    lo > 0.51 && hi < 1.38,
                    "lateral stretch {lo} out of the bracket"
                );
                0.5 * (lo + hi)
            } else {
                1.0 / lj.sqrt()
            };
            let (sigma, si, qn) = state(lj, y, h, &q, &s_prev);
            q = qn;
            s_prev = si;
            t_prev = tj;
            if j == fine {
                let s11 = sigma[0] - sigma[2];
                out.push(if cauchy { s11 } else { s11 / lj });
            }
        }
    }
    out
}

/// Along- and across-fibre uniaxial data of the reinforced truth: each
/// direction compressed to 0.7 and stretched to 1.3 (`ramps`: the ramp
/// times, each held 60 s), with `sigma` Pa of noise; the experiment's
/// `[[dataset]]` entries declare each one's fibre.
fn reinforced_case(m: &Truth, kf: f64, b: f64, ramps: &[f64], sigma: f64) -> (Case, String) {
    let mut case = Case::new();
    let mut toml = String::new();
    let mut seed = 301;
    for across in [false, true] {
        for l_end in [0.7, 1.3] {
            for ramp in ramps {
                let (t, l) = ramp_hold(l_end, *ramp, ramp + 60.0, 40);
                let s = add_noise(
                    &reinforced_truth(m, kf, b, across, &t, &l, true),
                    sigma,
                    seed,
                );
                seed += 1;
                let dir = if across { "across" } else { "along" };
                let f = format!("{dir}_{l_end}_{ramp}.csv");
                case.csv(&f, "time_s,stretch,cauchy_stress_pa", &columns(&t, &l, &s));
                toml += &format!(
                    "[[dataset]]\nkind = \"uniaxial\"\nfile = \"{f}\"\nnoise = {sigma}\nfibre = \"{dir}\"\n\n"
                );
            }
        }
    }
    (case, toml)
}

/// The library's homogeneous forward model of the reinforced tissue
/// (uniaxial, exactly incompressible; along the fibre, and across it where
/// the lateral stretches differ) against the independent closed form, with
/// and without relaxation: within 1e-4 of the largest stress.
#[test]
fn reinforced_closed_form_matches_the_independent_solution() {
    let (kf, b) = (300.0, 5.0);
    for m in [
        BASE,
        Truth {
            g: [0.8, 0.0],
            tau: [8.0, 1.0],
            ..BASE
        },
    ] {
        let mut tissue = TissueParams::default();
        tissue.yeoh.c10_pa = m.c10;
        tissue.yeoh.c20_pa = m.c20;
        tissue.prony.g[0] = m.g[0];
        tissue.prony.tau_s[0] = m.tau[0];
        tissue.anisotropy.fibre_stiffness_pa = kf;
        tissue.anisotropy.fibre_exponent = b;
        for (across, a0) in [(false, glam::DVec3::X), (true, glam::DVec3::Y)] {
            for l_end in [0.7, 1.3] {
                let (t, l) = ramp_hold(l_end, 10.0, 40.0, 30);
                let truth = reinforced_truth(&m, kf, b, across, &t, &l, true);
                let ours = forward::stretch_test_incompressible_along(
                    forward::StretchTest::Uniaxial,
                    &tissue,
                    Some(a0),
                    &t,
                    &l,
                    Measured::CauchyStressPa,
                );
                let iso = forward::stretch_test_incompressible(
                    forward::StretchTest::Uniaxial,
                    &tissue,
                    &t,
                    &l,
                    Measured::CauchyStressPa,
                );
                let scale = truth.iter().fold(0.0f64, |s, x| s.max(x.abs()));
                let err = ours
                    .iter()
                    .zip(&truth)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                let effect = iso
                    .iter()
                    .zip(&ours)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                println!(
                    "across {across}, to {l_end}, g {}: {err:.3e} of {scale:.3e} (the reinforcement: {effect:.3e})",
                    m.g[0]
                );
                assert!(err < 1e-4 * scale, "{err} of {scale}");
                // Compressed along the fibre or stretched across it the
                // reinforcement is slack (the lateral stretch is below 1);
                // otherwise it carries a good share of the stress.
                if across == (l_end < 1.0) {
                    assert!(effect > 0.1 * scale, "{effect} of {scale}");
                } else {
                    assert!(effect < 1e-9 * scale, "{effect} of {scale}");
                }
            }
        }
    }
}

/// The compressible forward model (a declared bulk modulus) with the fibre
/// across the stretch solves both lateral stretches: at a bulk modulus of
/// 1e4 mu it agrees with the exactly incompressible form within 0.1%.
#[test]
fn reinforced_compressible_form_approaches_the_incompressible_one() {
    let mut tissue = TissueParams::default();
    tissue.yeoh.c10_pa = 400.0;
    tissue.yeoh.c20_pa = 150.0;
    tissue.volumetric.bulk_modulus_pa = 1e4 * 800.0;
    tissue.anisotropy.fibre_stiffness_pa = 300.0;
    let (t, l) = ramp_hold(0.7, 10.0, 20.0, 20);
    let test = forward::StretchTest::Uniaxial;
    let a0 = Some(glam::DVec3::Y);
    let exact = forward::stretch_test_incompressible_along(
        test,
        &tissue,
        a0,
        &t,
        &l,
        Measured::CauchyStressPa,
    );
    let penalty = forward::stretch_test_along(test, &tissue, a0, &t, &l, Measured::CauchyStressPa);
    let scale = exact.iter().fold(0.0f64, |s, x| s.max(x.abs()));
    for (a, b) in penalty.iter().zip(&exact) {
        assert!((a - b).abs() < 1e-3 * scale, "{a} vs {b}");
    }
}

/// Along- and across-fibre compression and tension of a reinforced tissue
/// (k_f = 150 Pa at the muscle's exponent 6.6), with 5 Pa of noise, fitted
/// by the isotropic two-term Yeoh law from a wrong start: the residual is
/// structured, `anisotropic` is kept, the final error is the noise and
/// k_f is recovered within 10%.
#[test]
fn finds_undeclared_anisotropy() {
    let sigma = 5.0;
    let (case, datasets) = reinforced_case(&BASE, 150.0, 6.6, &[10.0], sigma);
    let path = case.write(&(datasets + DECLARED));
    let r = run(&path);
    assert_found(&r, "anisotropic", sigma);
    let kf = param(&r, "fibre_stiffness");
    assert!((kf / 150.0 - 1.0).abs() < 0.10, "fibre_stiffness {kf}");
    assert!((param(&r, "c10") / 400.0 - 1.0).abs() < 0.05);
}

/// The same experiment on isotropic tissue (k_f = 0): the fibres are
/// declared but the data lack nothing, and no effect is kept.
#[test]
fn declared_fibres_on_isotropic_data_add_nothing() {
    let sigma = 5.0;
    let (case, datasets) = reinforced_case(&BASE, 0.0, 6.6, &[10.0], sigma);
    let r = run(&case.write(&(datasets + DECLARED)));
    assert!(r.residual.consistent_with_noise);
    assert_eq!(r.selected, None, "{:?}", r.selected_effects);
    let c = r
        .candidates
        .iter()
        .find(|c| c.name == "anisotropic")
        .unwrap();
    assert!(c.tried && !c.demanded, "{c:?}");
}

/// Two effects at once, anisotropy and relaxation, both found whichever
/// dominates: a strong reinforcement with a weak relaxation keeps
/// `anisotropic` first, a weak one with a strong relaxation keeps
/// `viscoelastic` first; both end at the noise with both effects kept.
#[test]
fn finds_anisotropy_and_relaxation_in_either_order() {
    let sigma = 5.0;
    for (kf, g, first, second) in [
        (300.0, 0.15, "anisotropic", "viscoelastic"),
        (80.0, 1.5, "viscoelastic", "anisotropic"),
    ] {
        let m = Truth {
            g: [g, 0.0],
            tau: [8.0, 1.0],
            ..BASE
        };
        let (case, datasets) = reinforced_case(&m, kf, 6.6, &[4.0, 30.0], sigma);
        let extra = "[candidates]\ntry = [\"viscoelastic\", \"anisotropic\", \"yeoh_c30\"]\n";
        let r = run(&case.write(&(datasets + DECLARED + extra)));
        let kept: Vec<&str> = r.selected_effects.iter().map(|k| k.name.as_str()).collect();
        assert_eq!(kept, [first, second], "k_f {kf}, g {g}");
        assert!(
            r.final_fit.rmse < 1.25 * sigma,
            "final RMSE {} (noise {sigma})",
            r.final_fit.rmse
        );
        assert!(r.final_residual.consistent_with_noise);
        assert!((param(&r, "fibre_stiffness") / kf - 1.0).abs() < 0.15);
        assert!((param(&r, "g1") / g - 1.0).abs() < 0.15);
    }
}

/// Bad `fibre` keys are refused with the file, the line and the key; an
/// anisotropic candidate needs every dataset's direction, and a declared
/// reinforcement with a dataset that has none is a clear error.
#[test]
fn bad_fibre_keys_are_refused() {
    let mut case = Case::new();
    let (t, l) = ramp_hold(0.7, 10.0, 20.0, 10);
    case.csv(
        "a.csv",
        "time_s,stretch,cauchy_stress_pa",
        &columns(&t, &l, &vec![0.0; 10]),
    );
    for (value, want) in [
        ("\"sideways\"", "expected \"along\", \"across\" or a vector"),
        (
            "[1.0, 1.0, 0.0]",
            "is not along an axis of the uniaxial test",
        ),
        ("[0.0, 0.0, 0.0]", "non-zero length"),
        ("[1.0, 0.0]", "three numbers"),
        ("3", "found integer"),
    ] {
        let toml = format!(
            "[[dataset]]\nkind = \"uniaxial\"\nfile = \"a.csv\"\nfibre = {value}\n{DECLARED}"
        );
        let path = case.write(&toml);
        let e = Experiment::load(&path).unwrap_err().to_string();
        assert!(e.contains(want), "{value}: {e}");
        assert!(
            e.contains("dataset.fibre") && e.contains("experiment.toml:4:"),
            "{value}: {e}"
        );
        assert!(e.contains("experiment.toml"), "{e}");
    }
    // A reinforced declared model with no direction.
    let toml = "[[dataset]]\nkind = \"uniaxial\"\nfile = \"a.csv\"\n[model]\nmaterial = \"yeoh\"\nfit = [\"c10\"]\n[model.start]\nc10 = 300.0\nfibre_stiffness = 100.0\n";
    let exp = Experiment::load(&case.write(toml)).unwrap();
    let e = calibrate(&exp).unwrap_err().to_string();
    assert!(e.contains("declares no fibre direction"), "{e}");
    // The candidate on data without directions is not tried, and says why.
    let toml = format!("[[dataset]]\nkind = \"uniaxial\"\nfile = \"a.csv\"\nnoise = 1.0\n{DECLARED}[candidates]\ntry = [\"anisotropic\"]\n");
    let exp = Experiment::load(&case.write(&toml)).unwrap();
    let r = calibrate(&exp).unwrap();
    let c = &r.candidates[0];
    assert!(
        !c.tried && c.note.contains("no dataset declares its fibre direction"),
        "{c:?}"
    );
}

/// The solver's reinforcement (the element pass's `TISSUE_FIBRE` entries,
/// along the dataset's direction) against the homogeneous closed form: a
/// block compressed between frictionless plates to 0.75 and held, the
/// fibres along the load (slack) and across it (stretched by the lateral
/// expansion): force / A0 within 0.5% of the closed form's nominal stress,
/// which the reinforcement moves by more than 10% across the fibres.
#[test]
fn the_solver_reinforcement_agrees_with_the_closed_form() {
    let mut tissue = TissueParams::default();
    tissue.yeoh.c10_pa = 400.0;
    tissue.yeoh.c20_pa = 150.0;
    tissue.anisotropy.fibre_stiffness_pa = 400.0;
    let h = 0.01;
    let (t, l) = ramp_hold(0.75, 5.0, 8.0, 9);
    let disp: Vec<f64> = l.iter().map(|l| (1.0 - l) * h).collect();
    let p = forward::Physical {
        tissue,
        friction: 0.0,
        incompressible: false,
    };
    for (fibre, homogeneous) in [
        ([0.0, 0.0, 1.0], glam::DVec3::X),
        ([1.0, 0.0, 0.0], glam::DVec3::Y),
    ] {
        let ds = Dataset {
            name: "block".into(),
            kind: Kind::Compression,
            file: PathBuf::new(),
            measured: Measured::ForceN,
            time_s: t.clone(),
            drive: disp.clone(),
            data: vec![0.0; t.len()],
            noise: None,
            specimen: Specimen::Block {
                size_m: [h, h, h],
                plates: Plates::Frictionless,
            },
            mesh: [2, 2, 2],
            fibre: Some(fibre),
        };
        let force = forward::predict(&p, &ds).unwrap();
        let test = forward::StretchTest::Uniaxial;
        let closed = forward::stretch_test_along(
            test,
            &tissue,
            Some(homogeneous),
            &t,
            &l,
            Measured::NominalStressPa,
        );
        let isotropic = forward::stretch_test(test, &tissue, &t, &l, Measured::NominalStressPa);
        let mut worst: f64 = 0.0;
        for k in 1..t.len() {
            let solver = -force[k] / (h * h);
            worst = worst.max((solver - closed[k]).abs() / closed[k].abs());
        }
        let n = t.len() - 1;
        let effect = (closed[n] - isotropic[n]).abs() / closed[n].abs();
        println!(
            "fibre {fibre:?}: worst {:.3}%, the reinforcement {:.1}%",
            100.0 * worst,
            100.0 * effect
        );
        assert!(
            worst < 0.005,
            "fibre {fibre:?}: worst disagreement {:.3}%",
            100.0 * worst
        );
        if fibre[0] == 1.0 {
            assert!(effect > 0.1, "{effect}");
        } else {
            assert!(effect < 1e-6, "{effect}");
        }
    }
}

/// The real data along and across the fibres fitted together
/// (experiments/muscle_joint.toml, each dataset declaring its fibres): the
/// forward selection keeps the relaxation and the reinforcement, the
/// reinforcement lowering the error the relaxation left by more than
/// 40% (measured: 180 to 78 Pa), the whole selection more than 4 times
/// (measured 5.6).
#[test]
fn real_muscle_data_along_and_across_demand_the_reinforcement() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let data = root.join("../shared/data/muscle-compression");
    if !data.exists() {
        common::skip_without_data("real_muscle_data_along_and_across", &data);
        return;
    }
    let exp = Experiment::load(&root.join("experiments/muscle_joint.toml")).unwrap();
    let r = calibrate(&exp).unwrap();
    for l in &r.story {
        println!("{l}");
    }
    let kept: Vec<&str> = r.selected_effects.iter().map(|k| k.name.as_str()).collect();
    assert_eq!(&kept[..2], ["viscoelastic", "anisotropic"], "{kept:?}");
    let a = &r.selected_effects[1];
    assert!(a.rmse_after < 0.6 * a.rmse_before, "{a:?}");
    assert!(r.improvement > 4.0, "{}", r.improvement);
    // The isotropic candidates alone do not reach it: the first round's
    // best isotropic refit stays above twice the final error.
    let best_isotropic = r
        .candidates
        .iter()
        .filter(|c| c.name != "anisotropic")
        .filter_map(|c| c.rmse)
        .fold(f64::INFINITY, f64::min);
    assert!(best_isotropic > 2.0 * r.final_fit.rmse);
}

/// Uniaxial nominal stress of an incompressible one-term Ogden solid,
/// W = (2 mu / alpha^2) (l1^alpha + l2^alpha + l3^alpha - 3) at
/// F = diag(l, l^-1/2, l^-1/2): P = dW/dl = (2 mu / alpha)
/// (l^(alpha - 1) - l^(-alpha/2 - 1)), written here from the energy.
fn ogden_uniaxial_truth(mu: f64, alpha: f64, l: f64) -> f64 {
    let w =
        |l: f64| 2.0 * mu / (alpha * alpha) * (l.powf(alpha) + 2.0 * l.powf(-alpha / 2.0) - 3.0);
    // The derivative of the energy along the path, by a five-point rule
    // (independent of the closed form the model uses).
    let h = 1e-4;
    (-w(l + 2.0 * h) + 8.0 * w(l + h) - 8.0 * w(l - h) + w(l - 2.0 * h)) / (12.0 * h)
}

/// Uniaxial loadings of the brain-like Ogden tissue (mu = 700 Pa,
/// alpha = -19) to each stretch of `l_ends` and back, quasi-statically,
/// with `sigma` of noise, calibrated from the declared Yeoh law.
fn ogden_brain_report(l_ends: &[f64], sigma: f64, seed: u64) -> Report {
    let mut case = Case::new();
    let mut files = vec![];
    for (i, l_end) in l_ends.iter().enumerate() {
        let t: Vec<f64> = (0..41).map(|k| k as f64).collect();
        let l: Vec<f64> = t
            .iter()
            .map(|&k| 1.0 + (l_end - 1.0) * (1.0 - (k / 20.0 - 1.0).abs()))
            .collect();
        let s: Vec<f64> = l
            .iter()
            .map(|&l| ogden_uniaxial_truth(700.0, -19.0, l))
            .collect();
        let s = add_noise(&s, sigma, seed + i as u64);
        let f = format!("ogden{i}.csv");
        case.csv(&f, "time_s,stretch,nominal_stress_pa", &columns(&t, &l, &s));
        files.push(f);
    }
    let names: Vec<&str> = files.iter().map(|s| s.as_str()).collect();
    run(&case.write(&uniaxial_toml(&names, sigma, "")))
}

/// A brain-like tissue, stiffer in compression than in tension (one Ogden
/// term, mu = 700 Pa, alpha = -19: Budday et al. 2017), loaded in tension
/// to 1.15 and compression to 0.85 and back: no polynomial in I1bar
/// follows the asymmetry; the Ogden law in place of Yeoh is kept, its
/// parameters found from the Yeoh fit's modulus and a wrong exponent, and
/// nothing else is added.
#[test]
fn finds_an_undeclared_tension_compression_asymmetry() {
    let (mu, alpha) = (700.0, -19.0);
    let sigma = 10.0;
    let r = ogden_brain_report(&[1.15, 0.85, 1.08, 0.92], sigma, 71);
    let kept: Vec<&str> = r.selected_effects.iter().map(|k| k.name.as_str()).collect();
    assert_eq!(kept, ["ogden"]);
    assert_found(&r, "ogden", sigma);
    let ogden = r.candidates.iter().find(|c| c.name == "ogden").unwrap();
    assert!(
        ogden.note.contains("stiffer in compression"),
        "{}",
        ogden.note
    );
    for (name, truth, tol) in [("ogden_mu1", mu, 0.05), ("ogden_alpha1", alpha, 0.05)] {
        let got = param(&r, name);
        assert!((got / truth - 1.0).abs() < tol, "{name} {got} vs {truth}");
    }
    // The Yeoh terms are out of the final model, held at nothing.
    for (name, held) in [("c10", 1e-3), ("c20", 0.0), ("c30", 0.0), ("c01", 0.0)] {
        let e = &r.final_fit.params[name];
        assert!(!e.free && e.value == held, "{name}: {e:?}");
    }
    // Yeoh's own extensions are not tried on top of Ogden.
    let last = r.rounds.last().unwrap();
    assert!(last
        .candidates
        .iter()
        .all(|c| c.name != "yeoh_c30" && c.name != "mooney_c01"));
}

/// The same brain-like tissue in compression only: nothing in these data
/// can show an asymmetry between tension and compression, so `ogden` is
/// not tried, and says why.
#[test]
fn ogden_is_not_tried_on_data_in_compression_only() {
    let r = ogden_brain_report(&[0.85, 0.92], 10.0, 81);
    let ogden = r.candidates.iter().find(|c| c.name == "ogden").unwrap();
    assert!(!ogden.tried);
    assert!(
        ogden
            .note
            .contains("do not span both tension and compression"),
        "{}",
        ogden.note
    );
    assert!(r.selected_effects.iter().all(|k| k.name != "ogden"));
}
