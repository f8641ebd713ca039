//! `glossa calibrate EXPERIMENT.toml --out DIR`: fit the declared model to
//! measured data, analyse the residual, try the candidate effects, keep
//! those the data demand one at a time (forward selection), and write
//! DIR/report.md, DIR/report.json and PNG plots (see [`glossa::calibrate`]).

use anyhow::Context;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The experiment file (TOML): datasets, declared model, candidates.
    pub experiment: PathBuf,
    /// Directory for report.md, report.json and the plots.
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let exp = glossa::calibrate::experiment::Experiment::load(&args.experiment)?;
    // The report's folder before the fit, which may take minutes.
    super::writable_dir(&args.out, "--out")?;
    let report = glossa::calibrate::calibrate(&exp)?;
    for line in &report.story {
        println!("{line}");
    }
    glossa::calibrate::report::write_all(&report, &exp, &args.out)
        .map_err(anyhow::Error::msg)
        .with_context(|| format!("writing the report into {}", args.out.display()))?;
    println!(
        "Wrote {}/report.md, report.json and {} plots.",
        args.out.display(),
        glossa::calibrate::report::plots_written(&exp)
    );
    Ok(())
}
