//! Steps per second and element updates per second: the CPU backend with 1
//! and 2 threads and the WGSL path (on whatever adapter GpuContext finds,
//! software ones allowed), batch sizes 1, 8, 64, 512, coarse and full
//! tongue; and sweep throughput (patterns x simulated seconds per wall
//! second). A small harness, not criterion: each figure is the median of
//! 3 repetitions of a fixed number of steps.
//!
//! `cargo bench --bench gpu` (GLOSSA_BENCH_QUICK=1: batches 1 and 8 only).

use glossa::backend::cpu::Simulation;
use glossa::backend::gpu::{BatchOptions, GpuContext, GpuOptions, GpuSimulation, Pattern};
use glossa::mesh::tongue::{self, Resolution};
use glossa::model::{Model, ModelConfig};
use glossa::muscle_names::MuscleName;
use glossa::terms::activation::ActivationCurve;
use rayon::prelude::*;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn patterns(b: usize) -> Vec<Pattern> {
    let names = ["GGP", "GGA", "STY", "HG", "SL", "IL", "VERT", "TRANS"];
    (0..b)
        .map(|k| {
            vec![(
                MuscleName::parse(names[k % names.len()]).unwrap(),
                ActivationCurve::Constant {
                    level: 0.05 + 0.1 * (k as f64 / b as f64),
                    start_s: 0.0,
                },
            )]
        })
        .collect()
}

fn main() {
    let quick = std::env::var("GLOSSA_BENCH_QUICK").is_ok();
    let batches: &[usize] = if quick { &[1, 8] } else { &[1, 8, 64, 512] };
    let ctx = GpuContext::new(&GpuOptions {
        allow_software: true,
        ..Default::default()
    })
    .ok();
    println!(
        "adapter: {}",
        ctx.as_ref()
            .map(|c| c.describe())
            .unwrap_or_else(|| "none".into())
    );
    println!("| mesh | elements | backend | batch | steps/s (batch) | element updates/s |");
    println!("|---|---|---|---|---|---|");
    for res in [Resolution::Coarse, Resolution::Full] {
        let t = tongue::generate(res);
        // The default tongue as glossa simulate runs it: fixed insertions,
        // walls, styloid anchors.
        let config = ModelConfig::for_tongue(&t);
        let model = Model::new(&t.mesh, &config).unwrap();
        let e = model.n_elements as f64;
        for &b in batches {
            let pats = patterns(b);
            // CPU: the batch's patterns in parallel across the pool, each
            // stepped `steps` times (memory: one Simulation per worker).
            for threads in [1, 2] {
                let steps = (if res == Resolution::Coarse { 4000 } else { 400 } / b).max(4);
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let times: Vec<f64> = (0..3)
                    .map(|_| {
                        pool.install(|| {
                            let start = Instant::now();
                            pats.par_iter().with_max_len(1).for_each(|p| {
                                let mut sim =
                                    Simulation::new(model.with_activations(p).unwrap()).unwrap();
                                for _ in 0..steps {
                                    sim.step().unwrap();
                                }
                            });
                            start.elapsed().as_secs_f64()
                        })
                    })
                    .collect();
                let t = median(times);
                let sps = steps as f64 / t;
                println!(
                    "| {} | {} | cpu {threads} thread{} | {b} | {sps:.1} | {:.3e} |",
                    res,
                    model.n_elements,
                    if threads > 1 { "s" } else { "" },
                    sps * b as f64 * e
                );
            }
            if let Some(ctx) = &ctx {
                let steps = (if res == Resolution::Coarse { 2000 } else { 200 } / b).max(4);
                let mut sim =
                    GpuSimulation::new(ctx, &model, &pats, &BatchOptions::default()).unwrap();
                let dt = sim.time_step();
                sim.advance_to(dt * 2.0).unwrap();
                let times: Vec<f64> = (0..3)
                    .map(|_| {
                        let t0 = sim.time();
                        let n0 = sim.step_count();
                        let start = Instant::now();
                        sim.advance_to(t0 + dt * steps as f64).unwrap();
                        let el = start.elapsed().as_secs_f64();
                        el / (sim.step_count() - n0) as f64
                    })
                    .collect();
                let per_step = median(times);
                let sps = 1.0 / per_step;
                println!(
                    "| {} | {} | wgsl ({}) | {b} | {sps:.1} | {:.3e} |",
                    res,
                    model.n_elements,
                    ctx.adapter_name(),
                    sps * b as f64 * e
                );
            }
        }
    }
    sweep_throughput(ctx.as_ref(), quick);
}

/// `glossa sweep` end to end (patterns, runs, rows written): a Latin
/// hypercube over five muscles on the coarse tongue, 0.1 s each, on the CPU
/// (both threads) and on the adapter; patterns x simulated seconds per wall
/// second, one repetition (each is many runs).
fn sweep_throughput(ctx: Option<&GpuContext>, quick: bool) {
    use glossa::run::Backend;
    use glossa::sweep::{RunOptions, Sweep};
    let samples = if quick { 8 } else { 64 };
    println!();
    println!("| sweep | patterns | backend | wall s | patterns x simulated s / wall s |");
    println!("|---|---|---|---|---|");
    let mut backends = vec![Backend::Cpu];
    if let Some(c) = ctx {
        backends.push(Backend::Gpu(Box::new(c.clone())));
    }
    for backend in backends {
        let dir = tempfile::tempdir().unwrap();
        let text = format!(
            "[mesh]\nbuiltin = \"coarse\"\n[solver]\nduration_s = 0.1\n\n[patterns]\nkind = \"latin_hypercube\"\n\
             muscles = [\"GGP\", \"STY\", \"HG\", \"SL\", \"IL\"]\nsamples = {samples}\nseed = 1\nmax = 0.1\n\n\
             [sweep]\ndir = \"{}\"\nbatch_size = {samples}\n",
            dir.path().display()
        );
        let sweep = Sweep::from_str(&text, "bench.toml", dir.path()).unwrap();
        let name = backend.describe();
        let report = sweep
            .run(&RunOptions {
                backend,
                shard: None,
                resume: false,
                out_dir: None,
                progress: false,
                limits: Default::default(),
            })
            .unwrap();
        println!(
            "| coarse, LHS of 5 muscles, 0.1 s | {} ({} failed) | {name} | {:.1} | {:.4} |",
            report.ran, report.failed, report.wall_s, report.throughput
        );
    }
}
