//! Subcommands. Each module owns its arguments and its `run`; errors are
//! reported with anyhow here, at the edge, from the library's typed errors.

pub mod calibrate;
pub mod figure;
pub mod gpu;
pub mod mesh;
pub mod params;
pub mod render;
pub mod simulate;
pub mod stop;
pub mod sweep;
pub mod track;

use clap::{Parser, Subcommand};

/// glossa: a finite-element simulator of the human tongue driven by its muscles.
#[derive(Parser, Debug)]
#[command(name = "glossa", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a simulation from a scenario file, or a single muscle on the default tongue.
    Simulate(simulate::Args),
    /// Generate, inspect and convert meshes.
    #[command(subcommand)]
    Mesh(mesh::Command),
    /// Run many activation patterns at once.
    Sweep(sweep::Args),
    /// Render a result frame to PNG.
    Render(render::Args),
    /// Make the chapter's figure set from fresh runs.
    Figure(figure::Args),
    /// Fit the model to measured data, find what it lacks, add it.
    Calibrate(calibrate::Args),
    /// Make the model follow a measured articulography recording, find what it lacks.
    Track(track::Args),
    /// Every parameter: unit, valid range, default and source (markdown).
    Params(params::Args),
    /// The GPU adapter `--backend gpu` takes, its driver, and every compute pass compiled on it.
    Gpu(gpu::Args),
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Simulate(a) => simulate::run(a),
        Command::Mesh(c) => mesh::run(c),
        Command::Sweep(a) => sweep::run(a),
        Command::Render(a) => render::run(a),
        Command::Figure(a) => figure::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Track(a) => track::run(a),
        Command::Params(a) => params::run(a),
        Command::Gpu(a) => gpu::run(a),
    }
}

/// Makes `dir` (an output folder given by `flag`) and checks that a file
/// can be written in it, so that a long computation is not run for
/// nothing: the probe file is removed again.
pub fn writable_dir(dir: &std::path::Path, flag: &str) -> anyhow::Result<()> {
    use anyhow::Context;
    std::fs::create_dir_all(dir)
        .with_context(|| format!("{flag} {}: cannot make the folder", dir.display()))?;
    let probe = dir.join(".glossa-write-check");
    std::fs::write(&probe, b"")
        .with_context(|| format!("{flag} {}: cannot write in the folder", dir.display()))?;
    std::fs::remove_file(&probe).with_context(|| {
        format!(
            "{flag} {}: cannot remove {}",
            dir.display(),
            probe.display()
        )
    })?;
    Ok(())
}

/// A progress bar of `length` steps drawn with indicatif's `template`
/// (hidden with `--quiet`).
pub fn progress_bar(quiet: bool, length: u64, template: &str) -> indicatif::ProgressBar {
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(length)
    };
    bar.set_style(indicatif::ProgressStyle::with_template(template).expect("a valid template"));
    bar
}
