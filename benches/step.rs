//! One solver step on the coarse and full default tongue, and its two
//! passes alone, in element updates per second (criterion). The model is
//! the one `glossa simulate` runs: the default tongue's boundary conditions
//! (`ModelConfig::for_tongue`: fixed sets, obstacles, styloid anchors) and
//! GGP at 10%. Run with `cargo bench --bench step`; set
//! GLOSSA_BENCH_THREADS to pin the thread count. `step` is one
//! `Simulation::step` on a thread of the pool (its passes on the pool, as
//! a sweep's patterns step); `team_step` is a step of
//! `Simulation::advance_to_with_threads` (the stepping team, as
//! `glossa simulate` steps); the passes alone are called from outside the
//! pool. `element_forces_maxima` is the element pass that also keeps the
//! muscles' maxima, as a run's does (against `element_forces`, the same
//! code with none kept); `node_update_then_scan` the node pass followed by
//! a scan of the new displacements for the largest, as the peak was found
//! before the node pass found it (against `node_update`).

use std::time::Instant;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use glossa::backend::cpu::passes::element_forces::{
    element_forces, element_forces_observed, InternalState,
};
use glossa::backend::cpu::passes::node_update::{node_update_with_friction, NodeStep};
use glossa::backend::cpu::Simulation;
use glossa::mesh::tongue::{generate, Resolution, TongueModel};
use glossa::model::{DisplacementPeak, Model, ModelConfig};
use glossa::muscle_names::MuscleName;
use glossa::terms::activation::ActivationCurve;
use glossa::terms::contact::contact_stiffness;

fn model(tongue: &TongueModel) -> Model {
    let config = ModelConfig {
        activations: vec![(
            MuscleName::parse("GGP").unwrap(),
            ActivationCurve::Constant {
                level: 0.1,
                start_s: 0.0,
            },
        )],
        ..ModelConfig::for_tongue(tongue)
    };
    let mut model = Model::new(&tongue.mesh, &config).unwrap();
    model.set_anchors(&tongue.mesh, &tongue.anchors).unwrap();
    model
}

fn bench_steps(c: &mut Criterion) {
    if let Some(t) = std::env::var("GLOSSA_BENCH_THREADS")
        .ok()
        .and_then(|s| s.parse().ok())
    {
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global();
    }
    let threads = rayon::current_num_threads();
    for res in [Resolution::Coarse, Resolution::Full] {
        let tongue = generate(res);
        let model = model(&tongue);
        let n = model.n_elements as u64;
        let mut sim = Simulation::new(model).unwrap();
        // Start from a deformed, moving state.
        for _ in 0..200 {
            sim.step().unwrap();
        }
        let mut group = c.benchmark_group(format!("{}_{}threads", res.name(), threads));
        group.throughput(Throughput::Elements(n));
        group.sample_size(20);
        // On a thread of the pool, as `Simulation::advance_to` steps.
        group.bench_function("step", |b| {
            b.iter_custom(|iters| {
                rayon::scope(|_| {
                    let start = Instant::now();
                    for _ in 0..iters {
                        sim.step().unwrap();
                    }
                    start.elapsed()
                })
            })
        });
        // Many steps per call on the stepping team, as `glossa simulate`
        // runs them: criterion's `iters` steps' worth of time, the duration
        // scaled to the steps actually taken (the step adapts).
        group.bench_function("team_step", |b| {
            b.iter_custom(|iters| {
                let (t0, n0) = (sim.state.time, sim.state.step);
                let start = Instant::now();
                sim.advance_to_with_threads(t0 + iters as f64 * sim.time_step(), threads)
                    .unwrap();
                let elapsed = start.elapsed();
                let steps = (sim.state.step - n0).max(1);
                elapsed.mul_f64(iters as f64 / steps as f64)
            })
        });
        let u = sim.state.u.clone();
        let v = sim.state.v.clone();
        let act = sim.activations().to_vec();
        let mut forces = vec![[[0.0; 3]; 8]; sim.model.n_elements];
        group.bench_function("element_forces", |b| {
            b.iter(|| element_forces(&sim.model, &u, &v, &act, &mut forces).unwrap())
        });
        // The same pass keeping the maxima the run has reached so far (its
        // elements compared with them, the measures evaluated where one
        // may exceed them), from the rest internal variables as above.
        let peaks = sim.muscle_peaks().clone();
        let rest = InternalState::rest(&sim.model);
        let mut next = rest.clone();
        group.bench_function("element_forces_maxima", |b| {
            b.iter(|| {
                element_forces_observed(
                    &sim.model,
                    &u,
                    &v,
                    &act,
                    rest.view(&sim.model, 0.0),
                    next.view_mut(),
                    Some(&peaks),
                    &mut forces,
                )
                .unwrap()
            })
        });
        // The node pass alone, on the forces just computed, from a fresh
        // copy of the state each time (the copy is not timed).
        let m = &sim.model;
        let dt = sim.time_step_stats().min_s;
        let k: Vec<f64> = m
            .mass
            .iter()
            .map(|&mass| contact_stiffness(mass, dt, m.contact.stiffness_factor))
            .collect();
        let step = NodeStep {
            time: sim.state.time,
            time_next: sim.state.time + dt,
            dt,
            dt_velocity: dt,
        };
        let per = m.obstacles.len().max(1);
        group.bench_function("node_update", |b| {
            b.iter_batched_ref(
                || {
                    (
                        u.clone(),
                        v.clone(),
                        vec![0.0; u.len()],
                        vec![[f64::NAN; 3]; u.len() * per],
                    )
                },
                |(u, v, w, stick)| {
                    node_update_with_friction(m, step, &forces, &k, u, v, w, stick).unwrap()
                },
                BatchSize::LargeInput,
            )
        });
        group.bench_function("node_update_then_scan", |b| {
            b.iter_batched_ref(
                || {
                    (
                        u.clone(),
                        v.clone(),
                        vec![0.0; u.len()],
                        vec![[f64::NAN; 3]; u.len() * per],
                    )
                },
                |(u, v, w, stick)| {
                    node_update_with_friction(m, step, &forces, &k, u, v, w, stick).unwrap();
                    let mut peak = DisplacementPeak::default();
                    peak.observe(u, step.time_next);
                    peak
                },
                BatchSize::LargeInput,
            )
        });
        group.finish();
    }
}

criterion_group!(benches, bench_steps);
criterion_main!(benches);
