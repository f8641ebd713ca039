//! `glossa track TRACKING.toml --out DIR`: make the model follow a measured
//! articulography recording, analyse what remains, try the candidate
//! effects, keep the ones the held-out error demands, and write DIR/report.md,
//! DIR/report.json, the activations, the replay scenario and the plots (see
//! [`glossa::track`]).

use anyhow::Context;
use glossa::backend::gpu::GpuOptions;
use glossa::run::{self, Backend, BackendChoice};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The tracking file (TOML): recording, sensors, registration, the
    /// inverse's settings, the effects, and any scenario key.
    pub tracking: PathBuf,
    /// Directory for report.md, report.json, sensors.csv, activations.csv,
    /// replay.toml and the plots.
    #[arg(long)]
    pub out: PathBuf,
    /// Threads of the CPU backend (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Where each window's batch of forward runs (the sensitivities) runs.
    /// auto: a hardware GPU when there is one, else the CPU (a software
    /// adapter such as lavapipe only with GLOSSA_ALLOW_SOFTWARE_GPU=1; the
    /// log says why the CPU was taken); gpu: a GPU or an error; cpu: the
    /// CPU's threads. The committing runs are on the CPU either way; with
    /// the hyoid effect the batches are too.
    #[arg(long, default_value = "auto")]
    pub backend: BackendChoice,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    use glossa::track::{file::Tracking, prepare, report, select};
    if let Some(t) = args.threads {
        glossa::run::budget::check_threads(t)?;
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .context("setting the thread count")?;
    }
    let tracking = Tracking::from_file(&args.tracking)?;
    let prepared = prepare::prepare(&tracking)?;
    let rec = &prepared.recording;
    eprintln!(
        "glossa: {} samples ({:.3} to {:.3} s) of {} sensors from {}",
        rec.times_s.len(),
        rec.times_s[0],
        rec.times_s.last().copied().unwrap_or(0.0),
        tracking.sensors.len(),
        tracking.recording_file.display()
    );
    for g in &prepared.filled {
        eprintln!(
            "glossa: {}: {} missing samples from {:.3} to {:.3} s filled by linear interpolation",
            g.sensor, g.samples, g.from_s, g.to_s
        );
    }
    for p in &prepared.placements {
        eprintln!(
            "glossa: sensor {} attached {:.2} mm from its registered position",
            p.name, p.distance_mm
        );
    }
    let backend = run::select_logged(args.backend, &GpuOptions::default(), &mut |note| {
        eprintln!("glossa: {note}")
    })
    .context("--backend gpu: no usable GPU")?;
    let gpu = match &backend {
        Backend::Gpu(ctx) => Some(ctx.as_ref()),
        Backend::Cpu => None,
    };
    let batches = match gpu {
        Some(ctx) => format!(
            "batches on gpu: {}, commits on {}",
            ctx.describe(),
            glossa::backend::cpu::describe()
        ),
        None => glossa::backend::cpu::describe(),
    };
    eprintln!(
        "glossa: tracking on {} ({} hexahedra), {} free muscles, windows of {} s, {batches}; declared effects: {}; candidates: {}",
        tracking.scenario.mesh.source,
        tracking.scenario.mesh.elements.len(),
        tracking.muscles.len(),
        tracking.track.window_s,
        select::label(&tracking.declared),
        select::label(&tracking.candidates),
    );
    let bar = super::progress_bar(
        args.quiet,
        1,
        "{bar:40} {pos}/{len} windows, {msg} [{elapsed_precise} < {eta_precise}]",
    );
    let progress = |label: &str, done: usize, total: usize| {
        if done == 1 {
            bar.reset();
            bar.set_length(total as u64);
            bar.set_message(label.to_string());
        }
        bar.set_position(done as u64);
    };
    let outcome = select::select(&tracking, &prepared, gpu, &progress);
    bar.finish_and_clear();
    let outcome = outcome?;
    for line in &outcome.story {
        println!("{line}");
    }
    let deviation = report::write_all(&tracking, &prepared, &outcome, &args.out)
        .with_context(|| format!("writing the report into {}", args.out.display()))?;
    let replay = if deviation.is_nan() {
        "the replay from rest failed: see report.md".to_string()
    } else {
        format!("the replay follows the tracked sensors within {deviation:.1e} mm")
    };
    println!(
        "Wrote {0}/report.md, report.json, sensors.csv, activations.csv, replay.toml and {1} plots ({replay}).",
        args.out.display(),
        report::PLOTS.len(),
    );
    Ok(())
}
