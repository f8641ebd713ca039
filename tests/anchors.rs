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
