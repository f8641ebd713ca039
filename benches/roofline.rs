//! The GPU path's counts for a roofline estimate: dispatches per step and
//! the bytes each pass reads and writes (shared by the batch, and per
//! pattern; whole buffers, an upper bound), read
//! from a real batch on whatever adapter GpuContext finds (software ones
//! allowed), with the model's element, node and fibre counts and the
//! measured time per step on that adapter. BENCHMARKS.md turns these into
//! the estimate for a hardware GPU.
//!
//! `cargo bench --bench roofline`

use glossa::backend::gpu::{BatchOptions, GpuContext, GpuOptions, GpuSimulation, Pattern};
use glossa::mesh::tongue::{self, Resolution};
use glossa::model::{Model, ModelConfig};
use glossa::muscle_names::MuscleName;
use glossa::terms::activation::ActivationCurve;
use std::time::Instant;

/// The README's main job: GGP at 0.1 from t = 0, as every pattern.
fn main_job(b: usize) -> Vec<Pattern> {
    (0..b)
        .map(|_| {
            vec![(
                MuscleName::parse("GGP").unwrap(),
                ActivationCurve::Constant {
                    level: 0.1,
                    start_s: 0.0,
                },
            )]
        })
        .collect()
}

fn main() {
    let Ok(ctx) = GpuContext::new(&GpuOptions {
        allow_software: true,
        ..Default::default()
    }) else {
        println!("no wgpu adapter: nothing to count");
        return;
    };
    println!("adapter: {}", ctx.describe());
    for res in [Resolution::Coarse, Resolution::Full] {
        let t = tongue::generate(res);
        let config = ModelConfig::for_tongue(&t);
        let model = Model::new(&t.mesh, &config).unwrap();
        println!();
        println!(
            "{res}: {} elements, {} nodes, {} fibre entries ({:.2} per element), {} obstacles, check interval {} steps",
            model.n_elements,
            model.n_nodes,
            model.fibres.len(),
            model.fibres.len() as f64 / model.n_elements as f64,
            model.obstacles.len(),
            model.time_step.check_interval,
        );
        println!();
        println!("| batch | chunks | steps | dispatches | dispatches per step | wall per step (this adapter) |");
        println!("|---|---|---|---|---|---|");
        let mut bound = None;
        for b in [1usize, 64] {
            let steps = if res == Resolution::Coarse { 400 } else { 100 };
            let mut sim =
                GpuSimulation::new(&ctx, &model, &main_job(b), &BatchOptions::default()).unwrap();
            let dt = sim.time_step();
            let start = Instant::now();
            sim.advance_to(dt * steps as f64).unwrap();
            let wall = start.elapsed().as_secs_f64();
            let n = sim.step_count();
            let d = sim.dispatch_count();
            println!(
                "| {b} | {} | {n} | {d} | {:.3} | {:.3} ms |",
                sim.chunks(),
                d as f64 / n as f64,
                1e3 * wall / n as f64
            );
            bound.get_or_insert_with(|| sim.pass_traffic());
        }
        println!();
        println!("| pass | shared bytes read | per-pattern bytes read | per-pattern bytes written | buffers (bytes, the chunk's per pattern; r read, w written) |");
        println!("|---|---|---|---|---|");
        for p in bound.unwrap() {
            let list: Vec<String> = p
                .buffers
                .iter()
                .map(|(n, b, r, w)| {
                    format!(
                        "{n} {b} {}{}",
                        if *r { "r" } else { "" },
                        if *w { "w" } else { "" }
                    )
                })
                .collect();
            println!(
                "| {} | {} | {} | {} | {} |",
                p.pass,
                p.shared_read,
                p.per_pattern_read,
                p.per_pattern_written,
                list.join(", ")
            );
        }
    }
}
