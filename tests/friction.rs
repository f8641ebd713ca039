//! Coulomb friction of contact (src/solver/contact.rs): a stiff block
//! resting on a rigid floor under gravity tilted by an angle theta (the
//! inclined-plane experiment: normal load m g cos theta, tangential load
//! m g sin theta) sticks when tan theta < mu_f and slides with acceleration
//! g (sin theta - mu_f cos theta) when tan theta > mu_f; with mu_f = 0 it
//! slides freely.

use glossa::backend::cpu::Simulation;
use glossa::mesh::block;
use glossa::model::TissueParams;
use glossa::model::{Model, ModelConfig};
use glossa::terms::contact::ContactParams;

mod common;
use common::{floor, mean_x_displacement};

const G_N: f64 = 9.81;

/// Mass-weighted mean x displacement of the block at the times `at` after
/// the tangential load is applied, for tangential gravity
/// `tan_theta * G_N` and floor friction `mu`. The block first settles on
/// the floor under the normal load alone with heavy damping (so that the
/// normal force is steady, m g, when the tangential load comes), then runs
/// undamped.
fn slide(mu: f64, tan_theta: f64, at: &[f64]) -> Vec<f64> {
    let mesh = block([2, 2, 1], [0.01, 0.01, 0.005]);
    let config = ModelConfig {
        solver: glossa::model::SolverParams {
            damping_alpha_per_s: 400.0,
            gravity_m_s2: [0.0, 0.0, -G_N],
            ..Default::default()
        },
        tissue: TissueParams {
            yeoh: glossa::terms::yeoh::YeohParams {
                c10_pa: 2e4,
                c20_pa: 0.0,
                ..Default::default()
            },
            ..Default::default()
        },
        obstacles: vec![floor()],
        contact: ContactParams {
            friction_coefficient: mu,
            ..Default::default()
        },
        ..Default::default()
    };
    let model = Model::new(&mesh, &config).unwrap();
    let mut sim = Simulation::new(model).unwrap();
    let settle = 0.05;
    sim.advance_to(settle).unwrap();
    sim.model.solver.damping_alpha_per_s = 0.0;
    sim.model.solver.gravity_m_s2 = [tan_theta * G_N, 0.0, -G_N];
    let mean_x = |sim: &Simulation| mean_x_displacement(&sim.model, &sim.state.u);
    let x0 = mean_x(&sim);
    at.iter()
        .map(|&t| {
            sim.advance_to(settle + t).unwrap();
            mean_x(&sim) - x0
        })
        .collect()
}

#[test]
fn frictionless_block_slides_freely() {
    let t = 0.1;
    let x = slide(0.0, 0.3, &[t])[0];
    let free = 0.5 * 0.3 * G_N * t * t;
    println!("mu 0, tan 0.3: x {x:.6e} m, free fall along the plane {free:.6e} m");
    assert!((x / free - 1.0).abs() < 0.01, "{x} vs {free}");
}

#[test]
fn block_sticks_below_the_friction_cone() {
    // tan theta = 0.3 < mu_f = 0.5: the block holds (elastic shear and the
    // stick regularisation mu_f f_n / k_t only, no growth).
    let xs = slide(0.5, 0.3, &[0.05, 0.1]);
    let free = 0.5 * 0.3 * G_N * 0.1 * 0.1;
    println!(
        "mu 0.5, tan 0.3: x {:.3e} m at 0.05 s, {:.3e} m at 0.1 s (free slide: {free:.3e} m)",
        xs[0], xs[1]
    );
    assert!(xs[1].abs() < 1e-3 * free, "x {} m", xs[1]);
    assert!((xs[1] - xs[0]).abs() < 1e-3 * free, "creeps: {xs:?}");
}

#[test]
fn block_slides_above_the_friction_cone_against_mu_f_n() {
    // tan theta = 0.45 > mu_f = 0.25: a = g (0.45 - 0.25) along the plane.
    // (A sliding block with mu_f = 0.5 and no damping at all develops a
    // friction-induced rocking flutter of the penalty springs: the normal
    // load then oscillates and the block hops. mu_f = 0.25 stays steady.)
    let ts = [0.05, 0.1];
    let xs = slide(0.25, 0.45, &ts);
    for (t, x) in ts.iter().zip(&xs) {
        let expected = 0.5 * (0.45 - 0.25) * G_N * t * t;
        let free = 0.5 * 0.45 * G_N * t * t;
        println!(
            "mu 0.25, tan 0.45, t {t} s: x {x:.6e} m, Coulomb {expected:.6e} m, frictionless {free:.6e} m"
        );
        assert!((x / expected - 1.0).abs() < 0.03, "{x} vs {expected}");
    }
}
