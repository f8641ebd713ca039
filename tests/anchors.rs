//! External muscle anchors (the styloid origins): the pull of the term
//! `anchor_force` on a model, its channel, its shares, its power, and the
//! node pass that applies it.

use glossa::backend::cpu::passes::node_update::model_anchor_force as anchor_force;
use glossa::backend::cpu::Simulation;
use glossa::mesh::{AnchorSpec, Mesh, MuscleSet};
use glossa::model::SolverParams;
use glossa::model::{Model, ModelConfig};
use glossa::muscle_names::{Muscle, MuscleName};
use glossa::terms::activation::ActivationCurve;
use glossa::terms::fibre::{self as muscle, FibreParams as MuscleParams};
use std::collections::BTreeMap;

/// A 1 cm cube with an STY set (a fibre along x) and a node set per corner.
fn cube() -> Mesh {
    let h = 0.01;
    let mut nodes = Vec::new();
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..2 {
                nodes.push([i as f64 * h, j as f64 * h, k as f64 * h]);
            }
        }
    }
    let mut node_sets = BTreeMap::new();
    node_sets.insert("all".to_string(), (0..8).collect());
    node_sets.insert("corner".to_string(), vec![7]);
    Mesh {
        source: "test:cube".into(),
        nodes,
        node_ids: (1..=8).collect(),
        elements: vec![[0, 1, 3, 2, 4, 5, 7, 6]],
        element_ids: vec![1],
        node_sets,
        muscles: vec![MuscleSet {
            name: MuscleName {
                muscle: Muscle::STY,
                side: None,
            },
            elements: vec![0],
            fibres: vec![[1.0, 0.0, 0.0]],
        }],
    }
}

fn model(mesh: &Mesh, level: f64, name: &str, alpha: f64) -> Model {
    let config = ModelConfig {
        solver: SolverParams {
            damping_alpha_per_s: alpha,
            ..Default::default()
        },
        activations: vec![(
            MuscleName::parse(name).unwrap(),
            ActivationCurve::Constant {
                level,
                start_s: 0.0,
            },
        )],
        ..Default::default()
    };
    Model::new(mesh, &config).unwrap()
}

fn spec(set: &str, position_m: [f64; 3], max_force_n: f64) -> AnchorSpec {
    AnchorSpec {
        muscle: MuscleName::parse("STY_L").unwrap(),
        position_m,
        node_set: set.into(),
        max_force_n,
    }
}

#[test]
fn a_node_is_pulled_toward_the_anchor_with_the_hill_force() {
    let mesh = cube();
    let mut m = model(&mesh, 0.3, "STY_L", 20.0);
    let anchor = [-0.03, 0.05, 0.04];
    m.set_anchors(&mesh, &[spec("corner", anchor, 12.0)])
        .unwrap();
    let x0 = m.reference_positions[7];
    let rest = dist(anchor, x0);
    let p = MuscleParams::default();
    // At rest: a F_max fL(1) fV(0) = 0.3 * 12 N, toward the anchor.
    let f = anchor_force(&m, 7, [0.0; 3], [0.0; 3], 0.1);
    let mag = dist(f, [0.0; 3]);
    assert!((mag - 3.6).abs() < 1e-12, "{mag}");
    for i in 0..3 {
        assert!((f[i] / mag - (anchor[i] - x0[i]) / rest).abs() < 1e-12);
    }
    // Stretched by 20 %: fL(1.2) = 1 - 4 (0.2)^2 = 0.84; moving away
    // from the anchor (lengthening) at v: fV > 1.
    let away = [
        -(anchor[0] - x0[0]) / rest,
        -(anchor[1] - x0[1]) / rest,
        -(anchor[2] - x0[2]) / rest,
    ];
    let u = away.map(|c| c * 0.2 * rest);
    let v = away.map(|c| c * 0.05);
    let f = anchor_force(&m, 7, u, v, 0.1);
    let want = 3.6 * muscle::force_length(&p, 1.2) * muscle::force_velocity(&p, 0.05 / rest);
    assert!((dist(f, [0.0; 3]) - want).abs() < 1e-12 * want);
    assert!((muscle::force_length(&p, 1.2) - 0.84).abs() < 1e-12);
    // Other nodes feel nothing; no activation, no force.
    assert_eq!(anchor_force(&m, 0, [0.0; 3], [0.0; 3], 0.1), [0.0; 3]);
    let mut idle = model(&mesh, 0.0, "STY_L", 20.0);
    idle.set_anchors(&mesh, &[spec("corner", anchor, 12.0)])
        .unwrap();
    assert_eq!(anchor_force(&idle, 7, [0.0; 3], [0.0; 3], 0.1), [0.0; 3]);
}

#[test]
fn shares_follow_the_lumped_mass_and_sum_to_the_maximal_force() {
    let mesh = cube();
    let mut m = model(&mesh, 1.0, "STY", 20.0);
    m.set_anchors(&mesh, &[spec("all", [0.0, 0.0, 2.0], 10.0)])
        .unwrap();
    let total: f64 = m.anchors.entries.iter().map(|e| e.max_force_n).sum();
    assert!((total - 10.0).abs() < 1e-12);
    assert_eq!(m.anchors.entries.len(), 8);
    assert_eq!(m.anchors.node_offsets.len(), 9);
}

#[test]
fn the_anchor_takes_its_side_channel() {
    let mesh = cube();
    // STY is side-less in the mesh: channels STY left and right.
    let m = model(&mesh, 0.5, "STY_R", 20.0);
    let mut left = m.clone();
    left.set_anchors(&mesh, &[spec("corner", [0.0, 0.05, 0.0], 1.0)])
        .unwrap();
    assert_eq!(anchor_force(&left, 7, [0.0; 3], [0.0; 3], 0.0), [0.0; 3]);
    let mut right = m.clone();
    let mut s = spec("corner", [0.0, -0.05, 0.0], 1.0);
    s.muscle = MuscleName::parse("STY").unwrap();
    right.set_anchors(&mesh, &[s]).unwrap();
    let f = anchor_force(&right, 7, [0.0; 3], [0.0; 3], 0.0);
    assert!((dist(f, [0.0; 3]) - 0.5).abs() < 1e-12);
}

#[test]
fn bad_anchors_are_refused_with_their_name() {
    let mesh = cube();
    let mut m = model(&mesh, 0.5, "STY", 20.0);
    let e = m
        .set_anchors(&mesh, &[spec("nowhere", [0.0, 0.0, 1.0], 1.0)])
        .unwrap_err()
        .to_string();
    assert!(e.contains("nowhere") && e.contains("corner"), "{e}");
    let e = m
        .set_anchors(&mesh, &[spec("corner", [0.0, 0.0, 1.0], -1.0)])
        .unwrap_err()
        .to_string();
    assert!(e.contains("max_force_n"), "{e}");
    let mut s = spec("corner", [0.0, 0.0, 1.0], 1.0);
    s.muscle = MuscleName::parse("GGP").unwrap();
    let e = m.set_anchors(&mesh, &[s]).unwrap_err().to_string();
    assert!(e.contains("GGP") && e.contains("STY"), "{e}");
    let e = m
        .set_anchors(&mesh, &[spec("corner", [0.01, 0.01, 0.01], 1.0)])
        .unwrap_err()
        .to_string();
    assert!(e.contains("lies on the anchor"), "{e}");
}

#[test]
fn power_is_tension_times_shortening() {
    let mesh = cube();
    let mut m = model(&mesh, 0.7, "STY_L", 20.0);
    let anchor = [0.02, 0.04, 0.06];
    m.set_anchors(&mesh, &[spec("all", anchor, 5.0)]).unwrap();
    let u = [0.001, -0.0005, 0.0007];
    let v = [0.01, 0.02, -0.015];
    let mut power = 0.0;
    let mut fd = 0.0;
    for n in 0..8 {
        let f = anchor_force(&m, n, u, v, 0.0);
        power += f[0] * v[0] + f[1] * v[1] + f[2] * v[2];
        // Tension times the shortening rate, by central differences.
        let x0 = m.reference_positions[n];
        let x = |h: f64| [0, 1, 2].map(|i| x0[i] + u[i] + h * v[i]);
        let h = 1e-7;
        let ldot = (dist(anchor, x(h)) - dist(anchor, x(-h))) / (2.0 * h);
        fd -= dist(f, [0.0; 3]) * ldot;
    }
    assert!((power - fd).abs() < 1e-7 * fd.abs(), "{power} vs {fd}");
}

/// The node pass applies the anchors: a free cube pulled by a distant
/// anchor on all its nodes accelerates at F / M, and with damping off
/// its kinetic energy is the work F d the anchor did.
#[test]
fn the_node_pass_applies_the_anchor_force() {
    let mut mesh = cube();
    mesh.muscles[0].fibres = vec![[0.0, 0.0, 1.0]];
    // Fast fibres (v_max = 1000 /s) and an anchor 100 m above: the
    // strands stay parallel, at optimal length, and fV = 1 to 1e-4.
    let config = ModelConfig {
        solver: SolverParams {
            damping_alpha_per_s: 0.0,
            ..Default::default()
        },
        // sigma_max = 0: the cube's own STY fibres stay slack.
        fibre: MuscleParams {
            sigma_max_pa: 0.0,
            vmax_per_s: 1e3,
            ..Default::default()
        },
        activations: vec![(
            MuscleName::parse("STY").unwrap(),
            ActivationCurve::Constant {
                level: 0.1,
                start_s: 0.0,
            },
        )],
        ..Default::default()
    };
    let mut m = Model::new(&mesh, &config).unwrap();
    let anchor = [0.005, 0.005, 100.0];
    m.set_anchors(&mesh, &[spec("all", anchor, 2.0)]).unwrap();
    let mass = m.total_mass();
    let mut sim = Simulation::new(m).unwrap();
    sim.advance_to(0.01).unwrap();
    let t = sim.state.time;
    let force = 0.1 * 2.0;
    let uz: f64 = (0..8)
        .map(|n| sim.state.u[n][2] * sim.model.mass[n])
        .sum::<f64>()
        / mass;
    let want = 0.5 * force / mass * t * t;
    assert!((uz - want).abs() < 2e-3 * want, "{uz} vs {want}");
    // Kinetic energy from the half-step velocities v(n - 1/2), which
    // central differences make exact for a constant force: it is the
    // work done up to t - dt/2.
    let dt = sim.state.dt_previous;
    let kinetic: f64 = (0..8)
        .map(|n| {
            let v = sim.state.v[n];
            0.5 * sim.model.mass[n] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        })
        .sum();
    let work = force * 0.5 * force / mass * (t - 0.5 * dt) * (t - 0.5 * dt);
    let strain = sim.energies().strain_j;
    assert!(strain < 1e-6 * work, "{strain} vs {work}");
    assert!((kinetic - work).abs() < 1e-3 * work, "{kinetic} vs {work}");
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// A piecewise activation cut at its knots, each piece given to the run
/// as it reaches the piece's start (as the tracking's windows do), drives
/// the same steps to the bit as the whole curve: the anchors read the
/// activation at t(n) itself, never at t(n+1) - dt, which can round below
/// a knot at t(n) and so read the segment before it (the real sentence's
/// replay departed from its tracking from t = 0.5 s on that way).
#[test]
fn a_curve_cut_at_its_knots_pulls_the_same_to_the_bit() {
    // A knot at 0.5 s, where a binade starts: t(n) + dt rounds to the
    // coarser spacing above, and t(n+1) - dt can come back below t(n) (as
    // on the real sentence), into a short, steep segment before the knot.
    let knots: Vec<[f64; 2]> = vec![
        [0.0, 0.3],
        [0.25, 0.35],
        [0.499, 0.2],
        [0.5, 0.45],
        [0.501, 0.3],
        [0.51, 0.4],
    ];
    // The cube held by its base, its top corner pulled by a weak anchor:
    // it stays near its rest shape, the strand in its working range.
    let mut mesh = cube();
    mesh.node_sets.insert("base".into(), vec![0, 1, 2, 3]);
    // A fixed step for which t(n+1) - dt rounds below t(n) at 0.5 s
    // (checked below).
    let dt = 9.425e-5;
    let config = ModelConfig {
        fixed_sets: vec![("base".into(), 0b111)],
        time_step: glossa::model::TimeStepParams {
            fixed_dt_s: Some(dt),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut whole = Model::new(&mesh, &config).unwrap();
    whole
        .set_anchors(&mesh, &[spec("corner", [-0.03, 0.05, 0.04], 0.02)])
        .unwrap();
    let rounds_below: Vec<usize> = (0..knots.len())
        .filter(|&k| (knots[k][0] + dt) - dt < knots[k][0])
        .collect();
    assert_eq!(rounds_below, vec![3]);
    let pieces = whole.clone();
    // Both sides' channels (the anchor pulls with the left one).
    for c in &mut whole.channels {
        c.curves = vec![ActivationCurve::Piecewise {
            points: knots.clone(),
        }];
    }
    let mut a = Simulation::new(whole).unwrap();
    let mut b = Simulation::new(pieces).unwrap();
    let mut steps_across_knots = 0;
    for w in knots.windows(2) {
        for c in &mut b.model.channels {
            c.curves = vec![ActivationCurve::Piecewise { points: w.to_vec() }];
        }
        let before = a.state.step;
        assert_eq!(a.state.time, w[0][0], "the runs stop on the knots");
        a.advance_to(w[1][0]).unwrap();
        b.advance_to(w[1][0]).unwrap();
        steps_across_knots += (a.state.step - before > 0) as usize;
        assert_eq!(a.state.step, b.state.step);
        for (p, q) in a.state.u.iter().zip(&b.state.u) {
            for c in 0..3 {
                assert_eq!(
                    p[c].to_bits(),
                    q[c].to_bits(),
                    "u departs by {:e} m at t = {} s",
                    p[c] - q[c],
                    a.state.time
                );
            }
        }
        for (p, q) in a.state.v.iter().zip(&b.state.v) {
            for c in 0..3 {
                assert_eq!(p[c].to_bits(), q[c].to_bits(), "v at t = {}", a.state.time);
            }
        }
    }
    assert_eq!(steps_across_knots, knots.len() - 1);
}
