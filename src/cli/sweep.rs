//! `glossa sweep SWEEP.toml [--resume] [--shard K/N] [--backend auto|gpu|cpu] [--out DIR]`
//! and `glossa sweep merge DIR [--out DIR]`: see [`glossa::sweep`].

use glossa::backend::gpu::GpuOptions;
use glossa::run::{self, BackendChoice};
use glossa::sweep::{merge, RunOptions, Shard, Sweep};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    pub command: Option<SweepCommand>,
    /// The sweep file (TOML: a scenario's tables, with [patterns] and [sweep]).
    pub file: Option<PathBuf>,
    /// Carry on from the rows already written, without redoing any.
    #[arg(long)]
    pub resume: bool,
    /// Run only part K of N (1 <= K <= N): the patterns whose id mod N is K - 1.
    #[arg(long, value_parser = clap::value_parser!(Shard))]
    pub shard: Option<Shard>,
    /// auto: a hardware GPU when there is one, else the CPU; gpu; cpu.
    /// Software GPU adapters (lavapipe, llvmpipe) need GLOSSA_ALLOW_SOFTWARE_GPU=1.
    #[arg(long, default_value = "auto")]
    pub backend: BackendChoice,
    /// Output folder (overrides [sweep] dir).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Run even when the patterns are estimated at more than 10^7 steps
    /// each or 10^9 in all (see README, "Limits").
    #[arg(long)]
    pub allow_long: bool,
}

#[derive(clap::Subcommand, Debug)]
pub enum SweepCommand {
    /// Join the rows of shards (rows*.jsonl in DIR) into rows.jsonl and rows.csv.
    Merge {
        dir: PathBuf,
        /// Where to write the merged rows (default: DIR).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(SweepCommand::Merge { dir, out }) = args.command {
        let out = out.unwrap_or_else(|| dir.clone());
        let r = merge(&dir, &out)?;
        eprintln!(
            "merged {} parts: {} rows{} -> {}, {}",
            r.parts,
            r.rows,
            match r.total_patterns {
                Some(t) => format!(" of {t} patterns, {} missing", r.missing.len()),
                None => String::new(),
            },
            r.rows_jsonl.display(),
            r.rows_csv.display()
        );
        if !r.missing.is_empty() {
            let shown: Vec<String> = r.missing.iter().take(20).map(|i| i.to_string()).collect();
            eprintln!(
                "missing patterns: {}{}",
                shown.join(" "),
                if r.missing.len() > 20 { " ..." } else { "" }
            );
        }
        return Ok(());
    }
    let stop = super::stop::on_interrupt_stop();
    let Some(file) = args.file else {
        anyhow::bail!("glossa sweep needs a sweep file (or `glossa sweep merge DIR`)");
    };
    let sweep = Sweep::from_file(&file)?;
    let backend = run::select_logged(args.backend, &GpuOptions::default(), &mut |note| {
        eprintln!("glossa: {note}")
    })?;
    eprintln!(
        "sweep {}: {} patterns{}, {} s each, backend {}",
        file.display(),
        sweep.patterns.len(),
        args.shard
            .map(|s| format!(" (shard {}/{})", s.k, s.n))
            .unwrap_or_default(),
        sweep.duration_s(),
        backend.describe()
    );
    let options = RunOptions {
        backend,
        shard: args.shard,
        resume: args.resume,
        out_dir: args.out,
        progress: !args.quiet,
        limits: glossa::run::budget::Limits {
            allow_long: args.allow_long,
        },
    };
    let report = sweep.run_until(&options, stop)?;
    eprintln!(
        "{} run ({} already done, {} failed) in {:.1} s: {:.3} pattern-seconds simulated per second; rows in {} and {}",
        report.ran,
        report.already_done,
        report.failed,
        report.wall_s,
        report.throughput,
        report.rows_jsonl.display(),
        report.rows_csv.display()
    );
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}
