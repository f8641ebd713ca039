//! One solver step on the coarse and full default tongue, and its passes,
//! in element updates per second (criterion). Run with
//! `cargo bench --bench step`; set GLOSSA_BENCH_THREADS to pin the thread count.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use glossa::backend::cpu::element_forces::element_forces;
use glossa::mesh::tongue::{generate, Resolution};
use glossa::muscle_names::MuscleName;
use glossa::solver::control::ActivationCurve;
use glossa::solver::{Model, ModelConfig, Simulation};

fn config(obstacles: Vec<glossa::mesh::Obstacle>) -> ModelConfig {
    ModelConfig {
        fixed_sets: vec![("hyoid".into(), 7), ("mandible".into(), 7)],
        obstacles,
        activations: vec![(
            MuscleName::parse("GGP").unwrap(),
            ActivationCurve::Constant {
                level: 0.1,
                start_s: 0.0,
            },
        )],
        ..Default::default()
    }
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
        let model = Model::new(&tongue.mesh, &config(tongue.obstacles.clone())).unwrap();
        let n = model.n_elements as u64;
        let mut sim = Simulation::new(model).unwrap();
        // Start from a deformed, moving state.
        for _ in 0..200 {
            sim.step().unwrap();
        }
        let mut group = c.benchmark_group(format!("{}_{}threads", res.name(), threads));
        group.throughput(Throughput::Elements(n));
        group.sample_size(20);
        group.bench_function("step", |b| b.iter(|| sim.step().unwrap()));
        let u = sim.state.u.clone();
        let v = sim.state.v.clone();
        let act = sim.activations().to_vec();
        let mut forces = vec![[[0.0; 3]; 8]; sim.model.n_elements];
        group.bench_function("element_forces", |b| {
            b.iter(|| element_forces(&sim.model, &u, &v, &act, &mut forces).unwrap())
        });
        group.finish();
    }
}

criterion_group!(benches, bench_steps);
criterion_main!(benches);
