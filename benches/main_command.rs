//! The README's main command end to end: the chapter's GGP activation
//! (10% for 500 ms) on the default tongue, scenario to summary, with frames.
//! A small harness (criterion's minimum of ten samples would take minutes):
//! `cargo bench --bench main_command` runs it GLOSSA_BENCH_RUNS times
//! (default 3) and prints the median wall time; GLOSSA_BENCH_MESH picks
//! coarse or full (default full).

use glossa::scenario::Scenario;

fn main() {
    // cargo bench passes --bench; nothing else to parse.
    let runs: usize = std::env::var("GLOSSA_BENCH_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let mesh = std::env::var("GLOSSA_BENCH_MESH").unwrap_or_else(|_| "full".into());
    let out = std::env::temp_dir().join("glossa_bench_main_command");
    let mut walls = Vec::new();
    let mut last = None;
    for _ in 0..runs {
        let start = std::time::Instant::now();
        let mut s = Scenario::single_muscle(&mesh, "GGP", 0.1, 0.5).expect("the default scenario");
        s.output.dir = out.clone();
        let summary =
            glossa::run::simulate::run_scenario(&s, &glossa::run::Backend::Cpu, &mut |_| {})
                .expect("the run");
        walls.push(start.elapsed().as_secs_f64());
        last = Some(summary);
    }
    walls.sort_by(|a, b| a.total_cmp(b));
    let s = last.expect("at least one run");
    println!(
        "main_command/{mesh}: median {:.2} s over {runs} runs (min {:.2}, max {:.2}); {} steps, {} elements, {:.3e} element updates/s, {} threads",
        walls[walls.len() / 2],
        walls[0],
        walls[walls.len() - 1],
        s.steps,
        s.elements,
        s.element_updates_per_s,
        s.threads
    );
    let _ = std::fs::remove_dir_all(&out);
}
