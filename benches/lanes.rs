//! The element pass on each instruction set this processor runs, against
//! the scalar pass, side by side in one run: one thread, the full and the
//! coarse default tongue as `glossa simulate` builds them (GGP at 10%,
//! after 200 steps, so that the state is deformed and moving), the sets
//! taken in turn round after round so that a slow spell of the machine
//! falls on all of them. Prints each set's median time per pass, its ns
//! per element and its median ratio to the scalar pass of the same round.
//!
//! `cargo bench --bench lanes` (GLOSSA_LANES_ROUNDS: rounds, default 200).

use std::time::Instant;

use glossa::backend::cpu::passes::element_forces::{element_forces_range_on, InternalState};
use glossa::backend::cpu::Simulation;
use glossa::mesh::tongue::{generate, Resolution};
use glossa::model::{Model, ModelConfig};
use glossa::muscle_names::MuscleName;
use glossa::simd::Isa;
use glossa::terms::activation::ActivationCurve;

fn median(x: &mut [f64]) -> f64 {
    x.sort_by(f64::total_cmp);
    x[x.len() / 2]
}

fn main() {
    let rounds: usize = std::env::var("GLOSSA_LANES_ROUNDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    let sets: Vec<Isa> = [Isa::Scalar, Isa::Portable, Isa::Avx2, Isa::Avx512]
        .into_iter()
        .filter(|i| i.available())
        .collect();
    for res in [Resolution::Full, Resolution::Coarse] {
        let tongue = generate(res);
        let config = ModelConfig {
            activations: vec![(
                MuscleName::parse("GGP").unwrap(),
                ActivationCurve::Constant {
                    level: 0.1,
                    start_s: 0.0,
                },
            )],
            ..ModelConfig::for_tongue(&tongue)
        };
        let mut model = Model::new(&tongue.mesh, &config).unwrap();
        model.set_anchors(&tongue.mesh, &tongue.anchors).unwrap();
        let mut sim = Simulation::new(model).unwrap();
        for _ in 0..200 {
            sim.step().unwrap();
        }
        let m = &sim.model;
        let (u, v, act) = (&sim.state.u, &sim.state.v, sim.activations().to_vec());
        let prev = InternalState::rest(m);
        let mut next = prev.clone();
        let mut forces = vec![[[0.0; 3]; 8]; m.n_elements];
        let mut times = vec![Vec::with_capacity(rounds); sets.len()];
        let mut ratios = vec![Vec::with_capacity(rounds); sets.len()];
        for _ in 0..rounds {
            let mut round = vec![0.0; sets.len()];
            for (k, &isa) in sets.iter().enumerate() {
                let start = Instant::now();
                let bad = element_forces_range_on(
                    isa,
                    m,
                    0,
                    u,
                    v,
                    &act,
                    prev.view(m, 1e-5),
                    next.view_mut(),
                    None,
                    &mut forces,
                );
                round[k] = start.elapsed().as_secs_f64();
                assert!(bad.is_none());
            }
            for k in 0..sets.len() {
                times[k].push(round[k]);
                ratios[k].push(round[k] / round[0]);
            }
        }
        println!(
            "{} tongue, {} elements, element pass on one thread, {rounds} rounds:",
            res.name(),
            m.n_elements
        );
        for (k, isa) in sets.iter().enumerate() {
            let t = median(&mut times[k]);
            println!(
                "  {:9} {} lanes: median {:8.1} us, {:6.1} ns per element, {:.3} of scalar (median of rounds)",
                isa.name(),
                isa.lanes(),
                t * 1e6,
                t * 1e9 / m.n_elements as f64,
                median(&mut ratios[k])
            );
        }
    }
}
