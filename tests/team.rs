//! The stepping team (`Simulation::advance_to_with_threads`) against the
//! step loop (`Simulation::step_at_most` repeated): the same state to the
//! bit for any number of threads (the maxima a run keeps included), and
//! the same error, at the same step, when an element inverts.

use glossa::backend::cpu::Simulation;
use glossa::mesh::tongue::{generate, Resolution};
use glossa::model::boundary::RigidMotion;
use glossa::model::{Model, ModelConfig, SolverError};
use glossa::muscle_names::MuscleName;
use glossa::terms::activation::ActivationCurve;

/// The coarse default tongue as `glossa simulate` builds it, with GGP and
/// the styloglossus (its fibres and its styloid anchors) switched on, and
/// friction on the obstacles so that the stick anchors take part.
fn model(gravity_m_s2: [f64; 3]) -> Model {
    let tongue = generate(Resolution::Coarse);
    let on = |name: &str, level: f64| {
        (
            MuscleName::parse(name).unwrap(),
            ActivationCurve::Ramp {
                level,
                start_s: 0.0,
                rise_s: 0.01,
            },
        )
    };
    let mut config = ModelConfig {
        activations: vec![on("GGP", 0.3), on("STY", 0.3)],
        ..ModelConfig::for_tongue(&tongue)
    };
    config.contact.friction_coefficient = 0.3;
    let mut model = Model::new(&tongue.mesh, &config).unwrap();
    // Set after the checks: the inversion test crushes the tongue with a
    // gravity far beyond the valid range of a scenario's.
    model.solver.gravity_m_s2 = gravity_m_s2;
    model.set_anchors(&tongue.mesh, &tongue.anchors).unwrap();
    model
}

/// Every number of the state, as bits (NaN stick anchors included).
fn fingerprint(sim: &Simulation) -> Vec<u64> {
    let mut bits = vec![
        sim.state.time.to_bits(),
        sim.state.step,
        sim.state.dt_previous.to_bits(),
        sim.time_step().to_bits(),
        sim.time_step_stats().min_s.to_bits(),
        sim.time_step_stats().max_s.to_bits(),
        sim.time_step_stats().min_element.unwrap_or(u64::MAX),
    ];
    let vectors = [&sim.state.u, &sim.state.v, &sim.stick_anchors().to_vec()];
    for v in vectors {
        bits.extend(v.iter().flatten().map(|x| x.to_bits()));
    }
    bits.extend(sim.state.damping_work.iter().map(|x| x.to_bits()));
    let internal = sim.internal_state();
    bits.extend(internal.prony.iter().map(|x| x.to_bits()));
    bits.extend(internal.rates.iter().map(|x| x.to_bits()));
    bits.extend(sim.activations().iter().map(|x| x.to_bits()));
    let peak = sim.displacement_peak();
    bits.extend([
        peak.magnitude_m.to_bits(),
        peak.node as u64,
        peak.time_s.to_bits(),
    ]);
    for m in sim.muscle_peaks().maxima() {
        bits.extend([
            m.von_mises_strain.to_bits(),
            m.von_mises_stress_pa.to_bits(),
        ]);
    }
    bits
}

/// Steps one at a time until `time`, as `advance_to` does without a team.
fn step_loop(sim: &mut Simulation, time: f64) -> Result<(), SolverError> {
    while sim.state.time < time - 1e-12 * time.abs().max(1e-9) {
        let remaining = time - sim.state.time;
        sim.step_at_most(remaining)?;
    }
    Ok(())
}

#[test]
fn team_steps_equal_the_step_loop_to_the_bit() {
    let reference_model = model([0.0, 0.0, -9.81]);
    let mut reference = Simulation::new(reference_model.clone()).unwrap();
    let dt = reference.time_step();
    // Two calls that end between steps (the last step of each shortened)
    // and cross several time-step checks (every 25 steps by default).
    let stops = [40.5 * dt, 97.25 * dt];
    let mut want = Vec::new();
    for &t in &stops {
        step_loop(&mut reference, t).unwrap();
        want.push(fingerprint(&reference));
    }
    assert!(reference.state.u.iter().flatten().any(|x| x.abs() > 1e-6));
    // The peak the node pass keeps is the one a scan of every state finds.
    let mut scanned = Simulation::new(reference_model.clone()).unwrap();
    let mut peak = scanned.displacement_peak();
    for &t in &stops {
        while scanned.state.time < t - 1e-12 * t.abs().max(1e-9) {
            let remaining = t - scanned.state.time;
            scanned.step_at_most(remaining).unwrap();
            peak.observe(&scanned.state.u, scanned.state.time);
        }
    }
    assert_eq!(peak, reference.displacement_peak());
    assert!(peak.magnitude_m > 1e-6 && peak.time_s > 0.0, "{peak:?}");
    // The maxima kept by the element pass take part in the comparison.
    let maxima = reference.muscle_peaks().maxima();
    assert!(maxima
        .iter()
        .any(|m| m.von_mises_strain > 0.0 && m.von_mises_stress_pa > 0.0));
    for threads in [1, 2, 3] {
        let mut sim = Simulation::new(reference_model.clone()).unwrap();
        for (&t, want) in stops.iter().zip(&want) {
            sim.advance_to_with_threads(t, threads).unwrap();
            let got = fingerprint(&sim);
            assert_eq!(got.len(), want.len());
            let first = got.iter().zip(want).position(|(a, b)| a != b);
            assert_eq!(
                first, None,
                "{threads} threads at t = {t}: first difference at entry {first:?}"
            );
        }
    }
}

#[test]
fn team_stops_on_an_inverted_element_as_the_step_loop_does() {
    // A thousand-fold gravity crushes the tongue onto its insertions.
    let crushing = model([0.0, 0.0, -1.0e5]);
    let mut reference = Simulation::new(crushing.clone()).unwrap();
    let long = 2000.0 * reference.time_step();
    let want_error = step_loop(&mut reference, long).expect_err("the tongue should invert");
    assert!(
        matches!(want_error, SolverError::ElementInverted { .. }),
        "{want_error}"
    );
    // With the step checked after every step, the check sees the inverted
    // element first (it has no critical step): the error still names the
    // step that led to the inversion, in the step loop and in the team.
    let mut every_step = crushing.clone();
    every_step.time_step.check_interval = 1;
    let mut a = Simulation::new(every_step.clone()).unwrap();
    let mut b = Simulation::new(every_step).unwrap();
    for e in [
        step_loop(&mut a, long).expect_err("the tongue should invert"),
        b.advance_to_with_threads(long, 2)
            .expect_err("the tongue should invert"),
    ] {
        match e {
            SolverError::ElementInverted { dt_s, .. } => assert!(dt_s > 0.0, "{e}"),
            other => panic!("{other}"),
        }
    }
    let want = fingerprint(&reference);
    for threads in [2, 3] {
        let mut sim = Simulation::new(crushing.clone()).unwrap();
        let error = sim
            .advance_to_with_threads(long, threads)
            .expect_err("the tongue should invert");
        assert_eq!(
            error.to_string(),
            want_error.to_string(),
            "{threads} threads"
        );
        assert!(
            fingerprint(&sim) == want,
            "{threads} threads: the state at the error differs"
        );
    }
}

/// The smallest step is named by its element, on the step loop and on the
/// team alike. Two plates in a row along x, 4 cm wide and tall, so that
/// their thickness sets their critical steps: the first (0.9 cm thick)
/// sets the initial step; the second (1.1 cm) is then crushed to half
/// between its fixed left face and its moving right face, so its critical
/// step becomes the smallest.
#[test]
fn the_smallest_step_is_named_by_its_element() {
    let mut mesh = glossa::mesh::block([2, 1, 1], [0.02, 0.04, 0.04]);
    let mut middle = Vec::new();
    for (n, p) in mesh.nodes.iter_mut().enumerate() {
        if (p[0] - 0.01).abs() < 1e-9 {
            p[0] = 0.009;
            middle.push(n as u32);
        }
    }
    mesh.node_sets.insert("middle".into(), middle);
    let config = ModelConfig {
        fixed_sets: vec![("x0".into(), 7), ("middle".into(), 7)],
        prescribed: vec![(
            "x1".into(),
            1,
            RigidMotion {
                centre_m: [0.0; 3],
                axis: [0.0, 0.0, 1.0],
                angle_deg: 0.0,
                translation_m: [-0.0055, 0.0, 0.0],
                start_s: 0.0,
                duration_s: 0.02,
            },
        )],
        ..Default::default()
    };
    let model = Model::new(&mesh, &config).unwrap();
    let [first, second] = [model.element_ids[0], model.element_ids[1]];
    let mut loop_sim = Simulation::new(model.clone()).unwrap();
    let start = loop_sim.time_step_stats();
    assert_eq!(start.critical_element, first);
    assert_eq!(start.min_element, Some(first));
    step_loop(&mut loop_sim, 0.02).unwrap();
    let end = loop_sim.time_step_stats();
    assert!(end.min_s < 0.8 * start.initial_s, "{end:?}");
    assert_eq!(end.critical_element, first, "the initial element stays");
    assert_eq!(end.min_element, Some(second), "{end:?}");
    let mut team_sim = Simulation::new(model).unwrap();
    team_sim.advance_to_with_threads(0.02, 2).unwrap();
    assert_eq!(team_sim.time_step_stats(), end);
}
