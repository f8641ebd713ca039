//! Selective mass scaling (`[solver.time_step] mass_scaling_dt_s`,
//! `glossa::model::mass_scaling`): mass goes to the nodes of the elements
//! whose step is below the target and lifts exactly those to it, the total
//! is reported (in all and per muscle), refused above the cap unless asked
//! for, and a scaled run steps at the target.

use glossa::backend::cpu::passes::stable_time_step::{element_critical_step, stable_time_step};
use glossa::backend::cpu::Simulation;
use glossa::mesh::tongue::{self, Resolution};
use glossa::model::{Model, ModelConfig, SolverError};
use glossa::muscle_names::MuscleName;
use glossa::terms::activation::ActivationCurve;

/// The coarse tongue with its boundary conditions, GGP at 0.1, and mass
/// scaling to `target_s` (None: off).
fn config(target_s: Option<f64>, above_cap: bool) -> (glossa::mesh::Mesh, ModelConfig) {
    let t = tongue::generate(Resolution::Coarse);
    let mut config = ModelConfig::for_tongue(&t);
    config.activations = vec![(
        MuscleName::parse("GGP").unwrap(),
        ActivationCurve::Constant {
            level: 0.1,
            start_s: 0.0,
        },
    )];
    config.time_step.mass_scaling_dt_s = target_s;
    config.time_step.mass_scaling_above_cap = above_cap;
    (t.mesh, config)
}

fn model(target_s: Option<f64>, above_cap: bool) -> Result<Model, SolverError> {
    let (mesh, config) = config(target_s, above_cap);
    Model::new(&mesh, &config)
}

/// Each element's step at rest, safety times its critical step, with
/// every channel at the run's largest level (GGP's 0.1): the first step's
/// conditions.
fn steps_at_rest(model: &Model) -> Vec<f64> {
    let rest = vec![[0.0; 3]; model.n_nodes];
    let levels = vec![model.max_activation(); model.channels.len()];
    (0..model.n_elements)
        .map(|e| model.time_step.safety * element_critical_step(model, e, &rest, &levels))
        .collect()
}

/// The step below which a given share of the elements lie.
fn quantile(steps: &[f64], share: f64) -> f64 {
    let mut v = steps.to_vec();
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * share) as usize]
}

#[test]
fn mass_goes_to_the_elements_below_the_target_and_lifts_them_to_it() {
    let plain = model(None, false).unwrap();
    assert!(plain.mass_scaling.is_none());
    assert!(plain.mass_scale.iter().all(|&s| s == 1.0));
    let before = steps_at_rest(&plain);
    // A target that a tenth of the elements fall short of.
    let target = quantile(&before, 0.1);
    let scaled = model(Some(target), true).unwrap();
    let after = steps_at_rest(&scaled);
    let rho = scaled.tissue.mass.density_kg_m3;
    let mut added = 0.0;
    let mut below = 0;
    for e in 0..scaled.n_elements {
        if before[e] < target {
            below += 1;
            let scale = scaled.mass_scale[e];
            assert!(scale > 1.0, "element {e}: {} < {target}", before[e]);
            // Its step now is the target, and its density is rho (target /
            // step)^2.
            assert!(
                (after[e] - target).abs() < 1e-12 * target,
                "element {e}: {} against {target}",
                after[e]
            );
            let want = (target / before[e]) * (target / before[e]);
            assert!((scale - want).abs() < 1e-12 * want);
            added += (scale - 1.0) * rho * scaled.volumes[e];
        } else {
            assert_eq!(
                scaled.mass_scale[e], 1.0,
                "element {e} was above the target"
            );
            assert_eq!(after[e], before[e]);
        }
    }
    assert!(below > 0);
    // The nodes carry exactly the added mass.
    let report = scaled.mass_scaling.as_ref().unwrap();
    let node_added = scaled.total_mass() - plain.total_mass();
    assert!((node_added - added).abs() < 1e-12 * plain.total_mass());
    assert!((report.added_kg - added).abs() < 1e-15 + 1e-12 * added);
    assert!((report.mass_kg - plain.total_mass()).abs() < 1e-15);
    assert_eq!(report.elements, below);
    assert!((report.added_fraction - added / plain.total_mass()).abs() < 1e-15);
    assert_eq!(report.target_dt_s, target);
    let smallest = before.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(report.smallest_step_before_s, smallest);
    // Per muscle: each set's elements' additions.
    for (m, (name, elements)) in report.muscles.iter().zip(&scaled.muscle_sets) {
        assert_eq!(m.muscle, name.to_string());
        let own: f64 = elements
            .iter()
            .map(|&e| rho * scaled.volumes[e as usize])
            .sum();
        let add: f64 = elements
            .iter()
            .map(|&e| (scaled.mass_scale[e as usize] - 1.0) * rho * scaled.volumes[e as usize])
            .sum();
        assert!((m.added_kg - add).abs() <= 1e-12 * own, "{}", m.muscle);
        assert!(
            (m.added_fraction - add / own).abs() <= 1e-12,
            "{}",
            m.muscle
        );
    }
    // The whole mesh now steps at the target: the smallest critical step
    // of the pass, with every channel at its largest level, is the target's.
    let rest = vec![[0.0; 3]; scaled.n_nodes];
    let levels = vec![0.1; scaled.channels.len()];
    let (dt, _) = stable_time_step(&scaled, &rest, &levels);
    assert!((scaled.time_step.safety * dt - target).abs() < 1e-12 * target);
}

#[test]
fn above_the_cap_is_refused_unless_asked_for() {
    let plain = model(None, false).unwrap();
    let target = quantile(&steps_at_rest(&plain), 0.5);
    // Half the elements below the target: far more than 1% of the mass.
    let err = model(Some(target), false).unwrap_err().to_string();
    for needle in [
        "mass_scaling_dt_s",
        "mass_scaling_cap",
        "mass_scaling_above_cap",
    ] {
        assert!(err.contains(needle), "{needle} missing from: {err}");
    }
    let asked = model(Some(target), true).unwrap();
    let report = asked.mass_scaling.unwrap();
    assert!(report.added_fraction > asked.time_step.mass_scaling_cap);
    // A raised cap accepts it too.
    let (mesh, mut config) = config(Some(target), false);
    config.time_step.mass_scaling_cap = 2.0 * report.added_fraction;
    assert!(Model::new(&mesh, &config).is_ok());
    // A target every element already meets adds nothing.
    let none = model(Some(0.5 * report.smallest_step_before_s), false).unwrap();
    let r = none.mass_scaling.unwrap();
    assert_eq!((r.added_kg, r.elements), (0.0, 0));
    assert!(none.mass_scale.iter().all(|&s| s == 1.0));
}

#[test]
fn a_scaled_run_steps_at_the_target() {
    let plain = model(None, false).unwrap();
    let steps = steps_at_rest(&plain);
    let target = quantile(&steps, 0.02);
    let mut fast = Simulation::new(model(Some(target), false).unwrap()).unwrap();
    let mut slow = Simulation::new(plain).unwrap();
    let dt_fast = fast.time_step_stats().initial_s;
    let dt_slow = slow.time_step_stats().initial_s;
    assert!(
        (dt_fast - target).abs() < 1e-12 * target,
        "{dt_fast} vs {target}"
    );
    assert!(dt_slow < dt_fast);
    fast.advance_to(0.01).unwrap();
    slow.advance_to(0.01).unwrap();
    assert!(fast.state.step < slow.state.step);
}
