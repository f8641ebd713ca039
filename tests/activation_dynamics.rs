//! Excitation-activation dynamics ([`glossa::terms::activation::dynamics`]):
//! what a scenario's `[activation_dynamics]` table does to its curves, the
//! errors it gives, and its effect on a run: the active stress builds up
//! over tens of milliseconds, so a step of excitation no longer sets the
//! tongue ringing.

use glossa::backend::cpu::Simulation;
use glossa::mesh::tongue::{self, Resolution};
use glossa::model::{Model, ModelConfig};
use glossa::muscle_names::MuscleName;
use glossa::scenario::Scenario;
use glossa::terms::activation::dynamics::ActivationDynamics;
use glossa::terms::activation::ActivationCurve;

const GGP_STEP: &str = r#"
[mesh]
builtin = "coarse"

[[activation]]
muscle = "GGP"
kind = "constant"
level = 0.1

[[activation]]
muscle = "GGP"
kind = "ramp"
level = 0.05
start_s = 0.02
rise_s = 0.01

[[activation]]
muscle = "SL"
kind = "constant"
level = 0.02

[solver]
duration_s = 0.1
"#;

#[test]
fn a_scenario_with_dynamics_gets_one_filtered_curve_per_muscle() {
    let plain =
        Scenario::from_str(GGP_STEP, "plain.toml", std::path::Path::new("."), "test").unwrap();
    assert_eq!(plain.config.activations.len(), 3);
    let text = format!("{GGP_STEP}\n[activation_dynamics]\nactivation_time_constant_s = 0.01\n");
    let s = Scenario::from_str(&text, "dyn.toml", std::path::Path::new("."), "test").unwrap();
    let acts = &s.config.activations;
    assert_eq!(acts.len(), 2, "GGP's two entries are one excitation");
    assert_eq!(acts[0].0, MuscleName::parse("GGP").unwrap());
    let ggp = &acts[0].1;
    assert!(matches!(ggp, ActivationCurve::Piecewise { .. }));
    // tau_act = 10 ms as given, tau_deact the default; u = 0.1 until 20 ms.
    let want = 0.1 * (1.0 - (-1.0f64).exp());
    assert!(
        (ggp.at(0.01) - want).abs() < 1e-5,
        "{} vs {want}",
        ggp.at(0.01)
    );
    assert_eq!(ggp.at(0.0), 0.0);
    // The sum, 0.15, is approached after the ramp.
    assert!((ggp.at(0.1) - 0.15).abs() < 2e-3, "{}", ggp.at(0.1));
}

#[test]
fn bad_dynamics_are_refused_with_their_key_and_line() {
    let text = format!("{GGP_STEP}\n[activation_dynamics]\ndeactivation_time_constant_s = -0.05\n");
    let e = Scenario::from_str(&text, "bad.toml", std::path::Path::new("."), "test")
        .unwrap_err()
        .to_string();
    let line = text
        .lines()
        .position(|l| l.starts_with("deactivation_time_constant_s"))
        .unwrap()
        + 1;
    assert!(
        e.contains("activation_dynamics.deactivation_time_constant_s")
            && e.contains(&format!("bad.toml:{line}")),
        "{e}"
    );
    let text = format!("{GGP_STEP}\n[activation_dynamics]\ntau = 0.05\n");
    let e = Scenario::from_str(&text, "bad.toml", std::path::Path::new("."), "test")
        .unwrap_err()
        .to_string();
    assert!(e.contains("tau") && e.contains("bad.toml:"), "{e}");
}

#[test]
fn dynamics_apply_once() {
    let quick = Scenario::single_muscle("coarse", "GGP", 0.1, 0.05).unwrap();
    assert!(quick.activation_dynamics.is_none());
    let once = quick
        .with_activation_dynamics(ActivationDynamics::default())
        .unwrap();
    assert_eq!(
        once.activation_dynamics,
        Some(ActivationDynamics::default())
    );
    assert!(once.config.activations[0].1.at(0.015) < 0.07);
    let e = once
        .with_activation_dynamics(ActivationDynamics::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("already"), "{e}");
    let bad = ActivationDynamics {
        activation_time_constant_s: 2.0,
        ..Default::default()
    };
    let e = Scenario::single_muscle("coarse", "GGP", 0.1, 0.05)
        .unwrap()
        .with_activation_dynamics(bad)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("activation_dynamics.activation_time_constant_s"),
        "{e}"
    );
}

/// The largest nodal displacement every 2.5 ms over `duration_s`, m.
fn history(curve: ActivationCurve, duration_s: f64) -> Vec<f64> {
    let t = tongue::generate(Resolution::Coarse);
    let config = ModelConfig {
        activations: vec![(MuscleName::parse("GGP").unwrap(), curve)],
        ..ModelConfig::for_tongue(&t)
    };
    let mut model = Model::new(&t.mesh, &config).unwrap();
    model.set_anchors(&t.mesh, &t.anchors).unwrap();
    let mut sim = Simulation::new(model).unwrap();
    let n = (duration_s / 0.0025).round() as usize;
    (1..=n)
        .map(|k| {
            sim.advance_to(k as f64 * 0.0025).unwrap();
            sim.state
                .u
                .iter()
                .map(|u| (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt())
                .fold(0.0, f64::max)
        })
        .collect()
}

/// The largest fall of a history below its running maximum: how far the
/// tissue swings back after a rebound.
fn largest_fall(h: &[f64]) -> f64 {
    let mut top: f64 = 0.0;
    let mut fall: f64 = 0.0;
    for &x in h {
        top = top.max(x);
        fall = fall.max(top - x);
    }
    fall
}

#[test]
fn a_step_of_excitation_does_not_ring_as_a_step_of_activation_does() {
    let step = ActivationCurve::Constant {
        level: 0.1,
        start_s: 0.0,
    };
    let dynamics =
        ActivationDynamics::default().activation_curve(std::slice::from_ref(&step), 0.15);
    let raw = history(step, 0.15);
    let smooth = history(dynamics, 0.15);
    let (fall_raw, fall_smooth) = (largest_fall(&raw), largest_fall(&smooth));
    let (end_raw, end_smooth) = (*raw.last().unwrap(), *smooth.last().unwrap());
    println!(
        "GGP 0.1, coarse: largest fall below the running maximum {:.2} mm as a step of activation, \
         {:.2} mm with the dynamics; at 150 ms {:.2} and {:.2} mm",
        fall_raw * 1e3,
        fall_smooth * 1e3,
        end_raw * 1e3,
        end_smooth * 1e3
    );
    // Measured: 2.29 mm (8.24 mm at 7.5 ms, 5.95 mm at 15 ms) against
    // 0.50 mm; the same displacement by 150 ms.
    assert!(
        fall_raw > 1e-3,
        "the step of activation rebounds: {fall_raw}"
    );
    assert!(
        fall_smooth < 0.4 * fall_raw,
        "with dynamics {fall_smooth} m, without {fall_raw} m"
    );
    assert!(
        (end_smooth / end_raw - 1.0).abs() < 0.05,
        "{end_smooth} vs {end_raw}"
    );
}
